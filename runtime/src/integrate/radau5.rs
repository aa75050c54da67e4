//! The 3-stage Radau IIA method of order 5 (Hairer & Wanner, *Solving ODEs II*, IV.8; the code
//! RADAU5), for stiff problems.
//!
//! Stage increments `Z = (z_1, z_2, z_3)`, `z_i = Y_i − y_0`, solve `Z = h (A ⊗ I) F(Z)` by a
//! simplified Newton iteration with the matrix `h⁻¹ A⁻¹ ⊗ I − I ⊗ J`, `J ≈ ∂f/∂y` from
//! [`OdeSystem::jacobian`] (forward differences unless the system knows better), kept while the
//! iteration contracts by at least [`JACOBIAN_REUSE`] per iteration. As in RADAU5, the iteration
//! runs in the eigenbasis of `A⁻¹` (`W = (T⁻¹ ⊗ I) Z`, `T⁻¹ A⁻¹ T = diag(γ, [α −β; β α])`), where
//! the `3 dim` system splits into a real `dim × dim` one, `(γ/h − J)`, and a complex one,
//! `((α + iβ)/h − J)`: `(4/3 + 1/3) dim³` flops per factorization instead of `9 dim³`. A
//! second-order system (a mechanism, [`OdeSystem::second_order`]) has both solved at half the size,
//! an eighth of that again. The error estimate is Hairer's
//! `(γ₀/h I − J)⁻¹ (f(y_0) + (d_1 z_1 + d_2 z_2 + d_3 z_3)/h)`, which stays bounded for stiff
//! components; the step follows Gustafsson's predictive controller as in RADAU5. Dense output: the
//! collocation polynomial.

use super::{
    check_finite, clip_step, error_norm, initial_step, Integrator, OdeSystem, Stats, StepError,
    StepSettings,
};
use crate::linalg::{DenseLu, SingularMatrix};
use nalgebra::{Complex, ComplexField};

const SQ6: f64 = 2.449_489_742_783_178;
const C: [f64; 3] = [(4.0 - SQ6) / 10.0, (4.0 + SQ6) / 10.0, 1.0];
/// Coefficients of the embedded error estimate (RADAU5's `DD1…DD3`).
const DD: [f64; 3] = [
    -(13.0 + 7.0 * SQ6) / 3.0,
    (-13.0 + 7.0 * SQ6) / 3.0,
    -1.0 / 3.0,
];
/// Maximum Newton iterations per step.
const MAX_NEWTON: usize = 10;

/// The Jacobian is kept for the next step while the Newton iteration's contraction `θ` stays below
/// this (RADAU5's default `THET`; its suggested 0.1 for costly Jacobians makes the simplified Newton
/// iteration stop short of the order-5 accuracy in fixed-step runs). A kept Jacobian is refactored
/// only when the step changes by more than 20 %.
pub const JACOBIAN_REUSE: f64 = 1e-3;

/// `T`: the eigenvectors of `A⁻¹` (RADAU5's `T11 … T33`), real part and imaginary part of the
/// complex pair in columns 2 and 3.
const T: [[f64; 3]; 3] = [
    [
        9.123_239_487_089_294e-2,
        -0.141_255_295_020_954_2,
        -3.002_919_410_514_742_4e-2,
    ],
    [
        0.241_717_932_707_107,
        0.204_129_352_293_799_93,
        0.382_942_112_757_261_9,
    ],
    [0.966_048_182_615_093, 1.0, 0.0],
];
/// `T⁻¹` (RADAU5's `TI11 … TI33`).
const TI: [[f64; 3]; 3] = [
    [
        4.325_579_890_063_155,
        0.339_199_251_815_809_9,
        0.541_770_539_935_874_9,
    ],
    [
        -4.178_718_591_551_905,
        -0.327_682_820_761_062_4,
        0.476_623_554_500_550_45,
    ],
    [
        -0.502_872_634_945_786_9,
        2.571_926_949_855_605,
        -0.596_039_204_828_224_9,
    ],
];

/// The eigenvalues of `A⁻¹`: the real `γ` and the pair `α ± iβ`.
fn eigenvalues() -> (f64, f64, f64) {
    let (c81, c9) = (81f64.cbrt(), 9f64.cbrt());
    let gamma = 30.0 / (6.0 + c81 - c9);
    let alpha = (12.0 - c81 + c9) / 60.0;
    let beta = (c81 + c9) * 3f64.sqrt() / 60.0;
    let norm = alpha * alpha + beta * beta;
    (gamma, alpha / norm, beta / norm)
}

/// `M v` for a 3 × 3 matrix.
fn times(m: &[[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
    std::array::from_fn(|i| m[i][0] * v[0] + m[i][1] * v[1] + m[i][2] * v[2])
}

/// Radau IIA, order 5, L-stable. Per step: 3 evaluations of `f` per Newton iteration, one at the
/// new point, those of [`OdeSystem::jacobian`] when the Jacobian is refreshed; one real and one
/// complex `dim` LU (`dim/2` for a second-order system) when `h` or the Jacobian changes (the
/// real one also serves the error estimate).
#[derive(Clone, Debug)]
pub struct Radau5 {
    settings: StepSettings,
    t: f64,
    t_prev: f64,
    h: f64,
    h_factored: f64,
    jacobian_fresh: bool,
    jacobian_valid: bool,
    first_step: bool,
    last_rejected: bool,
    eta: f64,
    /// Step and error of the last accepted step (Gustafsson's controller).
    last_accepted: Option<(f64, f64)>,
    y: Vec<f64>,
    y_prev: Vec<f64>,
    f0: Vec<f64>,
    jac: Vec<f64>,
    /// `γ/h − J`, the real block of the transformed Newton matrix and the error estimate's matrix.
    real: ShiftedSystem<f64>,
    /// `(α + iβ)/h − J`, the complex block.
    complex: ShiftedSystem<Complex<f64>>,
    complex_rhs: Vec<Complex<f64>>,
    jacobian_work: Vec<f64>,
    z: Vec<f64>,
    z_prev: Vec<f64>,
    rhs: Vec<f64>,
    stage_f: Vec<f64>,
    stage_y: Vec<f64>,
    err: Vec<f64>,
    scratch: Vec<f64>,
    stats: Stats,
}

impl Radau5 {
    /// Workspace for systems of dimension `dim`. As RADAU5 does, the tolerances are mapped to
    /// `rtol' = 0.1 rtol^(2/3)` (and `atol'` in the same ratio) for the internal, third-order error
    /// estimate, so that the global error comes out near the requested tolerance.
    pub fn new(dim: usize, settings: StepSettings) -> Self {
        let v = |n: usize| vec![0.0; n];
        let rtol = 0.1 * settings.rtol.powf(2.0 / 3.0);
        let settings = StepSettings {
            rtol,
            atol: rtol * settings.atol / settings.rtol,
            ..settings
        };
        Radau5 {
            settings,
            t: 0.0,
            t_prev: 0.0,
            h: 0.0,
            h_factored: f64::NAN,
            jacobian_fresh: false,
            jacobian_valid: false,
            first_step: true,
            last_rejected: false,
            eta: 1.0,
            last_accepted: None,
            y: v(dim),
            y_prev: v(dim),
            f0: v(dim),
            jac: v(dim * dim),
            real: ShiftedSystem::new(dim, false),
            complex: ShiftedSystem::new(dim, false),
            complex_rhs: vec![Complex::new(0.0, 0.0); dim],
            jacobian_work: v(2 * dim),
            z: v(3 * dim),
            z_prev: v(3 * dim),
            rhs: v(3 * dim),
            stage_f: v(3 * dim),
            stage_y: v(dim),
            err: v(dim),
            scratch: v(dim),
            stats: Stats::new(),
        }
    }

    fn dim(&self) -> usize {
        self.y.len()
    }

    /// The Jacobian at `(t, y)` from the system.
    fn update_jacobian(&mut self, sys: &mut dyn OdeSystem) -> Result<(), StepError> {
        let evaluations = sys.jacobian(
            self.t,
            &self.y,
            &self.f0,
            &mut self.jac,
            &mut self.jacobian_work,
        )?;
        self.stats.rhs_evaluations += evaluations;
        self.stats.jacobian_evaluations += 1;
        self.jacobian_fresh = true;
        self.jacobian_valid = true;
        self.h_factored = f64::NAN;
        Ok(())
    }

    /// Factors the two blocks of the transformed Newton matrix for the step `h`.
    fn factor(&mut self, h: f64) -> Result<(), StepError> {
        let (gamma, alpha, beta) = eigenvalues();
        let singular = |c: SingularMatrix| StepError::SingularJacobian {
            t: self.t,
            column: c.column,
        };
        self.real.factor(&self.jac, gamma / h).map_err(singular)?;
        self.complex
            .factor(&self.jac, Complex::new(alpha / h, beta / h))
            .map_err(singular)?;
        self.stats.factorizations += 2;
        self.h_factored = h;
        Ok(())
    }

    /// Simplified Newton on the stage equations; returns the iterations on success, `None` when it
    /// diverges or is too slow.
    fn solve_stages(
        &mut self,
        sys: &mut dyn OdeSystem,
        h: f64,
        extrapolate: bool,
    ) -> Result<Option<(usize, f64)>, StepError> {
        let n = self.dim();
        let s = self.settings;
        if extrapolate {
            // the last step's collocation polynomial, evaluated at the new stage times
            let h_old = self.t - self.t_prev;
            for (si, ci) in C.iter().enumerate() {
                let x = 1.0 + ci * h / h_old;
                let w = collocation_weights(x);
                for i in 0..n {
                    let u_end = self.z_prev[2 * n + i];
                    let value = w[0] * self.z_prev[i] + w[1] * self.z_prev[n + i] + w[2] * u_end;
                    self.z[si * n + i] = value - u_end;
                }
            }
        } else {
            self.z.fill(0.0);
        }
        let newton_tol = (10.0 * f64::EPSILON / s.rtol).max(0.03f64.min(s.rtol.sqrt()));
        let mut prev_norm = f64::NAN;
        let mut theta = 0.0;
        for it in 1..=MAX_NEWTON {
            for si in 0..3 {
                for i in 0..n {
                    self.stage_y[i] = self.y[i] + self.z[si * n + i];
                }
                sys.rhs(
                    self.t + C[si] * h,
                    &self.stage_y,
                    &mut self.stage_f[si * n..(si + 1) * n],
                )?;
            }
            self.stats.rhs_evaluations += 3;
            self.stats.newton_iterations += 1;
            if !self.stage_f.iter().all(|v| v.is_finite()) {
                return Ok(None);
            }
            // the Newton step in the eigenbasis: (Λ/h − J) ΔW = T⁻¹ F − (Λ/h) W, then ΔZ = T ΔW
            let (gamma, alpha, beta) = eigenvalues();
            let (gamma, alpha, beta) = (gamma / h, alpha / h, beta / h);
            for i in 0..n {
                let f = times(
                    &TI,
                    [
                        self.stage_f[i],
                        self.stage_f[n + i],
                        self.stage_f[2 * n + i],
                    ],
                );
                let w = times(&TI, [self.z[i], self.z[n + i], self.z[2 * n + i]]);
                self.rhs[i] = f[0] - gamma * w[0];
                self.complex_rhs[i] = Complex::new(
                    f[1] - alpha * w[1] + beta * w[2],
                    f[2] - beta * w[1] - alpha * w[2],
                );
            }
            self.real.solve(&self.jac, &mut self.rhs[..n]);
            self.complex.solve(&self.jac, &mut self.complex_rhs);
            for i in 0..n {
                let dw = [self.rhs[i], self.complex_rhs[i].re, self.complex_rhs[i].im];
                let dz = times(&T, dw);
                for (si, d) in dz.iter().enumerate() {
                    self.rhs[si * n + i] = *d;
                }
            }
            let mut sum = 0.0;
            for si in 0..3 {
                for i in 0..n {
                    let scale = s.atol + s.rtol * self.y[i].abs();
                    sum += (self.rhs[si * n + i] / scale).powi(2);
                }
            }
            let norm = (sum / (3 * n).max(1) as f64).sqrt();
            for (z, dz) in self.z.iter_mut().zip(&self.rhs) {
                *z += dz;
            }
            if it > 1 {
                theta = norm / prev_norm;
                if theta >= 0.99 {
                    return Ok(None);
                }
                self.eta = theta / (1.0 - theta);
            } else {
                self.eta = self.eta.max(f64::EPSILON).powf(0.8);
            }
            prev_norm = norm;
            if self.eta * norm <= newton_tol || norm == 0.0 {
                return Ok(Some((it, theta)));
            }
        }
        Ok(None)
    }

    fn error_estimate(&mut self, sys: &mut dyn OdeSystem, h: f64) -> Result<f64, StepError> {
        let n = self.dim();
        for i in 0..n {
            let f2 = (DD[0] * self.z[i] + DD[1] * self.z[n + i] + DD[2] * self.z[2 * n + i]) / h;
            self.scratch[i] = f2;
            self.err[i] = f2 + self.f0[i];
        }
        self.real.solve(&self.jac, &mut self.err);
        for i in 0..n {
            self.stage_y[i] = self.y[i] + self.z[2 * n + i];
        }
        let mut err = error_norm(&self.err, &self.y, &self.stage_y, &self.settings);
        if err >= 1.0 && (self.first_step || self.last_rejected) {
            for i in 0..n {
                self.stage_y[i] = self.y[i] + self.err[i];
            }
            let mut f = std::mem::take(&mut self.err);
            sys.rhs(self.t, &self.stage_y, &mut f)?;
            self.stats.rhs_evaluations += 1;
            for i in 0..n {
                f[i] += self.scratch[i];
            }
            self.real.solve(&self.jac, &mut f);
            self.err = f;
            for i in 0..n {
                self.stage_y[i] = self.y[i] + self.z[2 * n + i];
            }
            err = error_norm(&self.err, &self.y, &self.stage_y, &self.settings);
        }
        Ok(err)
    }
}

/// One block of the transformed Newton matrix, `μ I − J`, factored for the step: `μ = γ/h`
/// (real) or `(α + iβ)/h` (complex). For a second-order system ([`OdeSystem::second_order`]:
/// `J = [0 I; J_x J_v]` in two halves of `m`), the first row gives `x₁ = (x₂ + r₁)/μ`, and what is
/// factored is the half-size `μ I − J_v − J_x/μ` (RADAU5's `M1 = M2`): an eighth of the flops.
#[derive(Clone, Debug)]
struct ShiftedSystem<T> {
    lu: DenseLu<T>,
    mu: T,
    /// The size of the eliminated first half (0: the whole system is factored).
    half: usize,
}

impl<T: ComplexField<RealField = f64> + Copy> ShiftedSystem<T> {
    /// Workspace for systems of dimension `dim`, halved when `second_order`.
    fn new(dim: usize, second_order: bool) -> Self {
        let half = Self::half(dim, second_order);
        ShiftedSystem {
            lu: DenseLu::new(dim - half),
            mu: T::zero(),
            half,
        }
    }

    fn half(dim: usize, second_order: bool) -> usize {
        if second_order {
            dim / 2
        } else {
            0
        }
    }

    /// Whether this workspace is the one for systems of that structure.
    fn is_for(&self, dim: usize, second_order: bool) -> bool {
        self.half == Self::half(dim, second_order)
    }

    /// Factors `μ I − J` (`jac` row-major `dim × dim`), or its half-size reduction.
    fn factor(&mut self, jac: &[f64], mu: T) -> Result<(), SingularMatrix> {
        let m = self.half;
        let k = self.lu.order();
        let dim = m + k;
        let inv = T::one() / mu;
        let a = self.lu.matrix_mut();
        for i in 0..k {
            let row = &jac[(m + i) * dim..(m + i + 1) * dim];
            for j in 0..k {
                let mut v = -T::from_real(row[m + j]);
                if m > 0 {
                    v -= T::from_real(row[j]) * inv;
                }
                if i == j {
                    v += mu;
                }
                a[i * k + j] = v;
            }
        }
        self.mu = mu;
        self.lu.factor()
    }

    /// Solves `(μ I − J) x = r` in place with the factored `μ` (`jac` as factored).
    fn solve(&self, jac: &[f64], r: &mut [T]) {
        let m = self.half;
        if m == 0 {
            self.lu.solve(r);
            return;
        }
        let dim = r.len();
        let inv = T::one() / self.mu;
        let (first, second) = r.split_at_mut(m);
        for (i, x) in second.iter_mut().enumerate() {
            let row = &jac[(m + i) * dim..(m + i) * dim + m];
            let product = row
                .iter()
                .zip(first.iter())
                .fold(T::zero(), |acc, (a, y)| acc + T::from_real(*a) * *y);
            *x += product * inv;
        }
        self.lu.solve(second);
        for (x1, x2) in first.iter_mut().zip(second.iter()) {
            *x1 = (*x1 + *x2) * inv;
        }
    }
}

/// Lagrange weights of the nodes `c_1, c_2, 1` (with the value 0 at 0) at `x`: the collocation
/// polynomial `u(x) = Σ w_i z_i`.
fn collocation_weights(x: f64) -> [f64; 3] {
    let nodes = [C[0], C[1], C[2]];
    let mut w = [0.0; 3];
    for i in 0..3 {
        // basis vanishing at 0 and at the other two nodes
        let mut v = x / nodes[i];
        for j in 0..3 {
            if j != i {
                v *= (x - nodes[j]) / (nodes[i] - nodes[j]);
            }
        }
        w[i] = v;
    }
    w
}

impl Integrator for Radau5 {
    fn name(&self) -> &'static str {
        "radau5"
    }

    fn start(&mut self, sys: &mut dyn OdeSystem, t: f64, y: &[f64]) -> Result<(), StepError> {
        let (dim, second_order) = (self.dim(), sys.second_order());
        if !self.real.is_for(dim, second_order) {
            // a system of another structure than the last one: new workspaces, nothing factored
            self.real = ShiftedSystem::new(dim, second_order);
            self.complex = ShiftedSystem::new(dim, second_order);
            self.h_factored = f64::NAN;
        }
        self.t = t;
        self.t_prev = t;
        self.y.copy_from_slice(y);
        self.y_prev.copy_from_slice(y);
        self.z_prev.fill(0.0);
        sys.rhs(t, &self.y, &mut self.f0)?;
        self.stats.rhs_evaluations += 1;
        check_finite(t, &self.f0)?;
        self.first_step = true;
        self.last_rejected = false;
        self.jacobian_valid = false;
        self.eta = 1.0;
        self.last_accepted = None;
        // NaN: chosen by the first step, which knows how far it may look ahead
        self.h = self
            .settings
            .fixed_step
            .or(self.settings.initial_step)
            .unwrap_or(f64::NAN);
        Ok(())
    }

    fn restart(&mut self, sys: &mut dyn OdeSystem, t: f64, y: &[f64]) -> Result<(), StepError> {
        let (jacobian_valid, h) = (self.jacobian_valid, self.h);
        self.start(sys, t, y)?;
        // a kept Jacobian is not fresh: the first Newton failure recomputes it
        self.jacobian_valid = jacobian_valid;
        self.jacobian_fresh = false;
        if self.settings.fixed_step.is_none() && h.is_finite() {
            self.h = h;
        }
        Ok(())
    }

    fn step(&mut self, sys: &mut dyn OdeSystem, t_stop: f64) -> Result<(), StepError> {
        let s = self.settings;
        let n = self.dim();
        if self.h.is_nan() {
            self.h = initial_step(
                sys,
                self.t,
                &self.y,
                &self.f0,
                5,
                t_stop - self.t,
                &s,
                &mut self.stage_y,
                &mut self.scratch,
                &mut self.stats,
            )?;
        }
        let mut rejected_in_a_row = 0;
        loop {
            let (h, lands) = clip_step(self.t, self.h.min(s.max_step), t_stop);
            if (h < s.min_step && !lands) || rejected_in_a_row > 50 {
                return Err(StepError::StepSizeUnderflow {
                    t: self.t,
                    h,
                    rejected: rejected_in_a_row,
                });
            }
            if !self.jacobian_valid {
                self.update_jacobian(sys)?;
            }
            // a step clipped onto an event differs from the factored one by rounding only
            // (NaN: nothing factored for the current Jacobian)
            let factored = (self.h_factored - h).abs() <= 1e-9 * h;
            if !factored {
                self.factor(h)?;
            }
            let extrapolate = !self.first_step && self.t > self.t_prev;
            let Some((iterations, theta)) = self.solve_stages(sys, h, extrapolate)? else {
                // Newton failed: fresh Jacobian, smaller step
                self.stats.rejected += 1;
                rejected_in_a_row += 1;
                self.h = 0.5 * h;
                self.last_rejected = true;
                if self.jacobian_fresh {
                    if rejected_in_a_row > 20 {
                        return Err(StepError::NewtonDivergence {
                            t: self.t,
                            failures: rejected_in_a_row,
                        });
                    }
                } else {
                    self.jacobian_valid = false;
                }
                continue;
            };
            let err = if s.fixed_step.is_some() {
                0.0
            } else {
                self.error_estimate(sys, h)?
            };
            let fac =
                0.9f64.min((2 * MAX_NEWTON + 1) as f64 / (2 * MAX_NEWTON + iterations) as f64);
            // the new step stays within [0.2, 8] times the old (RADAU5's defaults)
            let mut quot = (err.powf(0.25) / fac).clamp(0.125, 5.0);
            if err <= 1.0 {
                // Gustafsson's predictive controller, after the first accepted step
                if let Some((h_acc, err_acc)) = self.last_accepted {
                    let predictive = h_acc / h * (err * err / err_acc).powf(0.25) / fac;
                    quot = quot.max(predictive.clamp(0.125, 5.0));
                }
                self.last_accepted = Some((h, err.max(1e-2)));
            }
            let mut h_new = h / quot;
            if err <= 1.0 {
                let t_new = if lands { t_stop } else { self.t + h };
                self.y_prev.copy_from_slice(&self.y);
                for i in 0..n {
                    self.y[i] += self.z[2 * n + i];
                }
                check_finite(t_new, &self.y)?;
                self.z_prev.copy_from_slice(&self.z);
                self.t_prev = self.t;
                self.t = t_new;
                sys.project(t_new, &mut self.y)?;
                sys.rhs(t_new, &self.y, &mut self.f0)?;
                self.stats.rhs_evaluations += 1;
                check_finite(t_new, &self.f0)?;
                self.stats.record_step(h);
                if self.last_rejected {
                    h_new = h_new.min(h);
                }
                self.first_step = false;
                self.last_rejected = false;
                self.jacobian_fresh = false;
                // reuse the Jacobian while the iteration contracts fast
                if theta > JACOBIAN_REUSE {
                    self.jacobian_valid = false;
                }
                if let Some(fixed) = s.fixed_step {
                    self.h = fixed;
                } else {
                    let ratio = h_new / h;
                    if (1.0..=1.2).contains(&ratio) && self.jacobian_valid {
                        h_new = h;
                    }
                    let shortened = h < self.h;
                    self.h = if shortened { self.h.max(h_new) } else { h_new };
                }
                return Ok(());
            }
            self.stats.rejected += 1;
            rejected_in_a_row += 1;
            self.last_rejected = true;
            self.h = h_new;
        }
    }

    fn t(&self) -> f64 {
        self.t
    }

    fn y(&self) -> &[f64] {
        &self.y
    }

    fn t_previous(&self) -> f64 {
        self.t_prev
    }

    fn interpolate(&self, t: f64, out: &mut [f64]) {
        let h = self.t - self.t_prev;
        if h == 0.0 {
            out.copy_from_slice(&self.y);
            return;
        }
        let n = self.dim();
        let w = collocation_weights((t - self.t_prev) / h);
        for (i, o) in out.iter_mut().enumerate() {
            *o = self.y_prev[i]
                + w[0] * self.z_prev[i]
                + w[1] * self.z_prev[n + i]
                + w[2] * self.z_prev[2 * n + i];
        }
    }

    fn stats(&self) -> &Stats {
        &self.stats
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_problems::VanDerPol;
    use super::*;
    use nalgebra::{Matrix3, Vector3};

    /// `V[k][j] = c_j^(k+1)`, `k = 0, 1, 2`: the moments of the nodes.
    fn moments() -> Matrix3<f64> {
        Matrix3::from_fn(|k, j| C[j].powi(k as i32 + 1))
    }

    /// The Butcher matrix of 3-stage collocation at the nodes `C`, from the collocation conditions
    /// `Σ_j a_ij c_j^(k−1) = c_i^k / k` (`k = 1, 2, 3`): nothing typed in but the nodes.
    fn collocation_matrix() -> Matrix3<f64> {
        let powers = Matrix3::from_fn(|k, j| C[j].powi(k as i32));
        let integrals = Matrix3::from_fn(|k, i| C[i].powi(k as i32 + 1) / (k as f64 + 1.0));
        let transposed = powers.lu().solve(&integrals).expect("distinct nodes");
        transposed.transpose()
    }

    /// The nodes are Radau IIA's: the zeros of `10 x² − 8 x + 1` and 1.
    #[test]
    fn the_nodes_are_radaus() {
        for c in &C[..2] {
            assert!((10.0 * c * c - 8.0 * c + 1.0).abs() < 1e-15, "{c}");
        }
        assert_eq!(C[2], 1.0);
    }

    /// RADAU5's `T`, `T⁻¹`, `γ`, `α`, `β` against the eigen-decomposition of `A⁻¹` computed here:
    /// the eigenvalues of `A` (nalgebra's Schur form) are `1/γ` and `1/(α ± iβ)`, and
    /// `A⁻¹ T = T diag(γ, [α −β; β α])` (so `T⁻¹ A⁻¹ T` is that block diagonal, column 1 of `T` the
    /// real eigenvector, `t₂ − i t₃` the complex one for `α + iβ`), `T⁻¹ T = I`.
    #[test]
    fn the_transformation_is_the_eigen_decomposition_of_the_coefficients() {
        let a = collocation_matrix();
        let (gamma, alpha, beta) = eigenvalues();
        let mut real = Vec::new();
        let mut complex = Vec::new();
        for mu in a.complex_eigenvalues().iter() {
            let lambda = mu.inv();
            if lambda.im.abs() < 1e-12 {
                real.push(lambda.re);
            } else if lambda.im > 0.0 {
                complex.push(lambda);
            }
        }
        assert_eq!((real.len(), complex.len()), (1, 1), "{real:?} {complex:?}");
        assert!(
            (real[0] - gamma).abs() < 1e-12 * gamma,
            "γ {} vs {gamma}",
            real[0]
        );
        assert!(
            (complex[0].re - alpha).abs() < 1e-12 * alpha,
            "α {complex:?}"
        );
        assert!((complex[0].im - beta).abs() < 1e-12 * beta, "β {complex:?}");
        let t = Matrix3::from_fn(|i, j| T[i][j]);
        let ti = Matrix3::from_fn(|i, j| TI[i][j]);
        let lambda = Matrix3::new(gamma, 0.0, 0.0, 0.0, alpha, -beta, 0.0, beta, alpha);
        let a_inv = a.try_inverse().expect("regular");
        let residual = a_inv * t - t * lambda;
        assert!(residual.amax() < 1e-13, "A⁻¹ T − T Λ = {residual}");
        let identity = ti * t - Matrix3::identity();
        assert!(identity.amax() < 1e-14, "T⁻¹ T − I = {identity}");
    }

    /// The error estimate `f_0 + Σ d_j z_j / h` vanishes for solutions that are polynomials of
    /// degree ≤ 3 (`z_j = y(c_j h) − y(0)`): `Σ_j d_j c_j^k = −δ_k1`, `k = 1, 2, 3`, which fixes
    /// RADAU5's `DD1 … DD3`.
    #[test]
    fn the_error_estimate_is_exact_for_cubics() {
        let d = moments().lu().solve(&Vector3::new(-1.0, 0.0, 0.0));
        let d = d.expect("distinct nodes");
        for j in 0..3 {
            assert!((d[j] - DD[j]).abs() < 1e-13 * DD[j].abs(), "{d} vs {DD:?}");
        }
    }

    /// The half-size solve of a second-order system is the full solve, for the real and the
    /// complex shift: `J = [0 I; J_x J_v]` with arbitrary `J_x`, `J_v`.
    #[test]
    fn the_half_size_solve_is_the_full_one() {
        let (m, dim) = (3, 6);
        let mut jac = vec![0.0; dim * dim];
        for i in 0..m {
            jac[i * dim + m + i] = 1.0;
            for j in 0..dim {
                jac[(m + i) * dim + j] = ((7 * i + 3 * j) as f64 * 0.37).sin() * 4.0;
            }
        }
        fn both<T: ComplexField<RealField = f64> + Copy>(jac: &[f64], mu: T, r: &[T]) -> f64 {
            let dim = r.len();
            let mut full = ShiftedSystem::new(dim, false);
            let mut half = ShiftedSystem::new(dim, true);
            full.factor(jac, mu).expect("regular");
            half.factor(jac, mu).expect("regular");
            assert_eq!((full.lu.order(), half.lu.order()), (dim, dim / 2));
            let (mut x_full, mut x_half) = (r.to_vec(), r.to_vec());
            full.solve(jac, &mut x_full);
            half.solve(jac, &mut x_half);
            x_full
                .iter()
                .zip(&x_half)
                .map(|(a, b)| (*a - *b).modulus() / a.modulus().max(1.0))
                .fold(0.0, f64::max)
        }
        let r: Vec<f64> = (0..dim).map(|i| (i as f64 * 1.3).cos()).collect();
        let rc: Vec<Complex<f64>> = r.iter().map(|&x| Complex::new(x, 0.5 - x)).collect();
        let (gamma, alpha, beta) = eigenvalues();
        for h in [1e-3, 0.1, 10.0] {
            let real = both(&jac, gamma / h, &r);
            let complex = both(&jac, Complex::new(alpha / h, beta / h), &rc);
            assert!(
                real < 1e-13 && complex < 1e-13,
                "h {h}: {real:e} {complex:e}"
            );
        }
    }

    /// Van der Pol's oscillator, declaring what it is: `y = (x, ẋ)`.
    struct SecondOrderVanDerPol(VanDerPol);

    impl OdeSystem for SecondOrderVanDerPol {
        fn dim(&self) -> usize {
            self.0.dim()
        }
        fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), StepError> {
            self.0.rhs(t, y, dy)
        }
        fn second_order(&self) -> bool {
            true
        }
    }

    /// A stiff second-order system solved with the half-size Newton systems takes the steps it
    /// takes with the full ones, to the same solution.
    #[test]
    fn a_second_order_system_runs_as_with_the_full_systems() {
        let run = |sys: &mut dyn OdeSystem| {
            let settings = StepSettings {
                rtol: 1e-6,
                atol: 1e-6,
                max_step: 1.0,
                ..StepSettings::default()
            };
            let mut integ = Radau5::new(2, settings);
            integ.start(sys, 0.0, &[2.0, -0.66]).expect("start");
            while integ.t() < 2.0 {
                integ.step(sys, 2.0).expect("step");
            }
            (integ.y().to_vec(), *integ.stats())
        };
        let (y_full, full) = run(&mut VanDerPol { epsilon: 1e-3 });
        let (y_half, half) = run(&mut SecondOrderVanDerPol(VanDerPol { epsilon: 1e-3 }));
        eprintln!("full {full:?}\nhalf {half:?}\n{y_full:?} {y_half:?}");
        assert_eq!(
            (full.accepted, full.rejected, full.factorizations),
            (half.accepted, half.rejected, half.factorizations)
        );
        for (a, b) in y_full.iter().zip(&y_half) {
            assert!(
                (a - b).abs() < 1e-9 * a.abs().max(1.0),
                "{y_full:?} {y_half:?}"
            );
        }
    }
}
