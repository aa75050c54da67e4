//! The independent coordinates the linear models are written in, and their chart.
//!
//! **Which.** Each moving body offers six candidates, in spec order: the displacements of its
//! centre of mass along the world axes (`body.x`, `body.y`, `body.z`, m) and its small rotations
//! about its own axes at the operating point (`body.rx`, `body.ry`, `body.rz`, rad; for a unit `p`
//! the rotation about the body's axes is `2 G(p₀) δp`). Going through them in order, a candidate is
//! kept when it is independent, on the constraint manifold, of the constraints and of the
//! candidates kept so far (its part outside their row space is at least 1e-6 of its norm). For a
//! hexapod scene that keeps the base's six pose coordinates, the platform's six, and `lowerI.rz`,
//! the spin of each lower leg part about its own axis; every upper part and the lower parts'
//! other motions follow from the constraints. With the selection rows `S` (one per kept
//! coordinate), `z = S (q − q₀)`.
//!
//! **Why.** The alternatives are an orthonormal basis of the null space of Φ_q (its coordinates
//! mix every body and have no names) and the partition's independent coordinates (chosen by
//! pivoting: Euler parameters of some leg parts, which change with the pivots). These coordinates
//! are the outputs themselves (the base's and platform's poses), have units (m, rad), make the
//! modes readable (a mode's shape is its pose increments), and name the idle freedoms (the leg
//! spins) as such. They describe the mechanism wherever `[Φ_q; S]` is regular — for a hexapod,
//! wherever its leg Jacobian is.
//!
//! **The chart.** `q(z)` solves `Φ(q) = 0`, `S (q − q₀) = z` by Newton's method on
//! `[Φ_q(q); S]` (every constraint holds to round-off, so central differences of the nonlinear
//! evaluation in `z` see the constraints' curvature); velocities `q̇ = [Φ_q(q); S]⁻¹ [0; ż]`, so
//! that `ż = S q̇` and `z̈ = S q̈`.

use model_spec::kinematics::g_matrix;
use nalgebra::{DMatrix, DVector};

use super::LinearError;
use crate::model::Model;
use crate::state::body_parameters;

/// A kept candidate is independent to at least this fraction of its norm.
const INDEPENDENCE: f64 = 1e-6;
/// Newton iterations of the chart before [`LinearError::NoConvergence`].
const MAX_NEWTON: usize = 30;

/// The independent coordinates of a mechanism about an operating point (module documentation).
#[derive(Clone, Debug)]
pub struct Coordinates {
    q0: Vec<f64>,
    names: Vec<String>,
    /// Which candidate each coordinate is: `(body, axis)`, axis 0–2 translation, 3–5 rotation.
    kinds: Vec<(usize, usize)>,
    /// The selection rows, one per coordinate (`dof × n`).
    selection: DMatrix<f64>,
}

/// The candidate row of `body`'s `axis` (0–2: world translation, 3–5: rotation about the body's
/// own axis at `q0`), length `n`.
fn candidate(q0: &[f64], body: usize, axis: usize) -> DVector<f64> {
    let mut row = DVector::zeros(q0.len());
    if axis < 3 {
        row[7 * body + axis] = 1.0;
    } else {
        let g = 2.0 * g_matrix(&body_parameters(q0, body));
        for c in 0..4 {
            row[7 * body + 3 + c] = g[(axis - 3, c)];
        }
    }
    row
}

impl Coordinates {
    /// Chooses the coordinates of `model` at `q0` (time `t`), as the module documentation says.
    /// Fails when fewer coordinates are found than the mechanism has freedoms (`n − rank Φ_q`).
    pub fn choose<M: Model + ?Sized>(model: &M, q0: &[f64], t: f64) -> Result<Self, LinearError> {
        let layout = model.layout();
        let jac = model.jacobian_dense(q0, t);
        let svd = jac.svd(false, true);
        let v_t = svd
            .v_t
            .ok_or_else(|| LinearError::Singular("SVD of Φ_q failed".into()))?;
        let largest = svd.singular_values.max();
        let tolerance = jac_tolerance(largest, layout.constraints(), layout.coordinates());
        let mut basis: Vec<DVector<f64>> = (0..svd.singular_values.len())
            .filter(|&k| svd.singular_values[k] > tolerance)
            .map(|k| v_t.row(k).transpose())
            .collect();
        let dof = layout.coordinates() - basis.len();
        const AXES: [&str; 6] = ["x", "y", "z", "rx", "ry", "rz"];
        let (mut names, mut kinds, mut rows) = (Vec::new(), Vec::new(), Vec::new());
        'bodies: for (body, name) in layout.body_names.iter().enumerate() {
            for (axis, label) in AXES.iter().enumerate() {
                if names.len() == dof {
                    break 'bodies;
                }
                let row = candidate(q0, body, axis);
                let mut rest = row.clone();
                for _ in 0..2 {
                    for b in &basis {
                        rest -= b * b.dot(&rest);
                    }
                }
                if rest.norm() > INDEPENDENCE * row.norm() {
                    basis.push(rest.normalize());
                    names.push(format!("{name}.{label}"));
                    kinds.push((body, axis));
                    rows.push(row.transpose());
                }
            }
        }
        if names.len() < dof {
            return Err(LinearError::Singular(format!(
                "only {} independent coordinates found for {dof} degrees of freedom",
                names.len()
            )));
        }
        Ok(Coordinates {
            q0: q0.to_vec(),
            names,
            kinds,
            selection: DMatrix::from_rows(&rows),
        })
    }

    /// Number of coordinates (the mechanism's degrees of freedom).
    pub fn dof(&self) -> usize {
        self.names.len()
    }

    /// Names of the coordinates: `base.x`, …, `base.rz`, …, `lower1.rz`, ….
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// Per coordinate `(body, axis)`: the body's index and 0–2 for a translation along the world
    /// axes, 3–5 for a rotation about the body's own axes.
    pub fn kinds(&self) -> &[(usize, usize)] {
        &self.kinds
    }

    /// The operating point `q₀` (z = 0).
    pub fn origin(&self) -> &[f64] {
        &self.q0
    }

    /// The selection rows `S` (`dof × n`).
    pub fn selection(&self) -> &DMatrix<f64> {
        &self.selection
    }

    /// `[Φ_q(q); S]`, the `n × n` matrix of the chart.
    fn chart_matrix<M: Model + ?Sized>(&self, model: &M, q: &[f64]) -> DMatrix<f64> {
        let jac = model.jacobian_dense(q, 0.0);
        let (m, n) = jac.shape();
        let mut full = DMatrix::zeros(n, n);
        full.view_mut((0, 0), (m, n)).copy_from(&jac);
        full.view_mut((m, 0), (self.dof(), n))
            .copy_from(&self.selection);
        full
    }

    /// The coordinates `q(z)` (n entries into `q`): Newton's method from `q₀` to round-off.
    pub fn position<M: Model + ?Sized>(
        &self,
        model: &M,
        z: &[f64],
        q: &mut [f64],
    ) -> Result<(), LinearError> {
        let n = self.q0.len();
        let m = n - self.dof();
        q.copy_from_slice(&self.q0);
        let z = DVector::from_column_slice(z);
        let mut phi = vec![0.0; m];
        let mut last = f64::INFINITY;
        for iteration in 0..MAX_NEWTON {
            model.constraints(q, 0.0, &mut phi);
            let offset = &self.selection
                * (DVector::from_column_slice(q) - DVector::from_column_slice(&self.q0))
                - &z;
            let residual = phi
                .iter()
                .chain(offset.iter())
                .fold(0.0_f64, |a, v| a.max(v.abs()));
            let scale = 1.0 + q.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
            if residual <= 4.0 * f64::EPSILON * scale || (iteration > 2 && residual >= last) {
                return Ok(());
            }
            last = residual;
            let rhs = DVector::from_iterator(n, phi.iter().copied().chain(offset.iter().copied()));
            let step = self
                .chart_matrix(model, q)
                .lu()
                .solve(&rhs)
                .ok_or_else(singular_chart)?;
            for (qi, s) in q.iter_mut().zip(step.iter()) {
                *qi -= s;
            }
        }
        Err(LinearError::NoConvergence {
            what: "the chart of the independent coordinates",
            iterations: MAX_NEWTON,
            residual: last,
        })
    }

    /// The velocities `q̇ = [Φ_q(q); S]⁻¹ [0; ż]` at `q` (n entries into `qd`).
    pub fn velocity<M: Model + ?Sized>(
        &self,
        model: &M,
        q: &[f64],
        zd: &[f64],
        qd: &mut [f64],
    ) -> Result<(), LinearError> {
        let n = self.q0.len();
        let m = n - self.dof();
        let rhs = DVector::from_iterator(n, std::iter::repeat_n(0.0, m).chain(zd.iter().copied()));
        let solution = self
            .chart_matrix(model, q)
            .lu()
            .solve(&rhs)
            .ok_or_else(singular_chart)?;
        qd.copy_from_slice(solution.as_slice());
        Ok(())
    }

    /// The tangent map `∂q/∂z` at `q₀` (`n × dof`): column k is the velocity of `ż = e_k`.
    pub fn tangent<M: Model + ?Sized>(&self, model: &M) -> Result<DMatrix<f64>, LinearError> {
        let n = self.q0.len();
        let m = n - self.dof();
        let lu = self.chart_matrix(model, &self.q0).lu();
        let mut rhs = DMatrix::zeros(n, self.dof());
        rhs.view_mut((m, 0), (self.dof(), self.dof()))
            .fill_with_identity();
        lu.solve(&rhs).ok_or_else(singular_chart)
    }

    /// `z = S (q − q₀)`.
    pub fn of_position(&self, q: &[f64]) -> Vec<f64> {
        let dq = DVector::from_column_slice(q) - DVector::from_column_slice(&self.q0);
        (&self.selection * dq).as_slice().to_vec()
    }

    /// `ż = S q̇`.
    pub fn of_velocity(&self, qd: &[f64]) -> Vec<f64> {
        (&self.selection * DVector::from_column_slice(qd))
            .as_slice()
            .to_vec()
    }
}

/// The rank tolerance of an `m × n` Jacobian whose largest singular value is `largest`.
fn jac_tolerance(largest: f64, m: usize, n: usize) -> f64 {
    m.max(n) as f64 * f64::EPSILON * largest * 1e3
}

fn singular_chart() -> LinearError {
    LinearError::Singular(
        "[Φ_q; S] is singular: the independent coordinates do not describe the mechanism here"
            .into(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reference::ReferenceModel;
    use crate::test_scenes::fast_cabin;

    #[test]
    fn a_hexapod_scene_has_the_two_poses_and_the_six_spins() {
        let scene = fast_cabin();
        let model = ReferenceModel::new(&scene);
        let q0 = scene.initial_coordinates();
        let coordinates = Coordinates::choose(&model, &q0, 0.0).unwrap();
        let mut expected: Vec<String> = ["base", "platform"]
            .iter()
            .flat_map(|b| ["x", "y", "z", "rx", "ry", "rz"].map(|a| format!("{b}.{a}")))
            .collect();
        expected.extend((1..=6).map(|i| format!("lower{i}.rz")));
        assert_eq!(coordinates.names(), expected.as_slice());
    }

    #[test]
    fn the_chart_keeps_the_constraints_and_inverts_the_selection() {
        let scene = fast_cabin();
        let model = ReferenceModel::new(&scene);
        let q0 = scene.initial_coordinates();
        let coordinates = Coordinates::choose(&model, &q0, 0.0).unwrap();
        let z: Vec<f64> = (0..coordinates.dof())
            .map(|k| 0.01 * ((k as f64) * 0.7).sin())
            .collect();
        let mut q = vec![0.0; q0.len()];
        coordinates.position(&model, &z, &mut q).unwrap();
        let mut phi = vec![0.0; model.layout().constraints()];
        model.constraints(&q, 0.0, &mut phi);
        assert!(phi.iter().all(|v| v.abs() < 1e-13), "{phi:?}");
        let back = coordinates.of_position(&q);
        for (a, b) in back.iter().zip(&z) {
            assert!((a - b).abs() < 1e-14, "{a} vs {b}");
        }
        let zd: Vec<f64> = (0..coordinates.dof())
            .map(|k| (k as f64 * 0.3).cos())
            .collect();
        let mut qd = vec![0.0; q0.len()];
        coordinates.velocity(&model, &q, &zd, &mut qd).unwrap();
        let rows = model.jacobian_dense(&q, 0.0) * DVector::from_column_slice(&qd);
        assert!(rows.amax() < 1e-12, "Φ_q q̇ = {}", rows.amax());
        for (a, b) in coordinates.of_velocity(&qd).iter().zip(&zd) {
            assert!((a - b).abs() < 1e-12);
        }
    }
}
