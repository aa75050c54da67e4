//! `stewart study [SWEEP]`: the controller's stability study ([`crate::study`]): runs the sweep
//! (default the shipped `model-spec/sweeps/study.toml`) as `stewart sweep` does, into the output
//! directory (default `out/<scene>/study/`, where a rerun resumes), then writes `study.md`,
//! `study-summary.md` (the README's fragment), `study.svg` and `study.json` there and prints the
//! markdown (or, with `--json`, the JSON).

use std::path::PathBuf;
use std::process::ExitCode;

use model_spec::sweep::Shard;

use super::sweep::{load_sweep, run_sweep};
use super::{io_error, print_json, CliError};
use crate::conditions::Conditions;
use crate::study::Study;
use crate::sweep::merge;

/// Arguments of `stewart study`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The study's sweep file, or the name of a sweep in model-spec/sweeps/.
    #[arg(default_value = "study")]
    sweep: String,
    /// Output directory (default out/<scene>/study/).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Cases run at once (default: every core).
    #[arg(long)]
    jobs: Option<usize>,
    /// Print the study as JSON instead of markdown.
    #[arg(long)]
    json: bool,
}

/// Runs `stewart study`.
pub fn run(args: &Args) -> Result<ExitCode, CliError> {
    let sweep = load_sweep(&args.sweep)?;
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(&sweep.scene.name).join("study"));
    let conditions = Conditions::start();
    let jobs = args.jobs.unwrap_or(0);
    let ran = run_sweep(&sweep, &dir, Shard::WHOLE, jobs, args.json)?.ran;
    let merged = merge(&dir)?;
    let conditions = (ran > 0).then(|| conditions.finish());
    let study = Study::from_results(&sweep, &merged.results, conditions)
        .map_err(|e| CliError::Input(format!("{}: {e}", sweep.file.display())))?;
    let markdown = study.markdown();
    std::fs::write(dir.join("study.md"), &markdown).map_err(io_error(&dir.join("study.md")))?;
    let summary = dir.join("study-summary.md");
    std::fs::write(&summary, study.summary()).map_err(io_error(&summary))?;
    let json = serde_json::to_string_pretty(&study).map_err(CliError::JsonOutput)?;
    std::fs::write(dir.join("study.json"), json + "\n")
        .map_err(io_error(&dir.join("study.json")))?;
    study.plot(&dir.join("study.svg"))?;
    if args.json {
        print_json(&study)?;
    } else {
        println!("{markdown}");
        println!(
            "wrote {}/study.md, study-summary.md, study.svg, study.json",
            dir.display()
        );
    }
    Ok(ExitCode::SUCCESS)
}
