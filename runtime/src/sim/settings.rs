//! [`SimulationSettings`]: how a run is integrated, and its [`Budget`]. Its [`Default`] is the one
//! default run configuration: what `stewart run` uses unless told otherwise (DOPRI5, projection
//! after every step, rtol = atol = 1e-6, a sample every 0.02 s), chosen for the paper's runs: the
//! controller's events restart the integrator twice a period, which a one-step method does
//! cheaply, and projection keeps ‖Φ‖ at round-off for less than partitioning costs.

use crate::constraints::ConstraintHandling;
use crate::integrate::{Method, StepSettings};

/// How to run a simulation.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct SimulationSettings {
    /// Integrator. Default [`Method::Dopri5`].
    pub method: Method,
    /// Tolerances and step limits. Default [`StepSettings::default`] (rtol = atol = 1e-6, max step
    /// 0.1 s).
    pub step: StepSettings,
    /// Constraint handling. Default [`ConstraintHandling::Projection`].
    pub handling: ConstraintHandling,
    /// End time, s. Default 1 s.
    pub t_end: f64,
    /// Interval of the output samples, s. Default 0.02 s.
    pub output_interval: f64,
    /// Width of the bracket a state event is located to, s. Default 1e-10 s.
    pub event_tolerance: f64,
    /// Limits on the run's cost. Default none (and then left out of the serialized settings, which
    /// are those of a run without limits).
    #[serde(skip_serializing_if = "Budget::is_unlimited")]
    pub budget: Budget,
    /// Where an implicit method's Newton matrix comes from. Default
    /// [`NewtonMatrix::Generated`] (and then left out of the serialized settings).
    #[serde(skip_serializing_if = "NewtonMatrix::is_default")]
    pub newton_matrix: NewtonMatrix,
}

/// Where an implicit integrator's Newton matrix `∂f/∂y` comes from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum NewtonMatrix {
    /// The scene's generated derivatives when the model has them (and the constraints are
    /// projected or partitioned), else forward differences.
    #[default]
    Generated,
    /// Forward differences of the right-hand side (one evaluation per state).
    Differences,
}

impl NewtonMatrix {
    /// Whether this is the default.
    pub fn is_default(&self) -> bool {
        *self == NewtonMatrix::default()
    }

    /// `generated` or `differences`.
    pub fn name(self) -> &'static str {
        match self {
            NewtonMatrix::Generated => "generated",
            NewtonMatrix::Differences => "differences",
        }
    }
}

/// Limits on a run's cost, so that a method that cannot cope stops cleanly (a
/// [`crate::sim::SimulationError::Budget`] with the last good state) instead of running for hours.
/// The loop checks them before every step, so a run may pass a limit by one step.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Budget {
    /// Most right-hand-side evaluations (the integrator's count, over all restarts); `None`: no
    /// limit.
    pub max_evaluations: Option<usize>,
    /// Most wall time from the start of the run, s; `None`: no limit.
    pub max_wall_s: Option<f64>,
}

impl Budget {
    /// Whether neither limit is set.
    pub fn is_unlimited(&self) -> bool {
        *self == Budget::default()
    }
}

impl Default for SimulationSettings {
    fn default() -> Self {
        SimulationSettings {
            method: Method::Dopri5,
            step: StepSettings::default(),
            handling: ConstraintHandling::Projection,
            t_end: 1.0,
            output_interval: 0.02,
            event_tolerance: 1e-10,
            budget: Budget::default(),
            newton_matrix: NewtonMatrix::default(),
        }
    }
}
