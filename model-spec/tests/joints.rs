//! The physics of each joint type, from the outside: the one thing the generator and the reference
//! assembler share is the expansion of a joint into Haug's primitives (`joints.rs`) and their
//! definition (`constraint_residuals`), so it is tested here against what the joint means, by
//! finite motions of the bodies rather than by its formulas.
//!
//! Two bodies at generic poses (tilted frames, an axis along no coordinate direction) are joined
//! at a world point P with a world axis h. For every joint type:
//! - each motion the joint allows (a rotation about an axis through a point, or a translation),
//!   made finite (0.3 rad, 0.2 m), leaves every joint row of Φ at round-off;
//! - each motion it forbids, made small (1e-6), violates Φ at first order, and the forbidden
//!   motions together have full rank (as many independent rows as the joint has equations), so
//!   the joint removes exactly those freedoms;
//! - moving both bodies together (the whole pair turned and shifted) leaves Φ at round-off.
//!
//! Each case runs with a moving first body and with the ground as the first body.

use model_spec::{constraint_residuals, Scene};
use nalgebra::{DMatrix, Unit, UnitQuaternion, Vector3};

/// A rigid motion of a body: a rotation by an angle about the axis `axis` through `point`
/// (world), or a translation along `axis` by a distance.
#[derive(Clone, Copy, Debug)]
enum Motion {
    Rotation {
        axis: Vector3<f64>,
        point: Vector3<f64>,
    },
    Translation {
        axis: Vector3<f64>,
    },
}

/// A body's pose: centre of mass (world, m) and orientation.
#[derive(Clone, Copy, Debug)]
struct Pose {
    r: Vector3<f64>,
    q: UnitQuaternion<f64>,
}

impl Motion {
    /// `pose` moved by `amount` (rad or m).
    fn apply(self, pose: Pose, amount: f64) -> Pose {
        match self {
            Motion::Rotation { axis, point } => {
                let turn = UnitQuaternion::from_axis_angle(&Unit::new_normalize(axis), amount);
                Pose {
                    r: point + turn * (pose.r - point),
                    q: turn * pose.q,
                }
            }
            Motion::Translation { axis } => Pose {
                r: pose.r + axis.normalize() * amount,
                q: pose.q,
            },
        }
    }
}

/// The world geometry of a joint between the bodies `i` and `j`.
struct Geometry {
    /// The joint point, world (for a distance joint, the point on body i).
    p: Vector3<f64>,
    /// The joint axis, world, unit.
    h: Vector3<f64>,
    /// A second unit axis perpendicular to `h` (the universal joint's axis on body j).
    k: Vector3<f64>,
    /// The distance joint's point on body j, world.
    p_j: Vector3<f64>,
}

fn geometry() -> Geometry {
    let h = Vector3::new(0.3, -0.5, 0.8).normalize();
    let k = h.cross(&Vector3::new(1.0, 0.2, 0.1)).normalize();
    let p = Vector3::new(0.4, -0.2, 1.1);
    Geometry {
        p,
        h,
        k,
        p_j: p + Vector3::new(0.5, 0.9, -0.3),
    }
}

/// The starting poses: body i (when it is not the ground) and body j, both tilted.
fn start() -> (Pose, Pose) {
    let tilt = |x: f64, y: f64, z: f64, angle: f64| {
        UnitQuaternion::from_axis_angle(&Unit::new_normalize(Vector3::new(x, y, z)), angle)
    };
    (
        Pose {
            r: Vector3::new(-0.7, 0.3, 0.9),
            q: tilt(1.0, 2.0, -0.5, 0.7),
        },
        Pose {
            r: Vector3::new(1.2, 0.5, 0.2),
            q: tilt(-0.4, 0.3, 1.0, -1.1),
        },
    )
}

fn vector(v: &Vector3<f64>) -> String {
    format!("[{:?}, {:?}, {:?}]", v.x, v.y, v.z)
}

fn body_toml(name: &str, pose: &Pose) -> String {
    let q = pose.q.quaternion();
    format!(
        "[[bodies]]\nname = \"{name}\"\nmass = 1.0\ninertia = [1, 1, 1]\nposition = {}\n\
         euler = [{:?}, {:?}, {:?}, {:?}]\n\n",
        vector(&pose.r),
        q.w,
        q.i,
        q.j,
        q.k
    )
}

/// A scene of the joint `kind` between `i` (`None`: the ground) and `j`, at the geometry `g`.
fn scene(kind: &str, i: Option<&Pose>, j: &Pose, g: &Geometry) -> Scene {
    // a world point or direction in a body's frame
    let local_point = |pose: Option<&Pose>, x: &Vector3<f64>| match pose {
        Some(pose) => pose.q.inverse() * (x - pose.r),
        None => *x,
    };
    let local_axis = |pose: Option<&Pose>, x: &Vector3<f64>| match pose {
        Some(pose) => pose.q.inverse() * x,
        None => *x,
    };
    let mut text = String::from("name = \"joint\"\n\n");
    if let Some(pose) = i {
        text += &body_toml("i", pose);
    }
    text += &body_toml("j", j);
    let point_j = if kind == "distance" { g.p_j } else { g.p };
    text += &format!(
        "[[joints]]\nname = \"joint\"\ntype = \"{kind}\"\nbody_i = \"{}\"\nbody_j = \"j\"\n\
         point_i = {}\npoint_j = {}\n",
        if i.is_some() { "i" } else { "ground" },
        vector(&local_point(i, &g.p)),
        vector(&local_point(Some(j), &point_j)),
    );
    match kind {
        "universal" => {
            text += &format!(
                "axis_i = {}\naxis_j = {}\n",
                vector(&local_axis(i, &g.h)),
                vector(&local_axis(Some(j), &g.k))
            )
        }
        "revolute" | "cylindrical" | "translational" | "planar" => {
            text += &format!("axis_i = {}\n", vector(&local_axis(i, &g.h)))
        }
        _ => {}
    }
    Scene::from_toml_str(&text, std::path::Path::new("joint.toml"))
        .unwrap_or_else(|e| panic!("{e}\n{text}"))
}

/// The motions of body j that `kind` allows and those it forbids.
fn motions(kind: &str, g: &Geometry) -> (Vec<Motion>, Vec<Motion>) {
    let rot = |axis: Vector3<f64>, point: Vector3<f64>| Motion::Rotation { axis, point };
    let trans = |axis: Vector3<f64>| Motion::Translation { axis };
    let (h, k) = (g.h, g.k);
    let l = h.cross(&k);
    let translations = [trans(h), trans(k), trans(l)];
    let rotations = |point| [rot(h, point), rot(k, point), rot(l, point)];
    match kind {
        "spherical" => (rotations(g.p).to_vec(), translations.to_vec()),
        // the cross axes: h fixed in body i, k fixed in body j
        "universal" => (
            vec![rot(h, g.p), rot(k, g.p)],
            [translations.to_vec(), vec![rot(l, g.p)]].concat(),
        ),
        "revolute" => (
            vec![rot(h, g.p)],
            [translations.to_vec(), vec![rot(k, g.p), rot(l, g.p)]].concat(),
        ),
        "cylindrical" => (
            // along the axis and about it, also about a parallel through another point of it
            vec![trans(h), rot(h, g.p + 0.7 * h)],
            vec![trans(k), trans(l), rot(k, g.p), rot(l, g.p)],
        ),
        "translational" => (
            vec![trans(h)],
            vec![trans(k), trans(l), rot(h, g.p), rot(k, g.p), rot(l, g.p)],
        ),
        "planar" => (
            // in the plane normal to h, and about h through any point (here one off the joint)
            vec![trans(k), trans(l), rot(h, g.p + 0.6 * k - 0.3 * l)],
            vec![trans(h), rot(k, g.p), rot(l, g.p)],
        ),
        "fixed" => (
            vec![],
            [translations.to_vec(), rotations(g.p).to_vec()].concat(),
        ),
        "distance" => {
            let n = (g.p_j - g.p).normalize();
            let m = n.cross(&h).normalize();
            let o = n.cross(&m);
            (
                // body j's point keeps its distance from body i's point: turning about either
                vec![
                    rot(h, g.p_j),
                    rot(k, g.p_j),
                    rot(l, g.p_j),
                    rot(m, g.p),
                    rot(o, g.p),
                ],
                vec![trans(n)],
            )
        }
        _ => panic!("no joint type {kind}"),
    }
}

/// The coordinates of the bodies of `scene` at the poses `i` (when moving) and `j`.
fn coordinates(i: Option<&Pose>, j: &Pose) -> Vec<f64> {
    i.into_iter()
        .chain([j])
        .flat_map(|pose| {
            let q = pose.q.quaternion();
            [pose.r.x, pose.r.y, pose.r.z, q.w, q.i, q.j, q.k]
        })
        .collect()
}

/// The joint rows of Φ (the normalizations left out: the poses are unit quaternions).
fn joint_rows(scene: &Scene, i: Option<&Pose>, j: &Pose) -> Vec<f64> {
    let rows = scene.joints[0].equations();
    constraint_residuals(scene, &coordinates(i, j))[..rows].to_vec()
}

fn largest(values: &[f64]) -> f64 {
    values.iter().fold(0.0, |m, v| m.max(v.abs()))
}

const KINDS: [&str; 8] = [
    "spherical",
    "universal",
    "revolute",
    "cylindrical",
    "translational",
    "fixed",
    "distance",
    "planar",
];

#[test]
fn every_joint_allows_exactly_its_motions() {
    let g = geometry();
    let (pose_i, pose_j) = start();
    for kind in KINDS {
        for i in [Some(&pose_i), None] {
            let scene = scene(kind, i, &pose_j, &g);
            let rows = scene.joints[0].equations();
            let (allowed, forbidden) = motions(kind, &g);
            let case = format!(
                "{kind} joint, body i {}",
                if i.is_some() { "moving" } else { "the ground" }
            );
            assert_eq!(
                forbidden.len(),
                rows,
                "{case}: one forbidden motion per equation"
            );
            assert_eq!(allowed.len() + forbidden.len(), 6, "{case}");
            assert!(
                largest(&joint_rows(&scene, i, &pose_j)) < 1e-12,
                "{case}: holds at the start"
            );

            for motion in &allowed {
                for amount in [0.3, -0.2] {
                    let moved = motion.apply(pose_j, amount);
                    let phi = largest(&joint_rows(&scene, i, &moved));
                    assert!(
                        phi < 1e-12,
                        "{case}: {motion:?} by {amount} violates Φ by {phi:e}"
                    );
                }
            }

            // ∂Φ/∂(amount) of each forbidden motion, by central differences
            let eps = 1e-6;
            let mut jacobian = DMatrix::zeros(rows, forbidden.len());
            for (c, motion) in forbidden.iter().enumerate() {
                let plus = joint_rows(&scene, i, &motion.apply(pose_j, eps));
                let minus = joint_rows(&scene, i, &motion.apply(pose_j, -eps));
                for r in 0..rows {
                    jacobian[(r, c)] = (plus[r] - minus[r]) / (2.0 * eps);
                }
                let column = jacobian.column(c).amax();
                assert!(
                    column > 0.05,
                    "{case}: {motion:?} hardly violates Φ ({column:e})"
                );
            }
            let smallest = jacobian
                .singular_values()
                .iter()
                .fold(f64::INFINITY, |m, &s| m.min(s));
            assert!(
                smallest > 0.05,
                "{case}: the forbidden motions are not independent (σ_min {smallest:e})"
            );
        }
    }
}

#[test]
fn moving_both_bodies_together_keeps_every_joint() {
    let g = geometry();
    let (pose_i, pose_j) = start();
    let whole = [
        Motion::Rotation {
            axis: Vector3::new(0.2, 1.0, -0.3),
            point: Vector3::new(2.0, -1.0, 0.5),
        },
        Motion::Translation {
            axis: Vector3::new(-1.0, 0.4, 0.6),
        },
    ];
    for kind in KINDS {
        let scene = scene(kind, Some(&pose_i), &pose_j, &g);
        for motion in whole {
            let (i, j) = (motion.apply(pose_i, 0.8), motion.apply(pose_j, 0.8));
            let phi = largest(&joint_rows(&scene, Some(&i), &j));
            assert!(
                phi < 1e-12,
                "{kind}: {motion:?} of both violates Φ by {phi:e}"
            );
        }
    }
}
