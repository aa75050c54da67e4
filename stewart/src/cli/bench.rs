//! `stewart bench SCENE`: times the generated kernels of a compiled scene against the reference
//! assembler (see [`crate::bench`]), as a table or (with `--json`) JSON.

use std::process::ExitCode;
use std::time::Duration;

use super::{load_scene, print_json, CliError};
use crate::bench::compare;
use runtime::generated_model::GeneratedModel;
use runtime::reference::ReferenceModel;

/// Arguments of `stewart bench`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Scene file, or the name of a scene in model-spec/scenes/; it must be compiled in (shipped, or
    /// listed in STEWART_SCENES at build time).
    scene: String,
    /// Total time to spend measuring, s.
    #[arg(long, default_value_t = 5.0)]
    seconds: f64,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
}

/// Runs `stewart bench`.
pub fn run(args: &Args) -> Result<ExitCode, CliError> {
    let scene = load_scene(&args.scene)?;
    let generated = GeneratedModel::find(&scene.name).ok_or_else(|| {
        let compiled: Vec<&str> = GeneratedModel::scene_names().collect();
        CliError::Input(format!(
            "scene `{}` is not compiled in (compiled: {}); add its file to STEWART_SCENES and rebuild",
            scene.name,
            compiled.join(", ")
        ))
    })?;
    let budget = Duration::try_from_secs_f64(args.seconds)
        .map_err(|e| CliError::Input(format!("--seconds {}: {e}", args.seconds)))?;
    let reference = ReferenceModel::new(&scene);
    let report = compare(
        &generated,
        &reference,
        &scene.initial_coordinates(),
        generated.kernels().op_counts,
        budget,
    );
    if args.json {
        print_json(&report)?;
    } else {
        print!("{report}");
    }
    Ok(ExitCode::SUCCESS)
}
