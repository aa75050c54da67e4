//! The fingerprint of what the kernel generator reads from a resolved scene, so that kernels
//! generated from one version of a scene file are recognised as stale for another.
//!
//! `codegen` reads exactly these parts of a [`Scene`], and [`kernel_inputs`] writes them out, one
//! item a line, in scene order:
//!
//! - the scene's `name` and `gravity`;
//! - per body its `name`, `mass` and `inertia` (not its initial pose: the kernels take `q`);
//! - per joint its `name`, `body_i`, `body_j`, its primitives with every vector and length (not
//!   its `kind`, which only says where the primitives came from) and its redundant rows;
//! - per spring `body_i`, `point_i`, `body_j`, `point_j`, `stiffness`, `damping`, `rest_length`
//!   and `tension_only` (not its name);
//! - per actuator its `name`, `body_i`, `point_i`, `body_j`, `point_j`;
//! - per load its body, point and force, or its body and torque (not its name).
//!
//! Not read: the hexapod section (it is expanded into bodies, joints and actuators before) and the
//! run settings. Numbers are written with `{:?}`, the shortest text that reads back as the same
//! `f64`, so two scenes have the same text exactly when the generator sees the same numbers.
//! [`fingerprint`] is the 64-bit FNV-1a hash of that text.

use std::fmt::Write as _;

use nalgebra::{Matrix3, Vector3};

use crate::{BodyRef, Load, Primitive, Scene};

/// The canonical text of what the generator reads from `scene` (see the module documentation).
pub fn kernel_inputs(scene: &Scene) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "scene {:?}", scene.name);
    let _ = writeln!(out, "gravity {}", vector(&scene.gravity));
    for body in &scene.bodies {
        let _ = writeln!(
            out,
            "body {:?} mass {:?} inertia {}",
            body.name,
            body.mass,
            matrix(&body.inertia)
        );
    }
    for joint in &scene.joints {
        let _ = writeln!(
            out,
            "joint {:?} i {} j {}",
            joint.name,
            body_ref(joint.body_i),
            body_ref(joint.body_j)
        );
        for primitive in &joint.primitives {
            let _ = writeln!(out, "  {}", primitive_text(primitive));
        }
        if !joint.redundant.is_empty() {
            let _ = writeln!(out, "  redundant {:?}", joint.redundant);
        }
    }
    for s in &scene.springs {
        let _ = writeln!(
            out,
            "spring i {} {} j {} {} k {:?} c {:?} l0 {:?} tension_only {}",
            body_ref(s.body_i),
            vector(&s.point_i),
            body_ref(s.body_j),
            vector(&s.point_j),
            s.stiffness,
            s.damping,
            s.rest_length,
            s.tension_only
        );
    }
    for a in &scene.actuators {
        let _ = writeln!(
            out,
            "actuator {:?} i {} {} j {} {}",
            a.name,
            body_ref(a.body_i),
            vector(&a.point_i),
            body_ref(a.body_j),
            vector(&a.point_j)
        );
    }
    for load in &scene.loads {
        let _ = match load {
            Load::Force {
                body, point, force, ..
            } => writeln!(
                out,
                "load force body {body} point {} force {}",
                vector(point),
                vector(force)
            ),
            Load::Torque { body, torque, .. } => {
                writeln!(out, "load torque body {body} torque {}", vector(torque))
            }
        };
    }
    out
}

/// The 64-bit FNV-1a hash of [`kernel_inputs`]: what generated kernels record of the scene they
/// were generated from.
pub fn fingerprint(scene: &Scene) -> u64 {
    fnv1a(kernel_inputs(scene).as_bytes())
}

/// The 64-bit FNV-1a hash of `bytes` (Fowler, Noll, Vo: offset basis 0xcbf29ce484222325, prime
/// 0x100000001b3).
pub fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |hash, &b| {
        (hash ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

fn body_ref(body: BodyRef) -> String {
    match body {
        BodyRef::Ground => "ground".to_string(),
        BodyRef::Body(k) => format!("body {k}"),
    }
}

fn vector(v: &Vector3<f64>) -> String {
    format!("[{:?}, {:?}, {:?}]", v[0], v[1], v[2])
}

fn matrix(m: &Matrix3<f64>) -> String {
    let rows: Vec<String> = (0..3)
        .map(|r| format!("[{:?}, {:?}, {:?}]", m[(r, 0)], m[(r, 1)], m[(r, 2)]))
        .collect();
    format!("[{}]", rows.join(", "))
}

fn primitive_text(primitive: &Primitive) -> String {
    match primitive {
        Primitive::Dot1 { a_i, a_j } => format!("dot1 a_i {} a_j {}", vector(a_i), vector(a_j)),
        Primitive::Dot2 { a_i, s_i, s_j } => format!(
            "dot2 a_i {} s_i {} s_j {}",
            vector(a_i),
            vector(s_i),
            vector(s_j)
        ),
        Primitive::Spherical { s_i, s_j } => {
            format!("spherical s_i {} s_j {}", vector(s_i), vector(s_j))
        }
        Primitive::Distance { s_i, s_j, length } => format!(
            "distance s_i {} s_j {} length {length:?}",
            vector(s_i),
            vector(s_j)
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fast_cabin() -> Scene {
        Scene::load(&crate::find_scene("fast-cabin").expect("shipped")).expect("valid")
    }

    #[test]
    fn fnv1a_matches_the_published_test_vectors() {
        assert_eq!(fnv1a(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a(b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(fnv1a(b"foobar"), 0x8594_4171_f739_67e8);
    }

    #[test]
    fn a_moved_joint_point_or_a_new_mass_changes_the_fingerprint() {
        let scene = fast_cabin();
        let original = fingerprint(&scene);
        assert_eq!(fingerprint(&fast_cabin()), original, "deterministic");

        let mut moved = scene.clone();
        let Primitive::Spherical { s_j, .. } = &mut moved.joints[0].primitives[0] else {
            panic!("U1 starts with its spherical primitive");
        };
        s_j.x += 1e-9;
        assert_ne!(fingerprint(&moved), original);

        let mut heavier = scene.clone();
        heavier.bodies[1].mass *= 1.0 + f64::EPSILON;
        assert_ne!(fingerprint(&heavier), original);

        let mut reduced = scene.clone();
        reduced.joints[0].redundant.push(2);
        assert_ne!(
            fingerprint(&reduced),
            original,
            "a row left out as redundant"
        );

        let mut wider_cable = scene.clone();
        wider_cable.springs[0].point_i.y += 0.5;
        assert_ne!(fingerprint(&wider_cable), original);
    }

    #[test]
    fn what_the_generator_does_not_read_leaves_the_fingerprint() {
        let scene = fast_cabin();
        let original = fingerprint(&scene);
        let mut other = scene.clone();
        other.bodies[0].position.z += 1.0;
        other.springs[0].name = "renamed".to_string();
        other.hexapod = None;
        other.settings = Default::default();
        assert_eq!(fingerprint(&other), original);
    }

    #[test]
    fn the_text_lists_every_item_the_generator_reads() {
        let scene = fast_cabin();
        let text = kernel_inputs(&scene);
        let count = |prefix: &str| text.lines().filter(|l| l.starts_with(prefix)).count();
        assert_eq!(count("body "), scene.bodies.len());
        assert_eq!(count("joint "), scene.joints.len());
        assert_eq!(count("spring "), scene.springs.len());
        assert_eq!(count("actuator "), scene.actuators.len());
        let primitives: usize = scene.joints.iter().map(|j| j.primitives.len()).sum();
        assert_eq!(count("  "), primitives);
        assert!(
            text.starts_with("scene \"fast-cabin\"\ngravity [0.0, 0.0, -9.81]\n"),
            "{text}"
        );
    }
}
