//! The resolved mechanism: what a scene file means once parsed, expanded (the `hexapod` section) and
//! validated. Every vector is in SI units; body-fixed vectors are in the body's centroidal principal
//! frame, ground-fixed ones in the world frame.

use nalgebra::{Matrix3, Vector3, Vector4};

/// Either the fixed ground (no coordinates) or a moving body, by index into [`Scene::bodies`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BodyRef {
    /// The fixed world frame.
    Ground,
    /// A moving body: index into [`Scene::bodies`]; its coordinates start at `7 * index`.
    Body(usize),
}

/// A rigid body with 7 coordinates `x y z e0 e1 e2 e3`.
#[derive(Clone, Debug, PartialEq)]
pub struct Body {
    /// Unique name, as in the spec (or `upper1`, `lower1`, … for a hexapod's legs).
    pub name: String,
    /// Mass, kg (> 0).
    pub mass: f64,
    /// Inertia tensor `J′` about the centre of mass in the body frame, kg m² (symmetric, positive definite).
    pub inertia: Matrix3<f64>,
    /// Initial position of the centre of mass in the world frame, m.
    pub position: Vector3<f64>,
    /// Initial orientation: unit Euler parameters `(e0, e1, e2, e3)`.
    pub orientation: Vector4<f64>,
}

/// The joint types of the spec (`type = "spherical"`, …); each is a fixed list of [`Primitive`]s.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum JointKind {
    /// Spherical: 3 equations.
    Spherical,
    /// Universal (spherical + dot-1 of the two cross axes): 4 equations.
    Universal,
    /// Cylindrical (two dot-1, two dot-2): 4 equations.
    Cylindrical,
    /// Revolute (spherical + two dot-1): 5 equations.
    Revolute,
    /// Translational (cylindrical + a dot-1 that stops the rotation about the axis): 5 equations.
    Translational,
    /// Fixed (spherical + three dot-1): 6 equations.
    Fixed,
    /// Distance (a massless rod of fixed length between two points): 1 equation.
    Distance,
}

/// Haug's four primitive constraints between body `i` and body `j` of a [`Joint`].
/// `d_ij = r_j + A_j s_j − r_i − A_i s_i` is the vector from the point `s_i` of body `i` to the
/// point `s_j` of body `j`; vectors are in their own body's frame (world frame for the ground).
#[derive(Clone, Debug, PartialEq)]
pub enum Primitive {
    /// `(A_i a_i)ᵀ (A_j a_j) = 0`: one equation.
    Dot1 {
        /// Vector fixed in body `i`.
        a_i: Vector3<f64>,
        /// Vector fixed in body `j`.
        a_j: Vector3<f64>,
    },
    /// `(A_i a_i)ᵀ d_ij = 0`: one equation.
    Dot2 {
        /// Vector fixed in body `i`.
        a_i: Vector3<f64>,
        /// Point of body `i`.
        s_i: Vector3<f64>,
        /// Point of body `j`.
        s_j: Vector3<f64>,
    },
    /// `d_ij = 0`: three equations (x, y, z in the world frame).
    Spherical {
        /// Point of body `i`.
        s_i: Vector3<f64>,
        /// Point of body `j`.
        s_j: Vector3<f64>,
    },
    /// `d_ijᵀ d_ij − L² = 0`: one equation.
    Distance {
        /// Point of body `i`.
        s_i: Vector3<f64>,
        /// Point of body `j`.
        s_j: Vector3<f64>,
        /// Length `L` of the rod, m (> 0).
        length: f64,
    },
}

impl Primitive {
    /// Number of scalar equations of this primitive.
    pub fn equations(&self) -> usize {
        match self {
            Primitive::Spherical { .. } => 3,
            _ => 1,
        }
    }

    /// Short name used in constraint names (`U1.sph.x`, `C1.dot1`, …).
    pub fn label(&self) -> &'static str {
        match self {
            Primitive::Dot1 { .. } => "dot1",
            Primitive::Dot2 { .. } => "dot2",
            Primitive::Spherical { .. } => "sph",
            Primitive::Distance { .. } => "dist",
        }
    }
}

/// A joint between two bodies, expanded into its primitive constraints (rows in this order).
#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    /// Unique name (`U1`, `C1`, `S1`, … for a hexapod).
    pub name: String,
    /// What the spec called it.
    pub kind: JointKind,
    /// First body (`i` in the primitives).
    pub body_i: BodyRef,
    /// Second body (`j` in the primitives).
    pub body_j: BodyRef,
    /// The equations, in row order.
    pub primitives: Vec<Primitive>,
}

impl Joint {
    /// Number of scalar equations of the joint.
    pub fn equations(&self) -> usize {
        self.primitives.iter().map(Primitive::equations).sum()
    }
}

/// A point-to-point spring-damper: force magnitude `k (l − l0) + c l̇`, tension positive (it pulls the
/// two points together); with `tension_only` the magnitude is `max(0, ·)` (a cable).
#[derive(Clone, Debug, PartialEq)]
pub struct Spring {
    /// Unique name (`cable1`, …).
    pub name: String,
    /// First body (may be the ground: then `point_i` is a world anchor).
    pub body_i: BodyRef,
    /// Attachment point on `body_i`, m.
    pub point_i: Vector3<f64>,
    /// Second body.
    pub body_j: BodyRef,
    /// Attachment point on `body_j`, m.
    pub point_j: Vector3<f64>,
    /// Stiffness `k`, N/m (≥ 0).
    pub stiffness: f64,
    /// Damping `c`, N s/m (≥ 0).
    pub damping: f64,
    /// Rest length `l0`, m (≥ 0).
    pub rest_length: f64,
    /// Cable: no compression.
    pub tension_only: bool,
}

/// A linear actuator: a force `u` (N) along the line between a point of each body; positive `u`
/// pushes the points apart. Its value comes from the runtime (held, controlled, …), one per actuator
/// in spec order.
#[derive(Clone, Debug, PartialEq)]
pub struct Actuator {
    /// Unique name (`leg1`, … for a hexapod).
    pub name: String,
    /// First body.
    pub body_i: BodyRef,
    /// Point on `body_i`, m.
    pub point_i: Vector3<f64>,
    /// Second body.
    pub body_j: BodyRef,
    /// Point on `body_j`, m.
    pub point_j: Vector3<f64>,
}

/// A constant applied load on a body.
#[derive(Clone, Debug, PartialEq)]
pub enum Load {
    /// A force (world frame, N) at a point of the body (body frame, m).
    Force {
        /// Unique name.
        name: String,
        /// Index into [`Scene::bodies`].
        body: usize,
        /// Point of application, body frame, m.
        point: Vector3<f64>,
        /// Force, world frame, N.
        force: Vector3<f64>,
    },
    /// A torque (world frame, N m) on the body.
    Torque {
        /// Unique name.
        name: String,
        /// Index into [`Scene::bodies`].
        body: usize,
        /// Torque, world frame, N m.
        torque: Vector3<f64>,
    },
}

/// The hexapod a scene was expanded from, kept so that the runtime can name legs and platforms.
#[derive(Clone, Debug, PartialEq)]
pub struct Hexapod {
    /// The base body (holds the U joints).
    pub base: BodyRef,
    /// The platform body (holds the S joints).
    pub platform: usize,
    /// Base joint points `a_i` in the base frame, m.
    pub base_points: Vec<Vector3<f64>>,
    /// Platform joint points `b_i` in the platform frame, m.
    pub platform_points: Vec<Vector3<f64>>,
    /// Per leg: indices of the upper and lower part in [`Scene::bodies`].
    pub legs: Vec<(usize, usize)>,
    /// Per leg: index of its actuator in [`Scene::actuators`].
    pub actuators: Vec<usize>,
    /// Stroke limits of the leg length, m (`[min, max]`).
    pub stroke: [f64; 2],
}

/// A validated, fully resolved scene.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    /// Scene name (file stem unless the file says otherwise), e.g. `fast-cabin`.
    pub name: String,
    /// Gravity acceleration, world frame, m/s².
    pub gravity: Vector3<f64>,
    /// Moving bodies in coordinate order.
    pub bodies: Vec<Body>,
    /// Joints in constraint-row order.
    pub joints: Vec<Joint>,
    /// Spring-dampers and cables.
    pub springs: Vec<Spring>,
    /// Actuators, in the order of the actuator-force vector `u`.
    pub actuators: Vec<Actuator>,
    /// Constant applied loads.
    pub loads: Vec<Load>,
    /// Present when the scene was written with a `hexapod` section.
    pub hexapod: Option<Hexapod>,
    /// The scene's run-time settings (runs, wind, controller): what the runtime reads beyond the
    /// mechanism.
    pub settings: Settings,
}

/// Run-time settings of a scene, beyond the mechanism. Sections are typed; later work adds fields here
/// (never to the mechanism types above), so code that builds a [`Scene`] by hand can use
/// `Settings::default()`.
#[derive(Clone, Debug, Default, PartialEq)]
#[non_exhaustive]
pub struct Settings {
    /// Named simulation runs (`[[runs]]`), in file order.
    pub runs: Vec<crate::settings::Run>,
    /// Wind on a body (`[wind]`), if any.
    pub wind: Option<crate::settings::Wind>,
    /// The platform controller (`[controller]`), if any.
    pub controller: Option<crate::settings::Controller>,
}

/// A run asked for by a name the scene does not have.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("scene {scene} has no run {run:?} (runs: {})", known.join(", "))]
pub struct UnknownRun {
    /// The scene's name.
    pub scene: String,
    /// The name asked for.
    pub run: String,
    /// The scene's runs, in file order.
    pub known: Vec<String>,
}

impl Scene {
    /// The run called `name`.
    pub fn run(&self, name: &str) -> Result<&crate::settings::Run, UnknownRun> {
        let runs = &self.settings.runs;
        runs.iter()
            .find(|r| r.name == name)
            .ok_or_else(|| UnknownRun {
                scene: self.name.clone(),
                run: name.to_string(),
                known: runs.iter().map(|r| r.name.clone()).collect(),
            })
    }

    /// The runs a command runs when none is named: those marked `default = true`, else the first
    /// one listed (none when the scene has no runs).
    pub fn default_runs(&self) -> Vec<&crate::settings::Run> {
        let runs = &self.settings.runs;
        let defaults: Vec<_> = runs.iter().filter(|r| r.default).collect();
        if defaults.is_empty() {
            runs.first().into_iter().collect()
        } else {
            defaults
        }
    }

    /// Number of generalized coordinates (7 per moving body).
    pub fn coordinates(&self) -> usize {
        7 * self.bodies.len()
    }

    /// Number of joint equations (rows of Φ before the normalizations).
    pub fn joint_equations(&self) -> usize {
        self.joints.iter().map(Joint::equations).sum()
    }

    /// Number of constraint equations: joint equations then one Euler-parameter normalization per body.
    pub fn constraint_equations(&self) -> usize {
        self.joint_equations() + self.bodies.len()
    }

    /// Degrees of freedom for a constraint set of full rank.
    pub fn degrees_of_freedom(&self) -> usize {
        self.coordinates()
            .saturating_sub(self.constraint_equations())
    }

    /// Names of the coordinates, `base.x`, `base.e0`, …
    pub fn coordinate_names(&self) -> Vec<String> {
        const AXES: [&str; 7] = ["x", "y", "z", "e0", "e1", "e2", "e3"];
        self.bodies
            .iter()
            .flat_map(|b| AXES.iter().map(move |a| format!("{}.{a}", b.name)))
            .collect()
    }

    /// Names of the constraint rows in row order: `U1.sph.x`, `U1.dot1`, …, then `base.norm`, …
    pub fn constraint_names(&self) -> Vec<String> {
        let mut names = Vec::with_capacity(self.constraint_equations());
        for joint in &self.joints {
            for prim in &joint.primitives {
                match prim {
                    Primitive::Spherical { .. } => {
                        for axis in ["x", "y", "z"] {
                            names.push(format!("{}.sph.{axis}", joint.name));
                        }
                    }
                    _ => names.push(format!("{}.{}", joint.name, prim.label())),
                }
            }
        }
        names.extend(self.bodies.iter().map(|b| format!("{}.norm", b.name)));
        names
    }

    /// The initial generalized coordinates `q0` (per body `x y z e0 e1 e2 e3`).
    pub fn initial_coordinates(&self) -> Vec<f64> {
        self.bodies
            .iter()
            .flat_map(|b| b.position.iter().chain(b.orientation.iter()).copied())
            .collect()
    }

    /// Index of the body called `name`.
    pub fn body_index(&self, name: &str) -> Option<usize> {
        self.bodies.iter().position(|b| b.name == name)
    }
}
