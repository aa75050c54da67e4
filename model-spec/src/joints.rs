//! Expansion of the spec's joint types into Haug's primitives (Vol. 1), at the initial pose.

use nalgebra::{Matrix3, Vector3};

use crate::mechanism::{JointKind, Primitive};

/// A body's initial position and rotation matrix (the ground: origin, identity).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Frame {
    /// Position of the body frame, world, m.
    pub r: Vector3<f64>,
    /// Rotation body → world.
    pub a: Matrix3<f64>,
}

impl Frame {
    /// The world frame.
    pub(crate) fn ground() -> Frame {
        Frame {
            r: Vector3::zeros(),
            a: Matrix3::identity(),
        }
    }

    /// World position of the body point `s`.
    pub(crate) fn point(&self, s: &Vector3<f64>) -> Vector3<f64> {
        self.r + self.a * s
    }
}

/// What a joint entry says beyond its bodies; axes are unit vectors.
#[derive(Clone, Debug)]
pub(crate) struct JointGeometry {
    pub point_i: Vector3<f64>,
    pub point_j: Vector3<f64>,
    pub axis_i: Option<Vector3<f64>>,
    pub axis_j: Option<Vector3<f64>>,
    pub length: Option<f64>,
}

/// A deterministic orthonormal pair `(f, g)` perpendicular to the unit `h`, with `(f, g, h)`
/// right-handed: `f` is the coordinate axis least aligned with `h` (the first on ties) made
/// perpendicular to `h`, `g = h × f`.
pub(crate) fn perpendicular_pair(h: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let k = (0..3).fold(
        0,
        |best, k| if h[k].abs() < h[best].abs() { k } else { best },
    );
    let e = Vector3::ith(k, 1.0);
    let f = (e - h * h.dot(&e)).normalize();
    (f, h.cross(&f))
}

/// The primitives of a joint of type `kind` between bodies at the initial frames `fi`, `fj`.
/// Reference vectors that the type leaves free (the axis on body j, the twist of a translational
/// joint, the orientation of a fixed joint) are taken from the initial pose, so that the equations
/// hold there. Errors name what is missing or superfluous.
pub(crate) fn primitives(
    kind: JointKind,
    g: &JointGeometry,
    fi: &Frame,
    fj: &Frame,
) -> Result<Vec<Primitive>, String> {
    let name = format!("{kind:?}").to_lowercase();
    let needs_axis = !matches!(
        kind,
        JointKind::Spherical | JointKind::Fixed | JointKind::Distance
    );
    if !needs_axis && (g.axis_i.is_some() || g.axis_j.is_some()) {
        return Err(format!("a {name} joint takes no axis_i or axis_j"));
    }
    if kind != JointKind::Distance && g.length.is_some() {
        return Err(format!("a {name} joint takes no length"));
    }
    let spherical = Primitive::Spherical {
        s_i: g.point_i,
        s_j: g.point_j,
    };
    // Carries a body-i vector into body j at the initial pose.
    let into_j = |v: &Vector3<f64>| fj.a.transpose() * fi.a * v;
    let axes = || -> Result<(Vector3<f64>, Vector3<f64>), String> {
        let h_i = g
            .axis_i
            .ok_or_else(|| format!("a {name} joint needs axis_i"))?;
        Ok((h_i, g.axis_j.unwrap_or_else(|| into_j(&h_i))))
    };
    let dot2 = |a_i: Vector3<f64>| Primitive::Dot2 {
        a_i,
        s_i: g.point_i,
        s_j: g.point_j,
    };
    Ok(match kind {
        JointKind::Spherical => vec![spherical],
        JointKind::Universal => {
            let need = |axis: Option<Vector3<f64>>, key: &str| {
                axis.ok_or_else(|| format!("a {name} joint needs {key}"))
            };
            let a_i = need(g.axis_i, "axis_i")?;
            let a_j = need(g.axis_j, "axis_j")?;
            vec![spherical, Primitive::Dot1 { a_i, a_j }]
        }
        JointKind::Revolute => {
            let (h_i, h_j) = axes()?;
            let (f_i, g_i) = perpendicular_pair(&h_i);
            vec![
                spherical,
                Primitive::Dot1 { a_i: f_i, a_j: h_j },
                Primitive::Dot1 { a_i: g_i, a_j: h_j },
            ]
        }
        JointKind::Planar => {
            let (h_i, h_j) = axes()?;
            let (f_i, g_i) = perpendicular_pair(&h_i);
            vec![
                Primitive::Dot1 { a_i: f_i, a_j: h_j },
                Primitive::Dot1 { a_i: g_i, a_j: h_j },
                dot2(h_i),
            ]
        }
        JointKind::Cylindrical | JointKind::Translational => {
            let (h_i, h_j) = axes()?;
            let (f_i, g_i) = perpendicular_pair(&h_i);
            let mut prims = vec![
                Primitive::Dot1 { a_i: f_i, a_j: h_j },
                Primitive::Dot1 { a_i: g_i, a_j: h_j },
                dot2(f_i),
                dot2(g_i),
            ];
            if kind == JointKind::Translational {
                prims.push(Primitive::Dot1 {
                    a_i: f_i,
                    a_j: into_j(&g_i),
                });
            }
            prims
        }
        JointKind::Fixed => {
            let e = |k| Vector3::ith(k, 1.0);
            let mut prims = vec![spherical];
            for (k, l) in [(0, 1), (1, 2), (2, 0)] {
                prims.push(Primitive::Dot1 {
                    a_i: e(k),
                    a_j: into_j(&e(l)),
                });
            }
            prims
        }
        JointKind::Distance => {
            let initial = (fj.point(&g.point_j) - fi.point(&g.point_i)).norm();
            let length = g.length.unwrap_or(initial);
            if !(length.is_finite() && length > 0.0) {
                return Err(format!(
                    "a distance joint needs a length > 0, got {length} (initial distance {initial})"
                ));
            }
            vec![Primitive::Distance {
                s_i: g.point_i,
                s_j: g.point_j,
                length,
            }]
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn perpendicular_pair_is_right_handed_orthonormal() {
        for h in [
            Vector3::z(),
            Vector3::new(1.0, 2.0, -0.5).normalize(),
            Vector3::new(-0.3, 0.0, 0.0).normalize(),
        ] {
            let (f, g) = perpendicular_pair(&h);
            assert!(f.dot(&h).abs() < 1e-15 && g.dot(&h).abs() < 1e-15 && f.dot(&g).abs() < 1e-15);
            assert!((f.cross(&g) - h).norm() < 1e-15);
        }
    }
}
