//! The controller's memory between samples ([`Memory`]) as a value that can be read, perturbed
//! and put back, for the period map by simulation ([`crate::linear::sampled`]).

use super::estimate::{BasePrediction, History};
use super::{check_legs, Controller, ControllerError, StaticForces};

/// What the controller remembers between a sample's lag event and the next sample, all that its
/// forces until then and its next results depend on (beside the feedforward, which
/// [`Controller::set_memory`] leaves as it is). [`Controller::memory`] reads it and
/// [`Controller::set_memory`] replaces it, so that the controller's state can be perturbed like the
/// plant's (the period map by simulation, [`crate::linear::sampled`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Memory {
    /// The base position's samples for Eqs. (21), (22): `r(k−1)`, `r(k−2)` (m), `v̂(k−1)` (m/s).
    pub position: History<3>,
    /// The base's Euler parameters' samples, the same way (sign-aligned, not normalized).
    pub orientation: History<4>,
    /// The prediction in effect (about the last sample, at its `sample_time`).
    pub prediction: BasePrediction,
    /// The `Sampled` servo's force in effect, N per leg (unused by the `Continuous` servo).
    pub held_force: Vec<f64>,
}

impl<F: StaticForces> Controller<F> {
    /// The memory ([`Memory`]); `None` before the first sample and while a sample's result waits
    /// for its lag event.
    pub fn memory(&self) -> Option<Memory> {
        if self.pending_ready {
            return None;
        }
        Some(Memory {
            position: *self.position.history()?,
            orientation: *self.orientation.history()?,
            prediction: self.active.prediction,
            held_force: self.active.held_force.clone(),
        })
    }

    /// Replaces the memory ([`Memory`]): the samples the next one is differenced against, the
    /// prediction in effect (the `Hold` ideal is re-evaluated from it) and the held force. The
    /// schedule and the feedforward stay. Not while a sample's result waits for its lag event.
    pub fn set_memory(&mut self, memory: &Memory) -> Result<(), ControllerError> {
        if self.pending_ready {
            return Err(ControllerError::MemoryWhilePending {
                pending: self.next_event(),
            });
        }
        check_legs("held force", memory.held_force.len(), self.legs())?;
        self.position.set_history(memory.position);
        self.orientation.set_history(memory.orientation);
        let stage = &mut self.active;
        stage.prediction = memory.prediction;
        stage.held_force.copy_from_slice(&memory.held_force);
        let ahead = stage.prediction.at(self.settings.period);
        for i in 0..self.legs.count() {
            (stage.held_length[i], stage.held_rate[i]) = self.legs.ideal(&ahead, i);
        }
        Ok(())
    }
}
