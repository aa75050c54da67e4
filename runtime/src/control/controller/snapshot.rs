//! The whole changing state of a [`Controller`] as plain data ([`ControllerState`]), so that a run
//! saved at some time goes on from a file as the run it was taken from.

use nalgebra::SVector;
use serde::{Deserialize, Serialize};

use super::estimate::{BasePrediction, History, Quadratic};
use super::{Controller, ControllerError, Stage, StaticForces};
use crate::control::noise::Rng;

/// Everything of a controller that changes during a run — its settings, legs and feedforward
/// function aside: the index of the next sample, what is in effect, the result of the last
/// sample while it waits for its lag event, the samples the next one is differenced against and
/// the measurement noise's generator. [`Controller::state`] reads it, [`Controller::set_state`]
/// puts it back. Vectors are plain lists (m, m/s, Euler parameters, N per leg).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerState {
    /// Index `k` of the next sample (at `kT`).
    pub next_sample: u64,
    /// In effect now.
    pub active: StageState,
    /// The last sample's result, waiting for its lag event (`None`: nothing waits).
    pub pending: Option<StageState>,
    /// The base position's `r(k−1)`, `r(k−2)`, `v̂(k−1)` (`None`: no sample yet).
    pub position: Option<[Vec<f64>; 3]>,
    /// The base Euler parameters' samples, the same way.
    pub orientation: Option<[Vec<f64>; 3]>,
    /// The measurement noise generator's 256 bits.
    pub noise: [u64; 4],
}

/// One sample's result ([`ControllerState::active`], [`ControllerState::pending`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StageState {
    /// The sample's time `kT`, s.
    pub sample_time: f64,
    /// The position's prediction: value, rate, acceleration (m, m/s, m/s²).
    pub position: [Vec<f64>; 3],
    /// The Euler parameters' prediction, the same way.
    pub orientation: [Vec<f64>; 3],
    /// The feedforward `u_ff`, N per leg.
    pub feedforward: Vec<f64>,
    /// The `Hold` ideal `l̄_i(k+1)`, m.
    pub held_length: Vec<f64>,
    /// The `Hold` ideal `l̄̇_i(k+1)`, m/s.
    pub held_rate: Vec<f64>,
    /// The `Sampled` servo's force, N per leg.
    pub held_force: Vec<f64>,
}

/// Why a [`ControllerState`] does not fit a controller.
fn misfit(what: &str) -> ControllerError {
    ControllerError::State(what.to_string())
}

fn vector<const N: usize>(what: &str, values: &[f64]) -> Result<SVector<f64, N>, ControllerError> {
    if values.len() != N || !values.iter().all(|v| v.is_finite()) {
        return Err(misfit(&format!(
            "{what} must be {N} finite numbers, got {values:?}"
        )));
    }
    Ok(SVector::from_column_slice(values))
}

fn quadratic<const N: usize>(q: &Quadratic<N>) -> [Vec<f64>; 3] {
    [q.value, q.rate, q.acceleration].map(|v| v.as_slice().to_vec())
}

fn to_quadratic<const N: usize>(
    what: &str,
    [value, rate, acceleration]: &[Vec<f64>; 3],
) -> Result<Quadratic<N>, ControllerError> {
    Ok(Quadratic {
        value: vector(what, value)?,
        rate: vector(what, rate)?,
        acceleration: vector(what, acceleration)?,
    })
}

fn history<const N: usize>(h: &History<N>) -> [Vec<f64>; 3] {
    [h.last, h.before_last, h.last_rate].map(|v| v.as_slice().to_vec())
}

fn to_history<const N: usize>(
    what: &str,
    [last, before_last, last_rate]: &[Vec<f64>; 3],
) -> Result<History<N>, ControllerError> {
    Ok(History {
        last: vector(what, last)?,
        before_last: vector(what, before_last)?,
        last_rate: vector(what, last_rate)?,
    })
}

impl StageState {
    fn of(stage: &Stage) -> Self {
        StageState {
            sample_time: stage.prediction.sample_time,
            position: quadratic(&stage.prediction.position),
            orientation: quadratic(&stage.prediction.orientation),
            feedforward: stage.feedforward.clone(),
            held_length: stage.held_length.clone(),
            held_rate: stage.held_rate.clone(),
            held_force: stage.held_force.clone(),
        }
    }

    fn to_stage(&self, legs: usize) -> Result<Stage, ControllerError> {
        for (what, values) in [
            ("feedforward", &self.feedforward),
            ("held length", &self.held_length),
            ("held rate", &self.held_rate),
            ("held force", &self.held_force),
        ] {
            super::check_legs(what, values.len(), legs)?;
            if !values.iter().all(|v| v.is_finite()) {
                return Err(misfit(&format!("{what} must be finite, got {values:?}")));
            }
        }
        if !self.sample_time.is_finite() {
            return Err(misfit("the sample time must be finite"));
        }
        Ok(Stage {
            prediction: BasePrediction {
                sample_time: self.sample_time,
                position: to_quadratic("the position's prediction", &self.position)?,
                orientation: to_quadratic("the orientation's prediction", &self.orientation)?,
            },
            feedforward: self.feedforward.clone(),
            held_length: self.held_length.clone(),
            held_rate: self.held_rate.clone(),
            held_force: self.held_force.clone(),
        })
    }
}

impl<F: StaticForces> Controller<F> {
    /// The controller's whole changing state ([`ControllerState`]).
    pub fn state(&self) -> ControllerState {
        ControllerState {
            next_sample: self.next_sample,
            active: StageState::of(&self.active),
            pending: self.pending_ready.then(|| StageState::of(&self.pending)),
            position: self.position.history().map(history),
            orientation: self.orientation.history().map(history),
            noise: self.noise.state(),
        }
    }

    /// Puts back a state [`Controller::state`] gave, of a controller with the same settings and
    /// legs: from then on it samples, predicts and pushes as that one did. An error names what
    /// does not fit (the number of legs, a vector's length, a non-finite number).
    pub fn set_state(&mut self, state: &ControllerState) -> Result<(), ControllerError> {
        let legs = self.legs.count();
        let active = state.active.to_stage(legs)?;
        let pending = state
            .pending
            .as_ref()
            .map(|p| p.to_stage(legs))
            .transpose()?;
        let position = state
            .position
            .as_ref()
            .map(|h| to_history("the position's samples", h))
            .transpose()?;
        let orientation = state
            .orientation
            .as_ref()
            .map(|h| to_history("the orientation's samples", h))
            .transpose()?;
        let noise = Rng::from_state(state.noise)
            .ok_or_else(|| misfit("the noise generator's state must not be all zero"))?;
        self.next_sample = state.next_sample;
        self.active = active;
        self.pending_ready = pending.is_some();
        if let Some(pending) = pending {
            self.pending = pending;
        }
        self.position.restore(position);
        self.orientation.restore(orientation);
        self.noise = noise;
        Ok(())
    }
}
