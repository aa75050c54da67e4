//! `stewart bench SCENE`: times the generated kernels of a compiled scene against the reference
//! assembler (see [`crate::bench`]), or with `--runs` whole runs (see [`crate::bench::runs`]), as a
//! table or (with `--json`) JSON; with `--out DIR`, also into `DIR/bench.{md,json}` or
//! `DIR/bench-runs.{md,json}`. Both print the load average they ran under.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use super::{choose_model, load_scene, note_reference, CliError};
use crate::bench::compare;
use crate::bench::runs::{self, RunsOptions};
use runtime::model_choice::SceneModels;

/// Arguments of `stewart bench`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Scene file, or the name of a scene in model-spec/scenes/; compiled in (shipped, or listed in
    /// STEWART_SCENES at build time), else its reference model is timed alone.
    scene: String,
    /// Total time to spend measuring the kernels, s.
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
    /// Also write the report into this directory (bench.md and bench.json, or with --runs
    /// bench-runs.md and bench-runs.json), e.g. docs/evidence.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
}

/// Runs `stewart bench`.
pub fn run(args: &Args) -> Result<ExitCode, CliError> {
    let scene = load_scene(&args.scene)?;
    let models = SceneModels::of(&scene);
    let (json, markdown, console, stem) = if args.runs {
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
            &scene,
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
        let json = serde_json::to_string_pretty(&report).map_err(CliError::JsonOutput)?;
        let markdown = report.markdown();
        (json, markdown.clone(), markdown, "bench-runs")
    } else {
        let budget = Duration::try_from_secs_f64(args.seconds)
            .map_err(|e| CliError::Input(format!("--seconds {}: {e}", args.seconds)))?;
        note_reference(&models, "timing the reference model alone");
        let report = compare(&models, &scene.initial_coordinates(), budget);
        let json = serde_json::to_string_pretty(&report).map_err(CliError::JsonOutput)?;
        let console = report.to_string();
        (json, format!("```text\n{console}```\n"), console, "bench")
    };
    if let Some(dir) = &args.out {
        let io = |path: &PathBuf| {
            let path = path.clone();
            move |source| CliError::Io { path, source }
        };
        std::fs::create_dir_all(dir).map_err(io(dir))?;
        for (ext, text) in [("md", &markdown), ("json", &json)] {
            let path = dir.join(format!("{stem}.{ext}"));
            std::fs::write(&path, text).map_err(io(&path))?;
        }
    }
    if args.json {
        super::print_text(&(json + "\n"))?;
    } else {
        print!("{console}");
    }
    Ok(ExitCode::SUCCESS)
}
