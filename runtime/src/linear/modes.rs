//! The modes of a linear model: the eigenvalues `s = σ + iω` of `A`, one per complex-conjugate
//! pair, as frequency `ω / 2π` (Hz, what a free decay shows) and damping ratio `ζ = −σ / |s|`,
//! sorted by the natural frequency `|s| / 2π`, each with a readable shape.
//!
//! **Shape.** The share of each independent coordinate in the mode's kinetic energy, counted on the
//! diagonal of the mass matrix `Tᵀ M T` ([`LinearModel::mass_matrix`]): `M_kk |v_k|² / Σ_j M_jj
//! |v_j|²` over the coordinate part `v` of the eigenvector. The diagonal keeps every share
//! non-negative and puts translations (kg) and rotations (kg m²) on one scale. A mode with
//! `|s|` below 1e-3 rad/s (a period of more than 1.7 h) is **idle**: nothing restores or damps it
//! (a leg part's spin about its own axis, on which no force acts); its `s` is zero up to the
//! central differences' noise, so it is reported as 0 Hz, ζ = 0.

use nalgebra::{Complex, DMatrix};

use super::eigen::{eigenvalues, eigenvector};
use super::linearize::LinearModel;
use super::LinearError;

/// A mode below this `|s|` (rad/s) is idle.
const IDLE: f64 = 1e-3;
/// Shares below this fraction are left out of a shape.
const SHOWN_SHARE: f64 = 0.05;

/// One mode of a linear model (module documentation).
#[derive(Clone, Debug)]
pub struct Mode {
    /// The eigenvalue `s` (rad/s), with `Im s ≥ 0`.
    pub eigenvalue: Complex<f64>,
    /// `Im s / 2π`, Hz (0 for a real eigenvalue).
    pub frequency: f64,
    /// `|s| / 2π`, Hz.
    pub natural_frequency: f64,
    /// `ζ = −Re s / |s|` (0 for an idle mode).
    pub damping_ratio: f64,
    /// Nothing restores or damps it.
    pub idle: bool,
    /// Per independent coordinate, in the order of the model's coordinates, its share of the
    /// mode's kinetic energy (sums to 1).
    pub shares: Vec<f64>,
    /// Names of the coordinates (as the model's).
    pub names: Vec<String>,
}

impl Mode {
    /// The shares of at least 5 %, largest first: `[("base.x", 0.62), …]`.
    pub fn shape(&self) -> Vec<(&str, f64)> {
        let mut shape: Vec<(&str, f64)> = self
            .names
            .iter()
            .zip(&self.shares)
            .filter(|(_, s)| **s >= SHOWN_SHARE)
            .map(|(n, s)| (n.as_str(), *s))
            .collect();
        shape.sort_by(|a, b| b.1.total_cmp(&a.1));
        shape
    }

    /// The shape as text, e.g. `base.x 62 %, platform.x 30 %`, prefixed `idle: ` for an idle mode.
    pub fn describe(&self) -> String {
        let parts: Vec<String> = self
            .shape()
            .iter()
            .map(|(n, s)| format!("{n} {:.0} %", 100.0 * s))
            .collect();
        let prefix = if self.idle { "idle: " } else { "" };
        format!("{prefix}{}", parts.join(", "))
    }
}

/// The modes of `linear`, with the shares weighed by `mass` (its [`LinearModel::mass_matrix`]).
pub fn modes(linear: &LinearModel, mass: &DMatrix<f64>) -> Result<Vec<Mode>, LinearError> {
    let dof = linear.coordinates.dof();
    let mut values = eigenvalues(&linear.a)?;
    values.retain(|s| s.im >= 0.0);
    values.sort_by(|a, b| a.norm().total_cmp(&b.norm()));
    let mut out = Vec::with_capacity(values.len());
    for s in values {
        let v = eigenvector(&linear.a, s)?;
        let energy: Vec<f64> = (0..dof).map(|k| mass[(k, k)] * v[k].norm_sqr()).collect();
        let total: f64 = energy.iter().sum();
        let idle = s.norm() < IDLE;
        out.push(Mode {
            eigenvalue: s,
            frequency: if idle {
                0.0
            } else {
                s.im / std::f64::consts::TAU
            },
            natural_frequency: if idle {
                0.0
            } else {
                s.norm() / std::f64::consts::TAU
            },
            damping_ratio: if idle { 0.0 } else { -s.re / s.norm() },
            idle,
            shares: energy.iter().map(|e| e / total).collect(),
            names: linear.coordinates.names().to_vec(),
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::integrate::StepSettings;
    use crate::linear::fit::damped_sinusoid;
    use crate::linear::linearize::linearize;
    use crate::linear::trim::{default_run, free_trim};
    use crate::model::Model;
    use crate::reference::ReferenceModel;
    use crate::sim::{simulate, ConstantInputs, Observer, Sample, SimulationSettings, State};
    use model_spec::Scene;

    /// The base's x coordinate at every output sample.
    struct BaseX(Vec<f64>);

    impl Observer for BaseX {
        fn sample(&mut self, sample: &Sample<'_>) -> std::io::Result<()> {
            self.0.push(sample.q[0]);
            Ok(())
        }
    }

    /// fast-cabin with its legs locked: a free decay of the lowest base sway, kicked along the
    /// mode's own shape, against the linear model (1 % in frequency, 5 % in damping).
    #[test]
    fn the_lowest_sway_matches_a_simulated_free_decay() {
        let scene = Scene::load(&model_spec::find_scene("fast-cabin-locked").unwrap()).unwrap();
        let model = ReferenceModel::new(&scene);
        let run = default_run(&scene);
        let u = vec![0.0; model.layout().actuators()];
        let point = free_trim(&model, &scene, &run, &u).unwrap();
        let linear = linearize(&model, &scene, &point, 0).unwrap();
        let mass = linear.mass_matrix(&model).unwrap();
        let all = modes(&linear, &mass).unwrap();
        let sway = all
            .iter()
            .find(|m| !m.idle && m.shape().first().is_some_and(|(n, _)| *n == "base.x"))
            .expect("a base sway along x");
        let idle = all.iter().filter(|m| m.idle).count();
        assert!(
            idle >= 6,
            "{idle} idle modes: the six lower-leg spins are idle"
        );
        assert!(all
            .iter()
            .filter(|m| m.idle)
            .all(|m| m.describe().starts_with("idle: lower")));
        eprintln!("modes:");
        for m in &all {
            eprintln!(
                "  {:9.5} Hz ζ {:.5}  {}",
                m.frequency,
                m.damping_ratio,
                m.describe()
            );
        }
        // kick along the mode: x(0) = ε Re v, a 5 mm sway
        let v = eigenvector(&linear.a, sway.eigenvalue).unwrap();
        let dof = linear.coordinates.dof();
        let base_x = linear
            .coordinates
            .names()
            .iter()
            .position(|n| n == "base.x")
            .unwrap();
        let scale = 0.005 / v[base_x].norm();
        let phase = v[base_x].conj() / v[base_x].norm();
        let x: Vec<f64> = v.iter().map(|c| scale * (c * phase).re).collect();
        let n = point.q.len();
        let (mut q, mut qd) = (vec![0.0; n], vec![0.0; n]);
        linear
            .coordinates
            .position(&model, &x[..dof], &mut q)
            .unwrap();
        linear
            .coordinates
            .velocity(&model, &q, &x[dof..], &mut qd)
            .unwrap();
        let periods = 4.0;
        let interval = 0.05;
        let settings = SimulationSettings {
            t_end: periods / sway.frequency,
            output_interval: interval,
            step: StepSettings {
                rtol: 1e-9,
                atol: 1e-9,
                ..StepSettings::default()
            },
            ..SimulationSettings::default()
        };
        let mut inputs = ConstantInputs::new(u);
        let mut record = BaseX(Vec::new());
        let start = State { t: 0.0, q, qd };
        simulate(&model, &scene, &mut inputs, &start, &settings, &mut record).unwrap();
        let x0 = point.q[0];
        let signal: Vec<f64> = record.0.iter().map(|x| x - x0).collect();
        let fit = damped_sinusoid(&signal, interval).unwrap();
        let frequency_error = (fit.frequency() / sway.frequency - 1.0).abs();
        let damping_error = (fit.damping_ratio() / sway.damping_ratio - 1.0).abs();
        eprintln!(
            "sway {:.5} Hz ζ {:.5}; free decay {:.5} Hz ζ {:.5}",
            sway.frequency,
            sway.damping_ratio,
            fit.frequency(),
            fit.damping_ratio()
        );
        assert!(frequency_error < 0.01, "frequency off by {frequency_error}");
        assert!(damping_error < 0.05, "damping off by {damping_error}");
    }
}
