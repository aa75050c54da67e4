//! Damped sinusoids fitted to sampled signals, to hold the linear models against simulations.
//!
//! A signal `y_k = Re(c e^{s t_k})` sampled at a fixed interval `h` obeys the two-term recurrence
//! `y_{k+1} = a₁ y_k + a₂ y_{k−1}` with `a₁ = 2 e^{σh} cos ωh`, `a₂ = −e^{2σh}` (`s = σ + iω`).
//! [`damped_sinusoid`] fits `a₁, a₂` by least squares over the whole record (Prony's method with
//! two poles) and returns `s`; a record that is one mode plus a little of others gives that mode's
//! `s` to the accuracy of the others' share.

use nalgebra::{Complex, DMatrix, DVector};

use super::eigen::eigenvalues;
use super::LinearError;

/// A fitted damped sinusoid `e^{σt} cos(ωt + φ)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DampedSinusoid {
    /// Growth rate σ, 1/s (negative: it decays).
    pub growth_rate: f64,
    /// Angular frequency ω, rad/s.
    pub angular_frequency: f64,
}

impl DampedSinusoid {
    /// Frequency, Hz.
    pub fn frequency(&self) -> f64 {
        self.angular_frequency / std::f64::consts::TAU
    }

    /// Damping ratio `ζ = −σ / |s|`.
    pub fn damping_ratio(&self) -> f64 {
        -self.growth_rate / self.growth_rate.hypot(self.angular_frequency)
    }
}

/// The damped sinusoid that fits `y` sampled every `h` seconds (module documentation). Fails for
/// fewer than 5 samples or a record that is not oscillatory (a real pair of poles).
pub fn damped_sinusoid(y: &[f64], h: f64) -> Result<DampedSinusoid, LinearError> {
    if y.len() < 5 {
        return Err(LinearError::NotApplicable(format!(
            "a damped sinusoid needs at least 5 samples, got {}",
            y.len()
        )));
    }
    // normal equations of y_{k+1} = a1 y_k + a2 y_{k-1}
    let (mut s11, mut s12, mut s22, mut r1, mut r2) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for k in 1..y.len() - 1 {
        let (p, q, next) = (y[k], y[k - 1], y[k + 1]);
        s11 += p * p;
        s12 += p * q;
        s22 += q * q;
        r1 += p * next;
        r2 += q * next;
    }
    let det = s11 * s22 - s12 * s12;
    if det.abs() <= f64::EPSILON * s11 * s22 {
        return Err(LinearError::Singular(
            "the record is not oscillatory".into(),
        ));
    }
    let a1 = (r1 * s22 - r2 * s12) / det;
    let a2 = (s11 * r2 - s12 * r1) / det;
    if a2 >= 0.0 || (a1 * a1 + 4.0 * a2) >= 0.0 {
        return Err(LinearError::NotApplicable(format!(
            "the record is not a damped oscillation (a₁ = {a1}, a₂ = {a2})"
        )));
    }
    let modulus = (-a2).sqrt();
    Ok(DampedSinusoid {
        growth_rate: modulus.ln() / h,
        angular_frequency: (a1 / (2.0 * modulus)).clamp(-1.0, 1.0).acos() / h,
    })
}

/// The poles `z_j` (per sample) of the order-`order` linear recurrence `y_{k+1} = Σ_j a_j y_{k+1−j}`
/// that fits `y` best in least squares (Prony's method with `order` poles): the roots of
/// `z^order − Σ a_j z^{order−j}`, from the eigenvalues of its companion matrix. A record that is a
/// sum of up to `order` damped sinusoids and exponentials (an offset counts as one, a pole at 1)
/// gives each of them; the one that grows fastest is the largest `|z|`.
pub fn poles(y: &[f64], order: usize) -> Result<Vec<Complex<f64>>, LinearError> {
    if order == 0 || y.len() < 3 * order {
        return Err(LinearError::NotApplicable(format!(
            "{order} poles need at least {} samples, got {}",
            3 * order,
            y.len()
        )));
    }
    let rows = y.len() - order;
    let design = DMatrix::from_fn(rows, order, |i, j| y[i + order - 1 - j]);
    let target = DVector::from_fn(rows, |i, _| y[i + order]);
    let svd = design.svd(true, true);
    let tolerance = svd.singular_values.max() * 1e-13;
    let a = svd
        .solve(&target, tolerance)
        .map_err(|e| LinearError::Singular(format!("Prony least squares: {e}")))?;
    let mut companion = DMatrix::zeros(order, order);
    for j in 0..order {
        companion[(0, j)] = a[j];
    }
    for i in 1..order {
        companion[(i, i - 1)] = 1.0;
    }
    eigenvalues(&companion)
}

/// The oscillatory pole (`Im z > 0`) of [`poles`] (order `order`) that carries the most of the
/// record's end: each pole's amplitude `c_j` by least squares on `y_k = Σ_j c_j z_j^k`, scored by
/// `|c_j| |z_j|^(N−1)`. Real poles (an offset, slow drifts) are passed over, and so are the
/// spurious poles that a high order fits to round-off: they carry almost nothing.
pub fn dominant_pole(y: &[f64], order: usize) -> Result<Complex<f64>, LinearError> {
    let found = poles(y, order)?;
    let n = y.len();
    let vandermonde = DMatrix::from_fn(n, found.len(), |k, j| found[j].powu(k as u32));
    let target = DVector::from_fn(n, |k, _| Complex::new(y[k], 0.0));
    let svd = vandermonde.svd(true, true);
    let tolerance = svd.singular_values.max() * 1e-13;
    let amplitudes = svd
        .solve(&target, tolerance)
        .map_err(|e| LinearError::Singular(format!("Prony amplitudes: {e}")))?;
    let score = |j: usize| amplitudes[j].norm() * found[j].norm().powi(n as i32 - 1);
    (0..found.len())
        .filter(|&j| found[j].im > 0.0)
        .max_by(|&a, &b| score(a).total_cmp(&score(b)))
        .map(|j| found[j])
        .ok_or_else(|| LinearError::NotApplicable("the record does not oscillate".into()))
}

/// The growth rate of a record's envelope, 1/s: the largest `|y|` in each of the consecutive
/// windows of `window` s that fit in the record (times `t`, s, increasing), and the least-squares
/// slope of their logarithms against the windows' mid-times. A mode that grows by `g` per period
/// `T` gives `ln g / T` once it carries the record; a bounded forced response gives a slope about
/// 0 whose spread is that of its peaks. Needs at least four windows of samples.
pub fn envelope_growth(t: &[f64], y: &[f64], window: f64) -> Result<f64, LinearError> {
    let (Some(&first), Some(&last)) = (t.first(), t.last()) else {
        return Err(LinearError::NotApplicable(
            "an empty record has no envelope".into(),
        ));
    };
    let count = ((last - first) / window).floor() as usize;
    let mut points = Vec::new();
    for w in 0..count {
        let (from, to) = (first + w as f64 * window, first + (w + 1) as f64 * window);
        let peak = t
            .iter()
            .zip(y)
            .filter(|(&s, _)| s >= from && s < to)
            .fold(0.0_f64, |m, (_, v)| m.max(v.abs()));
        if peak > 0.0 {
            points.push((0.5 * (from + to), peak.ln()));
        }
    }
    if points.len() < 4 {
        return Err(LinearError::NotApplicable(format!(
            "an envelope needs four windows of {window} s with samples, the record has {}",
            points.len()
        )));
    }
    let n = points.len() as f64;
    let (mean_t, mean_l) = points
        .iter()
        .fold((0.0, 0.0), |(a, b), (s, l)| (a + s / n, b + l / n));
    let (sxy, sxx) = points.iter().fold((0.0, 0.0), |(xy, xx), (s, l)| {
        (xy + (s - mean_t) * (l - mean_l), xx + (s - mean_t).powi(2))
    });
    Ok(sxy / sxx)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sampled_damped_cosine_is_recovered() {
        let (sigma, omega, h) = (-0.05, 2.0, 0.02);
        let y: Vec<f64> = (0..2000)
            .map(|k| {
                let t = k as f64 * h;
                3.0 * (sigma * t).exp() * (omega * t + 0.4).cos()
            })
            .collect();
        let fit = damped_sinusoid(&y, h).unwrap();
        assert!((fit.growth_rate - sigma).abs() < 1e-9);
        assert!((fit.angular_frequency - omega).abs() < 1e-9);
        assert!(damped_sinusoid(&[1.0, 0.5, 0.25, 0.125, 0.0625], 0.1).is_err());
    }

    #[test]
    fn poles_separate_a_growing_oscillation_from_a_decaying_one_and_an_offset() {
        let (grow, decay) = (Complex::new(0.01, 0.4), Complex::new(-0.05, 1.3));
        let y: Vec<f64> = (0..300)
            .map(|k| {
                let k = k as f64;
                0.3 + (grow * k).exp().re + 5.0 * (decay * k).exp().im
            })
            .collect();
        let found = poles(&y, 5).unwrap();
        let dominant = dominant_pole(&y, 8).unwrap();
        assert!(
            (dominant.norm() - grow.exp().norm()).abs() < 1e-8,
            "{dominant}"
        );
        for expected in [grow.exp(), decay.exp(), Complex::new(1.0, 0.0)] {
            let nearest = found
                .iter()
                .map(|z| (z - expected).norm())
                .fold(f64::MAX, f64::min);
            assert!(nearest < 1e-8, "{expected} not among {found:?}");
        }
    }

    #[test]
    fn the_envelope_of_a_growing_oscillation_under_a_bounded_one_grows_at_its_rate() {
        let h = 0.02;
        let (t, y): (Vec<f64>, Vec<f64>) = (0..5000)
            .map(|k| {
                let t = k as f64 * h;
                (
                    t,
                    0.01 * (0.02 * t).exp() * (4.2 * t).sin() + 1e-4 * (1.1 * t).cos(),
                )
            })
            .unzip();
        let rate = envelope_growth(&t, &y, 10.0).unwrap();
        assert!((rate - 0.02).abs() < 1e-3, "{rate}");
        let bounded: Vec<f64> = t
            .iter()
            .map(|t| (1.3 * t).sin() + 0.5 * (0.7 * t).cos())
            .collect();
        assert!(envelope_growth(&t, &bounded, 10.0).unwrap().abs() < 2e-3);
        assert!(envelope_growth(&t[..100], &y[..100], 10.0).is_err());
    }
}
