//! Static actuator forces: the forces `u` that hold a scene at rest at a given pose. At rest
//! (`q̇ = 0`) the accelerations of Eq. (3) are affine in `u` (the velocity terms and γ vanish, `Q` is
//! affine in `u`), `q̈(u) = q̈(0) + B u`; `B` is built column by column from unit actuator forces and
//! `u` minimizes the weighted accelerations in the least-squares sense (SVD, minimum norm when the
//! actuators are redundant).
//!
//! Weighting: per body, the centre-of-mass acceleration `r̈` (m/s²) and the body-frame angular
//! acceleration `ω̇′ = 2 G p̈` (rad/s², exact at rest and for unit `p`) with equal weights, i.e. an
//! angular acceleration counts as the linear acceleration of a point 1 m from the centre of mass.
//! Euler-parameter rows are never compared directly (their `p`-component is the normalization's).
//!
//! [`HeldStatics`] is the feedforward of the controller: the static forces of a hexapod's legs for
//! a platform at its ideal pose and a base held at a given pose.

use model_spec::kinematics::g_matrix;
use nalgebra::{DMatrix, DVector};

use model_spec::{BodyRef, Hexapod, Scene};
use nalgebra::Vector3;

use crate::forces::{add_point_force, add_torque};
use crate::model::check_size;
use crate::model::{Model, ModelError};
use crate::state::{body_parameters, body_position, Pose};

/// The result of [`static_actuator_forces`].
#[derive(Clone, Debug, PartialEq)]
pub struct StaticSolution {
    /// Actuator forces `u`, N, in actuator order (positive pushes the points apart).
    pub forces: Vec<f64>,
    /// Largest remaining acceleration component with these forces: m/s² for centres of mass,
    /// rad/s² for body angular accelerations (0 when the pose is a reachable equilibrium).
    pub residual: f64,
    /// The accelerations `q̈` (n entries) at rest with these forces.
    pub accelerations: Vec<f64>,
    /// The multipliers `λ, λᵖ` (m entries) at rest with these forces (for the joint reactions).
    pub multipliers: Vec<f64>,
}

/// Accelerations and multipliers at rest at `q` with actuator forces `u` and the generalized forces
/// `extra` (n entries, or empty for none) added.
fn at_rest<M: Model + ?Sized>(
    model: &M,
    q: &[f64],
    t: f64,
    u: &[f64],
    extra: &[f64],
) -> Result<(Vec<f64>, Vec<f64>), ModelError> {
    let layout = model.layout();
    let (n, m) = (layout.coordinates(), layout.constraints());
    let rest = vec![0.0; n];
    let mut forces = vec![0.0; n];
    model.applied_forces(q, &rest, t, u, &mut forces);
    for (f, e) in forces.iter_mut().zip(extra) {
        *f += e;
    }
    let (mut qdd, mut lambda) = (vec![0.0; n], vec![0.0; m]);
    model.accelerations(q, &rest, t, &forces, &mut qdd, &mut lambda)?;
    Ok((qdd, lambda))
}

/// Per body `[r̈; ω̇′ = 2 G p̈]`: the accelerations the static solve weighs (6 per body).
fn weighted(q: &[f64], qdd: &[f64]) -> DVector<f64> {
    let bodies = q.len() / 7;
    let mut out = DVector::zeros(6 * bodies);
    for k in 0..bodies {
        let angular = 2.0 * g_matrix(&body_parameters(q, k)) * body_parameters(qdd, k);
        out.fixed_rows_mut::<3>(6 * k)
            .copy_from(&body_position(qdd, k));
        out.fixed_rows_mut::<3>(6 * k + 3).copy_from(&angular);
    }
    out
}

/// The generalized force of the unit wrench component `j` of the held bodies: body `held[j / 6]`,
/// a world force along axis `j % 6` (0–2) or a world torque about axis `j % 6 − 3` (3–5).
fn unit_wrench(q: &[f64], held: &[usize], j: usize, out: &mut [f64]) {
    let body = BodyRef::Body(held[j / 6]);
    let axis = j % 6;
    if axis < 3 {
        add_point_force(q, body, &Vector3::zeros(), &Vector3::ith(axis, 1.0), out);
    } else {
        add_torque(q, body, &Vector3::ith(axis - 3, 1.0), out);
    }
}

/// Moves the bodies not marked in `fixed` (one flag per moving body) so that `Φ(q, t) = 0`, keeping
/// the marked ones where they are: Gauss–Newton with minimum-norm steps on the free coordinates,
/// over the constraint rows that involve them, to `max |Φ| ≤ 1e-12` (at most 30 iterations;
/// redundant free directions, such as a leg part's spin, do not move). E.g. the leg parts of a
/// hexapod assembled between a base and a platform at given poses. Returns the iterations used.
pub fn assemble<M: Model + ?Sized>(
    model: &M,
    q: &mut [f64],
    t: f64,
    fixed: &[bool],
) -> Result<usize, ModelError> {
    const TOLERANCE: f64 = 1e-12;
    let layout = model.layout();
    let (n, m) = (layout.coordinates(), layout.constraints());
    check_size("q", q.len(), n)?;
    check_size("fixed body flags", fixed.len(), layout.bodies())?;
    let columns: Vec<usize> = (0..n).filter(|&c| !fixed[c / 7]).collect();
    let mut involved = vec![false; m];
    for &(r, c) in model.jacobian_pattern() {
        involved[r] |= !fixed[c / 7];
    }
    let rows: Vec<usize> = (0..m).filter(|&r| involved[r]).collect();
    let mut phi = vec![0.0; m];
    for iteration in 0..=30 {
        model.constraints(q, t, &mut phi);
        let residual = rows.iter().map(|&r| phi[r].abs()).fold(0.0, f64::max);
        if residual <= TOLERANCE {
            return Ok(iteration);
        }
        let jac = model.jacobian_dense(q, t);
        let j = DMatrix::from_fn(rows.len(), columns.len(), |r, c| jac[(rows[r], columns[c])]);
        let rhs = DVector::from_fn(rows.len(), |r, _| phi[rows[r]]);
        let normal = &j * j.transpose();
        let y = normal
            .lu()
            .solve(&rhs)
            .ok_or_else(|| ModelError::Singular {
                t,
                detail: "assembling the free bodies: the constraint rows are dependent".to_string(),
            })?;
        let step = j.transpose() * y;
        for (k, &c) in columns.iter().enumerate() {
            q[c] -= step[k];
        }
    }
    Err(ModelError::Singular {
        t,
        detail:
            "assembling the free bodies: Gauss–Newton did not reach |Φ| ≤ 1e-12 in 30 iterations"
                .to_string(),
    })
}

/// The actuator forces that hold the scene of `model` at rest at `q` (time `t`), in the least-squares
/// sense of the module documentation.
pub fn static_actuator_forces<M: Model + ?Sized>(
    model: &M,
    q: &[f64],
    t: f64,
) -> Result<StaticSolution, ModelError> {
    static_actuator_forces_held(model, q, t, &[])
}

/// As [`static_actuator_forces`], with the bodies `held` (indices of moving bodies) held in place:
/// each gets an unknown world force at its centre of mass and an unknown world torque (6 more
/// unknowns per body, solved for with `u`), so their own balance does not weigh on `u`. E.g. the
/// feedforward of the platform for a base at a pose where the cables and the wind do not hold it.
/// An index outside the bodies is a [`ModelError::Size`].
pub fn static_actuator_forces_held<M: Model + ?Sized>(
    model: &M,
    q: &[f64],
    t: f64,
    held: &[usize],
) -> Result<StaticSolution, ModelError> {
    let layout = model.layout();
    let n = layout.coordinates();
    check_size("q", q.len(), n)?;
    if let Some(&k) = held.iter().find(|&&k| k >= layout.bodies()) {
        return Err(ModelError::Size {
            what: "held body index",
            got: k,
            expected: layout.bodies(),
        });
    }
    let actuators = layout.actuators();
    let unknowns = actuators + 6 * held.len();
    let mut u = vec![0.0; actuators];
    let free = weighted(q, &at_rest(model, q, t, &u, &[])?.0);
    let mut forces = vec![0.0; actuators];
    let mut hold = vec![0.0; n];
    if unknowns > 0 {
        let mut response = DMatrix::zeros(free.len(), unknowns);
        for k in 0..unknowns {
            let mut extra = vec![0.0; n];
            if k < actuators {
                u[k] = 1.0;
            } else {
                unit_wrench(q, held, k - actuators, &mut extra);
            }
            let column = weighted(q, &at_rest(model, q, t, &u, &extra)?.0) - &free;
            response.set_column(k, &column);
            if k < actuators {
                u[k] = 0.0;
            }
        }
        let svd = response.svd(true, true);
        let tolerance = svd.singular_values.max() * 1e-12;
        let solution = svd
            .solve(&(-&free), tolerance)
            .map_err(|e| ModelError::Singular {
                t,
                detail: format!("least squares for the static actuator forces: {e}"),
            })?;
        forces.copy_from_slice(&solution.as_slice()[..actuators]);
        for j in 0..6 * held.len() {
            let mut extra = vec![0.0; n];
            unit_wrench(q, held, j, &mut extra);
            for (h, e) in hold.iter_mut().zip(&extra) {
                *h += solution[actuators + j] * e;
            }
        }
    }
    let (accelerations, multipliers) = at_rest(model, q, t, &forces, &hold)?;
    let residual = weighted(q, &accelerations).amax();
    Ok(StaticSolution {
        forces,
        residual,
        accelerations,
        multipliers,
    })
}

/// The static actuator forces of a hexapod's platform at a fixed ideal pose, with the base held at a
/// given pose and the leg parts assembled between the two: for base and platform at their poses,
/// [`assemble`] moves the leg parts onto the joints, then [`static_actuator_forces_held`] solves for
/// the leg forces with the base held. The controller's feedforward (`crate::sim::experiment`).
pub struct HeldStatics<'m> {
    model: &'m dyn Model,
    /// Coordinates of the last solve (the next assembly starts from them).
    q: Vec<f64>,
    fixed: Vec<bool>,
    held: Vec<usize>,
    base: BodyRef,
    platform: usize,
    ideal_platform: Pose,
    actuators: Vec<usize>,
}

impl<'m> HeldStatics<'m> {
    /// For `scene`'s hexapod on `model`, the platform's ideal pose `ideal_platform`.
    pub fn new(
        model: &'m dyn Model,
        scene: &Scene,
        hexapod: &Hexapod,
        ideal_platform: Pose,
    ) -> Self {
        let mut fixed = vec![false; scene.bodies.len()];
        fixed[hexapod.platform] = true;
        let held = match hexapod.base {
            BodyRef::Body(k) => {
                fixed[k] = true;
                vec![k]
            }
            BodyRef::Ground => Vec::new(),
        };
        // bodies that are neither the base, the platform nor a leg part stay where they are
        for (k, f) in fixed.iter_mut().enumerate() {
            *f |= !hexapod.legs.iter().any(|&(u, l)| u == k || l == k);
        }
        HeldStatics {
            model,
            q: scene.initial_coordinates(),
            fixed,
            held,
            base: hexapod.base,
            platform: hexapod.platform,
            ideal_platform,
            actuators: hexapod.actuators.clone(),
        }
    }

    /// The forces (N, one per leg in leg order) for the base at `base`.
    pub fn forces(&mut self, base: &Pose, out: &mut [f64]) -> Result<(), ModelError> {
        if let BodyRef::Body(k) = self.base {
            base.write_into(&mut self.q, k);
        }
        self.ideal_platform.write_into(&mut self.q, self.platform);
        assemble(self.model, &mut self.q, 0.0, &self.fixed)?;
        let solution = static_actuator_forces_held(self.model, &self.q, 0.0, &self.held)?;
        for (o, &a) in out.iter_mut().zip(&self.actuators) {
            *o = solution.forces[a];
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reactions::joint_reactions;
    use crate::reference::ReferenceModel;
    use crate::test_scenes::{body, joint, local_point, scene, TestJoint};
    use model_spec::{Actuator, BodyRef, JointKind, Scene};
    use nalgebra::{Vector3, Vector4};

    /// A 2 kg body at the origin on a rail along `rail`, with one actuator from the ground point
    /// `anchor` to the body's centre of mass.
    fn held_slider(rail: Vector3<f64>, anchor: Vector3<f64>) -> Scene {
        let bodies = vec![body(
            "b",
            2.0,
            Vector3::zeros(),
            Vector4::new(1.0, 0.0, 0.0, 0.0),
        )];
        let rail = joint(
            &bodies,
            "rail",
            TestJoint::Kind(JointKind::Translational),
            BodyRef::Ground,
            BodyRef::Body(0),
            Vector3::zeros(),
            rail,
        );
        let mut s = scene(bodies, vec![rail]);
        s.actuators.push(Actuator {
            name: "jack".to_string(),
            body_i: BodyRef::Body(0),
            point_i: Vector3::zeros(),
            body_j: BodyRef::Ground,
            point_j: anchor,
        });
        s
    }

    #[test]
    fn a_jack_under_a_vertical_slider_carries_its_weight() {
        let s = held_slider(Vector3::z(), Vector3::new(0.0, 0.0, -1.5));
        let model = ReferenceModel::new(&s);
        let solution = static_actuator_forces(&model, &s.initial_coordinates(), 0.0).unwrap();
        assert!(
            (solution.forces[0] - 2.0 * 9.81).abs() < 1e-9,
            "{:?}",
            solution.forces
        );
        assert!(solution.residual < 1e-9, "{}", solution.residual);
        assert!(solution.accelerations.iter().all(|a| a.abs() < 1e-9));
    }

    #[test]
    fn a_horizontal_jack_cannot_hold_a_vertical_slider() {
        let s = held_slider(Vector3::z(), Vector3::new(-1.5, 0.0, 0.0));
        let model = ReferenceModel::new(&s);
        let solution = static_actuator_forces(&model, &s.initial_coordinates(), 0.0).unwrap();
        assert!(
            (solution.residual - 9.81).abs() < 1e-9,
            "{}",
            solution.residual
        );
        assert!(solution.forces[0].abs() < 1e-9, "{:?}", solution.forces);
    }

    #[test]
    fn a_jack_at_twice_the_lever_arm_carries_half_the_weight_and_the_hinge_the_rest() {
        // A 3 kg bar hinged about the world y axis at the origin, centre of mass at x = 1 m, held by
        // a vertical jack at x = 2 m: u = m g / 2, and the hinge carries m g / 2 as well.
        let bodies = vec![body(
            "bar",
            3.0,
            Vector3::x(),
            Vector4::new(1.0, 0.0, 0.0, 0.0),
        )];
        let hinge = joint(
            &bodies,
            "hinge",
            TestJoint::Kind(JointKind::Revolute),
            BodyRef::Ground,
            BodyRef::Body(0),
            Vector3::zeros(),
            Vector3::y(),
        );
        let tip = local_point(&bodies, BodyRef::Body(0), &Vector3::new(2.0, 0.0, 0.0));
        let mut s = scene(bodies, vec![hinge]);
        s.actuators.push(Actuator {
            name: "jack".to_string(),
            body_i: BodyRef::Body(0),
            point_i: tip,
            body_j: BodyRef::Ground,
            point_j: Vector3::new(2.0, 0.0, -1.0),
        });
        let model = ReferenceModel::new(&s);
        let q = s.initial_coordinates();
        let solution = static_actuator_forces(&model, &q, 0.0).unwrap();
        let half_weight = 0.5 * 3.0 * 9.81;
        assert!(
            (solution.forces[0] - half_weight).abs() < 1e-9,
            "{:?}",
            solution.forces
        );
        assert!(solution.residual < 1e-9, "{}", solution.residual);
        let reaction = &joint_reactions(&model, &s, &q, 0.0, &solution.multipliers).unwrap()[0];
        let expected = Vector3::new(0.0, 0.0, half_weight);
        assert!((Vector3::from(reaction.force_j) - expected).norm() < 1e-9);
    }

    #[test]
    fn without_actuators_the_residual_is_the_free_acceleration() {
        // A pendulum released at 0.3 rad: the largest weighted acceleration is its angular one
        // (the centre of mass is 0.5 m from the pivot).
        let (model, q, _) = crate::test_scenes::pendulum(0.3, 0.0);
        let solution = static_actuator_forces(&model, &q, 0.0).unwrap();
        let alpha = 3.0 * 9.81 * 0.5 * 0.3_f64.sin() / (0.2 + 3.0 * 0.25);
        assert!(solution.forces.is_empty());
        assert!(
            (solution.residual - alpha).abs() < 1e-10,
            "{} vs {alpha}",
            solution.residual
        );
    }

    #[test]
    fn fast_cabin_legs_hold_the_platform_with_equal_pulls() {
        // docs/plant.md: at the initial pose the cables hold the base and the six legs the platform, all
        // six with the same force (the layout's 3-fold symmetry), about −8.9 kN (pulling).
        let s = crate::test_scenes::fast_cabin();
        let model = ReferenceModel::new(&s);
        let solution = static_actuator_forces(&model, &s.initial_coordinates(), 0.0).unwrap();
        let mean = solution.forces.iter().sum::<f64>() / 6.0;
        eprintln!(
            "fast-cabin static leg forces {:?} N, residual {:e}",
            solution.forces, solution.residual
        );
        assert!(solution
            .forces
            .iter()
            .all(|f| (f - mean).abs() < 1e-6 * mean.abs()));
        assert!((-9_300.0..-8_500.0).contains(&mean), "{mean}");
        assert!(solution.residual < 1e-6, "{}", solution.residual);
    }

    #[test]
    fn holding_the_balanced_base_gives_the_same_leg_forces() {
        // at the initial pose the cables hold the base: holding it must give the same leg forces
        let s = crate::test_scenes::fast_cabin();
        let model = ReferenceModel::new(&s);
        let q = s.initial_coordinates();
        let free = static_actuator_forces(&model, &q, 0.0).unwrap();
        let held = static_actuator_forces_held(&model, &q, 0.0, &[0]).unwrap();
        for (a, b) in free.forces.iter().zip(&held.forces) {
            assert!((a - b).abs() < 1e-6 * a.abs(), "{a} vs {b}");
        }
        assert!(held.residual < 1e-6, "{}", held.residual);
        // an index outside the bodies is reported
        assert!(static_actuator_forces_held(&model, &q, 0.0, &[99]).is_err());
    }

    #[test]
    fn assemble_moves_the_legs_to_a_shifted_base_and_keeps_the_fixed_bodies() {
        let s = crate::test_scenes::fast_cabin();
        let model = ReferenceModel::new(&s);
        let mut q = s.initial_coordinates();
        q[0] += 0.2; // the base 0.2 m along x, the platform where it was
        let before = q.clone();
        let mut fixed = vec![false; s.bodies.len()];
        fixed[0] = true;
        fixed[1] = true;
        let iterations = assemble(&model, &mut q, 0.0, &fixed).unwrap();
        let mut phi = vec![0.0; model.layout().constraints()];
        model.constraints(&q, 0.0, &mut phi);
        let residual = phi.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        assert!(
            residual <= 1e-12,
            "{residual:e} after {iterations} iterations"
        );
        assert!(iterations > 0);
        assert_eq!(&q[..14], &before[..14], "base and platform untouched");
        // and with the base held there, the legs still hold the platform (a residual of 0)
        let held = static_actuator_forces_held(&model, &q, 0.0, &[0]).unwrap();
        assert!(held.residual < 1e-6, "{}", held.residual);
    }
}
