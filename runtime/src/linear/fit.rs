//! Damped sinusoids fitted to sampled signals, to hold the linear models against simulations.
//!
//! A signal `y_k = Re(c e^{s t_k})` sampled at a fixed interval `h` obeys the two-term recurrence
//! `y_{k+1} = a₁ y_k + a₂ y_{k−1}` with `a₁ = 2 e^{σh} cos ωh`, `a₂ = −e^{2σh}` (`s = σ + iω`).
//! [`damped_sinusoid`] fits `a₁, a₂` by least squares over the whole record (Prony's method with
//! two poles) and returns `s`; a record that is one mode plus a little of others gives that mode's
//! `s` to the accuracy of the others' share.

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
}
