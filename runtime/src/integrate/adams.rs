//! Variable-step, variable-order Adams–Bashforth–Moulton PECE in divided-difference form, after
//! Shampine & Gordon (*Computer Solution of ODEs*, 1975), started with Dormand–Prince steps.
//!
//! The method keeps the divided differences `D_j = f[t_n, …, t_{n−j}]` of past derivatives. A step of
//! order `k` from `t_n` to `t_{n+1} = t_n + h`:
//!
//! - predict (Adams–Bashforth, `k` points): `y_p = y_n + Σ_{j<k} D_j ∫ Π_{i<j} (s − t_{n−i}) ds`;
//! - evaluate `f_p = f(t_{n+1}, y_p)`, and the new differences `E_j = f[t_{n+1}, t_n, …, t_{n+1−j}]`
//!   by `E_j = (E_{j−1} − D_{j−1}) / (t_{n+1} − t_{n+1−j})`;
//! - correct (Adams–Moulton, `k + 1` points): `y_c = y_p + E_k ∫ Π_{i<k} (s − t_{n−i}) ds`;
//! - estimate the error of the `k`-point corrector as the term the `(k+1)`-point one adds,
//!   `E_k ∫ (s − t_{n+1}) Π_{i<k−1} (s − t_{n−i}) ds`, and keep `y_c` (local extrapolation: the
//!   global order is `k + 1`);
//! - evaluate `f(t_{n+1}, y_c)` (after the projection, if any) and make `E` the new `D`.
//!
//! All integrals are exact integrals of polynomials in `x = (s − t_n)/h`, so any step sequence is
//! handled without interpolating back to equal spacing. The same estimates for orders `k − 1` and
//! `k + 1` choose the next order (raised only after `k + 1` steps at the current one). The step
//! follows Shampine & Gordon: kept constant while the estimate lies between 2^-(k+2) and 1/2, doubled
//! below, reduced (by 0.5–0.9) above; a rejection retries with the better of orders `k` and `k − 1`,
//! and with the lowest order after three in a row. Dense output integrates the corrector's
//! interpolant back from `t_{n+1}`.

use super::dopri5::Dopri5;
use super::{
    check_finite, clip_step, error_norm, Integrator, OdeSystem, Stats, StepError, StepSettings,
};

/// Highest predictor order (the corrector's global order is one more).
pub const MAX_ORDER: usize = 12;
/// Divided differences kept: `D_0 … D_MAX_ORDER`.
const HISTORY: usize = MAX_ORDER + 1;
/// Dormand–Prince steps that build the first history, and the order Adams starts at (global order 5,
/// the starter's).
const STARTER_STEPS: usize = 4;

/// Adams–Bashforth–Moulton PECE, predictor orders `min_order ..= max_order` within 1–12 (default
/// 1–12). 2 evaluations of `f` per step. Started by [`Dopri5`] steps (its stats are included). With
/// [`StepSettings::fixed_step`] and `min_order == max_order` it is the fixed-step, fixed-order method
/// of global order `order + 1` (for convergence studies).
#[derive(Clone, Debug)]
pub struct Adams {
    settings: StepSettings,
    min_order: usize,
    max_order: usize,
    starter: Dopri5,
    starter_steps_left: usize,
    t: f64,
    t_prev: f64,
    h: f64,
    order: usize,
    steps_at_order: usize,
    /// Order of the last accepted Adams step (its interpolant has `order + 1` points).
    dense_order: usize,
    y: Vec<f64>,
    y_pred: Vec<f64>,
    y_corr: Vec<f64>,
    f_new: Vec<f64>,
    scratch: Vec<f64>,
    /// `times[i] = t_{n−i}`.
    times: [f64; HISTORY],
    /// Valid entries of `diffs` (and `times`).
    history: usize,
    diffs: Vec<Vec<f64>>,
    new_diffs: Vec<Vec<f64>>,
    own: Stats,
    total: Stats,
}

/// `out[j] = ∫_0^upper Π_{i<j} (x + shifts[i]) dx` for `j = 0 ..= shifts.len()`.
fn basis_integrals(shifts: &[f64], upper: f64, out: &mut [f64]) {
    let mut coef = [0.0; HISTORY + 2];
    coef[0] = 1.0;
    out[0] = upper;
    for (j, &a) in shifts.iter().enumerate() {
        // multiply by (x + a); the polynomial had degree j
        for m in (0..=j + 1).rev() {
            let lower = if m > 0 { coef[m - 1] } else { 0.0 };
            coef[m] = lower + a * coef[m];
        }
        let mut power = upper;
        let mut integral = 0.0;
        for (m, c) in coef.iter().take(j + 2).enumerate() {
            power *= if m == 0 { 1.0 } else { upper };
            integral += c * power / (m + 1) as f64;
        }
        out[j + 1] = integral;
    }
}

impl Adams {
    /// Workspace for systems of dimension `dim`, orders 1–12.
    pub fn new(dim: usize, settings: StepSettings) -> Self {
        Self::with_orders(dim, settings, 1, MAX_ORDER)
    }

    /// Workspace for systems of dimension `dim`, predictor orders limited to `min ..= max` (clamped
    /// to 1–12).
    pub fn with_orders(dim: usize, settings: StepSettings, min: usize, max: usize) -> Self {
        let max_order = max.clamp(1, MAX_ORDER);
        let min_order = min.clamp(1, max_order);
        let v = || vec![0.0; dim];
        Adams {
            settings,
            min_order,
            max_order,
            starter: Dopri5::new(dim, settings),
            starter_steps_left: 0,
            t: 0.0,
            t_prev: 0.0,
            h: 0.0,
            order: 1,
            steps_at_order: 0,
            dense_order: 0,
            y: v(),
            y_pred: v(),
            y_corr: v(),
            f_new: v(),
            scratch: v(),
            times: [0.0; HISTORY],
            history: 0,
            diffs: (0..HISTORY).map(|_| v()).collect(),
            new_diffs: (0..HISTORY).map(|_| v()).collect(),
            own: Stats::new(),
            total: Stats::new(),
        }
    }

    /// Current predictor order.
    pub fn order(&self) -> usize {
        self.order
    }

    /// The new differences `E_0 …` for the point `(t_new, f)`, as many as the history allows but at
    /// most `count`; returns how many were formed.
    fn form_new_diffs(&mut self, t_new: f64, f: &[f64], count: usize) -> usize {
        let count = count.min(self.history + 1).min(HISTORY);
        self.new_diffs[0].copy_from_slice(f);
        for j in 1..count {
            let inv = 1.0 / (t_new - self.times[j - 1]);
            let (done, rest) = self.new_diffs.split_at_mut(j);
            let (prev, cur) = (&done[j - 1], &mut rest[0]);
            for ((c, p), d) in cur.iter_mut().zip(prev).zip(&self.diffs[j - 1]) {
                *c = (p - d) * inv;
            }
        }
        count
    }

    /// Makes `(t_new, f)` the newest history point.
    fn push_point(&mut self, t_new: f64, f: &[f64]) {
        let count = self.form_new_diffs(t_new, f, HISTORY);
        std::mem::swap(&mut self.diffs, &mut self.new_diffs);
        self.times.copy_within(0..HISTORY - 1, 1);
        self.times[0] = t_new;
        self.history = count;
    }

    fn refresh_total(&mut self) {
        self.total = self.own;
        self.total.merge(self.starter.stats());
    }

    fn starter_step(&mut self, sys: &mut dyn OdeSystem, t_stop: f64) -> Result<(), StepError> {
        self.starter.step(sys, t_stop)?;
        self.t_prev = self.t;
        self.t = self.starter.t();
        self.y.copy_from_slice(self.starter.y());
        self.f_new.copy_from_slice(self.starter.derivative(sys)?);
        let (t, f) = (self.t, std::mem::take(&mut self.f_new));
        self.push_point(t, &f);
        self.f_new = f;
        self.starter_steps_left -= 1;
        if self.starter_steps_left == 0 {
            self.order = STARTER_STEPS
                .clamp(self.min_order, self.max_order)
                .min(self.history);
            self.steps_at_order = 0;
            self.dense_order = 0;
            self.h = self
                .settings
                .fixed_step
                .unwrap_or((self.t - self.t_prev).min(self.starter.proposed_step()));
        }
        Ok(())
    }

    /// Accepts the step of order `k` and size `h` to `t_new` (the corrected state in `y_corr`):
    /// the projection, the final evaluation, the new history, and the order and step of the next
    /// step (`next_order`, with `best` the step ratio its error estimate allows).
    fn accept(
        &mut self,
        sys: &mut dyn OdeSystem,
        (t_new, h, k): (f64, f64, usize),
        (next_order, best): (usize, f64),
        adaptive: bool,
    ) -> Result<(), StepError> {
        // accept: project, final evaluation, new history
        std::mem::swap(&mut self.y, &mut self.y_corr);
        sys.project(t_new, &mut self.y)?;
        sys.rhs(t_new, &self.y, &mut self.f_new)?;
        self.own.rhs_evaluations += 1;
        check_finite(t_new, &self.f_new)?;
        let f = std::mem::take(&mut self.f_new);
        self.push_point(t_new, &f);
        self.f_new = f;
        self.t_prev = self.t;
        self.t = t_new;
        self.dense_order = k;
        self.own.record_step(h);
        if next_order == k {
            self.steps_at_order += 1;
        } else {
            self.order = next_order;
            self.steps_at_order = 0;
        }
        if adaptive {
            // Shampine–Gordon: keep h unless the estimate for the next order, aimed at half
            // the tolerance, allows doubling it or asks for less
            let p = self.order as f64 + 1.0;
            let half = 0.5f64.powf(1.0 / p);
            let factor = if best * half >= 2.0 {
                2.0
            } else if best * half < 1.0 {
                (0.9 * best * half).clamp(0.5, 0.9)
            } else {
                1.0
            };
            let shortened = h < self.h;
            self.h = if shortened {
                self.h.max(h * factor)
            } else {
                h * factor
            };
        }
        self.refresh_total();
        Ok(())
    }

    fn weighted(&self, v: &[f64], factor: f64, scratch: &mut [f64]) -> f64 {
        for (s, x) in scratch.iter_mut().zip(v) {
            *s = factor * x;
        }
        error_norm(scratch, &self.y, &self.y_corr, &self.settings)
    }
}

impl Integrator for Adams {
    fn name(&self) -> &'static str {
        "adams"
    }

    fn start(&mut self, sys: &mut dyn OdeSystem, t: f64, y: &[f64]) -> Result<(), StepError> {
        self.starter.start(sys, t, y)?;
        self.t = t;
        self.t_prev = t;
        self.y.copy_from_slice(y);
        self.history = 0;
        self.f_new.copy_from_slice(self.starter.derivative(sys)?);
        let f = std::mem::take(&mut self.f_new);
        self.push_point(t, &f);
        self.f_new = f;
        // a fixed order needs `order` history points; otherwise start at order 4
        self.starter_steps_left = if self.min_order == self.max_order {
            self.min_order - 1
        } else {
            STARTER_STEPS
        };
        if self.starter_steps_left == 0 {
            self.order = self.min_order;
            self.steps_at_order = 0;
            self.h = self
                .settings
                .fixed_step
                .unwrap_or(self.starter.proposed_step());
        }
        self.dense_order = 0;
        self.refresh_total();
        Ok(())
    }

    fn step(&mut self, sys: &mut dyn OdeSystem, t_stop: f64) -> Result<(), StepError> {
        if self.starter_steps_left > 0 {
            let result = self.starter_step(sys, t_stop);
            self.refresh_total();
            return result;
        }
        let s = self.settings;
        let adaptive = s.fixed_step.is_none();
        let n = self.y.len();
        let mut rejected_in_a_row = 0;
        loop {
            let k = self.order;
            let (h, lands) = clip_step(self.t, self.h.min(s.max_step), t_stop);
            if h < s.min_step && !lands {
                self.refresh_total();
                return Err(StepError::StepSizeUnderflow {
                    t: self.t,
                    h,
                    rejected: rejected_in_a_row,
                });
            }
            let t_new = if lands { t_stop } else { self.t + h };
            // shifts a_i = (t_n − t_{n−i}) / h
            let mut shifts = [0.0; HISTORY + 1];
            for i in 0..self.history {
                shifts[i] = (self.times[0] - self.times[i]) / h;
            }
            let mut pred = [0.0; HISTORY + 2];
            basis_integrals(&shifts[..k], 1.0, &mut pred);
            let mut err_shifts = [0.0; HISTORY + 2];
            err_shifts[0] = -1.0;
            err_shifts[1..=k].copy_from_slice(&shifts[..k]);
            let mut errc = [0.0; HISTORY + 3];
            basis_integrals(&err_shifts[..=k], 1.0, &mut errc);
            let hp = |j: usize| h.powi(j as i32 + 1);

            self.y_pred.copy_from_slice(&self.y);
            for j in 0..k {
                let c = hp(j) * pred[j];
                for (yp, d) in self.y_pred.iter_mut().zip(&self.diffs[j]) {
                    *yp += c * d;
                }
            }
            check_finite(t_new, &self.y_pred)?;
            sys.rhs(t_new, &self.y_pred, &mut self.f_new)?;
            self.own.rhs_evaluations += 1;
            check_finite(t_new, &self.f_new)?;
            let f = std::mem::take(&mut self.f_new);
            let formed = self.form_new_diffs(t_new, &f, k + 2);
            self.f_new = f;
            let ck = hp(k) * pred[k];
            for i in 0..n {
                self.y_corr[i] = self.y_pred[i] + ck * self.new_diffs[k][i];
            }
            let mut scratch = std::mem::take(&mut self.scratch);
            let err_of = |this: &Self, j: usize, scratch: &mut [f64]| {
                this.weighted(&this.new_diffs[j], hp(j) * errc[j], scratch)
            };
            let err = if adaptive {
                err_of(self, k, &mut scratch)
            } else {
                0.0
            };
            if err > 1.0 {
                // retry with the order (k or k − 1) whose estimate allows the larger step; after
                // three failures in a row fall back to the lowest order (Shampine–Gordon)
                self.own.rejected += 1;
                rejected_in_a_row += 1;
                let mut ratio = err.powf(-1.0 / (k as f64 + 1.0));
                if k > self.min_order {
                    let lower = err_of(self, k - 1, &mut scratch).powf(-1.0 / k as f64);
                    if lower > ratio {
                        ratio = lower;
                        self.order = k - 1;
                        self.steps_at_order = 0;
                    }
                }
                if rejected_in_a_row >= 3 {
                    self.order = self.min_order;
                    self.steps_at_order = 0;
                }
                self.scratch = scratch;
                self.h = h * (0.9 * ratio).clamp(0.1, 0.9);
                continue;
            }
            // order and step for the next step, from the predicted-point differences
            let mut next_order = k;
            let mut best = err.max(1e-10).powf(-1.0 / (k as f64 + 1.0));
            if adaptive {
                if k > self.min_order {
                    let r = err_of(self, k - 1, &mut scratch)
                        .max(1e-10)
                        .powf(-1.0 / k as f64);
                    if r > best {
                        best = r;
                        next_order = k - 1;
                    }
                }
                if k < self.max_order && self.steps_at_order > k && formed > k + 1 {
                    let r = err_of(self, k + 1, &mut scratch)
                        .max(1e-10)
                        .powf(-1.0 / (k as f64 + 2.0));
                    if r > best {
                        best = r;
                        next_order = k + 1;
                    }
                }
            }
            self.scratch = scratch;
            return self.accept(sys, (t_new, h, k), (next_order, best), adaptive);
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
        if self.dense_order == 0 {
            // the last step was a starter step (or none yet)
            if self.t == self.t_prev {
                out.copy_from_slice(&self.y);
            } else {
                self.starter.interpolate(t, out);
            }
            return;
        }
        let h = self.t - self.t_prev;
        let k = self.dense_order;
        let mut shifts = [0.0; HISTORY + 1];
        for i in 0..k {
            shifts[i] = (self.times[0] - self.times[i]) / h;
        }
        let mut ints = [0.0; HISTORY + 2];
        basis_integrals(&shifts[..k], (t - self.t) / h, &mut ints);
        out.copy_from_slice(&self.y);
        for (j, c) in ints.iter().take(k + 1).enumerate() {
            let c = h.powi(j as i32 + 1) * c;
            for (o, d) in out.iter_mut().zip(&self.diffs[j]) {
                *o += c * d;
            }
        }
    }

    fn stats(&self) -> &Stats {
        &self.total
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn basis_integrals_are_exact() {
        // ∫_0^1 1 = 1, ∫ x = 1/2, ∫ x (x + 1) = 1/3 + 1/2, ∫ x(x+1)(x+2) = 1/4 + 1 + 1
        let mut out = [0.0; 4];
        basis_integrals(&[0.0, 1.0, 2.0], 1.0, &mut out);
        let expected = [1.0, 0.5, 1.0 / 3.0 + 0.5, 0.25 + 1.0 + 1.0];
        for (o, e) in out.iter().zip(expected) {
            assert!((o - e).abs() < 1e-15, "{out:?}");
        }
        // negative upper limit: ∫_0^{-1} x dx = 1/2
        basis_integrals(&[0.0], -1.0, &mut out[..2]);
        assert!((out[1] - 0.5).abs() < 1e-15);
    }
}
