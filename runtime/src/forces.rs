//! Generalized applied forces and the energy of the forces that have a potential.
//!
//! How a world force at a body point, or a world torque, enters `Q` (the first row block `F` and
//! the second `2 Gᵀ n′` of Eq. 3): every force element (gravity, springs, actuators, loads, wind)
//! goes through [`add_point_force`] and [`add_torque`]; a constant load through [`apply_load`],
//! its potential through [`load_potential`]; a spring's tension is [`spring_tension`]. [`scene_energy`] is the total energy of the bodies and
//! the scene's own force elements, [`actuator_potential`] that of constant actuator forces.
//!
//! For a body with Euler parameters `p` the helpers use the seed paper's formulas as written
//! (Eq. 7/14): a force `F` at `s′` gives `[F; 2 Gᵀ s̃′ Aᵀ F]`, a torque `n` gives `[0; 2 Gᵀ Aᵀ n]`, with
//! `A = E Gᵀ` and `G` of the given `p`. On the unit sphere these are the exact generalized forces
//! (up to a multiple of `p`, which the normalization multiplier absorbs). For a `p` that is not of unit
//! length nothing is normalized: `A` is then `pᵀp` times a rotation and `G` scales with `|p|`, so the
//! torque part scales with `(pᵀp)^{3/2}`; integrators keep `p` near unit length, where this is harmless.

use model_spec::kinematics::{g_matrix, rotation, skew};
use model_spec::{BodyRef, Load, Scene, Spring};
use nalgebra::Vector3;

use crate::model::Model;
use crate::state::{body_parameters, body_position, world_point};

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

/// Adds the generalized force of the constant load `load` (a force at a body point, or a torque)
/// to `out`.
pub fn apply_load(q: &[f64], load: &Load, out: &mut [f64]) {
    match load {
        Load::Force {
            body, point, force, ..
        } => add_point_force(q, BodyRef::Body(*body), point, force, out),
        Load::Torque { body, torque, .. } => add_torque(q, BodyRef::Body(*body), torque, out),
    }
}

/// The potential energy of the constant load `load` at `q`, J: `−Fᵀ (r + A s)` for a force at a
/// point; `None` for a torque (a constant world torque does work no potential of the coordinates
/// accounts for).
pub fn load_potential(q: &[f64], load: &Load) -> Option<f64> {
    match load {
        Load::Force {
            body, point, force, ..
        } => Some(-force.dot(&world_point(q, BodyRef::Body(*body), point))),
        Load::Torque { .. } => None,
    }
}

/// Potential energy of constant actuator forces `u` (N): `−Σ u_i l_i` (a positive force lengthens).
pub fn actuator_potential(scene: &Scene, q: &[f64], u: &[f64]) -> f64 {
    scene
        .actuators
        .iter()
        .zip(u)
        .map(|(a, u)| {
            let l = (world_point(q, a.body_j, &a.point_j) - world_point(q, a.body_i, &a.point_i))
                .norm();
            -u * l
        })
        .sum()
}

/// Whether the scene's own force elements are conservative: no damping and no constant torques.
pub fn scene_is_conservative(scene: &Scene) -> bool {
    scene.springs.iter().all(|s| s.damping == 0.0)
        && scene.loads.iter().all(|l| matches!(l, Load::Force { .. }))
}

/// The tension of `spring` (N, positive pulls its points together) at `length` (m) and lengthening
/// `rate` (m/s): `k (l − l0) + c l̇`, and never below 0 for a cable (`tension_only`, slack).
pub fn spring_tension(spring: &Spring, length: f64, rate: f64) -> f64 {
    let tension = spring.stiffness * (length - spring.rest_length) + spring.damping * rate;
    if spring.tension_only {
        tension.max(0.0)
    } else {
        tension
    }
}

/// Kinetic and total energy of the scene's force elements and the bodies, J: kinetic
/// `½ q̇ᵀ M q̇`, gravity `−m gᵀ r`, springs `½ k (l − l0)²` (cables only when stretched) and the
/// constant point loads ([`load_potential`]). `mass_blocks` is a workspace of 16 entries per body.
pub fn scene_energy<M: Model + ?Sized>(
    model: &M,
    scene: &Scene,
    q: &[f64],
    qd: &[f64],
    mass_blocks: &mut [f64],
) -> (f64, f64) {
    model.mass_blocks(q, mass_blocks);
    let mut kinetic = 0.0;
    let mut potential = 0.0;
    for (k, body) in scene.bodies.iter().enumerate() {
        let v = body_position(qd, k);
        let pd = body_parameters(qd, k);
        let mut rot = 0.0;
        for r in 0..4 {
            for c in 0..4 {
                rot += pd[r] * mass_blocks[16 * k + 4 * r + c] * pd[c];
            }
        }
        kinetic += 0.5 * (body.mass * v.norm_squared() + rot);
        potential -= body.mass * scene.gravity.dot(&body_position(q, k));
    }
    for s in &scene.springs {
        let l =
            (world_point(q, s.body_j, &s.point_j) - world_point(q, s.body_i, &s.point_i)).norm();
        let stretch = l - s.rest_length;
        if !s.tension_only || stretch > 0.0 {
            potential += 0.5 * s.stiffness * stretch * stretch;
        }
    }
    for load in &scene.loads {
        if let Some(p) = load_potential(q, load) {
            potential += p;
        }
    }
    (kinetic, kinetic + potential)
}
