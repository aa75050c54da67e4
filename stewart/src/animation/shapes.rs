//! The solid the page draws for each body, from the scene alone: a hexapod's platform is a disc
//! through its joint points; a leg's upper part is a sleeve from its U joint towards the platform
//! and its lower part a thinner rod from its S joint that slides in it (drawn telescoping, so
//! that the leg reads as one piece at every length of its stroke); any other body is the box of
//! its inertia (the homogeneous box with its principal moments, about the body axes), grown to
//! hold the points its joints, springs and actuators attach to.

use nalgebra::Vector3;
use serde::Serialize;

use model_spec::kinematics::rotation;
use model_spec::{BodyRef, Primitive, Scene};

use super::BodyData;

/// A solid in its body's frame (origin at the centre of mass), m.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Shape {
    /// An axis-aligned box between two opposite corners.
    Box {
        /// The corner with the smallest coordinates.
        min: [f64; 3],
        /// The corner with the largest coordinates.
        max: [f64; 3],
    },
    /// A cylinder between the centres of its end faces.
    Cylinder {
        /// One end's centre.
        from: [f64; 3],
        /// The other end's centre.
        to: [f64; 3],
        /// Radius.
        radius: f64,
    },
    /// A sphere about the centre of mass.
    Sphere {
        /// Radius.
        radius: f64,
    },
}

impl Shape {
    /// The largest distance of the solid's points from the body's origin, m.
    pub fn reach(&self) -> f64 {
        let v = Vector3::from;
        match self {
            Shape::Box { min, max } => (0..8)
                .map(|corner| {
                    let pick = |axis: usize| {
                        if corner >> axis & 1 == 0 {
                            min[axis]
                        } else {
                            max[axis]
                        }
                    };
                    Vector3::new(pick(0), pick(1), pick(2)).norm()
                })
                .fold(0.0, f64::max),
            Shape::Cylinder { from, to, radius } => v(*from).norm().max(v(*to).norm()) + radius,
            Shape::Sphere { radius } => *radius,
        }
    }
}

/// The shape of body `body` of `scene`.
pub fn shape_of(scene: &Scene, body: usize) -> Shape {
    if let Some(h) = &scene.hexapod {
        if body == h.platform {
            return disc_through(&h.platform_points);
        }
        for (i, &(upper, lower)) in h.legs.iter().enumerate() {
            let actuator = &scene.actuators[h.actuators[i]];
            // the actuator runs from the upper part's U point to the lower part's S point, both on
            // the parts' z axes (model_spec's hexapod expansion); `nominal` its initial length
            if body == upper || body == lower {
                let initial = |b: usize, point: &Vector3<f64>| {
                    let body = &scene.bodies[b];
                    body.position + rotation(&body.orientation) * point
                };
                let nominal =
                    (initial(upper, &actuator.point_i) - initial(lower, &actuator.point_j)).norm();
                let (u, s) = (actuator.point_i.z, actuator.point_j.z);
                return leg_part(body == upper, u, s, nominal, h.stroke);
            }
        }
    }
    inertia_box(scene, body)
}

/// A leg part: the upper part a sleeve from its U point (`z = u`) over `2u` towards the platform
/// (symmetric about its centre of mass, at most 0.6 of the nominal length); the lower part a rod
/// of 0.6 its radius from its S point (`z = s`) to halfway between the sleeve's far end at the
/// longest leg and the U point at the shortest, so that it stays inside the sleeve over the stroke.
fn leg_part(upper: bool, u: f64, s: f64, nominal: f64, stroke: [f64; 2]) -> Shape {
    let sleeve = (2.0 * u).clamp(0.1 * nominal, 0.6 * nominal);
    let radius = 0.025 * nominal;
    if upper {
        return Shape::Cylinder {
            from: [0.0, 0.0, u],
            to: [0.0, 0.0, u - sleeve],
            radius,
        };
    }
    // in the lower part's frame the U point is at s + length, the sleeve's far end at
    // s + length − sleeve
    let top = s + 0.5 * (stroke[0] + stroke[1]) - 0.5 * sleeve;
    Shape::Cylinder {
        from: [0.0, 0.0, s],
        to: [0.0, 0.0, top],
        radius: 0.6 * radius,
    }
}

/// A disc about the body's z axis through the points (in its frame): radius the points' largest
/// distance from the axis, 8 % of it thick, at their mean height.
fn disc_through(points: &[Vector3<f64>]) -> Shape {
    let radius = points.iter().map(|p| p.x.hypot(p.y)).fold(0.0, f64::max);
    let z = points.iter().map(|p| p.z).sum::<f64>() / points.len().max(1) as f64;
    let half = 0.04 * radius;
    Shape::Cylinder {
        from: [0.0, 0.0, z - half],
        to: [0.0, 0.0, z + half],
        radius,
    }
}

/// The points of `body` (its frame) that its joints, springs and actuators attach to.
fn attachment_points(scene: &Scene, body: usize) -> Vec<Vector3<f64>> {
    let on = |b: BodyRef| b == BodyRef::Body(body);
    let mut points = Vec::new();
    for joint in &scene.joints {
        for p in &joint.primitives {
            let (s_i, s_j) = match p {
                Primitive::Spherical { s_i, s_j }
                | Primitive::Dot2 { s_i, s_j, .. }
                | Primitive::Distance { s_i, s_j, .. } => (s_i, s_j),
                Primitive::Dot1 { .. } => continue,
            };
            if on(joint.body_i) {
                points.push(*s_i);
            }
            if on(joint.body_j) {
                points.push(*s_j);
            }
        }
    }
    let lines = scene
        .springs
        .iter()
        .map(|s| ((s.body_i, s.point_i), (s.body_j, s.point_j)))
        .chain(
            scene
                .actuators
                .iter()
                .map(|a| ((a.body_i, a.point_i), (a.body_j, a.point_j))),
        );
    for ((body_i, point_i), (body_j, point_j)) in lines {
        if on(body_i) {
            points.push(point_i);
        }
        if on(body_j) {
            points.push(point_j);
        }
    }
    points
}

/// The box of the body's inertia (sides `sqrt(6 (J₂ + J₃ − J₁) / m)` from the diagonal of its
/// inertia matrix), grown to hold its attachment points, and no side under a tenth of the longest.
fn inertia_box(scene: &Scene, body: usize) -> Shape {
    let b = &scene.bodies[body];
    let j = b.inertia.diagonal();
    let mut min = Vector3::zeros();
    let mut max = Vector3::zeros();
    for axis in 0..3 {
        let others = j.sum() - j[axis];
        let side = (6.0 * (others - j[axis]).max(0.0) / b.mass).sqrt();
        min[axis] = -0.5 * side;
        max[axis] = 0.5 * side;
    }
    for p in attachment_points(scene, body) {
        min = min.inf(&p);
        max = max.sup(&p);
    }
    let longest = (max - min).max();
    if longest <= 0.0 {
        return Shape::Sphere { radius: 0.1 };
    }
    for axis in 0..3 {
        let missing = 0.1 * longest - (max[axis] - min[axis]);
        if missing > 0.0 {
            min[axis] -= 0.5 * missing;
            max[axis] += 0.5 * missing;
        }
    }
    Shape::Box {
        min: [min.x, min.y, min.z],
        max: [max.x, max.y, max.z],
    }
}

/// The mechanism's size: the diagonal of the box around every body's solid at its first pose, m
/// (at least 1 mm).
pub fn mechanism_size(bodies: &[BodyData]) -> f64 {
    let mut min = Vector3::repeat(f64::INFINITY);
    let mut max = Vector3::repeat(f64::NEG_INFINITY);
    for body in bodies {
        let centre = Vector3::from(body.position);
        let reach = Vector3::repeat(body.shape.reach());
        min = min.inf(&(centre - reach));
        max = max.sup(&(centre + reach));
    }
    if bodies.is_empty() {
        return 1e-3;
    }
    (max - min).norm().max(1e-3)
}
