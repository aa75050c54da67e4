//! `stewart bench SCENE`: times the generated kernels of a compiled scene against the reference
//! assembler (see [`crate::bench`]); writes `bench.md` and `bench.json` to the output directory
//! (default `out/<scene>/bench/`) and prints a table or (with `--json`) the JSON.

use std::path::PathBuf;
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
    /// Output directory (default out/<scene>/bench/).
    #[arg(long)]
    out: Option<PathBuf>,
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
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(&scene.name).join("bench"));
    let io = |path: PathBuf| move |source| CliError::Io { path, source };
    std::fs::create_dir_all(&dir).map_err(io(dir.clone()))?;
    let md = dir.join("bench.md");
    std::fs::write(&md, report.markdown()).map_err(io(md.clone()))?;
    let json = serde_json::to_string_pretty(&report).map_err(CliError::JsonOutput)?;
    let json_path = dir.join("bench.json");
    std::fs::write(&json_path, json + "\n").map_err(io(json_path.clone()))?;
    if args.json {
        print_json(&report)?;
    } else {
        print!("{report}");
        println!("wrote {} and {}", md.display(), json_path.display());
    }
    Ok(ExitCode::SUCCESS)
}
