//! Setting a run up: the [`State`] it starts from and [`prepare_run`], a scene's named run with
//! constant inputs.

use model_spec::settings::{ActuatorMode, Run};
use model_spec::Scene;

use crate::model::{Model, ModelError};
use crate::state::body_parameters;
use crate::statics::static_actuator_forces;

use super::inputs::ConstantInputs;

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

/// A scene's named run, ready for [`super::simulate`].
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
/// [`static_actuator_forces`] at the initial pose.
pub fn prepare_run<M: Model + ?Sized>(
    model: &M,
    scene: &Scene,
    run: &Run,
) -> Result<PreparedRun, ModelError> {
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
        ActuatorMode::Held => static_actuator_forces(model, &q, 0.0)?.forces,
        ActuatorMode::Free => vec![0.0; model.layout().actuators()],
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
