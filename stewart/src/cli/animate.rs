//! `stewart animate DIR`: writes `DIR/animation.html`, the 3D animation of the run in `DIR` (its
//! `trajectory.csv` and `summary.json`), one page that opens from the file with no network.

use std::path::PathBuf;
use std::process::ExitCode;

use super::{load_scene, open_hint, CliError};
use crate::animation::{write_animation, AnimationOptions, DEFAULT_FPS};
use crate::report::read_summary;

/// Arguments of `stewart animate`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Output directory of a run (holding trajectory.csv, and summary.json unless --scene is
    /// given).
    dir: PathBuf,
    /// The scene the run is of (file, or name in model-spec/scenes/); default: the one
    /// summary.json names.
    #[arg(long)]
    scene: Option<String>,
    /// Frames per second of the embedded trajectory.
    #[arg(long, default_value_t = DEFAULT_FPS)]
    fps: f64,
    /// Magnification of displacements about the initial pose (1 = true scale; default: chosen
    /// so that the largest motion shows as a tenth of the mechanism's size).
    #[arg(long)]
    magnify: Option<f64>,
}

/// Runs `stewart animate`.
pub fn run(args: &Args) -> Result<ExitCode, CliError> {
    let summary = read_summary(&args.dir.join("summary.json"))?;
    let named = |key: &str| summary.as_ref()?.get(key)?.as_str().map(str::to_string);
    let scene_name = args
        .scene
        .clone()
        .or_else(|| named("scene"))
        .ok_or_else(|| {
            CliError::Input(format!(
                "{} names no scene: give --scene",
                args.dir.join("summary.json").display()
            ))
        })?;
    let scene_of_runs = load_scene(&scene_name)?;
    let run = named("run").and_then(|name| scene_of_runs.run(&name).ok());
    // a run may be simulated on a variant of its scene (e.g. the legs locked)
    let variant = match run.and_then(|r| r.scene.as_ref()) {
        Some(name) => Some(load_scene(name)?),
        None => None,
    };
    let options = AnimationOptions {
        fps: args.fps,
        magnify: args.magnify,
    };
    let path = write_animation(
        &args.dir,
        variant.as_ref().unwrap_or(&scene_of_runs),
        run,
        &options,
    )?;
    println!("wrote {}", path.display());
    println!("{}", open_hint(&path));
    Ok(ExitCode::SUCCESS)
}
