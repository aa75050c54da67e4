//! Keeping the numerical solution of the index-3 equations of motion (`M q̈ + Φ_qᵀ λ = Q`,
//! `Φ(q) = 0`) on the constraint manifold. [`ConstraintHandling`] names the four ways; this module
//! holds the primitives each needs, which know the [`Model`] and nothing of a run's inputs
//! (`crate::sim::ode::MechanismOde` combines them into the ODE the integrators step):
//!
//! - [`ConstraintHandling::Partitioning`] (Haug's generalized coordinate partitioning, the seed
//!   paper's choice, [`Partitioning`]): an LU of Φ_q with full pivoting splits `q` into `m`
//!   dependent coordinates `u` (the pivot columns) and `n − m` independent `v`. The ODE state is
//!   `(v, v̇)`; every evaluation solves `Φ(u, v) = 0` for `u` by Newton and `Φ_u u̇ = −Φ_v v̇` for
//!   `u̇`, then takes `v̈` from the accelerations. `Φ = 0` and `Φ_q q̇ = 0` hold to the Newton
//!   tolerance at every point. Φ_u is refactored at every accepted step end
//!   ([`Partitioning::degraded`]); when its conditioning has degraded there (its smallest LU pivot
//!   relative to the largest below a tenth of its value at the last partition, or singular) the
//!   simulation loop re-partitions and restarts the integrator — before an independent coordinate
//!   reaches an extremum, where the dependent ones stop being functions of it (the Euler parameter
//!   `e3` of a crank turning about z, at its extremum where `e0` passes through zero). A step whose
//!   solve for the dependent coordinates still fails (a trial point that reached past where the
//!   partition holds within one step) is retried once from the last good state with a new
//!   partition.
//! - [`ConstraintHandling::Projection`] ([`Projector`]): the state is `(q, q̇)`; after every accepted
//!   step the positions are corrected by Gauss–Newton minimum-norm steps `Δq = −Φ_qᵀ (Φ_q Φ_qᵀ)⁻¹ Φ`
//!   and the velocities projected onto `Φ_q q̇ = 0` the same way. The normalization rows `pᵀp − 1`
//!   are part of Φ, so the Euler-parameter norms are restored by the same correction.
//! - [`ConstraintHandling::Baumgarte`] ([`Baumgarte`]): the state is `(q, q̇)`; the acceleration
//!   equation is stabilized, `Φ_q q̈ = γ − 2α Φ̇ − β² Φ`, by adding the correction `Δq̈` of the KKT
//!   system `[M Φ_qᵀ; Φ_q 0] [Δq̈; μ] = [0; −2α Φ̇ − β² Φ]` (a dense `(n+m)` LU per evaluation: for
//!   comparison, not for speed).
//! - [`ConstraintHandling::None`]: the state is `(q, q̇)` and nothing is done: the drift shows.
//!
//! The joint constraints of the contract (dot-1, dot-2, spherical, distance) do not depend on time
//! explicitly; the velocity equations here use that (`Φ_t = 0`).

mod baumgarte;
mod partitioning;
mod projection;

pub use baumgarte::Baumgarte;
pub use partitioning::Partitioning;
pub use projection::Projector;

use crate::Model;

/// Tolerance of the Newton iterations on `Φ = 0` (max-norm of Φ; the rows are in m, m² or
/// dimensionless).
pub const POSITION_TOLERANCE: f64 = 1e-13;
/// Tolerance on `Φ_q q̇` relative to `1 + ‖q̇‖∞` (m/s or 1/s).
pub const VELOCITY_TOLERANCE: f64 = 1e-13;
/// How close to the constraint manifold a state is brought: `‖Φ‖∞ ≤ position` and
/// `‖Φ_q q̇‖∞ ≤ velocity · (1 + ‖q̇‖∞)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerances {
    /// Largest |Φ| (m, m² or dimensionless, as the rows are).
    pub position: f64,
    /// Largest |Φ_q q̇| relative to `1 + ‖q̇‖∞`.
    pub velocity: f64,
}

impl Tolerances {
    /// The Newton iterations' tolerances, [`POSITION_TOLERANCE`] and [`VELOCITY_TOLERANCE`].
    pub const NEWTON: Tolerances = Tolerances {
        position: POSITION_TOLERANCE,
        velocity: VELOCITY_TOLERANCE,
    };
}

/// Φ and Φ_q q̇ at a state, computed by whoever brought it there ([`Projector::residuals_at`]), so
/// that a measurement of the same state need not compute them again.
#[derive(Clone, Copy, Debug)]
pub struct Residuals<'a> {
    /// Φ, `m` rows.
    pub phi: &'a [f64],
    /// Φ_q q̇, `m` rows.
    pub velocity: &'a [f64],
}

/// A Newton correction this small relative to `1 + ‖q‖∞` means the residual is at round-off level
/// (for scenes whose coordinates are too large for [`POSITION_TOLERANCE`] to be reachable).
const ROUNDOFF: f64 = 4.0 * f64::EPSILON;
/// Newton iterations before a [`crate::integrate::StepError::ConstraintNewton`].
const MAX_NEWTON: usize = 20;
/// A residual within this factor of the Newton tolerance that a freshly refactored iteration still
/// does not halve is at the round-off floor of the scene's coordinates (a cable's distance row
/// is `d·d − L²` with `L²` near 10⁴ m²): the projection stops there instead of failing.
const ROUNDOFF_FLOOR: f64 = 100.0;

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

/// The largest absolute entry (0 for an empty slice; NaN propagates as non-finite).
pub fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(
        0.0f64,
        |a, x| if x.is_nan() { f64::NAN } else { a.max(x.abs()) },
    )
}

/// Φ_q(q) as a dense row-major `m × n` matrix into `jac` (its sparse values into `values`).
pub fn dense_jacobian<M: Model + ?Sized>(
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
pub fn jacobian_times<M: Model + ?Sized>(model: &M, values: &[f64], qd: &[f64], rows: &mut [f64]) {
    rows.fill(0.0);
    for (&(r, c), v) in model.jacobian_pattern().iter().zip(values) {
        rows[r] += v * qd[c];
    }
}
