//! The constraint equations Φ(q) written out plainly from the definitions of the primitives in
//! [`crate::Primitive`]: the definition others test their kernels against, and what validation
//! differentiates numerically.

use nalgebra::{Matrix3, Vector3, Vector4};

use crate::kinematics::rotation;
use crate::mechanism::{BodyRef, Joint, Primitive};
use crate::scene::Scene;

/// Position and rotation matrix of `body` in the coordinates `q` (the ground: origin, identity).
/// The rotation is the polynomial `E Gᵀ`, also off the unit sphere.
pub(crate) fn pose(q: &[f64], body: BodyRef) -> (Vector3<f64>, Matrix3<f64>) {
    match body {
        BodyRef::Ground => (Vector3::zeros(), Matrix3::identity()),
        BodyRef::Body(k) => {
            let c = &q[7 * k..7 * k + 7];
            let p = Vector4::new(c[3], c[4], c[5], c[6]);
            (Vector3::new(c[0], c[1], c[2]), rotation(&p))
        }
    }
}

/// The written rows of `joint` at `q` (redundant ones included), in order.
fn written_rows(joint: &Joint, q: &[f64], out: &mut Vec<f64>) {
    let (r_i, a_i) = pose(q, joint.body_i);
    let (r_j, a_j) = pose(q, joint.body_j);
    let d_ij = |s_i: &Vector3<f64>, s_j: &Vector3<f64>| r_j + a_j * s_j - r_i - a_i * s_i;
    for prim in &joint.primitives {
        match prim {
            Primitive::Dot1 { a_i: u, a_j: v } => out.push((a_i * u).dot(&(a_j * v))),
            Primitive::Dot2 { a_i: u, s_i, s_j } => out.push((a_i * u).dot(&d_ij(s_i, s_j))),
            Primitive::Spherical { s_i, s_j } => out.extend(d_ij(s_i, s_j).iter()),
            Primitive::Distance { s_i, s_j, length } => {
                out.push(d_ij(s_i, s_j).norm_squared() - length * length)
            }
        }
    }
}

/// The normalizations `pᵀp − 1`, one per body.
fn normalizations(scene: &Scene, q: &[f64], out: &mut Vec<f64>) {
    for k in 0..scene.bodies.len() {
        let p = &q[7 * k + 3..7 * k + 7];
        out.push(p.iter().map(|e| e * e).sum::<f64>() - 1.0);
    }
}

/// Φ(q): the joint rows (joints in order, each joint's primitives in order, spherical x y z,
/// without the [`Joint::redundant`] rows), then one normalization `pᵀp − 1` per body; row order
/// as [`Scene::constraint_names`].
///
/// `q` must have [`Scene::coordinates`] entries (panics otherwise: a programming error).
pub fn constraint_residuals(scene: &Scene, q: &[f64]) -> Vec<f64> {
    assert_eq!(q.len(), scene.coordinates(), "coordinate vector length");
    let mut phi = Vec::with_capacity(scene.constraint_equations());
    let mut rows = Vec::new();
    for joint in &scene.joints {
        rows.clear();
        written_rows(joint, q, &mut rows);
        phi.extend(
            rows.iter()
                .enumerate()
                .filter(|(row, _)| joint.keeps(*row))
                .map(|(_, v)| v),
        );
    }
    normalizations(scene, q, &mut phi);
    phi
}

/// The residuals of the rows left out of Φ as redundant, in the order of
/// [`Scene::redundant_row_names`]: zero along a motion that keeps Φ = 0 as long as the redundancy
/// found at the initial pose holds (a run checks them to notice when it does not).
pub fn redundant_residuals(scene: &Scene, q: &[f64]) -> Vec<f64> {
    assert_eq!(q.len(), scene.coordinates(), "coordinate vector length");
    let mut out = Vec::new();
    let mut rows = Vec::new();
    for joint in scene.joints.iter().filter(|j| !j.redundant.is_empty()) {
        rows.clear();
        written_rows(joint, q, &mut rows);
        out.extend(joint.redundant.iter().map(|&row| rows[row]));
    }
    out
}

/// Every written row at `q`: all joint rows (redundant ones included), then the normalizations.
pub(crate) fn written_residuals(scene: &Scene, q: &[f64]) -> Vec<f64> {
    let mut out = Vec::new();
    for joint in &scene.joints {
        written_rows(joint, q, &mut out);
    }
    normalizations(scene, q, &mut out);
    out
}
