//! How a run ended: [`RunState`] (the state reached and the diagnostics up to it) or a
//! [`SimulationFailure`] (why, and the last good state); [`FailureKind`] is the why as data, with
//! stable snake_case tags for files (`summary.json`).

use serde::{Deserialize, Serialize};

use crate::integrate::StepError;
use crate::model::ModelError;

use super::diagnostics::Diagnostics;
use super::inputs::{InputError, StrokeSide};
use super::setup::State;

/// Why a run stopped early.
#[derive(Debug, thiserror::Error)]
pub enum SimulationError {
    /// The settings make no sense.
    #[error(
        "invalid settings: need t_end > t0 ({t_end} > {t0}) and a positive output interval \
         ({output_interval})"
    )]
    Settings {
        /// Start time, s.
        t0: f64,
        /// End time, s.
        t_end: f64,
        /// Interval of the output samples, s.
        output_interval: f64,
    },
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
    /// The run's inputs could not give the actuator forces.
    #[error(
        "at t = {t} s after {steps} steps and {rhs_evaluations} evaluations: inputs failed: {source}"
    )]
    Inputs {
        /// Time of the evaluation, s.
        t: f64,
        /// Accepted steps.
        steps: usize,
        /// Right-hand-side evaluations.
        rhs_evaluations: usize,
        /// What the inputs reported.
        source: InputError,
    },
    /// An event handler stopped the run (a leg left its stroke, the controller failed).
    #[error("event at t = {t} s failed: {source}")]
    Event {
        /// Time of the event, s.
        t: f64,
        /// What the handler reported.
        source: InputError,
    },
    /// The events keep naming the same time: a time event is never consumed.
    #[error(
        "event at t = {t} s failed: next_time_event keeps returning the same time: the event is \
         never consumed"
    )]
    EventNotConsumed {
        /// The time, s.
        t: f64,
    },
    /// A limit of [`crate::sim::Budget`] was passed.
    #[error(
        "at t = {t} s after {steps} steps and {rhs_evaluations} evaluations: budget exceeded: \
         {exceeded}"
    )]
    Budget {
        /// Time of the last good state, s.
        t: f64,
        /// Accepted steps.
        steps: usize,
        /// Right-hand-side evaluations.
        rhs_evaluations: usize,
        /// Which limit.
        exceeded: BudgetExceeded,
    },
    /// The joint rows left out of Φ as redundant at the initial pose (see
    /// [`model_spec::Joint::redundant`]) no longer hold: the run passed a configuration where the
    /// redundancy changed, and the system it solves is no longer the mechanism.
    #[error(
        "at t = {t} s: the redundancy of the constraints changed: the rows {} left out at the \
         initial pose are violated by {residual:.1e}; joints involved: {}",
        rows.join(", "),
        joints.join(", ")
    )]
    RedundancyChanged {
        /// Time of the step end where it showed, s.
        t: f64,
        /// The violated rows (`JOINT.sph.z`, …).
        rows: Vec<String>,
        /// Their joints.
        joints: Vec<String>,
        /// The largest violation (m, m² or dimensionless, as the rows).
        residual: f64,
    },
    /// The observer could not write.
    #[error("writing the output at t = {t} s: {source}")]
    Output {
        /// Time of the sample, s.
        t: f64,
        /// The I/O error.
        source: std::io::Error,
    },
}

/// The limit of a [`crate::sim::Budget`] a run passed.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, thiserror::Error)]
#[serde(tag = "budget", rename_all = "snake_case")]
pub enum BudgetExceeded {
    /// More right-hand-side evaluations than allowed.
    #[error("more than {limit} evaluations")]
    Evaluations {
        /// The limit.
        limit: usize,
    },
    /// More wall time than allowed.
    #[error("more than {limit_s:.1} s of wall time")]
    WallTime {
        /// The limit, s.
        limit_s: f64,
    },
}

/// What stopped a run, as data: a stable snake_case `kind` and the numbers that say how (the
/// message of the error says it in words).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum FailureKind {
    /// The settings make no sense (end time, output interval).
    InvalidSettings,
    /// A watched leg left its stroke.
    LeftStroke {
        /// The leg's number, from 1.
        leg: usize,
        /// Its length, m.
        length: f64,
        /// The limit it passed, m.
        limit: f64,
        /// Which limit.
        side: StrokeSide,
    },
    /// The controller failed (off its schedule, or its feedforward's static solve).
    Controller,
    /// A time event was never consumed.
    EventNotConsumed,
    /// The system matrix of Eq. (3) was singular (a singular configuration).
    SingularSystem,
    /// A vector had the wrong size for the model.
    SizeMismatch,
    /// The Newton iteration on the constraints did not converge.
    ConstraintNewton {
        /// Iterations made.
        iterations: usize,
        /// Last max-norm of Φ (or of `Φ_q q̇`).
        residual: f64,
    },
    /// The constraint Jacobian lost rank.
    SingularJacobian {
        /// Pivot column where the factorization broke down.
        column: usize,
    },
    /// The step size fell below the minimum.
    StepSizeUnderflow {
        /// Step size tried last, s.
        h: f64,
        /// Consecutive rejections.
        rejected: usize,
    },
    /// The implicit method's stage iteration diverged even at tiny steps.
    NewtonDivergence {
        /// Consecutive failures.
        failures: usize,
    },
    /// The run's inputs failed (for a reason other than the controller's).
    Inputs,
    /// The state or its derivative became NaN or infinite.
    NonFinite,
    /// A limit of the run's budget was passed.
    BudgetExceeded {
        /// Which limit.
        #[serde(flatten)]
        exceeded: BudgetExceeded,
    },
    /// The rows left out as redundant no longer hold (the redundancy changed).
    RedundancyChanged {
        /// The violated rows.
        rows: Vec<String>,
        /// The largest violation.
        residual: f64,
    },
    /// The output could not be written.
    Output,
}

impl SimulationError {
    /// The failure as data.
    pub fn kind(&self) -> FailureKind {
        match self {
            SimulationError::Settings { .. } => FailureKind::InvalidSettings,
            SimulationError::Step { source, .. } => match source {
                StepError::Model(ModelError::Singular { .. }) => FailureKind::SingularSystem,
                StepError::Model(ModelError::Size { .. }) => FailureKind::SizeMismatch,
                StepError::ConstraintNewton {
                    iterations,
                    residual,
                    ..
                } => FailureKind::ConstraintNewton {
                    iterations: *iterations,
                    residual: *residual,
                },
                StepError::SingularJacobian { column, .. } => {
                    FailureKind::SingularJacobian { column: *column }
                }
                StepError::StepSizeUnderflow { h, rejected, .. } => {
                    FailureKind::StepSizeUnderflow {
                        h: *h,
                        rejected: *rejected,
                    }
                }
                StepError::NewtonDivergence { failures, .. } => FailureKind::NewtonDivergence {
                    failures: *failures,
                },
                StepError::Inputs { .. } => FailureKind::Inputs,
                StepError::NonFinite { .. } => FailureKind::NonFinite,
            },
            SimulationError::Inputs { source, .. } | SimulationError::Event { source, .. } => {
                match source {
                    InputError::Controller(_) => FailureKind::Controller,
                    InputError::LeftStroke {
                        leg,
                        length,
                        limit,
                        side,
                        ..
                    } => FailureKind::LeftStroke {
                        leg: *leg,
                        length: *length,
                        limit: *limit,
                        side: *side,
                    },
                }
            }
            SimulationError::EventNotConsumed { .. } => FailureKind::EventNotConsumed,
            SimulationError::Budget { exceeded, .. } => FailureKind::BudgetExceeded {
                exceeded: *exceeded,
            },
            SimulationError::RedundancyChanged { rows, residual, .. } => {
                FailureKind::RedundancyChanged {
                    rows: rows.clone(),
                    residual: *residual,
                }
            }
            SimulationError::Output { .. } => FailureKind::Output,
        }
    }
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

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn failure_kinds_have_stable_tags_and_read_back() {
        let cases = [
            (
                FailureKind::LeftStroke {
                    leg: 3,
                    length: 8.6000001,
                    limit: 8.6,
                    side: StrokeSide::Above,
                },
                json!({"kind": "left_stroke", "leg": 3, "length": 8.6000001, "limit": 8.6, "side": "above"}),
            ),
            (
                FailureKind::BudgetExceeded {
                    exceeded: BudgetExceeded::Evaluations { limit: 50 },
                },
                json!({"kind": "budget_exceeded", "budget": "evaluations", "limit": 50}),
            ),
            (
                FailureKind::BudgetExceeded {
                    exceeded: BudgetExceeded::WallTime { limit_s: 20.0 },
                },
                json!({"kind": "budget_exceeded", "budget": "wall_time", "limit_s": 20.0}),
            ),
            (FailureKind::NonFinite, json!({"kind": "non_finite"})),
        ];
        for (kind, expected) in cases {
            let value = serde_json::to_value(&kind).expect("serializes");
            assert_eq!(value, expected);
            let back: FailureKind = serde_json::from_value(value).expect("reads back");
            assert_eq!(back, kind);
        }
    }
}
