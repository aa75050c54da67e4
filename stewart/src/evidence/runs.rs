//! Whole-run timings (what `stewart bench SCENE --runs` prints): each of a scene's bench runs
//! (`bench = true` in the scene, else its default runs) simulated with every combination of
//! [`METHODS`] and [`HANDLINGS`] at the default settings, timed apart in its three parts — set-up
//! (statics, wind table, controller), simulation, output (the trajectory CSV, `report.md` and the
//! plots, written to a scratch directory) — with its steps, evaluations, time per evaluation and
//! its ratio to the bare kernel (`state → q̈, λ` of [`crate::bench::evaluation_ns`]), and the error of
//! its tracked bodies' positions against a tight-tolerance solution of the same run.
//!
//! Times are medians of repeated runs and vary with the machine's load (reported beside them,
//! [`Conditions`]), so they are a report, never a test.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use model_spec::Scene;
use serde::Serialize;

use super::{median, pose_errors, prepare_case, tracked_bodies, EvidenceError, PoseRecorder};
use crate::conditions::Conditions;
use crate::output::TrajectoryCsv;
use crate::report::{write_run_report, ReportOptions};
use runtime::constraints::ConstraintHandling;
use runtime::integrate::Method;
use runtime::sim::{simulate, Observer, Sample, SimulationSettings};
use runtime::Model;

/// The integrators every bench run is timed with.
pub const METHODS: [Method; 3] = [Method::Dopri5, Method::Adams, Method::Rk4];

/// The constraint handlings every bench run is timed with.
pub const HANDLINGS: [ConstraintHandling; 2] = [
    ConstraintHandling::Projection,
    ConstraintHandling::Partitioning,
];

/// Tolerance (rtol = atol) of the tight solution the errors are taken against (DOPRI5 with
/// projection).
pub const TIGHT_TOLERANCE: f64 = 1e-10;

/// What `stewart bench --runs` does.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RunsOptions {
    /// The runs (default: the scene's [`Scene::bench_runs`]).
    pub runs: Vec<String>,
    /// End time instead of each run's, s.
    pub t_end: Option<f64>,
    /// Largest step instead of the default settings', s.
    pub max_step: Option<f64>,
    /// Timed runs per setting; the times are their medians.
    pub repeats: usize,
}

/// One run with one integrator and constraint handling.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RunTiming {
    /// The scene's run.
    pub run: String,
    /// Integrator name.
    pub method: &'static str,
    /// Constraint handling name.
    pub handling: &'static str,
    /// Simulated time, s.
    pub t_end: f64,
    /// Accepted and rejected steps.
    pub steps: usize,
    /// Rejected steps.
    pub rejected: usize,
    /// Right-hand-side evaluations.
    pub evaluations: usize,
    /// Newton iterations on the constraints.
    pub constraint_iterations: usize,
    /// Set-up (statics, wind, controller), ms (median).
    pub setup_ms: f64,
    /// Simulation, ms (median).
    pub simulate_ms: f64,
    /// Writing the trajectory CSV, `report.md` and the plots, ms (median).
    pub output_ms: f64,
    /// `simulate_ms` per evaluation, µs.
    pub us_per_evaluation: f64,
    /// `us_per_evaluation` over the bare kernel's time.
    pub over_kernel: f64,
    /// Largest position error of each tracked body against the tight solution over the samples
    /// both reached, m.
    pub position_error_m: Vec<(String, f64)>,
    /// Why the run stopped early, if it did.
    pub failure: Option<String>,
}

/// What [`measure`] measured.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RunsReport {
    /// Scene name.
    pub scene: String,
    /// Which model was timed (`generated` when compiled in and current).
    pub model: &'static str,
    /// Where and under what load it was measured.
    pub conditions: Conditions,
    /// The options.
    pub options: RunsOptions,
    /// The bare kernel (applied forces and accelerations), µs per call.
    pub kernel_us: f64,
    /// Per run, [`METHODS`] × [`HANDLINGS`] in order.
    pub timings: Vec<RunTiming>,
}

/// Keeps every output sample, to write them afterwards (an [`Observer`]).
#[derive(Default)]
struct SampleRecorder {
    samples: Vec<OwnedSample>,
}

/// An owned [`Sample`].
struct OwnedSample {
    t: f64,
    q: Vec<f64>,
    qd: Vec<f64>,
    u: Vec<f64>,
    constraint_residual: f64,
    energy: f64,
}

impl Observer for SampleRecorder {
    fn sample(&mut self, s: &Sample<'_>) -> std::io::Result<()> {
        self.samples.push(OwnedSample {
            t: s.t,
            q: s.q.to_vec(),
            qd: s.qd.to_vec(),
            u: s.u.to_vec(),
            constraint_residual: s.constraint_residual,
            energy: s.energy,
        });
        Ok(())
    }
}

impl SampleRecorder {
    /// The positions of the samples, for [`pose_errors`].
    fn poses(&self) -> PoseRecorder {
        PoseRecorder {
            times: self.samples.iter().map(|s| s.t).collect(),
            q: self.samples.iter().map(|s| s.q.clone()).collect(),
        }
    }
}

/// What one timed simulation gave.
struct Timed {
    setup_s: f64,
    wind: Option<runtime::control::wind::Wind>,
    platform_step: Option<[f64; 3]>,
    simulate_s: f64,
    settings: SimulationSettings,
    recorder: SampleRecorder,
    diagnostics: runtime::sim::Diagnostics,
    failure: Option<String>,
}

/// Sets up and simulates `run` of `scene` on `model` with `settings` (its end time the run's or
/// `t_end`).
fn simulate_run(
    model: &dyn Model,
    scene: &Scene,
    run: &str,
    t_end: Option<f64>,
    settings: &SimulationSettings,
) -> Result<Timed, EvidenceError> {
    let start = Instant::now();
    let mut experiment = prepare_case(model, scene, run, t_end, false)?;
    let setup_s = start.elapsed().as_secs_f64();
    let settings = SimulationSettings {
        t_end: experiment.t_end,
        ..*settings
    };
    let mut recorder = SampleRecorder::default();
    let result = simulate(
        model,
        scene,
        &mut experiment.inputs,
        &experiment.start,
        &settings,
        &mut recorder,
    );
    let (diagnostics, failure) = match result {
        Ok(done) => (done.diagnostics, None),
        Err(f) => (f.last_good.diagnostics.clone(), Some(f.to_string())),
    };
    Ok(Timed {
        setup_s,
        wind: experiment.inputs.wind().cloned(),
        platform_step: experiment.step,
        simulate_s: diagnostics.wall_time_s,
        settings,
        recorder,
        diagnostics,
        failure,
    })
}

/// Writes what `stewart run` writes for `timed` (trajectory CSV, `summary.json`, `report.md`,
/// plots) into `dir`; returns the time it took, s.
fn write_output(
    scene: &Scene,
    run: &str,
    model_name: &str,
    timed: &Timed,
    dir: &Path,
) -> Result<f64, EvidenceError> {
    let io = |e: std::io::Error| EvidenceError::Options(format!("{}: {e}", dir.display()));
    std::fs::create_dir_all(dir).map_err(io)?;
    let start = Instant::now();
    let (csv_path, summary_path) = crate::output::output_files(dir);
    let mut csv =
        TrajectoryCsv::create_with_wind(&csv_path, scene, timed.wind.clone()).map_err(io)?;
    for s in &timed.recorder.samples {
        csv.sample(&Sample {
            t: s.t,
            q: &s.q,
            qd: &s.qd,
            u: &s.u,
            constraint_residual: s.constraint_residual,
            energy: s.energy,
        })
        .map_err(io)?;
    }
    drop(csv);
    let summary = crate::output::Summary {
        scene: &scene.name,
        run,
        model: model_name,
        crate_version: env!("CARGO_PKG_VERSION"),
        settings: &timed.settings,
        outcome: crate::output::Outcome::Completed,
        diagnostics: &timed.diagnostics,
        setup: None,
        final_state: None,
    };
    crate::output::write_summary(&summary_path, &summary).map_err(io)?;
    let mut options = ReportOptions::for_scene(scene);
    options.platform_step = timed.platform_step;
    write_run_report(dir, &options)
        .map_err(|e| EvidenceError::Options(format!("report of {run}: {e}")))?;
    Ok(start.elapsed().as_secs_f64())
}

/// Times the whole runs of `scene` on `model` (`model_name` for the report) with `options`;
/// `progress` hears of every timing. Writes scratch output under `scratch` (removed after).
pub fn measure(
    scene: &Scene,
    model: &dyn Model,
    model_name: &'static str,
    options: &RunsOptions,
    scratch: &Path,
    progress: &mut dyn FnMut(&RunTiming),
) -> Result<RunsReport, EvidenceError> {
    if options.repeats == 0 || options.t_end.is_some_and(|t| t <= 0.0) {
        return Err(EvidenceError::Options(
            "need repeats ≥ 1 and t_end > 0".into(),
        ));
    }
    let conditions = Conditions::start();
    let kernel_us = 1e-3
        * crate::bench::evaluation_ns(model, &scene.initial_coordinates(), Duration::from_secs(1));
    let bodies = tracked_bodies(scene);
    let mut timings = Vec::new();
    for run in &options.runs {
        let mut base = SimulationSettings::default();
        if let Some(h) = options.max_step {
            base.step.max_step = h;
        }
        let tight_settings = SimulationSettings {
            step: runtime::integrate::StepSettings {
                rtol: TIGHT_TOLERANCE,
                atol: TIGHT_TOLERANCE,
                ..base.step
            },
            ..base
        };
        let tight = simulate_run(model, scene, run, options.t_end, &tight_settings)?;
        if let Some(message) = tight.failure {
            return Err(EvidenceError::TightSolution {
                method: Method::Dopri5.name(),
                tol: TIGHT_TOLERANCE,
                message,
            });
        }
        let reference = tight.recorder.poses();
        for method in METHODS {
            for handling in HANDLINGS {
                let settings = SimulationSettings {
                    method,
                    handling,
                    ..base
                };
                let mut times = Vec::new();
                let mut last = None;
                for _ in 0..options.repeats {
                    let timed = simulate_run(model, scene, run, options.t_end, &settings)?;
                    times.push((timed.setup_s, timed.simulate_s));
                    last = Some(timed);
                }
                let Some(timed) = last else { continue };
                let output_s = if timed.failure.is_none() {
                    let dir = scratch.join(run);
                    let written: Result<Vec<f64>, _> = (0..options.repeats)
                        .map(|_| write_output(scene, run, model_name, &timed, &dir))
                        .collect();
                    median(&written?)
                } else {
                    f64::NAN
                };
                let d = &timed.diagnostics;
                let simulate_ms = 1e3 * median(&times.iter().map(|t| t.1).collect::<Vec<_>>());
                let evaluations = d.integrator.rhs_evaluations;
                let us_per_evaluation = 1e3 * simulate_ms / evaluations.max(1) as f64;
                let poses = timed.recorder.poses();
                let timing = RunTiming {
                    run: run.clone(),
                    method: method.name(),
                    handling: handling.name(),
                    t_end: d.t_final,
                    steps: d.integrator.accepted + d.integrator.rejected,
                    rejected: d.integrator.rejected,
                    evaluations,
                    constraint_iterations: d.constraint_newton_iterations,
                    setup_ms: 1e3 * median(&times.iter().map(|t| t.0).collect::<Vec<_>>()),
                    simulate_ms,
                    output_ms: 1e3 * output_s,
                    us_per_evaluation,
                    over_kernel: us_per_evaluation / kernel_us,
                    position_error_m: bodies
                        .iter()
                        .map(|&b| {
                            let e = pose_errors(&poses, &reference, &[b]);
                            (scene.bodies[b].name.clone(), e.position)
                        })
                        .collect(),
                    failure: timed.failure.clone(),
                };
                progress(&timing);
                timings.push(timing);
            }
        }
    }
    std::fs::remove_dir_all(scratch).ok();
    Ok(RunsReport {
        scene: scene.name.clone(),
        model: model_name,
        conditions: conditions.finish(),
        options: options.clone(),
        kernel_us,
        timings,
    })
}

impl RunsReport {
    /// The report as a Markdown table, with the load average and the kernel time it is relative to.
    pub fn markdown(&self) -> String {
        let mut out = format!(
            "Whole runs of `{}` ({} model), bare kernel {:.2} µs per evaluation. {}\n\n",
            self.scene,
            self.model,
            self.kernel_us,
            self.conditions.sentence()
        );
        out.push_str(
            "| run | integrator | constraints | steps | evaluations | set-up ms | simulation ms \
             | output ms | µs / evaluation | × kernel | position error, m |\n",
        );
        out.push_str("|---|---|---|---:|---:|---:|---:|---:|---:|---:|---|\n");
        for t in &self.timings {
            let errors: Vec<String> = t
                .position_error_m
                .iter()
                .map(|(body, e)| format!("{body} {e:.1e}"))
                .collect();
            let errors = match &t.failure {
                Some(f) => format!("failed: {f}"),
                None => errors.join(", "),
            };
            out.push_str(&format!(
                "| {} | {} | {} | {} | {} | {:.1} | {:.1} | {:.1} | {:.2} | {:.2} | {} |\n",
                t.run,
                t.method,
                t.handling,
                t.steps,
                t.evaluations,
                t.setup_ms,
                t.simulate_ms,
                t.output_ms,
                t.us_per_evaluation,
                t.over_kernel,
                errors
            ));
        }
        out
    }
}

/// A scratch directory for the output of [`measure`], unique to this process.
pub fn scratch_dir() -> PathBuf {
    std::env::temp_dir().join(format!("stewart-bench-runs-{}", std::process::id()))
}
