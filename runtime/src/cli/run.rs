//! `stewart run SCENE`: simulate one of the scene's runs and write `trajectory.csv` and
//! `summary.json` to the output directory (default `out/<scene>/<run>/`).

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

use indicatif::{ProgressBar, ProgressStyle};

use super::{choose_model, load_scene, CliError, ModelKind};
use crate::constraint_handling::ConstraintHandling;
use crate::integrate::Method;
use crate::output::{output_files, write_summary, Summary, TrajectoryCsv};
use crate::simulate::{prepare_run, simulate, Observer, Sample, SimulationSettings};

/// Arguments of `stewart run`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Scene file, or the name of a scene in model-spec/scenes/ (e.g. fast-cabin).
    scene: String,
    /// Which of the scene's runs (default: the first one listed).
    #[arg(long)]
    run: Option<String>,
    /// Integrator: rk4, dopri5, adams (the seed paper's) or radau5 (implicit, for stiff cases).
    #[arg(long, default_value = "adams")]
    integrator: String,
    /// Constraint handling: partitioning (the paper's), projection, baumgarte or none.
    #[arg(long, default_value = "partitioning")]
    constraints: String,
    /// Relative and absolute tolerance of the adaptive integrators.
    #[arg(long, default_value_t = 1e-8, conflicts_with = "step")]
    tol: f64,
    /// Fixed step, s (RK4's step; turns the error control of the others off).
    #[arg(long)]
    step: Option<f64>,
    /// Which implementation of Eq. (3) (default: generated when the scene is compiled in, else
    /// reference).
    #[arg(long, value_enum)]
    model: Option<ModelKind>,
    /// End time, s (default: the run's).
    #[arg(long)]
    t_end: Option<f64>,
    /// Interval of the output samples, s.
    #[arg(long, default_value_t = 0.02)]
    output_interval: f64,
    /// Output directory (default out/<scene>/<run>/).
    #[arg(long)]
    out: Option<PathBuf>,
    /// No progress bar and no summary table.
    #[arg(long)]
    quiet: bool,
}

/// Passes samples to the CSV and moves the progress bar.
struct WithProgress<'a, O: Observer> {
    inner: &'a mut O,
    bar: Option<ProgressBar>,
    t_start: f64,
}

impl<O: Observer> Observer for WithProgress<'_, O> {
    fn sample(&mut self, sample: &Sample<'_>) -> std::io::Result<()> {
        if let Some(bar) = &self.bar {
            bar.set_position(((sample.t - self.t_start) * 1000.0) as u64);
        }
        self.inner.sample(sample)
    }
}

/// Runs `stewart run`.
pub fn run(args: &Args) -> Result<ExitCode, CliError> {
    let scene = load_scene(&args.scene)?;
    let runs = &scene.settings.runs;
    let run = match &args.run {
        Some(name) => runs.iter().find(|r| &r.name == name).ok_or_else(|| {
            let known: Vec<&str> = runs.iter().map(|r| r.name.as_str()).collect();
            CliError::Input(format!(
                "scene {} has no run {name:?} (runs: {})",
                scene.name,
                known.join(", ")
            ))
        })?,
        None => runs
            .first()
            .ok_or_else(|| CliError::Input(format!("scene {} defines no [[runs]]", scene.name)))?,
    };
    let method = Method::from_name(&args.integrator).ok_or_else(|| {
        let known: Vec<&str> = Method::ALL.iter().map(|m| m.name()).collect();
        CliError::Input(format!(
            "unknown integrator {:?} (one of {})",
            args.integrator,
            known.join(", ")
        ))
    })?;
    let handling = ConstraintHandling::from_name(&args.constraints).ok_or_else(|| {
        CliError::Input(format!(
            "unknown constraint handling {:?} (partitioning, projection, baumgarte, none)",
            args.constraints
        ))
    })?;
    let (model_name, model) = choose_model(args.model, &scene)?;
    let mut prepared = prepare_run(model.as_ref(), &scene, run)?;
    let mut settings = SimulationSettings {
        method,
        handling,
        t_end: args.t_end.unwrap_or(prepared.t_end),
        output_interval: args.output_interval,
        ..SimulationSettings::default()
    };
    settings.step.rtol = args.tol;
    settings.step.atol = args.tol;
    settings.step.fixed_step = args.step;
    if let Some(h) = args.step {
        settings.step.max_step = settings.step.max_step.max(h);
    }

    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(&scene.name).join(&run.name));
    let io = |path: &PathBuf| {
        let path = path.clone();
        move |source| CliError::Io { path, source }
    };
    std::fs::create_dir_all(&dir).map_err(io(&dir))?;
    let (csv_path, summary_path) = output_files(&dir);
    let mut csv = TrajectoryCsv::create(&csv_path, &scene).map_err(io(&csv_path))?;
    let bar = (!args.quiet && std::io::stderr().is_terminal()).then(|| {
        let bar = ProgressBar::new(((settings.t_end - prepared.start.t) * 1000.0) as u64);
        bar.set_style(
            ProgressStyle::with_template(
                "{elapsed_precise} [{bar:40}] {msg} simulated ms {pos}/{len} (eta {eta})",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        bar.set_message(format!("{} {}", scene.name, run.name));
        bar
    });
    let mut observer = WithProgress {
        inner: &mut csv,
        bar,
        t_start: prepared.start.t,
    };
    // a summary from the start, so that an interrupted run still says what it was
    let nothing_yet = crate::simulate::Diagnostics::default();
    let running = Summary {
        scene: &scene.name,
        run: &run.name,
        model: model_name,
        crate_version: env!("CARGO_PKG_VERSION"),
        settings: &settings,
        outcome: "running".to_string(),
        diagnostics: &nothing_yet,
    };
    write_summary(&summary_path, &running).map_err(io(&summary_path))?;
    let start = prepared.start.clone();
    let result = simulate(
        model.as_ref(),
        &scene,
        &mut prepared.inputs,
        &start,
        &settings,
        &mut observer,
    );
    if let Some(bar) = &observer.bar {
        bar.finish_and_clear();
    }
    let (outcome, diagnostics, failed) = match &result {
        Ok(done) => ("ok".to_string(), &done.diagnostics, false),
        Err(failure) => (failure.to_string(), &failure.last_good.diagnostics, true),
    };
    let summary = Summary {
        outcome: outcome.clone(),
        diagnostics,
        ..running
    };
    write_summary(&summary_path, &summary).map_err(io(&summary_path))?;
    if !args.quiet {
        let d = diagnostics;
        let s = &d.integrator;
        println!(
            "{} / {} with {} and {}: reached t = {} s",
            scene.name,
            run.name,
            method.name(),
            handling.name(),
            d.t_final
        );
        println!(
            "  steps {} accepted, {} rejected; {} evaluations; step {:.3e} … {:.3e} s; wall {:.2} s",
            s.accepted, s.rejected, s.rhs_evaluations, s.min_step, s.max_step, d.wall_time_s
        );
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
        if let Some(st) = &d.stroke {
            println!(
                "  leg lengths {:.4} … {:.4} m (stroke {} … {} m){}",
                st.min_length,
                st.max_length,
                st.limits[0],
                st.limits[1],
                if st.excursion {
                    ": OUTSIDE THE STROKE"
                } else {
                    ""
                }
            );
        }
        println!(
            "  wrote {} and {}",
            csv_path.display(),
            summary_path.display()
        );
    }
    if failed {
        eprintln!("error: {outcome}");
        return Ok(ExitCode::FAILURE);
    }
    Ok(ExitCode::SUCCESS)
}
