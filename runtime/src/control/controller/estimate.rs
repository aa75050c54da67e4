//! Estimating rates from sampled positions and predicting ahead (the seed paper's Section 4.1):
//! velocity by Eq. (21), acceleration by Eq. (22), the quadratic prediction of Eq. (16), and the
//! base's predicted motion from it ([`BasePrediction`]).

use model_spec::kinematics::{e_matrix, rotation};
use nalgebra::{Matrix3, SVector, Vector3, Vector4};

use crate::state::Pose;

/// The quadratic of Eq. (16) about a sample: `value + rate τ + ½ acceleration τ²`, τ (s) the time
/// since the sample. Units follow the signal (m, m/s, m/s² for a position).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Quadratic<const N: usize> {
    /// The sampled value `r̂(k)`.
    pub value: SVector<f64, N>,
    /// The estimated rate `v̂(k)` (Eq. 21), per s.
    pub rate: SVector<f64, N>,
    /// The estimated acceleration `â(k)` (Eq. 22), per s².
    pub acceleration: SVector<f64, N>,
}

impl<const N: usize> Quadratic<N> {
    /// A signal at rest at `value`.
    pub fn at_rest(value: SVector<f64, N>) -> Self {
        Quadratic {
            value,
            rate: SVector::zeros(),
            acceleration: SVector::zeros(),
        }
    }

    /// The predicted value and its time derivative `τ` (s) after the sample.
    pub fn at(&self, tau: f64) -> (SVector<f64, N>, SVector<f64, N>) {
        (
            self.value + self.rate * tau + self.acceleration * (0.5 * tau * tau),
            self.rate + self.acceleration * tau,
        )
    }
}

/// What Eqs. (21) and (22) need from earlier samples.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct History<const N: usize> {
    /// `r(k−1)`.
    pub last: SVector<f64, N>,
    /// `r(k−2)`.
    pub before_last: SVector<f64, N>,
    /// `v̂(k−1)`.
    pub last_rate: SVector<f64, N>,
}

/// Backward differences of a signal sampled every `period` (s):
/// `v̂(k) = (1.5 r(k) − 2 r(k−1) + 0.5 r(k−2)) / T` (Eq. 21, exact for quadratics) and
/// `â(k) = (v̂(k) − v̂(k−1)) / T` (Eq. 22). Before the first sample the signal counts as at rest at
/// its first value (`r(−1) = r(−2) = r(0)`, `v̂(−1) = 0`), so `v̂` is exact on a quadratic from the
/// third sample (k = 2) and `â` from the fourth (k = 3).
#[derive(Clone, Debug, PartialEq)]
pub struct Differentiator<const N: usize> {
    period: f64,
    history: Option<History<N>>,
}

impl<const N: usize> Differentiator<N> {
    /// A differentiator with no samples yet; `period` in s (> 0, checked by the caller).
    pub fn new(period: f64) -> Self {
        Differentiator {
            period,
            history: None,
        }
    }

    /// The previous sample `r(k−1)`, if any.
    pub fn last(&self) -> Option<&SVector<f64, N>> {
        self.history.as_ref().map(|h| &h.last)
    }

    /// What the next [`Differentiator::push`] differences against (`None` before the first sample).
    pub fn history(&self) -> Option<&History<N>> {
        self.history.as_ref()
    }

    /// Replaces the earlier samples the next [`Differentiator::push`] differences against.
    pub fn set_history(&mut self, history: History<N>) {
        self.history = Some(history);
    }

    /// Takes the sample `r(k)` and returns the prediction polynomial about it.
    pub fn push(&mut self, value: SVector<f64, N>) -> Quadratic<N> {
        let history = self.history.unwrap_or(History {
            last: value,
            before_last: value,
            last_rate: SVector::zeros(),
        });
        let t = self.period;
        let rate = (value * 1.5 - history.last * 2.0 + history.before_last * 0.5) / t;
        let acceleration = (rate - history.last_rate) / t;
        self.history = Some(History {
            last: value,
            before_last: history.last,
            last_rate: rate,
        });
        Quadratic {
            value,
            rate,
            acceleration,
        }
    }
}

/// The predicted base motion at one instant.
#[derive(Clone, Copy, Debug)]
pub struct BaseMotion {
    /// Position of the centre of mass, world frame, m.
    pub position: Vector3<f64>,
    /// Its velocity, m/s.
    pub velocity: Vector3<f64>,
    /// Unit Euler parameters.
    pub orientation: Vector4<f64>,
    /// The rotation matrix `A` of `orientation`.
    pub rotation: Matrix3<f64>,
    /// Angular velocity, world frame, rad/s.
    pub angular_velocity: Vector3<f64>,
}

/// Eq. (16) about one sample, for the position and the Euler parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BasePrediction {
    /// `kT`, s.
    pub sample_time: f64,
    /// The position's quadratic, m.
    pub position: Quadratic<3>,
    /// The Euler parameters' quadratic.
    pub orientation: Quadratic<4>,
}

impl BasePrediction {
    /// A base at rest at `pose`, as before the first sample.
    pub fn at_rest(pose: &Pose) -> Self {
        BasePrediction {
            sample_time: 0.0,
            position: Quadratic::at_rest(pose.position),
            orientation: Quadratic::at_rest(pose.orientation),
        }
    }

    /// The motion `tau` (s) after the sample; the Euler parameters normalized, their rate projected
    /// accordingly (`ṗ = (P′ − p pᵀP′) / |P|`), `ω = 2 E(p) ṗ`.
    pub fn at(&self, tau: f64) -> BaseMotion {
        let (position, velocity) = self.position.at(tau);
        let (raw, raw_rate) = self.orientation.at(tau);
        let norm = raw.norm();
        let orientation = raw / norm;
        let rate = (raw_rate - orientation * orientation.dot(&raw_rate)) / norm;
        BaseMotion {
            position,
            velocity,
            orientation,
            rotation: rotation(&orientation),
            angular_velocity: 2.0 * e_matrix(&orientation) * rate,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;

    /// r(t) = r0 + v0 t + ½ a t², two components.
    fn quadratic(t: f64) -> Vector2<f64> {
        Vector2::new(
            1.0 - 0.3 * t + 0.5 * 0.8 * t * t,
            -2.0 + 1.1 * t - 0.5 * 0.25 * t * t,
        )
    }

    fn quadratic_rate(t: f64) -> Vector2<f64> {
        Vector2::new(-0.3 + 0.8 * t, 1.1 - 0.25 * t)
    }

    #[test]
    fn start_up_counts_the_missing_history_as_at_rest() {
        let t = 0.1;
        let mut d = Differentiator::<2>::new(t);
        let q0 = d.push(quadratic(0.0));
        assert_eq!(q0.rate, Vector2::zeros());
        assert_eq!(q0.acceleration, Vector2::zeros());
        let q1 = d.push(quadratic(t));
        let expected_rate = (quadratic(t) - quadratic(0.0)) * 1.5 / t;
        assert!((q1.rate - expected_rate).norm() < 1e-12);
        assert!((q1.acceleration - expected_rate / t).norm() < 1e-10);
    }

    #[test]
    fn eqs_21_and_22_are_exact_on_quadratic_motion_after_start_up() {
        let t = 0.1;
        let mut d = Differentiator::<2>::new(t);
        for k in 0..20 {
            let time = k as f64 * t;
            let q = d.push(quadratic(time));
            if k >= 2 {
                assert!((q.rate - quadratic_rate(time)).norm() < 1e-12, "k = {k}");
            }
            if k >= 3 {
                assert!(
                    (q.acceleration - Vector2::new(0.8, -0.25)).norm() < 1e-10,
                    "k = {k}"
                );
                // Then the prediction of Eq. (16) is exact at any horizon.
                for tau in [0.02, 0.1, 0.12] {
                    let (value, rate) = q.at(tau);
                    assert!((value - quadratic(time + tau)).norm() < 1e-12);
                    assert!((rate - quadratic_rate(time + tau)).norm() < 1e-10);
                }
            } else if k == 2 {
                assert!((q.acceleration - Vector2::new(0.8, -0.25)).norm() > 1.0);
            }
        }
    }

    /// Prediction error of Eq. (16) one period ahead on `sin(ω (t − 2))`, sampled up to t = 2 s.
    /// Expanding Eqs. (21), (22) and (16) gives the error `−¾ r‴ T³ + ⅛ r⁗ T⁴ + O(T⁵)`; at t = 2 s
    /// r⁗ = 0, so halving T divides the error by 8 (1 + O((ωT)²)).
    fn one_period_error(period: f64) -> f64 {
        let omega = std::f64::consts::TAU * 0.2;
        let signal = |t: f64| SVector::<f64, 1>::new((omega * (t - 2.0)).sin());
        let samples = (2.0 / period).round() as usize;
        let mut d = Differentiator::<1>::new(period);
        let mut q = d.push(signal(0.0));
        for k in 1..=samples {
            q = d.push(signal(k as f64 * period));
        }
        let (value, _) = q.at(period);
        let error = (value - signal(2.0 + period))[0];
        // Cross-check the leading term: −¾ r‴ T³ with r‴ = −ω³ at t = 2 s.
        let leading = 0.75 * omega.powi(3) * period.powi(3);
        assert!(
            (error / leading - 1.0).abs() < 0.05,
            "error {error}, leading {leading}"
        );
        error
    }

    #[test]
    fn prediction_error_is_third_order_in_the_period() {
        for period in [0.1, 0.05] {
            let ratio = one_period_error(period) / one_period_error(period / 2.0);
            eprintln!("T = {period}: error ratio {ratio:.4}");
            // 8 within 3 % (measured 8.008 and 8.002).
            assert!((ratio - 8.0).abs() < 0.24, "T = {period}: ratio {ratio}");
        }
    }
}
