//! `stewart sweep FILE [--out DIR] [--jobs N] [--shard I/N]`: runs a sweep's cases in parallel,
//! each exactly as `stewart run` runs it with the sweep's `[settings]`, and appends one JSON line
//! per finished case to `DIR/results.jsonl` ([`crate::sweep`]); run again, it runs only the cases
//! that file lacks. `stewart sweep merge DIR` unions a folder's results files (the shards' of a
//! job array) into `DIR/merged.jsonl`; `stewart sweep report DIR [--out OUT]` writes
//! `sweep.md` and its plots (in DIR, or OUT).

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use indicatif::{ProgressBar, ProgressStyle};

use model_spec::sweep::{Case, Shard, Sweep};
use model_spec::SpecErrors;
use runtime::control::wind::WindTables;
use runtime::model_choice::ModelKind;
use runtime::sim::SimulationSettings;

use super::run::{handling_named, method_named, set_baumgarte, set_numbers, with_prepared_on};
use super::{io_error, CliError};
use crate::output::{Outcome, TrajectoryCsv};
use crate::report::{ReportOptions, Trajectory};
use crate::sweep::{merge, report, CaseResult, CaseStatus, ResultsLog, MERGED_FILE};

/// Arguments of `stewart sweep`.
#[derive(Debug, clap::Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct Args {
    #[command(subcommand)]
    action: Option<Action>,
    #[command(flatten)]
    run: RunArgs,
}

/// Arguments of `stewart sweep FILE`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// Sweep file, or the name of a sweep in model-spec/sweeps/ (study, seeds, gains).
    file: Option<String>,
    /// Output folder (default out/sweeps/<sweep file's name>/).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Cases run at once (default: every core).
    #[arg(long)]
    jobs: Option<usize>,
    /// Run only slice I of N (from 0), into its own results file; default: the Slurm array
    /// task's slice when SLURM_ARRAY_TASK_ID is set, else the whole sweep.
    #[arg(long)]
    shard: Option<String>,
    /// No progress bar and no per-case lines.
    #[arg(long)]
    quiet: bool,
}

#[derive(Debug, clap::Subcommand)]
enum Action {
    /// Union the results files of an output folder (whole sweep and shards) into merged.jsonl,
    /// in sweep order; refuses results of different sweep files.
    Merge {
        /// The output folder.
        dir: PathBuf,
    },
    /// Write sweep.md and its plots from an output folder's results.
    Report {
        /// The output folder.
        dir: PathBuf,
        /// Where to write the report (default: the output folder).
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

/// Runs `stewart sweep`.
pub fn run(args: &Args) -> Result<ExitCode, CliError> {
    match &args.action {
        Some(Action::Merge { dir }) => merge_command(dir),
        Some(Action::Report { dir, out }) => {
            let merged = merge(dir)?;
            let out = out.as_ref().unwrap_or(dir);
            let written = report::write_report(out, &merged)?;
            println!("wrote {} in {}", written.join(", "), out.display());
            Ok(ExitCode::SUCCESS)
        }
        None => run_command(&args.run),
    }
}

/// `stewart sweep FILE`.
fn run_command(args: &RunArgs) -> Result<ExitCode, CliError> {
    let Some(file) = &args.file else {
        return Err(CliError::Input(
            "stewart sweep: give a sweep FILE (or `merge DIR`, `report DIR`)".to_string(),
        ));
    };
    let sweep = load_sweep(file)?;
    let shard = match &args.shard {
        Some(text) => Shard::parse(text).map_err(CliError::Input)?,
        None => slurm_shard()?.unwrap_or(Shard::WHOLE),
    };
    let dir = args.out.clone().unwrap_or_else(|| {
        let name = sweep.file.file_stem().unwrap_or_default();
        PathBuf::from("out").join("sweeps").join(name)
    });
    let jobs = args.jobs.unwrap_or(0);
    let done = run_sweep(&sweep, &dir, shard, jobs, args.quiet)?;
    println!(
        "{}: {} cases in shard {shard}: {} run now ({} failed), {} already done; results in {}",
        sweep.file.display(),
        done.in_shard,
        done.ran,
        done.failed,
        done.in_shard - done.ran,
        done.results.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// `stewart sweep merge DIR`: non-zero exit when cases are missing.
fn merge_command(dir: &Path) -> Result<ExitCode, CliError> {
    let merged = merge(dir)?;
    let path = dir.join(MERGED_FILE);
    std::fs::write(&path, merged.lines()).map_err(io_error(&path))?;
    let missing = merged.missing();
    println!(
        "merged {} files: {} of {} cases into {}",
        merged.files.len(),
        merged.results.len(),
        merged.cases,
        path.display()
    );
    if missing.is_empty() {
        Ok(ExitCode::SUCCESS)
    } else {
        let list: Vec<String> = missing.iter().map(usize::to_string).collect();
        eprintln!("missing cases: {}", list.join(", "));
        Ok(ExitCode::FAILURE)
    }
}

/// Loads a sweep given by file path or by its name in `model-spec/sweeps/`.
pub(crate) fn load_sweep(name_or_path: &str) -> Result<Sweep, CliError> {
    let path = PathBuf::from(name_or_path);
    let shipped = model_spec::sweep::sweeps_dir().join(format!("{name_or_path}.toml"));
    let path = if !path.is_file() && shipped.is_file() {
        shipped
    } else {
        path
    };
    Ok(Sweep::load(&path)?)
}

/// The shard of a Slurm array task (`SLURM_ARRAY_TASK_ID` set), `None` outside an array.
fn slurm_shard() -> Result<Option<Shard>, CliError> {
    let var = |name: &str| std::env::var(name).ok().filter(|v| !v.is_empty());
    let Some(id) = var("SLURM_ARRAY_TASK_ID") else {
        return Ok(None);
    };
    let number = |name: &str, value: Option<String>| -> Result<u64, CliError> {
        let value = value.ok_or_else(|| {
            CliError::Input(format!("SLURM_ARRAY_TASK_ID is set but {name} is not"))
        })?;
        value
            .trim()
            .parse()
            .map_err(|_| CliError::Input(format!("{name}={value:?}: not a task number")))
    };
    let step = var("SLURM_ARRAY_TASK_STEP")
        .map(|s| number("SLURM_ARRAY_TASK_STEP", Some(s)))
        .transpose()?;
    Shard::from_slurm_array(
        number("SLURM_ARRAY_TASK_ID", Some(id))?,
        number("SLURM_ARRAY_TASK_MIN", var("SLURM_ARRAY_TASK_MIN"))?,
        number("SLURM_ARRAY_TASK_MAX", var("SLURM_ARRAY_TASK_MAX"))?,
        number("SLURM_ARRAY_TASK_COUNT", var("SLURM_ARRAY_TASK_COUNT"))?,
        step,
    )
    .map(Some)
    .map_err(CliError::Input)
}

/// The simulation settings and model of a sweep's `[settings]`: `stewart run`'s defaults with
/// what they change; an unknown name is an error at its place in the sweep file.
fn sweep_settings(sweep: &Sweep) -> Result<(SimulationSettings, Option<ModelKind>), SpecErrors> {
    let s = &sweep.settings;
    let mut settings = SimulationSettings::default();
    if let Some(name) = &s.integrator {
        settings.method = method_named(&name.value).map_err(|e| name.error(e))?;
    }
    if let Some(name) = &s.constraints {
        settings.handling = handling_named(&name.value).map_err(|e| name.error(e))?;
    }
    set_numbers(&mut settings, s.tol, s.step, s.output_interval);
    set_baumgarte(&mut settings, s.baumgarte[0], s.baumgarte[1]).map_err(|e| {
        let message = format!("settings: {e}");
        match &s.constraints {
            Some(name) => name.error(message),
            None => SpecErrors::single(sweep.file.display().to_string(), message),
        }
    })?;
    let model = match &s.model {
        Some(name) => Some(
            name.value
                .parse::<ModelKind>()
                .map_err(|e| name.error(e.to_string()))?,
        ),
        None => None,
    };
    Ok((settings, model))
}

/// What [`run_sweep`] did.
pub(crate) struct SweepRun {
    /// The results file.
    pub results: PathBuf,
    /// Cases in the shard.
    pub in_shard: usize,
    /// Cases run now.
    pub ran: usize,
    /// Of those, failed ones.
    pub failed: usize,
}

/// Runs the cases of `shard` of `sweep` that `dir`'s results file lacks, `jobs` at a time (0:
/// every core), appending each result as it finishes. The cases start longest first
/// ([`Case::estimated_cost`], ties in sweep order), each worker taking the next case of that
/// list when it is free (longest-processing-time-first list scheduling), so that no long case
/// starts last and the workers finish together; the lines do not depend on that order.
pub(crate) fn run_sweep(
    sweep: &Sweep,
    dir: &Path,
    shard: Shard,
    jobs: usize,
    quiet: bool,
) -> Result<SweepRun, CliError> {
    let (settings, model) = sweep_settings(sweep)?;
    let (log, done) = ResultsLog::resume(dir, sweep, shard)?;
    let in_shard: Vec<&Case> = sweep.cases.iter().filter(|c| shard.contains(c)).collect();
    let mut todo: Vec<&Case> = in_shard
        .iter()
        .copied()
        .filter(|c| !done.contains(&c.id))
        .collect();
    todo.sort_by(|a, b| {
        b.estimated_cost()
            .total_cmp(&a.estimated_cost())
            .then(a.index.cmp(&b.index))
    });
    let bar = (!quiet && std::io::stderr().is_terminal()).then(|| {
        let bar = ProgressBar::new(todo.len() as u64);
        bar.set_style(
            ProgressStyle::with_template(
                "{elapsed_precise} [{bar:40}] cases {pos}/{len} (eta {eta})",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        bar
    });
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .map_err(|e| CliError::Input(format!("--jobs {jobs}: {e}")))?;
    let winds = WindTables::default();
    let failed = AtomicUsize::new(0);
    let next = AtomicUsize::new(0);
    let stop = AtomicBool::new(false);
    let worker = || -> Result<(), CliError> {
        while !stop.load(Ordering::Relaxed) {
            let Some(case) = todo.get(next.fetch_add(1, Ordering::Relaxed)) else {
                break;
            };
            let result = run_case(sweep, case, &settings, model, &winds);
            if let Err(e) = log.append(&result) {
                stop.store(true, Ordering::Relaxed);
                return Err(e.into());
            }
            if result.status == CaseStatus::Failed {
                failed.fetch_add(1, Ordering::Relaxed);
            }
            let line = case_line(&result);
            match &bar {
                Some(bar) => {
                    bar.println(line);
                    bar.inc(1);
                }
                None if !quiet => eprintln!("{line}"),
                None => {}
            }
        }
        Ok(())
    };
    pool.broadcast(|_| worker())
        .into_iter()
        .collect::<Result<(), CliError>>()?;
    if let Some(bar) = &bar {
        bar.finish_and_clear();
    }
    Ok(SweepRun {
        results: log.path().to_path_buf(),
        in_shard: in_shard.len(),
        ran: todo.len(),
        failed: failed.into_inner(),
    })
}

/// One line on a finished case.
fn case_line(r: &CaseResult) -> String {
    let what = match (&r.verdict, &r.error) {
        (_, Some(error)) => format!("failed: {error}"),
        (Some(crate::sweep::CaseVerdict::Diverged { t, .. }), _) => format!("diverged at {t:.1} s"),
        (Some(crate::sweep::CaseVerdict::Bounded), _) => "bounded".to_string(),
        (None, None) => "done".to_string(),
    };
    let wall = r
        .wall_s
        .map_or(String::new(), |w| format!(" (wall {w:.1} s)"));
    format!("  case {} {}: {what}{wall}", r.index, r.label)
}

/// Runs `case` as `stewart run` runs its run with `settings`, its trajectory kept in memory and
/// judged as `stewart report` judges it, its wind's table shared through `winds`; any problem is
/// the case's failure.
fn run_case(
    sweep: &Sweep,
    case: &Case,
    settings: &SimulationSettings,
    model: Option<ModelKind>,
    winds: &WindTables,
) -> CaseResult {
    let scene = sweep.scene_of(case);
    let settings = SimulationSettings {
        t_end: case.run.t_end,
        ..*settings
    };
    let attempt = with_prepared_on(
        &sweep.scene,
        scene,
        &case.run,
        model,
        &settings,
        winds,
        |mut run| {
            let memory = |source| CliError::Io {
                path: PathBuf::from(format!("<trajectory of case {}>", case.index)),
                source,
            };
            let wind = run.experiment.inputs.wind().cloned();
            let mut csv = TrajectoryCsv::with_wind(Vec::new(), run.scene, wind).map_err(memory)?;
            let result = run.simulate(&mut csv);
            let (outcome, diagnostics) = match &result {
                Ok(done) => (Outcome::Completed, &done.diagnostics),
                Err(failure) => (Outcome::failed(failure), &failure.last_good.diagnostics),
            };
            let text = String::from_utf8(csv.into_inner())
                .map_err(|e| memory(std::io::Error::other(e)))?;
            let trajectory = Trajectory::parse(&case.label(), &text)?;
            let mut options = ReportOptions::for_scene(run.scene);
            options.platform_step = run.experiment.step;
            Ok(CaseResult::simulated(
                sweep,
                case,
                &trajectory,
                outcome,
                diagnostics,
                &options,
                diagnostics.wall_time_s,
            )?)
        },
    );
    attempt.unwrap_or_else(|e| CaseResult::failed(sweep, case, e.to_string()))
}
