//! The growth of a run's motion per sampling period: a slowly growing mode stays within any
//! bound over a finite run, its measured growth rate shows it. Shared by `stewart run`'s summary,
//! the sweeps' per-case results and the study's classification.

use serde::{Deserialize, Serialize};

use super::{ReportOptions, Trajectory};

/// Width of the windows whose peaks make the envelope of [`GrowthCheck`], s: a few periods of the
/// slowest oscillation the controller leaves (the base's sway, about 0.2 Hz).
pub const GROWTH_WINDOW: f64 = 10.0;
/// A case grows when its envelope grows by more than this per sampling period.
pub const GROWTH_TOLERANCE: f64 = 5e-4;

/// The growth of the platform's motion: the envelope of its centre of mass's distance from its
/// mean position over the second half of the recorded run ([`runtime::linear::fit::envelope_growth`],
/// windows of [`GROWTH_WINDOW`]). A slowly growing mode stays within any bound over a finite run;
/// its growth per period shows it ("growing" even when bounded).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GrowthCheck {
    /// The fit's span, s: `[from, to]`.
    pub span: [f64; 2],
    /// The envelope's growth rate, 1/s.
    pub rate: f64,
    /// Its growth per sampling period, `exp(rate T)`.
    pub per_period: f64,
    /// Whether `per_period > 1 + GROWTH_TOLERANCE`.
    pub growing: bool,
}

/// The [`GrowthCheck`] of `trajectory` for sampling period `period` (s); `None` when the second
/// half of the record is too short for four windows or the platform's columns are missing.
pub fn growth_check(
    trajectory: &Trajectory,
    options: &ReportOptions,
    period: f64,
) -> Option<GrowthCheck> {
    let platform = &options.platform;
    let t = trajectory.time();
    let end = *t.last()?;
    let from = t.iter().position(|&s| s >= 0.5 * end)?;
    let columns = ["x", "y", "z"].map(|c| trajectory.column(&format!("{platform}.{c}")));
    let [Some(x), Some(y), Some(z)] = columns else {
        return None;
    };
    let half = |c: &[f64]| {
        let part = c[from..].to_vec();
        let mean = part.iter().sum::<f64>() / part.len() as f64;
        part.into_iter().map(move |v| v - mean)
    };
    let distance: Vec<f64> = half(x)
        .zip(half(y))
        .zip(half(z))
        .map(|((a, b), c)| (a * a + b * b + c * c).sqrt())
        .collect();
    let rate = runtime::linear::fit::envelope_growth(&t[from..], &distance, GROWTH_WINDOW).ok()?;
    let per_period = (rate * period).exp();
    Some(GrowthCheck {
        span: [t[from], end],
        rate,
        per_period,
        growing: per_period > 1.0 + GROWTH_TOLERANCE,
    })
}
