//! [`Partitioning`]: Haug's generalized coordinate partitioning (see the parent module's
//! documentation): the split of `q` into dependent and independent coordinates, and the
//! reconstruction of the dependent ones from the independent ones.

// Index loops over several parallel arrays read closer to the formulas than zipped iterators.
#![allow(clippy::needless_range_loop)]

use super::{
    dense_jacobian, jacobian_times, max_abs, MAX_NEWTON, POSITION_TOLERANCE, ROUNDOFF,
    VELOCITY_TOLERANCE,
};
use crate::integrate::StepError;
use crate::linalg::{Pivoting, SingularMatrix, SparseLu};
use crate::Model;

/// Re-partition when Φ_u's pivot ratio falls below this fraction of its value at partition time.
const REPARTITION_RATIO: f64 = 0.1;

/// A partition of the coordinates and the workspaces of its reconstruction. The ODE state of a
/// partitioned mechanism is `(v, v̇)`, the independent coordinates and their velocities.
#[derive(Clone, Debug)]
pub struct Partitioning {
    n: usize,
    m: usize,
    dependent: Vec<usize>,
    independent: Vec<usize>,
    /// Φ_u's pivot ratio at partition time.
    reference_ratio: f64,
    /// The full coordinates and velocities of the last reconstruction (the next Newton iteration
    /// starts from them).
    q: Vec<f64>,
    qd: Vec<f64>,
    /// The time of the last reconstruction, while `q`, `qd` hold its result (`None` after a
    /// failure or a new partition).
    reconstructed_at: Option<f64>,
    /// The full coordinates and velocities at the last accepted step end (recorded by
    /// [`Partitioning::degraded`]) and its time: a later reconstruction starts from them moved
    /// along their velocities. Not from the last reconstruction's: that may be a trial point whose
    /// velocities are far off (an explicit method's first-step probe on a stiff system).
    anchor_q: Vec<f64>,
    anchor_qd: Vec<f64>,
    anchor_t: Option<f64>,
    phi: Vec<f64>,
    jac_values: Vec<f64>,
    jac: Vec<f64>,
    rows: Vec<f64>,
    /// The factorization of Φ_u, its order and fill analysed when the partition is chosen (and again
    /// if a refactorization finds the order no longer fits).
    dep_lu: Option<SparseLu>,
    /// `(entry of Φ_q's pattern, slot in dep_lu)` for the entries in dependent columns.
    dep_entries: Vec<(usize, usize)>,
    dep_lu_valid: bool,
    /// Φ_u was singular at the last [`Partitioning::degraded`] check.
    singular: bool,
    newton_iterations: usize,
}

impl Partitioning {
    /// The partition of `model` at `q` (time `t`), chosen by [`Partitioning::repartition`].
    pub fn new<M: Model + ?Sized>(model: &M, q: &[f64], t: f64) -> Result<Self, StepError> {
        let layout = model.layout();
        let (n, m) = (layout.coordinates(), layout.constraints());
        let mut partitioning = Partitioning {
            n,
            m,
            dependent: Vec::new(),
            independent: (0..n).collect(),
            reference_ratio: 1.0,
            q: q.to_vec(),
            qd: vec![0.0; n],
            reconstructed_at: None,
            anchor_q: q.to_vec(),
            anchor_qd: vec![0.0; n],
            anchor_t: None,
            phi: vec![0.0; m],
            jac_values: vec![0.0; model.jacobian_pattern().len()],
            jac: vec![0.0; m * n],
            rows: vec![0.0; m],
            dep_lu: None,
            dep_entries: Vec::new(),
            dep_lu_valid: false,
            singular: false,
            newton_iterations: 0,
        };
        partitioning.repartition(model, q, t)?;
        Ok(partitioning)
    }

    /// Independent coordinates (indices into `q`).
    pub fn independent(&self) -> &[usize] {
        &self.independent
    }

    /// Length of the ODE state, `2 (n − m)`.
    pub fn state_len(&self) -> usize {
        2 * self.independent.len()
    }

    /// The ODE state `(v, v̇)` of the full `(q, q̇)`.
    pub fn state_of(&self, q: &[f64], qd: &[f64], y: &mut [f64]) {
        let k = self.independent.len();
        for (i, &c) in self.independent.iter().enumerate() {
            y[i] = q[c];
            y[k + i] = qd[c];
        }
    }

    /// The full coordinates and velocities of the last [`Partitioning::reconstruct`].
    pub fn coordinates(&self) -> (&[f64], &[f64]) {
        (&self.q, &self.qd)
    }

    /// The ODE derivative `(v̇, v̈)` from the accelerations `q̈` at the last reconstruction.
    pub fn derivative(&self, qdd: &[f64], dy: &mut [f64]) {
        let k = self.independent.len();
        for (i, &c) in self.independent.iter().enumerate() {
            dy[i] = self.qd[c];
            dy[k + i] = qdd[c];
        }
    }

    /// Newton iterations on the dependent coordinates so far.
    pub fn newton_iterations(&self) -> usize {
        self.newton_iterations
    }

    /// Refactors Φ_u at the last reconstruction (an accepted step's end, which later
    /// reconstructions start from), unless that reconstruction ended by factoring it there, and
    /// says whether the partition's conditioning has degraded there, so that the loop re-partitions before a Newton iteration meets a singular Φ_u (an
    /// independent coordinate at its extremum, such as the Euler parameter `e3` of a crank where
    /// `e0` passes through zero). A singular Φ_u counts as degraded.
    pub fn degraded<M: Model + ?Sized>(&mut self, model: &M, t: f64) -> Result<bool, StepError> {
        self.anchor_q.copy_from_slice(&self.q);
        self.anchor_qd.copy_from_slice(&self.qd);
        self.anchor_t = Some(t);
        // a successful reconstruction at `t` ends with Φ_u factored at its solution
        if self.reconstructed_at == Some(t) && self.dep_lu_valid {
            return Ok(self.needs_repartition());
        }
        match self.factor_dependent(model, t) {
            Ok(()) => Ok(self.needs_repartition()),
            Err(StepError::SingularJacobian { .. }) => {
                self.singular = true;
                Ok(true)
            }
            Err(e) => Err(e),
        }
    }

    /// Whether the partition's conditioning has degraded (checked at the last factorization of Φ_u,
    /// which [`Partitioning::degraded`] refreshes).
    pub fn needs_repartition(&self) -> bool {
        self.singular
            || match &self.dep_lu {
                Some(lu) if self.dep_lu_valid => {
                    let (lo, hi) = lu.pivot_range();
                    lo / hi < REPARTITION_RATIO * self.reference_ratio
                }
                _ => false,
            }
    }

    /// Chooses the dependent coordinates as the pivot columns of a full-pivoting LU of Φ_q(q).
    pub fn repartition<M: Model + ?Sized>(
        &mut self,
        model: &M,
        q: &[f64],
        t: f64,
    ) -> Result<(), StepError> {
        let (n, m) = (self.n, self.m);
        dense_jacobian(model, q, t, &mut self.jac_values, &mut self.jac);
        let a = &mut self.jac;
        let mut cols: Vec<usize> = (0..n).collect();
        let mut biggest = 0.0f64;
        for k in 0..m {
            let (mut br, mut bc, mut bv) = (k, k, 0.0f64);
            for r in k..m {
                for c in k..n {
                    let v = a[r * n + cols[c]].abs();
                    if v > bv {
                        (br, bc, bv) = (r, c, v);
                    }
                }
            }
            biggest = biggest.max(bv);
            if bv <= 1e-12 * biggest || bv == 0.0 {
                return Err(StepError::SingularJacobian { t, column: k });
            }
            if br != k {
                for c in 0..n {
                    a.swap(k * n + c, br * n + c);
                }
            }
            cols.swap(k, bc);
            let pivot = a[k * n + cols[k]];
            for r in k + 1..m {
                let f = a[r * n + cols[k]] / pivot;
                if f != 0.0 {
                    for c in k..n {
                        let col = cols[c];
                        a[r * n + col] -= f * a[k * n + col];
                    }
                }
            }
        }
        let mut dependent = cols[..m].to_vec();
        let mut independent = cols[m..].to_vec();
        dependent.sort_unstable();
        independent.sort_unstable();
        self.dependent = dependent;
        self.independent = independent;
        self.reference_ratio = 1.0;
        self.singular = false;
        self.q.copy_from_slice(q);
        self.reconstructed_at = None;
        self.dep_lu = None;
        self.factor_dependent(model, t)?;
        if let Some(lu) = &self.dep_lu {
            let (lo, hi) = lu.pivot_range();
            self.reference_ratio = lo / hi;
        }
        Ok(())
    }

    /// Factors Φ_u at `self.q` with the analysed order, analysing it first (threshold pivoting at
    /// these values) when there is none or it no longer fits.
    fn factor_dependent<M: Model + ?Sized>(&mut self, model: &M, t: f64) -> Result<(), StepError> {
        model.jacobian_values(&self.q, t, &mut self.jac_values);
        self.dep_lu_valid = false;
        let refactored = match &mut self.dep_lu {
            Some(lu) => load_and_factor(lu, &self.dep_entries, &self.jac_values).is_ok(),
            None => false,
        };
        if !refactored {
            let singular = |SingularMatrix { column }| StepError::SingularJacobian { t, column };
            let mut column_of = vec![None; self.n];
            for (j, &c) in self.dependent.iter().enumerate() {
                column_of[c] = Some(j);
            }
            let (mut entries, mut pattern, mut values) = (Vec::new(), Vec::new(), Vec::new());
            for (k, &(r, c)) in model.jacobian_pattern().iter().enumerate() {
                if let Some(j) = column_of[c] {
                    entries.push(k);
                    pattern.push((r, j));
                    values.push(self.jac_values[k]);
                }
            }
            let mut lu = SparseLu::analyse(self.m, &pattern, &values, Pivoting::Threshold)
                .map_err(singular)?;
            self.dep_entries = entries
                .iter()
                .zip(&pattern)
                .map(|(&k, &(r, j))| (k, lu.slot(r, j).expect("the pattern was analysed")))
                .collect();
            load_and_factor(&mut lu, &self.dep_entries, &self.jac_values).map_err(singular)?;
            self.dep_lu = Some(lu);
        }
        self.dep_lu_valid = true;
        Ok(())
    }

    /// Solves for the dependent coordinates and velocities given the independent ones in `y`;
    /// the result is in [`Partitioning::coordinates`]. The positions start from the last
    /// reconstruction's at the same `t` (a corrector after its predictor), else from the last
    /// accepted step end's moved along its dependent velocities to `t`, and take chord iterations
    /// with the last Φ_u factorization (refreshed whenever an iteration on an older one contracts
    /// slowly); Φ_u is then factored at the solution, which solves `Φ_u u̇ = −Φ_v v̇` directly and
    /// keeps the next reconstruction's chord iterations on a fresh matrix. The same `(t, y)` again
    /// (a step's end after its last stage) costs nothing.
    pub fn reconstruct<M: Model + ?Sized>(
        &mut self,
        model: &M,
        t: f64,
        y: &[f64],
    ) -> Result<(), StepError> {
        let k = self.independent.len();
        let mut pairs = self.independent.iter().enumerate();
        let same = pairs.all(|(i, &c)| self.q[c] == y[i] && self.qd[c] == y[k + i]);
        if same && self.reconstructed_at == Some(t) {
            return Ok(());
        }
        let same_time = self.reconstructed_at.take() == Some(t);
        if let Some(anchor) = self.anchor_t.filter(|&a| !same_time && t >= a) {
            let dt = t - anchor;
            for &c in &self.dependent {
                self.q[c] = self.anchor_q[c] + dt * self.anchor_qd[c];
            }
        }
        for (i, &c) in self.independent.iter().enumerate() {
            self.q[c] = y[i];
            self.qd[c] = y[k + i];
        }
        // positions
        let mut previous = f64::INFINITY;
        let mut refreshed = false;
        for iteration in 0..=MAX_NEWTON {
            model.constraints(&self.q, t, &mut self.phi);
            let residual = self.phi.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            if !residual.is_finite() {
                return Err(StepError::NonFinite { t });
            }
            if residual <= POSITION_TOLERANCE {
                break;
            }
            if iteration == MAX_NEWTON {
                return Err(StepError::ConstraintNewton {
                    t,
                    iterations: iteration,
                    residual,
                });
            }
            // a fresh matrix that still contracts slowly is Newton far from the solution: keep it
            refreshed = !self.dep_lu_valid || (residual > 0.1 * previous && !refreshed);
            if refreshed {
                self.factor_dependent(model, t)?;
            }
            previous = residual;
            if let Some(lu) = &mut self.dep_lu {
                lu.solve(&mut self.phi);
            }
            for (j, &c) in self.dependent.iter().enumerate() {
                self.q[c] -= self.phi[j];
            }
            self.newton_iterations += 1;
            if max_abs(&self.phi) <= ROUNDOFF * (1.0 + max_abs(&self.q)) {
                break;
            }
        }
        // velocities: Φ_u u̇ = −Φ_v v̇ with Φ_u factored here, refined against the exact Φ_q
        self.factor_dependent(model, t)?;
        let scale = 1.0 + self.qd.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let mut refreshed = true;
        let mut previous = f64::INFINITY;
        for iteration in 0..=MAX_NEWTON {
            jacobian_times(model, &self.jac_values, &self.qd, &mut self.rows);
            let residual = self.rows.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            if residual <= VELOCITY_TOLERANCE * scale {
                break;
            }
            if iteration == MAX_NEWTON || !residual.is_finite() {
                return Err(StepError::ConstraintNewton {
                    t,
                    iterations: iteration,
                    residual,
                });
            }
            if residual > 0.1 * previous && !refreshed {
                self.factor_dependent(model, t)?;
                refreshed = true;
            }
            previous = residual;
            if let Some(lu) = &mut self.dep_lu {
                lu.solve(&mut self.rows);
            }
            for (j, &c) in self.dependent.iter().enumerate() {
                self.qd[c] -= self.rows[j];
            }
        }
        self.reconstructed_at = Some(t);
        Ok(())
    }
}

/// Loads Φ_u's `entries` (`(entry of Φ_q, slot)`) from Φ_q's `values` into `lu` and factors it.
fn load_and_factor(
    lu: &mut SparseLu,
    entries: &[(usize, usize)],
    values: &[f64],
) -> Result<(), SingularMatrix> {
    let a = lu.values_mut();
    a.fill(0.0);
    for &(k, slot) in entries {
        a[slot] += values[k];
    }
    lu.factor()
}
