//! `stewart linearize SCENE`: the linear model `ẋ = A x + B u + E w`, `y = C x + D u` of one of the
//! scene's runs at its operating point ([`runtime::linear`]); writes `A.csv` … `E.csv` (plain
//! comma-separated numbers, for `numpy.loadtxt(…, delimiter=",")` or MATLAB's `readmatrix`) and
//! `linear.json` (the matrices with the names of their rows and columns, and the operating point)
//! to the output directory (default `out/<scene>/linear/<run>/`).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use model_spec::settings::Run;
use model_spec::Scene;
use nalgebra::DMatrix;
use serde::Serialize;

use super::{choose_model, io_error, load_scene, model_arg, print_json, print_text, CliError};
use runtime::linear::linearize::{linearize, LinearModel};
use runtime::linear::trim::{default_run, OperatingPoint};
use runtime::linear::{operating_point, wind_body};
use runtime::model::Model;
use runtime::model_choice::{ModelKind, SceneModels};

/// Arguments of `stewart linearize`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Scene file, or the name of a scene in model-spec/scenes/ (e.g. fast-cabin).
    scene: String,
    /// The run whose operating point and loads to use (default: the scene's first default run).
    #[arg(long)]
    run: Option<String>,
    /// Output directory (default out/<scene>/linear/<run>/).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print linear.json instead of the summary.
    #[arg(long)]
    json: bool,
    /// The model: `generated` takes A, B, E from the scene's generated derivatives, `reference`
    /// by central differences of the reference model (default: generated when compiled in).
    #[arg(long, value_parser = model_arg())]
    model: Option<ModelKind>,
}

/// What `linear.json` holds; the key names are stable.
#[derive(Debug, Serialize)]
struct LinearJson<'a> {
    scene: &'a str,
    run: &'a str,
    /// Where A, B and E come from: `generated derivatives` or `central differences`.
    derivation: &'static str,
    /// Names of `x`, `u`, `w`, `y`.
    states: &'a [String],
    inputs: &'a [String],
    disturbances: &'a [String],
    outputs: &'a [String],
    /// Row-major matrices.
    a: Vec<Vec<f64>>,
    b: Vec<Vec<f64>>,
    c: Vec<Vec<f64>>,
    d: Vec<Vec<f64>>,
    e: Vec<Vec<f64>>,
    /// The operating point: coordinates (7 per body), actuator forces (N), largest acceleration
    /// left (m/s², rad/s²).
    q: &'a [f64],
    u: &'a [f64],
    residual: f64,
}

fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    m.row_iter().map(|r| r.iter().copied().collect()).collect()
}

/// The CSV text of `m`: one line per row, full precision.
fn csv(m: &DMatrix<f64>) -> String {
    let mut out = String::new();
    for row in m.row_iter() {
        let cells: Vec<String> = row.iter().map(|v| format!("{v:e}")).collect();
        out.push_str(&cells.join(","));
        out.push('\n');
    }
    out
}

/// Writes `name` into `dir`.
fn write(dir: &Path, name: &str, text: &str) -> Result<(), CliError> {
    let path = dir.join(name);
    std::fs::write(&path, text).map_err(io_error(&path))
}

/// The run `name` of `scene` (default: its first default run), its operating point and the linear
/// model about it on `model`: what `stewart linearize` and `stewart modes` analyse.
pub(super) fn linearized_run(
    model: &dyn Model,
    scene: &Scene,
    name: Option<&str>,
) -> Result<(Run, OperatingPoint, LinearModel), CliError> {
    let run = match name {
        Some(name) => scene.run(name)?.clone(),
        None => default_run(scene),
    };
    let point = operating_point(model, scene, &run)?;
    let linear = linearize(model, scene, &point, wind_body(scene, &run))?;
    Ok((run, point, linear))
}

/// Runs `stewart linearize`.
pub fn run(args: &Args) -> Result<ExitCode, CliError> {
    let scene = load_scene(&args.scene)?;
    let models = SceneModels::of(&scene);
    let (model, _) = choose_model(&models, args.model)?;
    let (run, point, linear) = linearized_run(model, &scene, args.run.as_deref())?;
    let dir = args.out.clone().unwrap_or_else(|| {
        PathBuf::from("out")
            .join(&scene.name)
            .join("linear")
            .join(&run.name)
    });
    std::fs::create_dir_all(&dir).map_err(io_error(&dir))?;
    let json = to_json(&linear, &scene.name, &run.name);
    for (name, m) in [
        ("A", &linear.a),
        ("B", &linear.b),
        ("C", &linear.c),
        ("D", &linear.d),
        ("E", &linear.e),
    ] {
        write(&dir, &format!("{name}.csv"), &csv(m))?;
    }
    let text = serde_json::to_string_pretty(&json).map_err(CliError::JsonOutput)?;
    write(&dir, "linear.json", &(text + "\n"))?;
    if args.json {
        print_json(&json)?;
    } else {
        print_text(&format!(
            "{} / {}: {} states ({}), {} inputs, {} disturbances, {} outputs; \
             operating point residual {:.1e}; A, B, E from {}\nwrote {}/A.csv … E.csv, linear.json\n",
            scene.name,
            run.name,
            linear.states.len(),
            linear.coordinates.names().join(" "),
            linear.inputs.len(),
            linear.disturbances.len(),
            linear.outputs.len(),
            point.residual,
            linear.derivation.name(),
            dir.display()
        ))?;
    }
    Ok(ExitCode::SUCCESS)
}

/// The JSON form of `linear`.
fn to_json<'a>(linear: &'a LinearModel, scene: &'a str, run: &'a str) -> LinearJson<'a> {
    LinearJson {
        scene,
        run,
        derivation: linear.derivation.name(),
        states: &linear.states,
        inputs: &linear.inputs,
        disturbances: &linear.disturbances,
        outputs: &linear.outputs,
        a: rows(&linear.a),
        b: rows(&linear.b),
        c: rows(&linear.c),
        d: rows(&linear.d),
        e: rows(&linear.e),
        q: &linear.point.q,
        u: &linear.point.u,
        residual: linear.point.residual,
    }
}
