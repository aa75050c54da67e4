//! `stewart stability SCENE`: the sampled loop's stability in closed form
//! ([`runtime::linear::sampled`]): for each reference × servo combination asked for, the spectral
//! radius of the period map (the growth of an increment per period) and the dominant multiplier's
//! frequency over a grid of periods (and the study's), and the critical period `T*` where the
//! radius crosses 1, by bisection. Writes `stability.md` and `stability.json` to the output
//! directory (default `out/<scene>/stability/`).

use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use model_spec::settings::{ControllerSpec, IdealMode, Servo};
use model_spec::sweep::{sweeps_dir, Sweep};
use serde::Serialize;

use super::{io_error, load_scene, print_json, print_text, CliError};
use runtime::linear::linearize::linearize;
use runtime::linear::sampled::{critical_period, LoopParts};
use runtime::linear::trim::closed_loop_trim;
use runtime::linear::wind_body;
use runtime::model_choice::SceneModels;

/// Width of the bracket `T*` is located to, s.
const CRITICAL_TOLERANCE: f64 = 1e-6;

/// Arguments of `stewart stability`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Scene file, or the name of a scene in model-spec/scenes/ (e.g. fast-cabin).
    scene: String,
    /// The run whose controller and loads to use (its wind by its mean force).
    #[arg(long, default_value = "wind")]
    run: String,
    /// The controller's reference between updates: extrapolate or hold (default: both).
    #[arg(long, value_parser = ["extrapolate", "hold"])]
    reference: Option<String>,
    /// Where the PD law is evaluated: continuous or sampled (default: both).
    #[arg(long, value_parser = ["continuous", "sampled"])]
    servo: Option<String>,
    /// The range of sampling periods, s, as LOW..HIGH.
    #[arg(long, default_value = "0.005..0.2")]
    periods: String,
    /// Number of periods in the range (evenly spaced), besides the study's.
    #[arg(long, default_value_t = 40)]
    steps: usize,
    /// Output directory (default out/<scene>/stability/).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print the JSON instead of the markdown.
    #[arg(long)]
    json: bool,
}

/// One period of one combination.
#[derive(Debug, Serialize)]
struct Point {
    /// Sampling period, s.
    period: f64,
    /// Lag, s (the run's, capped at the period).
    lag: f64,
    /// Largest modulus of the multipliers: the growth of an increment per period.
    spectral_radius: f64,
    /// Frequency of the dominant multiplier, Hz.
    frequency: f64,
}

/// One reference × servo combination.
#[derive(Debug, Serialize)]
struct Combination {
    reference: &'static str,
    servo: &'static str,
    /// The critical period, s: the first crossing of the spectral radius from below 1 to above on
    /// the grid, bisected (`null`: none in the range).
    critical_period: Option<f64>,
    /// The grid of the range.
    points: Vec<Point>,
    /// The study's periods.
    study: Vec<Point>,
}

/// What `stability.json` holds; the key names are stable.
#[derive(Debug, Serialize)]
struct StabilityJson {
    scene: String,
    run: String,
    /// Periods range, s.
    range: [f64; 2],
    /// Largest acceleration left at the closed-loop trim, m/s², rad/s².
    trim_residual: f64,
    combinations: Vec<Combination>,
}

fn parse_range(text: &str) -> Result<[f64; 2], CliError> {
    let bad = || {
        CliError::Input(format!(
            "--periods {text}: expected LOW..HIGH in s, 0 < LOW < HIGH"
        ))
    };
    let (low, high) = text.split_once("..").ok_or_else(bad)?;
    let low: f64 = low.trim().parse().map_err(|_| bad())?;
    let high: f64 = high.trim().parse().map_err(|_| bad())?;
    if !(low > 0.0 && high > low) {
        return Err(bad());
    }
    Ok([low, high])
}

/// Runs `stewart stability`.
pub fn run(args: &Args) -> Result<ExitCode, CliError> {
    let range = parse_range(&args.periods)?;
    if args.steps < 2 {
        return Err(CliError::Input("--steps must be at least 2".into()));
    }
    let scene = load_scene(&args.scene)?;
    let run = scene.run(&args.run)?.clone();
    let Some(spec) = run.controller.clone() else {
        return Err(CliError::Input(format!(
            "run {} has no controller",
            run.name
        )));
    };
    let models = SceneModels::of(&scene);
    let model = models.reference();
    let point = closed_loop_trim(model, &scene, &run)?;
    let linear = linearize(model, &scene, &point, wind_body(&scene, &run))?;
    let parts = LoopParts::new(&linear, &scene)?;
    let references = match args.reference.as_deref() {
        Some("hold") => vec![IdealMode::Hold],
        Some(_) => vec![IdealMode::Extrapolate],
        None => vec![IdealMode::Extrapolate, IdealMode::Hold],
    };
    let servos = match args.servo.as_deref() {
        Some("sampled") => vec![Servo::Sampled],
        Some(_) => vec![Servo::Continuous],
        None => vec![Servo::Continuous, Servo::Sampled],
    };
    let at = |spec: &ControllerSpec, period: f64| -> Result<Point, CliError> {
        let spec = ControllerSpec {
            period,
            lag: spec.lag.min(period),
            ..spec.clone()
        };
        let m = parts.multipliers(&spec)?;
        Ok(Point {
            period,
            lag: spec.lag,
            spectral_radius: m.spectral_radius,
            frequency: m.frequency,
        })
    };
    let grid: Vec<f64> = (0..args.steps)
        .map(|k| range[0] + (range[1] - range[0]) * k as f64 / (args.steps - 1) as f64)
        .collect();
    let study_periods = study_periods()?;
    let mut combinations = Vec::new();
    for &ideal in &references {
        for &servo in &servos {
            let spec = ControllerSpec {
                ideal,
                servo,
                ..spec.clone()
            };
            combinations.push(Combination {
                reference: ideal.name(),
                servo: servo.name(),
                critical_period: critical_period(&parts, &spec, &grid, CRITICAL_TOLERANCE)?,
                points: grid
                    .iter()
                    .map(|&t| at(&spec, t))
                    .collect::<Result<_, _>>()?,
                study: study_periods
                    .iter()
                    .map(|&t| at(&spec, t))
                    .collect::<Result<_, _>>()?,
            });
        }
    }
    let report = StabilityJson {
        scene: scene.name.clone(),
        run: run.name.clone(),
        range,
        trim_residual: point.residual,
        combinations,
    };
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(&scene.name).join("stability"));
    std::fs::create_dir_all(&dir).map_err(io_error(&dir))?;
    let markdown = markdown(&report);
    std::fs::write(dir.join("stability.md"), &markdown)
        .map_err(io_error(&dir.join("stability.md")))?;
    let json = serde_json::to_string_pretty(&report).map_err(CliError::JsonOutput)?;
    std::fs::write(dir.join("stability.json"), json + "\n")
        .map_err(io_error(&dir.join("stability.json")))?;
    if args.json {
        print_json(&report)?;
    } else {
        print_text(&format!(
            "{markdown}\nwrote {}/stability.md, stability.json\n",
            dir.display()
        ))?;
    }
    Ok(ExitCode::SUCCESS)
}

/// The sampling periods of the noise-free cases of the study sweep (`model-spec/sweeps/study.toml`),
/// ascending: the columns the stability table shares with `stewart study`'s.
fn study_periods() -> Result<Vec<f64>, CliError> {
    let sweep = Sweep::load(&sweeps_dir().join("study.toml"))?;
    let mut periods: Vec<f64> = Vec::new();
    for c in sweep
        .cases
        .iter()
        .filter_map(|case| case.run.controller.as_ref())
    {
        if c.measurement_noise == 0.0 && !periods.contains(&c.period) {
            periods.push(c.period);
        }
    }
    periods.sort_by(f64::total_cmp);
    Ok(periods)
}

/// The markdown of the report: `T*` per combination, then the spectral radius (growth per period)
/// and dominant frequency at the study's periods.
fn markdown(r: &StabilityJson) -> String {
    let mut s = format!(
        "Sampled-loop stability of {} / {} (period map about the closed-loop trim; spectral radius = \
         growth of an increment per period, > 1 unstable):\n\n\
         | reference / servo | T* (s) |",
        r.scene, r.run
    );
    let study_periods = r.combinations.first().map_or(&[][..], |c| &c.study[..]);
    for p in study_periods {
        let _ = write!(s, " T = {} s |", p.period);
    }
    s.push_str("\n|---|---:|");
    s.push_str(&"---:|".repeat(study_periods.len()));
    s.push('\n');
    for c in &r.combinations {
        let critical = c.critical_period.map_or_else(
            || format!("none in {}–{} s", r.range[0], r.range[1]),
            |t| format!("{t:.4}"),
        );
        let _ = write!(s, "| {} / {} | {critical} |", c.reference, c.servo);
        for p in &c.study {
            let _ = write!(s, " {:.4} ({:.2} Hz) |", p.spectral_radius, p.frequency);
        }
        s.push('\n');
    }
    s
}
