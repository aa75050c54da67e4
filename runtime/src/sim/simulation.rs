//! The loop: [`simulate`] drives a `Simulation`, a small state machine with one method per concern
//! (after Hairer's drivers): set-up, start, known-time events, restart, one step (with the location
//! of state events on it and the samples of a step that stands), the last sample. Every error ends
//! the run through the one conversion in [`simulate`], which pairs it with the last good state the
//! loop keeps in its [`RunState`].

use std::time::Instant;

use model_spec::Scene;

use crate::constraints::{ConstraintHandling, Projector, Tolerances};
use crate::forces::scene_is_conservative;
use crate::integrate::{Integrator, Stats, StepError};
use crate::Model;

use super::diagnostics::{Diagnostics, EnergyDrift, Monitor, StateEvent};
use super::inputs::Events;
use super::observer::{Observer, Sample};
use super::ode::MechanismOde;
use super::outcome::{BudgetExceeded, RunState, SimulationError, SimulationFailure};
use super::settings::SimulationSettings;
use super::setup::State;
use super::state_events::{evaluate_functions, locate_root, sign, Crossing, StateFunctions};

/// A projected run's output samples are projected only when ‖Φ‖∞ or the relative ‖Φ_q q̇‖∞ exceeds
/// this fraction of the integrator's absolute tolerance (and then to within it): well below the
/// error the interpolant carries anyway, so the samples move by far less than the run's accuracy.
/// Step ends are projected to the Newton tolerance ([`crate::constraints::Tolerances::NEWTON`]).
pub const SAMPLE_TOLERANCE: f64 = 1e-3;

/// How far the rows left out as redundant may be violated at a step end before the run stops
/// ([`SimulationError::RedundancyChanged`]), beyond what the kept rows' residual explains.
pub const REDUNDANT_ROWS_HOLD: f64 = 1e-6;

/// Simulates `model` (built from `scene`) from `start` to `settings.t_end`, with the run's
/// inputs and events `events`, handing output samples to `observer`. The initial state is first
/// projected onto the constraints (positions and velocities). On failure the error names the time and
/// the reason and carries the last good state; everything handed to the observer is finite.
pub fn simulate<M: Model + ?Sized>(
    model: &M,
    scene: &Scene,
    events: &mut dyn Events,
    start: &State,
    settings: &SimulationSettings,
    observer: &mut dyn Observer,
) -> Result<RunState, Box<SimulationFailure>> {
    let wall = Instant::now();
    let mut reached = RunState {
        state: start.clone(),
        diagnostics: Diagnostics::start(scene, start.t),
    };
    let result = Simulation::new(model, scene, events, settings, observer, &mut reached)
        .and_then(|simulation| simulation.run(wall));
    reached.diagnostics.wall_time_s = wall.elapsed().as_secs_f64();
    match result {
        Ok(()) => Ok(reached),
        Err(error) => Err(Box::new(SimulationFailure {
            error,
            last_good: reached,
        })),
    }
}

/// One run in progress: the ODE and its integrator, the last good state (in `reached`), the state
/// functions, the output grid and the workspaces between them.
struct Simulation<'s, M: Model + ?Sized, E: Events + ?Sized> {
    model: &'s M,
    scene: &'s Scene,
    settings: SimulationSettings,
    observer: &'s mut dyn Observer,
    /// The last good state and the diagnostics up to it: what a failure reports.
    reached: &'s mut RunState,
    ode: MechanismOde<'s, M, E>,
    integrator: Box<dyn Integrator>,
    monitor: Monitor,
    functions: StateFunctions,
    /// Whether the integrator restarts before the next step (an event was applied, the partition
    /// degraded).
    restart: bool,
    /// The time of the last good state where a failed step made the loop re-partition (a second
    /// failure there stops the run).
    repartitioned_after_failure_at: Option<f64>,
    /// Start time, s: the output grid is `t0 + k · interval`.
    t0: f64,
    /// Index `k` of the next output sample on the grid.
    sample_index: u64,
    /// ODE states: for (re)starts, before the step being judged, the dense output.
    y: Vec<f64>,
    y_before: Vec<f64>,
    y_dense: Vec<f64>,
    /// The full state at a trial point (a step end, a root iteration).
    q_tmp: Vec<f64>,
    qd_tmp: Vec<f64>,
    /// The state of the output sample being written (kept apart from the last good state).
    sample_q: Vec<f64>,
    sample_qd: Vec<f64>,
    u: Vec<f64>,
}

impl<'s, M: Model + ?Sized, E: Events + ?Sized> Simulation<'s, M, E> {
    /// Checks the settings, projects the initial state in `reached` onto the constraints and
    /// builds the ODE and its integrator.
    fn new(
        model: &'s M,
        scene: &'s Scene,
        events: &'s mut E,
        settings: &SimulationSettings,
        observer: &'s mut dyn Observer,
        reached: &'s mut RunState,
    ) -> Result<Self, SimulationError> {
        let t0 = reached.state.t;
        if !(settings.t_end > t0 && settings.output_interval > 0.0) {
            return Err(SimulationError::Settings {
                t0,
                t_end: settings.t_end,
                output_interval: settings.output_interval,
            });
        }
        let not_started = |source| step_error(t0, &Stats::default(), source);
        let mut projector = Projector::new(model);
        let State { q, qd, .. } = &mut reached.state;
        projector.project(model, t0, q, qd).map_err(not_started)?;
        let functions = StateFunctions::new(scene, &*events, (t0, q, qd));
        let ode = MechanismOde::new(model, events, settings.handling, q, t0)
            .map_err(not_started)?
            .with_projector(projector)
            .with_newton_matrix(settings.newton_matrix);
        let dim = ode.state_len();
        let n = model.layout().coordinates();
        Ok(Simulation {
            model,
            scene,
            settings: *settings,
            observer,
            reached,
            ode,
            integrator: settings.method.build(dim, settings.step),
            monitor: Monitor::new(model),
            functions,
            restart: false,
            repartitioned_after_failure_at: None,
            t0,
            sample_index: 1,
            y: vec![0.0; dim],
            y_before: vec![0.0; dim],
            y_dense: vec![0.0; dim],
            q_tmp: vec![0.0; n],
            qd_tmp: vec![0.0; n],
            sample_q: vec![0.0; n],
            sample_qd: vec![0.0; n],
            u: vec![0.0; model.layout().actuators()],
        })
    }

    /// Runs to the end time (the budget's wall time counted from `wall`); whatever happens, the
    /// integrator's counters go into the diagnostics.
    fn run(mut self, wall: Instant) -> Result<(), SimulationError> {
        let result = self.drive(wall);
        self.reached.diagnostics.integrator = *self.integrator.stats();
        result
    }

    /// Start, then events, restarts and steps until `t_end`, then the last sample.
    fn drive(&mut self, wall: Instant) -> Result<(), SimulationError> {
        self.start()?;
        let t_end = self.settings.t_end;
        loop {
            self.apply_due_time_events()?;
            if self.restart && self.t() < t_end {
                self.restart()?;
            }
            self.restart = false;
            if self.t() >= t_end {
                break;
            }
            self.check_budget(wall)?;
            self.step()?;
        }
        self.final_sample()?;
        self.reached.diagnostics.constraint_newton_iterations = self.newton_iterations();
        Ok(())
    }

    /// Time of the last good state, s.
    fn t(&self) -> f64 {
        self.reached.state.t
    }

    fn newton_iterations(&self) -> usize {
        self.ode.newton_iterations()
    }

    /// A step error at `t` with the integrator's counters; for a failure of the inputs, the
    /// inputs' own error.
    fn step_error(&mut self, t: f64, source: StepError) -> SimulationError {
        let cause = match source {
            StepError::Inputs { t } => self.ode.take_input_error().map(|error| (t, error)),
            _ => None,
        };
        let stats = self.integrator.stats();
        match cause {
            Some((t, error)) => SimulationError::Inputs {
                t,
                steps: stats.accepted,
                rhs_evaluations: stats.rhs_evaluations,
                source: error,
            },
            None => step_error(t, stats, source),
        }
    }

    /// Stops the run when it has used up its budget.
    fn check_budget(&self, wall: Instant) -> Result<(), SimulationError> {
        let budget = self.settings.budget;
        let stats = self.integrator.stats();
        let exceeded = match (budget.max_evaluations, budget.max_wall_s) {
            (Some(limit), _) if stats.rhs_evaluations > limit => {
                BudgetExceeded::Evaluations { limit }
            }
            (_, Some(limit_s)) if wall.elapsed().as_secs_f64() > limit_s => {
                BudgetExceeded::WallTime { limit_s }
            }
            _ => return Ok(()),
        };
        Err(SimulationError::Budget {
            t: self.t(),
            steps: stats.accepted,
            rhs_evaluations: stats.rhs_evaluations,
            exceeded,
        })
    }

    /// Starts the integrator, takes the initial diagnostics and energy, emits the first sample.
    fn start(&mut self) -> Result<(), SimulationError> {
        let t0 = self.t0;
        let State { q, qd, .. } = &self.reached.state;
        self.ode.state_of(q, qd, &mut self.y);
        let started = self.integrator.start(&mut self.ode, t0, &self.y);
        started.map_err(|e| self.step_error(t0, e))?;
        let conservative = scene_is_conservative(self.scene)
            && self
                .ode
                .inputs()
                .potential(self.scene, &self.reached.state.q)
                .is_some();
        self.reached.diagnostics.conservative = conservative;
        let (_, energy) = self.check(t0, false);
        if conservative {
            self.reached.diagnostics.energy = Some(EnergyDrift {
                initial: energy,
                max_drift: 0.0,
                relative_drift: 0.0,
            });
        }
        self.sample_q.copy_from_slice(&self.reached.state.q);
        self.sample_qd.copy_from_slice(&self.reached.state.qd);
        self.emit(t0)
    }

    /// Applies the known-time events due at the current time (the start included), each once.
    fn apply_due_time_events(&mut self) -> Result<(), SimulationError> {
        let t = self.t();
        let mut due = 0;
        while t < self.settings.t_end
            && self
                .ode
                .inputs()
                .next_time_event(t)
                .is_some_and(|te| te <= t)
        {
            due += 1;
            if due > 100 {
                return Err(SimulationError::EventNotConsumed { t });
            }
            let State { q, qd, .. } = &mut self.reached.state;
            let applied = self.ode.inputs_mut().apply_time_event(t, q, qd);
            applied.map_err(|source| SimulationError::Event { t, source })?;
            self.reached.diagnostics.time_events += 1;
            self.restart = true;
        }
        Ok(())
    }

    /// Restarts the integrator at the current state: projected onto the constraints first (an
    /// event may have moved it off them), re-partitioned when the partition degraded (then a full
    /// start, else a restart that may keep what describes the system).
    fn restart(&mut self) -> Result<(), SimulationError> {
        let t = self.t();
        let State { q, qd, .. } = &mut self.reached.state;
        let projected = self.ode.project_state(t, q, qd, Tolerances::NEWTON);
        projected.map_err(|e| self.step_error(t, e))?;
        let repartitioned = self.ode.needs_repartition();
        if repartitioned {
            let partitioned = self.ode.repartition(&self.reached.state.q, t);
            partitioned.map_err(|e| self.step_error(t, e))?;
            self.reached.diagnostics.repartitions += 1;
        }
        let State { q, qd, .. } = &self.reached.state;
        self.ode.state_of(q, qd, &mut self.y);
        let started = if repartitioned {
            self.integrator.start(&mut self.ode, t, &self.y)
        } else {
            self.integrator.restart(&mut self.ode, t, &self.y)
        };
        started.map_err(|e| self.step_error(t, e))?;
        self.reached.diagnostics.restarts += 1;
        let State { q, qd, .. } = &self.reached.state;
        self.functions
            .restart(self.scene, self.ode.inputs(), (t, q, qd));
        Ok(())
    }

    /// One step towards the next stop (the end, the next time event, a pending root). A step over
    /// a state function's sign change is discarded and re-integrated up to the root; one that
    /// stands emits its samples and becomes the last good state.
    fn step(&mut self) -> Result<(), SimulationError> {
        let t = self.t();
        let mut t_stop = self.settings.t_end;
        if let Some(te) = self.ode.inputs().next_time_event(t) {
            if te > t && te < t_stop {
                t_stop = te;
            }
        }
        if let Some(pending) = self.functions.pending {
            t_stop = t_stop.min(pending.t);
        }
        let t_before = self.integrator.t();
        self.y_before.copy_from_slice(self.integrator.y());
        if let Err(e) = self.integrator.step(&mut self.ode, t_stop) {
            return self.repartition_after(t_before, e);
        }
        let t_new = self.integrator.t();
        let full = self.ode.full_state(
            t_new,
            self.integrator.y(),
            &mut self.q_tmp,
            &mut self.qd_tmp,
        );
        full.map_err(|e| self.step_error(t_new, e))?;
        if !self.q_tmp.iter().chain(&self.qd_tmp).all(|v| v.is_finite()) {
            return Err(self.step_error(t_new, StepError::NonFinite { t: t_new }));
        }
        if let Some(crossing) = self.earliest_crossing(t_before, t_new)? {
            if t_new - crossing.t > self.settings.event_tolerance {
                // discard the step: re-integrate from its start up to the root
                self.functions.pending = Some(crossing);
                let restarted = self
                    .integrator
                    .restart(&mut self.ode, t_before, &self.y_before);
                restarted.map_err(|e| self.step_error(t_before, e))?;
                self.reached.diagnostics.restarts += 1;
                return Ok(());
            }
            // the root is at the step end
            self.functions.pending = Some(Crossing {
                t: t_new,
                ..crossing
            });
        }
        self.emit_samples(t_new)?;
        self.accept(t_new)
    }

    /// After a step that failed with `error` from `t_before`: when partitioning and the solve for
    /// the dependent coordinates failed (a trial point beyond where the partition holds, before
    /// the check at a step end could see it degrade), re-partitions at the last good state and
    /// starts again from there, once per state; otherwise the run stops with `error`.
    fn repartition_after(
        &mut self,
        t_before: f64,
        error: StepError,
    ) -> Result<(), SimulationError> {
        let t = self.t();
        let retry = self.settings.handling == ConstraintHandling::Partitioning
            && matches!(
                error,
                StepError::ConstraintNewton { .. } | StepError::SingularJacobian { .. }
            )
            && self.repartitioned_after_failure_at != Some(t);
        if !retry {
            return Err(self.step_error(t_before, error));
        }
        self.repartitioned_after_failure_at = Some(t);
        let partitioned = self.ode.repartition(&self.reached.state.q, t);
        partitioned.map_err(|e| self.step_error(t, e))?;
        self.reached.diagnostics.repartitions += 1;
        let State { q, qd, .. } = &self.reached.state;
        self.ode.state_of(q, qd, &mut self.y);
        let started = self.integrator.start(&mut self.ode, t, &self.y);
        started.map_err(|e| self.step_error(t, e))?;
        self.reached.diagnostics.restarts += 1;
        Ok(())
    }

    /// The earliest sign change of a state function over the step `[t_before, t_new]` (whose end
    /// state is in `q_tmp`, `qd_tmp`), other than the one the step was aimed at, located on the
    /// step's dense output.
    fn earliest_crossing(
        &mut self,
        t_before: f64,
        t_new: f64,
    ) -> Result<Option<Crossing>, SimulationError> {
        let functions = &mut self.functions;
        let landed_on_root = matches!(functions.pending, Some(p) if p.t == t_new);
        let cables = functions.cables();
        evaluate_functions(
            cables,
            self.scene,
            self.ode.inputs(),
            (t_new, &self.q_tmp, &self.qd_tmp),
            &mut functions.g_new,
        );
        let mut earliest: Option<Crossing> = None;
        for i in 0..functions.g.len() {
            let s_new = sign(functions.g_new[i]);
            if functions.side[i] == 0 {
                functions.side[i] = s_new;
                continue;
            }
            let aimed = landed_on_root && functions.pending.map(|p| p.index) == Some(i);
            if s_new == 0 || s_new == functions.side[i] || aimed {
                continue;
            }
            let (scene, integrator) = (self.scene, &self.integrator);
            let (ode, y_dense) = (&mut self.ode, &mut self.y_dense);
            let (q, qd, g) = (&mut self.q_tmp, &mut self.qd_tmp, &mut functions.g_trial);
            let located = locate_root(
                self.settings.event_tolerance,
                (t_before, functions.g[i]),
                (t_new, functions.g_new[i]),
                |c| {
                    integrator.interpolate(c, y_dense);
                    ode.full_state(c, y_dense, q, qd)?;
                    evaluate_functions(cables, scene, ode.inputs(), (c, q, qd), g);
                    Ok(g[i])
                },
            );
            let root = match located {
                Ok(root) => root,
                Err(e) => return Err(self.step_error(t_new, e)),
            };
            if earliest.is_none_or(|e| root < e.t) {
                earliest = Some(Crossing {
                    index: i,
                    t: root,
                    side: s_new,
                });
            }
        }
        Ok(earliest)
    }

    /// Emits the output samples inside the step that ended at `t_new`, from its dense output.
    fn emit_samples(&mut self, t_new: f64) -> Result<(), SimulationError> {
        let interval = self.settings.output_interval;
        while self.sample_time(self.sample_index) <= t_new + 1e-9 * interval {
            let ts = self.sample_time(self.sample_index).min(t_new);
            if ts > self.settings.t_end {
                break;
            }
            // a sample at the step end is its (projected) state, not the interpolant's end
            if ts == t_new {
                self.y_dense.copy_from_slice(self.integrator.y());
            } else {
                self.integrator.interpolate(ts, &mut self.y_dense);
            }
            let mut sampled =
                self.ode
                    .full_state(ts, &self.y_dense, &mut self.sample_q, &mut self.sample_qd);
            let projected = (self.ode)
                .residuals_at(ts, &self.sample_q, &self.sample_qd)
                .is_some();
            if self.settings.handling == ConstraintHandling::Projection
                && sampled.is_ok()
                && !projected
            {
                // the interpolant between projected step ends leaves the manifold by a fraction of
                // the integrator's tolerance: a sample is projected only when it is further off
                // than the sample tolerance
                let tolerances = self.sample_tolerances();
                sampled =
                    self.ode
                        .project_state(ts, &mut self.sample_q, &mut self.sample_qd, tolerances);
            }
            sampled.map_err(|e| self.step_error(ts, e))?;
            self.emit(ts)?;
            self.sample_index += 1;
        }
        Ok(())
    }

    /// The step that ended at `t_new` stands: its end state, checked, becomes the last good one,
    /// and a state event found at its end is applied.
    fn accept(&mut self, t_new: f64) -> Result<(), SimulationError> {
        let full = self.ode.full_state(
            t_new,
            self.integrator.y(),
            &mut self.sample_q,
            &mut self.sample_qd,
        );
        full.map_err(|e| self.step_error(t_new, e))?;
        let (residual, energy) = self.check(t_new, true);
        if !energy.is_finite() {
            return Err(self.step_error(t_new, StepError::NonFinite { t: t_new }));
        }
        self.check_redundancy(t_new, residual)?;
        self.reached.state.q.copy_from_slice(&self.sample_q);
        self.reached.state.qd.copy_from_slice(&self.sample_qd);
        self.reached.state.t = t_new;
        self.reached.diagnostics.t_final = t_new;
        self.reached.diagnostics.constraint_newton_iterations = self.newton_iterations();
        self.apply_state_event(t_new)?;
        let degraded = self.ode.partition_degraded(t_new);
        self.restart |= degraded.map_err(|e| self.step_error(t_new, e))?;
        let functions = &mut self.functions;
        functions.g.copy_from_slice(&functions.g_new);
        Ok(())
    }

    /// Fails when the rows left out of Φ as redundant at the initial pose no longer hold at the
    /// step end in `sample_q`, by more than [`REDUNDANT_ROWS_HOLD`] and a thousand times the kept
    /// rows' own residual `kept` (which they follow at first order while the redundancy holds).
    fn check_redundancy(&self, t: f64, kept: f64) -> Result<(), SimulationError> {
        if self.scene.joints.iter().all(|j| j.redundant.is_empty()) {
            return Ok(());
        }
        let bound = REDUNDANT_ROWS_HOLD + 1e3 * kept;
        let residuals = model_spec::redundant_residuals(self.scene, &self.sample_q);
        let owners = (self.scene.joints.iter())
            .flat_map(|joint| joint.redundant.iter().map(|_| joint.name.as_str()));
        let violated: Vec<(String, &str, f64)> = (self.scene.redundant_row_names().into_iter())
            .zip(owners)
            .zip(residuals)
            .map(|((row, joint), r)| (row, joint, r))
            .filter(|(_, _, r)| r.is_nan() || r.abs() > bound)
            .collect();
        if violated.is_empty() {
            return Ok(());
        }
        let mut joints: Vec<String> = Vec::new();
        for (_, joint, _) in &violated {
            if !joints.iter().any(|j| j == joint) {
                joints.push(joint.to_string());
            }
        }
        Err(SimulationError::RedundancyChanged {
            t,
            residual: violated.iter().fold(0.0, |m, (_, _, r)| m.max(r.abs())),
            rows: violated.into_iter().map(|(row, _, _)| row).collect(),
            joints,
        })
    }

    /// Applies the pending state event when its root is the last good state's time `t`.
    fn apply_state_event(&mut self, t: f64) -> Result<(), SimulationError> {
        let Some(crossing) = self.functions.pending.filter(|p| p.t == t) else {
            return Ok(());
        };
        self.functions.side[crossing.index] = crossing.side;
        let cables = self.functions.cables();
        let applied = if crossing.index >= cables {
            let State { q, qd, .. } = &mut self.reached.state;
            self.ode
                .inputs_mut()
                .apply_state_event(crossing.index - cables, t, q, qd)
        } else {
            Ok(())
        };
        self.reached.diagnostics.state_events.push(StateEvent {
            t,
            name: self.functions.name(self.scene, crossing.index),
            rising: crossing.side > 0,
        });
        self.functions.pending = None;
        self.restart = true;
        applied.map_err(|source| SimulationError::Event { t, source })
    }

    /// A final sample at `t_end` when the grid missed it.
    fn final_sample(&mut self) -> Result<(), SimulationError> {
        let t_end = self.settings.t_end;
        let last_sample = self.sample_time(self.sample_index - 1);
        if t_end - last_sample > 1e-9 * self.settings.output_interval {
            self.sample_q.copy_from_slice(&self.reached.state.q);
            self.sample_qd.copy_from_slice(&self.reached.state.qd);
            self.emit(t_end)?;
        }
        Ok(())
    }

    /// How close to the manifold a projected run's output samples are kept: [`SAMPLE_TOLERANCE`]
    /// times the integrator's absolute tolerance, and never tighter than the Newton iterations'.
    fn sample_tolerances(&self) -> Tolerances {
        let loose = SAMPLE_TOLERANCE * self.settings.step.atol;
        Tolerances {
            position: loose.max(Tolerances::NEWTON.position),
            velocity: loose.max(Tolerances::NEWTON.velocity),
        }
    }

    /// Time of output sample `k`, s.
    fn sample_time(&self, k: u64) -> f64 {
        self.t0 + k as f64 * self.settings.output_interval
    }

    /// Measures the last good state (or, with `sample`, the sample state) into the diagnostics;
    /// returns (‖Φ‖∞, energy).
    fn check(&mut self, t: f64, sample: bool) -> (f64, f64) {
        let (q, qd) = if sample {
            (&self.sample_q, &self.sample_qd)
        } else {
            (&self.reached.state.q, &self.reached.state.qd)
        };
        self.monitor.check(
            self.model,
            self.scene,
            self.ode.inputs(),
            &mut self.reached.diagnostics,
            (t, q, qd),
            self.ode.residuals_at(t, q, qd),
        )
    }

    /// Writes the sample state (`sample_q`, `sample_qd`) at `t` unless something in it is not
    /// finite.
    fn emit(&mut self, t: f64) -> Result<(), SimulationError> {
        let (residual, energy) = self.check(t, true);
        let forces =
            self.ode
                .inputs_mut()
                .actuator_forces(t, &self.sample_q, &self.sample_qd, &mut self.u);
        if let Err(source) = forces {
            let stats = self.integrator.stats();
            return Err(SimulationError::Inputs {
                t,
                steps: stats.accepted,
                rhs_evaluations: stats.rhs_evaluations,
                source,
            });
        }
        let finite = [residual, energy]
            .iter()
            .chain(&self.sample_q)
            .chain(&self.sample_qd)
            .chain(&self.u)
            .all(|v| v.is_finite());
        if !finite {
            return Err(self.step_error(t, StepError::NonFinite { t }));
        }
        let sample = Sample {
            t,
            q: &self.sample_q,
            qd: &self.sample_qd,
            u: &self.u,
            constraint_residual: residual,
            energy,
        };
        self.observer
            .sample(&sample)
            .map_err(|source| SimulationError::Output { t, source })
    }
}

/// A [`SimulationError::Step`] at `t` after the counts of `stats`.
fn step_error(t: f64, stats: &Stats, source: StepError) -> SimulationError {
    SimulationError::Step {
        t,
        steps: stats.accepted,
        rhs_evaluations: stats.rhs_evaluations,
        source,
    }
}
