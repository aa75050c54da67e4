//! The Jacobian `∂f/∂y` of a mechanism's ODE from the scene's generated derivatives, the Newton
//! matrix of an implicit integrator (Radau IIA) when the scene is compiled.
//!
//! `∂q̈/∂q` and `∂q̈/∂q̇` come from one solve with `[M Φ_qᵀ; Φ_q 0]` ([`crate::derivatives`]). What
//! the run's inputs add (actuator forces from a controller or a servo, the wind) the generator does
//! not know: their part `∂/∂(q, q̇) [Q(q, q̇, u(q, q̇)) + X(q, q̇)]` at fixed `Q`'s own arguments is
//! taken by forward differences of the inputs alone (no solve of Eq. 3; the applied forces are
//! evaluated only where `u` moved), with the steps of [`crate::integrate::forward_differences`].
//!
//! - Projection (and no handling): `y = (q, q̇)`, `f = (q̇, q̈)`, so
//!   `∂f/∂y = [0 I; q̈_q q̈_q̇]` (the ODE between projections: the constraint forces of Eq. 3 act,
//!   the projection after each step is not part of `f`).
//! - Partitioning: `y = (v, v̇)`, the independent coordinates and their rates, with the dependent
//!   ones solved from `Φ(q) = 0`, `Φ_q q̇ = 0`. Differentiating through that solve, with
//!   `C = [Φ_q; S_v]` (`S_v` selects `v`): `∂q/∂v = T = C⁻¹ [0; I]`, `∂q̇/∂v̇ = T`,
//!   `∂q̇/∂v = W = −C⁻¹ [(Φ_q q̇)_q T; 0]`, and `∂v̈/∂v = S_v (q̈_q T + q̈_q̇ W)`,
//!   `∂v̈/∂v̇ = S_v q̈_q̇ T`.
//!
//! Baumgarte's stabilization adds terms of its own; it keeps the forward differences.

use nalgebra::DMatrix;

use super::MechanismOde;
use crate::derivatives::ModelDerivatives;
use crate::integrate::StepError;
use crate::sim::inputs::Inputs;
use crate::Model;

impl<M: Model + ?Sized, I: Inputs + ?Sized> MechanismOde<'_, M, I> {
    /// `∂f/∂y` at `(t, y)` into `jac` (row-major, `dim × dim`) from `derivatives` (module
    /// documentation); one evaluation of the right side.
    pub(super) fn generated_jacobian(
        &mut self,
        derivatives: &ModelDerivatives,
        t: f64,
        y: &[f64],
        jac: &mut [f64],
    ) -> Result<(), StepError> {
        let n = self.n;
        let (q, qd) = match &mut self.partitioning {
            Some(p) => {
                p.reconstruct(self.model, t, y)?;
                let (q, qd) = p.coordinates();
                (q.to_vec(), qd.to_vec())
            }
            None => (y[..n].to_vec(), y[n..].to_vec()),
        };
        self.evaluation
            .accelerations(self.model, self.inputs, None, (t, &q, &qd))?;
        let u = self.evaluation.u.clone();
        let extra = self.input_derivatives(t, &q, &qd, &u)?;
        let e = &self.evaluation;
        let response = derivatives
            .accelerations((&q, &qd, &u), &extra, &e.qdd, &e.lambda)
            .map_err(|_| singular(t))?;
        let dim = y.len();
        jac.fill(0.0);
        let Some(p) = &self.partitioning else {
            for i in 0..n {
                jac[i * dim + n + i] = 1.0;
                for j in 0..n {
                    jac[(n + i) * dim + j] = response.qdd_q[(i, j)];
                    jac[(n + i) * dim + n + j] = response.qdd_qd[(i, j)];
                }
            }
            return Ok(());
        };
        let independent = p.independent();
        let k = independent.len();
        let m = n - k;
        let mut chart = DMatrix::zeros(n, n);
        chart
            .view_mut((0, 0), (m, n))
            .copy_from(&self.model.jacobian_dense(&q, t));
        for (row, &c) in independent.iter().enumerate() {
            chart[(m + row, c)] = 1.0;
        }
        let lu = chart.lu();
        let mut unit = DMatrix::zeros(n, k);
        unit.view_mut((m, 0), (k, k)).fill_with_identity();
        let tangent = lu.solve(&unit).ok_or_else(|| singular(t))?;
        let mut curvature = DMatrix::zeros(n, k);
        curvature
            .view_mut((0, 0), (m, k))
            .copy_from(&(derivatives.jacobian_product(&q, &qd) * &tangent));
        let w = -lu.solve(&curvature).ok_or_else(|| singular(t))?;
        let by_v = &response.qdd_q * &tangent + &response.qdd_qd * &w;
        let by_vd = &response.qdd_qd * &tangent;
        for (i, &c) in independent.iter().enumerate() {
            jac[i * dim + k + i] = 1.0;
            for j in 0..k {
                jac[(k + i) * dim + j] = by_v[(c, j)];
                jac[(k + i) * dim + k + j] = by_vd[(c, j)];
            }
        }
        Ok(())
    }

    /// `(∂F/∂q, ∂F/∂q̇)` of what the inputs add, `F(q, q̇) = Q(q₀, q̇₀, u(q, q̇)) + X(q, q̇)` at
    /// `(q₀, q̇₀) = (q, qd)` with `u₀ = u` there, by forward differences of the inputs alone.
    fn input_derivatives(
        &mut self,
        t: f64,
        q: &[f64],
        qd: &[f64],
        u: &[f64],
    ) -> Result<[DMatrix<f64>; 2], StepError> {
        let n = self.n;
        let added = |ode: &mut Self, q: &[f64], qd: &[f64]| {
            let mut out = vec![0.0; n];
            ode.inputs.add_forces(t, q, qd, &mut out);
            out
        };
        let base = added(self, q, qd);
        let mut applied = vec![0.0; n];
        self.model.applied_forces(q, qd, t, u, &mut applied);
        let mut out = [DMatrix::zeros(n, n), DMatrix::zeros(n, n)];
        let mut shifted_u = vec![0.0; u.len()];
        let mut shifted_forces = vec![0.0; n];
        for (which, matrix) in out.iter_mut().enumerate() {
            let mut x = [q.to_vec(), qd.to_vec()];
            for j in 0..n {
                let value = x[which][j];
                let delta = (f64::EPSILON * 1e-5f64.max(value.abs())).sqrt();
                x[which][j] = value + delta;
                if let Err(error) = self.inputs.actuator_forces(t, &x[0], &x[1], &mut shifted_u) {
                    self.evaluation.input_error = Some(error);
                    return Err(StepError::Inputs { t });
                }
                let mut column = added(self, &x[0], &x[1]);
                for (c, b) in column.iter_mut().zip(&base) {
                    *c -= b;
                }
                if shifted_u != u {
                    self.model
                        .applied_forces(q, qd, t, &shifted_u, &mut shifted_forces);
                    for ((c, s), a) in column.iter_mut().zip(&shifted_forces).zip(&applied) {
                        *c += s - a;
                    }
                }
                x[which][j] = value;
                for i in 0..n {
                    matrix[(i, j)] = column[i] / delta;
                }
            }
        }
        Ok(out)
    }
}

fn singular(t: f64) -> StepError {
    StepError::Model(crate::ModelError::Singular {
        t,
        detail: "the matrix of the generated Jacobian ([M Φ_qᵀ; Φ_q 0] or [Φ_q; S_v])".into(),
    })
}
