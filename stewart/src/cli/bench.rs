//! `stewart bench SCENE`: times the generated kernels of a compiled scene against the reference
//! assembler (see [`crate::bench`]), as a table or (with `--json`) JSON.

use std::process::ExitCode;
use std::time::Duration;

use super::{load_scene, note_reference, print_json, CliError};
use crate::bench::compare;
use runtime::model_choice::SceneModels;

/// Arguments of `stewart bench`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Scene file, or the name of a scene in model-spec/scenes/; compiled in (shipped, or listed in
    /// STEWART_SCENES at build time), else its reference model is timed alone.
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
    let budget = Duration::try_from_secs_f64(args.seconds)
        .map_err(|e| CliError::Input(format!("--seconds {}: {e}", args.seconds)))?;
    let models = SceneModels::of(&scene);
    note_reference(&models, "timing the reference model alone");
    let report = compare(&models, &scene.initial_coordinates(), budget);
    if args.json {
        print_json(&report)?;
    } else {
        print!("{report}");
    }
    Ok(ExitCode::SUCCESS)
}
