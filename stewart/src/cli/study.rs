//! `stewart study SCENE`: the controller's stability study ([`crate::study`]) on the scene's `wind`
//! run; writes `study.md`, `study-summary.md`, `study.svg` and `study.json` to the output
//! directory (default `out/<scene>/study/`) and prints the markdown (or, with `--json`, the JSON).

use std::path::PathBuf;
use std::process::ExitCode;

use super::{choose_model, load_scene, model_arg, print_json, CliError};
use crate::study::run_study;
use runtime::model_choice::{ModelKind, SceneModels};

/// Arguments of `stewart study`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Scene file, or the name of a scene in model-spec/scenes/ (e.g. fast-cabin).
    scene: String,
    /// The run to vary (default `wind`).
    #[arg(long, default_value = "wind")]
    run: String,
    /// Which implementation of Eq. (3) (default: generated when the scene is compiled in).
    #[arg(long, value_parser = model_arg())]
    model: Option<ModelKind>,
    /// Output directory (default out/<scene>/study/).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print the study as JSON instead of markdown.
    #[arg(long)]
    json: bool,
}

/// Runs `stewart study`.
pub fn run(args: &Args) -> Result<ExitCode, CliError> {
    let scene = load_scene(&args.scene)?;
    let run = scene.run(&args.run)?;
    if run.controller.is_none() {
        return Err(CliError::Input(format!(
            "run {} has no controller to study",
            run.name
        )));
    }
    let models = SceneModels::of(&scene);
    let (model, _) = choose_model(&models, args.model)?;
    let quiet = args.json;
    let study = run_study(model, &scene, run, |case| {
        if !quiet {
            eprintln!(
                "  {}/{} T = {} s noise {} mm: {} (t = {:.1} s, wall {:.2} s)",
                case.ideal,
                case.servo,
                case.period,
                case.noise * 1e3,
                if case.bounded { "bounded" } else { "diverged" },
                case.t_final,
                case.wall_s
            );
        }
    })?;
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(&scene.name).join("study"));
    let io = |path: PathBuf| move |source| CliError::Io { path, source };
    std::fs::create_dir_all(&dir).map_err(io(dir.clone()))?;
    let markdown = study.markdown();
    std::fs::write(dir.join("study.md"), &markdown).map_err(io(dir.join("study.md")))?;
    let summary = dir.join("study-summary.md");
    std::fs::write(&summary, study.summary()).map_err(io(summary.clone()))?;
    let json = serde_json::to_string_pretty(&study).map_err(CliError::JsonOutput)?;
    std::fs::write(dir.join("study.json"), json + "\n").map_err(io(dir.join("study.json")))?;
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
