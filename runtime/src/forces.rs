//! Generalized applied forces: how a world force at a body point, or a world torque, enters `Q`
//! (the first row block `F` and the second `2 Gᵀ n′` of Eq. 3). Every force element (gravity,
//! springs, actuators, loads, wind) goes through these two helpers.
//!
//! For a body with Euler parameters `p` the helpers use the seed paper's formulas as written
//! (Eq. 7/14): a force `F` at `s′` gives `[F; 2 Gᵀ s̃′ Aᵀ F]`, a torque `n` gives `[0; 2 Gᵀ Aᵀ n]`, with
//! `A = E Gᵀ` and `G` of the given `p`. On the unit sphere these are the exact generalized forces
//! (up to a multiple of `p`, which the normalization multiplier absorbs). For a `p` that is not of unit
//! length nothing is normalized: `A` is then `pᵀp` times a rotation and `G` scales with `|p|`, so the
//! torque part scales with `(pᵀp)^{3/2}`; integrators keep `p` near unit length, where this is harmless.

use model_spec::kinematics::{g_matrix, rotation, skew};
use model_spec::BodyRef;
use nalgebra::Vector3;

use crate::reference::body_parameters;

/// Adds the generalized force of the world force `force` (N) acting at the body-fixed point `point`
/// (m, body frame) of `body` to `out` (n entries, the layout of `q`). Nothing for the ground.
pub fn add_point_force(
    q: &[f64],
    body: BodyRef,
    point: &Vector3<f64>,
    force: &Vector3<f64>,
    out: &mut [f64],
) {
    let BodyRef::Body(k) = body else { return };
    let p = body_parameters(q, k);
    let body_torque = skew(point) * rotation(&p).transpose() * force;
    let generalized = 2.0 * g_matrix(&p).transpose() * body_torque;
    for a in 0..3 {
        out[7 * k + a] += force[a];
    }
    for a in 0..4 {
        out[7 * k + 3 + a] += generalized[a];
    }
}

/// Adds the generalized force of the world torque `torque` (N m) on `body` to `out`. Nothing for the
/// ground.
pub fn add_torque(q: &[f64], body: BodyRef, torque: &Vector3<f64>, out: &mut [f64]) {
    let BodyRef::Body(k) = body else { return };
    let p = body_parameters(q, k);
    let generalized = 2.0 * g_matrix(&p).transpose() * rotation(&p).transpose() * torque;
    for a in 0..4 {
        out[7 * k + 3 + a] += generalized[a];
    }
}
