//! Euler-parameter kinematics shared by validation and by anyone who needs a body's pose:
//! the matrices `E`, `G` and `A = E Gᵀ` of the seed paper's Appendix A.

use nalgebra::{Matrix3, Matrix3x4, Vector3, Vector4};

/// `E(p)` of Eq. (A.4): `A = E Gᵀ`, world angular velocity `ω = 2 E ṗ`.
pub fn e_matrix(p: &Vector4<f64>) -> Matrix3x4<f64> {
    let (e0, e1, e2, e3) = (p[0], p[1], p[2], p[3]);
    Matrix3x4::new(-e1, e0, -e3, e2, -e2, e3, e0, -e1, -e3, -e2, e1, e0)
}

/// `G(p)` of Eq. (A.5): body-frame angular velocity `ω′ = 2 G ṗ` (Eq. 12).
pub fn g_matrix(p: &Vector4<f64>) -> Matrix3x4<f64> {
    let (e0, e1, e2, e3) = (p[0], p[1], p[2], p[3]);
    Matrix3x4::new(-e1, e0, e3, -e2, -e2, -e3, e0, e1, -e3, e2, -e1, e0)
}

/// The rotation matrix `A = E Gᵀ` (Eq. A.6). For a `p` that is not of unit length it is the
/// polynomial expression all the same (`(pᵀp)` times a rotation), which is what the constraint
/// equations use off the manifold.
pub fn rotation(p: &Vector4<f64>) -> Matrix3<f64> {
    e_matrix(p) * g_matrix(p).transpose()
}

/// The skew-symmetric matrix `ã` with `ã b = a × b` (the paper's Eq. 8).
pub fn skew(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a[2], a[1], a[2], 0.0, -a[0], -a[1], a[0], 0.0)
}

/// Euler parameters of the rotation by `angle` (rad) about the unit `axis`.
pub fn from_axis_angle(axis: &Vector3<f64>, angle: f64) -> Vector4<f64> {
    let (s, c) = (0.5 * angle).sin_cos();
    Vector4::new(c, s * axis[0], s * axis[1], s * axis[2])
}

/// Euler parameters of the minimal rotation that turns the world `z` onto the unit vector `d`
/// (for `d = −z` a half turn about `x`).
pub fn z_onto(d: &Vector3<f64>) -> Vector4<f64> {
    let z = Vector3::z();
    let axis = z.cross(d);
    let s = axis.norm();
    let c = z.dot(d);
    if s < 1e-15 {
        return if c > 0.0 {
            Vector4::new(1.0, 0.0, 0.0, 0.0)
        } else {
            Vector4::new(0.0, 1.0, 0.0, 0.0)
        };
    }
    from_axis_angle(&(axis / s), s.atan2(c))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotation_of_axis_angle_rotates() {
        let p = from_axis_angle(&Vector3::z(), std::f64::consts::FRAC_PI_2);
        let x = rotation(&p) * Vector3::x();
        assert!((x - Vector3::y()).norm() < 1e-15);
    }

    #[test]
    fn z_onto_maps_z_to_d() {
        let d = Vector3::new(0.44314, 0.00059, 0.89645).normalize();
        let a = rotation(&z_onto(&d));
        assert!((a * Vector3::z() - d).norm() < 1e-15);
        assert!((a.transpose() * a - Matrix3::identity()).norm() < 1e-14);
    }
}
