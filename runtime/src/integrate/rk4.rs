//! The classical fixed-step Runge–Kutta method of order 4.

use super::{check_finite, clip_step, Integrator, OdeSystem, Stats, StepError, StepSettings};

/// Fixed-step RK4 (4 evaluations of `f` per step, one more when a projection moves the state).
/// Dense output: the cubic Hermite interpolant of the step's end values and slopes (order 3, error
/// `O(h⁴)`). The step is [`StepSettings::fixed_step`] (default `1e-2` s), shortened to land on stops.
#[derive(Clone, Debug)]
pub struct Rk4 {
    h: f64,
    t: f64,
    t_prev: f64,
    y: Vec<f64>,
    f: Vec<f64>,
    y_prev: Vec<f64>,
    f_prev: Vec<f64>,
    k2: Vec<f64>,
    k3: Vec<f64>,
    k4: Vec<f64>,
    stage: Vec<f64>,
    stats: Stats,
}

impl Rk4 {
    /// Workspace for systems of dimension `dim`.
    pub fn new(dim: usize, settings: StepSettings) -> Self {
        let v = || vec![0.0; dim];
        Rk4 {
            h: settings.fixed_step.unwrap_or(1e-2),
            t: 0.0,
            t_prev: 0.0,
            y: v(),
            f: v(),
            y_prev: v(),
            f_prev: v(),
            k2: v(),
            k3: v(),
            k4: v(),
            stage: v(),
            stats: Stats::new(),
        }
    }
}

impl Integrator for Rk4 {
    fn name(&self) -> &'static str {
        "rk4"
    }

    fn start(&mut self, sys: &mut dyn OdeSystem, t: f64, y: &[f64]) -> Result<(), StepError> {
        self.t = t;
        self.t_prev = t;
        self.y.copy_from_slice(y);
        sys.rhs(t, &self.y, &mut self.f)?;
        self.stats.rhs_evaluations += 1;
        check_finite(t, &self.f)
    }

    fn step(&mut self, sys: &mut dyn OdeSystem, t_stop: f64) -> Result<(), StepError> {
        let (h, lands) = clip_step(self.t, self.h, t_stop);
        let t = self.t;
        let n = self.y.len();
        self.y_prev.copy_from_slice(&self.y);
        self.f_prev.copy_from_slice(&self.f);
        let (y0, k1) = (&self.y_prev, &self.f_prev);
        for i in 0..n {
            self.stage[i] = y0[i] + 0.5 * h * k1[i];
        }
        sys.rhs(t + 0.5 * h, &self.stage, &mut self.k2)?;
        for i in 0..n {
            self.stage[i] = y0[i] + 0.5 * h * self.k2[i];
        }
        sys.rhs(t + 0.5 * h, &self.stage, &mut self.k3)?;
        for i in 0..n {
            self.stage[i] = y0[i] + h * self.k3[i];
        }
        sys.rhs(t + h, &self.stage, &mut self.k4)?;
        for i in 0..n {
            self.y[i] =
                y0[i] + h / 6.0 * (k1[i] + 2.0 * self.k2[i] + 2.0 * self.k3[i] + self.k4[i]);
        }
        let t_new = if lands { t_stop } else { t + h };
        check_finite(t_new, &self.y)?;
        sys.project(t_new, &mut self.y)?;
        sys.rhs(t_new, &self.y, &mut self.f)?;
        self.stats.rhs_evaluations += 4;
        check_finite(t_new, &self.f)?;
        self.t_prev = t;
        self.t = t_new;
        self.stats.record_step(h);
        Ok(())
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
        let s = (t - self.t_prev) / h;
        let (h00, h10, h01, h11) = (
            (1.0 + 2.0 * s) * (1.0 - s).powi(2),
            s * (1.0 - s).powi(2),
            s * s * (3.0 - 2.0 * s),
            s * s * (s - 1.0),
        );
        for (i, o) in out.iter_mut().enumerate() {
            *o = h00 * self.y_prev[i]
                + h * h10 * self.f_prev[i]
                + h01 * self.y[i]
                + h * h11 * self.f[i];
        }
    }

    fn stats(&self) -> &Stats {
        &self.stats
    }
}
