//! `stewart stability SCENE`: the sampled loop's stability in closed form
//! ([`runtime::linear::sampled`]): for each reference × servo combination asked for, the spectral
//! radius of the period map (the growth of an increment per period) and the dominant multiplier's
//! frequency over the scanned range of periods ([`runtime::linear::sampled::scan`]: an even grid,
//! refined where the radius crosses 1 or turns) and at the study's, every stable interval of the
//! range and the critical period `T*` that ends the first, by bisection. Writes `stability.md`,
//! `stability.json`, `stability.svg`
//! (the spectral radius against the period, `T*` marked) and `multipliers.svg` (the multipliers at
//! the run's own period in the complex plane, with the unit circle) to the output directory
//! (default `out/<scene>/stability/`).

use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use model_spec::settings::{ControllerSpec, IdealMode, Servo};
use model_spec::sweep::{sweeps_dir, Sweep};
use nalgebra::Complex;
use plotters::prelude::*;
use serde::{Deserialize, Serialize};

use super::{io_error, load_scene, print_json, print_text, CliError};
use crate::plot_style::{draw_legend, legend_line, line_color, PlotError, BOLD_GRID, LIGHT_GRID};
use crate::study::{reconciled_markdown, Case, Reconciled};
use runtime::linear::linearize::linearize;
use runtime::linear::sampled::scan::{radius_at, scan_periods, RadiusAt, ScanSettings};
use runtime::linear::sampled::LoopParts;
use runtime::linear::trim::closed_loop_trim;
use runtime::linear::wind_body;
use runtime::model_choice::SceneModels;

/// Width of the bracket each crossing of 1 (`T*` among them) is located to, s.
const CRITICAL_TOLERANCE: f64 = 1e-6;
/// How many times the scan may halve the grid's step where the radius crosses 1 or turns.
const REFINEMENTS: i32 = 6;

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
    /// The range of sampling periods scanned, s, as LOW..HIGH: T* is the first period of it past
    /// which the loop is unstable.
    #[arg(long, default_value = "0.005..0.2")]
    periods: String,
    /// Number of evenly spaced periods the scan starts from (it refines the grid where the spectral
    /// radius crosses 1 or turns); the study's periods are evaluated besides.
    #[arg(long, default_value_t = 40)]
    steps: usize,
    /// A folder with the stability study's `study.json` (written by `stewart study --out DIR`):
    /// write each of its cases beside the analysis of its loop to `stability-vs-study.md`.
    #[arg(long)]
    study: Option<PathBuf>,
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
    /// The critical period `T*`, s: the end of the first stable interval, where the spectral
    /// radius first crosses 1 from below (`null`: no stable period in the range, or stable up to
    /// its end).
    critical_period: Option<f64>,
    /// The stable intervals of the range, `[from, to]`, s: each end a crossing of 1 or an end of
    /// the range.
    stable_intervals: Vec<[f64; 2]>,
    /// Every period the scan evaluated, increasing (the grid and its refinements).
    points: Vec<Point>,
    /// The study's periods.
    study: Vec<Point>,
}

impl From<&RadiusAt> for Point {
    fn from(r: &RadiusAt) -> Self {
        Point {
            period: r.period,
            lag: r.lag,
            spectral_radius: r.spectral_radius,
            frequency: r.frequency,
        }
    }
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
    /// With `--study`: each noise-free case of the study beside its loop's analysis.
    #[serde(skip_serializing_if = "Option::is_none")]
    study_cases: Option<Vec<Reconciled>>,
}

/// What `stability` reads of a study's `study.json`.
#[derive(Debug, Deserialize)]
struct StudyFile {
    scene: String,
    run: String,
    t_end: f64,
    cases: Vec<Case>,
}

/// Runs `stewart stability`.
pub fn run(args: &Args) -> Result<ExitCode, CliError> {
    let range = super::positive_range("--periods", "s", &args.periods)?;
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
    let settings = ScanSettings {
        range,
        steps: args.steps,
        resolution: (range[1] - range[0]) / (args.steps - 1) as f64 * 0.5_f64.powi(REFINEMENTS),
        tolerance: CRITICAL_TOLERANCE,
    };
    let study_periods = study_periods()?;
    let mut combinations = Vec::new();
    let mut own_period = Vec::new();
    for &ideal in &references {
        for &servo in &servos {
            let spec = ControllerSpec {
                ideal,
                servo,
                ..spec.clone()
            };
            own_period.push((
                format!("{} / {}", ideal.name(), servo.name()),
                parts.multipliers(&spec)?.values,
            ));
            let scan = scan_periods(&parts, &spec, &settings)?;
            combinations.push(Combination {
                reference: ideal.name(),
                servo: servo.name(),
                critical_period: scan.critical,
                stable_intervals: scan.stable,
                points: scan.samples.iter().map(Point::from).collect(),
                study: study_periods
                    .iter()
                    .map(|&t| radius_at(&parts, &spec, t).map(|r| Point::from(&r)))
                    .collect::<Result<_, _>>()?,
            });
        }
    }
    let study_cases = match &args.study {
        Some(dir) => {
            let path = dir.join("study.json");
            let text = std::fs::read_to_string(&path).map_err(io_error(&path))?;
            let study: StudyFile = serde_json::from_str(&text)
                .map_err(|e| CliError::Input(format!("{}: {e}", path.display())))?;
            if (study.scene.as_str(), study.run.as_str())
                != (scene.name.as_str(), run.name.as_str())
            {
                return Err(CliError::Input(format!(
                    "{}: a study of {} / {}, not of {} / {}",
                    path.display(),
                    study.scene,
                    study.run,
                    scene.name,
                    run.name
                )));
            }
            let cells = study
                .cases
                .iter()
                .map(|case| {
                    let mode = |name: &str| serde_json::Value::String(name.to_string());
                    let combination = ControllerSpec {
                        ideal: serde_json::from_value(mode(&case.ideal))
                            .map_err(|e| CliError::Input(format!("{}: {e}", path.display())))?,
                        servo: serde_json::from_value(mode(&case.servo))
                            .map_err(|e| CliError::Input(format!("{}: {e}", path.display())))?,
                        lag: case.lag,
                        ..spec.clone()
                    };
                    let r = radius_at(&parts, &combination, case.period)?;
                    Ok(Reconciled::new(case, r.spectral_radius, r.frequency))
                })
                .collect::<Result<Vec<_>, CliError>>()?;
            Some((study.t_end, cells))
        }
        None => None,
    };
    let report = StabilityJson {
        scene: scene.name.clone(),
        run: run.name.clone(),
        range,
        trim_residual: point.residual,
        combinations,
        study_cases: study_cases.as_ref().map(|(_, cells)| cells.clone()),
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
    if let Some((t_end, cells)) = &study_cases {
        let path = dir.join("stability-vs-study.md");
        let text = reconciled_markdown(&scene.name, &run.name, *t_end, cells);
        std::fs::write(&path, text).map_err(io_error(&path))?;
    }
    plot_radius(&report, &dir.join("stability.svg"))?;
    plot_multipliers(&own_period, spec.period, &dir.join("multipliers.svg"))?;
    if args.json {
        print_json(&report)?;
    } else {
        print_text(&format!(
            "{markdown}\nwrote {}/stability.md, stability.json, stability.svg, multipliers.svg{}\n",
            dir.display(),
            if study_cases.is_some() {
                ", stability-vs-study.md"
            } else {
                ""
            }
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

/// The markdown of the report: per combination `T*` and the stable intervals of the range, then
/// the spectral radius (growth per period) and dominant frequency at the study's periods.
fn markdown(r: &StabilityJson) -> String {
    let mut s = format!(
        "Sampled-loop stability of {} / {} (period map about the closed-loop trim; spectral radius = \
         growth of an increment per period, > 1 unstable), periods {}–{} s scanned; T* = the end \
         of the first stable interval:\n\n\
         | reference / servo | T* (s) | stable periods (s) | periods evaluated |\n|---|---:|---|---:|\n",
        r.scene, r.run, r.range[0], r.range[1]
    );
    for c in &r.combinations {
        let critical = c
            .critical_period
            .map_or_else(|| "none".to_string(), |t| format!("{t:.5}"));
        let stable = if c.stable_intervals.is_empty() {
            "none".to_string()
        } else {
            let intervals: Vec<String> = c
                .stable_intervals
                .iter()
                .map(|[from, to]| format!("{from:.5}–{to:.5}"))
                .collect();
            intervals.join(", ")
        };
        let _ = writeln!(
            s,
            "| {} / {} | {critical} | {stable} | {} |",
            c.reference,
            c.servo,
            c.points.len()
        );
    }
    s.push_str("\nSpectral radius (and the dominant multiplier's frequency) at the study's periods:\n\n| reference / servo |");
    let study_periods = r.combinations.first().map_or(&[][..], |c| &c.study[..]);
    for p in study_periods {
        let _ = write!(s, " T = {} s |", p.period);
    }
    s.push_str("\n|---|");
    s.push_str(&"---:|".repeat(study_periods.len()));
    s.push('\n');
    for c in &r.combinations {
        let _ = write!(s, "| {} / {} |", c.reference, c.servo);
        for p in &c.study {
            let _ = write!(s, " {:.4} ({:.2} Hz) |", p.spectral_radius, p.frequency);
        }
        s.push('\n');
    }
    s
}

/// Draws the spectral radius (log scale) against the period per combination, the stability limit
/// 1 and each `T*` (a dashed vertical line in the combination's colour).
fn plot_radius(r: &StabilityJson, path: &std::path::Path) -> Result<(), PlotError> {
    let fail = |e: &dyn std::fmt::Display| PlotError::at(path, e);
    let root = SVGBackend::new(path, (900, 520)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(&e))?;
    let radii = r
        .combinations
        .iter()
        .flat_map(|c| c.points.iter().map(|p| p.spectral_radius));
    let (lo, hi) = radii.fold((1.0_f64, 1.0_f64), |(lo, hi), v| (lo.min(v), hi.max(v)));
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!(
                "{} / {}: growth per period of the sampled loop against the period",
                r.scene, r.run
            ),
            ("sans-serif", 18),
        )
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..r.range[1] * 1.02, (lo * 0.995..hi * 4.0).log_scale())
        .map_err(|e| fail(&e))?;
    chart
        .configure_mesh()
        .x_desc("sampling period T (s)")
        .y_desc("spectral radius of the period map")
        .light_line_style(LIGHT_GRID)
        .bold_line_style(BOLD_GRID)
        .draw()
        .map_err(|e| fail(&e))?;
    chart
        .draw_series(LineSeries::new(
            [(0.0, 1.0), (r.range[1] * 1.02, 1.0)],
            BLACK.stroke_width(1),
        ))
        .map_err(|e| fail(&e))?
        .label("1: stability limit")
        .legend(legend_line(BLACK.stroke_width(1)));
    for (k, c) in r.combinations.iter().enumerate() {
        let color = line_color(k);
        let label = match c.critical_period {
            Some(t) => format!("{} / {} (T* = {t:.4} s)", c.reference, c.servo),
            None => format!("{} / {}", c.reference, c.servo),
        };
        chart
            .draw_series(LineSeries::new(
                c.points.iter().map(|p| (p.period, p.spectral_radius)),
                color.stroke_width(2),
            ))
            .map_err(|e| fail(&e))?
            .label(label)
            .legend(legend_line(color.stroke_width(2)));
        if let Some(t) = c.critical_period {
            chart
                .draw_series(DashedLineSeries::new(
                    [(t, lo * 0.995), (t, hi * 4.0)],
                    6,
                    4,
                    color.stroke_width(1),
                ))
                .map_err(|e| fail(&e))?;
            chart
                .draw_series([Circle::new((t, 1.0), 5, color.filled())])
                .map_err(|e| fail(&e))?;
        }
    }
    draw_legend(&mut chart, 13).map_err(|e| fail(&e))?;
    root.present().map_err(|e| fail(&e))
}

/// Draws the multipliers of each combination at `period` (s) in the complex plane, with the unit
/// circle: a multiplier outside it grows.
fn plot_multipliers(
    combinations: &[(String, Vec<Complex<f64>>)],
    period: f64,
    path: &std::path::Path,
) -> Result<(), PlotError> {
    let fail = |e: &dyn std::fmt::Display| PlotError::at(path, e);
    let root = SVGBackend::new(path, (640, 640)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(&e))?;
    let reach = combinations
        .iter()
        .flat_map(|(_, values)| values.iter().map(|z| z.norm()))
        .fold(1.0_f64, f64::max)
        * 1.1;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!("multipliers of the sampled loop at T = {period} s"),
            ("sans-serif", 18),
        )
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(-reach..reach, -reach..reach)
        .map_err(|e| fail(&e))?;
    chart
        .configure_mesh()
        .x_desc("real part")
        .y_desc("imaginary part")
        .light_line_style(LIGHT_GRID)
        .bold_line_style(BOLD_GRID)
        .draw()
        .map_err(|e| fail(&e))?;
    let circle = (0..=360).map(|d| {
        let a = (d as f64).to_radians();
        (a.cos(), a.sin())
    });
    chart
        .draw_series(LineSeries::new(circle, BLACK.stroke_width(1)))
        .map_err(|e| fail(&e))?
        .label("unit circle")
        .legend(legend_line(BLACK.stroke_width(1)));
    for (k, (name, values)) in combinations.iter().enumerate() {
        let color = line_color(k);
        chart
            .draw_series(
                values
                    .iter()
                    .filter(|z| z.norm() > 1e-9)
                    .map(|z| Cross::new((z.re, z.im), 5, color.stroke_width(2))),
            )
            .map_err(|e| fail(&e))?
            .label(name.as_str())
            .legend(move |(x, y)| Cross::new((x + 12, y), 5, color.stroke_width(2)));
    }
    draw_legend(&mut chart, 13).map_err(|e| fail(&e))?;
    root.present().map_err(|e| fail(&e))
}
