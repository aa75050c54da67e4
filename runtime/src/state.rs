//! Reading a state `(q, q̇)`: a body's position and Euler parameters, the world position and velocity
//! of body-fixed points, the length and rate of the line between two of them (a spring, an actuator,
//! a leg), the rotation vector of an orientation and a body's [`Pose`]. Everything here is plain
//! kinematics of the coordinates (7 per moving body, `x y z e0 e1 e2 e3`); the models, the forces,
//! the controller and the reports all read states through it.
//!
//! The one identity the velocities rest on: for `A(p) = E(p) G(p)ᵀ` and a body-fixed vector `a′`,
//! `∂(A a′)/∂p = B(p, a′)` ([`b_matrix`]), so `d(A a′)/dt = B(p, a′) ṗ`.

use model_spec::kinematics::{rotation, skew};
use model_spec::{BodyRef, Hexapod, Scene};
use nalgebra::{Matrix3, Matrix3x4, Vector3, Vector4};

/// Position `r` of body `body`'s centre of mass in `q` (world, m).
pub fn body_position(q: &[f64], body: usize) -> Vector3<f64> {
    Vector3::from_column_slice(&q[7 * body..7 * body + 3])
}

/// Euler parameters `p` of body `body` in `q` (not normalized).
pub fn body_parameters(q: &[f64], body: usize) -> Vector4<f64> {
    Vector4::from_column_slice(&q[7 * body + 3..7 * body + 7])
}

/// `B(p, a′) = ∂(A(p) a′)/∂p` (3×4), Haug's closed form
/// `2 [(e0 I + ẽ) a′, e a′ᵀ − (e0 I + ẽ) ã′]`. Exact for any `p`, unit or not (`A = E Gᵀ` is a
/// quadratic form in `p`); `B` is linear in `p`, so `B(ṗ, a′) ṗ` is the quadratic-velocity part of
/// the acceleration of `A a′`.
pub fn b_matrix(p: &Vector4<f64>, a: &Vector3<f64>) -> Matrix3x4<f64> {
    let e = Vector3::new(p[1], p[2], p[3]);
    let e0_plus_e = Matrix3::identity() * p[0] + skew(&e);
    let mut b = Matrix3x4::zeros();
    b.set_column(0, &(e0_plus_e * a));
    b.fixed_view_mut::<3, 3>(0, 1)
        .copy_from(&(e * a.transpose() - e0_plus_e * skew(a)));
    2.0 * b
}

/// The world position of the body-fixed point `s` (m).
pub fn world_point(q: &[f64], body: BodyRef, s: &Vector3<f64>) -> Vector3<f64> {
    match body {
        BodyRef::Ground => *s,
        BodyRef::Body(k) => body_position(q, k) + rotation(&body_parameters(q, k)) * s,
    }
}

/// The world velocity of the body-fixed point `s` (m/s): `ṙ + B(p, s) ṗ`.
pub fn world_point_velocity(
    q: &[f64],
    qd: &[f64],
    body: BodyRef,
    s: &Vector3<f64>,
) -> Vector3<f64> {
    match body {
        BodyRef::Ground => Vector3::zeros(),
        BodyRef::Body(k) => {
            body_position(qd, k) + b_matrix(&body_parameters(q, k), s) * body_parameters(qd, k)
        }
    }
}

/// Length (m) and rate (m/s) of the line between two body points.
pub fn line_length_and_rate(
    q: &[f64],
    qd: &[f64],
    (body_i, s_i): (BodyRef, &Vector3<f64>),
    (body_j, s_j): (BodyRef, &Vector3<f64>),
) -> (f64, f64) {
    let d = world_point(q, body_j, s_j) - world_point(q, body_i, s_i);
    let dd = world_point_velocity(q, qd, body_j, s_j) - world_point_velocity(q, qd, body_i, s_i);
    let l = d.norm();
    (l, if l > 0.0 { d.dot(&dd) / l } else { 0.0 })
}

/// Length `l_i = |a_i(world) − b_i(world)|` (m) and rate `l̇_i` (m/s) of leg `i` of `hexapod` at
/// `(q, q̇)`: what the trajectory reports and the controller measures.
pub fn leg_length_and_rate(hexapod: &Hexapod, i: usize, q: &[f64], qd: &[f64]) -> (f64, f64) {
    line_length_and_rate(
        q,
        qd,
        (hexapod.base, &hexapod.base_points[i]),
        (BodyRef::Body(hexapod.platform), &hexapod.platform_points[i]),
    )
}

/// The rotation vector (axis times angle, rad, angle in `[0, π]`) of the Euler parameters `p`.
pub fn rotation_vector(p: &Vector4<f64>) -> Vector3<f64> {
    let p = if p[0] < 0.0 { -p } else { *p };
    let e = Vector3::new(p[1], p[2], p[3]);
    let s = e.norm();
    if s < 1e-300 {
        return Vector3::zeros();
    }
    let angle = 2.0 * s.atan2(p[0]);
    e * (angle / s)
}

/// A rigid body's pose: centre of mass in the world frame (m) and Euler parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// Position of the centre of mass, world frame, m.
    pub position: Vector3<f64>,
    /// Euler parameters `(e0, e1, e2, e3)` (unit length; the controller normalizes what it
    /// predicts).
    pub orientation: Vector4<f64>,
}

impl Pose {
    /// The world frame's pose: origin, identity orientation.
    pub fn identity() -> Self {
        Pose {
            position: Vector3::zeros(),
            orientation: Vector4::new(1.0, 0.0, 0.0, 0.0),
        }
    }

    /// The pose of `body` in the coordinates `q` (the model's layout: 7 per moving body,
    /// `x y z e0 e1 e2 e3`; the identity for the ground): what the base's tracker observes.
    pub fn of_body(q: &[f64], body: BodyRef) -> Self {
        match body {
            BodyRef::Ground => Pose::identity(),
            BodyRef::Body(k) => Pose {
                position: body_position(q, k),
                orientation: body_parameters(q, k),
            },
        }
    }

    /// The initial pose of `body` in `scene` (the identity for the ground); `None` for an index
    /// outside the scene's bodies.
    pub fn initial(scene: &Scene, body: BodyRef) -> Option<Self> {
        match body {
            BodyRef::Ground => Some(Pose::identity()),
            BodyRef::Body(i) => scene.bodies.get(i).map(|b| Pose {
                position: b.position,
                orientation: b.orientation,
            }),
        }
    }

    /// Writes this pose into the coordinates of body `body` in `q` (the Euler parameters
    /// normalized).
    pub fn write_into(&self, q: &mut [f64], body: usize) {
        q[7 * body..7 * body + 3].copy_from_slice(self.position.as_slice());
        q[7 * body + 3..7 * body + 7].copy_from_slice(self.orientation.normalize().as_slice());
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_scenes::Draws;
    use model_spec::kinematics::from_axis_angle;

    #[test]
    fn b_matrix_is_the_derivative_of_the_rotated_vector() {
        let mut rng = Draws::new(3);
        for _ in 0..10 {
            let p = 1.3 * rng.unit_parameters();
            let a = rng.vector3();
            for c in 0..4 {
                let mut e = Vector4::zeros();
                e[c] = 1e-5;
                let fd = (rotation(&(p + e)) * a - rotation(&(p - e)) * a) / 2e-5;
                assert!((fd - b_matrix(&p, &a).column(c)).norm() < 1e-9);
            }
        }
    }

    #[test]
    fn rotation_vector_inverts_axis_angle() {
        let axis = Vector3::new(1.0, -2.0, 0.5).normalize();
        for angle in [1e-9, 0.3, 2.0, 3.1] {
            let p = from_axis_angle(&axis, angle);
            let rv = rotation_vector(&p);
            assert!((rv - axis * angle).norm() < 1e-12, "{angle}: {rv}");
            // and −p is the same rotation
            assert!((rotation_vector(&-p) - rv).norm() < 1e-12);
            assert!((rotation(&p) - rotation(&-p)).norm() < 1e-15);
        }
    }
}
