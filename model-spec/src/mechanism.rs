//! The resolved mechanism: bodies, joints and their primitive constraints, force elements (springs,
//! actuators, loads) and the hexapod a scene was expanded from — what a scene file's mechanism
//! means once parsed, expanded and validated. Every vector is in SI units; body-fixed vectors are in
//! the body's centroidal principal frame, ground-fixed ones in the world frame.
//!
//! The bottom of the crate: it uses no other module. Bodies are referred to by index into the
//! scene's list ([`Scene::bodies`](crate::Scene::bodies)).

use nalgebra::{Matrix3, Vector3, Vector4};

/// Either the fixed ground (no coordinates) or a moving body, by index into
/// [`Scene::bodies`](crate::Scene::bodies).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BodyRef {
    /// The fixed world frame.
    Ground,
    /// A moving body: index into [`Scene::bodies`](crate::Scene::bodies); its coordinates start at
    /// `7 * index`.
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
    /// Planar (body j slides and turns in a plane of body i: the plane through `point_i` normal to
    /// `axis_i` holds `point_j`, and body j turns only about that normal; two dot-1 and a dot-2):
    /// 3 equations.
    Planar,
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

/// A joint between two bodies, expanded into its primitive constraints. Its written rows are the
/// primitives' equations in order (a spherical primitive's x, y, z); the rows of Φ are those not
/// listed in [`Joint::redundant`].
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
    /// Written rows (indices from 0 over the primitives' equations) left out of Φ because they
    /// depend on the rows before them at the initial pose: a redundant constraint set, as every
    /// closed planar loop of revolute joints is in 3-D. Sorted; empty for most joints. Validation
    /// ([`crate::validate::redundant_rows`]) fills it in, and the generated kernels and the
    /// reference assembler both solve Φ without these rows. The reactions of a redundant set are
    /// not unique; those reported are the ones with no multiplier on these rows (the kept rows
    /// carry the whole load).
    pub redundant: Vec<usize>,
}

impl Joint {
    /// Number of rows of the joint in Φ (its written rows without the redundant ones).
    pub fn equations(&self) -> usize {
        self.written_equations() - self.redundant.len()
    }

    /// Number of written rows: the scalar equations of its primitives.
    pub fn written_equations(&self) -> usize {
        self.primitives.iter().map(Primitive::equations).sum()
    }

    /// Whether the written row `row` is a row of Φ (not redundant).
    pub fn keeps(&self, row: usize) -> bool {
        self.redundant.binary_search(&row).is_err()
    }

    /// Names of the written rows, in order: `NAME.sph.x`, `NAME.sph.y`, `NAME.sph.z`, `NAME.dot1`,
    /// …; a label that occurs more than once in the joint is numbered from 1 (`NAME.dot1.1`,
    /// `NAME.dot1.2`), so that every row has a name of its own.
    pub fn written_row_names(&self) -> Vec<String> {
        let count = |label: &str| {
            self.primitives
                .iter()
                .filter(|p| p.label() == label)
                .count()
        };
        let mut seen: Vec<(&str, usize)> = Vec::new();
        let mut names = Vec::with_capacity(self.written_equations());
        for prim in &self.primitives {
            let label = prim.label();
            let base = if count(label) > 1 {
                let k = match seen.iter_mut().find(|(l, _)| *l == label) {
                    Some((_, k)) => {
                        *k += 1;
                        *k
                    }
                    None => {
                        seen.push((label, 1));
                        1
                    }
                };
                format!("{}.{label}.{k}", self.name)
            } else {
                format!("{}.{label}", self.name)
            };
            match prim {
                Primitive::Spherical { .. } => {
                    names.extend(["x", "y", "z"].map(|axis| format!("{base}.{axis}")))
                }
                _ => names.push(base),
            }
        }
        names
    }

    /// Names of the rows of Φ (the written ones that are kept), in order.
    pub fn row_names(&self) -> Vec<String> {
        self.written_row_names()
            .into_iter()
            .enumerate()
            .filter(|(row, _)| self.keeps(*row))
            .map(|(_, name)| name)
            .collect()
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
        /// Index into [`Scene::bodies`](crate::Scene::bodies).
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
        /// Index into [`Scene::bodies`](crate::Scene::bodies).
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
    /// Per leg: indices of the upper and lower part in [`Scene::bodies`](crate::Scene::bodies).
    pub legs: Vec<(usize, usize)>,
    /// Per leg: index of its actuator in [`Scene::actuators`](crate::Scene::actuators).
    pub actuators: Vec<usize>,
    /// Stroke limits of the leg length, m (`[min, max]`).
    pub stroke: [f64; 2],
}
