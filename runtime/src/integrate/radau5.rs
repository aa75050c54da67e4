//! The 3-stage Radau IIA method of order 5 (Hairer & Wanner, *Solving ODEs II*, IV.8; the code
//! RADAU5), for stiff problems.
//!
//! Stage increments `Z = (z_1, z_2, z_3)`, `z_i = Y_i − y_0`, solve `Z = h (A ⊗ I) F(Z)` by a
//! simplified Newton iteration with the matrix `I − h (A ⊗ J)`, `J ≈ ∂f/∂y` by forward differences
//! (`dim` evaluations of `f`, reused while the iteration converges fast). Unlike RADAU5 the `3 dim`
//! system is factored as it is (no transformation to one real and one complex `dim` system): a
//! factorization costs `(3 dim)³/3` flops, fine for the partitioned mechanism (`dim = 2 × DOF`) and
//! acceptable for the full one. The error estimate is Hairer's
//! `(γ₀/h I − J)⁻¹ (f(y_0) + (d_1 z_1 + d_2 z_2 + d_3 z_3)/h)`, which stays bounded for stiff
//! components; the step follows Gustafsson's predictive controller as in RADAU5. Dense output: the
//! collocation polynomial.

use super::{
    check_finite, clip_step, error_norm, initial_step, Integrator, OdeSystem, Stats, StepError,
    StepSettings,
};
use crate::linalg::{DenseLu, SingularMatrix};

const SQ6: f64 = 2.449_489_742_783_178;
const C: [f64; 3] = [(4.0 - SQ6) / 10.0, (4.0 + SQ6) / 10.0, 1.0];
const A: [[f64; 3]; 3] = [
    [
        (88.0 - 7.0 * SQ6) / 360.0,
        (296.0 - 169.0 * SQ6) / 1800.0,
        (-2.0 + 3.0 * SQ6) / 225.0,
    ],
    [
        (296.0 + 169.0 * SQ6) / 1800.0,
        (88.0 + 7.0 * SQ6) / 360.0,
        (-2.0 - 3.0 * SQ6) / 225.0,
    ],
    [(16.0 - SQ6) / 36.0, (16.0 + SQ6) / 36.0, 1.0 / 9.0],
];
/// Coefficients of the embedded error estimate (RADAU5's `DD1…DD3`).
const DD: [f64; 3] = [
    -(13.0 + 7.0 * SQ6) / 3.0,
    (-13.0 + 7.0 * SQ6) / 3.0,
    -1.0 / 3.0,
];
/// Maximum Newton iterations per step.
const MAX_NEWTON: usize = 10;

/// Radau IIA, order 5, L-stable. Per step: 3 evaluations of `f` per Newton iteration, one at the
/// new point, `dim` more when the Jacobian is refreshed; one `3 dim` and one `dim` LU when `h` changes.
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
    newton: DenseLu,
    estimate: DenseLu,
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
    /// Workspace for systems of dimension `dim`.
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
            newton: DenseLu::new(3 * dim),
            estimate: DenseLu::new(dim),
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

    /// Forward-difference Jacobian at `(t, y)`, column by column.
    fn update_jacobian(&mut self, sys: &mut dyn OdeSystem) -> Result<(), StepError> {
        let n = self.dim();
        for j in 0..n {
            let yj = self.y[j];
            let delta = (f64::EPSILON * 1e-5f64.max(yj.abs())).sqrt();
            self.stage_y.copy_from_slice(&self.y);
            self.stage_y[j] = yj + delta;
            sys.rhs(self.t, &self.stage_y, &mut self.scratch)?;
            for i in 0..n {
                self.jac[i * n + j] = (self.scratch[i] - self.f0[i]) / delta;
            }
        }
        self.stats.rhs_evaluations += n;
        self.stats.jacobian_evaluations += 1;
        self.jacobian_fresh = true;
        self.jacobian_valid = true;
        self.h_factored = f64::NAN;
        Ok(())
    }

    fn factor(&mut self, h: f64) -> Result<(), StepError> {
        let n = self.dim();
        let m = self.newton.matrix_mut();
        for bi in 0..3 {
            for bj in 0..3 {
                let a = h * A[bi][bj];
                for i in 0..n {
                    let row = (bi * n + i) * 3 * n + bj * n;
                    for j in 0..n {
                        let id = if bi == bj && i == j { 1.0 } else { 0.0 };
                        m[row + j] = id - a * self.jac[i * n + j];
                    }
                }
            }
        }
        let gamma0 = 1.0 / ((6.0 + 81f64.cbrt() - 9f64.cbrt()) / 30.0);
        let e = self.estimate.matrix_mut();
        for i in 0..n {
            for j in 0..n {
                e[i * n + j] = -self.jac[i * n + j] + if i == j { gamma0 / h } else { 0.0 };
            }
        }
        let singular = |c: SingularMatrix| StepError::SingularJacobian {
            t: self.t,
            column: c.column,
        };
        self.newton.factor().map_err(singular)?;
        self.estimate.factor().map_err(singular)?;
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
            for si in 0..3 {
                for i in 0..n {
                    let mut acc = 0.0;
                    for (sj, a) in A[si].iter().enumerate() {
                        acc += a * self.stage_f[sj * n + i];
                    }
                    self.rhs[si * n + i] = h * acc - self.z[si * n + i];
                }
            }
            self.newton.solve(&mut self.rhs);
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
        self.estimate.solve(&mut self.err);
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
            self.estimate.solve(&mut f);
            self.err = f;
            for i in 0..n {
                self.stage_y[i] = self.y[i] + self.z[2 * n + i];
            }
            err = error_norm(&self.err, &self.y, &self.stage_y, &self.settings);
        }
        Ok(err)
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
                if theta > 1e-3 {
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
