//! Semantic checks: physical plausibility of bodies, and the constraint set at the initial pose
//! (residuals, and the rank of Φ_q by central finite differences of [`constraint_residuals`] — a
//! route independent of both the generator and the reference assembler).

use nalgebra::{DMatrix, Matrix3, SymmetricEigen};

use crate::mechanism::BodyRef;
use crate::residuals::{constraint_residuals, pose};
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

/// Φ_q at `q` by central differences of [`constraint_residuals`] (step 1e-6), rows × coordinates.
pub fn finite_difference_jacobian(scene: &Scene, q: &[f64]) -> DMatrix<f64> {
    let rows = scene.constraint_equations();
    let mut jac = DMatrix::zeros(rows, q.len());
    let mut probe = q.to_vec();
    for k in 0..q.len() {
        probe[k] = q[k] + FD_STEP;
        let plus = constraint_residuals(scene, &probe);
        probe[k] = q[k] - FD_STEP;
        let minus = constraint_residuals(scene, &probe);
        probe[k] = q[k];
        for r in 0..rows {
            jac[(r, k)] = (plus[r] - minus[r]) / (2.0 * FD_STEP);
        }
    }
    jac
}

/// Rank of Φ_q at the initial pose and the row-space null vectors (left singular vectors of the
/// singular values below `RANK_TOLERANCE · σ_max`), each as its nonzero rows.
pub fn initial_rank(scene: &Scene) -> (usize, Vec<Vec<usize>>) {
    let jac = finite_difference_jacobian(scene, &scene.initial_coordinates());
    let rows = jac.nrows();
    // Zero columns up to a square shape keep the left singular vectors and give all `rows` of them.
    let mut padded = DMatrix::zeros(rows, jac.ncols().max(rows));
    padded.columns_mut(0, jac.ncols()).copy_from(&jac);
    let svd = padded.svd(true, false);
    let Some(u) = svd.u else {
        return (0, Vec::new());
    };
    let sigma_max = svd.singular_values.max();
    let mut rank = 0;
    let mut null_rows = Vec::new();
    for (k, &s) in svd.singular_values.iter().enumerate() {
        if s > RANK_TOLERANCE * sigma_max {
            rank += 1;
        } else {
            let col = u.column(k);
            null_rows.push((0..rows).filter(|&r| col[r].abs() > 1e-3).collect());
        }
    }
    (rank, null_rows)
}

/// Joints violated at the initial pose, and a rank-deficient constraint set, as messages.
pub(crate) fn initial_pose(scene: &Scene) -> Vec<String> {
    let mut errors = Vec::new();
    let phi = constraint_residuals(scene, &scene.initial_coordinates());
    let mut row = 0;
    let mut row_owner = Vec::with_capacity(phi.len());
    for joint in &scene.joints {
        let n = joint.equations();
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
        row_owner.extend(std::iter::repeat_n(format!("joint \"{}\"", joint.name), n));
        row += n;
    }
    row_owner.extend(
        scene
            .bodies
            .iter()
            .map(|b| format!("normalization of body \"{}\"", b.name)),
    );
    if !errors.is_empty() {
        return errors;
    }
    let (rank, null_rows) = initial_rank(scene);
    if rank < phi.len() {
        let mut involved: Vec<&str> = Vec::new();
        for r in null_rows.iter().flatten() {
            if !involved.contains(&row_owner[*r].as_str()) {
                involved.push(&row_owner[*r]);
            }
        }
        errors.push(format!(
            "constraints are redundant at the initial pose: rank {rank} of {} equations \
             (singular values below {RANK_TOLERANCE:e} σ_max); the dependent rows belong to {}",
            phi.len(),
            involved.join(", ")
        ));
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
            (!(length > MIN_LINE_LENGTH)).then(|| {
                format!(
                    "{kind} \"{name}\": its two points coincide at the initial pose (length \
                     {length:.3e} m ≤ {MIN_LINE_LENGTH:e} m), so its direction and force are \
                     undefined; move one of its points"
                )
            })
        })
        .collect()
}
