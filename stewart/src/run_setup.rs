//! Everything besides the simulation settings that made a run, as `summary.json` records it under
//! `setup`: the scene file and the fingerprint of the scene simulated on, the run's end time,
//! actuators, initial velocities, extra loads and step, the controller (period, reference, servo,
//! gains, lag, feedforward, measurement noise), the wind (body, seed, mean, σ, U10, harmonics,
//! scale, whether it fluctuates) and the state file the run continued from. Two runs that differ
//! in any of these differ in `setup`.

use std::path::Path;

use model_spec::settings::{ActuatorMode, Run};
use model_spec::{Load, Scene};
use serde::Serialize;

/// The controller of a run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ControllerSetup {
    /// Sampling period `T`, s.
    pub period: f64,
    /// Lag from a sample to its effect, s.
    pub lag: f64,
    /// Proportional gain, N/m.
    pub kp: f64,
    /// Velocity gain, N s/m.
    pub kv: f64,
    /// Standard deviation of the base-pose measurement noise, m.
    pub measurement_noise: f64,
    /// `extrapolate` or `hold`.
    pub reference: &'static str,
    /// `continuous` or `sampled`.
    pub servo: &'static str,
    /// `static` or `model`.
    pub feedforward: &'static str,
}

/// The wind of a run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct WindSetup {
    /// The body it acts on.
    pub body: String,
    /// Seed of the random phases.
    pub seed: u64,
    /// Mean force per world component, N.
    pub mean: [f64; 3],
    /// Standard deviation of the fluctuation per component, N (zero: no fluctuation).
    pub std: [f64; 3],
    /// Mean wind speed at 10 m, m/s.
    pub u10: f64,
    /// Number of harmonics.
    pub frequencies: usize,
    /// Lowest and highest harmonic frequency, Hz.
    pub frequency_range: [f64; 2],
    /// Factor on the whole force (`wind_scale`).
    pub scale: f64,
    /// Whether the force fluctuates (`wind_fluctuation`; false: the mean only).
    pub fluctuation: bool,
}

/// An initial velocity of the run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct VelocitySetup {
    /// The body.
    pub body: String,
    /// Of the centre of mass, world, m/s.
    pub linear: [f64; 3],
    /// Angular, world, rad/s.
    pub angular: [f64; 3],
}

/// An extra load of the run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LoadSetup {
    /// Its name.
    pub name: String,
    /// The body.
    pub body: String,
    /// Force, world, N (zero for a torque).
    pub force: [f64; 3],
    /// Point of application, body frame, m (zero for a torque).
    pub point: [f64; 3],
    /// Torque, world, N m (zero for a force).
    pub torque: [f64; 3],
}

/// What made a run besides its simulation settings (see the module documentation).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RunSetup {
    /// The scene file the run was read from.
    pub scene_file: String,
    /// The scene simulated on (the run's `scene`, else the scene of the file).
    pub simulated_scene: String,
    /// [`model_spec::fingerprint()`] of the scene simulated on, hex: what the kernel generator reads.
    pub scene_fingerprint: String,
    /// The run's end time, s (the simulation's may differ: `--t-end`).
    pub run_t_end: f64,
    /// `held` or `free` (not used when there is a controller).
    pub actuators: &'static str,
    /// Initial velocities (the other bodies start at rest).
    pub initial_velocity: Vec<VelocitySetup>,
    /// The run's extra loads.
    pub loads: Vec<LoadSetup>,
    /// The platform's step, world, m.
    pub step: [f64; 3],
    /// The controller, if any.
    pub controller: Option<ControllerSetup>,
    /// The wind, if any.
    pub wind: Option<WindSetup>,
    /// The state file the run continued from (`--initial-state`), if any.
    pub initial_state: Option<String>,
}

impl RunSetup {
    /// The setup of `run` (read from `scene_file`, a run of `scene_of_runs`) simulated on `scene`,
    /// continued from `initial_state` when given.
    pub fn of(
        scene_file: &Path,
        scene_of_runs: &Scene,
        run: &Run,
        scene: &Scene,
        initial_state: Option<&Path>,
    ) -> Self {
        let body = |k: usize| {
            scene_of_runs
                .bodies
                .get(k)
                .map_or_else(|| format!("#{k}"), |b| b.name.clone())
        };
        let array = |v: &nalgebra::Vector3<f64>| [v.x, v.y, v.z];
        RunSetup {
            scene_file: scene_file.display().to_string(),
            simulated_scene: scene.name.clone(),
            scene_fingerprint: format!("{:016x}", model_spec::fingerprint(scene)),
            run_t_end: run.t_end,
            actuators: match run.actuators {
                ActuatorMode::Held => "held",
                ActuatorMode::Free => "free",
            },
            initial_velocity: run
                .initial_velocity
                .iter()
                .map(|v| VelocitySetup {
                    body: body(v.body),
                    linear: array(&v.linear),
                    angular: array(&v.angular),
                })
                .collect(),
            loads: run
                .loads
                .iter()
                .map(|load| match load {
                    Load::Force {
                        name,
                        body: b,
                        point,
                        force,
                    } => LoadSetup {
                        name: name.clone(),
                        body: body(*b),
                        force: array(force),
                        point: array(point),
                        torque: [0.0; 3],
                    },
                    Load::Torque {
                        name,
                        body: b,
                        torque,
                    } => LoadSetup {
                        name: name.clone(),
                        body: body(*b),
                        force: [0.0; 3],
                        point: [0.0; 3],
                        torque: array(torque),
                    },
                })
                .collect(),
            step: array(&run.step),
            controller: run.controller.as_ref().map(|c| ControllerSetup {
                period: c.period,
                lag: c.lag,
                kp: c.kp,
                kv: c.kv,
                measurement_noise: c.measurement_noise,
                reference: c.ideal.name(),
                servo: c.servo.name(),
                feedforward: c.feedforward.name(),
            }),
            wind: run.wind.as_ref().map(|w| WindSetup {
                body: body(w.body),
                seed: w.seed,
                mean: array(&w.mean),
                std: array(&w.std),
                u10: w.u10,
                frequencies: w.frequencies,
                frequency_range: w.frequency_range,
                scale: run.wind_scale,
                fluctuation: w.std.iter().any(|&s| s != 0.0),
            }),
            initial_state: initial_state.map(|p| p.display().to_string()),
        }
    }
}
