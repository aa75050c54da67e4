//! The wind load of docs/plant.md (the seed paper's Section 5.1): a force at the base's centre of mass
//! with three independent world components, each a mean plus a zero-mean Gaussian-like fluctuation
//! with the Davenport spectrum, synthesised by harmonic superposition with random phases.
//!
//! Davenport (along-wind gust spectrum for the mean speed `U10` at 10 m), one-sided, per component:
//! `f S(f) / σ² = c x² / (1 + x²)^{4/3}`, `x = 1200 f / U10` (f in Hz, U10 in m/s), so
//! `S(f) = c σ² x² / (f (1 + x²)^{4/3})` in N²/Hz.
//!
//! Synthesis, per component: `F(t) = mean + Σ_k a_k cos(2π f_k t + φ_k)`, k = 0 … N−1.
//! - Spacing: the band `[f_lo, f_hi]` is cut into N cells of equal width in log f (ratio
//!   `r = (f_hi/f_lo)^{1/N}`, cell k is `[f_lo r^k, f_lo r^{k+1}]`, of width
//!   `Δf_k = f_lo r^k (r − 1)`), and `f_k` is drawn uniformly in log f inside its cell (stratified
//!   jitter). Log spacing puts as many harmonics in each decade: the Davenport spectrum peaks at
//!   `x = √(3/5)` (0.0053 Hz for U10 = 8.2 m/s) and `f S(f)` at `x = √3` (0.012 Hz), both near the
//!   bottom of the band, where equal spacing would leave a handful of lines; near the cabin's
//!   0.2 Hz modes the spacing is 0.0012 Hz for N = 1024 over 0.005–2 Hz (the resonance half-power
//!   band, 0.02 Hz, holds about 17 lines). The jitter makes the sum aperiodic.
//! - Amplitudes: `a_k = sqrt(2 S(f_k) Δf_k)`, with `c` chosen so that `Σ_k S(f_k) Δf_k = σ²`
//!   exactly; since each harmonic has the mean square `a_k²/2`, the variance of the synthesised
//!   fluctuation (over the phases, or over infinite time) is exactly σ².
//! - Phases `φ_k` uniform on `[0, 2π)`.
//!
//! Randomness comes from one `u64` seed: component X draws from stream 0 of [`Rng`], Y from stream
//! 1, Z from stream 2 (non-overlapping), the jitter and phase of each harmonic in turn. The same
//! seed gives the same force, bit for bit. Evaluation at any `t` is allocation-free (amplitudes,
//! angular frequencies and phases are precomputed); it costs one cosine per harmonic and component
//! (34 µs for docs/plant.md's 3 × 1 024 in a release build), or, after [`Wind::tabulated`], a cubic
//! Hermite look-up (13 ns; 0.17 s to tabulate 200 s every 0.01 s, error about 1e-4 N).

use std::sync::{Arc, Mutex, OnceLock};

use model_spec::settings::WindSpec;
use model_spec::BodyRef;
use nalgebra::Vector3;

use super::noise::Rng;
use crate::forces::add_point_force;

/// Why a wind could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WindError {
    /// A parameter is out of its range.
    #[error("wind: {what} = {value} is out of range ({expected})")]
    OutOfRange {
        /// Which parameter.
        what: &'static str,
        /// The value given.
        value: f64,
        /// What it must be.
        expected: &'static str,
    },
}

/// The Davenport shape `x² / (f (1 + x²)^{4/3})`, `x = 1200 f / U10`, without its normalization
/// (1/Hz up to the constant). `f` in Hz (> 0), `u10` in m/s.
pub fn davenport_shape(f: f64, u10: f64) -> f64 {
    let x = 1200.0 * f / u10;
    let x2 = x * x;
    x2 / (f * (1.0 + x2).powf(4.0 / 3.0))
}

/// One component's harmonics: `Σ_k a_k cos(ω_k t + φ_k)`.
#[derive(Clone, Debug, PartialEq)]
struct Harmonics {
    /// Amplitudes `a_k`, N.
    amplitude: Vec<f64>,
    /// Angular frequencies `ω_k = 2π f_k`, rad/s.
    omega: Vec<f64>,
    /// Phases `φ_k`, rad.
    phase: Vec<f64>,
    /// The constant `c σ²` of `S(f) = c σ² · davenport_shape(f)` this component was scaled to, N².
    density_scale: f64,
}

impl Harmonics {
    /// Draws the frequencies and phases from `rng` and scales the amplitudes to `std` (see the
    /// module documentation for the rule); no harmonics at all for `std = 0` (a wind's mean only,
    /// which then costs nothing to evaluate or tabulate).
    fn synthesise(rng: &mut Rng, std: f64, u10: f64, band: [f64; 2], count: usize) -> Self {
        if std == 0.0 {
            return Harmonics {
                amplitude: Vec::new(),
                omega: Vec::new(),
                phase: Vec::new(),
                density_scale: 0.0,
            };
        }
        let ratio = (band[1] / band[0]).powf(1.0 / count as f64);
        let mut omega = Vec::with_capacity(count);
        let mut phase = Vec::with_capacity(count);
        let mut weight = Vec::with_capacity(count); // shape(f_k) Δf_k
        for k in 0..count {
            let cell_start = band[0] * ratio.powi(k as i32);
            let f = cell_start * ratio.powf(rng.uniform());
            omega.push(std::f64::consts::TAU * f);
            phase.push(std::f64::consts::TAU * rng.uniform());
            weight.push(davenport_shape(f, u10) * cell_start * (ratio - 1.0));
        }
        let density_scale = std * std / weight.iter().sum::<f64>();
        let amplitude = weight
            .iter()
            .map(|w| (2.0 * density_scale * w).sqrt())
            .collect();
        Harmonics {
            amplitude,
            omega,
            phase,
            density_scale,
        }
    }

    /// The fluctuation at `t` (s), N.
    fn value(&self, t: f64) -> f64 {
        self.amplitude
            .iter()
            .zip(&self.omega)
            .zip(&self.phase)
            .map(|((a, w), p)| a * (w * t + p).cos())
            .sum()
    }
}

/// A synthesised wind force (N, world frame, at the base's centre of mass), repeatable from its
/// seed.
#[derive(Clone, Debug, PartialEq)]
pub struct Wind {
    /// The body it acts on (index into the scene's bodies).
    body: usize,
    /// Mean force per world component, N.
    mean: [f64; 3],
    /// Standard deviation of the fluctuation per component, N.
    std: [f64; 3],
    /// Mean wind speed at 10 m, m/s.
    u10: f64,
    /// Synthesised band, Hz.
    band: [f64; 2],
    /// Fluctuations of X, Y, Z.
    components: [Harmonics; 3],
    /// Duration of the cosine ramp from 0, s (`None`: the full force from t = 0).
    ramp: Option<f64>,
    /// Factor on the whole force (1 by default; 10 for a storm).
    scale: f64,
    /// The fluctuations tabulated on `[0, duration]`, if asked for ([`Wind::tabulated`]); clones
    /// share it.
    table: Option<Arc<Table>>,
}

/// The three fluctuations and their rates at nodes `j h`, j = 0 … n, for piecewise cubic Hermite
/// interpolation: on a node interval the error is at most `h⁴/384 max|F⁗|` (for docs/plant.md's wind
/// about 1e-4 N with h = 0.01 s: the spectrum's top, 2 Hz, is sampled 50 times a period).
#[derive(Clone, Debug, PartialEq)]
struct Table {
    /// Node spacing `h`, s.
    step: f64,
    /// Fluctuation per node, N.
    values: Vec<[f64; 3]>,
    /// Its time derivative per node, N/s.
    rates: Vec<[f64; 3]>,
}

impl Table {
    /// Tabulates `components` at `nodes` nodes spaced `step` apart from t = 0. Each harmonic is
    /// advanced from node to node by a complex rotation `e^{iωh}` (re-anchored with an exact cosine
    /// and sine every 256 nodes, so rounding cannot accumulate), so building costs a few
    /// multiplications per harmonic and node rather than a cosine.
    fn build(components: &[Harmonics; 3], step: f64, nodes: usize) -> Self {
        const ANCHOR_EVERY: usize = 256;
        let mut values = vec![[0.0; 3]; nodes];
        let mut rates = vec![[0.0; 3]; nodes];
        for (axis, h) in components.iter().enumerate() {
            for ((a, w), p) in h.amplitude.iter().zip(&h.omega).zip(&h.phase) {
                let (rot_im, rot_re) = (w * step).sin_cos();
                let (mut im, mut re) = (0.0, 0.0);
                for j in 0..nodes {
                    if j % ANCHOR_EVERY == 0 {
                        (im, re) = (w * (j as f64 * step) + p).sin_cos();
                    } else {
                        (re, im) = (re * rot_re - im * rot_im, re * rot_im + im * rot_re);
                    }
                    values[j][axis] += a * re;
                    rates[j][axis] -= a * w * im;
                }
            }
        }
        Table {
            step,
            values,
            rates,
        }
    }

    /// The interpolated fluctuations at `t`, or `None` outside the table.
    fn value(&self, t: f64) -> Option<[f64; 3]> {
        let position = t / self.step;
        let j = position.floor();
        if !(0.0..(self.values.len() - 1) as f64).contains(&j) {
            return None;
        }
        let (j, s) = (j as usize, position - j);
        let (s2, s3) = (s * s, s * s * s);
        let (h00, h10, h01, h11) = (
            2.0 * s3 - 3.0 * s2 + 1.0,
            s3 - 2.0 * s2 + s,
            3.0 * s2 - 2.0 * s3,
            s3 - s2,
        );
        let (y0, y1, m0, m1) = (
            &self.values[j],
            &self.values[j + 1],
            &self.rates[j],
            &self.rates[j + 1],
        );
        Some(std::array::from_fn(|a| {
            h00 * y0[a] + h01 * y1[a] + self.step * (h10 * m0[a] + h11 * m1[a])
        }))
    }
}

/// Tabulated winds shared by the runs of one job (a sweep's cases): the table of a wind
/// ([`Wind::tabulated`]) is built once per settings, duration and step, and the runs get clones
/// that share it. Building it is most of a case's set-up (about 1.8 G instructions for
/// docs/plant.md's wind over 200 s at 0.01 s), and it does not depend on the run's scale factor.
/// The last [`WindTables::KEPT`] winds are kept (a sweep over seeds builds each one once anyway).
#[derive(Debug, Default)]
pub struct WindTables {
    /// Settings, duration and step of each kept wind, with the wind once built, most recent last.
    kept: Mutex<Vec<TableKey>>,
}

/// A wind of [`WindTables`]: what it was built from, and the wind (or why it could not be).
type TableKey = (WindSpec, f64, f64, Arc<OnceLock<Result<Wind, WindError>>>);

impl WindTables {
    /// How many winds are kept.
    pub const KEPT: usize = 8;

    /// `Wind::new(settings)?.tabulated(duration, step)`, built by the first caller that asks for
    /// these values and shared with the others (who wait for it, while callers of other winds go
    /// on).
    pub fn tabulated(
        &self,
        settings: &WindSpec,
        duration: f64,
        step: f64,
    ) -> Result<Wind, WindError> {
        let cell = {
            let mut kept = self.kept.lock().unwrap_or_else(|p| p.into_inner());
            let found = kept
                .iter()
                .find(|(s, d, h, _)| s == settings && *d == duration && *h == step)
                .map(|(.., cell)| Arc::clone(cell));
            found.unwrap_or_else(|| {
                if kept.len() == Self::KEPT {
                    kept.remove(0);
                }
                let cell = Arc::new(OnceLock::new());
                kept.push((settings.clone(), duration, step, Arc::clone(&cell)));
                cell
            })
        };
        cell.get_or_init(|| Wind::new(settings)?.tabulated(duration, step))
            .clone()
    }
}

fn check(
    what: &'static str,
    value: f64,
    ok: bool,
    expected: &'static str,
) -> Result<(), WindError> {
    if ok && value.is_finite() {
        Ok(())
    } else {
        Err(WindError::OutOfRange {
            what,
            value,
            expected,
        })
    }
}

impl Wind {
    /// Synthesises the wind of a scene's `[wind]` section: the body it acts on, the `seed` (the
    /// same seed gives the same force), the mean force per world component (N; docs/plant.md: 15 000
    /// each), the standard deviation of each component's fluctuation (N, ≥ 0; 1 000), `u10` for the
    /// Davenport spectrum (m/s, > 0; 8.2), the band (Hz, `0 < lo < hi`; 0.005–2) and the number of
    /// harmonics per component (≥ 1; 1 024).
    ///
    /// No ramp and scale 1 (see [`Wind::with_ramp`], [`Wind::scaled`]).
    pub fn new(settings: &WindSpec) -> Result<Self, WindError> {
        let WindSpec {
            body,
            seed,
            mean,
            std,
            u10,
            frequencies,
            frequency_range: band,
        } = *settings;
        for m in mean.iter() {
            check("mean", *m, true, "finite, N")?;
        }
        for s in std.iter() {
            check("std", *s, *s >= 0.0, "≥ 0, N")?;
        }
        check("u10", u10, u10 > 0.0, "> 0, m/s")?;
        check("lowest frequency", band[0], band[0] > 0.0, "> 0, Hz")?;
        check(
            "highest frequency",
            band[1],
            band[1] > band[0],
            "> the lowest, Hz",
        )?;
        check(
            "frequencies",
            frequencies as f64,
            frequencies >= 1,
            "≥ 1 harmonics",
        )?;
        let component = |axis: u32| {
            let mut rng = Rng::stream(seed, axis);
            Harmonics::synthesise(&mut rng, std[axis as usize], u10, band, frequencies)
        };
        Ok(Wind {
            body,
            mean: mean.into(),
            std: std.into(),
            u10,
            band,
            components: [component(0), component(1), component(2)],
            ramp: None,
            scale: 1.0,
            table: None,
        })
    }

    /// The same wind switched on smoothly: the whole force (mean and fluctuation) is multiplied by
    /// `(1 − cos(π t / duration)) / 2` for `0 ≤ t < duration` (s, > 0). Default: no ramp.
    pub fn with_ramp(mut self, duration: f64) -> Result<Self, WindError> {
        check("ramp duration", duration, duration > 0.0, "> 0, s")?;
        self.ramp = Some(duration);
        Ok(self)
    }

    /// The same wind with the whole force (mean and fluctuation, hence the spectrum by `factor²`)
    /// multiplied by `factor` (≥ 0; e.g. 10 for the `storm` variants). Factors compose.
    pub fn scaled(mut self, factor: f64) -> Result<Self, WindError> {
        check("scale factor", factor, factor >= 0.0, "≥ 0")?;
        self.scale *= factor;
        Ok(self)
    }

    /// The same wind with its fluctuations tabulated on `[0, duration]` (s, > 0) every `step` (s,
    /// `0 < step ≤ duration`; 0.01 s keeps the interpolation error near 1e-4 N for docs/plant.md's
    /// wind): [`Wind::force`] then costs a table look-up instead of one cosine per harmonic (3 072
    /// for docs/plant.md), and falls back to the sum beyond `duration`. The table holds
    /// `6 (duration/step + 2)` numbers (1 MB for 200 s at 0.01 s).
    pub fn tabulated(mut self, duration: f64, step: f64) -> Result<Self, WindError> {
        check("table duration", duration, duration > 0.0, "> 0, s")?;
        check(
            "table step",
            step,
            step > 0.0 && step <= duration,
            "0 < step ≤ duration, s",
        )?;
        let nodes = (duration / step).ceil() as usize + 1;
        self.table = Some(Arc::new(Table::build(&self.components, step, nodes)));
        Ok(self)
    }

    /// The force at time `t` (s): world frame, N, acting at the base's centre of mass. Zero before
    /// t = 0 (the wind acts from t = 0). Allocation-free.
    pub fn force(&self, t: f64) -> [f64; 3] {
        if t < 0.0 {
            return [0.0; 3];
        }
        let factor = self.scale * self.ramp_factor(t);
        let fluctuation = self
            .table
            .as_ref()
            .and_then(|table| table.value(t))
            .unwrap_or_else(|| std::array::from_fn(|axis| self.components[axis].value(t)));
        std::array::from_fn(|axis| factor * (self.mean[axis] + fluctuation[axis]))
    }

    /// Adds the wind's generalized force at `t` (s) to `out` (n entries, the layout of `q`): the
    /// force of [`Wind::force`] at the centre of mass of its body. Allocation-free.
    pub fn add_generalized_force(&self, q: &[f64], t: f64, out: &mut [f64]) {
        let force = Vector3::from(self.force(t));
        add_point_force(q, BodyRef::Body(self.body), &Vector3::zeros(), &force, out);
    }

    /// The body the wind acts on (index into the scene's bodies).
    pub fn body(&self) -> usize {
        self.body
    }

    /// The ramp's factor at `t ≥ 0` (1 without a ramp).
    fn ramp_factor(&self, t: f64) -> f64 {
        match self.ramp {
            Some(duration) if t < duration => {
                0.5 * (1.0 - (std::f64::consts::PI * t / duration).cos())
            }
            _ => 1.0,
        }
    }

    /// Mean force per component once the ramp is over, N (scale included).
    pub fn mean(&self) -> [f64; 3] {
        self.mean.map(|m| self.scale * m)
    }

    /// Standard deviation of each component's fluctuation once the ramp is over, N (scale
    /// included).
    pub fn std(&self) -> [f64; 3] {
        self.std.map(|s| self.scale * s)
    }

    /// The target one-sided power spectral density of component `axis` (0 = X, 1 = Y, 2 = Z) at `f`
    /// (Hz), N²/Hz: the Davenport density the harmonics were scaled to (scale included), zero
    /// outside the synthesised band. Its integral over the band is σ² to the accuracy of the
    /// log-cell sum.
    pub fn spectral_density(&self, axis: usize, f: f64) -> f64 {
        if !(self.band[0]..=self.band[1]).contains(&f) {
            return 0.0;
        }
        self.scale * self.scale * self.components[axis].density_scale * davenport_shape(f, self.u10)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// docs/plant.md's wind, with `seed`.
    fn settings(seed: u64) -> WindSpec {
        WindSpec {
            body: 0,
            seed,
            mean: Vector3::repeat(15_000.0),
            std: Vector3::repeat(1_000.0),
            u10: 8.2,
            frequencies: 1024,
            frequency_range: [0.005, 2.0],
        }
    }

    fn scene_wind(seed: u64) -> Wind {
        Wind::new(&settings(seed)).expect("valid wind")
    }

    #[test]
    fn the_shipped_fast_cabin_wind_is_scene_md_s() {
        let path = model_spec::find_scene("fast-cabin").expect("fast-cabin is shipped");
        let scene = model_spec::Scene::load(&path).expect("fast-cabin is valid");
        let from_scene = scene.settings.wind.as_ref().expect("fast-cabin has wind");
        let wind = Wind::new(from_scene).expect("valid wind");
        assert_eq!(scene.bodies[wind.body()].name, "base");
        assert_eq!(
            wind,
            Wind::new(&WindSpec {
                body: wind.body(),
                ..settings(from_scene.seed)
            })
            .expect("valid wind")
        );
    }

    #[test]
    fn the_generalized_force_is_the_force_at_the_centre_of_mass() {
        let wind = Wind::new(&WindSpec {
            body: 1,
            ..settings(2)
        })
        .expect("valid wind");
        // Two bodies, the second tilted: a force at the centre of mass has no torque part.
        let tilt = model_spec::kinematics::from_axis_angle(&Vector3::x(), 0.4);
        let mut q = vec![0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 2.0, 3.0];
        q.extend(tilt.iter());
        let mut out = vec![1.0; 14];
        wind.add_generalized_force(&q, 12.0, &mut out);
        let f = wind.force(12.0);
        let expected: Vec<f64> = [1.0; 7]
            .into_iter()
            .chain([1.0 + f[0], 1.0 + f[1], 1.0 + f[2], 1.0, 1.0, 1.0, 1.0])
            .collect();
        assert_eq!(out, expected);
    }

    #[test]
    fn the_same_seed_repeats_and_different_seeds_and_components_differ() {
        let times = [0.0, 0.37, 12.5, 199.9];
        let sample = |w: &Wind| times.map(|t| w.force(t));
        assert_eq!(sample(&scene_wind(1)), sample(&scene_wind(1)));
        let a = sample(&scene_wind(1));
        let b = sample(&scene_wind(2));
        for (fa, fb) in a.iter().zip(&b) {
            for axis in 0..3 {
                assert!((fa[axis] - fb[axis]).abs() > 1e-6, "seeds 1 and 2 agree");
            }
            assert!((fa[0] - fa[1]).abs() > 1e-6 && (fa[1] - fa[2]).abs() > 1e-6);
        }
    }

    #[test]
    fn harmonics_follow_the_spacing_and_amplitude_rule() {
        let wind = scene_wind(3);
        let (lo, hi, n) = (0.005f64, 2.0f64, 1024);
        let ratio = (hi / lo).powf(1.0 / n as f64);
        for (axis, h) in wind.components.iter().enumerate() {
            // Exactly σ²: Σ a_k² / 2 (relative 1e-12, rounding only).
            let variance: f64 = h.amplitude.iter().map(|a| a * a / 2.0).sum();
            assert!((variance / 1e6 - 1.0).abs() < 1e-12, "variance {variance}");
            for (k, (w, a)) in h.omega.iter().zip(&h.amplitude).enumerate() {
                let f = w / std::f64::consts::TAU;
                let cell = lo * ratio.powi(k as i32);
                assert!(
                    f >= cell && f <= cell * ratio,
                    "f_{k} = {f} outside its cell"
                );
                let expected = (2.0 * wind.spectral_density(axis, f) * cell * (ratio - 1.0)).sqrt();
                assert!((a - expected).abs() <= 1e-12 * expected);
            }
        }
    }

    /// Integral of the Davenport shape over `[lo, hi]` by the trapezoidal rule on 20 000 log-spaced
    /// points (relative error far below 1e-6 for this smooth integrand).
    fn shape_integral(lo: f64, hi: f64, u10: f64) -> f64 {
        let n = 20_000;
        let ln_ratio = (hi / lo).ln();
        // ∫ S df = ∫ S f d(ln f).
        let g = |i: usize| {
            let f = lo * (ln_ratio * i as f64 / n as f64).exp();
            davenport_shape(f, u10) * f
        };
        let h = ln_ratio / n as f64;
        h * ((g(0) + g(n)) / 2.0 + (1..n).map(g).sum::<f64>())
    }

    /// The target density, normalized independently of the module: σ² times the shape over its
    /// integral on the band.
    fn target_band_power(lo: f64, hi: f64) -> f64 {
        1e6 * shape_integral(lo, hi, 8.2) / shape_integral(0.005, 2.0, 8.2)
    }

    #[test]
    fn the_discrete_normalization_matches_the_continuous_one() {
        // The module's density integrates to σ² over the band; the log-cell sum with stratified
        // jitter is accurate to well under 0.5 % (measured about 0.01 %).
        for seed in [4, 5] {
            let wind = scene_wind(seed);
            for axis in 0..3 {
                let integral =
                    wind.components[axis].density_scale * shape_integral(0.005, 2.0, 8.2);
                assert!((integral / 1e6 - 1.0).abs() < 5e-3, "integral {integral}");
            }
        }
    }

    /// In-place radix-2 FFT of `(re, im)` (length a power of two).
    fn fft(data: &mut [(f64, f64)]) {
        let n = data.len();
        let mut j = 0;
        for i in 1..n {
            let mut bit = n >> 1;
            while j & bit != 0 {
                j ^= bit;
                bit >>= 1;
            }
            j |= bit;
            if i < j {
                data.swap(i, j);
            }
        }
        let mut len = 2;
        while len <= n {
            let angle = -std::f64::consts::TAU / len as f64;
            for start in (0..n).step_by(len) {
                for k in 0..len / 2 {
                    let (s, c) = (angle * k as f64).sin_cos();
                    let (ar, ai) = data[start + k];
                    let (br, bi) = data[start + k + len / 2];
                    let (tr, ti) = (br * c - bi * s, br * s + bi * c);
                    data[start + k] = (ar + tr, ai + ti);
                    data[start + k + len / 2] = (ar - tr, ai - ti);
                }
            }
            len <<= 1;
        }
    }

    #[test]
    fn fft_matches_a_direct_dft() {
        let x: Vec<(f64, f64)> = (0..16).map(|i| ((i as f64 * 0.7).sin(), 0.0)).collect();
        let mut y = x.clone();
        fft(&mut y);
        for (k, yk) in y.iter().enumerate() {
            let (mut re, mut im) = (0.0, 0.0);
            for (i, xi) in x.iter().enumerate() {
                let a = -std::f64::consts::TAU * (i * k) as f64 / 16.0;
                re += xi.0 * a.cos();
                im += xi.0 * a.sin();
            }
            assert!((yk.0 - re).abs() < 1e-12 && (yk.1 - im).abs() < 1e-12);
        }
    }

    /// Samples of the three components every `dt` (s), `n` of them, from t = 0.
    fn samples(wind: &Wind, dt: f64, n: usize) -> [Vec<f64>; 3] {
        let forces: Vec<[f64; 3]> = (0..n).map(|i| wind.force(i as f64 * dt)).collect();
        std::array::from_fn(|axis| forces.iter().map(|f| f[axis]).collect())
    }

    /// Correlation coefficient of two equally long series.
    fn correlation(x: &[f64], y: &[f64]) -> f64 {
        let n = x.len() as f64;
        let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
        let cov: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
        let vx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
        let vy: f64 = y.iter().map(|b| (b - my).powi(2)).sum();
        cov / (vx * vy).sqrt()
    }

    /// One-sided Hann-windowed periodogram of `x` (mean removed) sampled every `dt`: density,
    /// N²/Hz, at the frequencies `j / (n dt)`, j = 0 … n/2.
    fn periodogram(x: &[f64], dt: f64) -> Vec<f64> {
        let n = x.len();
        let mean = x.iter().sum::<f64>() / n as f64;
        let window: Vec<f64> = (0..n)
            .map(|i| 0.5 * (1.0 - (std::f64::consts::TAU * i as f64 / n as f64).cos()))
            .collect();
        let energy: f64 = window.iter().map(|w| w * w).sum();
        let mut data: Vec<(f64, f64)> = x
            .iter()
            .zip(&window)
            .map(|(v, w)| ((v - mean) * w, 0.0))
            .collect();
        fft(&mut data);
        data[..=n / 2]
            .iter()
            .map(|(re, im)| 2.0 * dt * (re * re + im * im) / energy)
            .collect()
    }

    /// Mean, standard deviation and spectrum over 13 107 s (2¹⁶ samples every 0.2 s; the highest
    /// harmonic, 2 Hz, is below the 2.5 Hz Nyquist frequency) for 4 seeds × 3 components.
    #[test]
    fn long_window_statistics_and_spectrum_match_the_target() {
        let (dt, n) = (0.2, 1usize << 16);
        let df = 1.0 / (n as f64 * dt);
        let bands = [[0.005, 0.02], [0.02, 0.1], [0.1, 0.5], [0.5, 2.0]];
        let mut band_ratio_sum = [0.0; 4];
        let mut var_sum = 0.0;
        let realisations = 12;
        let mut max_correlation: f64 = 0.0;
        for seed in 10..14 {
            let wind = scene_wind(seed);
            let components = samples(&wind, dt, n);
            for (a, b) in [(0, 1), (1, 2), (2, 0)] {
                max_correlation =
                    max_correlation.max(correlation(&components[a], &components[b]).abs());
            }
            for x in components {
                let mean = x.iter().sum::<f64>() / n as f64;
                let std = (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64).sqrt();
                // Each realisation: mean within 1 % of σ of 15 000 N, standard deviation within 5 %
                // of σ (the lowest harmonics are 3e-5 Hz apart and do not average out in 13 000 s;
                // measured: within 0.3 % and 2.1 %).
                assert!((mean - 15_000.0).abs() < 10.0, "seed {seed}: mean {mean}");
                assert!((std - 1_000.0).abs() < 50.0, "seed {seed}: std {std}");
                eprintln!("seed {seed}: mean {mean:.2} N, std {std:.2} N");
                var_sum += std * std;
                let p = periodogram(&x, dt);
                for (b, band) in bands.iter().enumerate() {
                    let power: f64 = p
                        .iter()
                        .enumerate()
                        .filter(|(j, _)| (band[0]..band[1]).contains(&(*j as f64 * df)))
                        .map(|(_, pj)| pj * df)
                        .sum();
                    band_ratio_sum[b] += power / target_band_power(band[0], band[1]);
                }
            }
        }
        // Averaged over the 12 realisations: variance within 2 % of σ², each band's power within
        // 5 % of the Davenport target (measured: 0.1 % and at most 2.2 %, in 0.02–0.1 Hz, where a
        // single realisation scatters by ±4 %). Independent components: correlation below 0.1.
        eprintln!("largest correlation between components: {max_correlation:.4}");
        assert!(max_correlation < 0.1, "correlation {max_correlation}");
        let var = var_sum / realisations as f64;
        eprintln!("mean variance over realisations: {var:.0} N²");
        assert!((var / 1e6 - 1.0).abs() < 0.02, "mean variance {var}");
        for (band, ratio_sum) in bands.iter().zip(band_ratio_sum) {
            let ratio = ratio_sum / realisations as f64;
            eprintln!("band {band:?} Hz: power / target = {ratio:.4}");
            assert!(
                (ratio - 1.0).abs() < 0.05,
                "band {band:?}: power / target = {ratio}"
            );
        }
    }

    #[test]
    fn the_table_matches_the_sum_and_gives_way_to_it_beyond_its_end() {
        let direct = scene_wind(8).with_ramp(5.0).expect("valid ramp");
        let table = direct.clone().tabulated(60.0, 0.01).expect("valid table");
        let mut rng = Rng::new(99);
        let mut largest: f64 = 0.0;
        for _ in 0..5_000 {
            let t = 60.0 * rng.uniform();
            let (a, b) = (direct.force(t), table.force(t));
            for axis in 0..3 {
                largest = largest.max((a[axis] - b[axis]).abs());
            }
        }
        // Hermite bound h⁴/384 max|F⁗| ≈ 1e-4 N (measured 1.3e-4 N).
        eprintln!("largest table error: {largest:.2e} N");
        assert!(largest < 1e-3, "table error {largest} N");
        assert_eq!(direct.force(75.0), table.force(75.0));
        assert!(scene_wind(8).tabulated(10.0, 20.0).is_err());
    }

    #[test]
    fn shared_tables_are_built_once_per_wind_and_equal_a_table_of_its_own() {
        let tables = WindTables::default();
        let own = Wind::new(&settings(8))
            .and_then(|w| w.tabulated(30.0, 0.01))
            .expect("valid wind");
        let first = tables.tabulated(&settings(8), 30.0, 0.01).expect("valid");
        let second = tables.tabulated(&settings(8), 30.0, 0.01).expect("valid");
        assert_eq!(first, own);
        let table = |w: &Wind| Arc::clone(w.table.as_ref().expect("a table"));
        assert!(Arc::ptr_eq(&table(&first), &table(&second)), "built once");
        let other = tables.tabulated(&settings(9), 30.0, 0.01).expect("valid");
        assert!(!Arc::ptr_eq(&table(&first), &table(&other)), "another seed");
        let longer = tables.tabulated(&settings(8), 40.0, 0.01).expect("valid");
        assert!(
            !Arc::ptr_eq(&table(&first), &table(&longer)),
            "another duration"
        );
        assert!(tables.tabulated(&settings(8), 10.0, 20.0).is_err());
        for seed in 10..10 + WindTables::KEPT as u64 {
            tables.tabulated(&settings(seed), 1.0, 0.01).expect("valid");
        }
        let rebuilt = tables.tabulated(&settings(8), 30.0, 0.01).expect("valid");
        assert!(
            !Arc::ptr_eq(&table(&first), &table(&rebuilt)),
            "only the last kept"
        );
        assert_eq!(rebuilt, own);
    }

    #[test]
    fn ramp_and_scale_act_on_the_whole_force() {
        let wind = scene_wind(6);
        let ramped = wind.clone().with_ramp(20.0).expect("valid ramp");
        let storm = wind.clone().scaled(10.0).expect("valid factor");
        assert_eq!(ramped.force(0.0), [0.0; 3]);
        assert_eq!(wind.force(-1.0), [0.0; 3]);
        for (t, factor) in [
            (5.0, 0.5 * (1.0 - (0.25 * std::f64::consts::PI).cos())),
            (10.0, 0.5),
        ] {
            let (a, b) = (ramped.force(t), wind.force(t));
            for axis in 0..3 {
                assert!((a[axis] - factor * b[axis]).abs() < 1e-9 * b[axis].abs());
            }
        }
        assert_eq!(ramped.force(20.0), wind.force(20.0));
        let (s, w) = (storm.force(33.3), wind.force(33.3));
        for axis in 0..3 {
            assert!((s[axis] - 10.0 * w[axis]).abs() < 1e-9 * w[axis].abs());
        }
        assert_eq!(storm.mean(), [150_000.0; 3]);
        assert_eq!(storm.std(), [10_000.0; 3]);
        assert!(
            (storm.spectral_density(0, 0.1) / wind.spectral_density(0, 0.1) - 100.0).abs() < 1e-9
        );
    }

    #[test]
    fn bad_parameters_are_errors_naming_them() {
        let err = Wind::new(&WindSpec {
            frequency_range: [2.0, 0.005],
            ..settings(0)
        })
        .unwrap_err();
        assert!(err.to_string().contains("highest frequency"), "{err}");
        let err = Wind::new(&WindSpec {
            std: Vector3::new(1.0, -1.0, 1.0),
            ..settings(0)
        })
        .unwrap_err();
        assert!(err.to_string().contains("std = -1"), "{err}");
        assert!(scene_wind(0).with_ramp(0.0).is_err());
        assert!(scene_wind(0).scaled(f64::NAN).is_err());
    }
}
