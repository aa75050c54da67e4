//! `stewart report DIR`: the report of a finished run: reads `DIR/trajectory.csv` (and
//! `DIR/summary.json`), writes `DIR/report.md`, the SVG plots and `DIR/report.html` (linking to
//! `DIR/animation.html` when there is one), stores the report in `summary.json` under `report`,
//! and prints the RMS table (or, with `--json`, the report). A trajectory without the platform's
//! columns (a scene without a hexapod) gets the report of a mechanism instead: the bodies'
//! motion, the constraint residual and the energy.

use std::path::PathBuf;
use std::process::ExitCode;

use super::{load_scene, open_hint, print_json, CliError};
use crate::animation::ANIMATION_FILE;
use crate::report::{
    console_table, write_mechanism_report, write_report_html, write_run_report, ReportOptions,
    Trajectory, REPORT_FILE, REPORT_HTML_FILE,
};

/// Arguments of `stewart report`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Output directory of a run (holding trajectory.csv).
    dir: PathBuf,
    /// Start of the after-start-up RMS window, s.
    #[arg(long, default_value_t = 50.0)]
    after: f64,
    /// Take the base, the platform and the stroke from this scene's hexapod (file, or name in
    /// model-spec/scenes/); default: fast-cabin's names and stroke.
    #[arg(long)]
    scene: Option<String>,
    /// Name of the moving base in the trajectory's columns (`ground`: a fixed base).
    #[arg(long)]
    base: Option<String>,
    /// Name of the stabilized platform.
    #[arg(long)]
    platform: Option<String>,
    /// A step run: the step of the platform's ideal position from its initial one, m, as X,Y,Z
    /// (e.g. `0.5,0,0` for step-x).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    step: Option<Vec<f64>>,
    /// The leg plotted alone (default: the first).
    #[arg(long)]
    leg: Option<String>,
    /// Print the report as JSON instead of the table.
    #[arg(long)]
    json: bool,
}

/// Runs `stewart report`.
pub fn run(args: &Args) -> Result<ExitCode, CliError> {
    let mut options = match &args.scene {
        Some(scene) => ReportOptions::for_scene(&load_scene(scene)?),
        None => ReportOptions::default(),
    };
    options.after = args.after;
    options.typical_leg = args.leg.clone();
    if let Some(base) = &args.base {
        options.base = (base != "ground").then(|| base.clone());
    }
    if let Some(platform) = &args.platform {
        options.platform = platform.clone();
    }
    if let Some(step) = &args.step {
        let step: [f64; 3] = step
            .as_slice()
            .try_into()
            .map_err(|_| CliError::Input("--step takes X,Y,Z".to_string()))?;
        options.platform_step = Some(step);
    }
    let animation = args
        .dir
        .join(ANIMATION_FILE)
        .is_file()
        .then_some(ANIMATION_FILE);
    let trajectory = Trajectory::load(&args.dir.join("trajectory.csv"))?;
    if !trajectory.has_body(&options.platform) {
        // a scene without the hexapod's platform: the report of a mechanism
        let report = write_mechanism_report(&args.dir)?;
        write_report_html(&args.dir, animation)?;
        if args.json {
            print_json(&report)?;
        } else {
            println!("{}", report.describe());
            println!("wrote {}", args.dir.join(REPORT_FILE).display());
            println!("{}", open_hint(&args.dir.join(REPORT_HTML_FILE)));
        }
        return Ok(ExitCode::SUCCESS);
    }
    let report = write_run_report(&args.dir, &options)?;
    write_report_html(&args.dir, animation)?;
    if args.json {
        print_json(&report)?;
    } else {
        print!("{}", console_table(&report));
        println!("wrote {}", args.dir.join(REPORT_FILE).display());
        println!("{}", open_hint(&args.dir.join(REPORT_HTML_FILE)));
    }
    Ok(ExitCode::SUCCESS)
}
