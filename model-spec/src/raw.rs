//! The scene file format: what a `.toml` scene says, before names are resolved and joints expanded.
//!
//! Units are SI (m, kg, s, N); angles in degrees where the key says `_deg`. Vectors are arrays.
//! Body-fixed points and axes are in the body frame (centre of mass, principal axes); for the
//! implicit fixed body `ground` they are world points. Every key is checked: an unknown key is an
//! error with its line and column.
//!
//! ```toml
//! name = "pendulum"              # optional, default: the file stem
//! gravity = [0, 0, -9.81]        # optional, m/s², default this
//!
//! [[bodies]]
//! name = "bob"                   # `ground` is reserved for the fixed world
//! mass = 2.0                     # kg, > 0
//! inertia = [0.1, 0.1, 0.02]     # principal moments Jx Jy Jz, kg m² (or inertia_matrix = [[..],[..],[..]])
//! position = [0, 0, -1]          # centre of mass, world, m (default origin)
//! # orientation, at most one of (default identity):
//! #   euler = [e0, e1, e2, e3]                      unit within 1e-9
//! #   axis_angle = { axis = [0, 0, 1], angle_deg = 30 }
//! #   z_along = [0, 1, 1]                           minimal rotation turning world z onto it
//!
//! [[joints]]
//! name = "hinge"
//! type = "revolute"              # spherical universal cylindrical revolute translational fixed
//!                                # distance planar
//! body_i = "ground"
//! body_j = "bob"
//! point_i = [0, 0, 0]            # on body_i, m
//! point_j = [0, 0, 1]            # on body_j, m; must coincide with point_i at the initial pose
//! axis_i = [1, 0, 0]             # universal: the two cross axes; cylindrical, revolute,
//! # axis_j = [1, 0, 0]           # translational: the joint axis; planar: the plane's normal
//!                                # (axis_j defaults to axis_i carried into body_j at the initial
//!                                # pose); length only for distance
//!
//! [[springs]]                    # force k (l − l0) + c l̇, pulling the points together
//! name = "cable1"
//! body_i = "ground"
//! point_i = [3, 0, 0]            # world anchor on the ground
//! body_j = "bob"
//! point_j = [0, 0, 0]
//! stiffness = 100.0              # N/m
//! damping = 1.0                  # N s/m
//! rest_length = 2.5              # m
//! tension_only = true            # a cable (default false)
//!
//! [[actuators]]                  # a force u along the line of the points, positive pushes apart
//! name = "push"
//! body_i = "ground"
//! point_i = [0, 0, 0]
//! body_j = "bob"
//! point_j = [0, 0, 0]
//!
//! [[loads]]                      # constant; either force (world, N) at point (body, m) or torque
//! name = "weight2"
//! body = "bob"
//! force = [0, 0, -5]
//! point = [0, 0, 0]              # default the centre of mass
//!
//! [[runs]]
//! name = "swing"
//! t_end = 10.0                   # s
//! actuators = "free"             # "held" (default): static forces; "free": zero
//! initial_velocity = [{ body = "bob", linear = [0, 1, 0], angular = [1, 0, 0] }]  # world, m/s, rad/s
//! # wind = true                  # the [wind] section's force during the run (default false)
//! # wind_scale = 1.0             # factor on the whole wind force; seed = 7 overrides [wind]'s seed
//! # wind_fluctuation = false     # the wind's mean only (default true: mean and fluctuation)
//! # controller = true            # the [controller] drives the actuators (then no `actuators`)
//! # period = 0.02                # overrides of [controller]: period, reference, servo,
//! #                              # feedforward, measurement_noise, lag, kp, kv
//! # step = [0.5, 0, 0]           # controller runs: step of the platform's ideal position, m
//! # scene = "fast-cabin-locked"  # simulate on this scene variant (wind, controller from here)
//! # default = true               # run it when `stewart run SCENE` names no run
//! # bench = true                 # time it in `stewart bench SCENE --runs` when no run is named
//! ```
//!
//! A `[hexapod]` section expands a whole Gough–Stewart platform with UCS legs between two bodies
//! already listed (see [`RawHexapod`] and `scenes/fast-cabin.toml`):
//!
//! ```toml
//! [hexapod]
//! base = "base"                  # or "ground": the base points are then world points
//! platform = "platform"
//! base_radius = 4.9              # m, joint circle in the base frame at base_z (default 0)
//! base_angles_deg = [-15, 15, 105, 135, 225, 255]   # one leg per angle
//! platform_radius = 1.8          # m, at platform_z (default 0)
//! platform_angles_deg = [-45, 45, 75, 165, 195, 285]
//! stroke = [7.1, 8.6]            # m; the nominal leg lengths must lie inside
//! # legs = "locked"              # a distance joint L_i per leg at its nominal length
//! [hexapod.upper]                # bodies upper1..N, U joints at the base
//! mass = 500.0
//! inertia = [625.0, 625.0, 2.5]  # z along the leg
//! com_offset = 2.0               # m from the base joint
//! [hexapod.lower]                # bodies lower1..N, S joints at the platform
//! mass = 20.0
//! inertia = [5.0, 5.0, 0.5]
//! com_offset = 0.2               # m from the platform joint
//! ```
//!
//! It adds the bodies `upper1, lower1, upper2, …` after the listed bodies, the joints `U1..UN,
//! C1..CN, S1..SN` (type by type; locked legs also `L1..LN`) after the listed joints, and the
//! actuators `leg1..legN`.
//! `[wind]` and `[controller]` hold the wind and controller settings (see [`RawWind`] and
//! [`ControllerSpec`]); `docs/plant.md` describes those of `fast-cabin`.

use serde::Deserialize;
use toml::Spanned;

use crate::mechanism::JointKind;
use crate::settings::{ActuatorMode, ControllerSpec, Feedforward, IdealMode, Servo};

/// A name as written, with its location for error messages.
pub type Name = Spanned<String>;

/// The whole file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawScene {
    /// Scene name; default the file stem.
    pub name: Option<String>,
    /// Gravity, world, m/s²; default `[0, 0, -9.81]`.
    pub gravity: Option<[f64; 3]>,
    /// Moving bodies, in coordinate order (hexapod bodies follow).
    #[serde(default)]
    pub bodies: Vec<RawBody>,
    /// Joints, in row order (hexapod joints follow).
    #[serde(default)]
    pub joints: Vec<RawJoint>,
    /// Spring-dampers and cables.
    #[serde(default)]
    pub springs: Vec<RawPointPair>,
    /// Linear actuators (hexapod legs follow).
    #[serde(default)]
    pub actuators: Vec<RawPointPair>,
    /// Constant loads.
    #[serde(default)]
    pub loads: Vec<RawLoad>,
    /// A Gough–Stewart platform to expand.
    pub hexapod: Option<RawHexapod>,
    /// Named simulation runs.
    #[serde(default)]
    pub runs: Vec<RawRun>,
    /// Wind on a body (`docs/plant.md`, Wind).
    pub wind: Option<RawWind>,
    /// The platform controller (`docs/plant.md`, Controller).
    pub controller: Option<ControllerSpec>,
}

/// A `[[bodies]]` entry.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawBody {
    /// Unique name.
    pub name: Name,
    /// kg.
    pub mass: f64,
    /// Principal moments, kg m².
    pub inertia: Option<[f64; 3]>,
    /// Full symmetric inertia tensor, kg m².
    pub inertia_matrix: Option<[[f64; 3]; 3]>,
    /// Centre of mass, world, m; default the origin.
    #[serde(default)]
    pub position: [f64; 3],
    /// Unit Euler parameters.
    pub euler: Option<[f64; 4]>,
    /// Rotation about an axis.
    pub axis_angle: Option<RawAxisAngle>,
    /// Minimal rotation turning world z onto this vector.
    pub z_along: Option<[f64; 3]>,
}

/// `{ axis = [..], angle_deg = .. }`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawAxisAngle {
    /// Axis (normalized on read, not zero).
    pub axis: [f64; 3],
    /// Angle, degrees.
    pub angle_deg: f64,
}

/// A `[[joints]]` entry.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawJoint {
    /// Unique name.
    pub name: Name,
    /// Joint type.
    #[serde(rename = "type")]
    pub kind: JointKind,
    /// First body (`ground` allowed).
    pub body_i: Name,
    /// Second body.
    pub body_j: Name,
    /// Joint point on body i, m.
    pub point_i: [f64; 3],
    /// Joint point on body j, m.
    pub point_j: [f64; 3],
    /// Axis on body i (universal: cross axis 1; cylindrical, revolute, translational: joint axis;
    /// planar: the normal of the plane through `point_i` that holds `point_j`).
    pub axis_i: Option<Spanned<[f64; 3]>>,
    /// Axis on body j (universal: cross axis 2; else optional, default axis_i carried into body j).
    pub axis_j: Option<Spanned<[f64; 3]>>,
    /// Distance joint: rod length, m; default the initial distance.
    pub length: Option<Spanned<f64>>,
}

/// A `[[springs]]` or `[[actuators]]` entry: two body points, plus the spring's constants.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawPointPair {
    /// Unique name.
    pub name: Name,
    /// First body.
    pub body_i: Name,
    /// Point on body i (a world anchor on the ground), m.
    pub point_i: [f64; 3],
    /// Second body.
    pub body_j: Name,
    /// Point on body j, m.
    pub point_j: [f64; 3],
    /// Spring only: N/m.
    pub stiffness: Option<f64>,
    /// Spring only: N s/m.
    pub damping: Option<f64>,
    /// Spring only: m.
    pub rest_length: Option<f64>,
    /// Spring only: no compression (default false).
    pub tension_only: Option<bool>,
}

/// A `[[loads]]` entry.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawLoad {
    /// Unique name.
    pub name: Name,
    /// The loaded body.
    pub body: Name,
    /// Force, world, N.
    pub force: Option<[f64; 3]>,
    /// Point of the force, body frame, m; default the centre of mass.
    pub point: Option<[f64; 3]>,
    /// Torque, world, N m.
    pub torque: Option<[f64; 3]>,
}

/// The `[hexapod]` section: a Gough–Stewart platform with `N` UCS legs, `N` = the number of angles.
///
/// Expands into bodies `upper1, lower1, upper2, …` (after the listed bodies), joints `U1..UN`,
/// `C1..CN`, `S1..SN` (type by type, after the listed joints) and actuators `leg1..legN`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawHexapod {
    /// Body holding the U joints (`ground` allowed: the base points are then world points).
    pub base: Name,
    /// Body holding the S joints.
    pub platform: Name,
    /// Radius of the base joint circle, m.
    pub base_radius: f64,
    /// Angles of the base joints about the base z axis, degrees.
    pub base_angles_deg: Vec<f64>,
    /// Height of the base joint circle in the base frame, m (default 0).
    #[serde(default)]
    pub base_z: f64,
    /// Radius of the platform joint circle, m.
    pub platform_radius: f64,
    /// Angles of the platform joints, degrees (same count as the base's).
    pub platform_angles_deg: Vec<f64>,
    /// Height of the platform joint circle in the platform frame, m (default 0).
    #[serde(default)]
    pub platform_z: f64,
    /// Leg length limits `[min, max]`, m; the nominal lengths must lie inside.
    pub stroke: [f64; 2],
    /// The upper leg part (at the base); `com_offset` from the base joint along the leg.
    pub upper: RawLegPart,
    /// The lower leg part (at the platform); `com_offset` from the platform joint along the leg.
    pub lower: RawLegPart,
    /// `actuated` (default) or `locked`: each leg also gets a distance joint `L_i` that holds it
    /// at its nominal length (the uncontrolled baseline: the platform rides with the base).
    #[serde(default)]
    pub legs: LegMode,
}

/// What the hexapod's legs are.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LegMode {
    /// Sliding legs driven by their actuators.
    #[default]
    Actuated,
    /// Legs held at their nominal length by a distance joint per leg (the actuators stay, but
    /// their force goes into the joint).
    Locked,
}

/// One part of a hexapod leg.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawLegPart {
    /// kg.
    pub mass: f64,
    /// Principal moments `[Jx, Jy, Jz]`, z along the leg, kg m².
    pub inertia: [f64; 3],
    /// Distance of the centre of mass from the part's outer joint, m.
    pub com_offset: f64,
}

/// A `[[runs]]` entry.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawRun {
    /// Unique name.
    pub name: Name,
    /// End time, s (> 0).
    pub t_end: f64,
    /// Actuator forces without a controller (default `held`).
    pub actuators: Option<Spanned<ActuatorMode>>,
    /// Initial velocities (others at rest).
    #[serde(default)]
    pub initial_velocity: Vec<RawInitialVelocity>,
    /// Extra constant loads during this run.
    #[serde(default)]
    pub loads: Vec<RawLoad>,
    /// Switch the scene's `[wind]` on (default false).
    #[serde(default)]
    pub wind: bool,
    /// Factor on the whole wind force (default 1).
    pub wind_scale: Option<Spanned<f64>>,
    /// `false`: the wind's mean only, without its fluctuation (default true).
    pub wind_fluctuation: Option<Spanned<bool>>,
    /// Seed of the wind's phases, instead of the `[wind]` section's.
    pub seed: Option<Spanned<u64>>,
    /// Switch the scene's `[controller]` on (default false).
    #[serde(default)]
    pub controller: bool,
    /// Controller override: sampling period, s.
    pub period: Option<Spanned<f64>>,
    /// Controller override: the ideal leg lengths between updates (`extrapolate` or `hold`).
    pub reference: Option<Spanned<IdealMode>>,
    /// Controller override: servo.
    pub servo: Option<Spanned<Servo>>,
    /// Controller override: feedforward.
    pub feedforward: Option<Spanned<Feedforward>>,
    /// Controller override: measurement noise, m.
    pub measurement_noise: Option<Spanned<f64>>,
    /// Controller override: lag of the applied update, s.
    pub lag: Option<Spanned<f64>>,
    /// Controller override: position gain, N/m.
    pub kp: Option<Spanned<f64>>,
    /// Controller override: velocity gain, N s/m.
    pub kv: Option<Spanned<f64>>,
    /// Step of the platform's ideal position, world, m (controller runs).
    pub step: Option<Spanned<[f64; 3]>>,
    /// The scene variant the run is simulated on.
    pub scene: Option<String>,
    /// Run it when `stewart run SCENE` names no run (default false).
    #[serde(default)]
    pub default: bool,
    /// Time it in `stewart bench SCENE --runs` when no run is named (default false).
    #[serde(default)]
    pub bench: bool,
}

/// `{ body = .., linear = [..], angular = [..] }`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawInitialVelocity {
    /// The body.
    pub body: Name,
    /// Velocity of the centre of mass, world, m/s (default 0).
    #[serde(default)]
    pub linear: [f64; 3],
    /// Angular velocity, world, rad/s (default 0).
    #[serde(default)]
    pub angular: [f64; 3],
}

/// The `[wind]` section.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawWind {
    /// Body whose centre of mass the force acts at.
    pub body: Name,
    /// Random seed of the phases.
    pub seed: u64,
    /// Mean force per world component, N.
    pub mean: [f64; 3],
    /// Standard deviation of the fluctuation per component, N.
    pub std: [f64; 3],
    /// Mean wind speed at 10 m, m/s (Davenport spectrum).
    pub u10: f64,
    /// Number of harmonics.
    pub frequencies: usize,
    /// Lowest and highest harmonic, Hz.
    pub frequency_range: [f64; 2],
}
