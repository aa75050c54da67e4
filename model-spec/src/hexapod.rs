//! Expansion of a `[hexapod]` section into a Gough–Stewart platform with UCS legs (`docs/plant.md`,
//! The hexapod).
//!
//! Leg `i` joins the base point `a_i` to the platform point `b_i`; its unit direction `d_i` points
//! from `b_i` to `a_i` (world, initial pose) and both leg parts have the frame `z_onto(d_i)`. The
//! upper part's centre of mass is `a_i − off_u d_i`, the lower part's `b_i + off_l d_i`.
//! - `U_i` (base ↔ upper): spherical at `a_i` / `(0, 0, off_u)`, and dot-1 of
//!   `h1 = unit(ẑ_base × d_i)` fixed in the base with `h2 = d_i × h1` fixed in the upper part;
//! - `C_i` (upper ↔ lower): cylindrical along the parts' z axes, points at their centres of mass;
//! - `S_i` (lower ↔ platform): spherical at `(0, 0, −off_l)` / `b_i`;
//! - actuator `leg_i` between upper `(0, 0, off_u)` and lower `(0, 0, −off_l)`, i.e. along the line
//!   through `a_i` and `b_i`.
//!
//! Bodies come in the order `upper1, lower1, upper2, …`, joints type by type `U1..UN, C1..CN,
//! S1..SN`, actuators `leg1..legN`. With `legs = "locked"` a distance joint `L_i` between the
//! actuator's points (upper `(0, 0, off_u)`, lower `(0, 0, −off_l)`) follows, at the nominal length:
//! the leg is then rigid but for the lower part's spin.

use nalgebra::{Matrix3, Vector3};

use crate::joints::{primitives, Frame, JointGeometry};
use crate::kinematics::{rotation, z_onto};
use crate::mechanism::{Actuator, Body, BodyRef, Hexapod, Joint, JointKind};
use crate::raw::{LegMode, RawHexapod, RawLegPart};
use crate::validate::body_properties;

/// What a hexapod section adds to a scene.
pub(crate) struct Expanded {
    pub bodies: Vec<Body>,
    pub joints: Vec<Joint>,
    pub actuators: Vec<Actuator>,
    pub hexapod: Hexapod,
}

/// Where the hexapod attaches and where its items go in the scene's lists.
pub(crate) struct Attachment {
    pub base: BodyRef,
    pub base_frame: Frame,
    pub platform: usize,
    pub platform_frame: Frame,
    /// Index in [`crate::Scene::bodies`] of `upper1`.
    pub first_body: usize,
    /// Index in [`crate::Scene::actuators`] of `leg1`.
    pub first_actuator: usize,
}

/// Joint points on a circle of `radius` at `z`, at the angles in degrees.
fn circle(radius: f64, angles_deg: &[f64], z: f64) -> Vec<Vector3<f64>> {
    angles_deg
        .iter()
        .map(|a| {
            let (s, c) = a.to_radians().sin_cos();
            Vector3::new(radius * c, radius * s, z)
        })
        .collect()
}

fn part_problems(what: &str, part: &RawLegPart) -> Vec<String> {
    let mut errors = body_properties(
        what,
        part.mass,
        &Matrix3::from_diagonal(&part.inertia.into()),
    );
    if !(part.com_offset.is_finite() && part.com_offset >= 0.0) {
        errors.push(format!(
            "{what}: com_offset must be ≥ 0, got {}",
            part.com_offset
        ));
    }
    errors
}

/// Expands `raw`; errors name the section, the part or the leg.
pub(crate) fn expand(raw: &RawHexapod, at: &Attachment) -> Result<Expanded, Vec<String>> {
    let mut errors = part_problems("hexapod.upper", &raw.upper);
    errors.extend(part_problems("hexapod.lower", &raw.lower));
    let n = raw.base_angles_deg.len();
    if n == 0 || raw.platform_angles_deg.len() != n {
        errors.push(format!(
            "hexapod: base_angles_deg and platform_angles_deg must have the same number (> 0) of \
             legs, got {} and {}",
            n,
            raw.platform_angles_deg.len()
        ));
    }
    let numbers = [
        raw.base_radius,
        raw.base_z,
        raw.platform_radius,
        raw.platform_z,
    ];
    let all_finite = numbers
        .iter()
        .chain(&raw.base_angles_deg)
        .chain(&raw.platform_angles_deg)
        .chain(&raw.stroke)
        .all(|x| x.is_finite());
    if !all_finite {
        errors.push("hexapod: radii, heights, angles and stroke must be finite numbers".into());
    }
    let [min, max] = raw.stroke;
    if !(0.0 < min && min < max) {
        errors.push(format!(
            "hexapod: stroke must be [min, max] with 0 < min < max, got [{min}, {max}]"
        ));
    }
    if !errors.is_empty() {
        return Err(errors);
    }

    let base_points = circle(raw.base_radius, &raw.base_angles_deg, raw.base_z);
    let platform_points = circle(
        raw.platform_radius,
        &raw.platform_angles_deg,
        raw.platform_z,
    );
    let (off_u, off_l) = (raw.upper.com_offset, raw.lower.com_offset);
    let z_base = at.base_frame.a * Vector3::z();
    let part = |name: String, leg: &RawLegPart, position, orientation| Body {
        name,
        mass: leg.mass,
        inertia: Matrix3::from_diagonal(&leg.inertia.into()),
        position,
        orientation,
    };
    let mut bodies = Vec::with_capacity(2 * n);
    let (mut u_joints, mut c_joints, mut s_joints) = (Vec::new(), Vec::new(), Vec::new());
    let mut l_joints = Vec::new();
    let mut actuators = Vec::with_capacity(n);
    let mut legs = Vec::with_capacity(n);
    for (k, (a, b)) in base_points.iter().zip(&platform_points).enumerate() {
        let leg = k + 1;
        let a_w = at.base_frame.point(a);
        let b_w = at.platform_frame.point(b);
        let length = (a_w - b_w).norm();
        if !(min..=max).contains(&length) {
            errors.push(format!(
                "hexapod leg {leg}: nominal length {length:.6} m outside the stroke [{min}, {max}]"
            ));
            continue;
        }
        let d = (a_w - b_w) / length;
        let h1 = z_base.cross(&d);
        if h1.norm() < 1e-9 {
            errors.push(format!(
                "hexapod leg {leg}: leg along the base z axis, no U-joint axis"
            ));
            continue;
        }
        let h1 = h1.normalize();
        let p = z_onto(&d);
        let a_leg = rotation(&p);
        let upper = at.first_body + 2 * k;
        let lower = upper + 1;
        bodies.push(part(format!("upper{leg}"), &raw.upper, a_w - off_u * d, p));
        bodies.push(part(format!("lower{leg}"), &raw.lower, b_w + off_l * d, p));
        let upper_frame = Frame {
            r: a_w - off_u * d,
            a: a_leg,
        };
        let lower_frame = Frame {
            r: b_w + off_l * d,
            a: a_leg,
        };
        let on_axis = |z| Vector3::new(0.0, 0.0, z);
        let joint = |name: String, kind, (body_i, fi), (body_j, fj), geometry: JointGeometry| {
            primitives(kind, &geometry, &fi, &fj).map(|primitives| Joint {
                name,
                kind,
                body_i,
                body_j,
                primitives,
                redundant: Vec::new(),
            })
        };
        let base = (at.base, at.base_frame);
        let up = (BodyRef::Body(upper), upper_frame);
        let low = (BodyRef::Body(lower), lower_frame);
        let platform = (BodyRef::Body(at.platform), at.platform_frame);
        let built = [
            joint(
                format!("U{leg}"),
                JointKind::Universal,
                base,
                up,
                JointGeometry {
                    point_i: *a,
                    point_j: on_axis(off_u),
                    axis_i: Some(at.base_frame.a.transpose() * h1),
                    axis_j: Some(a_leg.transpose() * d.cross(&h1)),
                    length: None,
                },
            ),
            joint(
                format!("C{leg}"),
                JointKind::Cylindrical,
                up,
                low,
                JointGeometry {
                    point_i: Vector3::zeros(),
                    point_j: Vector3::zeros(),
                    axis_i: Some(Vector3::z()),
                    axis_j: Some(Vector3::z()),
                    length: None,
                },
            ),
            joint(
                format!("S{leg}"),
                JointKind::Spherical,
                low,
                platform,
                JointGeometry {
                    point_i: on_axis(-off_l),
                    point_j: *b,
                    axis_i: None,
                    axis_j: None,
                    length: None,
                },
            ),
        ];
        if raw.legs == LegMode::Locked {
            match joint(
                format!("L{leg}"),
                JointKind::Distance,
                up,
                low,
                JointGeometry {
                    point_i: on_axis(off_u),
                    point_j: on_axis(-off_l),
                    axis_i: None,
                    axis_j: None,
                    length: None,
                },
            ) {
                Ok(l) => l_joints.push(l),
                Err(e) => errors.push(e),
            }
        }
        match built {
            [Ok(u), Ok(c), Ok(s)] => {
                u_joints.push(u);
                c_joints.push(c);
                s_joints.push(s);
            }
            // The geometry above always fits the joint types; report rather than panic all the same.
            other => errors.extend(other.into_iter().filter_map(Result::err)),
        }
        actuators.push(Actuator {
            name: format!("leg{leg}"),
            body_i: BodyRef::Body(upper),
            point_i: on_axis(off_u),
            body_j: BodyRef::Body(lower),
            point_j: on_axis(-off_l),
        });
        legs.push((upper, lower));
    }
    if !errors.is_empty() {
        return Err(errors);
    }
    let joints = u_joints
        .into_iter()
        .chain(c_joints)
        .chain(s_joints)
        .chain(l_joints)
        .collect();
    Ok(Expanded {
        bodies,
        joints,
        hexapod: Hexapod {
            base: at.base,
            platform: at.platform,
            base_points,
            platform_points,
            legs,
            actuators: (at.first_actuator..at.first_actuator + n).collect(),
            stroke: raw.stroke,
        },
        actuators,
    })
}
