//! `stewart bench SCENE`: times the generated kernels of a compiled scene against the reference
//! assembler (see [`crate::bench`]) and writes `bench.md` and `bench.json`, or with `--runs`
//! times whole runs (see [`crate::evidence::runs`]) and writes `bench-runs.md` and
//! `bench-runs.json`, to the output directory (default `out/<scene>/bench/`); prints a table or
//! (with `--json`) the JSON.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use model_spec::Scene;

use super::{choose_model, io_error, load_scene, note_reference, print_json, CliError};
use crate::bench::compare;
use crate::evidence::runs::{self, RunsOptions};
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
    /// Time whole runs instead of kernels: each with DOPRI5, Adams and RK4, projection and
    /// partitioning, set-up, simulation and output apart, with its error against a tight solution.
    #[arg(long)]
    runs: bool,
    /// With --runs: this run (repeatable; default: the scene's runs marked `bench`, else its
    /// default runs).
    #[arg(long, requires = "runs")]
    run: Vec<String>,
    /// With --runs: end time instead of each run's, s.
    #[arg(long, requires = "runs")]
    t_end: Option<f64>,
    /// With --runs: largest step of the integrators, s (default: the simulation settings').
    #[arg(long, requires = "runs")]
    max_step: Option<f64>,
    /// With --runs: timed runs per setting, the times their medians.
    #[arg(long, requires = "runs", default_value_t = 3)]
    repeats: usize,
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
    if args.runs {
        return run_runs(&scene, args);
    }
    let budget = Duration::try_from_secs_f64(args.seconds)
        .map_err(|e| CliError::Input(format!("--seconds {}: {e}", args.seconds)))?;
    let models = SceneModels::of(&scene);
    note_reference(&models, "timing the reference model alone");
    let report = compare(&models, &scene.initial_coordinates(), budget);
    let (md, json_path) = write_files(&scene, args, "bench", &report.markdown(), &report)?;
    if args.json {
        print_json(&report)?;
    } else {
        print!("{report}");
        println!("wrote {} and {}", md.display(), json_path.display());
    }
    Ok(ExitCode::SUCCESS)
}

/// Writes `STEM.md` and `STEM.json` to the output directory; returns their paths.
fn write_files(
    scene: &Scene,
    args: &Args,
    stem: &str,
    markdown: &str,
    report: &impl serde::Serialize,
) -> Result<(PathBuf, PathBuf), CliError> {
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(&scene.name).join("bench"));
    std::fs::create_dir_all(&dir).map_err(io_error(&dir))?;
    let md = dir.join(format!("{stem}.md"));
    std::fs::write(&md, markdown).map_err(io_error(&md))?;
    let json = serde_json::to_string_pretty(report).map_err(CliError::JsonOutput)?;
    let json_path = dir.join(format!("{stem}.json"));
    std::fs::write(&json_path, json + "\n").map_err(io_error(&json_path))?;
    Ok((md, json_path))
}

/// Runs `stewart bench --runs`.
fn run_runs(scene: &Scene, args: &Args) -> Result<ExitCode, CliError> {
    let models = SceneModels::of(scene);
    let (model, kind) = choose_model(&models, None)?;
    let runs = if args.run.is_empty() {
        scene.bench_runs().iter().map(|r| r.name.clone()).collect()
    } else {
        args.run.clone()
    };
    let options = RunsOptions {
        runs,
        t_end: args.t_end,
        max_step: args.max_step,
        repeats: args.repeats,
    };
    let quiet = args.json;
    let report = runs::measure(
        scene,
        model,
        kind.name(),
        &options,
        &runs::scratch_dir(),
        &mut |t| {
            if !quiet {
                eprintln!(
                    "{} {} {}: {:.1} ms, {} evaluations",
                    t.run, t.method, t.handling, t.simulate_ms, t.evaluations
                );
            }
        },
    )?;
    let markdown = report.markdown();
    let (md, json_path) = write_files(scene, args, "bench-runs", &markdown, &report)?;
    if args.json {
        print_json(&report)?;
    } else {
        print!("{markdown}");
        println!("wrote {} and {}", md.display(), json_path.display());
    }
    Ok(ExitCode::SUCCESS)
}
