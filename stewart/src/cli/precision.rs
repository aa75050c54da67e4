//! `stewart precision SCENE`: work–precision data (error against median wall time per integrator,
//! tolerance and model) into `precision.csv`, `precision.md` (the whole ladder),
//! `precision-summary.md` (the cheapest setting per method at a given error), `precision.svg` and
//! `precision.json` in the output directory (default `out/<scene>/precision/`).

use std::path::PathBuf;
use std::process::ExitCode;

use super::{io_error, load_scene, note_reference, print_json, CliError};
use crate::evidence::plot::{log_log, LogPanel};
use crate::evidence::precision::{measure, PrecisionOptions};
use runtime::model_choice::SceneModels;

/// Arguments of `stewart precision`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Scene file, or the name of a scene in model-spec/scenes/ (e.g. fast-cabin).
    scene: String,
    /// Which of the scene's runs, its wind and controller included (default: the first marked
    /// `default`, else the first listed; fast-cabin's is `wind`).
    #[arg(long)]
    run: Option<String>,
    /// Kick the base at the start (a small velocity along x and about y), for a run in which
    /// nothing moves (e.g. `held`).
    #[arg(long)]
    kick: bool,
    /// End time of the generated model's runs, s (default: the standard options').
    #[arg(long)]
    t_end: Option<f64>,
    /// End time of the reference model's runs, s (0: leave the reference model out; default: the
    /// standard options').
    #[arg(long)]
    reference_t_end: Option<f64>,
    /// Runs per setting of the generated model, the wall time their median (default: the
    /// standard options').
    #[arg(long)]
    repeats: Option<usize>,
    /// Output directory (default out/<scene>/precision/).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print the report as JSON.
    #[arg(long)]
    json: bool,
}

/// Runs `stewart precision`.
pub fn run(args: &Args) -> Result<ExitCode, CliError> {
    let scene = load_scene(&args.scene)?;
    let run = match &args.run {
        Some(name) => name.clone(),
        None => scene
            .default_runs()
            .first()
            .map(|r| r.name.clone())
            .ok_or_else(|| CliError::Input(format!("scene {} defines no [[runs]]", scene.name)))?,
    };
    let standard = PrecisionOptions::standard();
    let options = PrecisionOptions {
        run,
        kick: args.kick,
        t_end: args.t_end.unwrap_or(standard.t_end),
        reference_model_t_end: args
            .reference_t_end
            .unwrap_or(standard.reference_model_t_end),
        repeats: args.repeats.unwrap_or(standard.repeats),
        ..standard
    };
    let models = SceneModels::of(&scene);
    note_reference(
        &models,
        "the reference model computes the tight solution and the generated ladder is left out",
    );
    let quiet = args.json;
    let report = measure(&scene, &models, &options, &mut |p| {
        if !quiet {
            let error = p.error.map_or_else(
                || format!("failed: {}", p.failure.as_deref().unwrap_or("")),
                |e| format!("{:.2e} m {:.2e} rad", e.position, e.rotation),
            );
            eprintln!(
                "{:>9} {:>6} {:<10} {:>8.3} s  {}",
                p.model.name(),
                p.method,
                p.setting.label(),
                p.wall_s,
                error
            );
        }
    })?;
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(&scene.name).join("precision"));
    std::fs::create_dir_all(&dir).map_err(io_error(&dir))?;
    let write = |name: &str, text: &str| {
        let path = dir.join(name);
        std::fs::write(&path, text).map_err(io_error(&path))
    };
    write("precision.csv", &report.csv())?;
    write("precision.md", &report.markdown())?;
    write("precision-summary.md", &report.summary())?;
    let json = serde_json::to_string_pretty(&report).map_err(CliError::JsonOutput)?;
    write("precision.json", &json)?;
    let panel = |rotation: bool| LogPanel {
        title: if rotation {
            "rotation error".to_string()
        } else {
            "position error".to_string()
        },
        x_label: "median wall time (s)".to_string(),
        y_label: if rotation {
            "max rotation error (rad)".to_string()
        } else {
            "max position error (m)".to_string()
        },
        lines: report.lines(rotation),
    };
    let svg = dir.join("precision.svg");
    log_log(
        &svg,
        &format!("work–precision: {} / {}", scene.name, report.options.run),
        &[panel(false), panel(true)],
    )?;
    if args.json {
        print_json(&report)?;
    } else {
        println!("{}", report.markdown());
        println!(
            "wrote precision.csv, precision.md, precision-summary.md, precision.json, precision.svg \
             in {}",
            dir.display()
        );
    }
    Ok(ExitCode::SUCCESS)
}
