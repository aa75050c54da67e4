//! Run-time settings of a scene beyond the mechanism: runs, wind and controller (the plant's are
//! described in `docs/plant.md`). Typed data only; the runtime gives them their behaviour.
//!
//! Uses only the mechanism's [`Load`] (a run may add loads) and [`LoadRecord`] (a run's wind may
//! be replayed from one); [`Scene`](crate::Scene) joins the two.

use std::sync::Arc;

use nalgebra::Vector3;
use serde::Deserialize;

use crate::mechanism::Load;
use crate::record::LoadRecord;

/// Run-time settings of a scene, beyond the mechanism. Sections are typed; later work adds fields
/// here (never to the mechanism types), so code that builds a [`Scene`](crate::Scene) by hand can
/// use `Settings::default()`.
#[derive(Clone, Debug, Default, PartialEq)]
#[non_exhaustive]
pub struct Settings {
    /// Named simulation runs (`[[runs]]`), in file order.
    pub runs: Vec<Run>,
    /// Wind on a body (`[wind]`), if any.
    pub wind: Option<WindSpec>,
    /// The platform controller (`[controller]`), if any.
    pub controller: Option<ControllerSpec>,
}

/// A named simulation run (`[[runs]]`).
#[derive(Clone, Debug, PartialEq)]
pub struct Run {
    /// Unique name, e.g. `held`.
    pub name: String,
    /// End time, s (> 0); runs start at 0.
    pub t_end: f64,
    /// What the actuators do.
    pub actuators: ActuatorMode,
    /// Initial velocities of some bodies; the others start at rest.
    pub initial_velocity: Vec<InitialVelocity>,
    /// Extra constant loads during this run, beside the scene's.
    pub loads: Vec<Load>,
    /// The wind during the run (`wind = true`): the scene's `[wind]` with the run's `seed` if it
    /// gives one, and with no fluctuation (`std` zero) for `wind_fluctuation = false`; `None`: no
    /// wind.
    pub wind: Option<WindSpec>,
    /// Factor on the whole wind force (`wind_scale`, ≥ 0; default 1).
    pub wind_scale: f64,
    /// The record the wind's force (and torque) is replayed from instead of being synthesised
    /// (`wind_record`, a CSV file relative to the scene file, see [`crate::record`]): world frame,
    /// at the centre of mass of the wind's body, times `wind_scale`; `wind` keeps its seed (which
    /// also seeds the measurement noise), its other numbers are not used. Only with `wind`; clones
    /// of the run share the record. `None`: the synthesised wind.
    pub wind_record: Option<Arc<LoadRecord>>,
    /// The controller during the run (`controller = true`): the scene's `[controller]` with the
    /// run's overrides (`period`, `reference`, `servo`, `feedforward`, `measurement_noise`, `lag`,
    /// `kp`, `kv`); it
    /// then sets the actuator forces and `actuators` is not used. `None`: no controller.
    pub controller: Option<ControllerSpec>,
    /// Step of the platform's ideal position from its initial one at t = 0 (`step`), world, m
    /// (default zero; fast-cabin's `step-x` is `[0.5, 0, 0]`). Only with a controller.
    pub step: Vector3<f64>,
    /// The scene the run is simulated on (`scene`, a name in the scenes directory, e.g.
    /// `fast-cabin-locked`: the same plant with the legs locked); `None`: this scene. The run's
    /// wind and controller still come from this scene's sections.
    pub scene: Option<String>,
    /// Whether `stewart run SCENE` runs it when no run is named (`default = true`; default false).
    pub default: bool,
    /// Whether `stewart bench SCENE --runs` times it when no run is named (`bench = true`; default
    /// false).
    pub bench: bool,
}

/// Actuator forces of a run without a controller.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ActuatorMode {
    /// Constant: the static forces that hold the initial pose.
    Held,
    /// Zero.
    Free,
}

/// The initial velocity of one body.
#[derive(Clone, Debug, PartialEq)]
pub struct InitialVelocity {
    /// Index into [`crate::Scene::bodies`].
    pub body: usize,
    /// Velocity of the centre of mass, world frame, m/s.
    pub linear: Vector3<f64>,
    /// Angular velocity, world frame, rad/s.
    pub angular: Vector3<f64>,
}

/// Wind force on a body's centre of mass (`docs/plant.md`, Wind): per world component a mean plus a
/// Davenport-spectrum fluctuation synthesised by harmonic superposition with random phases.
#[derive(Clone, Debug, PartialEq)]
pub struct WindSpec {
    /// Index into [`crate::Scene::bodies`] of the body it acts on.
    pub body: usize,
    /// Seed of the random phases (a run is repeatable).
    pub seed: u64,
    /// Mean force per world component, N.
    pub mean: Vector3<f64>,
    /// Standard deviation of the fluctuation per component, N.
    pub std: Vector3<f64>,
    /// Mean wind speed at 10 m height, m/s (`x = 1200 f / U10`).
    pub u10: f64,
    /// Number of harmonics.
    pub frequencies: usize,
    /// Lowest and highest harmonic frequency, Hz.
    pub frequency_range: [f64; 2],
}

/// The sampled platform controller (`[controller]`; `docs/plant.md`, Controller).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerSpec {
    /// Sampling period `T`, s.
    pub period: f64,
    /// Lag from a sample to the moment its result takes effect, s.
    pub lag: f64,
    /// Proportional gain `Kp`, N/m.
    pub kp: f64,
    /// Velocity gain `Kv`, N s/m.
    pub kv: f64,
    /// Standard deviation of the base-pose measurement noise, m (default 0: exact).
    #[serde(default)]
    pub measurement_noise: f64,
    /// The ideal leg lengths between updates (TOML key `reference`; default `extrapolate`).
    #[serde(default, rename = "reference")]
    pub ideal: IdealMode,
    /// Where the PD law is evaluated (default `continuous`).
    #[serde(default)]
    pub servo: Servo,
    /// Feedforward force (default `static`).
    #[serde(default)]
    pub feedforward: Feedforward,
}

/// The controller's ideal leg lengths `l̄`, `l̄̇` between updates (the TOML calls it `reference`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum IdealMode {
    /// Follow the prediction polynomial of Eq. (16) between updates.
    #[default]
    Extrapolate,
    /// Hold `l̄`, `l̄̇` constant until the next update.
    Hold,
}

impl IdealMode {
    /// The name in a scene file.
    pub fn name(self) -> &'static str {
        match self {
            IdealMode::Extrapolate => "extrapolate",
            IdealMode::Hold => "hold",
        }
    }
}

/// Where the PD part of the law is evaluated.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Servo {
    /// With the actual leg length and rate at every instant.
    #[default]
    Continuous,
    /// Only at the updates, then held (Eq. (23) read literally).
    Sampled,
}

impl Servo {
    /// The name in a scene file.
    pub fn name(self) -> &'static str {
        match self {
            Servo::Continuous => "continuous",
            Servo::Sampled => "sampled",
        }
    }
}

/// The controller's feedforward force.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Feedforward {
    /// The constant static forces at the ideal pose with the base at rest (the paper's law).
    #[default]
    Static,
    /// The static forces recomputed for the current reference.
    Model,
}

impl Feedforward {
    /// The name in a scene file.
    pub fn name(self) -> &'static str {
        match self {
            Feedforward::Static => "static",
            Feedforward::Model => "model",
        }
    }
}
