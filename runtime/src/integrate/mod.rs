//! Time integrators for first-order systems `ẏ = f(t, y)`, all behind one trait ([`Integrator`]):
//!
//! - [`Rk4`]: classical fixed-step Runge–Kutta, order 4, cubic Hermite dense output.
//! - [`Dopri5`]: Dormand–Prince 5(4) with Hairer's PI step-size controller and his 4th-order dense
//!   output (`contd5`).
//! - [`Adams`]: variable-step, variable-order Adams–Bashforth–Moulton PECE in divided-difference form
//!   (Shampine–Gordon style): predictor orders 1–12 (the corrector adds one point, so the global order
//!   is the predictor order + 1), started by Dormand–Prince steps (a Runge–Kutta starter, as the seed
//!   paper used).
//! - [`Radau5`]: the 3-stage Radau IIA collocation method (order 5, L-stable) for stiff problems, with a
//!   simplified Newton iteration and Hairer's embedded error estimate.
//!
//! A constrained mechanism becomes such a system through [`crate::constraints`] and [`crate::sim::MechanismOde`]: either the
//! independent coordinates of a partitioning, or the full `(q, q̇)` with a projection that the integrator
//! calls after every accepted step ([`OdeSystem::project`]).
//!
//! Every integrator sizes its workspaces when it is made; [`Integrator::step`] allocates nothing.

// Index loops over several parallel arrays read closer to the formulas than zipped iterators.
#![allow(clippy::needless_range_loop)]

mod adams;
mod dopri5;
mod radau5;
mod rk4;

pub use adams::Adams;
pub use dopri5::Dopri5;
pub use radau5::Radau5;
pub use rk4::Rk4;

use crate::ModelError;

/// A first-order system `ẏ = f(t, y)`.
pub trait OdeSystem {
    /// Length of `y`.
    fn dim(&self) -> usize;

    /// Writes `f(t, y)` into `dy`.
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), StepError>;

    /// Called after every accepted step, before the derivative at the new point is evaluated: moves `y`
    /// onto the system's invariant manifold (coordinate projection). Returns whether `y` changed, in
    /// which case the integrator re-evaluates `f` there (one more evaluation per step). The default
    /// leaves `y` alone.
    fn project(&mut self, _t: f64, _y: &mut [f64]) -> Result<bool, StepError> {
        Ok(false)
    }

    /// Whether the system is a second-order one in first-order form: `y = (x, v)` in two halves
    /// and `f(t, y) = (v, g(t, y))`, the first half of the derivative exactly the second half of
    /// the state (a mechanism's `(q, q̇)` or `(v, v̇)`). Radau IIA then eliminates the first half
    /// of its Newton systems and factors them at half the size. The default is `false`.
    fn second_order(&self) -> bool {
        false
    }

    /// Writes `∂f/∂y` at `(t, y)` into `jac` (row-major `dim × dim`), given `f0 = f(t, y)`, with
    /// `work` (`2 dim`) as scratch; returns the evaluations of `f` it made. The default is
    /// [`forward_differences`] (`dim` evaluations); a system that knows its derivatives (a scene's
    /// generated ones) overrides it. The implicit method's Newton matrix is built from it.
    fn jacobian(
        &mut self,
        t: f64,
        y: &[f64],
        f0: &[f64],
        jac: &mut [f64],
        work: &mut [f64],
    ) -> Result<usize, StepError> {
        forward_differences(self, t, y, f0, jac, work)
    }
}

/// The forward-difference Jacobian of `sys` at `(t, y)` (see [`OdeSystem::jacobian`]), column by
/// column with steps `√(ε max(10⁻⁵, |y_j|))`; returns the `dim` evaluations it made.
pub fn forward_differences<S: OdeSystem + ?Sized>(
    sys: &mut S,
    t: f64,
    y: &[f64],
    f0: &[f64],
    jac: &mut [f64],
    work: &mut [f64],
) -> Result<usize, StepError> {
    let n = y.len();
    let (shifted, f) = work.split_at_mut(n);
    shifted.copy_from_slice(y);
    for j in 0..n {
        let delta = (f64::EPSILON * 1e-5f64.max(y[j].abs())).sqrt();
        shifted[j] = y[j] + delta;
        sys.rhs(t, shifted, &mut f[..n])?;
        shifted[j] = y[j];
        for i in 0..n {
            jac[i * n + j] = (f[i] - f0[i]) / delta;
        }
    }
    Ok(n)
}

/// Why a step could not be completed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StepError {
    /// The model failed (e.g. a singular system matrix).
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The Newton iteration that puts the dependent coordinates (or a projection) back on `Φ = 0` did
    /// not converge.
    #[error(
        "constraint Newton iteration did not converge at t = {t} s after {iterations} iterations \
         (residual {residual:e})"
    )]
    ConstraintNewton {
        /// Time, s.
        t: f64,
        /// Iterations made.
        iterations: usize,
        /// Last max-norm of Φ.
        residual: f64,
    },
    /// The constraint Jacobian lost rank (no regular partition or projection).
    #[error("singular constraint Jacobian at t = {t} s (column {column})")]
    SingularJacobian {
        /// Time, s.
        t: f64,
        /// Pivot column where the factorization broke down.
        column: usize,
    },
    /// The step size fell below the minimum: the error test (or the Newton iteration) keeps failing.
    #[error(
        "step size underflow at t = {t} s: h = {h:e} s after {rejected} rejected steps in a row"
    )]
    StepSizeUnderflow {
        /// Time, s.
        t: f64,
        /// Step size tried last, s.
        h: f64,
        /// Consecutive rejections.
        rejected: usize,
    },
    /// The implicit method's stage iteration did not converge even at tiny steps.
    #[error("stage Newton iteration diverged at t = {t} s ({failures} consecutive failures)")]
    NewtonDivergence {
        /// Time, s.
        t: f64,
        /// Consecutive failures.
        failures: usize,
    },
    /// The system's inputs (a run's actuator forces) could not be evaluated; the system keeps why
    /// (`crate::sim::MechanismOde::take_input_error`).
    #[error("the inputs failed at t = {t} s")]
    Inputs {
        /// Time, s.
        t: f64,
    },
    /// The state or its derivative became NaN or infinite.
    #[error("non-finite state or derivative at t = {t} s")]
    NonFinite {
        /// Time, s.
        t: f64,
    },
}

/// Tolerances and step limits shared by all integrators.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct StepSettings {
    /// Relative tolerance of the local error test (adaptive methods). Default `1e-6`.
    pub rtol: f64,
    /// Absolute tolerance (same units as `y`). Default `1e-6`.
    pub atol: f64,
    /// Fixed step size, s. RK4 always steps with it (default `1e-2` s when `None`); for the adaptive
    /// methods it switches the error control off (convergence studies). Default `None`.
    pub fixed_step: Option<f64>,
    /// First step, s; `None` lets the integrator choose (Hairer's starting-step estimate). Default `None`.
    pub initial_step: Option<f64>,
    /// Largest step, s. Default `0.1` s (keeps dense output and event detection well resolved).
    pub max_step: f64,
    /// Smallest step, s, below which a step-size underflow is reported. Default `1e-12` s.
    pub min_step: f64,
}

impl Default for StepSettings {
    fn default() -> Self {
        StepSettings {
            rtol: 1e-6,
            atol: 1e-6,
            fixed_step: None,
            initial_step: None,
            max_step: 0.1,
            min_step: 1e-12,
        }
    }
}

/// Counters every integrator keeps.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Stats {
    /// Accepted steps.
    pub accepted: usize,
    /// Rejected steps (error test or Newton failure).
    pub rejected: usize,
    /// Evaluations of `f` (including those for Jacobians).
    pub rhs_evaluations: usize,
    /// Newton iterations of the implicit stage equations.
    pub newton_iterations: usize,
    /// Jacobian evaluations (finite differences, `dim` evaluations of `f` each).
    pub jacobian_evaluations: usize,
    /// LU factorizations of iteration matrices.
    pub factorizations: usize,
    /// Smallest accepted step, s (`inf` before the first step).
    pub min_step: f64,
    /// Largest accepted step, s.
    pub max_step: f64,
}

impl Stats {
    fn new() -> Self {
        Stats {
            min_step: f64::INFINITY,
            ..Stats::default()
        }
    }

    fn record_step(&mut self, h: f64) {
        self.accepted += 1;
        self.min_step = self.min_step.min(h);
        self.max_step = self.max_step.max(h);
    }

    /// Adds another run's counters (the loop restarts integrators at events; a run reports the sum).
    pub fn merge(&mut self, other: &Stats) {
        self.accepted += other.accepted;
        self.rejected += other.rejected;
        self.rhs_evaluations += other.rhs_evaluations;
        self.newton_iterations += other.newton_iterations;
        self.jacobian_evaluations += other.jacobian_evaluations;
        self.factorizations += other.factorizations;
        self.min_step = self.min_step.min(other.min_step);
        self.max_step = self.max_step.max(other.max_step);
    }
}

/// A one-step or multistep method. Use: [`Integrator::start`] at the initial point (and again after
/// anything changes the state or makes the right-hand side jump: events, re-partitioning), then
/// [`Integrator::step`] repeatedly; between [`Integrator::t_previous`] and [`Integrator::t`] the
/// solution is available through [`Integrator::interpolate`].
pub trait Integrator {
    /// Short name (`rk4`, `dopri5`, `adams`, `radau5`).
    fn name(&self) -> &'static str;

    /// (Re)starts at `(t, y)`, discarding any history (a multistep method starts over with its starter).
    /// Evaluates `f` at `t` only; the first step size is chosen in the first [`Integrator::step`],
    /// which never evaluates `f` beyond its `t_stop` (event handlers rely on this).
    fn start(&mut self, sys: &mut dyn OdeSystem, t: f64, y: &[f64]) -> Result<(), StepError>;

    /// Restarts at `(t, y)` after a jump of the inputs (an event) on the same variables: the
    /// solution's history goes as in [`Integrator::start`], but what describes the system may stay
    /// (DOPRI5 keeps its step size; Radau IIA its Jacobian and step size, refreshed as soon as Newton's iteration stalls;
    /// a controller's events come every few steps). The default starts over.
    fn restart(&mut self, sys: &mut dyn OdeSystem, t: f64, y: &[f64]) -> Result<(), StepError> {
        self.start(sys, t, y)
    }

    /// Takes one accepted step, never beyond `t_stop`; a step that reaches `t_stop` ends on it exactly.
    fn step(&mut self, sys: &mut dyn OdeSystem, t_stop: f64) -> Result<(), StepError>;

    /// Current time, s.
    fn t(&self) -> f64;

    /// Current state.
    fn y(&self) -> &[f64];

    /// Start of the last step, s (equal to [`Integrator::t`] right after a start).
    fn t_previous(&self) -> f64;

    /// The dense output at `t` in `[t_previous, t]` (the interpolant of the last step; outside that
    /// interval it extrapolates).
    fn interpolate(&self, t: f64, out: &mut [f64]);

    /// Counters since construction.
    fn stats(&self) -> &Stats;
}

/// The integrators by name, for configuration and the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// [`Rk4`].
    Rk4,
    /// [`Dopri5`].
    Dopri5,
    /// [`Adams`].
    Adams,
    /// [`Radau5`].
    Radau5,
}

impl Method {
    /// All methods, for listings and help texts.
    pub const ALL: [Method; 4] = [Method::Rk4, Method::Dopri5, Method::Adams, Method::Radau5];

    /// The name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Method::Rk4 => "rk4",
            Method::Dopri5 => "dopri5",
            Method::Adams => "adams",
            Method::Radau5 => "radau5",
        }
    }

    /// The method called `name`.
    pub fn from_name(name: &str) -> Option<Method> {
        Method::ALL.into_iter().find(|m| m.name() == name)
    }

    /// An integrator of this kind for systems of dimension `dim`.
    pub fn build(self, dim: usize, settings: StepSettings) -> Box<dyn Integrator> {
        match self {
            Method::Rk4 => Box::new(Rk4::new(dim, settings)),
            Method::Dopri5 => Box::new(Dopri5::new(dim, settings)),
            Method::Adams => Box::new(Adams::new(dim, settings)),
            Method::Radau5 => Box::new(Radau5::new(dim, settings)),
        }
    }
}

/// Hairer's error norm: the root mean square of `e_i / (atol + rtol max(|y0_i|, |y1_i|))`.
fn error_norm(err: &[f64], y0: &[f64], y1: &[f64], s: &StepSettings) -> f64 {
    if err.is_empty() {
        return 0.0;
    }
    let sum: f64 = err
        .iter()
        .zip(y0.iter().zip(y1))
        .map(|(e, (a, b))| {
            let scale = s.atol + s.rtol * a.abs().max(b.abs());
            (e / scale).powi(2)
        })
        .sum();
    (sum / err.len() as f64).sqrt()
}

fn check_finite(t: f64, v: &[f64]) -> Result<(), StepError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(StepError::NonFinite { t })
    }
}

/// Hairer's starting-step estimate (`hinit` of DOPRI5) for a method of order `order`: uses `f0` and one
/// more evaluation (at most `horizon` ahead of `t`, so that nothing is evaluated past the next stop),
/// written into `scratch_y`/`scratch_f`.
#[allow(clippy::too_many_arguments)]
fn initial_step(
    sys: &mut dyn OdeSystem,
    t: f64,
    y: &[f64],
    f0: &[f64],
    order: i32,
    horizon: f64,
    s: &StepSettings,
    scratch_y: &mut [f64],
    scratch_f: &mut [f64],
    stats: &mut Stats,
) -> Result<f64, StepError> {
    let zeros_like = |v: &[f64]| -> f64 {
        let sum: f64 = v
            .iter()
            .zip(y)
            .map(|(v, y)| (v / (s.atol + s.rtol * y.abs())).powi(2))
            .sum();
        (sum / v.len().max(1) as f64).sqrt()
    };
    let d0 = zeros_like(y);
    let d1 = zeros_like(f0);
    let mut h = if d0 < 1e-10 || d1 < 1e-10 {
        1e-6
    } else {
        0.01 * d0 / d1
    };
    h = h.min(s.max_step).min(horizon);
    for i in 0..y.len() {
        scratch_y[i] = y[i] + h * f0[i];
    }
    sys.rhs(t + h, scratch_y, scratch_f)?;
    stats.rhs_evaluations += 1;
    for i in 0..y.len() {
        scratch_y[i] = scratch_f[i] - f0[i];
    }
    let d2 = zeros_like(scratch_y) / h;
    let dm = d1.max(d2);
    let h1 = if dm <= 1e-15 {
        (h * 1e-3).max(1e-6)
    } else {
        (0.01 / dm).powf(1.0 / f64::from(order))
    };
    Ok((100.0 * h).min(h1).min(s.max_step).max(s.min_step))
}

/// The step that lands on `t_stop` when it is within reach (or nearly: the step grows by up to 1 %
/// rather than leave a sliver), else `h`. Returns the step and whether it ends on `t_stop`.
fn clip_step(t: f64, h: f64, t_stop: f64) -> (f64, bool) {
    let remaining = t_stop - t;
    if remaining <= h * 1.01 {
        (remaining, true)
    } else {
        (h, false)
    }
}

#[cfg(test)]
pub(crate) mod test_problems;
