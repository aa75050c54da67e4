//! The paper's experiment (docs/plant.md, Runs): a scene's run with its wind and its controller wired
//! into the simulation loop of [`crate::sim`].
//!
//! - The wind's generalized force ([`Wind::add_generalized_force`], tabulated over the run) is added
//!   to the applied forces at every right-hand side.
//! - The controller's samples and lags are known-time events: the loop stops exactly on each and
//!   restarts the integrator; at a sample the base pose and the legs' lengths and rates are read
//!   from the state (the same [`crate::state::leg_length_and_rate`] the CSV uses).
//! - The actuator forces come from [`Controller::force`] at every right-hand side (the
//!   `continuous` servo follows the actual legs; the `sampled` servo's force is held).
//! - Feedforward: both settings solve the statics of the platform at its ideal pose with the base
//!   held at a given pose ([`crate::statics::static_actuator_forces_held`]), after assembling the
//!   leg parts for those two poses ([`crate::statics::assemble`]): `static` once, for the initial
//!   base pose (the paper's constant `u0`); `model` at every sample, for the base pose predicted
//!   one period ahead.
//! - Optionally ([`ExperimentInputs::stop_outside_stroke`]) a leg leaving its stroke stops the run
//!   (a state event per limit), with the leg, the time and the length in the error.

use model_spec::settings::Run;
use model_spec::{BodyRef, Hexapod, Scene};

use super::inputs::{ConstantInputs, Events, InputError, Inputs, StrokeSide};
use super::setup::{prepare_run, State};
use crate::control::controller::{
    ConstantForces, Controller, ControllerError, EventKind, FeedforwardError, StaticForces,
};
use crate::control::wind::{Wind, WindError, WindTables};
use crate::model::{Model, ModelError};
use crate::state::{leg_length_and_rate, Pose};
use crate::statics::HeldStatics;

/// Node spacing of the wind table, s (interpolation error about 1e-4 N, see [`Wind::tabulated`]).
const WIND_TABLE_STEP: f64 = 0.01;

/// Why a run could not be set up.
#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    /// The model could not evaluate (the static solve, the assembly).
    #[error("{0}")]
    Model(#[from] ModelError),
    /// The wind settings are out of range.
    #[error("{0}")]
    Wind(#[from] WindError),
    /// The controller settings are out of range, or its feedforward failed.
    #[error("{0}")]
    Controller(#[from] ControllerError),
    /// The run does not fit the scene it is run on.
    #[error("run {run}: {message}")]
    Scene {
        /// The run.
        run: String,
        /// What does not fit.
        message: String,
    },
}

/// The feedforward a run's controller calls: the paper's constant forces `u0` (`static`), or the
/// statics solved anew for each base pose (`model`).
#[derive(Clone)]
enum FeedforwardForces<'m> {
    /// `feedforward = "static"`.
    Constant(ConstantForces),
    /// `feedforward = "model"`.
    Model(HeldStatics<'m>),
}

impl StaticForces for FeedforwardForces<'_> {
    fn static_forces(&mut self, base: &Pose, out: &mut [f64]) -> Result<(), FeedforwardError> {
        match self {
            FeedforwardForces::Constant(forces) => forces.static_forces(base, out),
            FeedforwardForces::Model(statics) => Ok(statics.forces(base, out)?),
        }
    }
}

/// The controller of a run and the legs it reads.
#[derive(Clone)]
struct Control<'m> {
    controller: Controller<FeedforwardForces<'m>>,
    hexapod: Hexapod,
    lengths: Vec<f64>,
    rates: Vec<f64>,
    forces: Vec<f64>,
}

impl Control<'_> {
    fn measure(&mut self, q: &[f64], qd: &[f64]) {
        for i in 0..self.lengths.len() {
            (self.lengths[i], self.rates[i]) = leg_length_and_rate(&self.hexapod, i, q, qd);
        }
    }
}

/// A run's inputs and events: constant forces and loads, the wind, the controller (see the module
/// documentation). A clone is an independent copy (the controller's memory included).
#[derive(Clone)]
pub struct ExperimentInputs<'m> {
    constant: ConstantInputs,
    wind: Option<Wind>,
    control: Option<Control<'m>>,
    /// The hexapod whose legs the stroke events watch (`None`: no stroke events).
    stroke_watch: Option<Hexapod>,
    /// The time of the last controller event applied, s.
    last_event: f64,
}

impl<'m> ExperimentInputs<'m> {
    /// The run's controller, if it has one.
    pub fn controller(&self) -> Option<&Controller<impl StaticForces + 'm>> {
        self.control.as_ref().map(|c| &c.controller)
    }

    /// The run's controller, to read or set its memory between events
    /// ([`Controller::set_memory`]).
    pub fn controller_mut(&mut self) -> Option<&mut Controller<impl StaticForces + 'm>> {
        self.control.as_mut().map(|c| &mut c.controller)
    }

    /// The wind of the run, if any.
    pub fn wind(&self) -> Option<&Wind> {
        self.wind.as_ref()
    }

    /// Makes a leg leaving its stroke stop the run (a state event per leg and limit), for a scene
    /// with a hexapod.
    pub fn stop_outside_stroke(&mut self, scene: &Scene) {
        self.stroke_watch = scene.hexapod.clone();
    }

    /// The feedforward in effect (N, one per leg), for a controlled run.
    pub fn feedforward(&self) -> Option<&[f64]> {
        self.control.as_ref().map(|c| c.controller.feedforward())
    }
}

impl Inputs for ExperimentInputs<'_> {
    fn actuator_forces(
        &mut self,
        t: f64,
        q: &[f64],
        qd: &[f64],
        u: &mut [f64],
    ) -> Result<(), InputError> {
        let Some(control) = &mut self.control else {
            return self.constant.actuator_forces(t, q, qd, u);
        };
        control.measure(q, qd);
        control
            .controller
            .force(t, &control.lengths, &control.rates, &mut control.forces)?;
        u.fill(0.0);
        for (&a, &f) in control.hexapod.actuators.iter().zip(&control.forces) {
            u[a] = f;
        }
        Ok(())
    }

    fn add_forces(&mut self, t: f64, q: &[f64], qd: &[f64], out: &mut [f64]) {
        self.constant.add_forces(t, q, qd, out);
        if let Some(wind) = &self.wind {
            wind.add_generalized_force(q, t, out);
        }
    }

    fn potential(&self, scene: &Scene, q: &[f64]) -> Option<f64> {
        if self.wind.is_some() || self.control.is_some() {
            return None;
        }
        self.constant.potential(scene, q)
    }
}

/// Slack when two controller instants computed apart (`kT + lag` and `(k+1)T` when the lag equals
/// the period) are the same instant: `1e-9 (1 + |t|)` s, the controller's own.
fn same_instant(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * (1.0 + a.abs())
}

impl Events for ExperimentInputs<'_> {
    fn next_time_event(&self, _t: f64) -> Option<f64> {
        let te = self.control.as_ref()?.controller.next_event().time;
        // an instant that differs from the last one applied by rounding only is that instant
        Some(if same_instant(te, self.last_event) {
            self.last_event
        } else {
            te
        })
    }

    fn apply_time_event(
        &mut self,
        t: f64,
        q: &mut [f64],
        qd: &mut [f64],
    ) -> Result<(), InputError> {
        let Some(control) = &mut self.control else {
            return Ok(());
        };
        let event = control.controller.next_event();
        let result = match event.kind {
            EventKind::Sample => {
                control.measure(q, qd);
                let base = Pose::of_body(q, control.hexapod.base);
                control
                    .controller
                    .on_sample(t, &base, &control.lengths, &control.rates)
            }
            EventKind::Lag => control.controller.on_lag(t),
        };
        self.last_event = t;
        Ok(result?)
    }

    fn state_function_count(&self) -> usize {
        self.stroke_watch
            .as_ref()
            .map_or(0, |h| 2 * h.base_points.len())
    }

    fn state_functions(&self, _t: f64, q: &[f64], qd: &[f64], out: &mut [f64]) {
        let Some(h) = &self.stroke_watch else { return };
        for i in 0..h.base_points.len() {
            let (l, _) = leg_length_and_rate(h, i, q, qd);
            out[2 * i] = l - h.stroke[0];
            out[2 * i + 1] = h.stroke[1] - l;
        }
    }

    fn apply_state_event(
        &mut self,
        index: usize,
        t: f64,
        q: &mut [f64],
        qd: &mut [f64],
    ) -> Result<(), InputError> {
        let Some(h) = &self.stroke_watch else {
            return Ok(());
        };
        let (leg, side) = (index / 2, index % 2);
        let (length, _) = leg_length_and_rate(h, leg, q, qd);
        Err(InputError::LeftStroke {
            leg: leg + 1,
            t,
            length,
            limit: h.stroke[side],
            side: if side == 0 {
                StrokeSide::Below
            } else {
                StrokeSide::Above
            },
        })
    }
}

/// A scene's run, ready for [`crate::sim::simulate`].
pub struct Experiment<'m> {
    /// The run's name.
    pub name: String,
    /// The initial state (the scene's pose, the run's initial velocities).
    pub start: State,
    /// Inputs and events.
    pub inputs: ExperimentInputs<'m>,
    /// End time, s.
    pub t_end: f64,
    /// The platform's step target (world, m), for a step run.
    pub step: Option<[f64; 3]>,
}

/// Sets up `run` (of the scene that defines it) on `scene` (the scene it is simulated on: the same,
/// or the variant `run.scene` names) with `model` (built from `scene`).
pub fn prepare_experiment<'m>(
    model: &'m dyn Model,
    scene: &Scene,
    run: &Run,
) -> Result<Experiment<'m>, ExperimentError> {
    prepare_experiment_sharing(model, scene, run, &WindTables::default())
}

/// [`prepare_experiment`] with the wind's table taken from `winds` (built there when it is not
/// yet), for many runs of the same wind.
pub fn prepare_experiment_sharing<'m>(
    model: &'m dyn Model,
    scene: &Scene,
    run: &Run,
    winds: &WindTables,
) -> Result<Experiment<'m>, ExperimentError> {
    let misfit = |message: String| ExperimentError::Scene {
        run: run.name.clone(),
        message,
    };
    let prepared = prepare_run(model, scene, run)?;
    let wind = match &run.wind {
        Some(settings) => {
            if settings.body >= scene.bodies.len() {
                return Err(misfit(format!(
                    "the wind's body {} is not a body of scene {}",
                    settings.body, scene.name
                )));
            }
            Some(
                winds
                    .tabulated(settings, run.t_end, WIND_TABLE_STEP)?
                    .scaled(run.wind_scale)?,
            )
        }
        None => None,
    };
    let control = match &run.controller {
        Some(settings) => {
            let hexapod = scene
                .hexapod
                .clone()
                .ok_or_else(|| misfit(format!("scene {} has no hexapod to control", scene.name)))?;
            let mut ideal = Pose::initial(scene, BodyRef::Body(hexapod.platform))
                .ok_or_else(|| misfit("the hexapod's platform is not a body".to_string()))?;
            ideal.position += run.step;
            let mut statics = HeldStatics::new(model, scene, &hexapod, ideal);
            let feedforward = match settings.feedforward {
                model_spec::settings::Feedforward::Static => {
                    let base = Pose::initial(scene, hexapod.base)
                        .ok_or_else(|| misfit("the hexapod's base is not a body".to_string()))?;
                    let mut u0 = vec![0.0; hexapod.base_points.len()];
                    statics.forces(&base, &mut u0)?;
                    FeedforwardForces::Constant(ConstantForces(u0))
                }
                model_spec::settings::Feedforward::Model => FeedforwardForces::Model(statics),
            };
            let noise_seed = run.wind.as_ref().map_or(0, |w| w.seed) ^ 0x006e_6f69_7365; // "noise": a stream apart from the wind
            let controller =
                Controller::for_scene(settings, scene, run.step, feedforward, noise_seed)?;
            let legs = hexapod.base_points.len();
            Some(Control {
                controller,
                hexapod,
                lengths: vec![0.0; legs],
                rates: vec![0.0; legs],
                forces: vec![0.0; legs],
            })
        }
        None => None,
    };
    Ok(Experiment {
        name: run.name.clone(),
        start: prepared.start,
        inputs: ExperimentInputs {
            constant: prepared.inputs,
            wind,
            control,
            stroke_watch: None,
            last_event: f64::NEG_INFINITY,
        },
        t_end: run.t_end,
        step: (run.step != nalgebra::Vector3::zeros()).then(|| run.step.into()),
    })
}
