//! Why a run diverged, from its trajectory: the last seconds before it stopped against what came
//! before (`stewart run` appends it to `report.md` as "Divergence").

use super::stats::{deviations, rms, IdealPose, AXES};
use super::trajectory::Trajectory;
use super::ReportOptions;

/// How a diverging run grew: from its trajectory's last seconds before it stopped.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Growth {
    /// When the run diverged (stopped or left the stroke), s.
    pub t: f64,
    /// The window analysed, s.
    pub window: [f64; 2],
    /// Dominant frequency of the growing oscillation, Hz, from the zero crossings of the
    /// fastest-growing leg's length about its linear trend in the window (`None`: no crossings).
    pub frequency_hz: Option<f64>,
    /// That leg.
    pub leg: Option<String>,
    /// Platform deviation components (X, Y, Z in m; θx, θy, θz in deg) whose largest value in the
    /// window exceeds twice their RMS before it, with that ratio, largest first.
    pub growing: Vec<(String, f64)>,
    /// The controller's period, s, when the run had a controller.
    pub period: Option<f64>,
}

impl Growth {
    /// One paragraph of what was measured on this run's trajectory: when it diverged, the
    /// oscillation (frequency, the leg that grew most), the platform components that grew and,
    /// with a controller, the frequency against its sampling (cycles per period, the Nyquist
    /// frequency). It states no cause: which mode of the mechanism this is, is a question for a
    /// linear analysis of the scene, not for the trajectory.
    pub fn describe(&self) -> String {
        let mut text = format!(
            "Diverged at t = {:.2} s. In the {:.1} s before ({:.1}–{:.1} s)",
            self.t,
            self.window[1] - self.window[0],
            self.window[0],
            self.window[1]
        );
        match (self.frequency_hz, &self.leg) {
            (Some(f), Some(leg)) => {
                text += &format!(" the leg lengths oscillate at {f:.2} Hz (fastest growth: {leg})")
            }
            _ => text += " the leg lengths do not oscillate about their trend",
        }
        if self.growing.is_empty() {
            text += "; no platform component grew beyond twice its earlier RMS.";
        } else {
            let parts: Vec<String> = self
                .growing
                .iter()
                .map(|(axis, ratio)| format!("{axis} ×{ratio:.1}"))
                .collect();
            text += &format!(
                "; growing platform components (peak over earlier RMS): {}.",
                parts.join(", ")
            );
        }
        if let (Some(f), Some(period)) = (self.frequency_hz, self.period) {
            text += &format!(
                " Against the controller's sampling: {:.2} cycles per period T = {period} s (the \
                 Nyquist frequency is {:.1} Hz).",
                f * period,
                0.5 / period
            );
        }
        text
    }
}

/// Analyses the growth of a run that diverged at `t_stop` (s): the last 5 s before it (at most half
/// the run) against what came before. `None` when the trajectory has too few samples.
pub fn analyse_divergence(
    trajectory: &Trajectory,
    options: &ReportOptions,
    t_stop: f64,
    period: Option<f64>,
) -> Option<Growth> {
    let t = trajectory.time();
    let end = t.iter().rposition(|&s| s <= t_stop + 1e-9)?;
    let duration = 5.0_f64.min(0.5 * t[end]);
    let start = t.iter().position(|&s| s >= t[end] - duration)?;
    if end < start + 8 {
        return None;
    }
    let window = start..end + 1;
    // the leg whose length about its trend grows most; its zero crossings give the frequency
    let mut best: Option<(String, f64, f64)> = None;
    for leg in trajectory.legs() {
        let Some(length) = trajectory.column(&format!("{leg}.length")) else {
            continue;
        };
        let residual = detrended(&t[window.clone()], &length[window.clone()]);
        let half = residual.len() / 2;
        let amplitude = |v: &[f64]| v.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
        let growth = amplitude(&residual[half..]) / amplitude(&residual[..half]).max(1e-12);
        let crossings = residual
            .windows(2)
            .filter(|w| (w[0] < 0.0) != (w[1] < 0.0))
            .count();
        let frequency = crossings as f64 / (2.0 * (t[end] - t[start]));
        if best.as_ref().is_none_or(|b| growth > b.1) {
            best = Some((leg, growth, frequency));
        }
    }
    let mut growing = Vec::new();
    if let Ok(poses) = trajectory.poses(&options.platform) {
        let mut ideal = IdealPose::of(&poses[0]);
        if let Some(step) = options.platform_step {
            for (p, s) in ideal.position.iter_mut().zip(step) {
                *p += s;
            }
        }
        let deviations = deviations(&poses, &ideal);
        for (axis, dev) in AXES.iter().zip(&deviations) {
            let before = rms(dev[..start].iter().copied());
            let peak = dev[window.clone()]
                .iter()
                .fold(0.0_f64, |m, x| m.max(x.abs()));
            let ratio = peak / before.max(1e-12);
            if start > 0 && ratio > 2.0 {
                growing.push((axis.to_string(), ratio));
            }
        }
        growing.sort_by(|a, b| b.1.total_cmp(&a.1));
    }
    Some(Growth {
        t: t_stop,
        window: [t[start], t[end]],
        frequency_hz: best.as_ref().map(|b| b.2).filter(|&f| f > 0.0),
        leg: best.map(|b| b.0),
        growing,
        period,
    })
}

/// `values` minus their least-squares line over `times`.
fn detrended(times: &[f64], values: &[f64]) -> Vec<f64> {
    let n = times.len() as f64;
    let (mt, mv) = (
        times.iter().sum::<f64>() / n,
        values.iter().sum::<f64>() / n,
    );
    let (mut stv, mut stt) = (0.0, 0.0);
    for (t, v) in times.iter().zip(values) {
        stv += (t - mt) * (v - mv);
        stt += (t - mt) * (t - mt);
    }
    let slope = if stt > 0.0 { stv / stt } else { 0.0 };
    times
        .iter()
        .zip(values)
        .map(|(t, v)| v - mv - slope * (t - mt))
        .collect()
}
