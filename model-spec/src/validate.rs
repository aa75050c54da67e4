//! Semantic checks: physical plausibility of bodies, and the constraint set at the initial pose
//! (residuals; the rows that depend on others, and the rank of Φ_q, by central finite differences
//! of the constraint residuals — a route independent of both the generator and the reference
//! assembler).

use nalgebra::{DMatrix, Matrix3, SymmetricEigen};

use crate::mechanism::BodyRef;
use crate::residuals::{constraint_residuals, pose, written_residuals};
use crate::scene::Scene;

/// Largest joint residual accepted at the initial pose.
pub const INITIAL_RESIDUAL_TOLERANCE: f64 = 1e-9;
/// Singular values below this times σ_max count as zero in the rank of Φ_q.
pub const RANK_TOLERANCE: f64 = 1e-8;
/// Step of the central differences of Φ.
const FD_STEP: f64 = 1e-6;
/// Shortest spring or actuator accepted at the initial pose, m.
pub const MIN_LINE_LENGTH: f64 = 1e-9;
/// Relative slack of the triangle inequality of the principal moments.
const TRIANGLE_SLACK: f64 = 1e-12;

/// Problems of a body's mass and inertia tensor; `what` names the body in the messages.
pub(crate) fn body_properties(what: &str, mass: f64, inertia: &Matrix3<f64>) -> Vec<String> {
    let mut errors = Vec::new();
    if !mass.is_finite() || !inertia.iter().all(|x| x.is_finite()) {
        errors.push(format!("{what}: mass and inertia must be finite numbers"));
        return errors;
    }
    if mass <= 0.0 {
        errors.push(format!("{what}: mass must be > 0, got {mass}"));
    }
    let scale = inertia.amax();
    let asymmetry = (inertia - inertia.transpose()).amax();
    if asymmetry > 1e-12 * scale {
        errors.push(format!(
            "{what}: inertia matrix must be symmetric, off-diagonal entries differ by {asymmetry}"
        ));
        return errors;
    }
    let mut moments: Vec<f64> = SymmetricEigen::new(*inertia)
        .eigenvalues
        .iter()
        .copied()
        .collect();
    moments.sort_by(f64::total_cmp);
    if moments[0] <= 0.0 {
        errors.push(format!(
            "{what}: inertia must be positive definite, smallest principal moment {}",
            moments[0]
        ));
    } else if moments[0] + moments[1] < moments[2] * (1.0 - TRIANGLE_SLACK) {
        errors.push(format!(
            "{what}: principal moments {:?} violate the triangle inequality ({} + {} < {})",
            moments, moments[0], moments[1], moments[2]
        ));
    }
    errors
}

/// Jacobian of `rows` at `q` by central differences (step [`FD_STEP`]), rows × coordinates.
fn central_differences(rows: impl Fn(&[f64]) -> Vec<f64>, q: &[f64]) -> DMatrix<f64> {
    let mut probe = q.to_vec();
    let mut columns = Vec::with_capacity(q.len());
    for k in 0..q.len() {
        probe[k] = q[k] + FD_STEP;
        let plus = rows(&probe);
        probe[k] = q[k] - FD_STEP;
        let minus = rows(&probe);
        probe[k] = q[k];
        columns.push(nalgebra::DVector::from_iterator(
            plus.len(),
            plus.iter()
                .zip(&minus)
                .map(|(p, m)| (p - m) / (2.0 * FD_STEP)),
        ));
    }
    let rows = columns.first().map_or(0, |c| c.len());
    DMatrix::from_fn(rows, q.len(), |r, c| columns[c][r])
}

/// Φ_q at `q` by central differences of [`constraint_residuals`] (step 1e-6), rows × coordinates.
pub fn finite_difference_jacobian(scene: &Scene, q: &[f64]) -> DMatrix<f64> {
    central_differences(|q| constraint_residuals(scene, q), q)
}

/// Singular values of `jac` (all `rows` of them: zero columns pad a wide matrix to square) and
/// its left singular vectors.
fn left_singular(jac: &DMatrix<f64>) -> (Vec<f64>, DMatrix<f64>) {
    let rows = jac.nrows();
    if jac.is_empty() {
        // no rows or no coordinates (a scene without joints or bodies): nothing to decompose
        return (Vec::new(), DMatrix::zeros(rows, rows));
    }
    let mut padded = DMatrix::zeros(rows, jac.ncols().max(rows));
    padded.columns_mut(0, jac.ncols()).copy_from(jac);
    let svd = padded.svd(true, false);
    let u = svd.u.unwrap_or_else(|| DMatrix::zeros(rows, rows));
    (svd.singular_values.iter().copied().collect(), u)
}

/// Rank of Φ_q at the initial pose (singular values above `RANK_TOLERANCE · σ_max`; redundant
/// rows are not rows of Φ, so a valid scene has full rank).
pub fn initial_rank(scene: &Scene) -> usize {
    let jac = finite_difference_jacobian(scene, &scene.initial_coordinates());
    let (sigma, _) = left_singular(&jac);
    let sigma_max = sigma.iter().copied().fold(0.0, f64::max);
    sigma
        .iter()
        .filter(|&&s| s > RANK_TOLERANCE * sigma_max)
        .count()
}

/// Joints violated at the initial pose, as messages (every written row counts, redundant or not).
pub(crate) fn initial_pose(scene: &Scene) -> Vec<String> {
    let phi = written_residuals(scene, &scene.initial_coordinates());
    let mut errors = Vec::new();
    let mut row = 0;
    for joint in &scene.joints {
        let n = joint.written_equations();
        let worst = phi[row..row + n].iter().map(|x| x.abs()).fold(0.0, |m, x| {
            if x.is_nan() || x > m {
                x
            } else {
                m
            }
        });
        if worst.is_nan() || worst > INITIAL_RESIDUAL_TOLERANCE {
            errors.push(format!(
                "joint \"{}\": violated at the initial pose, residual {worst:.3e} (> {INITIAL_RESIDUAL_TOLERANCE:e})",
                joint.name
            ));
        }
        row += n;
    }
    errors
}

/// Springs and actuators whose two points coincide at the initial pose: their direction, and so
/// their force, is undefined there (the generated code would divide by their zero length).
pub(crate) fn zero_lengths(scene: &Scene) -> Vec<String> {
    let q = scene.initial_coordinates();
    let point = |body: BodyRef, s: &nalgebra::Vector3<f64>| {
        let (r, a) = pose(&q, body);
        r + a * s
    };
    let springs = scene.springs.iter().map(|s| {
        (
            "spring",
            &s.name,
            (s.body_i, &s.point_i),
            (s.body_j, &s.point_j),
        )
    });
    let actuators = scene.actuators.iter().map(|a| {
        (
            "actuator",
            &a.name,
            (a.body_i, &a.point_i),
            (a.body_j, &a.point_j),
        )
    });
    springs
        .chain(actuators)
        .filter_map(|(kind, name, (bi, pi), (bj, pj))| {
            let length = (point(bi, pi) - point(bj, pj)).norm();
            (length.is_nan() || length <= MIN_LINE_LENGTH).then(|| {
                format!(
                    "{kind} \"{name}\": its two points coincide at the initial pose (length \
                     {length:.3e} m ≤ {MIN_LINE_LENGTH:e} m), so its direction and force are \
                     undefined; move one of its points"
                )
            })
        })
        .collect()
}

/// A written row that a joint's others and the rows before them already imply is redundant when
/// what is left of it after the projection on those rows is below this fraction of its norm (the
/// central differences are good to about 1e-10 relative; an independent row of a pose far from a
/// singular configuration keeps a fraction of order 1).
pub const REDUNDANCY_TOLERANCE: f64 = 1e-6;

/// The written joint rows that depend on the rows before them at the initial pose, as `(joint,
/// row)` pairs ([`crate::Joint::redundant`]): a rank-revealing Gram–Schmidt factorization (with
/// re-orthogonalization) of the rows of Φ_q, by central differences, taken in the order
/// normalizations first, then the joints' written rows in spec order — so that a later joint's row
/// is the one removed, and the normalizations never are. The kept rows must then have full rank
/// by the singular values too; otherwise the pose is too close to a singular configuration to tell
/// which rows depend on which, and the message says so, naming the joints of the smallest singular
/// value.
pub fn redundant_rows(scene: &Scene) -> Result<Vec<(usize, usize)>, String> {
    let q = scene.initial_coordinates();
    let jac = central_differences(|q| written_residuals(scene, q), &q);
    let joint_rows = jac.nrows() - scene.bodies.len();
    // (joint, row) of each written joint row
    let owners: Vec<(usize, usize)> = scene
        .joints
        .iter()
        .enumerate()
        .flat_map(|(j, joint)| (0..joint.written_equations()).map(move |r| (j, r)))
        .collect();
    let order = (joint_rows..jac.nrows()).chain(0..joint_rows);
    let mut basis: Vec<nalgebra::RowDVector<f64>> = Vec::new();
    let mut kept = Vec::new();
    let mut redundant = Vec::new();
    for r in order {
        let row = jac.row(r).into_owned();
        let norm = row.norm();
        let mut rest = row.clone();
        for _ in 0..2 {
            for b in &basis {
                let along = rest.dot(b);
                rest -= b * along;
            }
        }
        if norm > 0.0 && rest.norm() > REDUNDANCY_TOLERANCE * norm {
            basis.push(rest.normalize());
            kept.push(r);
        } else if r < joint_rows {
            redundant.push(owners[r]);
        } else {
            return Err(format!(
                "the normalization of body \"{}\" depends on the joint rows at the initial pose",
                scene.bodies[r - joint_rows].name
            ));
        }
    }
    kept.sort_unstable();
    let kept_jac = jac.select_rows(kept.iter());
    let (sigma, u) = left_singular(&kept_jac);
    let sigma_max = sigma.iter().copied().fold(0.0, f64::max);
    if let Some((k, &smallest)) = sigma
        .iter()
        .enumerate()
        .rfind(|(_, &s)| s <= RANK_TOLERANCE * sigma_max)
    {
        let mut joints: Vec<&str> = Vec::new();
        for (i, &r) in kept.iter().enumerate() {
            if u[(i, k)].abs() > 1e-3 && r < joint_rows {
                let name = scene.joints[owners[r].0].name.as_str();
                if !joints.contains(&name) {
                    joints.push(name);
                }
            }
        }
        return Err(format!(
            "constraints are nearly dependent at the initial pose (a singular configuration?): \
             smallest singular value {smallest:.3e} of {sigma_max:.3e} among the rows kept after \
             removing the redundant ones; joints involved: {}",
            joints.join(", ")
        ));
    }
    redundant.sort_unstable();
    Ok(redundant)
}
