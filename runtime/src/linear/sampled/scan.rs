//! The loop's stability over a range of sampling periods: where the spectral radius of the period
//! map crosses 1.
//!
//! The spectral radius is the largest of several moduli that each vary smoothly with the period,
//! so it need not be monotonic: one mode may stop growing where another starts, and a stable
//! window may open between two unstable periods. The scan starts from an even grid and halves
//! every interval in which the radius crosses 1 or around a sample where it turns (a local
//! maximum or minimum), down to a resolution; then it bisects each crossing. A stable window
//! narrower than the resolution without a turn of the radius beside it is the one thing it can
//! miss.

use model_spec::settings::ControllerSpec;

use super::LoopParts;
use crate::linear::LinearError;

/// The controller `spec` at the sampling period `period`, s, its lag capped at the period (a
/// sample takes effect within its own period).
pub fn at_period(spec: &ControllerSpec, period: f64) -> ControllerSpec {
    ControllerSpec {
        period,
        lag: spec.lag.min(period),
        ..spec.clone()
    }
}

/// The spectral radius of the loop of `spec` at `period` (s; the lag capped at it).
pub fn radius_at(
    parts: &LoopParts,
    spec: &ControllerSpec,
    period: f64,
) -> Result<RadiusAt, LinearError> {
    let at = at_period(spec, period);
    let m = parts.multipliers(&at)?;
    Ok(RadiusAt {
        period,
        lag: at.lag,
        spectral_radius: m.spectral_radius,
        frequency: m.frequency,
    })
}

/// What [`scan_periods`] evaluates, and how finely.
#[derive(Clone, Copy, Debug)]
pub struct ScanSettings {
    /// The range of periods, s: `[low, high]`, `0 < low < high`.
    pub range: [f64; 2],
    /// The number of evenly spaced periods the scan starts from, the range's ends included (at
    /// least 2).
    pub steps: usize,
    /// The scan halves intervals until consecutive periods are at most this far apart around every
    /// crossing of 1 and every turn of the spectral radius, s.
    pub resolution: f64,
    /// The width of the bracket each crossing is bisected to, s.
    pub tolerance: f64,
}

/// The spectral radius at one period.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RadiusAt {
    /// The sampling period, s.
    pub period: f64,
    /// The lag, s (the controller's, capped at the period).
    pub lag: f64,
    /// The largest modulus of the multipliers: the growth of an increment per period.
    pub spectral_radius: f64,
    /// The frequency of the dominant multiplier, Hz.
    pub frequency: f64,
}

impl RadiusAt {
    /// Whether the loop is stable at this period (every multiplier inside the unit circle).
    pub fn stable(&self) -> bool {
        self.spectral_radius < 1.0
    }
}

/// The loop's stability over a range of periods (module documentation).
#[derive(Clone, Debug)]
pub struct PeriodScan {
    /// Every period the scan evaluated (the grid and its refinements, not the bisections),
    /// increasing.
    pub samples: Vec<RadiusAt>,
    /// The periods where the spectral radius crosses 1, increasing, s (each the middle of a
    /// bracket of [`ScanSettings::tolerance`]).
    pub crossings: Vec<f64>,
    /// The stable intervals, increasing, s: `[from, to]`, each end a crossing or an end of the
    /// range.
    pub stable: Vec<[f64; 2]>,
    /// The critical period `T*`, s: the first crossing from stable to unstable, the end of the
    /// first stable interval (from the range's low end when the loop is stable there). `None`
    /// when no period of the range is stable, or the first stable interval reaches the range's
    /// high end.
    pub critical: Option<f64>,
}

/// The stability of the loop of `spec` (its period replaced by each of the scan's, its lag capped
/// at it) over `settings.range` (module documentation).
pub fn scan_periods(
    parts: &LoopParts,
    spec: &ControllerSpec,
    settings: &ScanSettings,
) -> Result<PeriodScan, LinearError> {
    let [low, high] = settings.range;
    let valid = low > 0.0 && high > low && settings.steps >= 2;
    if !valid || settings.resolution <= 0.0 || settings.tolerance <= 0.0 {
        return Err(LinearError::NotApplicable(format!(
            "a scan needs 0 < low < high, at least 2 steps and a positive resolution and \
             tolerance: {settings:?}"
        )));
    }
    let evaluate = |period: f64| radius_at(parts, spec, period);
    let last = settings.steps - 1;
    let mut samples = (0..=last)
        .map(|k| evaluate(low + (high - low) * k as f64 / last as f64))
        .collect::<Result<Vec<_>, _>>()?;
    loop {
        let split = intervals_to_split(&samples);
        let mut refined = Vec::with_capacity(2 * samples.len());
        for (i, pair) in samples.windows(2).enumerate() {
            refined.push(pair[0]);
            let (a, b) = (pair[0].period, pair[1].period);
            if split[i] && b - a > settings.resolution {
                refined.push(evaluate(0.5 * (a + b))?);
            }
        }
        refined.extend(samples.last().copied());
        if refined.len() == samples.len() {
            break;
        }
        samples = refined;
    }
    let mut crossings = Vec::new();
    for pair in samples.windows(2) {
        let stable_below = pair[0].stable();
        if stable_below == pair[1].stable() {
            continue;
        }
        let (mut a, mut b) = (pair[0].period, pair[1].period);
        while b - a > settings.tolerance {
            let mid = 0.5 * (a + b);
            if evaluate(mid)?.stable() == stable_below {
                a = mid;
            } else {
                b = mid;
            }
        }
        crossings.push(0.5 * (a + b));
    }
    let mut stable = Vec::new();
    let mut from = samples[0].stable().then_some(low);
    for &c in &crossings {
        match from.take() {
            Some(f) => stable.push([f, c]),
            None => from = Some(c),
        }
    }
    if let Some(f) = from {
        stable.push([f, high]);
    }
    let critical = stable.first().filter(|s| s[1] < high).map(|s| s[1]);
    Ok(PeriodScan {
        samples,
        crossings,
        stable,
        critical,
    })
}

/// For each interval between consecutive `samples`: whether the spectral radius crosses 1 in it,
/// or turns at one of its ends.
fn intervals_to_split(samples: &[RadiusAt]) -> Vec<bool> {
    let radius = |i: usize| samples[i].spectral_radius;
    let mut split: Vec<bool> = samples
        .windows(2)
        .map(|pair| pair[0].stable() != pair[1].stable())
        .collect();
    for i in 1..samples.len().saturating_sub(1) {
        if (radius(i) - radius(i - 1)) * (radius(i + 1) - radius(i)) < 0.0 {
            split[i - 1] = true;
            split[i] = true;
        }
    }
    split
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(period: f64, spectral_radius: f64) -> RadiusAt {
        RadiusAt {
            period,
            lag: 0.0,
            spectral_radius,
            frequency: 0.0,
        }
    }

    #[test]
    fn an_interval_is_split_where_the_radius_crosses_one_or_turns() {
        let samples = [
            at(1.0, 0.5),
            at(2.0, 0.9),
            at(3.0, 1.2),
            at(4.0, 1.5),
            at(5.0, 1.1),
            at(6.0, 1.05),
        ];
        assert_eq!(
            intervals_to_split(&samples),
            [false, true, true, true, false]
        );
    }
}
