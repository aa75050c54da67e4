//! `stewart run SCENE`: simulate the scene's runs and write, per run, `trajectory.csv`,
//! `summary.json`, `report.md` and the plots, `animation.html` (unless `--no-animation`) and
//! `report.html` to its output directory (default `out/<scene>/<run>/`), and print the page to
//! open. Without `--run` or `--all`, the runs marked `default` (for fast-cabin `wind` and
//! `wind-fast`: the paper's setting and the one that holds), else the first. A run that
//! diverges is reported as such (when, and what grew) and the next one goes on; the exit code is
//! non-zero only for bad input, and 130 after Ctrl-C, which stops the run at its next output
//! sample with a valid CSV and a `summary.json` whose outcome is `interrupted`. With `--summary FILE`, the overview of all the runs
//! ([`crate::report::runs_summary`]) goes to that file too.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};

use indicatif::{ProgressBar, ProgressStyle};

use model_spec::settings::Run;
use model_spec::Scene;

use super::{choose_model, io_error, load_scene, model_arg, open_hint, CliError};
use crate::animation::{write_animation, AnimationOptions};
use crate::conditions::Conditions;
use crate::output::{output_files, write_summary, Outcome, Summary, TrajectoryCsv};
use crate::report::{
    self, analyse_divergence, growth_check, runs_summary, write_report_html, ReportOptions,
    RunLine, Verdict, AXES, REPORT_HTML_FILE,
};
use crate::run_setup::{ControllerSetup, RunSetup};
use crate::state_file::{SavedController, StateFile};
use runtime::constraints::ConstraintHandling;
use runtime::control::controller::ControllerState;
use runtime::control::wind::WindTables;
use runtime::integrate::Method;
use runtime::model::Model;
use runtime::model_choice::{ModelKind, SceneModels};
use runtime::sim::{
    prepare_experiment_sharing, simulate, Experiment, NewtonMatrix, Observer, RunState, Sample,
    SimulationFailure, SimulationSettings,
};

/// Arguments of `stewart run`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Scene file, or the name of a scene in model-spec/scenes/ (e.g. fast-cabin).
    scene: String,
    /// Which of the scene's runs, separated by commas (default: those marked `default`, else the
    /// first one listed).
    #[arg(long, conflicts_with = "all", value_delimiter = ',')]
    run: Vec<String>,
    /// All of the scene's runs, one after the other.
    #[arg(long)]
    all: bool,
    /// Integrator: rk4, dopri5, adams (the seed paper's) or radau5 (implicit, for stiff cases).
    /// The default, dopri5, restarts cheaply at the controller's events (two per period), where a
    /// multistep method has to rebuild its history.
    #[arg(long)]
    integrator: Option<String>,
    /// Constraint handling: partitioning (the paper's), projection, baumgarte or none. The default,
    /// projection after each step, holds ‖Φ‖ as well as partitioning at a fraction of its cost
    /// (partitioning solves for the dependent coordinates at every evaluation).
    #[arg(long)]
    constraints: Option<String>,
    /// Relative and absolute tolerance of the adaptive integrators (default: the simulation
    /// settings' default, chosen so that the wind runs' RMS agrees with a far tighter run's).
    #[arg(long, conflicts_with = "step")]
    tol: Option<f64>,
    /// Fixed step, s (RK4's step; turns the error control of the others off).
    #[arg(long)]
    step: Option<f64>,
    /// Largest step of the integrators, s (default: the simulation settings').
    #[arg(long)]
    max_step: Option<f64>,
    /// Newton matrix of radau5: generated (from the scene's generated derivatives, when the
    /// generated model runs and the constraints are projected or partitioned) or differences
    /// (forward differences, one evaluation per state).
    #[arg(long, value_parser = ["generated", "differences"])]
    newton_matrix: Option<String>,
    /// Which implementation of Eq. (3): `generated` (the scene's compiled kernels), `reference`
    /// (the run-time reference assembler, dense solve) or `reference-sparse` (the reference's
    /// kernels with the generated kernels' sparse solve, done at run time); default: generated
    /// when the scene is compiled in, else reference.
    #[arg(long, value_parser = model_arg())]
    model: Option<ModelKind>,
    /// End time, s (default: the run's).
    #[arg(long)]
    t_end: Option<f64>,
    /// Interval of the output samples, s (default: the simulation settings' default).
    #[arg(long)]
    output_interval: Option<f64>,
    /// Output directory (default out/<scene>/<run>/; with several runs, DIR/<run>/).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Also write the overview of the runs (outcome and cost of each, the RMS table of the wind
    /// runs, the divergence analyses) as markdown to this file, e.g. under docs/evidence/.
    #[arg(long)]
    summary: Option<PathBuf>,
    /// No progress bar and no summary table.
    #[arg(long)]
    quiet: bool,
    /// Also write every body's velocity and angular velocity to trajectory.csv (columns
    /// `BODY.vx …` and `BODY.wx …`, world frame).
    #[arg(long)]
    output_velocities: bool,
    /// Continue from this state file (`summary.json`'s `final_state`, or the format of `stewart
    /// eval --state`) instead of the run's initial state: the run starts at its `t` with its `q`
    /// and `qd`; the actuator forces are the run's. A run with a controller also takes the
    /// controller's state from it (a completed controlled run's final state holds it), which
    /// must be of the same scene, controller settings and step.
    #[arg(long)]
    initial_state: Option<PathBuf>,
    /// Baumgarte's velocity feedback α, 1/s (with `--constraints baumgarte`).
    #[arg(long)]
    baumgarte_alpha: Option<f64>,
    /// Baumgarte's position feedback β, 1/s (with `--constraints baumgarte`).
    #[arg(long)]
    baumgarte_beta: Option<f64>,
    /// Do not write animation.html (the 3D animation of the run; `stewart animate DIR` writes it
    /// later).
    #[arg(long)]
    no_animation: bool,
}

/// Passes samples to the CSV, moves the progress bar and keeps the last sample's time and
/// actuator forces (for the final state).
struct WithProgress<'a, O: Observer> {
    inner: &'a mut O,
    bar: Option<ProgressBar>,
    t_start: f64,
    last_forces: Option<(f64, Vec<f64>)>,
}

/// Set by Ctrl-C (SIGINT): the run in progress stops at its next output sample.
static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// Whether Ctrl-C was pressed.
fn interrupted() -> bool {
    INTERRUPTED.load(Ordering::SeqCst)
}

impl<O: Observer> Observer for WithProgress<'_, O> {
    fn sample(&mut self, sample: &Sample<'_>) -> std::io::Result<()> {
        if interrupted() {
            return Err(std::io::Error::new(
                std::io::ErrorKind::Interrupted,
                "interrupted (Ctrl-C)",
            ));
        }
        if let Some(bar) = &self.bar {
            bar.set_position(((sample.t - self.t_start) * 1000.0) as u64);
        }
        self.last_forces = Some((sample.t, sample.u.to_vec()));
        self.inner.sample(sample)
    }
}

/// Selects the runs the arguments name.
fn select_runs<'s>(scene: &'s Scene, args: &Args) -> Result<Vec<&'s Run>, CliError> {
    let runs = &scene.settings.runs;
    if runs.is_empty() {
        return Err(CliError::Input(format!(
            "scene {} defines no [[runs]]",
            scene.name
        )));
    }
    if args.all {
        return Ok(runs.iter().collect());
    }
    if args.run.is_empty() {
        return Ok(scene.default_runs());
    }
    Ok(args
        .run
        .iter()
        .map(|name| scene.run(name))
        .collect::<Result<_, _>>()?)
}

/// What one run gave: for the closing table, and for the overview.
struct RunOutcome {
    verdict: String,
    line: RunLine,
}

/// Runs `stewart run`.
pub fn run(args: &Args) -> Result<ExitCode, CliError> {
    let conditions = Conditions::start();
    let scene = load_scene(&args.scene)?;
    let runs = select_runs(&scene, args)?;
    let settings = settings_of(args)?;
    let several = runs.len() > 1;
    // Ctrl-C ends the run at its next sample, with its files complete
    ctrlc::set_handler(|| INTERRUPTED.store(true, Ordering::SeqCst))
        .map_err(|e| CliError::Input(format!("cannot catch Ctrl-C: {e}")))?;
    let mut outcomes = Vec::new();
    for run in runs {
        let dir = match &args.out {
            Some(out) if several => out.join(&run.name),
            Some(out) => out.clone(),
            None => PathBuf::from("out").join(&scene.name).join(&run.name),
        };
        outcomes.push(run_one(&scene, run, args, &settings, &dir)?);
        if interrupted() {
            eprintln!(
                "{} / {}: interrupted (Ctrl-C); {} holds what it reached",
                scene.name,
                run.name,
                dir.display()
            );
            return Ok(ExitCode::from(130));
        }
    }
    if several && !args.quiet {
        println!("\nsummary (RMS over the whole run; platform, and the reduction base/platform):");
        for o in &outcomes {
            match &o.line.report {
                Some(r) => {
                    let cells: Vec<String> = (0..6)
                        .map(|i| {
                            let red =
                                r.reduction[i].map_or("—".to_string(), |f| format!("{f:.1}×"));
                            format!("{} {:.3e} ({red})", AXES[i], r.rms.platform[i])
                        })
                        .collect();
                    println!("  {:<14} {}  {}", o.line.run, cells.join(", "), o.verdict);
                }
                None => println!("  {:<14} {}", o.line.run, o.verdict),
            }
        }
    }
    if let Some(path) = &args.summary {
        let lines: Vec<RunLine> = outcomes.into_iter().map(|o| o.line).collect();
        let text = runs_summary(&scene.name, &settings, &lines, &conditions.finish());
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(io_error(dir))?;
        }
        std::fs::write(path, text).map_err(io_error(path))?;
        if !args.quiet {
            println!("wrote {}", path.display());
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// The simulation settings of the arguments: [`SimulationSettings::default`] (the one default
/// run configuration) with what they change.
fn settings_of(args: &Args) -> Result<SimulationSettings, CliError> {
    let mut settings = SimulationSettings::default();
    if let Some(name) = &args.integrator {
        settings.method = method_named(name).map_err(CliError::Input)?;
    }
    if let Some(name) = &args.constraints {
        settings.handling = handling_named(name).map_err(CliError::Input)?;
    }
    set_baumgarte(&mut settings, args.baumgarte_alpha, args.baumgarte_beta)
        .map_err(CliError::Input)?;
    if let Some(h) = args.max_step {
        settings.step.max_step = h;
    }
    if args.newton_matrix.as_deref() == Some("differences") {
        settings.newton_matrix = NewtonMatrix::Differences;
    }
    set_numbers(&mut settings, args.tol, args.step, args.output_interval);
    Ok(settings)
}

/// The integrator of `--integrator NAME` (and of a sweep's `integrator`).
pub(crate) fn method_named(name: &str) -> Result<Method, String> {
    Method::from_name(name).ok_or_else(|| {
        let known: Vec<&str> = Method::ALL.iter().map(|m| m.name()).collect();
        format!("unknown integrator {name:?} (one of {})", known.join(", "))
    })
}

/// The constraint handling of `--constraints NAME` (and of a sweep's `constraints`).
pub(crate) fn handling_named(name: &str) -> Result<ConstraintHandling, String> {
    ConstraintHandling::from_name(name).ok_or_else(|| {
        format!("unknown constraint handling {name:?} (partitioning, projection, baumgarte, none)")
    })
}

/// Applies `--baumgarte-alpha` and `--baumgarte-beta` (and a sweep's `baumgarte_alpha`,
/// `baumgarte_beta`) to `settings`: finite and ≥ 0, and only with Baumgarte's handling.
pub(crate) fn set_baumgarte(
    settings: &mut SimulationSettings,
    alpha: Option<f64>,
    beta: Option<f64>,
) -> Result<(), String> {
    if alpha.is_none() && beta.is_none() {
        return Ok(());
    }
    let ConstraintHandling::Baumgarte {
        alpha: old_alpha,
        beta: old_beta,
    } = settings.handling
    else {
        return Err(format!(
            "Baumgarte's gains are set, but the constraint handling is {} (they need baumgarte)",
            settings.handling.name()
        ));
    };
    let gain = |name: &str, value: Option<f64>, old: f64| match value {
        Some(v) if !(v.is_finite() && v >= 0.0) => Err(format!(
            "Baumgarte's {name} is {v}: it must be finite and ≥ 0 (1/s)"
        )),
        Some(v) => Ok(v),
        None => Ok(old),
    };
    settings.handling = ConstraintHandling::Baumgarte {
        alpha: gain("alpha", alpha, old_alpha)?,
        beta: gain("beta", beta, old_beta)?,
    };
    Ok(())
}

/// Applies `--tol`, `--step` and `--output-interval` (and a sweep's `tol`, `step`,
/// `output_interval`) to `settings`.
pub(crate) fn set_numbers(
    settings: &mut SimulationSettings,
    tol: Option<f64>,
    step: Option<f64>,
    output_interval: Option<f64>,
) {
    if let Some(tol) = tol {
        settings.step.rtol = tol;
        settings.step.atol = tol;
    }
    if let Some(h) = step {
        settings.step.fixed_step = Some(h);
        settings.step.max_step = settings.step.max_step.max(h);
    }
    if let Some(interval) = output_interval {
        settings.output_interval = interval;
    }
}

/// A run set up as `stewart run` simulates it: on the scene variant the run names (else the
/// scene that defines it), with the model asked for (else the fastest), a controlled run stopped
/// when a leg leaves its stroke, and the settings' end time the run's unless one is given.
pub(crate) struct Prepared<'a> {
    /// The scene simulated on.
    pub scene: &'a Scene,
    /// The model of Eq. (3).
    pub model: &'a dyn Model,
    /// Which model that is.
    pub kind: ModelKind,
    /// Start, inputs and events.
    pub experiment: Experiment<'a>,
    /// The settings, with the end time.
    pub settings: SimulationSettings,
}

impl Prepared<'_> {
    /// Simulates the run from its start, passing every output sample to `observer`.
    pub fn simulate(
        &mut self,
        observer: &mut dyn Observer,
    ) -> Result<RunState, Box<SimulationFailure>> {
        let start = self.experiment.start.clone();
        simulate(
            self.model,
            self.scene,
            &mut self.experiment.inputs,
            &start,
            &self.settings,
            observer,
        )
    }
}

/// Sets up `run` of `scene_of_runs` ([`Prepared`]) and hands it to `body`.
pub(crate) fn with_prepared<T>(
    scene_of_runs: &Scene,
    run: &Run,
    asked: Option<ModelKind>,
    settings: &SimulationSettings,
    t_end: Option<f64>,
    body: impl FnOnce(Prepared<'_>) -> Result<T, CliError>,
) -> Result<T, CliError> {
    let variant;
    let scene = match &run.scene {
        Some(name) => {
            variant = load_scene(name)?;
            &variant
        }
        None => scene_of_runs,
    };
    let settings = SimulationSettings {
        t_end: t_end.unwrap_or(run.t_end),
        ..*settings
    };
    let winds = WindTables::default();
    with_prepared_on(scene_of_runs, scene, run, asked, &settings, &winds, body)
}

/// [`with_prepared`] on `scene` (the variant `run` names, already loaded, or `scene_of_runs`)
/// with `settings` as they are (their end time included) and the wind's table from `winds`.
pub(crate) fn with_prepared_on<T>(
    scene_of_runs: &Scene,
    scene: &Scene,
    run: &Run,
    asked: Option<ModelKind>,
    settings: &SimulationSettings,
    winds: &WindTables,
    body: impl FnOnce(Prepared<'_>) -> Result<T, CliError>,
) -> Result<T, CliError> {
    let models = SceneModels::of(scene);
    let (model, kind) = choose_model(&models, asked)?;
    let mut experiment = prepare_experiment_sharing(model, scene, run, winds)
        .map_err(|e| CliError::Input(format!("{}: {e}", scene_of_runs.name)))?;
    if run.controller.is_some() {
        experiment.inputs.stop_outside_stroke(scene);
    }
    let settings = *settings;
    body(Prepared {
        scene,
        model,
        kind,
        experiment,
        settings,
    })
}

/// Simulates one run into `dir` with `settings` (its end time the run's unless `--t-end` gives
/// one) and reports on it.
fn run_one(
    scene_of_runs: &Scene,
    run: &Run,
    args: &Args,
    settings: &SimulationSettings,
    dir: &Path,
) -> Result<RunOutcome, CliError> {
    with_prepared(
        scene_of_runs,
        run,
        args.model,
        settings,
        args.t_end,
        |mut prepared| {
            if let Some(path) = &args.initial_state {
                continue_from(&mut prepared, run, path)?;
            }
            write_run(scene_of_runs, run, args, prepared, dir)
        },
    )
}

/// The controller of `run` on `scene` as a state file records it (its state at `t` from
/// `controller`), so that a continued run can tell whether the state is its own.
fn saved_controller(scene: &Scene, run: &Run, state: ControllerState) -> Option<SavedController> {
    let settings = serde_json::to_value(ControllerSetup::of(run.controller.as_ref()?)).ok()?;
    Some(SavedController {
        scene_fingerprint: format!("{:016x}", model_spec::fingerprint(scene)),
        settings,
        step: run.step.into(),
        state,
    })
}

/// Starts `prepared` from the state file at `path`: its `t`, `q`, `qd` (the run's actuator
/// forces), and for a run with a controller the controller's state, which must be of this run's
/// controller on this scene.
fn continue_from(prepared: &mut Prepared<'_>, run: &Run, path: &Path) -> Result<(), CliError> {
    let layout = prepared.model.layout();
    let mut state = StateFile::load(path, layout.coordinates(), layout.actuators())?;
    let refuse = |why: String| CliError::Input(format!("{}: {why}", path.display()));
    match (run.controller.is_some(), state.controller.take()) {
        (false, None) => {}
        (false, Some(_)) => {
            return Err(refuse(format!(
                "the state holds a controller's state, but run {} has no controller",
                run.name
            )))
        }
        (true, None) => {
            return Err(refuse(format!(
                "run {} has a controller, and the state holds none (it is not the final state \
                 of a completed run with a controller)",
                run.name
            )))
        }
        (true, Some(saved)) => {
            let expected = saved_controller(prepared.scene, run, saved.state.clone())
                .ok_or_else(|| refuse("the controller's settings cannot be recorded".into()))?;
            if saved.scene_fingerprint != expected.scene_fingerprint {
                return Err(refuse(format!(
                    "the controller's state is of another scene (fingerprint {}, this one {})",
                    saved.scene_fingerprint, expected.scene_fingerprint
                )));
            }
            if saved.settings != expected.settings || saved.step != expected.step {
                return Err(refuse(format!(
                    "the controller's state is of another controller (settings {}, step {:?}; \
                     run {} has {}, step {:?})",
                    saved.settings, saved.step, run.name, expected.settings, expected.step
                )));
            }
            let controller = prepared.experiment.inputs.controller_mut();
            if let Some(controller) = controller {
                controller
                    .set_state(&saved.state)
                    .map_err(|e| refuse(e.to_string()))?;
            }
        }
    }
    if state.t >= prepared.settings.t_end {
        return Err(CliError::Input(format!(
            "{}: the state's t = {} s is not before the end time {} s (--t-end)",
            path.display(),
            state.t,
            prepared.settings.t_end
        )));
    }
    let start = &mut prepared.experiment.start;
    start.t = state.t;
    if let Some(q) = state.q {
        start.q = q;
    }
    if let Some(qd) = state.qd {
        start.qd = qd;
    }
    Ok(())
}

/// Simulates the prepared run into `dir` and reports on it.
fn write_run(
    scene_of_runs: &Scene,
    run: &Run,
    args: &Args,
    mut prepared: Prepared<'_>,
    dir: &Path,
) -> Result<RunOutcome, CliError> {
    let model_name = prepared.kind.name();
    let scene = prepared.scene;
    let settings = prepared.settings;
    let wind = prepared.experiment.inputs.wind().cloned();
    let t_start = prepared.experiment.start.t;
    let platform_step = prepared.experiment.step;
    std::fs::create_dir_all(dir).map_err(io_error(dir))?;
    let (csv_path, summary_path) = output_files(dir);
    let mut csv =
        TrajectoryCsv::create_with_options(&csv_path, scene, wind, args.output_velocities)
            .map_err(io_error(&csv_path))?;
    let bar = (!args.quiet && std::io::stderr().is_terminal()).then(|| {
        let bar = ProgressBar::new(((settings.t_end - t_start) * 1000.0) as u64);
        bar.set_style(
            ProgressStyle::with_template(
                "{elapsed_precise} [{bar:40}] {msg} simulated ms {pos}/{len} (eta {eta})",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        bar.set_message(format!("{} {}", scene_of_runs.name, run.name));
        bar
    });
    let mut observer = WithProgress {
        inner: &mut csv,
        bar,
        t_start,
        last_forces: None,
    };
    // a summary from the start, so that an interrupted run still says what it was
    let nothing_yet = runtime::sim::Diagnostics::default();
    let scene_file = model_spec::find_scene(&args.scene)?;
    let setup = RunSetup::of(
        &scene_file,
        scene_of_runs,
        run,
        scene,
        args.initial_state.as_deref(),
    );
    let running = Summary {
        scene: &scene_of_runs.name,
        run: &run.name,
        model: model_name,
        crate_version: env!("CARGO_PKG_VERSION"),
        settings: &settings,
        outcome: Outcome::Running,
        diagnostics: &nothing_yet,
        setup: Some(&setup),
        final_state: None,
    };
    write_summary(&summary_path, &running).map_err(io_error(&summary_path))?;
    let result = prepared.simulate(&mut observer);
    if let Some(bar) = &observer.bar {
        bar.finish_and_clear();
    }
    let last_forces = observer.last_forces.take();
    drop(csv);
    let (outcome, reached) = match &result {
        Ok(done) => (Outcome::Completed, done),
        Err(failure) if interrupted() => (
            Outcome::Interrupted {
                t: failure.last_good.state.t,
            },
            &failure.last_good,
        ),
        Err(failure) => (Outcome::failed(failure), &failure.last_good),
    };
    let diagnostics = &reached.diagnostics;
    let final_state = StateFile {
        t: reached.state.t,
        q: Some(reached.state.q.clone()),
        qd: Some(reached.state.qd.clone()),
        // the forces of the last sample, when it is the state reached
        u: last_forces
            .filter(|(t, _)| *t == reached.state.t)
            .map(|(_, u)| u),
        // the controller as it is at the end: of the state reached only when the run completed
        controller: match (&outcome, prepared.experiment.inputs.controller()) {
            (Outcome::Completed, Some(controller)) => {
                saved_controller(scene, run, controller.state())
            }
            _ => None,
        },
    };
    let mut line = RunLine {
        run: run.name.clone(),
        model: model_name.to_string(),
        period: run.controller.as_ref().map(|c| c.period),
        outcome: outcome.clone(),
        diagnostics: diagnostics.clone(),
        report: None,
        growth: None,
        envelope: None,
    };
    let summary = Summary {
        outcome: outcome.clone(),
        diagnostics,
        final_state: Some(final_state),
        ..running
    };
    write_summary(&summary_path, &summary).map_err(io_error(&summary_path))?;
    if interrupted() {
        // no report nor animation: the user asked to stop
        return Ok(RunOutcome {
            verdict: outcome.describe().to_string(),
            line,
        });
    }
    if !args.quiet {
        let d = diagnostics;
        let s = &d.integrator;
        println!(
            "\n{} / {} ({} model) with {} and {}: reached t = {} s",
            scene_of_runs.name,
            run.name,
            model_name,
            settings.method.name(),
            settings.handling.name(),
            d.t_final
        );
        println!(
            "  steps {} accepted, {} rejected; {} evaluations; step {:.3e} … {:.3e} s; {} time events; wall {:.2} s",
            s.accepted, s.rejected, s.rhs_evaluations, s.min_step, s.max_step, d.time_events, d.wall_time_s
        );
        if s.jacobian_evaluations > 0 {
            println!(
                "  {} Newton iterations, {} Newton matrices ({}), {} factorizations",
                s.newton_iterations,
                s.jacobian_evaluations,
                settings.newton_matrix.name(),
                s.factorizations
            );
        }
        println!(
            "  max |Φ| {:.2e}, max |Φq q̇| {:.2e}, max |pᵀp − 1| {:.2e}, {} state events, {} restarts",
            d.max_constraint_residual,
            d.max_velocity_residual,
            d.max_norm_error,
            d.state_events.len(),
            d.restarts
        );
        if let Some(e) = &d.energy {
            println!(
                "  energy drift {:.3e} J ({:.2e} of the largest kinetic energy)",
                e.max_drift, e.relative_drift
            );
        }
    }
    // the animation of any scene's run, also of one the report does not apply to; a run with
    // too little to show (no sample) is said so, and the next run goes on
    let animation = if args.no_animation {
        None
    } else {
        match write_animation(dir, scene, Some(run), &AnimationOptions::default()) {
            Ok(path) => Some(path),
            Err(e) => {
                eprintln!("{} / {}: no animation: {e}", scene_of_runs.name, run.name);
                None
            }
        }
    };
    if scene.hexapod.is_none() {
        return mechanism_report(scene_of_runs, run, args, dir, animation.as_deref(), line);
    }
    // the report: RMS table, reduction factors, verdict, plots, report.md
    let mut options = ReportOptions::for_scene(scene);
    options.platform_step = platform_step;
    let report = match report::write_run_report(dir, &options) {
        Ok(report) => report,
        Err(e) => {
            // a run that stopped at once: say so and go on
            let verdict = format!("no report: {e}; outcome {}", outcome.describe());
            eprintln!("{} / {}: {verdict}", scene_of_runs.name, run.name);
            if let (Some(path), false) = (&animation, args.quiet) {
                println!("  wrote {}\n  {}", path.display(), open_hint(path));
            }
            return Ok(RunOutcome { verdict, line });
        }
    };
    let mut verdict = match &report.verdict {
        Verdict::Bounded => "bounded".to_string(),
        Verdict::Diverged { t, reason } => format!("DIVERGED at t = {t:.2} s: {reason}"),
    };
    if let Verdict::Diverged { t, .. } = &report.verdict {
        let trajectory = report::Trajectory::load(&csv_path)?;
        if let Some(growth) = analyse_divergence(&trajectory, &options, *t, line.period) {
            let text = growth.describe();
            verdict = format!("{verdict}; {text}");
            append_divergence(dir, &text).map_err(io_error(&dir.join(report::REPORT_FILE)))?;
            line.growth = Some(text);
        }
    }
    if let (Verdict::Bounded, Some(period)) = (&report.verdict, line.period) {
        let trajectory = report::Trajectory::load(&csv_path)?;
        line.envelope = growth_check(&trajectory, &options, period);
    }
    if matches!(report.verdict, Verdict::Diverged { .. }) {
        eprintln!("{} / {}: {verdict}", scene_of_runs.name, run.name);
    }
    let animation_file = animation
        .as_ref()
        .and_then(|path| path.file_name()?.to_str());
    write_report_html(dir, animation_file)?;
    if !args.quiet {
        print!("{}", report::console_table(&report));
        println!(
            "  wrote {}, {}, {} and {} plots",
            csv_path.display(),
            summary_path.display(),
            dir.join(report::REPORT_FILE).display(),
            report.plots.len()
        );
        if let Some(path) = &animation {
            println!("  wrote {}", path.display());
        }
        println!("  {}", open_hint(&dir.join(REPORT_HTML_FILE)));
    }
    line.report = Some(report);
    Ok(RunOutcome { verdict, line })
}

/// Reports on the run in `dir` of a scene without a hexapod ([`report::write_mechanism_report`]):
/// the bodies' motion, the constraint residual and the energy.
fn mechanism_report(
    scene_of_runs: &Scene,
    run: &Run,
    args: &Args,
    dir: &Path,
    animation: Option<&Path>,
    line: RunLine,
) -> Result<RunOutcome, CliError> {
    let animation_file = animation.and_then(|path| path.file_name()?.to_str());
    if let Outcome::Failed { message, .. } = &line.outcome {
        eprintln!("{} / {}: {message}", scene_of_runs.name, run.name);
    }
    let verdict = match report::write_mechanism_report(dir) {
        Ok(report) => {
            write_report_html(dir, animation_file)?;
            if !args.quiet {
                println!("  {}", report.describe());
                println!(
                    "  wrote {} and {} plots",
                    dir.join(report::REPORT_FILE).display(),
                    report.plots.len()
                );
                if let Some(path) = animation {
                    println!("  wrote {}", path.display());
                }
                println!("  {}", open_hint(&dir.join(REPORT_HTML_FILE)));
            }
            report.describe()
        }
        Err(e) => {
            // a run that stopped at once: say so and go on
            let verdict = format!("no report: {e}; outcome {}", line.outcome.describe());
            eprintln!("{} / {}: {verdict}", scene_of_runs.name, run.name);
            if let (Some(path), false) = (animation, args.quiet) {
                println!("  wrote {}\n  {}", path.display(), open_hint(path));
            }
            verdict
        }
    };
    Ok(RunOutcome { verdict, line })
}

/// Appends the divergence analysis to the run's report.md.
fn append_divergence(dir: &Path, text: &str) -> std::io::Result<()> {
    use std::io::Write as _;
    let mut file = std::fs::OpenOptions::new()
        .append(true)
        .open(dir.join(report::REPORT_FILE))?;
    writeln!(file, "\n## Divergence\n\n{text}")
}
