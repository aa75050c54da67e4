//! Turning the index-3 equations of motion (`M q̈ + Φ_qᵀ λ = Q`, `Φ(q) = 0`) into an ODE the
//! integrators of [`crate::integrate`] can step, and keeping the numerical solution on the constraint
//! manifold. [`MechanismOde`] is that ODE; [`ConstraintHandling`] says how:
//!
//! - [`ConstraintHandling::Partitioning`] (Haug's generalized coordinate partitioning, the seed
//!   paper's choice): an LU of Φ_q with full pivoting splits `q` into `m` dependent coordinates `u`
//!   (the pivot columns) and `n − m` independent `v`. The ODE state is `(v, v̇)`; every evaluation
//!   solves `Φ(u, v) = 0` for `u` by Newton and `Φ_u u̇ = −Φ_v v̇` for `u̇`, then takes `v̈` from the
//!   accelerations. `Φ = 0` and `Φ_q q̇ = 0` hold to the Newton tolerance at every point. When the
//!   conditioning of Φ_u degrades (its smallest LU pivot relative to the largest falls below a tenth of
//!   its value at the last partition) [`MechanismOde::needs_repartition`] says so and the simulation loop
//!   re-partitions and restarts the integrator.
//! - [`ConstraintHandling::Projection`]: the state is `(q, q̇)`; after every accepted step the positions
//!   are corrected by Gauss–Newton minimum-norm steps `Δq = −Φ_qᵀ (Φ_q Φ_qᵀ)⁻¹ Φ` and the velocities
//!   projected onto `Φ_q q̇ = 0` the same way. The normalization rows `pᵀp − 1` are part of Φ, so the
//!   Euler-parameter norms are restored by the same correction.
//! - [`ConstraintHandling::Baumgarte`]: the state is `(q, q̇)`; the acceleration equation is stabilized,
//!   `Φ_q q̈ = γ − 2α Φ̇ − β² Φ`, by adding the correction `Δq̈` of the KKT system
//!   `[M Φ_qᵀ; Φ_q 0] [Δq̈; μ] = [0; −2α Φ̇ − β² Φ]` (a dense `(n+m)` LU per evaluation: for comparison,
//!   not for speed).
//! - [`ConstraintHandling::None`]: the state is `(q, q̇)` and nothing is done: the drift shows.
//!
//! The joint constraints of the contract (dot-1, dot-2, spherical, distance) do not depend on time
//! explicitly; the velocity equations here use that (`Φ_t = 0`).

// Index loops over several parallel arrays read closer to the formulas than zipped iterators.
#![allow(clippy::needless_range_loop)]

use crate::forces::{actuator_potential, apply_load, load_potential};
use crate::integrate::{OdeSystem, StepError};
use crate::linalg::{DenseLu, SingularMatrix};
use crate::Model;
use model_spec::Load;

/// Tolerance of the Newton iterations on `Φ = 0` (max-norm of Φ; the rows are in m, m² or
/// dimensionless).
pub const POSITION_TOLERANCE: f64 = 1e-13;
/// Tolerance on `Φ_q q̇` relative to `1 + ‖q̇‖∞` (m/s or 1/s).
pub const VELOCITY_TOLERANCE: f64 = 1e-13;
/// A Newton correction this small relative to `1 + ‖q‖∞` means the residual is at round-off level
/// (for scenes whose coordinates are too large for [`POSITION_TOLERANCE`] to be reachable).
const ROUNDOFF: f64 = 4.0 * f64::EPSILON;
/// Newton iterations before a [`StepError::ConstraintNewton`].
const MAX_NEWTON: usize = 20;
/// Re-partition when Φ_u's pivot ratio falls below this fraction of its value at partition time.
const REPARTITION_RATIO: f64 = 0.1;

/// How the constraints are kept (see the module documentation).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ConstraintHandling {
    /// Generalized coordinate partitioning (integrate the independent coordinates only).
    Partitioning,
    /// Full coordinates, projected onto `Φ = 0`, `Φ_q q̇ = 0` after every step.
    Projection,
    /// Full coordinates with Baumgarte stabilization of the acceleration equation.
    Baumgarte {
        /// Velocity feedback `α`, 1/s.
        alpha: f64,
        /// Position feedback `β`, 1/s.
        beta: f64,
    },
    /// Full coordinates, no correction (shows the drift).
    None,
}

impl ConstraintHandling {
    /// The command-line name (`partitioning`, `projection`, `baumgarte`, `none`).
    pub fn name(&self) -> &'static str {
        match self {
            ConstraintHandling::Partitioning => "partitioning",
            ConstraintHandling::Projection => "projection",
            ConstraintHandling::Baumgarte { .. } => "baumgarte",
            ConstraintHandling::None => "none",
        }
    }

    /// The handling called `name`; Baumgarte with `α = β = 10 /s`.
    pub fn from_name(name: &str) -> Option<Self> {
        Some(match name {
            "partitioning" => ConstraintHandling::Partitioning,
            "projection" => ConstraintHandling::Projection,
            "baumgarte" => ConstraintHandling::Baumgarte {
                alpha: 10.0,
                beta: 10.0,
            },
            "none" => ConstraintHandling::None,
            _ => return None,
        })
    }
}

/// What a run adds to the model's own forces, evaluated at every right-hand side.
pub trait Inputs {
    /// The actuator forces `u` (N, one per actuator) at `(t, q, q̇)`; an error (e.g. a controller
    /// asked past the event it waits for) stops the run with [`StepError::Inputs`].
    fn actuator_forces(
        &mut self,
        t: f64,
        q: &[f64],
        qd: &[f64],
        u: &mut [f64],
    ) -> Result<(), String>;

    /// Adds further generalized forces (wind, …) to `out` (n entries). Default: none.
    fn add_forces(&mut self, _t: f64, _q: &[f64], _qd: &[f64], _out: &mut [f64]) {}

    /// The potential energy (J) of the forces these inputs apply, when they have one (constant
    /// actuator forces, constant point loads); `None` (the default) when they do work that no
    /// potential accounts for. Decides whether a run's energy is checked for drift.
    fn potential(&self, _scene: &model_spec::Scene, _q: &[f64]) -> Option<f64> {
        None
    }
}

/// Constant actuator forces and constant loads (the `held` and `free` runs of a scene).
#[derive(Clone, Debug, PartialEq)]
pub struct ConstantInputs {
    /// Actuator forces, N.
    pub u: Vec<f64>,
    /// Loads beside the scene's own (a run's `loads`).
    pub loads: Vec<Load>,
}

impl ConstantInputs {
    /// Constant actuator forces `u` (N) and no extra loads.
    pub fn new(u: Vec<f64>) -> Self {
        ConstantInputs {
            u,
            loads: Vec::new(),
        }
    }
}

impl Inputs for ConstantInputs {
    fn actuator_forces(
        &mut self,
        _t: f64,
        _q: &[f64],
        _qd: &[f64],
        u: &mut [f64],
    ) -> Result<(), String> {
        u.copy_from_slice(&self.u);
        Ok(())
    }

    fn add_forces(&mut self, _t: f64, q: &[f64], _qd: &[f64], out: &mut [f64]) {
        for load in &self.loads {
            apply_load(q, load, out);
        }
    }

    fn potential(&self, scene: &model_spec::Scene, q: &[f64]) -> Option<f64> {
        let mut potential = actuator_potential(scene, q, &self.u);
        for load in &self.loads {
            potential += load_potential(q, load)?;
        }
        Some(potential)
    }
}

/// Gauss–Newton projection onto the constraint manifold: positions by minimum-norm corrections
/// `Δq = −Φ_qᵀ (Φ_q Φ_qᵀ)⁻¹ Φ` until `‖Φ‖∞ ≤` [`POSITION_TOLERANCE`] (the normalization rows included,
/// so Euler-parameter norms too), then velocities `q̇ ← q̇ − Φ_qᵀ (Φ_q Φ_qᵀ)⁻¹ Φ_q q̇`, refined until
/// `‖Φ_q q̇‖∞ ≤` [`VELOCITY_TOLERANCE`] `(1 + ‖q̇‖∞)`. The `m × m` normal matrix is formed from the
/// sparse entries of Φ_q; its dense LU (`m³/3` flops) is kept from one projection to the next and
/// refreshed only when an iteration contracts by less than 10 (the corrections stay on the manifold;
/// with a slightly old matrix they are minimum-norm only to first order).
#[derive(Clone, Debug)]
pub struct Projector {
    phi: Vec<f64>,
    jac_values: Vec<f64>,
    /// `(index into Φ_q Φ_qᵀ, entry k, entry l)` for every pair of Φ_q entries in one column.
    products: Vec<(usize, usize, usize)>,
    rows: Vec<f64>,
    correction: Vec<f64>,
    normal_lu: DenseLu,
    /// Whether `normal_lu` holds a factorization (of a nearby state: the iterations refresh it when
    /// they contract slowly).
    factored: bool,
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
        let mut products = Vec::new();
        for entries in &by_column {
            for &(r, k) in entries {
                for &(s, l) in entries {
                    products.push((r * m + s, k, l));
                }
            }
        }
        Projector {
            phi: vec![0.0; m],
            jac_values: vec![0.0; pattern.len()],
            products,
            rows: vec![0.0; m],
            correction: vec![0.0; n],
            normal_lu: DenseLu::new(m),
            factored: false,
            newton_iterations: 0,
        }
    }

    /// Gauss–Newton iterations so far.
    pub fn newton_iterations(&self) -> usize {
        self.newton_iterations
    }

    /// Projects `q` onto `Φ(q, t) = 0` and `q̇` onto `Φ_q q̇ = 0`, in place.
    pub fn project<M: Model + ?Sized>(
        &mut self,
        model: &M,
        t: f64,
        q: &mut [f64],
        qd: &mut [f64],
    ) -> Result<(), StepError> {
        let mut previous = f64::INFINITY;
        for iteration in 0..=MAX_NEWTON {
            model.constraints(q, t, &mut self.phi);
            let residual = max_abs(&self.phi);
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
            model.jacobian_values(q, t, &mut self.jac_values);
            if !self.factored || residual > 0.1 * previous {
                self.factor_normal(t)?;
            }
            previous = residual;
            self.normal_lu.solve(&mut self.phi);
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
        // velocities against the exact Φ_q at the corrected positions
        model.jacobian_values(q, t, &mut self.jac_values);
        if !self.factored {
            self.factor_normal(t)?;
        }
        let scale = 1.0 + max_abs(qd);
        let mut previous = f64::INFINITY;
        for iteration in 0..=MAX_NEWTON {
            jacobian_times(model, &self.jac_values, qd, &mut self.rows);
            let residual = max_abs(&self.rows);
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
            if residual > 0.1 * previous {
                self.factor_normal(t)?;
            }
            previous = residual;
            self.normal_lu.solve(&mut self.rows);
            for (&(r, c), v) in model.jacobian_pattern().iter().zip(&self.jac_values) {
                qd[c] -= v * self.rows[r];
            }
        }
        Ok(())
    }

    /// Factors `Φ_q Φ_qᵀ`, formed from the sparse entries in `jac_values`.
    fn factor_normal(&mut self, t: f64) -> Result<(), StepError> {
        let a = self.normal_lu.matrix_mut();
        a.fill(0.0);
        for &(index, k, l) in &self.products {
            a[index] += self.jac_values[k] * self.jac_values[l];
        }
        self.factored = false;
        self.normal_lu
            .factor()
            .map_err(|SingularMatrix { column }| StepError::SingularJacobian { t, column })?;
        self.factored = true;
        Ok(())
    }
}

/// The largest absolute entry (0 for an empty slice; NaN propagates as non-finite).
pub(crate) fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(
        0.0f64,
        |a, x| if x.is_nan() { f64::NAN } else { a.max(x.abs()) },
    )
}

/// Φ_q(q) as a dense row-major `m × n` matrix into `jac` (its sparse values into `values`).
fn dense_jacobian<M: Model + ?Sized>(
    model: &M,
    q: &[f64],
    t: f64,
    values: &mut [f64],
    jac: &mut [f64],
) {
    let n = model.layout().coordinates();
    model.jacobian_values(q, t, values);
    jac.fill(0.0);
    for (&(r, c), v) in model.jacobian_pattern().iter().zip(values.iter()) {
        jac[r * n + c] += v;
    }
}

/// `Φ_q q̇` into `rows` (m entries), from the sparse `values` of Φ_q.
pub(crate) fn jacobian_times<M: Model + ?Sized>(
    model: &M,
    values: &[f64],
    qd: &[f64],
    rows: &mut [f64],
) {
    rows.fill(0.0);
    for (&(r, c), v) in model.jacobian_pattern().iter().zip(values) {
        rows[r] += v * qd[c];
    }
}

/// The current split of the coordinates.
#[derive(Clone, Debug)]
struct Partition {
    dependent: Vec<usize>,
    independent: Vec<usize>,
    reference_ratio: f64,
}

/// The equations of motion of a [`Model`] as an [`OdeSystem`] (see the module documentation).
pub struct MechanismOde<'a, M: Model + ?Sized, I: Inputs + ?Sized> {
    model: &'a M,
    inputs: &'a mut I,
    handling: ConstraintHandling,
    n: usize,
    m: usize,
    partition: Partition,
    q: Vec<f64>,
    qd: Vec<f64>,
    u: Vec<f64>,
    forces: Vec<f64>,
    qdd: Vec<f64>,
    lambda: Vec<f64>,
    phi: Vec<f64>,
    jac_values: Vec<f64>,
    jac: Vec<f64>,
    kkt_rhs: Vec<f64>,
    mass: Vec<f64>,
    rows: Vec<f64>,
    dep_lu: DenseLu,
    dep_lu_valid: bool,
    projector: Projector,
    kkt_lu: DenseLu,
    newton_iterations: usize,
}

impl<'a, M: Model + ?Sized, I: Inputs + ?Sized> MechanismOde<'a, M, I> {
    /// The ODE of `model` with the run's `inputs`, handled as `handling`; for partitioning the first
    /// partition is made at `q0`.
    pub fn new(
        model: &'a M,
        inputs: &'a mut I,
        handling: ConstraintHandling,
        q0: &[f64],
        t0: f64,
    ) -> Result<Self, StepError> {
        let layout = model.layout();
        let (n, m) = (layout.coordinates(), layout.constraints());
        let v = |k: usize| vec![0.0; k];
        let mut ode = MechanismOde {
            model,
            inputs,
            handling,
            n,
            m,
            partition: Partition {
                dependent: Vec::new(),
                independent: (0..n).collect(),
                reference_ratio: 1.0,
            },
            q: q0.to_vec(),
            qd: v(n),
            u: v(layout.actuators()),
            forces: v(n),
            qdd: v(n),
            lambda: v(m),
            phi: v(m),
            jac_values: v(model.jacobian_pattern().len()),
            jac: v(m * n),
            kkt_rhs: v(
                if matches!(handling, ConstraintHandling::Baumgarte { .. }) {
                    n + m
                } else {
                    0
                },
            ),
            mass: v(16 * layout.bodies()),
            rows: v(m.max(n)),
            dep_lu: DenseLu::new(if handling == ConstraintHandling::Partitioning {
                m
            } else {
                0
            }),
            dep_lu_valid: false,
            projector: Projector::new(model),
            kkt_lu: DenseLu::new(
                if matches!(handling, ConstraintHandling::Baumgarte { .. }) {
                    n + m
                } else {
                    0
                },
            ),
            newton_iterations: 0,
        };
        if handling == ConstraintHandling::Partitioning {
            ode.repartition(q0, t0)?;
        }
        Ok(ode)
    }

    /// The model.
    pub fn model(&self) -> &M {
        self.model
    }

    /// The handling in use.
    pub fn handling(&self) -> ConstraintHandling {
        self.handling
    }

    /// The run's inputs (for events that change them).
    pub fn inputs_mut(&mut self) -> &mut I {
        self.inputs
    }

    /// Newton iterations on the constraints so far (dependent coordinates or projections).
    pub fn newton_iterations(&self) -> usize {
        self.newton_iterations + self.projector.newton_iterations()
    }

    /// Length of the ODE state: `2 (n − m)` when partitioned, else `2 n`.
    pub fn state_len(&self) -> usize {
        2 * self.partition.independent.len()
    }

    /// Independent coordinates of the current partition (indices into `q`).
    pub fn independent(&self) -> &[usize] {
        &self.partition.independent
    }

    /// The ODE state of the full `(q, q̇)`.
    pub fn state_of(&self, q: &[f64], qd: &[f64], y: &mut [f64]) {
        let k = self.partition.independent.len();
        for (i, &c) in self.partition.independent.iter().enumerate() {
            y[i] = q[c];
            y[k + i] = qd[c];
        }
    }

    /// The full `(q, q̇)` of the ODE state `y` at `t` (for partitioning: solves for the dependent
    /// coordinates and velocities).
    pub fn full_state(
        &mut self,
        t: f64,
        y: &[f64],
        q: &mut [f64],
        qd: &mut [f64],
    ) -> Result<(), StepError> {
        if self.handling == ConstraintHandling::Partitioning {
            self.reconstruct(t, y)?;
            q.copy_from_slice(&self.q);
            qd.copy_from_slice(&self.qd);
        } else {
            q.copy_from_slice(&y[..self.n]);
            qd.copy_from_slice(&y[self.n..]);
        }
        Ok(())
    }

    /// Whether the partition's conditioning has degraded (checked at the last factorization of Φ_u).
    pub fn needs_repartition(&self) -> bool {
        if self.handling != ConstraintHandling::Partitioning || !self.dep_lu_valid {
            return false;
        }
        let (lo, hi) = self.dep_lu.pivot_range();
        lo / hi < REPARTITION_RATIO * self.partition.reference_ratio
    }

    /// Chooses the dependent coordinates as the pivot columns of a full-pivoting LU of Φ_q(q).
    pub fn repartition(&mut self, q: &[f64], t: f64) -> Result<(), StepError> {
        let (n, m) = (self.n, self.m);
        self.dense_jacobian(q, t);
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
        self.partition = Partition {
            dependent,
            independent,
            reference_ratio: 1.0,
        };
        self.q.copy_from_slice(q);
        self.factor_dependent(t)?;
        let (lo, hi) = self.dep_lu.pivot_range();
        self.partition.reference_ratio = lo / hi;
        Ok(())
    }

    fn dense_jacobian(&mut self, q: &[f64], t: f64) {
        dense_jacobian(self.model, q, t, &mut self.jac_values, &mut self.jac);
    }

    fn jacobian_times(&mut self, qd: &[f64]) {
        jacobian_times(self.model, &self.jac_values, qd, &mut self.rows[..self.m]);
    }

    /// Factors Φ_u at `self.q`.
    fn factor_dependent(&mut self, t: f64) -> Result<(), StepError> {
        let q = std::mem::take(&mut self.q);
        self.dense_jacobian(&q, t);
        self.q = q;
        let m = self.m;
        let mat = self.dep_lu.matrix_mut();
        for r in 0..m {
            for (j, &c) in self.partition.dependent.iter().enumerate() {
                mat[r * m + j] = self.jac[r * self.n + c];
            }
        }
        self.dep_lu
            .factor()
            .map_err(|SingularMatrix { column }| StepError::SingularJacobian { t, column })?;
        self.dep_lu_valid = true;
        Ok(())
    }

    /// Solves for the dependent coordinates and velocities given the independent ones in `y`
    /// (chord iterations with the last Φ_u factorization, refreshed when they contract slowly).
    fn reconstruct(&mut self, t: f64, y: &[f64]) -> Result<(), StepError> {
        let k = self.partition.independent.len();
        for (i, &c) in self.partition.independent.iter().enumerate() {
            self.q[c] = y[i];
            self.qd[c] = y[k + i];
        }
        // positions
        let mut previous = f64::INFINITY;
        let mut refreshed = false;
        for iteration in 0..=MAX_NEWTON {
            self.model.constraints(&self.q, t, &mut self.phi);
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
            if !self.dep_lu_valid || (residual > 0.1 * previous && !refreshed) {
                self.factor_dependent(t)?;
                refreshed = true;
            }
            previous = residual;
            self.dep_lu.solve(&mut self.phi);
            for (j, &c) in self.partition.dependent.iter().enumerate() {
                self.q[c] -= self.phi[j];
            }
            self.newton_iterations += 1;
            if max_abs(&self.phi) <= ROUNDOFF * (1.0 + max_abs(&self.q)) {
                break;
            }
        }
        // velocities: Φ_u u̇ = −Φ_v v̇, refined against the exact Φ_q
        let q = std::mem::take(&mut self.q);
        self.model.jacobian_values(&q, t, &mut self.jac_values);
        self.q = q;
        let scale = 1.0 + self.qd.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let mut refreshed = false;
        let mut previous = f64::INFINITY;
        for iteration in 0..=MAX_NEWTON {
            let qd = std::mem::take(&mut self.qd);
            self.jacobian_times(&qd);
            self.qd = qd;
            let residual = self.rows[..self.m]
                .iter()
                .fold(0.0f64, |a, v| a.max(v.abs()));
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
                self.factor_dependent(t)?;
                refreshed = true;
            }
            previous = residual;
            self.dep_lu.solve(&mut self.rows[..self.m]);
            for (j, &c) in self.partition.dependent.iter().enumerate() {
                self.qd[c] -= self.rows[j];
            }
        }
        Ok(())
    }

    /// `q̈` at `(t, q, q̇)` into `self.qdd`.
    fn accelerations(&mut self, t: f64, q: &[f64], qd: &[f64]) -> Result<(), StepError> {
        self.inputs
            .actuator_forces(t, q, qd, &mut self.u)
            .map_err(|message| StepError::Inputs { t, message })?;
        self.model
            .applied_forces(q, qd, t, &self.u, &mut self.forces);
        self.inputs.add_forces(t, q, qd, &mut self.forces);
        self.model
            .accelerations(q, qd, t, &self.forces, &mut self.qdd, &mut self.lambda)?;
        if let ConstraintHandling::Baumgarte { alpha, beta } = self.handling {
            self.baumgarte(t, q, qd, alpha, beta)?;
        }
        Ok(())
    }

    fn baumgarte(
        &mut self,
        t: f64,
        q: &[f64],
        qd: &[f64],
        alpha: f64,
        beta: f64,
    ) -> Result<(), StepError> {
        let (n, m) = (self.n, self.m);
        self.model.constraints(q, t, &mut self.phi);
        self.dense_jacobian(q, t);
        self.jacobian_times(qd);
        self.model.mass_blocks(q, &mut self.mass);
        let size = n + m;
        let masses = &self.model.layout().body_masses;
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
            self.qdd[i] += rhs[i];
        }
        Ok(())
    }
}

impl<M: Model + ?Sized, I: Inputs + ?Sized> OdeSystem for MechanismOde<'_, M, I> {
    fn dim(&self) -> usize {
        self.state_len()
    }

    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), StepError> {
        if self.handling == ConstraintHandling::Partitioning {
            self.reconstruct(t, y)?;
            let (q, qd) = (std::mem::take(&mut self.q), std::mem::take(&mut self.qd));
            let result = self.accelerations(t, &q, &qd);
            self.q = q;
            self.qd = qd;
            result?;
            let k = self.partition.independent.len();
            for (i, &c) in self.partition.independent.iter().enumerate() {
                dy[i] = self.qd[c];
                dy[k + i] = self.qdd[c];
            }
        } else {
            let n = self.n;
            self.accelerations(t, &y[..n], &y[n..])?;
            dy[..n].copy_from_slice(&y[n..]);
            dy[n..].copy_from_slice(&self.qdd);
        }
        Ok(())
    }

    fn project(&mut self, t: f64, y: &mut [f64]) -> Result<bool, StepError> {
        if self.handling == ConstraintHandling::Projection {
            let (q, qd) = y.split_at_mut(self.n);
            self.projector.project(self.model, t, q, qd)?;
            Ok(true)
        } else {
            Ok(false)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::integrate::{Adams, Integrator, Method, StepSettings};
    use crate::test_scenes::pendulum;

    /// Runs the pendulum (tilted 0.4 rad, spinning at 2 rad/s, with a sideways kick so that it moves
    /// in 3-D) to `t_end`; returns the final `q` and the largest |Φ| and |pᵀp − 1| seen at the steps.
    fn run(
        integrator: &mut dyn Integrator,
        handling: ConstraintHandling,
        t_end: f64,
    ) -> (Vec<f64>, f64, f64) {
        let (model, q0, mut qd0) = pendulum(0.4, 2.0);
        qd0[0] += 0.3; // a kick along x, not consistent with the joint: made consistent below
        let mut inputs = ConstantInputs::new(vec![]);
        let mut ode = MechanismOde::new(&model, &mut inputs, handling, &q0, 0.0).unwrap();
        // consistent initial velocities: project q̇0 onto Φ_q q̇ = 0
        let mut y_full = [q0.clone(), qd0.clone()].concat();
        {
            let (q, qd) = y_full.split_at_mut(7);
            Projector::new(&model).project(&model, 0.0, q, qd).unwrap();
        }
        let (qs, qds) = y_full.split_at(7);
        let mut y = vec![0.0; ode.state_len()];
        ode.state_of(qs, qds, &mut y);
        integrator.start(&mut ode, 0.0, &y).unwrap();
        let (mut q, mut qd) = (vec![0.0; 7], vec![0.0; 7]);
        let mut phi = vec![0.0; 4];
        let (mut max_phi, mut max_norm) = (0.0f64, 0.0f64);
        while integrator.t() < t_end {
            integrator.step(&mut ode, t_end).unwrap();
            ode.full_state(integrator.t(), integrator.y(), &mut q, &mut qd)
                .unwrap();
            model.constraints(&q, integrator.t(), &mut phi);
            max_phi = max_phi.max(phi[..3].iter().fold(0.0, |a, v| a.max(v.abs())));
            max_norm = max_norm.max(phi[3].abs());
        }
        (q, max_phi, max_norm)
    }

    fn tight_reference(t_end: f64) -> Vec<f64> {
        let settings = StepSettings {
            rtol: 1e-13,
            atol: 1e-13,
            ..StepSettings::default()
        };
        let mut reference = Method::Dopri5.build(6, settings);
        run(reference.as_mut(), ConstraintHandling::Partitioning, t_end).0
    }

    #[test]
    fn partitioned_pendulum_converges_at_each_methods_order() {
        let t_end = 3.0;
        let reference = tight_reference(t_end);
        let steps = [0.04, 0.02, 0.01];
        type Make = Box<dyn Fn(StepSettings) -> Box<dyn Integrator>>;
        let methods: Vec<(&str, f64, Make)> = vec![
            ("rk4", 4.0, Box::new(|s| Method::Rk4.build(6, s))),
            ("dopri5", 5.0, Box::new(|s| Method::Dopri5.build(6, s))),
            ("radau5", 5.0, Box::new(|s| Method::Radau5.build(6, s))),
            (
                "adams k=3",
                4.0,
                Box::new(|s| Box::new(Adams::with_orders(6, s, 3, 3))),
            ),
        ];
        for (name, theory, make) in methods {
            let errors: Vec<f64> = steps
                .iter()
                .map(|&h| {
                    let settings = StepSettings {
                        fixed_step: Some(h),
                        rtol: 1e-13,
                        atol: 1e-13,
                        max_step: f64::INFINITY,
                        ..StepSettings::default()
                    };
                    let mut integ = make(settings);
                    let q = run(integ.as_mut(), ConstraintHandling::Partitioning, t_end).0;
                    q.iter()
                        .zip(&reference)
                        .map(|(a, b)| (a - b).abs())
                        .fold(0.0, f64::max)
                })
                .collect();
            let order = (errors[0] / errors[2]).log2() / 2.0;
            eprintln!("{name}: errors {errors:?}, measured order {order:.2}");
            assert!(
                (order - theory).abs() <= 0.3,
                "{name}: order {order:.2}, theory {theory}"
            );
        }
    }

    #[test]
    fn partitioning_and_projection_hold_the_constraints_and_none_drifts() {
        let settings = StepSettings {
            rtol: 1e-7,
            atol: 1e-7,
            ..StepSettings::default()
        };
        let t_end = 60.0;
        for handling in [
            ConstraintHandling::Partitioning,
            ConstraintHandling::Projection,
        ] {
            let mut integ = Method::Dopri5.build(
                if handling == ConstraintHandling::Projection {
                    14
                } else {
                    6
                },
                settings,
            );
            let (_, phi, norm) = run(integ.as_mut(), handling, t_end);
            eprintln!(
                "{}: max |Φ| {phi:.1e}, max |pᵀp − 1| {norm:.1e}",
                handling.name()
            );
            assert!(phi <= 1e-10, "{}: |Φ| {phi}", handling.name());
            assert!(norm <= 1e-12, "{}: |pᵀp − 1| {norm}", handling.name());
        }
        let mut drift = Vec::new();
        for t_end in [10.0, 60.0] {
            let mut integ = Method::Dopri5.build(14, settings);
            let (_, phi, norm) = run(integ.as_mut(), ConstraintHandling::None, t_end);
            eprintln!("none to {t_end} s: max |Φ| {phi:.1e}, max |pᵀp − 1| {norm:.1e}");
            drift.push(phi.max(norm));
        }
        assert!(drift[0] > 1e-9, "no handling drifts: {drift:?}");
        assert!(drift[1] > 2.0 * drift[0], "and the drift grows: {drift:?}");
        let mut integ = Method::Dopri5.build(14, settings);
        let baumgarte = ConstraintHandling::Baumgarte {
            alpha: 10.0,
            beta: 10.0,
        };
        let (_, phi, norm) = run(integ.as_mut(), baumgarte, t_end);
        eprintln!("baumgarte: max |Φ| {phi:.1e}, max |pᵀp − 1| {norm:.1e}");
        assert!(phi.max(norm) < drift[1], "Baumgarte bounds the drift");
    }
}
