//! Operating points and linear analysis: what the mechanism does near an equilibrium, in closed
//! form.
//!
//! - [`trim`]: operating points that are equilibria. The pose trim (the whole mechanism at rest
//!   under gravity and a run's constant loads, the wind's mean force included, with the
//!   actuators holding the platform at its ideal pose), the closed-loop trim (the same with the
//!   controller's law giving the actuator forces) and the pretension trim (the cable rest lengths
//!   that make a given pose an equilibrium, changing the scene's tensions as little as possible).
//! - [`coordinates`]: the independent coordinates `z` the linear model is written in (the base's
//!   and platform's pose increments and the lower legs' spins for a hexapod scene), and the chart
//!   `z ↦ q` that keeps every constraint.
//! - [`linearize`]: `ẋ = A x + B u + E w`, `y = C x + D u` at an operating point, by central
//!   differences of the full nonlinear evaluation (the constraint forces' geometric stiffness
//!   included).
//! - [`modes`]: the eigenvalues of `A` as frequencies and damping ratios, with readable shapes.
//! - [`sampled`]: the controller's period map (the closed loop is linear periodic around the
//!   closed-loop trim): from `A`, `B` and the controller's equations with matrix exponentials, and
//!   by perturbing the nonlinear simulation over one period; the spectral radius against the
//!   period and the critical period by bisection.
//! - [`response`]: the transmissibility from the wind force to the base's and the platform's
//!   displacement, open loop, closed loop in the PD law's continuous-time limit, and the sampled
//!   loop at its sampling instants.
//! - [`fit`]: damped sinusoids and growth rates fitted to sampled signals, to hold the linear
//!   model against simulations.
//! - [`eigen`]: the eigen-decomposition of a general real matrix (nalgebra's Schur form for the
//!   eigenvalues, inverse iteration for the eigenvectors).

pub mod coordinates;
pub mod eigen;
pub mod fit;
pub mod linearize;
pub mod modes;
pub mod response;
pub mod sampled;
pub mod trim;

use crate::control::controller::ControllerError;
use crate::model;

/// Why a linear analysis could not be made.
#[derive(Debug, thiserror::Error)]
pub enum LinearError {
    /// The model could not evaluate (a singular configuration, a size).
    #[error(transparent)]
    Model(#[from] model::ModelError),
    /// The controller's settings are out of range, or its feedforward failed.
    #[error(transparent)]
    Controller(#[from] ControllerError),
    /// A Newton iteration (a trim, the chart of the independent coordinates) did not converge.
    #[error("{what}: no convergence after {iterations} iterations (residual {residual:e})")]
    NoConvergence {
        /// Which iteration.
        what: &'static str,
        /// Iterations made.
        iterations: usize,
        /// Its last residual.
        residual: f64,
    },
    /// A matrix that must be regular is singular (the independent coordinates do not describe the
    /// mechanism here, an eigenvalue problem broke down).
    #[error("{0}")]
    Singular(String),
    /// The analysis does not apply to this scene or run (no hexapod, no controller, …).
    #[error("{0}")]
    NotApplicable(String),
    /// A simulation the analysis relies on failed.
    #[error("simulation: {0}")]
    Simulation(String),
}

/// The operating point a run is analysed about: for a hexapod scene whose run drives its actuators
/// (a controller, or held forces) and whose platform moves on its own (its pose is among the
/// independent coordinates: not with locked legs), the pose trim (the platform at its ideal pose,
/// the actuator forces that hold it); otherwise the equilibrium with the run's own actuator forces.
/// With wind, the wind's mean force is among the loads.
pub fn operating_point(
    model: &dyn model::Model,
    scene: &model_spec::Scene,
    run: &model_spec::settings::Run,
) -> Result<trim::OperatingPoint, LinearError> {
    let drives =
        run.controller.is_some() || run.actuators == model_spec::settings::ActuatorMode::Held;
    let platform_moves = match &scene.hexapod {
        Some(hexapod) => {
            coordinates::Coordinates::choose(model, &scene.initial_coordinates(), 0.0)?
                .kinds()
                .iter()
                .any(|&(body, _)| body == hexapod.platform)
        }
        None => false,
    };
    if drives && platform_moves && model.layout().actuators() > 0 {
        trim::pose_trim(model, scene, run)
    } else {
        let u = trim::run_forces(model, scene, run)?;
        trim::free_trim(model, scene, run, &u)
    }
}

/// The body a run's wind force `w` acts on: the wind's, else the hexapod's base, else the first.
pub fn wind_body(scene: &model_spec::Scene, run: &model_spec::settings::Run) -> usize {
    match (&run.wind, &scene.hexapod) {
        (Some(wind), _) => wind.body,
        (None, Some(h)) => match h.base {
            model_spec::BodyRef::Body(k) => k,
            model_spec::BodyRef::Ground => 0,
        },
        _ => 0,
    }
}
