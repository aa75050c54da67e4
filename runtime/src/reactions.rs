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

use crate::model::check_size;
use crate::model::{Model, ModelError};
use crate::state::{body_parameters, body_position};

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reference::ReferenceModel;
    use crate::test_scenes::{chain_scene, pendulum, solve, Draws, ALL_JOINTS};
    use model_spec::kinematics::g_matrix;
    use nalgebra::{Quaternion, UnitQuaternion};

    fn vec3(a: [f64; 3]) -> Vector3<f64> {
        Vector3::from(a)
    }

    #[test]
    fn hanging_body_carries_its_weight() {
        let (model, q, qd) = pendulum(0.0, 0.0);
        let (_, lambda) = solve(&model, &q, &qd, &[]);
        let reactions = joint_reactions(&model, model.scene(), &q, 0.0, &lambda).unwrap();
        let weight = 3.0 * 9.81;
        let r = &reactions[0];
        assert_eq!(
            (r.joint.as_str(), r.body_i, r.body_j),
            ("pivot", None, Some(0))
        );
        assert!((vec3(r.force_j) - Vector3::new(0.0, 0.0, weight)).norm() < 1e-10);
        assert!(vec3(r.torque_j).norm() < 1e-10);
        assert!((vec3(r.force_i) - Vector3::new(0.0, 0.0, -weight)).norm() < 1e-10);
        assert!(vec3(r.torque_i).norm() < 1e-10);
    }

    #[test]
    fn swinging_body_reaction_is_what_newton_and_euler_need() {
        // The joint is the only force besides gravity: F = m (r̈ − g), n = A (J′ω̇′ + ω′ × J′ω′).
        let (model, q, qd) = pendulum(0.8, 1.7);
        let (qdd, lambda) = solve(&model, &q, &qd, &[]);
        let reaction = &joint_reactions(&model, model.scene(), &q, 0.0, &lambda).unwrap()[0];
        let body = &model.scene().bodies[0];
        let force = body.mass * (body_position(&qdd, 0) - model.scene().gravity);
        let (p, g) = (body_parameters(&q, 0), g_matrix(&body_parameters(&q, 0)));
        let (omega, alpha) = (
            2.0 * g * body_parameters(&qd, 0),
            2.0 * g * body_parameters(&qdd, 0),
        );
        let torque = rotation(&p) * (body.inertia * alpha + omega.cross(&(body.inertia * omega)));
        assert!((vec3(reaction.force_j) - force).norm() < 1e-10 * force.norm());
        assert!((vec3(reaction.torque_j) - torque).norm() < 1e-10 * force.norm());
        // The ground feels −F at the pivot, which is the world origin: no torque about it.
        assert!((vec3(reaction.force_i) + force).norm() < 1e-10 * force.norm());
        assert!(vec3(reaction.torque_i).norm() < 1e-10 * force.norm());
    }

    /// The initial (assembled) pose of `scene` moved as one rigid body by a random rotation and
    /// translation: the joints between bodies stay satisfied, the Euler parameters of unit length.
    fn moved_pose(scene: &Scene, rng: &mut Draws) -> Vec<f64> {
        let quaternion = |p: nalgebra::Vector4<f64>| {
            UnitQuaternion::from_quaternion(Quaternion::new(p[0], p[1], p[2], p[3]))
        };
        let turn = quaternion(rng.unit_parameters());
        let shift = rng.vector3();
        let mut q = Vec::new();
        for body in &scene.bodies {
            let p = turn * quaternion(body.orientation);
            q.extend((turn * body.position + shift).iter());
            q.extend([p.w, p.i, p.j, p.k]);
        }
        q
    }

    #[test]
    fn joint_reactions_between_two_bodies_are_equilibrated() {
        // ΣF = 0 and Σ (n + r × F) = 0 for any multipliers, on the constraint manifold.
        let mut rng = Draws::new(11);
        for what in ALL_JOINTS {
            let scene = chain_scene(what);
            let model = ReferenceModel::new(&scene);
            for _ in 0..3 {
                let q = moved_pose(&scene, &mut rng);
                let mut phi = vec![0.0; model.layout().constraints()];
                model.constraints(&q, 0.0, &mut phi);
                let between = &phi[model.layout().joint_rows[1].clone()];
                assert!(
                    between.iter().all(|v| v.abs() < 1e-12),
                    "{what:?}: {between:?}"
                );
                let lambda = rng.vec(model.layout().constraints());
                let reactions = joint_reactions(&model, &scene, &q, 0.0, &lambda).unwrap();
                let r = &reactions[1];
                assert_eq!((r.body_i, r.body_j), (Some(0), Some(1)));
                let (fi, fj) = (vec3(r.force_i), vec3(r.force_j));
                let moment = vec3(r.torque_i)
                    + body_position(&q, 0).cross(&fi)
                    + vec3(r.torque_j)
                    + body_position(&q, 1).cross(&fj);
                let scale = fi.norm().max(1.0);
                assert!((fi + fj).norm() < 1e-12 * scale, "{what:?}: {}", fi + fj);
                assert!(moment.norm() < 1e-11 * scale, "{what:?}: {moment}");
            }
        }
    }

    #[test]
    fn wrong_multiplier_count_is_reported() {
        let (model, q, _) = pendulum(0.0, 0.0);
        let result = joint_reactions(&model, model.scene(), &q, 0.0, &[0.0; 3]);
        assert!(
            matches!(result, Err(ModelError::Size { what: "λ", .. })),
            "{result:?}"
        );
    }
}
