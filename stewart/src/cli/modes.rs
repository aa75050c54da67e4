//! `stewart modes SCENE`: the modes of one of the scene's runs at its operating point
//! ([`runtime::linear::modes`]): frequency, damping ratio and shape, sorted by natural frequency,
//! the idle freedoms named as such. With `--out DIR`, also writes the table to `DIR/modes.md`.

use std::process::ExitCode;

use serde::Serialize;

use super::linearize::linearized_run;
use super::{io_error, load_scene, print_json, print_text, CliError};
use runtime::linear::modes::modes;
use runtime::model_choice::SceneModels;

/// Arguments of `stewart modes`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Scene file, or the name of a scene in model-spec/scenes/ (e.g. fast-cabin).
    scene: String,
    /// The run whose operating point and loads to use (default: the scene's first default run).
    #[arg(long)]
    run: Option<String>,
    /// Also write the table to DIR/modes.md.
    #[arg(long)]
    out: Option<std::path::PathBuf>,
    /// Print machine-readable JSON instead of the table.
    #[arg(long)]
    json: bool,
}

/// One mode in `--json`; the key names are stable.
#[derive(Debug, Serialize)]
struct ModeJson {
    /// Eigenvalue `s` (rad/s): real and imaginary parts.
    eigenvalue: [f64; 2],
    /// `Im s / 2π`, Hz.
    frequency: f64,
    /// `|s| / 2π`, Hz.
    natural_frequency: f64,
    damping_ratio: f64,
    idle: bool,
    /// Shares of the kinetic energy of at least 5 %: `[name, share]`.
    shape: Vec<(String, f64)>,
    /// The shape as text.
    description: String,
}

/// What `stewart modes --json` prints.
#[derive(Debug, Serialize)]
struct ModesJson {
    scene: String,
    run: String,
    modes: Vec<ModeJson>,
}

/// Runs `stewart modes`.
pub fn run(args: &Args) -> Result<ExitCode, CliError> {
    let scene = load_scene(&args.scene)?;
    let models = SceneModels::of(&scene);
    let model = models.reference();
    let (run, _, linear) = linearized_run(model, &scene, args.run.as_deref())?;
    let mass = linear.mass_matrix(model)?;
    let found = modes(&linear, &mass)?;
    let report = ModesJson {
        scene: scene.name.clone(),
        run: run.name.clone(),
        modes: found
            .iter()
            .map(|m| ModeJson {
                eigenvalue: [m.eigenvalue.re, m.eigenvalue.im],
                frequency: m.frequency,
                natural_frequency: m.natural_frequency,
                damping_ratio: m.damping_ratio,
                idle: m.idle,
                shape: m.shape().iter().map(|(n, s)| (n.to_string(), *s)).collect(),
                description: m.describe(),
            })
            .collect(),
    };
    let table = markdown(&report);
    if let Some(dir) = &args.out {
        std::fs::create_dir_all(dir).map_err(io_error(dir))?;
        std::fs::write(dir.join("modes.md"), &table).map_err(io_error(&dir.join("modes.md")))?;
    }
    if args.json {
        print_json(&report)?;
    } else {
        print_text(&table)?;
    }
    Ok(ExitCode::SUCCESS)
}

/// The modes table in markdown.
fn markdown(report: &ModesJson) -> String {
    let mut text = format!(
        "Modes of {} / {} (frequency of the damped oscillation, damping ratio, shares of the \
         kinetic energy of at least 5 %):\n\n",
        report.scene, report.run
    );
    text.push_str("| frequency (Hz) | damping ratio | shape |\n|---:|---:|---|\n");
    for m in report.modes.iter().filter(|m| !m.idle) {
        text.push_str(&format!(
            "| {:.4} | {:.4} | {} |\n",
            m.frequency, m.damping_ratio, m.description
        ));
    }
    let idle: std::collections::BTreeSet<&str> = report
        .modes
        .iter()
        .filter(|m| m.idle)
        .flat_map(|m| m.shape.iter().map(|(n, _)| n.as_str()))
        .collect();
    if !idle.is_empty() {
        let count = report.modes.iter().filter(|m| m.idle).count();
        text.push_str(&format!(
            "\nIdle (eigenvalue 0, nothing restores or damps them; {count} modes): {}.\n",
            idle.into_iter().collect::<Vec<_>>().join(", ")
        ));
    }
    text
}
