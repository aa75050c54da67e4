//! What a run adds to the model: [`Inputs`] (actuator forces and further forces at every
//! right-hand side) and [`Events`] (known-time events and state functions); [`ConstantInputs`] are
//! the inputs of a run without a controller; [`InputError`] is why inputs or events stop a run.

use model_spec::record::OutOfRange;
use model_spec::{Load, Scene};

use crate::control::controller::ControllerError;
use crate::forces::{actuator_potential, apply_load, load_potential};

/// Why a run's inputs or events stop it.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum InputError {
    /// The controller failed: an event off its schedule, forces asked past an event, or its
    /// feedforward's static solve.
    #[error(transparent)]
    Controller(#[from] ControllerError),
    /// A load record (a run's `wind_record`) does not cover the time asked for.
    #[error(transparent)]
    Record(#[from] OutOfRange),
    /// A watched leg left its stroke: the run stops there.
    #[error(
        "leg{leg} left the stroke at t = {t:.3} s: length {length:.4} m {side} the limit {limit} m"
    )]
    LeftStroke {
        /// The leg's number, from 1 (in the hexapod's leg order: `leg3` is 3).
        leg: usize,
        /// When, s.
        t: f64,
        /// Its length then, m.
        length: f64,
        /// The limit it passed, m.
        limit: f64,
        /// Which limit.
        side: StrokeSide,
    },
}

/// Which end of its stroke a leg left by.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum StrokeSide {
    /// Shorter than the lower limit.
    Below,
    /// Longer than the upper limit.
    Above,
}

impl std::fmt::Display for StrokeSide {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            StrokeSide::Below => "below",
            StrokeSide::Above => "above",
        })
    }
}

/// What a run adds to the model's own forces, evaluated at every right-hand side.
pub trait Inputs {
    /// The actuator forces `u` (N, one per actuator) at `(t, q, q̇)`; an error (e.g. a controller
    /// asked past the event it waits for) stops the run.
    fn actuator_forces(
        &mut self,
        t: f64,
        q: &[f64],
        qd: &[f64],
        u: &mut [f64],
    ) -> Result<(), InputError>;

    /// Adds further generalized forces (wind, …) to `out` (n entries); an error (e.g. a time a
    /// load record does not cover) stops the run. Default: none.
    fn add_forces(
        &mut self,
        _t: f64,
        _q: &[f64],
        _qd: &[f64],
        _out: &mut [f64],
    ) -> Result<(), InputError> {
        Ok(())
    }

    /// The potential energy (J) of the forces these inputs apply, when they have one (constant
    /// actuator forces, constant point loads); `None` (the default) when they do work that no
    /// potential accounts for. Decides whether a run's energy is checked for drift.
    fn potential(&self, _scene: &Scene, _q: &[f64]) -> Option<f64> {
        None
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
    /// re-projects them onto the constraints before restarting). An error stops the run.
    fn apply_time_event(
        &mut self,
        _t: f64,
        _q: &mut [f64],
        _qd: &mut [f64],
    ) -> Result<(), InputError> {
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
    ) -> Result<(), InputError> {
        Ok(())
    }
}

/// Constant actuator forces and constant loads (the `held` and `free` runs of a scene).
#[derive(Clone, Debug, PartialEq)]
pub struct ConstantInputs {
    /// Actuator forces, N.
    pub u: Vec<f64>,
    /// Loads beside the scene's own (a run's `loads`).
    pub loads: Vec<Load>,
}

impl ConstantInputs {
    /// Constant actuator forces `u` (N) and no extra loads.
    pub fn new(u: Vec<f64>) -> Self {
        ConstantInputs {
            u,
            loads: Vec::new(),
        }
    }
}

impl Inputs for ConstantInputs {
    fn actuator_forces(
        &mut self,
        _t: f64,
        _q: &[f64],
        _qd: &[f64],
        u: &mut [f64],
    ) -> Result<(), InputError> {
        u.copy_from_slice(&self.u);
        Ok(())
    }

    fn add_forces(
        &mut self,
        _t: f64,
        q: &[f64],
        _qd: &[f64],
        out: &mut [f64],
    ) -> Result<(), InputError> {
        for load in &self.loads {
            apply_load(q, load, out);
        }
        Ok(())
    }

    fn potential(&self, scene: &Scene, q: &[f64]) -> Option<f64> {
        let mut potential = actuator_potential(scene, q, &self.u);
        for load in &self.loads {
            potential += load_potential(q, load)?;
        }
        Some(potential)
    }
}

impl Events for ConstantInputs {}
