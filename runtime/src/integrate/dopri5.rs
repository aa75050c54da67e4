//! Dormand–Prince 5(4) (Hairer, Nørsett & Wanner, *Solving ODEs I*, II.4–II.6; the code DOPRI5).

use super::{
    check_finite, clip_step, error_norm, initial_step, Integrator, OdeSystem, Stats, StepError,
    StepSettings,
};

const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

/// Safety factor, bounds of the step ratio and the PI-controller exponent `β` of DOPRI5.
const SAFETY: f64 = 0.9;
const FAC_MIN: f64 = 0.2;
const FAC_MAX: f64 = 10.0;
const BETA: f64 = 0.04;

/// Dormand–Prince 5(4): 6 evaluations per accepted step (first same as last), 7 when a projection
/// moves the state (the first stage at the projected state is then evaluated when the next step
/// needs it, so a restart at that state does not pay for it twice). Propagates the 5th-order solution; the 4th-order embedded one gives the error,
/// controlled with Hairer's PI controller (`β = 0.04`, safety 0.9, step ratio in `[0.2, 10]`).
/// Dense output of order 4 (Hairer's `contd5`). With [`StepSettings::fixed_step`] it steps without
/// error control.
#[derive(Clone, Debug)]
pub struct Dopri5 {
    settings: StepSettings,
    t: f64,
    t_prev: f64,
    h: f64,
    err_old: f64,
    last_rejected: bool,
    y: Vec<f64>,
    y_new: Vec<f64>,
    k: [Vec<f64>; 7],
    stage: Vec<f64>,
    err: Vec<f64>,
    cont: [Vec<f64>; 5],
    /// `k[0]` is not yet `f(t, y)`: the last step end was projected, and the evaluation there
    /// waits for the next step (or [`Dopri5::derivative`]).
    first_stage_due: bool,
    stats: Stats,
}

impl Dopri5 {
    /// Workspace for systems of dimension `dim`.
    pub fn new(dim: usize, settings: StepSettings) -> Self {
        let v = || vec![0.0; dim];
        Dopri5 {
            settings,
            t: 0.0,
            t_prev: 0.0,
            h: 0.0,
            err_old: 1e-4,
            last_rejected: false,
            y: v(),
            y_new: v(),
            k: std::array::from_fn(|_| v()),
            stage: v(),
            err: v(),
            cont: std::array::from_fn(|_| v()),
            first_stage_due: false,
            stats: Stats::new(),
        }
    }

    /// Derivative at the current point (after [`Integrator::start`] and every step), evaluated
    /// now if the step end was projected.
    pub(crate) fn derivative(&mut self, sys: &mut dyn OdeSystem) -> Result<&[f64], StepError> {
        self.evaluate_first_stage(sys)?;
        Ok(&self.k[0])
    }

    /// `k[0] = f(t, y)` when it is due (see `first_stage_due`).
    fn evaluate_first_stage(&mut self, sys: &mut dyn OdeSystem) -> Result<(), StepError> {
        if self.first_stage_due {
            sys.rhs(self.t, &self.y, &mut self.k[0])?;
            self.stats.rhs_evaluations += 1;
            check_finite(self.t, &self.k[0])?;
            self.first_stage_due = false;
        }
        Ok(())
    }

    /// The step size the controller proposes next, s.
    pub(crate) fn proposed_step(&self) -> f64 {
        self.h
    }

    fn stages(&mut self, sys: &mut dyn OdeSystem, h: f64) -> Result<(), StepError> {
        let t = self.t;
        let n = self.y.len();
        let y = &self.y;
        let [k1, k2, k3, k4, k5, k6, k7] = &mut self.k;
        let st = &mut self.stage;
        for i in 0..n {
            st[i] = y[i] + h * A21 * k1[i];
        }
        sys.rhs(t + C2 * h, st, k2)?;
        for i in 0..n {
            st[i] = y[i] + h * (A31 * k1[i] + A32 * k2[i]);
        }
        sys.rhs(t + C3 * h, st, k3)?;
        for i in 0..n {
            st[i] = y[i] + h * (A41 * k1[i] + A42 * k2[i] + A43 * k3[i]);
        }
        sys.rhs(t + C4 * h, st, k4)?;
        for i in 0..n {
            st[i] = y[i] + h * (A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i]);
        }
        sys.rhs(t + C5 * h, st, k5)?;
        for i in 0..n {
            st[i] =
                y[i] + h * (A61 * k1[i] + A62 * k2[i] + A63 * k3[i] + A64 * k4[i] + A65 * k5[i]);
        }
        sys.rhs(t + h, st, k6)?;
        for i in 0..n {
            self.y_new[i] =
                y[i] + h * (A71 * k1[i] + A73 * k3[i] + A74 * k4[i] + A75 * k5[i] + A76 * k6[i]);
        }
        check_finite(t + h, &self.y_new)?;
        sys.rhs(t + h, &self.y_new, k7)?;
        self.stats.rhs_evaluations += 6;
        for i in 0..n {
            self.err[i] =
                h * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i]);
        }
        Ok(())
    }

    fn store_dense_output(&mut self, h: f64) {
        let [k1, _, k3, k4, k5, k6, k7] = &self.k;
        let [c1, c2, c3, c4, c5] = &mut self.cont;
        for i in 0..self.y.len() {
            let dy = self.y_new[i] - self.y[i];
            let bspl = h * k1[i] - dy;
            c1[i] = self.y[i];
            c2[i] = dy;
            c3[i] = bspl;
            c4[i] = dy - h * k7[i] - bspl;
            c5[i] =
                h * (D1 * k1[i] + D3 * k3[i] + D4 * k4[i] + D5 * k5[i] + D6 * k6[i] + D7 * k7[i]);
        }
    }
}

impl Integrator for Dopri5 {
    fn name(&self) -> &'static str {
        "dopri5"
    }

    fn start(&mut self, sys: &mut dyn OdeSystem, t: f64, y: &[f64]) -> Result<(), StepError> {
        self.t = t;
        self.t_prev = t;
        self.y.copy_from_slice(y);
        self.last_rejected = false;
        self.err_old = 1e-4;
        self.first_stage_due = false;
        sys.rhs(t, &self.y, &mut self.k[0])?;
        self.stats.rhs_evaluations += 1;
        check_finite(t, &self.k[0])?;
        for c in &mut self.cont {
            c.fill(0.0);
        }
        self.cont[0].copy_from_slice(y);
        // NaN: chosen by the first step, which knows how far it may look ahead
        self.h = self
            .settings
            .fixed_step
            .or(self.settings.initial_step)
            .unwrap_or(f64::NAN);
        Ok(())
    }

    /// Starts over at `(t, y)` but keeps the step size the controller proposed: an event jumps the
    /// inputs, not the time scale of the solution, so the step size estimate of a fresh start
    /// (one more evaluation) would only re-learn it.
    fn restart(&mut self, sys: &mut dyn OdeSystem, t: f64, y: &[f64]) -> Result<(), StepError> {
        let proposed = self.h;
        self.start(sys, t, y)?;
        if self.h.is_nan() && proposed.is_finite() && proposed > 0.0 {
            self.h = proposed;
        }
        Ok(())
    }

    fn step(&mut self, sys: &mut dyn OdeSystem, t_stop: f64) -> Result<(), StepError> {
        let s = self.settings;
        self.evaluate_first_stage(sys)?;
        if self.h.is_nan() {
            let [k1, k2, ..] = &mut self.k;
            self.h = initial_step(
                sys,
                self.t,
                &self.y,
                k1,
                5,
                t_stop - self.t,
                &s,
                &mut self.stage,
                k2,
                &mut self.stats,
            )?;
        }
        let mut rejected_in_a_row = 0;
        loop {
            let (h, lands) = clip_step(self.t, self.h.min(s.max_step), t_stop);
            if h < s.min_step && !lands {
                return Err(StepError::StepSizeUnderflow {
                    t: self.t,
                    h,
                    rejected: rejected_in_a_row,
                });
            }
            self.stages(sys, h)?;
            let err = if s.fixed_step.is_some() {
                0.0
            } else {
                error_norm(&self.err, &self.y, &self.y_new, &s)
            };
            let fac11 = err.powf(0.2 - BETA * 0.75);
            if err <= 1.0 {
                let fac =
                    (fac11 / self.err_old.powf(BETA) / SAFETY).clamp(1.0 / FAC_MAX, 1.0 / FAC_MIN);
                let mut h_new = h / fac;
                if self.last_rejected {
                    h_new = h_new.min(h);
                }
                self.err_old = err.max(1e-4);
                self.last_rejected = false;
                self.store_dense_output(h);
                let t_new = if lands { t_stop } else { self.t + h };
                self.t_prev = self.t;
                self.t = t_new;
                std::mem::swap(&mut self.y, &mut self.y_new);
                let [k1, .., k7] = &mut self.k;
                std::mem::swap(k1, k7);
                self.first_stage_due = sys.project(t_new, &mut self.y)?;
                if !self.first_stage_due {
                    check_finite(t_new, &self.k[0])?;
                }
                self.stats.record_step(h);
                if s.fixed_step.is_none() {
                    // A step shortened to land on a stop says little about the next one: keep the
                    // larger of the old proposal and the new one.
                    let shortened = h < self.h;
                    self.h = if shortened { self.h.max(h_new) } else { h_new };
                }
                return Ok(());
            }
            self.stats.rejected += 1;
            rejected_in_a_row += 1;
            self.last_rejected = true;
            self.h = h / (fac11 / SAFETY).min(1.0 / FAC_MIN);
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
        let theta = if h == 0.0 { 1.0 } else { (t - self.t_prev) / h };
        let theta1 = 1.0 - theta;
        let [c1, c2, c3, c4, c5] = &self.cont;
        if h == 0.0 {
            out.copy_from_slice(&self.y);
            return;
        }
        for (i, o) in out.iter_mut().enumerate() {
            *o = c1[i] + theta * (c2[i] + theta1 * (c3[i] + theta * (c4[i] + theta1 * c5[i])));
        }
    }

    fn stats(&self) -> &Stats {
        &self.stats
    }
}
