//! [`Baumgarte`]: the stabilizing correction of the acceleration equation (see the parent module's
//! documentation), `Φ_q q̈ = γ − 2α Φ̇ − β² Φ`.

// Index loops over several parallel arrays read closer to the formulas than zipped iterators.
#![allow(clippy::needless_range_loop)]

use super::{dense_jacobian, jacobian_times};
use crate::integrate::StepError;
use crate::linalg::{DenseLu, SingularMatrix};
use crate::Model;

/// The workspaces of the correction `Δq̈` of `[M Φ_qᵀ; Φ_q 0] [Δq̈; μ] = [0; −2α Φ̇ − β² Φ]`.
#[derive(Clone, Debug)]
pub struct Baumgarte {
    /// Velocity feedback `α`, 1/s.
    alpha: f64,
    /// Position feedback `β`, 1/s.
    beta: f64,
    phi: Vec<f64>,
    jac_values: Vec<f64>,
    jac: Vec<f64>,
    rows: Vec<f64>,
    mass: Vec<f64>,
    kkt_lu: DenseLu,
    kkt_rhs: Vec<f64>,
}

impl Baumgarte {
    /// The correction for `model` with feedbacks `alpha` and `beta` (1/s).
    pub fn new<M: Model + ?Sized>(model: &M, alpha: f64, beta: f64) -> Self {
        let layout = model.layout();
        let (n, m) = (layout.coordinates(), layout.constraints());
        Baumgarte {
            alpha,
            beta,
            phi: vec![0.0; m],
            jac_values: vec![0.0; model.jacobian_pattern().len()],
            jac: vec![0.0; m * n],
            rows: vec![0.0; m],
            mass: vec![0.0; 16 * layout.bodies()],
            kkt_lu: DenseLu::new(n + m),
            kkt_rhs: vec![0.0; n + m],
        }
    }

    /// Adds the correction at `(t, q, q̇)` to the accelerations `qdd`.
    pub fn correct<M: Model + ?Sized>(
        &mut self,
        model: &M,
        t: f64,
        q: &[f64],
        qd: &[f64],
        qdd: &mut [f64],
    ) -> Result<(), StepError> {
        let (n, m) = (qdd.len(), self.phi.len());
        let (alpha, beta) = (self.alpha, self.beta);
        model.constraints(q, t, &mut self.phi);
        dense_jacobian(model, q, t, &mut self.jac_values, &mut self.jac);
        jacobian_times(model, &self.jac_values, qd, &mut self.rows);
        model.mass_blocks(q, &mut self.mass);
        let size = n + m;
        let masses = &model.layout().body_masses;
        let kkt = self.kkt_lu.matrix_mut();
        kkt.fill(0.0);
        for (b, &mass) in masses.iter().enumerate() {
            for a in 0..3 {
                kkt[(7 * b + a) * size + 7 * b + a] = mass;
            }
            for r in 0..4 {
                for c in 0..4 {
                    kkt[(7 * b + 3 + r) * size + 7 * b + 3 + c] = self.mass[16 * b + 4 * r + c];
                }
            }
        }
        for r in 0..m {
            for c in 0..n {
                let v = self.jac[r * n + c];
                kkt[(n + r) * size + c] = v;
                kkt[c * size + n + r] = v;
            }
        }
        self.kkt_lu
            .factor()
            .map_err(|SingularMatrix { column }| StepError::SingularJacobian { t, column })?;
        let rhs = &mut self.kkt_rhs;
        rhs[..n].fill(0.0);
        for r in 0..m {
            rhs[n + r] = -2.0 * alpha * self.rows[r] - beta * beta * self.phi[r];
        }
        self.kkt_lu.solve(rhs);
        for i in 0..n {
            qdd[i] += rhs[i];
        }
        Ok(())
    }
}
