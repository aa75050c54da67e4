//! `stewart stress`: the stiff and extreme cases of [`crate::evidence::stress`] with every
//! integrator; writes `stress.md` and `stress.json` to the output directory (default `out/stress/`).

use std::path::PathBuf;
use std::process::ExitCode;

use super::{io_error, print_json, CliError};
use crate::evidence::stress::{run_suite, StressOptions, SuiteProgress};

/// Arguments of `stewart stress`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Only these cases (stiff-cables, stiff-servo, light-legs, near-singular, long, storm,
    /// conservative); all by default.
    #[arg(long, value_delimiter = ',')]
    cases: Vec<String>,
    /// Simulated time per run, s, for the cases that set none (storm and long set theirs;
    /// default: the suite's window).
    #[arg(long)]
    t_end: Option<f64>,
    /// Wall-time budget per run, s, for the cases that set none (long sets its own; default:
    /// the suite's).
    #[arg(long)]
    max_wall: Option<f64>,
    /// Budget of right-hand-side evaluations per run (default: the suite's).
    #[arg(long)]
    max_evaluations: Option<usize>,
    /// Output directory (default out/stress/).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print the report as JSON.
    #[arg(long)]
    json: bool,
}

/// Runs `stewart stress`.
pub fn run(args: &Args) -> Result<ExitCode, CliError> {
    let suite = StressOptions::default();
    let options = StressOptions {
        t_end: args.t_end.unwrap_or(suite.t_end),
        max_wall_s: args.max_wall.unwrap_or(suite.max_wall_s),
        max_evaluations: args.max_evaluations.unwrap_or(suite.max_evaluations),
        cases: args.cases.clone(),
        ..suite
    };
    let quiet = args.json;
    let report = run_suite(&options, &mut |progress| match progress {
        SuiteProgress::Case { case, note, .. } => {
            if let Some(why) = note {
                eprintln!("note: {}: {why}; using the reference model", case.name);
            }
        }
        SuiteProgress::Result(r) => {
            if !quiet {
                eprintln!(
                    "{:<14} {:<7} {:>8.3} s wall, t = {:.3} s: {}",
                    r.case,
                    r.method,
                    r.wall_s,
                    r.t_reached,
                    r.failure.as_deref().unwrap_or("completed")
                );
            }
        }
    })?;
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out/stress"));
    std::fs::create_dir_all(&dir).map_err(io_error(&dir))?;
    let md = dir.join("stress.md");
    std::fs::write(&md, report.markdown()).map_err(io_error(&md))?;
    let json_path = dir.join("stress.json");
    let json = serde_json::to_string_pretty(&report).map_err(CliError::JsonOutput)?;
    std::fs::write(&json_path, json).map_err(io_error(&json_path))?;
    if args.json {
        print_json(&report)?;
    } else {
        println!("{}", report.markdown());
        println!("wrote {} and {}", md.display(), json_path.display());
    }
    Ok(ExitCode::SUCCESS)
}
