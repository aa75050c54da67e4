//! The hybrid simulation loop: a run is a sequence of smooth segments between events.
//!
//! - Known-time events come from [`Events::next_time_event`] (the controller's samples and lags);
//!   the integrator stops exactly on each, [`Events::apply_time_event`] may change the state and the
//!   inputs, and the integrator restarts (a multistep method from its starter).
//! - State events are zeros of state functions: one per tension-only spring,
//!   `g = (l − l0) + (c/k) l̇` (the argument of the cable's `max(0, ·)`, in m: where the force's slope
//!   jumps, slack ↔ taut), and any the [`Events`] add. After every accepted step the loop compares their
//!   signs; a change is located on the step's dense output by the Illinois method to
//!   [`SimulationSettings::event_tolerance`], the step is discarded, the integrator re-integrates from
//!   the step's start to the root (so no step straddles the kink), and restarts there.
//! - Output samples every [`SimulationSettings::output_interval`] from the dense output of the final
//!   (not discarded) steps, handed to an [`Observer`] together with diagnostics.
//!
//! Diagnostics (max ‖Φ‖, ‖Φ_q q̇‖, |pᵀp − 1|, energy) are evaluated at every accepted step end.
//!
//! ```
//! use runtime::simulate::{prepare_run, simulate, NoOutput, SimulationSettings};
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let scene = model_spec::Scene::load(&model_spec::find_scene("pendulum")?)?;
//! let model = runtime::ReferenceModel::new(&scene);
//! let mut run = prepare_run(&model, &scene, &scene.settings.runs[0])?;
//! let settings = SimulationSettings { t_end: 1.0, ..SimulationSettings::default() };
//! let done = simulate(&model, &scene, &mut run.inputs, &run.start, &settings, &mut NoOutput)?;
//! assert_eq!(done.state.t, 1.0);
//! assert!(done.diagnostics.max_constraint_residual <= 1e-10);
//! # Ok(())
//! # }
//! ```
//!
//! A controller plugs in by implementing [`Events`] (and so [`Inputs`]): its samples and lags are
//! time events, its forces come from [`Inputs::actuator_forces`], the wind from [`Inputs::add_forces`].

use std::time::Instant;

use model_spec::{BodyRef, Scene};

use crate::constraint_handling::{
    jacobian_times, max_abs, ConstantInputs, ConstraintHandling, Inputs, MechanismOde,
};
use crate::forces::{scene_energy, scene_is_conservative};
use crate::integrate::{Integrator, Method, Stats, StepError, StepSettings};
use crate::state::{body_parameters, line_length_and_rate, world_point};
use crate::Model;

/// How to run a simulation.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct SimulationSettings {
    /// Integrator. Default [`Method::Dopri5`].
    pub method: Method,
    /// Tolerances and step limits. Default [`StepSettings::default`] (rtol 1e-8, atol 1e-10, max step 0.1 s).
    pub step: StepSettings,
    /// Constraint handling. Default [`ConstraintHandling::Partitioning`].
    pub handling: ConstraintHandling,
    /// End time, s. Default 1 s.
    pub t_end: f64,
    /// Interval of the output samples, s. Default 0.02 s.
    pub output_interval: f64,
    /// Width of the bracket a state event is located to, s. Default 1e-10 s.
    pub event_tolerance: f64,
}

impl Default for SimulationSettings {
    fn default() -> Self {
        SimulationSettings {
            method: Method::Dopri5,
            step: StepSettings::default(),
            handling: ConstraintHandling::Partitioning,
            t_end: 1.0,
            output_interval: 0.02,
            event_tolerance: 1e-10,
        }
    }
}

/// Discontinuities of a run beyond the model: known-time events and state functions. Every
/// [`Events`] is also the run's [`Inputs`], so an event can change the actuator forces.
pub trait Events: Inputs {
    /// The time of the next event not yet applied, at or after `t`, s (None: no more). The loop
    /// integrates up to it, lands on it exactly and calls [`Events::apply_time_event`], after which
    /// this must name a later time. An event at the start time is applied before the first step.
    fn next_time_event(&self, _t: f64) -> Option<f64> {
        None
    }

    /// Applies the event at `t` (the integrator has stopped there); may change `q` and `q̇` (the loop
    /// re-projects them onto the constraints before restarting). An error stops the run with
    /// [`SimulationError::Event`].
    fn apply_time_event(&mut self, _t: f64, _q: &mut [f64], _qd: &mut [f64]) -> Result<(), String> {
        Ok(())
    }

    /// Number of state functions of [`Events::state_functions`].
    fn state_function_count(&self) -> usize {
        0
    }

    /// The state functions at `(t, q, q̇)`; a sign change is an event.
    fn state_functions(&self, _t: f64, _q: &[f64], _qd: &[f64], _out: &mut [f64]) {}

    /// Applies the state event of function `index` at its root `t` (as [`Events::apply_time_event`]).
    fn apply_state_event(
        &mut self,
        _index: usize,
        _t: f64,
        _q: &mut [f64],
        _qd: &mut [f64],
    ) -> Result<(), String> {
        Ok(())
    }
}

impl Events for ConstantInputs {}

/// One output sample.
#[derive(Clone, Copy, Debug)]
pub struct Sample<'a> {
    /// Time, s.
    pub t: f64,
    /// Coordinates.
    pub q: &'a [f64],
    /// Velocities.
    pub qd: &'a [f64],
    /// Actuator forces, N.
    pub u: &'a [f64],
    /// Max-norm of Φ.
    pub constraint_residual: f64,
    /// Total energy (kinetic + gravity + springs + conservative inputs), J.
    pub energy: f64,
}

/// Receives the output samples (e.g. the trajectory CSV).
pub trait Observer {
    /// One sample; an error stops the run.
    fn sample(&mut self, sample: &Sample<'_>) -> std::io::Result<()>;
}

/// An observer that keeps nothing.
pub struct NoOutput;

impl Observer for NoOutput {
    fn sample(&mut self, _sample: &Sample<'_>) -> std::io::Result<()> {
        Ok(())
    }
}

/// A located state event.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct StateEvent {
    /// Root time, s.
    pub t: f64,
    /// Which function (a spring's name, or `events[i]` for the run's own).
    pub name: String,
    /// `true` when the function became positive (a cable went taut).
    pub rising: bool,
}

/// Energy bookkeeping of a conservative run.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct EnergyDrift {
    /// Total energy at the start, J.
    pub initial: f64,
    /// Largest `|E(t) − E(0)|` at step ends, J.
    pub max_drift: f64,
    /// `max_drift` relative to the largest kinetic energy seen (J/J; NaN when always at rest).
    pub relative_drift: f64,
}

/// The hexapod's leg lengths over a run (SCENE.md: a report flags any excursion from the stroke).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct StrokeReport {
    /// The stroke limits, m.
    pub limits: [f64; 2],
    /// Shortest leg length seen, m.
    pub min_length: f64,
    /// Longest leg length seen, m.
    pub max_length: f64,
    /// Whether some leg left the stroke.
    pub excursion: bool,
}

impl StrokeReport {
    fn record(&mut self, length: f64) {
        self.min_length = self.min_length.min(length);
        self.max_length = self.max_length.max(length);
        self.excursion |= length < self.limits[0] || length > self.limits[1];
    }
}

/// What a run did.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct Diagnostics {
    /// Integrator counters (summed over restarts).
    pub integrator: Stats,
    /// Newton iterations on the constraints (partitioning's dependent coordinates, projections).
    pub constraint_newton_iterations: usize,
    /// Restarts of the integrator (events, re-partitions).
    pub restarts: usize,
    /// Re-partitions of the coordinates.
    pub repartitions: usize,
    /// Known-time events applied.
    pub time_events: usize,
    /// State events located.
    pub state_events: Vec<StateEvent>,
    /// Largest max-norm of the joint rows of Φ at step ends.
    pub max_constraint_residual: f64,
    /// Largest max-norm of `Φ_q q̇` at step ends.
    pub max_velocity_residual: f64,
    /// Largest `|pᵀp − 1|` at step ends.
    pub max_norm_error: f64,
    /// Whether the run is conservative (no damping, no torques, inputs with a potential).
    pub conservative: bool,
    /// Energy drift when conservative.
    pub energy: Option<EnergyDrift>,
    /// Leg lengths against the stroke limits, for a scene with a hexapod.
    pub stroke: Option<StrokeReport>,
    /// Time reached, s.
    pub t_final: f64,
    /// Wall-clock time, s.
    pub wall_time_s: f64,
}

/// Why a run stopped early.
#[derive(Debug, thiserror::Error)]
pub enum SimulationError {
    /// The integrator or the constraint solver failed.
    #[error("at t = {t} s after {steps} steps and {rhs_evaluations} evaluations: {source}")]
    Step {
        /// Time at which the failure showed, s (the last good state, kept in
        /// [`SimulationFailure::last_good`], is at or before it).
        t: f64,
        /// Accepted steps.
        steps: usize,
        /// Right-hand-side evaluations.
        rhs_evaluations: usize,
        /// What failed.
        source: StepError,
    },
    /// An event handler failed.
    #[error("event at t = {t} s failed: {message}")]
    Event {
        /// Time of the event, s.
        t: f64,
        /// What the handler reported.
        message: String,
    },
    /// The observer could not write.
    #[error("writing the output at t = {t} s: {source}")]
    Output {
        /// Time of the sample, s.
        t: f64,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The settings make no sense.
    #[error("invalid settings: {0}")]
    Settings(String),
}

/// A state of the mechanism.
#[derive(Clone, Debug, PartialEq)]
pub struct State {
    /// Time, s.
    pub t: f64,
    /// Coordinates (7 per body).
    pub q: Vec<f64>,
    /// Velocities.
    pub qd: Vec<f64>,
}

/// A finished (or stopped) run: the last good state and the diagnostics.
#[derive(Clone, Debug, PartialEq)]
pub struct RunState {
    /// The state reached.
    pub state: State,
    /// Diagnostics up to it.
    pub diagnostics: Diagnostics,
}

/// A run that stopped with an error: the error and the last good state.
#[derive(Debug, thiserror::Error)]
#[error("simulation stopped {error}")]
pub struct SimulationFailure {
    /// What went wrong.
    #[source]
    pub error: SimulationError,
    /// The last good state and the diagnostics up to it.
    pub last_good: RunState,
}

/// Values of the tension-only springs' state functions `(l − l0) + (c/k) l̇` (m).
fn cable_functions(scene: &Scene, q: &[f64], qd: &[f64], out: &mut [f64]) {
    for (o, s) in out
        .iter_mut()
        .zip(scene.springs.iter().filter(|s| s.tension_only))
    {
        let (l, rate) = line_length_and_rate(q, qd, (s.body_i, &s.point_i), (s.body_j, &s.point_j));
        *o = if s.stiffness > 0.0 {
            l - s.rest_length + s.damping / s.stiffness * rate
        } else {
            rate
        };
    }
}

fn sign(v: f64) -> i8 {
    if v > 0.0 {
        1
    } else if v < 0.0 {
        -1
    } else {
        0
    }
}

/// The root of state function `i` between `(a, g(a))` and `(b, g(b))` (opposite signs) on the last
/// step's dense output, by the Illinois method, to `settings.event_tolerance`: the end of the final
/// bracket on the far side.
#[allow(clippy::too_many_arguments)]
fn locate_root<M: Model + ?Sized, E: Events + ?Sized>(
    run: &mut Run<M>,
    ode: &mut MechanismOde<'_, M, E>,
    integrator: &dyn Integrator,
    i: usize,
    (mut a, mut ga): (f64, f64),
    (mut b, mut gb): (f64, f64),
    y_dense: &mut [f64],
    (q, qd): (&mut [f64], &mut [f64]),
    g: &mut [f64],
) -> Result<f64, StepError> {
    let mut last_side = 0;
    for _ in 0..200 {
        if b - a <= run.settings.event_tolerance {
            break;
        }
        let mut c = b - gb * (b - a) / (gb - ga);
        if !(c > a && c < b) {
            c = 0.5 * (a + b);
        }
        integrator.interpolate(c, y_dense);
        ode.full_state(c, y_dense, q, qd)?;
        run.state_functions(ode.inputs_mut(), c, q, qd, g);
        let gc = g[i];
        if gc == 0.0 {
            return Ok(c);
        }
        if sign(gc) == sign(ga) {
            a = c;
            ga = gc;
            if last_side == -1 {
                gb *= 0.5;
            }
            last_side = -1;
        } else {
            b = c;
            gb = gc;
            if last_side == 1 {
                ga *= 0.5;
            }
            last_side = 1;
        }
    }
    Ok(b)
}

/// A scene's named run, ready for [`simulate`].
#[derive(Clone, Debug, PartialEq)]
pub struct PreparedRun {
    /// The run's name.
    pub name: String,
    /// Initial state at t = 0: the scene's pose, the run's initial velocities.
    pub start: State,
    /// Actuator forces (held: the static forces of the initial pose; free: zero) and the run's loads.
    pub inputs: ConstantInputs,
    /// The run's end time, s.
    pub t_end: f64,
}

/// Sets up the run `run` of `scene` for `model`: world linear and angular initial velocities become
/// `ṙ` and `ṗ = ½ Eᵀ ω`; `held` actuators get the static forces of
/// [`crate::statics::static_actuator_forces`] at the initial pose.
pub fn prepare_run<M: Model + ?Sized>(
    model: &M,
    scene: &Scene,
    run: &model_spec::settings::Run,
) -> Result<PreparedRun, crate::ModelError> {
    let q = scene.initial_coordinates();
    let mut qd = vec![0.0; q.len()];
    for v in &run.initial_velocity {
        let k = v.body;
        let e = model_spec::kinematics::e_matrix(&body_parameters(&q, k));
        let pd = 0.5 * e.transpose() * v.angular;
        qd[7 * k..7 * k + 3].copy_from_slice(v.linear.as_slice());
        qd[7 * k + 3..7 * k + 7].copy_from_slice(pd.as_slice());
    }
    let u = match run.actuators {
        model_spec::settings::ActuatorMode::Held => {
            crate::statics::static_actuator_forces(model, &q, 0.0)?.forces
        }
        model_spec::settings::ActuatorMode::Free => vec![0.0; model.layout().actuators()],
    };
    Ok(PreparedRun {
        name: run.name.clone(),
        start: State { t: 0.0, q, qd },
        inputs: ConstantInputs {
            u,
            loads: run.loads.clone(),
        },
        t_end: run.t_end,
    })
}

/// Workspaces and bookkeeping of one run.
struct Run<'s, M: Model + ?Sized> {
    model: &'s M,
    scene: &'s Scene,
    settings: SimulationSettings,
    cables: usize,
    q: Vec<f64>,
    qd: Vec<f64>,
    /// The state of the output sample being written (kept apart from the last good state).
    sample_q: Vec<f64>,
    sample_qd: Vec<f64>,
    u: Vec<f64>,
    phi: Vec<f64>,
    jac_values: Vec<f64>,
    rows: Vec<f64>,
    mass_blocks: Vec<f64>,
    g: Vec<f64>,
    diagnostics: Diagnostics,
    max_kinetic: f64,
}

impl<M: Model + ?Sized> Run<'_, M> {
    fn function_count<E: Events + ?Sized>(&self, events: &E) -> usize {
        self.cables + events.state_function_count()
    }

    fn state_functions<E: Events + ?Sized>(
        &mut self,
        events: &E,
        t: f64,
        q: &[f64],
        qd: &[f64],
        out: &mut [f64],
    ) {
        cable_functions(self.scene, q, qd, &mut out[..self.cables]);
        events.state_functions(t, q, qd, &mut out[self.cables..]);
    }

    fn function_name(&self, index: usize) -> String {
        if index < self.cables {
            self.scene
                .springs
                .iter()
                .filter(|s| s.tension_only)
                .nth(index)
                .map_or_else(String::new, |s| s.name.clone())
        } else {
            format!("events[{}]", index - self.cables)
        }
    }

    /// Constraint residuals and energy at `t` of the last good state (or, with `sample`, of the
    /// sample state); returns (‖Φ‖∞, energy).
    fn check_state<I: Inputs + ?Sized>(&mut self, t: f64, inputs: &I, sample: bool) -> (f64, f64) {
        let (q, qd) = if sample {
            (&self.sample_q, &self.sample_qd)
        } else {
            (&self.q, &self.qd)
        };
        let layout = self.model.layout();
        let joints = layout.joint_constraints();
        self.model.constraints(q, t, &mut self.phi);
        self.model.jacobian_values(q, t, &mut self.jac_values);
        jacobian_times(self.model, &self.jac_values, qd, &mut self.rows);
        let d = &mut self.diagnostics;
        let joint_residual = max_abs(&self.phi[..joints]);
        d.max_constraint_residual = d.max_constraint_residual.max(joint_residual);
        d.max_norm_error = d.max_norm_error.max(max_abs(&self.phi[joints..]));
        d.max_velocity_residual = d.max_velocity_residual.max(max_abs(&self.rows));
        let (kinetic, mut energy) =
            scene_energy(self.model, self.scene, q, qd, &mut self.mass_blocks);
        if let Some(p) = inputs.potential(self.scene, q) {
            energy += p;
        }
        self.max_kinetic = self.max_kinetic.max(kinetic);
        if let (Some(h), Some(stroke)) = (&self.scene.hexapod, &mut self.diagnostics.stroke) {
            for (a, b) in h.base_points.iter().zip(&h.platform_points) {
                let d = world_point(q, h.base, a) - world_point(q, BodyRef::Body(h.platform), b);
                stroke.record(d.norm());
            }
        }
        if let Some(e) = &mut self.diagnostics.energy {
            e.max_drift = e.max_drift.max((energy - e.initial).abs());
            e.relative_drift = e.max_drift / self.max_kinetic;
        }
        (max_abs(&self.phi), energy)
    }
}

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
    let (t0, q0, qd0) = (start.t, &start.q, &start.qd);
    let wall = Instant::now();
    let layout = model.layout();
    let (n, m) = (layout.coordinates(), layout.constraints());
    let cables = scene.springs.iter().filter(|s| s.tension_only).count();
    let mut run = Run {
        model,
        scene,
        settings: *settings,
        cables,
        q: q0.to_vec(),
        qd: qd0.to_vec(),
        sample_q: vec![0.0; n],
        sample_qd: vec![0.0; n],
        u: vec![0.0; layout.actuators()],
        phi: vec![0.0; m],
        jac_values: vec![0.0; model.jacobian_pattern().len()],
        rows: vec![0.0; m],
        mass_blocks: vec![0.0; 16 * layout.bodies()],
        g: Vec::new(),
        diagnostics: Diagnostics {
            integrator: Stats::default(),
            constraint_newton_iterations: 0,
            restarts: 0,
            repartitions: 0,
            time_events: 0,
            state_events: Vec::new(),
            max_constraint_residual: 0.0,
            max_velocity_residual: 0.0,
            max_norm_error: 0.0,
            conservative: false,
            energy: None,
            stroke: scene.hexapod.as_ref().map(|h| StrokeReport {
                limits: h.stroke,
                min_length: f64::INFINITY,
                max_length: 0.0,
                excursion: false,
            }),
            t_final: t0,
            wall_time_s: 0.0,
        },
        max_kinetic: 0.0,
    };
    let fail = |run: &Run<M>, t: f64, error: SimulationError, stats: Option<&Stats>| {
        let mut diagnostics = run.diagnostics.clone();
        if let Some(stats) = stats {
            diagnostics.integrator = *stats;
        }
        diagnostics.t_final = t;
        diagnostics.wall_time_s = wall.elapsed().as_secs_f64();
        Box::new(SimulationFailure {
            error,
            last_good: RunState {
                state: State {
                    t,
                    q: run.q.clone(),
                    qd: run.qd.clone(),
                },
                diagnostics,
            },
        })
    };
    let step_error = |t: f64, stats: &Stats, source: StepError| SimulationError::Step {
        t,
        steps: stats.accepted,
        rhs_evaluations: stats.rhs_evaluations,
        source,
    };
    let valid = settings.t_end > t0 && settings.output_interval > 0.0;
    if !valid {
        return Err(fail(
            &run,
            t0,
            SimulationError::Settings(format!(
                "need t_end > t0 ({} > {t0}) and a positive output interval ({})",
                settings.t_end, settings.output_interval
            )),
            None,
        ));
    }
    // consistent initial state
    let mut projector = crate::constraint_handling::Projector::new(model);
    if let Err(e) = projector.project(model, t0, &mut run.q, &mut run.qd) {
        return Err(fail(&run, t0, step_error(t0, &Stats::default(), e), None));
    }
    let q_start = run.q.clone();
    let mut ode = match MechanismOde::new(model, &mut *events, settings.handling, &q_start, t0) {
        Ok(ode) => ode,
        Err(e) => return Err(fail(&run, t0, step_error(t0, &Stats::default(), e), None)),
    };
    let dim = ode.state_len();
    let mut integrator = settings.method.build(dim, settings.step);
    let mut y = vec![0.0; dim];
    let mut y_before = vec![0.0; dim];
    let mut y_dense = vec![0.0; dim];
    ode.state_of(&run.q, &run.qd, &mut y);
    if let Err(e) = integrator.start(&mut ode, t0, &y) {
        return Err(fail(&run, t0, step_error(t0, integrator.stats(), e), None));
    }

    // initial diagnostics, energy reference, first sample
    run.diagnostics.conservative =
        scene_is_conservative(scene) && ode.inputs_mut().potential(scene, &run.q).is_some();
    let (_, energy) = run.check_state(t0, ode.inputs_mut(), false);
    if run.diagnostics.conservative {
        run.diagnostics.energy = Some(EnergyDrift {
            initial: energy,
            max_drift: 0.0,
            relative_drift: 0.0,
        });
    }
    // writes the sample state (`run.sample_q`, `run.sample_qd`) unless something in it is not finite
    let emit = |run: &mut Run<M>,
                inputs: &mut dyn Events,
                t: f64,
                observer: &mut dyn Observer,
                stats: &Stats| {
        let (residual, energy) = run.check_state(t, inputs, true);
        inputs
            .actuator_forces(t, &run.sample_q, &run.sample_qd, &mut run.u)
            .map_err(|message| step_error(t, stats, StepError::Inputs { t, message }))?;
        let finite = [residual, energy]
            .iter()
            .chain(&run.sample_q)
            .chain(&run.sample_qd)
            .chain(&run.u)
            .all(|v| v.is_finite());
        if !finite {
            return Err(step_error(t, stats, StepError::NonFinite { t }));
        }
        let sample = Sample {
            t,
            q: &run.sample_q,
            qd: &run.sample_qd,
            u: &run.u,
            constraint_residual: residual,
            energy,
        };
        observer
            .sample(&sample)
            .map_err(|source| SimulationError::Output { t, source })
    };
    run.sample_q.copy_from_slice(&run.q);
    run.sample_qd.copy_from_slice(&run.qd);
    if let Err(e) = emit(&mut run, ode.inputs_mut(), t0, observer, integrator.stats()) {
        return Err(fail(&run, t0, e, Some(integrator.stats())));
    }
    let mut sample_index: u64 = 1;
    let sample_time = |k: u64| t0 + k as f64 * settings.output_interval;

    let count = run.function_count(ode.inputs_mut());
    let mut g_new = vec![0.0; count];
    let mut g_trial = vec![0.0; count];
    let (q_now, qd_now) = (run.q.clone(), run.qd.clone());
    let mut g0 = vec![0.0; count];
    run.state_functions(ode.inputs_mut(), t0, &q_now, &qd_now, &mut g0);
    // the side each function is on; a zero start takes the side of its first non-zero value
    let mut side: Vec<i8> = g0.iter().map(|&v| sign(v)).collect();
    run.g = g0;
    let mut pending_root: Option<(usize, f64, i8)> = None;
    let (mut q_tmp, mut qd_tmp) = (vec![0.0; n], vec![0.0; n]);

    let t_end = settings.t_end;
    let mut t = t0;
    let mut restart = false;
    loop {
        // known-time events due now (the start included), each applied once
        let mut due = 0;
        while t < t_end
            && ode
                .inputs_mut()
                .next_time_event(t)
                .is_some_and(|te| te <= t)
        {
            due += 1;
            let applied = if due > 100 {
                Err(
                    "next_time_event keeps returning the same time: the event is never consumed"
                        .to_string(),
                )
            } else {
                ode.inputs_mut()
                    .apply_time_event(t, &mut run.q, &mut run.qd)
            };
            if let Err(message) = applied {
                return Err(fail(
                    &run,
                    t,
                    SimulationError::Event { t, message },
                    Some(integrator.stats()),
                ));
            }
            run.diagnostics.time_events += 1;
            restart = true;
        }
        if restart && t < t_end {
            // an event may have moved the state off the constraints
            if let Err(e) = projector.project(model, t, &mut run.q, &mut run.qd) {
                return Err(fail(
                    &run,
                    t,
                    step_error(t, integrator.stats(), e),
                    Some(integrator.stats()),
                ));
            }
            let repartitioned = ode.needs_repartition();
            if repartitioned {
                if let Err(e) = ode.repartition(&run.q, t) {
                    return Err(fail(
                        &run,
                        t,
                        step_error(t, integrator.stats(), e),
                        Some(integrator.stats()),
                    ));
                }
                run.diagnostics.repartitions += 1;
            }
            ode.state_of(&run.q, &run.qd, &mut y);
            let started = if repartitioned {
                integrator.start(&mut ode, t, &y)
            } else {
                integrator.restart(&mut ode, t, &y)
            };
            if let Err(e) = started {
                return Err(fail(
                    &run,
                    t,
                    step_error(t, integrator.stats(), e),
                    Some(integrator.stats()),
                ));
            }
            run.diagnostics.restarts += 1;
            // an event may have moved the state: the functions start from where it is now
            let (q_now, qd_now) = (run.q.clone(), run.qd.clone());
            run.state_functions(ode.inputs_mut(), t, &q_now, &qd_now, &mut g_trial);
            for i in 0..count {
                if sign(g_trial[i]) != 0
                    && sign(g_trial[i]) != sign(run.g[i])
                    && sign(run.g[i]) == side[i]
                {
                    side[i] = sign(g_trial[i]);
                }
            }
            run.g.copy_from_slice(&g_trial);
        }
        restart = false;
        if t >= t_end {
            break;
        }
        let mut t_stop = t_end;
        if let Some(te) = ode.inputs_mut().next_time_event(t) {
            if te > t && te < t_stop {
                t_stop = te;
            }
        }
        if let Some((_, tr, _)) = pending_root {
            t_stop = t_stop.min(tr);
        }
        let t_before = integrator.t();
        y_before.copy_from_slice(integrator.y());
        if let Err(e) = integrator.step(&mut ode, t_stop) {
            let stats = *integrator.stats();
            return Err(fail(
                &run,
                t_before,
                step_error(t_before, &stats, e),
                Some(&stats),
            ));
        }
        let t_new = integrator.t();
        if let Err(e) = ode.full_state(t_new, integrator.y(), &mut q_tmp, &mut qd_tmp) {
            let stats = *integrator.stats();
            return Err(fail(
                &run,
                t_before,
                step_error(t_new, &stats, e),
                Some(&stats),
            ));
        }
        if !q_tmp.iter().chain(&qd_tmp).all(|v| v.is_finite()) {
            let stats = *integrator.stats();
            return Err(fail(
                &run,
                t_before,
                step_error(t_new, &stats, StepError::NonFinite { t: t_new }),
                Some(&stats),
            ));
        }
        let landed_on_root = matches!(pending_root, Some((_, tr, _)) if tr == t_new);
        run.state_functions(ode.inputs_mut(), t_new, &q_tmp, &qd_tmp, &mut g_new);
        // earliest sign change other than the one this step was aimed at
        let mut earliest: Option<(usize, f64, i8)> = None;
        for i in 0..count {
            let s_new = sign(g_new[i]);
            if side[i] == 0 {
                side[i] = s_new;
                continue;
            }
            let aimed = landed_on_root && pending_root.map(|p| p.0) == Some(i);
            if s_new == 0 || s_new == side[i] || aimed {
                continue;
            }
            let g_before = run.g[i];
            let root = match locate_root(
                &mut run,
                &mut ode,
                integrator.as_ref(),
                i,
                (t_before, g_before),
                (t_new, g_new[i]),
                &mut y_dense,
                (&mut q_tmp, &mut qd_tmp),
                &mut g_trial,
            ) {
                Ok(root) => root,
                Err(e) => {
                    let stats = *integrator.stats();
                    return Err(fail(
                        &run,
                        t_before,
                        step_error(t_new, &stats, e),
                        Some(&stats),
                    ));
                }
            };
            if earliest.is_none_or(|(_, te, _)| root < te) {
                earliest = Some((i, root, s_new));
            }
        }
        if let Some((i, root, new_side)) = earliest {
            if t_new - root > settings.event_tolerance {
                // discard the step: re-integrate from its start up to the root
                pending_root = Some((i, root, new_side));
                if let Err(e) = integrator.restart(&mut ode, t_before, &y_before) {
                    let stats = *integrator.stats();
                    return Err(fail(
                        &run,
                        t_before,
                        step_error(t_before, &stats, e),
                        Some(&stats),
                    ));
                }
                run.diagnostics.restarts += 1;
                continue;
            }
            // the root is at the step end
            pending_root = Some((i, t_new, new_side));
        }
        // the step stands: output samples inside it, then the state at its end
        while sample_time(sample_index) <= t_new + 1e-9 * settings.output_interval {
            let ts = sample_time(sample_index).min(t_new);
            if ts > t_end {
                break;
            }
            integrator.interpolate(ts, &mut y_dense);
            let mut sampled = ode.full_state(ts, &y_dense, &mut run.sample_q, &mut run.sample_qd);
            if settings.handling == ConstraintHandling::Projection && sampled.is_ok() {
                // the interpolant between projected step ends is off the manifold by about the
                // tolerance: samples are projected as the step ends are
                sampled = projector.project(model, ts, &mut run.sample_q, &mut run.sample_qd);
            }
            if let Err(e) = sampled {
                let stats = *integrator.stats();
                return Err(fail(
                    &run,
                    t_before,
                    step_error(ts, &stats, e),
                    Some(&stats),
                ));
            }
            if let Err(e) = emit(&mut run, ode.inputs_mut(), ts, observer, integrator.stats()) {
                return Err(fail(&run, t_before, e, Some(integrator.stats())));
            }
            sample_index += 1;
        }
        // the step-end state, checked before it becomes the last good one
        if let Err(e) = ode.full_state(t_new, integrator.y(), &mut run.sample_q, &mut run.sample_qd)
        {
            let stats = *integrator.stats();
            return Err(fail(
                &run,
                t_before,
                step_error(t_new, &stats, e),
                Some(&stats),
            ));
        }
        let (_, energy) = run.check_state(t_new, ode.inputs_mut(), true);
        if !energy.is_finite() {
            let stats = *integrator.stats();
            return Err(fail(
                &run,
                t_before,
                step_error(t_new, &stats, StepError::NonFinite { t: t_new }),
                Some(&stats),
            ));
        }
        run.q.copy_from_slice(&run.sample_q);
        run.qd.copy_from_slice(&run.sample_qd);
        t = t_new;
        run.diagnostics.t_final = t;
        run.diagnostics.constraint_newton_iterations =
            ode.newton_iterations() + projector.newton_iterations();
        let mut applied: Result<(), String> = Ok(());
        if let Some((i, tr, new_side)) = pending_root {
            if tr == t_new {
                side[i] = new_side;
                if i >= run.cables {
                    applied = ode.inputs_mut().apply_state_event(
                        i - run.cables,
                        t,
                        &mut run.q,
                        &mut run.qd,
                    );
                }
                run.diagnostics.state_events.push(StateEvent {
                    t,
                    name: run.function_name(i),
                    rising: new_side > 0,
                });
                pending_root = None;
                restart = true;
            }
        }
        if let Err(message) = applied {
            return Err(fail(
                &run,
                t,
                SimulationError::Event { t, message },
                Some(integrator.stats()),
            ));
        }
        restart |= ode.needs_repartition();
        run.g.copy_from_slice(&g_new);
    }
    // a final sample at t_end when the grid missed it
    let last_sample = sample_time(sample_index - 1);
    if t_end - last_sample > 1e-9 * settings.output_interval {
        run.sample_q.copy_from_slice(&run.q);
        run.sample_qd.copy_from_slice(&run.qd);
        if let Err(e) = emit(
            &mut run,
            ode.inputs_mut(),
            t_end,
            observer,
            integrator.stats(),
        ) {
            return Err(fail(&run, t_end, e, Some(integrator.stats())));
        }
    }
    run.diagnostics.integrator = *integrator.stats();
    run.diagnostics.constraint_newton_iterations =
        ode.newton_iterations() + projector.newton_iterations();
    run.diagnostics.wall_time_s = wall.elapsed().as_secs_f64();
    Ok(RunState {
        state: State {
            t,
            q: run.q,
            qd: run.qd,
        },
        diagnostics: run.diagnostics,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_scenes::{body, pendulum, scene};
    use crate::ReferenceModel;
    use model_spec::Spring;
    use nalgebra::{Vector3, Vector4};

    fn tight(method: Method, t_end: f64) -> SimulationSettings {
        SimulationSettings {
            method,
            step: StepSettings {
                rtol: 1e-10,
                atol: 1e-10,
                ..StepSettings::default()
            },
            t_end,
            ..SimulationSettings::default()
        }
    }

    #[test]
    fn conservative_pendulum_keeps_its_energy_with_the_adaptive_methods() {
        let (model, q0, qd0) = pendulum(0.8, 1.5);
        let scene = model.scene().clone();
        for method in [Method::Dopri5, Method::Adams, Method::Radau5] {
            let mut inputs = ConstantInputs::new(vec![]);
            let out = simulate(
                &model,
                &scene,
                &mut inputs,
                &State {
                    t: 0.0,
                    q: q0.clone(),
                    qd: qd0.clone(),
                },
                &tight(method, 20.0),
                &mut NoOutput,
            )
            .expect("runs");
            let d = &out.diagnostics;
            let e = d.energy.expect("a conservative scene");
            eprintln!(
                "{}: energy drift {:.2e} J (relative {:.2e}), |Φ| {:.1e}, |Φq q̇| {:.1e}, {} steps, {} f",
                method.name(),
                e.max_drift,
                e.relative_drift,
                d.max_constraint_residual,
                d.max_velocity_residual,
                d.integrator.accepted,
                d.integrator.rhs_evaluations
            );
            assert!(d.conservative);
            assert!(e.relative_drift < 1e-7, "{}: drift {e:?}", method.name());
            assert!(d.max_constraint_residual <= 1e-10);
            assert!(d.max_velocity_residual <= 1e-10);
        }
    }

    #[test]
    fn partitioning_repartitions_a_wide_swing_and_agrees_with_projection() {
        // tilted by 1.3 rad and spinning: the pendulum sweeps through poses where the first choice
        // of dependent coordinates becomes ill-conditioned
        let (model, q0, qd0) = pendulum(1.3, 4.0);
        let scene = model.scene().clone();
        let start = State {
            t: 0.0,
            q: q0,
            qd: qd0,
        };
        let mut finals = Vec::new();
        for handling in [
            ConstraintHandling::Partitioning,
            ConstraintHandling::Projection,
        ] {
            let mut settings = tight(Method::Dopri5, 10.0);
            settings.handling = handling;
            let mut inputs = ConstantInputs::new(vec![]);
            let out = simulate(
                &model,
                &scene,
                &mut inputs,
                &start,
                &settings,
                &mut NoOutput,
            )
            .expect("runs");
            eprintln!(
                "{}: {} repartitions, |Φ| {:.1e}",
                handling.name(),
                out.diagnostics.repartitions,
                out.diagnostics.max_constraint_residual
            );
            if handling == ConstraintHandling::Partitioning {
                assert!(out.diagnostics.repartitions > 0);
            }
            assert!(out.diagnostics.max_constraint_residual <= 1e-10);
            finals.push(out.state.q);
        }
        let diff = finals[0]
            .iter()
            .zip(&finals[1])
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        eprintln!("partitioning vs projection after 10 s: {diff:.1e}");
        assert!(diff < 1e-6, "{diff}");
    }

    #[test]
    fn radau5_steps_over_a_stiff_damper_that_slows_the_explicit_methods() {
        // the pendulum with a stiff, heavily damped spring from its bob to the ground: a fast mode
        // of about −c/m = −3000 1/s that an explicit method must resolve for stability
        let (model, q0, qd0) = pendulum(0.4, 0.0);
        let mut scene = model.scene().clone();
        let bob = Vector3::new(q0[0], q0[1], q0[2]);
        scene.springs.push(Spring {
            name: "stiff".to_string(),
            body_i: BodyRef::Ground,
            point_i: bob + Vector3::new(0.0, 1.0, 0.0),
            body_j: BodyRef::Body(0),
            point_j: Vector3::zeros(),
            stiffness: 1e5,
            damping: 1e4,
            rest_length: 1.0,
            tension_only: false,
        });
        let model = ReferenceModel::new(&scene);
        let start = State {
            t: 0.0,
            q: q0,
            qd: qd0,
        };
        let mut steps = Vec::new();
        for method in [Method::Dopri5, Method::Radau5] {
            let mut settings = tight(method, 2.0);
            settings.step.rtol = 1e-6;
            settings.step.atol = 1e-6;
            let mut inputs = ConstantInputs::new(vec![]);
            let out = simulate(
                &model,
                &scene,
                &mut inputs,
                &start,
                &settings,
                &mut NoOutput,
            )
            .expect("runs");
            let st = out.diagnostics.integrator;
            eprintln!(
                "{}: {} steps, {} rejected, {} f, {} Newton, {} Jacobians",
                method.name(),
                st.accepted,
                st.rejected,
                st.rhs_evaluations,
                st.newton_iterations,
                st.jacobian_evaluations
            );
            steps.push(st.accepted);
        }
        assert!(
            steps[1] * 10 < steps[0],
            "radau5 {} vs dopri5 {} steps",
            steps[1],
            steps[0]
        );
    }

    /// Constant (zero) inputs with a velocity kick at given times.
    struct Kicks {
        times: Vec<f64>,
        applied: usize,
        kick: f64,
    }

    impl Inputs for Kicks {
        fn actuator_forces(
            &mut self,
            _t: f64,
            _q: &[f64],
            _qd: &[f64],
            _u: &mut [f64],
        ) -> Result<(), String> {
            Ok(())
        }
    }

    impl Events for Kicks {
        fn next_time_event(&self, t: f64) -> Option<f64> {
            self.times[self.applied..]
                .iter()
                .copied()
                .find(|&te| te >= t)
        }
        fn apply_time_event(
            &mut self,
            _t: f64,
            _q: &mut [f64],
            qd: &mut [f64],
        ) -> Result<(), String> {
            qd[1] += self.kick;
            self.applied += 1;
            Ok(())
        }
    }

    #[test]
    fn events_at_the_start_and_at_one_second_equal_chained_runs() {
        let (model, q0, qd0) = pendulum(0.5, 1.0);
        let scene = model.scene().clone();
        for method in [Method::Dopri5, Method::Adams, Method::Rk4] {
            let mut settings = tight(method, 2.0);
            settings.step.fixed_step = (method == Method::Rk4).then_some(1e-3);
            // kicks at the start and at 1 s
            let mut with_event = Kicks {
                times: vec![0.0, 1.0],
                applied: 0,
                kick: 0.4,
            };
            let one = simulate(
                &model,
                &scene,
                &mut with_event,
                &State {
                    t: 0.0,
                    q: q0.clone(),
                    qd: qd0.clone(),
                },
                &settings,
                &mut NoOutput,
            )
            .expect("runs");
            assert_eq!(one.diagnostics.time_events, 2);
            let mut qd_kicked = qd0.clone();
            qd_kicked[1] += 0.4;
            let mut none = Kicks {
                times: vec![],
                applied: 0,
                kick: 0.0,
            };
            settings.t_end = 1.0;
            let first = simulate(
                &model,
                &scene,
                &mut none,
                &State {
                    t: 0.0,
                    q: q0.clone(),
                    qd: qd_kicked,
                },
                &settings,
                &mut NoOutput,
            )
            .expect("runs");
            let (q1, mut qd1) = (first.state.q.clone(), first.state.qd.clone());
            with_event
                .apply_time_event(1.0, &mut q1.clone(), &mut qd1)
                .unwrap();
            settings.t_end = 2.0;
            let second = simulate(
                &model,
                &scene,
                &mut none,
                &State {
                    t: 1.0,
                    q: q1.clone(),
                    qd: qd1.clone(),
                },
                &settings,
                &mut NoOutput,
            )
            .expect("runs");
            let diff = one
                .state
                .q
                .iter()
                .chain(&one.state.qd)
                .zip(second.state.q.iter().chain(&second.state.qd))
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            eprintln!(
                "{}: event run vs chained runs differ by {diff:.1e}",
                method.name()
            );
            assert!(diff <= 1e-12, "{}: {diff}", method.name());
        }
    }

    /// A 2 kg point-like body hanging on a tension-only spring (k = 800 N/m, l0 = 1 m) from the
    /// origin, at equilibrium and thrown upwards at `v0`.
    fn thrown_on_a_cable(v0: f64) -> (ReferenceModel, Vec<f64>, Vec<f64>, [f64; 2]) {
        let (m, k, l0, g) = (2.0, 800.0, 1.0, 9.81);
        let z_eq = -l0 - m * g / k;
        let mut bob = body(
            "bob",
            m,
            Vector3::new(0.0, 0.0, z_eq),
            Vector4::new(1.0, 0.0, 0.0, 0.0),
        );
        bob.inertia = nalgebra::Matrix3::identity() * 0.01;
        let mut sc = scene(vec![bob], vec![]);
        sc.springs.push(Spring {
            name: "cable".to_string(),
            body_i: BodyRef::Ground,
            point_i: Vector3::zeros(),
            body_j: BodyRef::Body(0),
            point_j: Vector3::zeros(),
            stiffness: k,
            damping: 0.0,
            rest_length: l0,
            tension_only: true,
        });
        let q0 = vec![0.0, 0.0, z_eq, 1.0, 0.0, 0.0, 0.0];
        let mut qd0 = vec![0.0; 7];
        qd0[2] = v0;
        // taut: z − z_eq = (v0/ω) sin ωt reaches m g / k (l = l0); then a free flight back to l = l0
        let omega = (k / m).sqrt();
        let slack = (m * g / k * omega / v0).asin() / omega;
        let v_slack = v0 * (omega * slack).cos();
        let taut = slack + 2.0 * v_slack / g;
        (ReferenceModel::new(&sc), q0, qd0, [slack, taut])
    }

    #[test]
    fn a_thrown_mass_goes_slack_and_taut_at_the_exact_times() {
        let (model, q0, qd0, exact) = thrown_on_a_cable(1.5);
        let scene = model.scene().clone();
        for method in [Method::Dopri5, Method::Adams, Method::Radau5] {
            let mut inputs = ConstantInputs::new(vec![]);
            let mut settings = tight(method, exact[1] + 0.1);
            settings.step.rtol = 1e-11;
            settings.step.atol = 1e-11;
            let out = simulate(
                &model,
                &scene,
                &mut inputs,
                &State {
                    t: 0.0,
                    q: q0.clone(),
                    qd: qd0.clone(),
                },
                &settings,
                &mut NoOutput,
            )
            .expect("runs");
            let events = &out.diagnostics.state_events;
            eprintln!("{}: events {events:?}, exact {exact:?}", method.name());
            assert_eq!(events.len(), 2, "{}: {events:?}", method.name());
            assert!(!events[0].rising && events[1].rising);
            for (e, t) in events.iter().zip(exact) {
                assert!((e.t - t).abs() <= 1e-8, "{}: {} vs {t}", method.name(), e.t);
            }
            // an undamped cable is conservative (its potential is C¹ at the slack point)
            let drift = out.diagnostics.energy.expect("conservative").relative_drift;
            assert!(drift < 1e-7, "{}: energy drift {drift}", method.name());
        }
    }

    #[test]
    fn a_root_in_the_first_step_of_a_fixed_step_run_is_located() {
        // RK4 at h = 0.05 s: the slack point (0.0167 s) lies inside the very first step
        let (model, q0, qd0, exact) = thrown_on_a_cable(1.5);
        let scene = model.scene().clone();
        let mut settings = tight(Method::Rk4, 0.1);
        settings.step.fixed_step = Some(0.05);
        let mut inputs = ConstantInputs::new(vec![]);
        let start = State {
            t: 0.0,
            q: q0,
            qd: qd0,
        };
        let out = simulate(
            &model,
            &scene,
            &mut inputs,
            &start,
            &settings,
            &mut NoOutput,
        )
        .expect("runs");
        let events = &out.diagnostics.state_events;
        eprintln!("rk4 h = 0.05: {events:?}, exact {}", exact[0]);
        assert_eq!(events.len(), 1);
        // no error control: the root is as good as the cubic interpolant of the straddling step
        assert!((events[0].t - exact[0]).abs() < 1e-3, "{events:?}");
    }

    #[test]
    fn an_absurd_step_stops_with_an_error_and_finite_output() {
        let (model, q0, qd0) = pendulum(0.5, 1.0);
        let scene = model.scene().clone();
        // RK4 at h ω ≈ 3.5 (beyond its stability limit 2.8), no constraint handling: grows until the
        // model's system matrix breaks down or the numbers overflow
        let mut settings = SimulationSettings {
            method: Method::Rk4,
            handling: ConstraintHandling::None,
            t_end: 1000.0,
            ..SimulationSettings::default()
        };
        settings.step.fixed_step = Some(0.8);
        settings.step.max_step = 10.0;
        let mut inputs = ConstantInputs::new(vec![]);
        let mut csv = crate::output::TrajectoryCsv::new(Vec::new(), &scene).unwrap();
        let failure = simulate(
            &model,
            &scene,
            &mut inputs,
            &State {
                t: 0.0,
                q: q0.clone(),
                qd: qd0.clone(),
            },
            &settings,
            &mut csv,
        )
        .expect_err("diverges");
        eprintln!("{failure}");
        let SimulationError::Step { t, .. } = failure.error else {
            panic!("a step error: {failure}")
        };
        assert!(t > 0.0 && t < 1000.0 && t >= failure.last_good.state.t);
        assert!(failure.last_good.state.q.iter().all(|v| v.is_finite()));
        let text = String::from_utf8(csv.into_inner()).unwrap();
        let rows: Vec<&str> = text.lines().skip(1).collect();
        assert!(!rows.is_empty(), "the samples before the failure are kept");
        for row in rows {
            for field in row.split(',') {
                let v: f64 = field.parse().expect("a number");
                assert!(v.is_finite(), "{row}");
            }
        }
    }
}

#[cfg(test)]
mod fast_cabin_tests {
    use super::*;
    use crate::ReferenceModel;
    use nalgebra::Vector3;

    fn shipped(name: &str) -> Scene {
        let path = model_spec::find_scene(name).expect("shipped scene");
        Scene::load(&path).expect("valid scene")
    }

    /// The `held` run with a kick: the base moves at 0.2 m/s along x and turns at 0.02 rad/s about
    /// y (projected onto the constraints by [`simulate`]).
    fn kicked_held<M: Model + ?Sized>(model: &M, scene: &Scene) -> PreparedRun {
        let held = scene
            .settings
            .runs
            .iter()
            .find(|r| r.name == "held")
            .expect("a held run");
        let mut prepared = prepare_run(model, scene, held).expect("statics");
        let base = scene.body_index("base").expect("a base");
        let e = model_spec::kinematics::e_matrix(&body_parameters(&prepared.start.q, base));
        prepared.start.qd[7 * base] = 0.2;
        let pd = 0.5 * e.transpose() * Vector3::new(0.0, 0.02, 0.0);
        prepared.start.qd[7 * base + 3..7 * base + 7].copy_from_slice(pd.as_slice());
        prepared
    }

    /// Runs the kicked `held` fast-cabin to `t_end` with Adams (the paper's method) and `handling`.
    fn kicked_run<M: Model + ?Sized>(
        model: &M,
        scene: &Scene,
        handling: ConstraintHandling,
        t_end: f64,
    ) -> Diagnostics {
        let mut prepared = kicked_held(model, scene);
        let settings = SimulationSettings {
            method: Method::Adams,
            handling,
            t_end,
            ..SimulationSettings::default()
        };
        let out = simulate(
            model,
            scene,
            &mut prepared.inputs,
            &prepared.start,
            &settings,
            &mut NoOutput,
        )
        .expect("runs");
        let d = out.diagnostics;
        eprintln!(
            "{} to {t_end} s: {} steps, {} f, |Φ| {:.1e}, |Φq q̇| {:.1e}, |pᵀp − 1| {:.1e}, wall {:.2} s",
            handling.name(),
            d.integrator.accepted,
            d.integrator.rhs_evaluations,
            d.max_constraint_residual,
            d.max_velocity_residual,
            d.max_norm_error,
            d.wall_time_s,
        );
        d
    }

    /// Partitioning and projection hold ‖Φ‖ ≤ 1e-10 and |pᵀp − 1| ≤ 1e-12 over `t_end`; without
    /// handling the drift exceeds 1e-9 by `t_end` and grows (from `t_end / 4`).
    fn constraints_hold_and_drift_without_handling<M: Model + ?Sized>(
        model: &M,
        scene: &Scene,
        t_end: f64,
    ) {
        for handling in [
            ConstraintHandling::Partitioning,
            ConstraintHandling::Projection,
        ] {
            let d = kicked_run(model, scene, handling, t_end);
            assert!(
                d.max_constraint_residual <= 1e-10,
                "{}: {d:?}",
                handling.name()
            );
            assert!(
                d.max_velocity_residual <= 1e-10,
                "{}: {d:?}",
                handling.name()
            );
            assert!(d.max_norm_error <= 1e-12, "{}: {d:?}", handling.name());
        }
        let drift = |t: f64| {
            let d = kicked_run(model, scene, ConstraintHandling::None, t);
            d.max_constraint_residual.max(d.max_norm_error)
        };
        let (early, late) = (drift(0.25 * t_end), drift(t_end));
        assert!(
            late > 1e-9,
            "no handling drifts beyond the handled bounds: {late:e}"
        );
        assert!(
            late > 2.0 * early,
            "and the drift grows: {early:e} → {late:e}"
        );
    }

    #[test]
    fn kicked_fast_cabin_keeps_its_constraints_over_600_s_and_drifts_without_handling() {
        let scene = shipped("fast-cabin");
        let model =
            crate::generated_model::GeneratedModel::find("fast-cabin").expect("compiled in");
        constraints_hold_and_drift_without_handling(&model, &scene, 600.0);
    }

    #[test]
    fn generated_and_reference_models_give_the_same_kicked_run() {
        let scene = shipped("fast-cabin");
        let generated =
            crate::generated_model::GeneratedModel::find("fast-cabin").expect("compiled in");
        let reference = ReferenceModel::new(&scene);
        let finals: Vec<Vec<f64>> = [&generated as &dyn Model, &reference]
            .into_iter()
            .map(|model| {
                let mut prepared = kicked_held(model, &scene);
                let settings = SimulationSettings {
                    method: Method::Dopri5,
                    t_end: 2.0,
                    ..SimulationSettings::default()
                };
                simulate(
                    model,
                    &scene,
                    &mut prepared.inputs,
                    &prepared.start,
                    &settings,
                    &mut NoOutput,
                )
                .expect("runs")
                .state
                .q
            })
            .collect();
        let diff = finals[0]
            .iter()
            .zip(&finals[1])
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        eprintln!("generated vs reference after 2 s: {diff:.1e} m");
        assert!(diff < 1e-8, "{diff}");
    }

    #[test]
    fn conservative_scene_keeps_its_energy_with_the_adaptive_methods() {
        let scene = shipped("conservative");
        let model =
            crate::generated_model::GeneratedModel::find("conservative").expect("compiled in");
        let kick = &scene.settings.runs[0];
        for method in [Method::Dopri5, Method::Adams, Method::Radau5] {
            let mut prepared = prepare_run(&model, &scene, kick).expect("run");
            let settings = SimulationSettings {
                method,
                step: StepSettings {
                    rtol: 1e-10,
                    atol: 1e-10,
                    ..StepSettings::default()
                },
                t_end: 600.0,
                ..SimulationSettings::default()
            };
            let out = simulate(
                &model,
                &scene,
                &mut prepared.inputs,
                &prepared.start,
                &settings,
                &mut NoOutput,
            )
            .expect("runs");
            let d = &out.diagnostics;
            let e = d.energy.expect("conservative");
            eprintln!(
                "{}: {} steps, {} f, energy drift {:.2e} J ({:.2e} of the kinetic energy), |Φ| {:.1e}, wall {:.2} s",
                method.name(),
                d.integrator.accepted,
                d.integrator.rhs_evaluations,
                e.max_drift,
                e.relative_drift,
                d.max_constraint_residual,
                d.wall_time_s
            );
            assert!(d.conservative);
            // over 600 s: the kick's kinetic energy (about 40 J) is tiny beside the stretched cables'
            // potential (about 6e6 J), whose round-off and tolerance-level errors dominate the drift
            // (measured 5.5e-6 Adams, 6.1e-6 DOPRI5, 2.2e-5 Radau5 of the kinetic energy, i.e.
            // below 2e-10 of the total)
            assert!(e.relative_drift < 5e-5, "{}: {e:?}", method.name());
            assert!(
                e.max_drift < 1e-9 * e.initial.abs(),
                "{}: {e:?}",
                method.name()
            );
        }
    }
}
