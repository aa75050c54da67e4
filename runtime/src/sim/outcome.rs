//! How a run ended: [`RunState`] (the state reached and the diagnostics up to it) or a
//! [`SimulationFailure`] (why, and the last good state).

use crate::integrate::StepError;

use super::diagnostics::Diagnostics;
use super::setup::State;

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
