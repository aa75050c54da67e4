//! [`ModelDerivatives`]: the first derivatives of Eq. (3) from a compiled scene's generated
//! kernels (`generated::Derivatives`, sparse Jacobians of its terms), and from them the derivatives
//! of the accelerations `q̈(q, q̇)` that the solve of Eq. (3) gives.
//!
//! Differentiating `M q̈ + Φ_qᵀ λ = Q + v + X`, `Φ_q q̈ = γ` (`X` the forces a caller adds, such as
//! the run's loads) at a solution `(q̈, λ)`:
//!
//! ```text
//! K [δq̈; δλ] = −[R_q δq + R_q̇ δq̇; C_q δq + C_q̇ δq̇],     K = [M Φ_qᵀ; Φ_q 0]
//! R_q = (M q̈)_q + (Φ_qᵀλ)_q − Q_q − v_q − X_q,  R_q̇ = −Q_q̇ − v_q̇ − X_q̇
//! C_q = (Φ_q q̈)_q − γ_q,                         C_q̇ = −γ_q̇
//! ```
//!
//! so one factorization of `K` gives `∂q̈/∂q` and `∂q̈/∂q̇` (and, with a generalized force as the
//! right side, the response to any force). The geometric stiffness `(Φ_qᵀλ)_q` and the
//! constraints' curvature `(Φ_q q̈)_q`, `γ_q` are in it.

use nalgebra::DMatrix;

/// The matrix `[M Φ_qᵀ; Φ_q 0]` could not be factored (a singular configuration).
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("the matrix [M Φ_qᵀ; Φ_q 0] of the acceleration derivatives is singular at this state")]
pub struct SingularKkt;

/// The generated first derivatives of one scene's terms (module documentation).
#[derive(Clone, Copy, Debug)]
pub struct ModelDerivatives {
    kernels: &'static generated::Kernels,
    n: usize,
    m: usize,
}

/// Adds the values of a sparse Jacobian at `pattern` into the dense `out` (times `sign`).
fn scatter(pattern: &generated::Pattern, values: &[f64], sign: f64, out: &mut DMatrix<f64>) {
    for ((&r, &c), v) in pattern.rows.iter().zip(pattern.cols).zip(values) {
        out[(r, c)] += sign * v;
    }
}

/// A sparse Jacobian's values, for `pattern`.
fn values(pattern: &generated::Pattern) -> Vec<f64> {
    vec![0.0; pattern.rows.len()]
}

/// `∂q̈/∂q` and `∂q̈/∂q̇` (`n × n` each) at a state, and the factorization that gave them.
pub struct AccelerationDerivatives {
    /// `∂q̈/∂q`.
    pub qdd_q: DMatrix<f64>,
    /// `∂q̈/∂q̇`.
    pub qdd_qd: DMatrix<f64>,
    /// `K = [M Φ_qᵀ; Φ_q 0]` factored, for the response to forces.
    kkt: nalgebra::LU<f64, nalgebra::Dyn, nalgebra::Dyn>,
    n: usize,
}

impl AccelerationDerivatives {
    /// `∂q̈/∂F` for the generalized forces `F` given as columns (`n × k`): `K⁻¹ [F; 0]`, first `n`
    /// rows.
    pub fn force_response(&self, forces: &DMatrix<f64>) -> Result<DMatrix<f64>, SingularKkt> {
        let k = forces.ncols();
        let total = self.kkt.l().nrows();
        let mut rhs = DMatrix::zeros(total, k);
        rhs.view_mut((0, 0), (self.n, k)).copy_from(forces);
        let solution = self.kkt.solve(&rhs).ok_or(SingularKkt)?;
        Ok(solution.rows(0, self.n).into_owned())
    }
}

impl ModelDerivatives {
    /// The derivatives of a generated kernel table.
    pub fn new(kernels: &'static generated::Kernels) -> Self {
        ModelDerivatives {
            kernels,
            n: kernels.coordinates,
            m: kernels.constraint_rows,
        }
    }

    /// `(∂Q/∂q, ∂Q/∂q̇)` of the applied forces (`n × n` each).
    pub fn applied_forces(&self, q: &[f64], qd: &[f64], u: &[f64]) -> [DMatrix<f64>; 2] {
        let d = self.kernels.derivatives;
        let (mut dq, mut dqd) = (values(&d.applied_forces_q), values(&d.applied_forces_qd));
        (d.applied_forces)(q, qd, u, &mut dq, &mut dqd);
        let mut out = [
            DMatrix::zeros(self.n, self.n),
            DMatrix::zeros(self.n, self.n),
        ];
        scatter(&d.applied_forces_q, &dq, 1.0, &mut out[0]);
        scatter(&d.applied_forces_qd, &dqd, 1.0, &mut out[1]);
        out
    }

    /// `(∂v/∂q, ∂v/∂q̇)` of the velocity terms (`4 bodies × n` each, rows as
    /// the `velocity_terms` kernel writes them).
    pub fn velocity_terms(&self, q: &[f64], qd: &[f64]) -> [DMatrix<f64>; 2] {
        let d = self.kernels.derivatives;
        let (mut dq, mut dqd) = (values(&d.velocity_terms_q), values(&d.velocity_terms_qd));
        (d.velocity_terms)(q, qd, &mut dq, &mut dqd);
        let rows = 4 * self.n / 7;
        let mut out = [DMatrix::zeros(rows, self.n), DMatrix::zeros(rows, self.n)];
        scatter(&d.velocity_terms_q, &dq, 1.0, &mut out[0]);
        scatter(&d.velocity_terms_qd, &dqd, 1.0, &mut out[1]);
        out
    }

    /// `(∂γ/∂q, ∂γ/∂q̇)` (`m × n` each).
    pub fn gamma(&self, q: &[f64], qd: &[f64]) -> [DMatrix<f64>; 2] {
        let d = self.kernels.derivatives;
        let (mut dq, mut dqd) = (values(&d.gamma_q), values(&d.gamma_qd));
        (d.gamma)(q, qd, &mut dq, &mut dqd);
        let mut out = [
            DMatrix::zeros(self.m, self.n),
            DMatrix::zeros(self.m, self.n),
        ];
        scatter(&d.gamma_q, &dq, 1.0, &mut out[0]);
        scatter(&d.gamma_qd, &dqd, 1.0, &mut out[1]);
        out
    }

    /// The geometric stiffness `∂(Φ_qᵀλ)/∂q` (`n × n`) for the multipliers `lambda` (`m`).
    pub fn constraint_forces(&self, q: &[f64], lambda: &[f64]) -> DMatrix<f64> {
        let d = self.kernels.derivatives;
        let mut dq = values(&d.constraint_forces_q);
        (d.constraint_forces)(q, lambda, &mut dq);
        let mut out = DMatrix::zeros(self.n, self.n);
        scatter(&d.constraint_forces_q, &dq, 1.0, &mut out);
        out
    }

    /// `∂(Φ_q a)/∂q` (`m × n`) for the vector `a` (`n`).
    pub fn jacobian_product(&self, q: &[f64], a: &[f64]) -> DMatrix<f64> {
        let d = self.kernels.derivatives;
        let mut dq = values(&d.jacobian_product_q);
        (d.jacobian_product)(q, a, &mut dq);
        let mut out = DMatrix::zeros(self.m, self.n);
        scatter(&d.jacobian_product_q, &dq, 1.0, &mut out);
        out
    }

    /// `∂(M a)/∂q` (`n × n`) for the vector `a` (`n`).
    pub fn mass_product(&self, q: &[f64], a: &[f64]) -> DMatrix<f64> {
        let d = self.kernels.derivatives;
        let mut dq = values(&d.mass_product_q);
        (d.mass_product)(q, a, &mut dq);
        let mut out = DMatrix::zeros(self.n, self.n);
        scatter(&d.mass_product_q, &dq, 1.0, &mut out);
        out
    }

    /// `∂q̈/∂q` and `∂q̈/∂q̇` of the accelerations under the applied forces with actuator forces
    /// `u` plus forces `X` added by the caller, whose derivatives are `extra` (`(X_q, X_q̇)`,
    /// `n × n` each), at the solution `(qdd, lambda)` of Eq. (3) at `(q, q̇)` (module
    /// documentation).
    pub fn accelerations(
        &self,
        (q, qd, u): (&[f64], &[f64], &[f64]),
        extra: &[DMatrix<f64>; 2],
        qdd: &[f64],
        lambda: &[f64],
    ) -> Result<AccelerationDerivatives, SingularKkt> {
        let (n, m) = (self.n, self.m);
        let [forces_q, forces_qd] = self.applied_forces(q, qd, u);
        let [velocity_q, velocity_qd] = self.velocity_terms(q, qd);
        let [gamma_q, gamma_qd] = self.gamma(q, qd);
        let mut r_q =
            self.mass_product(q, qdd) + self.constraint_forces(q, lambda) - forces_q - &extra[0];
        let mut r_qd = -forces_qd - &extra[1];
        for body in 0..n / 7 {
            for k in 0..4 {
                let row = 7 * body + 3 + k;
                for col in 0..n {
                    r_q[(row, col)] -= velocity_q[(4 * body + k, col)];
                    r_qd[(row, col)] -= velocity_qd[(4 * body + k, col)];
                }
            }
        }
        let c_q = self.jacobian_product(q, qdd) - gamma_q;
        let mut rhs = DMatrix::zeros(n + m, 2 * n);
        rhs.view_mut((0, 0), (n, n)).copy_from(&(-r_q));
        rhs.view_mut((0, n), (n, n)).copy_from(&(-r_qd));
        rhs.view_mut((n, 0), (m, n)).copy_from(&(-c_q));
        rhs.view_mut((n, n), (m, n)).copy_from(&gamma_qd);
        let kkt = self.kkt_matrix(q).lu();
        let solution = kkt.solve(&rhs).ok_or(SingularKkt)?;
        Ok(AccelerationDerivatives {
            qdd_q: solution.view((0, 0), (n, n)).into_owned(),
            qdd_qd: solution.view((0, n), (n, n)).into_owned(),
            kkt,
            n,
        })
    }

    /// `K = [M Φ_qᵀ; Φ_q 0]` at `q` (dense, `n + m` square).
    fn kkt_matrix(&self, q: &[f64]) -> DMatrix<f64> {
        let kernels = self.kernels;
        let (n, m) = (self.n, self.m);
        let mut blocks = vec![0.0; 16 * kernels.body_masses.len()];
        (kernels.mass_blocks)(q, &mut blocks);
        let mut jacobian = vec![0.0; kernels.jacobian_rows.len()];
        (kernels.jacobian)(q, &mut jacobian);
        let mut k = DMatrix::zeros(n + m, n + m);
        for (body, mass) in kernels.body_masses.iter().enumerate() {
            for i in 0..3 {
                k[(7 * body + i, 7 * body + i)] = *mass;
            }
            for i in 0..4 {
                for j in 0..4 {
                    k[(7 * body + 3 + i, 7 * body + 3 + j)] = blocks[16 * body + 4 * i + j];
                }
            }
        }
        let entries = kernels.jacobian_rows.iter().zip(kernels.jacobian_cols);
        for ((&r, &c), v) in entries.zip(jacobian) {
            k[(n + r, c)] += v;
            k[(c, n + r)] += v;
        }
        k
    }
}
