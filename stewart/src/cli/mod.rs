//! The `stewart` command-line tool: one module per subcommand, each a thin layer that parses its
//! arguments, calls the library and prints a human table or (with `--json`) stable JSON.

mod animate;
mod bench;
mod check;
mod eval;
mod linearize;
mod modes;
mod precision;
mod report;
mod response;
mod run;
mod scaling;
mod stability;
mod stress;
mod study;
mod sweep;
mod trim;

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use model_spec::{Scene, SpecErrors};

use runtime::model::{Model, ModelError};
use runtime::model_choice::{GeneratedUnavailable, ModelKind, SceneModels};
use runtime::sim::ExperimentError;

use crate::animation::AnimationError;
use crate::evidence::EvidenceError;
use crate::plot_style::PlotError;
use crate::report::ReportError;
use crate::sweep::SweepError;

/// Simulate and control a Gough–Stewart platform on a moving base, from a declarative scene file.
#[derive(Debug, Parser)]
#[command(name = "stewart", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Validate a scene and report its counts, rank, residual and static actuator forces.
    Check(check::Args),
    /// Evaluate Eq. (3) at one state: accelerations, multipliers and joint reactions (JSON).
    Eval(eval::Args),
    /// Simulate a scene's runs; write trajectory.csv, summary.json, the report and the animation.
    Run(run::Args),
    /// Write the 3D animation of a run's output directory (animation.html, opens offline).
    Animate(animate::Args),
    /// Report on a run's output directory: RMS table (Table 1), extremes, verdict, plots, report.md.
    Report(report::Args),
    /// The controller's stability study: reference × servo × sampling period, and measurement noise.
    Study(study::Args),
    /// Run a sweep file's cases in parallel (resumable, shardable); merge and report on results.
    Sweep(sweep::Args),
    /// Time the generated kernels of a compiled scene against the reference assembler.
    Bench(bench::Args),
    /// Work–precision data: error against median wall time per integrator, tolerance and model.
    Precision(precision::Args),
    /// Stiff and extreme scenes with every integrator, inside step and wall-time budgets.
    Stress(stress::Args),
    /// Cost against size: stacked hexapods of 1, 2, 4, 8 stages, generated and reference.
    Scaling(scaling::Args),
    /// The linear model of a run at its operating point: A, B, C, D, E with names (CSV, JSON).
    Linearize(linearize::Args),
    /// The modes of a run at its operating point: frequency, damping ratio, shape.
    Modes(modes::Args),
    /// The sampled loop's stability from its period map: spectral radius against T, and T*.
    ///
    /// The spectral radius of the period map is the growth of a small increment per sampling
    /// period: the loop is stable at a period when it is below 1. The scan starts from --steps
    /// evenly spaced periods of --periods, refines the grid where the radius crosses 1 or turns,
    /// and bisects every crossing. It reports every stable interval of the range; T*, the critical
    /// period, ends the first: when the shortest period of the range is stable, every period from
    /// there up to T* is, and a period just above T* is not.
    Stability(stability::Args),
    /// Transmissibility from the wind force to the base's and platform's displacement (Bode).
    Response(response::Args),
    /// An equilibrium: the pose (or the cables' rest lengths) at rest, written as a scene file.
    Trim(trim::Args),
}

/// Why a command failed; printed as one message, exit code 1.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// The scene file is invalid (every error, with file:line:column where known).
    #[error("{0}")]
    Spec(#[from] SpecErrors),
    /// The model could not evaluate.
    #[error("{0}")]
    Model(#[from] ModelError),
    /// The scene has no run of that name.
    #[error(transparent)]
    UnknownRun(#[from] model_spec::UnknownRun),
    /// The generated kernels asked for cannot be used.
    #[error(transparent)]
    Generated(#[from] GeneratedUnavailable),
    /// A run could not be set up.
    #[error(transparent)]
    Experiment(#[from] ExperimentError),
    /// A report could not be made.
    #[error(transparent)]
    Report(#[from] ReportError),
    /// An animation could not be made.
    #[error(transparent)]
    Animation(#[from] AnimationError),
    /// An evidence command failed.
    #[error(transparent)]
    Evidence(#[from] EvidenceError),
    /// A plot could not be drawn.
    #[error(transparent)]
    Plot(#[from] PlotError),
    /// Sweep results could not be read, written or merged.
    #[error(transparent)]
    Sweep(#[from] SweepError),
    /// JSON could not be written.
    #[error("writing JSON: {0}")]
    JsonOutput(serde_json::Error),
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        source: std::io::Error,
    },
    /// A linear analysis failed.
    #[error(transparent)]
    Linear(#[from] runtime::linear::LinearError),
    /// A state file could not be used.
    #[error(transparent)]
    State(#[from] crate::state_file::StateFileError),
    /// An input did not fit the scene (wrong length, …).
    #[error("{0}")]
    Input(String),
}

/// The parser of `--model`: a name of [`ModelKind::ALL`], as [`ModelKind`].
pub(crate) fn model_arg() -> impl clap::builder::TypedValueParser<Value = ModelKind> {
    use clap::builder::TypedValueParser as _;
    clap::builder::PossibleValuesParser::new(ModelKind::ALL.map(ModelKind::name))
        .try_map(|name| name.parse::<ModelKind>())
}

/// The model `asked` names from `models`, or the fastest without `--model`: the generated kernels
/// when they are compiled in and current, else the reference with a note on standard error saying
/// why and how to compile them in. Asking for generated kernels that cannot be used is an error.
pub(crate) fn choose_model(
    models: &SceneModels,
    asked: Option<ModelKind>,
) -> Result<(&dyn Model, ModelKind), CliError> {
    let chosen = models.choose(asked)?;
    if asked.is_none() {
        note_reference(models, "using the reference model");
    }
    Ok(chosen)
}

/// Prints the note of `models` on standard error, ending with `consequence`, when their
/// generated kernels cannot be used.
pub(crate) fn note_reference(models: &SceneModels, consequence: &str) {
    if let Some(why) = models.note() {
        eprintln!("note: {why}; {consequence}");
    }
}

/// Loads a scene given by file path or by its name in `model-spec/scenes/`.
pub(crate) fn load_scene(name_or_path: &str) -> Result<Scene, CliError> {
    let path = model_spec::find_scene(name_or_path)?;
    Ok(Scene::load(&path)?)
}

/// The error of a failed read or write of `path`, for `map_err`.
pub(crate) fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> CliError {
    let path = path.to_path_buf();
    move |source| CliError::Io { path, source }
}

/// A `LOW..HIGH` range given to `flag` (in `unit`), with 0 < LOW < HIGH.
pub(crate) fn positive_range(flag: &str, unit: &str, text: &str) -> Result<[f64; 2], CliError> {
    let bad = || {
        CliError::Input(format!(
            "{flag} {text}: expected LOW..HIGH in {unit}, 0 < LOW < HIGH"
        ))
    };
    let (low, high) = text.split_once("..").ok_or_else(bad)?;
    let low: f64 = low.trim().parse().map_err(|_| bad())?;
    let high: f64 = high.trim().parse().map_err(|_| bad())?;
    if !(low > 0.0 && high > low) {
        return Err(bad());
    }
    Ok([low, high])
}

/// The line that tells which file to open in a browser: its absolute path.
pub(crate) fn open_hint(path: &Path) -> String {
    let absolute = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
    format!("open in a browser: {}", absolute.display())
}

/// Prints a value as pretty JSON on standard output.
pub(crate) fn print_json(value: &impl serde::Serialize) -> Result<(), CliError> {
    let text = serde_json::to_string_pretty(value).map_err(CliError::JsonOutput)?;
    print_text(&(text + "\n"))
}

/// Writes `text` to standard output. A reader that went away (`stewart … | head`) is not an
/// error: what it did not read is simply not wanted.
pub(crate) fn print_text(text: &str) -> Result<(), CliError> {
    use std::io::Write as _;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(CliError::Io {
            path: PathBuf::from("<stdout>"),
            source: e,
        }),
        _ => Ok(()),
    }
}

/// The long `--help` text of the tool (named `stewart`) and of each subcommand, as
/// `(name, text)`: what the tests read to keep measured numbers out of them.
pub fn help_texts() -> Vec<(String, String)> {
    use clap::CommandFactory as _;
    let mut tool = Cli::command();
    tool.build();
    let mut texts = vec![("stewart".to_string(), tool.render_long_help().to_string())];
    for sub in tool.get_subcommands_mut() {
        texts.push((
            sub.get_name().to_string(),
            sub.render_long_help().to_string(),
        ));
    }
    texts
}

/// Runs the tool with the process arguments; the binary's whole `main`.
pub fn main() -> ExitCode {
    run_command(Cli::parse())
}

/// Runs the tool with `args` (the first one the program's name), as the binary does with the
/// process arguments: for a program or a test that runs a command in-process. Bad arguments print
/// clap's message and give its exit code.
pub fn main_with<I, T>(args: I) -> ExitCode
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    match Cli::try_parse_from(args) {
        Ok(cli) => run_command(cli),
        Err(e) => {
            let _ = e.print();
            ExitCode::from(u8::try_from(e.exit_code()).unwrap_or(2))
        }
    }
}

fn run_command(cli: Cli) -> ExitCode {
    let result = match cli.command {
        Command::Check(args) => check::run(&args),
        Command::Eval(args) => eval::run(&args),
        Command::Run(args) => run::run(&args),
        Command::Animate(args) => animate::run(&args),
        Command::Report(args) => report::run(&args),
        Command::Bench(args) => bench::run(&args),
        Command::Study(args) => study::run(&args),
        Command::Sweep(args) => sweep::run(&args),
        Command::Precision(args) => precision::run(&args),
        Command::Stress(args) => stress::run(&args),
        Command::Scaling(args) => scaling::run(&args),
        Command::Linearize(args) => linearize::run(&args),
        Command::Modes(args) => modes::run(&args),
        Command::Stability(args) => stability::run(&args),
        Command::Response(args) => response::run(&args),
        Command::Trim(args) => trim::run(&args),
    };
    match result {
        Ok(code) => code,
        Err(err) => {
            eprintln!("error: {err}");
            ExitCode::FAILURE
        }
    }
}
