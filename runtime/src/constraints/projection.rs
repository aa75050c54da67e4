//! [`Projector`]: the projection of a state onto the constraint manifold, positions then velocities
//! (see the parent module's documentation for where the simulation uses it).

use super::{
    jacobian_times, max_abs, Residuals, Tolerances, MAX_NEWTON, POSITION_TOLERANCE, ROUNDOFF,
    ROUNDOFF_FLOOR, VELOCITY_TOLERANCE,
};
use crate::integrate::StepError;
use crate::linalg::{Pivoting, SingularMatrix, SparseLu};
use crate::Model;

/// An iteration with the kept factorization of `Φ_q Φ_qᵀ` that leaves more than this fraction of
/// the residual refreshes it: a factorization costs about twenty solves, so slower chord iterations
/// are still cheaper than refactoring.
const SLOW_CONTRACTION: f64 = 0.5;

/// Gauss–Newton projection onto the constraint manifold: positions by minimum-norm corrections
/// `Δq = −Φ_qᵀ (Φ_q Φ_qᵀ)⁻¹ Φ` until `‖Φ‖∞ ≤` [`super::POSITION_TOLERANCE`] (the normalization rows included,
/// so Euler-parameter norms too), then velocities `q̇ ← q̇ − Φ_qᵀ (Φ_q Φ_qᵀ)⁻¹ Φ_q q̇`, refined until
/// `‖Φ_q q̇‖∞ ≤` [`super::VELOCITY_TOLERANCE`] `(1 + ‖q̇‖∞)` (or looser [`Tolerances`]). The `m × m` normal matrix is formed from the
/// sparse entries of Φ_q and factored by a [`SparseLu`] whose minimum-degree order and fill are
/// analysed at the first factorization and kept for the whole run (the pattern is the mechanism's);
/// the factorization is kept from one projection to the next and refreshed only when an iteration
/// fails to halve the residual (the corrections stay on the manifold; with a slightly old matrix they
/// are minimum-norm only to first order).
#[derive(Clone, Debug)]
pub struct Projector {
    phi: Vec<f64>,
    jac_values: Vec<f64>,
    /// The structurally non-zero entries `(r, s)` of `Φ_q Φ_qᵀ`.
    normal_pattern: Vec<(usize, usize)>,
    /// `(index into normal_pattern, entry k, entry l)` for every pair of Φ_q entries in one
    /// column; after the analysis, the first index is the slot in `normal_lu`.
    products: Vec<(usize, usize, usize)>,
    rows: Vec<f64>,
    correction: Vec<f64>,
    /// The factorization of `Φ_q Φ_qᵀ`, once analysed.
    normal_lu: Option<SparseLu>,
    /// Whether `normal_lu` holds a factorization (of a nearby state: the iterations refresh it when
    /// they contract slowly).
    factored: bool,
    /// The state the last successful projection left, at which `phi` holds Φ and `rows` Φ_q q̇
    /// ([`Projector::residuals_at`]).
    left_at: Option<f64>,
    left_q: Vec<f64>,
    left_qd: Vec<f64>,
    newton_iterations: usize,
}

impl Projector {
    /// Workspace for `model`.
    pub fn new<M: Model + ?Sized>(model: &M) -> Self {
        let layout = model.layout();
        let (n, m) = (layout.coordinates(), layout.constraints());
        // the products of Φ_q's entries that share a column, summed into (Φ_q Φ_qᵀ)[r][s]
        let pattern = model.jacobian_pattern();
        let mut by_column: Vec<Vec<(usize, usize)>> = vec![Vec::new(); n];
        for (k, &(r, c)) in pattern.iter().enumerate() {
            by_column[c].push((r, k));
        }
        let mut index_of = std::collections::HashMap::new();
        let mut normal_pattern = Vec::new();
        let mut products = Vec::new();
        for entries in &by_column {
            for &(r, k) in entries {
                for &(s, l) in entries {
                    let index = *index_of.entry((r, s)).or_insert_with(|| {
                        normal_pattern.push((r, s));
                        normal_pattern.len() - 1
                    });
                    products.push((index, k, l));
                }
            }
        }
        Projector {
            phi: vec![0.0; m],
            jac_values: vec![0.0; pattern.len()],
            normal_pattern,
            products,
            rows: vec![0.0; m],
            correction: vec![0.0; n],
            normal_lu: None,
            factored: false,
            left_at: None,
            left_q: vec![0.0; n],
            left_qd: vec![0.0; n],
            newton_iterations: 0,
        }
    }

    /// Gauss–Newton iterations so far.
    pub fn newton_iterations(&self) -> usize {
        self.newton_iterations
    }

    /// Projects `q` onto `Φ(q, t) = 0` and `q̇` onto `Φ_q q̇ = 0`, in place, to
    /// [`Tolerances::NEWTON`].
    pub fn project<M: Model + ?Sized>(
        &mut self,
        model: &M,
        t: f64,
        q: &mut [f64],
        qd: &mut [f64],
    ) -> Result<(), StepError> {
        self.project_within(model, t, q, qd, Tolerances::NEWTON)
    }

    /// Φ and Φ_q q̇ at `(t, q, q̇)` when that is the state the last successful projection left
    /// (which computed them there), else `None`.
    pub fn residuals_at(&self, t: f64, q: &[f64], qd: &[f64]) -> Option<Residuals<'_>> {
        (self.left_at == Some(t) && self.left_q == q && self.left_qd == qd).then_some(Residuals {
            phi: &self.phi,
            velocity: &self.rows,
        })
    }

    /// Projects `q` and `q̇` as [`Projector::project`] does, to `tolerances`: a state already
    /// within them costs one evaluation of Φ and of Φ_q and is left as it is.
    pub fn project_within<M: Model + ?Sized>(
        &mut self,
        model: &M,
        t: f64,
        q: &mut [f64],
        qd: &mut [f64],
        tolerances: Tolerances,
    ) -> Result<(), StepError> {
        let Tolerances { position, velocity } = tolerances;
        self.left_at = None;
        let mut previous = f64::INFINITY;
        let mut refreshed = false;
        // whether `phi` holds Φ(q) (not a solve's result)
        let mut phi_current = false;
        for iteration in 0..=MAX_NEWTON {
            model.constraints(q, t, &mut self.phi);
            phi_current = true;
            let residual = max_abs(&self.phi);
            if !residual.is_finite() {
                return Err(StepError::NonFinite { t });
            }
            if residual <= position {
                break;
            }
            if iteration == MAX_NEWTON {
                return Err(StepError::ConstraintNewton {
                    t,
                    iterations: iteration,
                    residual,
                });
            }
            let slow = residual > SLOW_CONTRACTION * previous;
            if slow && refreshed && residual <= ROUNDOFF_FLOOR * POSITION_TOLERANCE {
                break;
            }
            model.jacobian_values(q, t, &mut self.jac_values);
            refreshed = !self.factored || slow;
            if refreshed {
                self.factor_normal(t)?;
            }
            previous = residual;
            if let Some(lu) = &mut self.normal_lu {
                lu.solve(&mut self.phi);
                phi_current = false;
            }
            self.correction.fill(0.0);
            for (&(r, c), v) in model.jacobian_pattern().iter().zip(&self.jac_values) {
                self.correction[c] += v * self.phi[r];
            }
            for (q, dq) in q.iter_mut().zip(&self.correction) {
                *q -= dq;
            }
            self.newton_iterations += 1;
            if max_abs(&self.correction) <= ROUNDOFF * (1.0 + max_abs(q)) {
                break;
            }
        }
        if !phi_current {
            model.constraints(q, t, &mut self.phi);
        }
        // velocities against the exact Φ_q at the corrected positions
        model.jacobian_values(q, t, &mut self.jac_values);
        if !self.factored {
            self.factor_normal(t)?;
        }
        let scale = 1.0 + max_abs(qd);
        let mut previous = f64::INFINITY;
        let mut refreshed = false;
        for iteration in 0..=MAX_NEWTON {
            jacobian_times(model, &self.jac_values, qd, &mut self.rows);
            let residual = max_abs(&self.rows);
            if residual <= velocity * scale {
                break;
            }
            if iteration == MAX_NEWTON || !residual.is_finite() {
                return Err(StepError::ConstraintNewton {
                    t,
                    iterations: iteration,
                    residual,
                });
            }
            let slow = residual > SLOW_CONTRACTION * previous;
            if slow && refreshed && residual <= ROUNDOFF_FLOOR * VELOCITY_TOLERANCE * scale {
                break;
            }
            refreshed = slow;
            if refreshed {
                self.factor_normal(t)?;
            }
            previous = residual;
            if let Some(lu) = &mut self.normal_lu {
                lu.solve(&mut self.rows);
            }
            for (&(r, c), v) in model.jacobian_pattern().iter().zip(&self.jac_values) {
                qd[c] -= v * self.rows[r];
            }
        }
        // `rows` holds Φ_q q̇ at the final q̇: every exit above follows its evaluation
        self.left_q.copy_from_slice(q);
        self.left_qd.copy_from_slice(qd);
        self.left_at = Some(t);
        Ok(())
    }

    /// Factors `Φ_q Φ_qᵀ`, formed from the sparse entries in `jac_values`; the first time, analyses
    /// its pattern (minimum-degree order on the diagonal, fill) at these values.
    fn factor_normal(&mut self, t: f64) -> Result<(), StepError> {
        let singular = |SingularMatrix { column }| StepError::SingularJacobian { t, column };
        self.factored = false;
        let jv = &self.jac_values;
        let lu = match &mut self.normal_lu {
            Some(lu) => lu,
            None => {
                let mut values = vec![0.0; self.normal_pattern.len()];
                for &(index, k, l) in &self.products {
                    values[index] += jv[k] * jv[l];
                }
                let m = self.phi.len();
                let lu = SparseLu::analyse(m, &self.normal_pattern, &values, Pivoting::Diagonal)
                    .map_err(singular)?;
                for product in &mut self.products {
                    let (r, s) = self.normal_pattern[product.0];
                    product.0 = lu.slot(r, s).expect("the pattern was analysed");
                }
                self.normal_lu.insert(lu)
            }
        };
        let a = lu.values_mut();
        a.fill(0.0);
        for &(slot, k, l) in &self.products {
            a[slot] += jv[k] * jv[l];
        }
        lu.factor().map_err(singular)?;
        self.factored = true;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::constraints::{dense_jacobian, jacobian_times};
    use crate::test_scenes::pendulum;

    /// The residuals a projection leaves are Φ and Φ_q q̇ at the state it left, and only there.
    #[test]
    fn residuals_at_the_projected_state_are_its_own() {
        let (model, mut q, mut qd) = pendulum(0.4, 2.0);
        q[0] += 1e-3; // off the joint and the Euler-parameter norm
        q[4] += 1e-3;
        qd[1] += 0.3;
        let mut projector = Projector::new(&model);
        assert!(projector.residuals_at(0.0, &q, &qd).is_none());
        projector.project(&model, 0.0, &mut q, &mut qd).unwrap();
        let known = projector
            .residuals_at(0.0, &q, &qd)
            .expect("just projected");
        let (mut phi, mut rows) = (vec![0.0; 4], vec![0.0; 4]);
        model.constraints(&q, 0.0, &mut phi);
        let (mut values, mut jac) = (vec![0.0; model.jacobian_pattern().len()], vec![0.0; 28]);
        dense_jacobian(&model, &q, 0.0, &mut values, &mut jac);
        jacobian_times(&model, &values, &qd, &mut rows);
        assert_eq!(known.phi, phi);
        assert_eq!(known.velocity, rows);
        let mut moved = qd.clone();
        moved[2] += 1e-9;
        assert!(projector.residuals_at(0.0, &q, &moved).is_none());
        assert!(projector.residuals_at(0.1, &q, &qd).is_none());
    }
}
