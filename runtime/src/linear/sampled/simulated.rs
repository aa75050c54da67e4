//! Route (b) of the period map: the nonlinear simulation over one period, perturbed one state
//! at a time (plant and controller memory), beside route (a)'s matrix exponentials in the parent.

use model_spec::settings::{ControllerSpec, IdealMode, Run, Servo};
use model_spec::Scene;
use nalgebra::{DMatrix, DVector, Vector3, Vector4};

use super::super::linearize::LinearModel;
use super::super::trim::steady_run;
use super::super::LinearError;
use crate::control::controller::estimate::{BasePrediction, History, Quadratic};
use crate::control::controller::Memory;
use crate::integrate::StepSettings;
use crate::model::Model;
use crate::sim::{
    prepare_experiment, simulate, Events, ExperimentInputs, NoOutput, SimulationSettings, State,
};
use crate::state::Pose;

use super::{LoopParts, Slots};

/// Relative step of the simulated period map's central differences: the step of a state is this
/// times its scale (m or rad for positions, per `T` for rates, per `T²` for accelerations, times
/// `Kp` for forces). Large enough that the integrator's error (tolerances 1e-12) stays ~1e-7 of
/// the response, small enough that the third-order terms central differences leave are ~1e-10.
const STEP_MAP: f64 = 1e-5;

/// Integrator tolerance (relative and absolute) of the simulated period map's runs.
const MAP_TOLERANCE: f64 = 1e-12;

/// The closed-loop trim as the nonlinear simulation sees it: the state increments of the period
/// map are taken from it.
pub(super) struct Trim {
    q: Vec<f64>,
    base: Pose,
    /// `G(p)` of the base's Euler parameters: `δp = ½ Gᵀ δθ`, `δθ = 2 G δp`.
    g: nalgebra::Matrix3x4<f64>,
    /// The actuator forces, N, in leg order.
    forces: Vec<f64>,
}

impl Trim {
    /// The position and the Euler parameters of a pose increment `r` (6: position, rotation about
    /// the base's own axes), added to `(position, orientation)`.
    fn pose_of(
        &self,
        r: &[f64],
        position: Vector3<f64>,
        orientation: Vector4<f64>,
    ) -> (Vector3<f64>, Vector4<f64>) {
        let turn = 0.5 * self.g.transpose() * Vector3::new(r[3], r[4], r[5]);
        (
            position + Vector3::new(r[0], r[1], r[2]),
            orientation + turn,
        )
    }

    /// The 6-vector of `(position, Euler parameters)` increments.
    fn increment_of(&self, position: Vector3<f64>, orientation: Vector4<f64>) -> [f64; 6] {
        let turn = 2.0 * self.g * orientation;
        [
            position[0],
            position[1],
            position[2],
            turn[0],
            turn[1],
            turn[2],
        ]
    }
}

impl LoopParts {
    /// The period map by simulation (route (b); route (a) is [`LoopParts::period_map`], which this
    /// checks): the run `run` of `scene` with its wind's mean as a constant load and the controller
    /// `spec`, from the state `v` of the period map about the closed-loop trim of `linear` just before
    /// a sample — the plant's increments through the chart of the independent coordinates, the
    /// controller's memory set through [`crate::control::controller::Controller::set_memory`] —
    /// simulated over one period with the full nonlinear model, read back the same way just before
    /// the next sample; a column per state by central differences (`STEP_MAP`). The slots that
    /// are empty before a sample (the pending polynomial, the measured legs) have zero columns, as
    /// in route (a), and so has the acceleration of a held polynomial (always zero there).
    pub fn simulated_period_map(
        &self,
        model: &dyn Model,
        scene: &Scene,
        run: &Run,
        linear: &LinearModel,
        spec: &ControllerSpec,
    ) -> Result<DMatrix<f64>, LinearError> {
        let (experiment, trim, layout) = self.nonlinear(model, scene, run, linear, spec)?;
        let settings = SimulationSettings {
            t_end: spec.period,
            output_interval: spec.period,
            step: StepSettings {
                rtol: MAP_TOLERANCE,
                atol: MAP_TOLERANCE,
                ..StepSettings::default()
            },
            ..SimulationSettings::default()
        };
        let period = |v: &DVector<f64>| -> Result<DVector<f64>, LinearError> {
            let mut inputs = experiment.clone();
            let start = self.start_of(model, linear, &layout, &trim, spec, v, &mut inputs)?;
            let mut end = simulate(model, scene, &mut inputs, &start, &settings, &mut NoOutput)
                .map_err(|e| LinearError::Simulation(e.to_string()))?
                .state;
            if inputs.controller().is_some_and(|c| c.memory().is_none()) {
                // a lag equal to the period: its event is due at the end, before the next sample
                let State { t, q, qd } = &mut end;
                inputs
                    .apply_time_event(*t, q, qd)
                    .map_err(|e| LinearError::Simulation(e.to_string()))?;
            }
            let memory = inputs
                .controller()
                .and_then(|c| c.memory())
                .ok_or_else(|| {
                    LinearError::NotApplicable("the controller has no memory after a period".into())
                })?;
            Ok(self.state_of(linear, &layout, &trim, spec, &end, &memory))
        };
        let mut map = DMatrix::zeros(layout.total, layout.total);
        for j in 0..layout.pending {
            let Some(scale) = layout.scale(j, spec) else {
                continue;
            };
            let step = STEP_MAP * scale;
            let mut v = DVector::zeros(layout.total);
            v[j] = step;
            let plus = period(&v)?;
            v[j] = -step;
            let minus = period(&v)?;
            map.set_column(j, &((plus - minus) / (2.0 * step)));
        }
        Ok(map)
    }

    /// The nonlinear closed loop about the closed-loop trim of `linear`: the inputs of `run` with
    /// its wind's mean as a constant load and the controller `spec`, the trim, the slots.
    pub(super) fn nonlinear<'m>(
        &self,
        model: &'m dyn Model,
        scene: &Scene,
        run: &Run,
        linear: &LinearModel,
        spec: &ControllerSpec,
    ) -> Result<(ExperimentInputs<'m>, Trim, Slots), LinearError> {
        let hexapod = scene.hexapod.as_ref().ok_or_else(|| {
            LinearError::NotApplicable(format!("scene {} has no hexapod", scene.name))
        })?;
        let mut steady = steady_run(run);
        steady.controller = Some(spec.clone());
        let experiment = prepare_experiment(model, scene, &steady)
            .map_err(|e| LinearError::NotApplicable(e.to_string()))?;
        let q = linear.point.q.clone();
        let base = Pose::of_body(&q, hexapod.base);
        let trim = Trim {
            g: model_spec::kinematics::g_matrix(&base.orientation),
            base,
            forces: hexapod
                .actuators
                .iter()
                .map(|&a| linear.point.u[a])
                .collect(),
            q,
        };
        let layout = Slots::new(self.a.nrows(), self.lengths.nrows());
        Ok((experiment.inputs, trim, layout))
    }

    /// The start of one simulated period from the period map's state `v`: the plant's state
    /// (returned) and the controller's memory (set in `inputs`), the last sample at `−T`.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn start_of(
        &self,
        model: &dyn Model,
        linear: &LinearModel,
        s: &Slots,
        trim: &Trim,
        spec: &ControllerSpec,
        v: &DVector<f64>,
        inputs: &mut ExperimentInputs<'_>,
    ) -> Result<State, LinearError> {
        let dof = linear.coordinates.dof();
        let (mut z, mut zd) = (vec![0.0; dof], vec![0.0; dof]);
        for (i, &k) in self.states.iter().enumerate() {
            if k < dof {
                z[k] = v[i];
            } else {
                zd[k - dof] = v[i];
            }
        }
        let n = trim.q.len();
        let (mut q, mut qd) = (vec![0.0; n], vec![0.0; n]);
        linear.coordinates.position(model, &z, &mut q)?;
        linear.coordinates.velocity(model, &q, &zd, &mut qd)?;
        let t = spec.period;
        let r = |slot: usize| v.rows(slot, 6).iter().copied().collect::<Vec<f64>>();
        let (p0, o0) = (trim.base.position, trim.base.orientation);
        let zero = (Vector3::zeros(), Vector4::zeros());
        let (last, before_last, last_rate) = (
            trim.pose_of(&r(s.r1), p0, o0),
            trim.pose_of(&r(s.r2), p0, o0),
            trim.pose_of(&r(s.v1), zero.0, zero.1),
        );
        // the polynomial in effect is given by its value, rate and acceleration at τ = T
        let (s0, s1, s2) = (r(s.signal), r(s.signal + 6), r(s.signal + 12));
        let acceleration: Vec<f64> = match spec.ideal {
            IdealMode::Extrapolate => s2,
            IdealMode::Hold => vec![0.0; 6],
        };
        let rate: Vec<f64> = (0..6).map(|k| s1[k] - acceleration[k] * t).collect();
        let value: Vec<f64> = (0..6)
            .map(|k| s0[k] - rate[k] * t - 0.5 * acceleration[k] * t * t)
            .collect();
        let (value, rate, acceleration) = (
            trim.pose_of(&value, p0, o0),
            trim.pose_of(&rate, zero.0, zero.1),
            trim.pose_of(&acceleration, zero.0, zero.1),
        );
        let legs = self.lengths.nrows();
        let memory = Memory {
            position: History {
                last: last.0,
                before_last: before_last.0,
                last_rate: last_rate.0,
            },
            orientation: History {
                last: last.1,
                before_last: before_last.1,
                last_rate: last_rate.1,
            },
            prediction: BasePrediction {
                sample_time: -t,
                position: Quadratic {
                    value: value.0,
                    rate: rate.0,
                    acceleration: acceleration.0,
                },
                orientation: Quadratic {
                    value: value.1,
                    rate: rate.1,
                    acceleration: acceleration.1,
                },
            },
            held_force: (0..legs).map(|i| trim.forces[i] + v[s.held + i]).collect(),
        };
        inputs
            .controller_mut()
            .ok_or_else(|| LinearError::NotApplicable("the run has no controller".into()))?
            .set_memory(&memory)?;
        Ok(State { t: 0.0, q, qd })
    }

    /// The period map's state of the plant's `state` and the controller's `memory` just before a
    /// sample at `T`.
    pub(super) fn state_of(
        &self,
        linear: &LinearModel,
        s: &Slots,
        trim: &Trim,
        spec: &ControllerSpec,
        state: &State,
        memory: &Memory,
    ) -> DVector<f64> {
        let dof = linear.coordinates.dof();
        let z = linear.coordinates.of_position(&state.q);
        let zd = linear.coordinates.of_velocity(&state.qd);
        let mut v = DVector::zeros(s.total);
        for (i, &k) in self.states.iter().enumerate() {
            v[i] = if k < dof { z[k] } else { zd[k - dof] };
        }
        let (p0, o0) = (trim.base.position, trim.base.orientation);
        let mut put = |slot: usize, r: [f64; 6]| v.rows_mut(slot, 6).copy_from_slice(&r);
        let (position, orientation) = (&memory.position, &memory.orientation);
        put(
            s.r1,
            trim.increment_of(position.last - p0, orientation.last - o0),
        );
        put(
            s.r2,
            trim.increment_of(position.before_last - p0, orientation.before_last - o0),
        );
        put(
            s.v1,
            trim.increment_of(position.last_rate, orientation.last_rate),
        );
        let t = spec.period;
        let prediction = &memory.prediction;
        let (pv, pr, pa) = (
            trim.increment_of(
                prediction.position.value - p0,
                prediction.orientation.value - o0,
            ),
            trim.increment_of(prediction.position.rate, prediction.orientation.rate),
            trim.increment_of(
                prediction.position.acceleration,
                prediction.orientation.acceleration,
            ),
        );
        put(
            s.signal,
            std::array::from_fn(|k| pv[k] + pr[k] * t + 0.5 * pa[k] * t * t),
        );
        put(s.signal + 6, std::array::from_fn(|k| pr[k] + pa[k] * t));
        if spec.ideal == IdealMode::Extrapolate {
            put(s.signal + 12, pa);
        }
        if spec.servo == Servo::Sampled {
            for (i, (&held, &trimmed)) in memory.held_force.iter().zip(&trim.forces).enumerate() {
                v[s.held + i] = held - trimmed;
            }
        }
        v
    }
}
