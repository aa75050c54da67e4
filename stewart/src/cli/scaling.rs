//! `stewart scaling`: sizes, op counts and time per full evaluation of stacked hexapods (1, 2, 4, 8
//! stages) for the generated and the reference model, with fitted growth exponents; writes
//! `scaling.md`, `scaling.json` and `scaling.svg` (default `out/scaling/`). `--write-scenes`
//! (re)writes the stack scene files into `model-spec/scenes/stacks/` instead.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use super::{io_error, print_json, CliError};
use crate::evidence::plot::{log_log, LogPanel};
use crate::evidence::scaling::{measure, stack_name, stack_scene_toml, stacks_dir, STAGES};

/// Arguments of `stewart scaling`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Timing budget per model and stage count, s.
    #[arg(long, default_value_t = 1.0)]
    seconds: f64,
    /// Write the stack scene files (model-spec/scenes/stacks/stack-N.toml) and stop.
    #[arg(long)]
    write_scenes: bool,
    /// Output directory (default out/scaling/).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print the report as JSON.
    #[arg(long)]
    json: bool,
}

/// Runs `stewart scaling`.
pub fn run(args: &Args) -> Result<ExitCode, CliError> {
    let fail = CliError::Evidence;
    if args.write_scenes {
        let template = super::load_scene("fast-cabin")?;
        let dir = stacks_dir();
        std::fs::create_dir_all(&dir).map_err(io_error(&dir))?;
        for n in STAGES {
            let path = dir.join(format!("{}.toml", stack_name(n)));
            let text = stack_scene_toml(&template, n).map_err(fail)?;
            std::fs::write(&path, text).map_err(io_error(&path))?;
            println!("wrote {}", path.display());
        }
        return Ok(ExitCode::SUCCESS);
    }
    let report = measure(Duration::from_secs_f64(args.seconds)).map_err(fail)?;
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out/scaling"));
    std::fs::create_dir_all(&dir).map_err(io_error(&dir))?;
    let md = dir.join("scaling.md");
    std::fs::write(&md, report.markdown()).map_err(io_error(&md))?;
    let json_path = dir.join("scaling.json");
    let json = serde_json::to_string_pretty(&report).map_err(CliError::JsonOutput)?;
    std::fs::write(&json_path, json).map_err(io_error(&json_path))?;
    let line = |label: &str, y: &dyn Fn(&crate::evidence::scaling::ScalingRow) -> Option<f64>| {
        (
            label.to_string(),
            report
                .rows
                .iter()
                .filter_map(|r| y(r).map(|y| (r.stages as f64, y)))
                .collect::<Vec<_>>(),
        )
    };
    let time = LogPanel {
        title: "time per evaluation (state → q̈, λ)".to_string(),
        x_label: "stages".to_string(),
        y_label: "µs".to_string(),
        lines: vec![
            line("generated", &|r| r.generated_ns.map(|ns| ns / 1e3)),
            line("reference", &|r| Some(r.reference_ns / 1e3)),
        ],
    };
    let flops = LogPanel {
        title: "generated op count".to_string(),
        x_label: "stages".to_string(),
        y_label: "flops".to_string(),
        lines: vec![line("evaluation", &|r| {
            r.evaluation_flops.map(|f| f as f64)
        })],
    };
    let svg = dir.join("scaling.svg");
    log_log(
        &svg,
        "stacked hexapods: cost against stages",
        &[time, flops],
    )
    .map_err(fail)?;
    if args.json {
        print_json(&report)?;
    } else {
        println!("{}", report.markdown());
        println!(
            "wrote {}, {} and {}",
            md.display(),
            json_path.display(),
            svg.display()
        );
    }
    Ok(ExitCode::SUCCESS)
}
