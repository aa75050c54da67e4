//! Joint reactions from the multipliers: the generalized reaction of a joint on a body is
//! `−Φ_qᵀ λ` restricted to the joint's rows (Haug's sign, `M q̈ + Φ_qᵀ λ = Q`), converted from
//! `[F; 2 Gᵀ n′]` back to a world force and a world torque. Generic over [`Model`], so the generated
//! kernels get it for free.
//!
//! Reference point: the torque on a body is about its centre of mass (that is what `[F; 2 Gᵀ n′]`
//! means). The ground has no coordinates; its side follows from action and reaction (a joint's
//! constraint forces are an equilibrated system): force `−F_j`, torque about the world origin
//! `−(n_j + r_j × F_j)`.
//!
//! The torque is recovered as `n′ = G g / (2 pᵀp)` from the 4-vector `g = 2 Gᵀ n′`: this drops the
//! component of `g` along `p`, which carries no torque (the normalization multiplier absorbs it), and
//! is exact for unit `p`.

use model_spec::kinematics::{g_matrix, rotation};
use model_spec::{BodyRef, Scene};
use nalgebra::{DMatrix, Vector3};
use serde::Serialize;

use crate::model::{Model, ModelError};
use crate::reference::{body_parameters, body_position, check_size};

/// The reaction of one joint on its two bodies (world frame, SI).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct JointReaction {
    /// Joint name.
    pub joint: String,
    /// Body `i` of the joint (`None`: the ground).
    pub body_i: Option<usize>,
    /// Force on body `i`, world frame, N.
    pub force_i: [f64; 3],
    /// Torque on body `i` about its centre of mass (the world origin for the ground), world frame, N m.
    pub torque_i: [f64; 3],
    /// Body `j` of the joint (`None`: the ground).
    pub body_j: Option<usize>,
    /// Force on body `j`, world frame, N.
    pub force_j: [f64; 3],
    /// Torque on body `j` about its centre of mass (the world origin for the ground), world frame, N m.
    pub torque_j: [f64; 3],
}

/// Force and torque (about the centre of mass, world) of the generalized reaction of the rows `rows`
/// on body `k`.
fn body_reaction(
    jac: &DMatrix<f64>,
    rows: &std::ops::Range<usize>,
    lambda: &[f64],
    q: &[f64],
    k: usize,
) -> (Vector3<f64>, Vector3<f64>) {
    let mut generalized = [0.0; 7];
    for (c, g) in generalized.iter_mut().enumerate() {
        *g = -rows
            .clone()
            .map(|r| jac[(r, 7 * k + c)] * lambda[r])
            .sum::<f64>();
    }
    let force = Vector3::new(generalized[0], generalized[1], generalized[2]);
    let p = body_parameters(q, k);
    let norm2 = p.dot(&p);
    let g4 = nalgebra::Vector4::new(
        generalized[3],
        generalized[4],
        generalized[5],
        generalized[6],
    );
    let body_torque = g_matrix(&p) * g4 / (2.0 * norm2);
    (force, rotation(&p) * body_torque / norm2)
}

/// The reaction of every joint at `q` (time `t`) from the multipliers `lambda` (m entries, as
/// [`Model::accelerations`] gives them), for the scene `scene` that `model` was built from.
pub fn joint_reactions<M: Model + ?Sized>(
    model: &M,
    scene: &Scene,
    q: &[f64],
    t: f64,
    lambda: &[f64],
) -> Result<Vec<JointReaction>, ModelError> {
    let layout = model.layout();
    check_size("q", q.len(), layout.coordinates())?;
    check_size("λ", lambda.len(), layout.constraints())?;
    check_size("scene joints", scene.joints.len(), layout.joint_rows.len())?;
    let jac = model.jacobian_dense(q, t);
    let on = |body: BodyRef, rows| match body {
        BodyRef::Ground => None,
        BodyRef::Body(k) => Some(body_reaction(&jac, rows, lambda, q, k)),
    };
    // The ground's side: minus the other side, moved to the world origin.
    let ground_side =
        |other: Option<(Vector3<f64>, Vector3<f64>)>, body: BodyRef| match (other, body) {
            (Some((f, n)), BodyRef::Body(k)) => (-f, -(n + body_position(q, k).cross(&f))),
            _ => (Vector3::zeros(), Vector3::zeros()),
        };
    let mut reactions = Vec::with_capacity(scene.joints.len());
    for (joint, rows) in scene.joints.iter().zip(&layout.joint_rows) {
        let on_i = on(joint.body_i, rows);
        let on_j = on(joint.body_j, rows);
        let (force_i, torque_i) = on_i.unwrap_or_else(|| ground_side(on_j, joint.body_j));
        let (force_j, torque_j) = on_j.unwrap_or_else(|| ground_side(on_i, joint.body_i));
        let index = |body: BodyRef| match body {
            BodyRef::Ground => None,
            BodyRef::Body(k) => Some(k),
        };
        reactions.push(JointReaction {
            joint: joint.name.clone(),
            body_i: index(joint.body_i),
            force_i: force_i.into(),
            torque_i: torque_i.into(),
            body_j: index(joint.body_j),
            force_j: force_j.into(),
            torque_j: torque_j.into(),
        });
    }
    Ok(reactions)
}
