//! `stewart response SCENE`: the transmissibility from the wind force to the base's and the
//! platform's displacement ([`runtime::linear::response`]) over a range of frequencies, for three
//! loops: open (a run without control, by default `wind-locked`: the legs locked), closed in the
//! PD law's continuous-time limit, and the sampled loop at its sampling instants (the run's
//! period, or `--period`). Writes `response.csv` (every displacement against every wind axis),
//! `response.md` (the diagonal, X to X, Y to Y, Z to Z, at a few frequencies), `response.json` and
//! one Bode magnitude plot per wind axis, `response-x.svg` … `response-z.svg` (base and platform
//! side by side), to the output directory (default `out/<scene>/response/`).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use model_spec::settings::ControllerSpec;
use serde::Serialize;

use super::{io_error, load_scene, print_json, print_text, CliError};
use crate::evidence::plot::{log_log, LogPanel};
use runtime::linear::linearize::linearize;
use runtime::linear::response::{
    continuous_loop, log_frequencies, open_loop, sampled_loop, Transmissibility, DISPLACEMENTS,
};
use runtime::linear::sampled::LoopParts;
use runtime::linear::trim::closed_loop_trim;
use runtime::linear::{operating_point, wind_body};
use runtime::model_choice::SceneModels;

/// The frequencies of `response.md`, Hz.
const TABLE_FREQUENCIES: [f64; 6] = [0.01, 0.05, 0.1, 0.2, 0.5, 1.0];
/// The wind's axes.
const AXES: [&str; 3] = ["x", "y", "z"];

/// Arguments of `stewart response`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Scene file, or the name of a scene in model-spec/scenes/ (e.g. fast-cabin).
    scene: String,
    /// The run whose controller and loads close the loop (its wind by its mean force).
    #[arg(long, default_value = "wind-fast")]
    run: String,
    /// The run of the open loop (without control; on its own scene when it names one).
    #[arg(long, default_value = "wind-locked")]
    open_loop: String,
    /// The sampled loop's period, s (default: the run's).
    #[arg(long)]
    period: Option<f64>,
    /// The range of frequencies, Hz, as LOW..HIGH.
    #[arg(long, default_value = "0.005..2")]
    frequencies: String,
    /// Number of frequencies in the range (evenly spaced in logarithm).
    #[arg(long, default_value_t = 80)]
    points: usize,
    /// Output directory (default out/<scene>/response/).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print response.json instead of the table.
    #[arg(long)]
    json: bool,
}

/// One loop's transmissibility.
#[derive(Debug, Serialize)]
struct LoopJson {
    /// `open`, `continuous` or `sampled`.
    r#loop: &'static str,
    /// What it is, in words.
    label: String,
    /// Per frequency, `|H|` in m/N: per displacement (`displacements`) per wind axis (X, Y, Z).
    magnitude: Vec<Vec<Vec<f64>>>,
}

/// What `response.json` holds; the key names are stable.
#[derive(Debug, Serialize)]
struct ResponseJson {
    scene: String,
    run: String,
    open_loop_run: String,
    /// The sampled loop's period and lag, s.
    period: f64,
    lag: f64,
    /// Hz.
    frequencies: Vec<f64>,
    displacements: Vec<&'static str>,
    loops: Vec<LoopJson>,
}

/// Runs `stewart response`.
pub fn run(args: &Args) -> Result<ExitCode, CliError> {
    let [low, high] = super::positive_range("--frequencies", "Hz", &args.frequencies)?;
    if args.points < 2 {
        return Err(CliError::Input("--points must be at least 2".into()));
    }
    let frequencies = log_frequencies(low, high, args.points);
    let scene = load_scene(&args.scene)?;
    let run = scene.run(&args.run)?.clone();
    let Some(spec) = run.controller.clone() else {
        return Err(CliError::Input(format!(
            "run {} has no controller",
            run.name
        )));
    };
    let period = args.period.unwrap_or(spec.period);
    if !(period > 0.0 && period.is_finite()) {
        return Err(CliError::Input(format!("--period {period}: must be > 0")));
    }
    let sampled_spec = ControllerSpec {
        period,
        lag: spec.lag.min(period),
        ..spec.clone()
    };

    // open loop: the run without control, on its own scene
    let open_run = scene.run(&args.open_loop)?.clone();
    if open_run.controller.is_some() {
        return Err(CliError::Input(format!(
            "--open-loop {}: the run has a controller",
            open_run.name
        )));
    }
    let plant = match &open_run.scene {
        Some(name) => load_scene(name)?,
        None => scene.clone(),
    };
    let plant_models = SceneModels::of(&plant);
    let plant_model = plant_models.reference();
    let open_point = operating_point(plant_model, &plant, &open_run)?;
    let open_linear = linearize(
        plant_model,
        &plant,
        &open_point,
        wind_body(&scene, &open_run),
    )?;
    let open = open_loop(&open_linear, &frequencies)?;

    // closed loop about the controller's equilibrium under the mean wind
    let models = SceneModels::of(&scene);
    let model = models.reference();
    let point = closed_loop_trim(model, &scene, &run)?;
    let linear = linearize(model, &scene, &point, wind_body(&scene, &run))?;
    let parts = LoopParts::new(&linear, &scene)?;
    let continuous = continuous_loop(&linear, &parts, &spec, &frequencies)?;
    let sampled = sampled_loop(&linear, &parts, &sampled_spec, &frequencies)?;

    let loops = [
        (
            "open",
            format!("open loop ({}: {})", open_run.name, plant.name),
            &open,
        ),
        (
            "continuous",
            format!("closed loop, continuous PD ({})", run.name),
            &continuous,
        ),
        (
            "sampled",
            format!(
                "closed loop sampled at T = {period} s, lag {} s",
                sampled_spec.lag
            ),
            &sampled,
        ),
    ];
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(&scene.name).join("response"));
    std::fs::create_dir_all(&dir).map_err(io_error(&dir))?;
    write(&dir, "response.csv", &csv(&loops))?;
    let table = markdown(&scene.name, &run.name, &loops);
    write(&dir, "response.md", &table)?;
    for (axis, name) in AXES.iter().enumerate() {
        plot(&dir.join(format!("response-{name}.svg")), axis, &loops)?;
    }
    let json = ResponseJson {
        scene: scene.name.clone(),
        run: run.name.clone(),
        open_loop_run: open_run.name.clone(),
        period,
        lag: sampled_spec.lag,
        frequencies: frequencies.clone(),
        displacements: DISPLACEMENTS.to_vec(),
        loops: loops
            .iter()
            .map(|(key, label, t)| LoopJson {
                r#loop: key,
                label: label.clone(),
                magnitude: t
                    .magnitude
                    .iter()
                    .map(|m| m.row_iter().map(|r| r.iter().copied().collect()).collect())
                    .collect(),
            })
            .collect(),
    };
    let text = serde_json::to_string_pretty(&json).map_err(CliError::JsonOutput)?;
    write(&dir, "response.json", &(text + "\n"))?;
    if args.json {
        print_json(&json)?;
    } else {
        print_text(&format!(
            "{table}\nwrote {}/response.csv, response.md, response.json, response-x.svg … \
             response-z.svg\n",
            dir.display()
        ))?;
    }
    Ok(ExitCode::SUCCESS)
}

/// Writes `name` into `dir`.
fn write(dir: &Path, name: &str, text: &str) -> Result<(), CliError> {
    let path = dir.join(name);
    std::fs::write(&path, text).map_err(io_error(&path))
}

/// The loops of a response: key, label, transmissibility.
type Loops<'a> = [(&'static str, String, &'a Transmissibility); 3];

/// `response.csv`: the frequency, then `LOOP:DISPLACEMENT/wind.AXIS` in m/N.
fn csv(loops: &Loops) -> String {
    let mut header = vec!["frequency_hz".to_string()];
    for (key, _, _) in loops {
        for output in DISPLACEMENTS {
            for axis in AXES {
                header.push(format!("{key}:{output}/wind.{axis}"));
            }
        }
    }
    let mut out = header.join(",") + "\n";
    for (i, f) in loops[0].2.frequencies.iter().enumerate() {
        let mut cells = vec![format!("{f:e}")];
        for (_, _, t) in loops {
            for r in 0..DISPLACEMENTS.len() {
                for a in 0..AXES.len() {
                    cells.push(format!("{:e}", t.magnitude[i][(r, a)]));
                }
            }
        }
        out.push_str(&cells.join(","));
        out.push('\n');
    }
    out
}

/// The magnitude of `t` at `f` (Hz), interpolated in logarithm between its frequencies.
fn at(t: &Transmissibility, output: usize, axis: usize, f: f64) -> f64 {
    let fs = &t.frequencies;
    let k = fs.partition_point(|&g| g < f).clamp(1, fs.len() - 1);
    let (f0, f1) = (fs[k - 1].ln(), fs[k].ln());
    let (h0, h1) = (
        t.magnitude[k - 1][(output, axis)].ln(),
        t.magnitude[k][(output, axis)].ln(),
    );
    let s = ((f.ln() - f0) / (f1 - f0)).clamp(0.0, 1.0);
    (h0 + s * (h1 - h0)).exp()
}

/// `response.md`: per loop and displacement along the wind's axis, `|H|` at a few frequencies.
fn markdown(scene: &str, run: &str, loops: &Loops) -> String {
    let mut s = format!(
        "Transmissibility of {scene} from the wind force to the displacement along the same axis \
         (m per N; closed loop: run {run}):\n\n| loop | displacement |"
    );
    for f in TABLE_FREQUENCIES {
        let _ = write!(s, " {f} Hz |");
    }
    s.push_str("\n|---|---|");
    s.push_str(&"---:|".repeat(TABLE_FREQUENCIES.len()));
    s.push('\n');
    for (_, label, t) in loops {
        for (r, output) in DISPLACEMENTS.iter().enumerate() {
            let _ = write!(s, "| {label} | {output} |");
            for f in TABLE_FREQUENCIES {
                let _ = write!(s, " {:.2e} |", at(t, r, r % 3, f));
            }
            s.push('\n');
        }
    }
    s
}

/// The Bode magnitude plot of every loop for the wind along `axis`: base and platform panels.
fn plot(path: &Path, axis: usize, loops: &Loops) -> Result<(), CliError> {
    let name = ["X", "Y", "Z"][axis];
    let panels: Vec<LogPanel> = ["base", "platform"]
        .iter()
        .enumerate()
        .map(|(b, body)| LogPanel {
            title: format!("{body} {name}"),
            x_label: "frequency (Hz)".to_string(),
            y_label: format!("|{body} {name} / wind {name}| (m/N)"),
            lines: loops
                .iter()
                .map(|(_, label, t)| {
                    let curve = t.curve(3 * b + axis, axis);
                    (
                        label.clone(),
                        t.frequencies.iter().copied().zip(curve).collect(),
                    )
                })
                .collect(),
        })
        .collect();
    log_log(
        path,
        &format!("Transmissibility from the wind force along {name}"),
        &panels,
    )?;
    Ok(())
}
