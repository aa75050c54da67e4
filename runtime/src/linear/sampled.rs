//! The sampled loop's period map: the paper's controller closed around the linear plant, exactly.
//!
//! About the closed-loop trim ([`super::trim::closed_loop_trim`]) the plant is `ẋ = A x + B u`
//! and the controller ([`crate::control::controller`]) is linear in the increments: the base pose
//! it samples is `r = P x` (the base's six independent coordinates: its position and its rotation
//! about its own axes, to first order the Euler parameters it differences), its ideal leg lengths
//! are `l̄ = L s₀`, `l̄̇ = L s₁` with `L = ∂l̄/∂r` (Eq. 18 with the platform at its ideal pose, by
//! central differences) and `(s₀, s₁, s₂)` the prediction polynomial's value, rate and
//! acceleration at the current τ, and the legs it measures are `l = C_l x`, `l̇ = C_l̇ x` (rows of
//! `C`). The static feedforward is constant, so it drops out of the increments.
//!
//! **State** at `kT⁻`, just before a sample: the plant's `x`, the controller's memory (`r(k−1)`,
//! `r(k−2)`, `v̂(k−1)`: what Eqs. 21–22 difference), the polynomial in effect `s` (3 × 6), the
//! force held by a sampled servo `u_h` (6), and two slots that are empty at `kT⁻`: the polynomial
//! pending between the sample and its lag event (3 × 6) and the legs a sampled servo measured
//! (12). **One period** is the product of four linear maps: the sample at `kT` (Eq. 21, 22 into the
//! pending slot, the memory shifted, the legs measured), the flow over `[kT, kT + lag]` with the old
//! polynomial (`ṡ₀ = s₁`, `ṡ₁ = s₂` when extrapolating, constant when holding; `u = Kp (L s₀ −
//! C_l x) + Kv (L s₁ − C_l̇ x)` for a continuous servo, `u = u_h` for a sampled one), the lag event
//! (the pending polynomial at τ = lag (extrapolate) or τ = T (hold) becomes the one in effect, a
//! sampled servo's `u_h` is computed from it and the measured legs, the slots are emptied), and the
//! flow over `[kT + lag, (k+1)T]`. The flows are matrix exponentials of the generator
//! (nalgebra's scaling-and-squaring Padé). The eigenvalues of the period map are the loop's
//! multipliers: the loop is stable when their largest modulus, the spectral radius, is below 1,
//! and an increment grows by that factor per period.
//!
//! **Conditioning.** The six legs are alike, so some multipliers come in tight clusters that are
//! nearly defective (with a sampled servo the dominant ones: at 8 Hz for T = 0.02 s), and the
//! state mixes metres, per-period rates and newtons. The eigenvalues are those of the balanced
//! map ([`super::eigen`]): unbalanced, the cluster's moduli scatter by a few percent from one
//! period to the next; balanced, the spectral radius is a smooth function of the period.
//!
//! Over a range of periods, [`scan`] finds where the loop is stable: every stable interval, and
//! the critical period `T*` that ends the first.

use model_spec::settings::{ControllerSpec, Feedforward, IdealMode, Servo};
use model_spec::{BodyRef, Scene};
use nalgebra::{Complex, DMatrix, Vector4};

use super::eigen::eigenvalues;
use super::linearize::LinearModel;
use super::LinearError;
use crate::state::{world_point, Pose};

pub mod scan;
mod simulated;

/// Central-difference step of the ideal legs' Jacobian, m or rad.
const STEP_POSE: f64 = 1e-6;

/// The controller's pieces of the period map that do not depend on its settings.
#[derive(Clone, Debug)]
pub struct LoopParts {
    /// The plant.
    pub a: DMatrix<f64>,
    /// Its actuator input.
    pub b: DMatrix<f64>,
    /// `P`: the base's pose coordinates in `x` (6 × 2dof).
    pub sampled: DMatrix<f64>,
    /// `L = ∂l̄/∂r` (legs × 6).
    pub ideal_legs: DMatrix<f64>,
    /// `C_l` (legs × 2dof).
    pub lengths: DMatrix<f64>,
    /// `C_l̇` (legs × 2dof).
    pub rates: DMatrix<f64>,
    /// Which states of the linear model's `x` these matrices keep (indices, increasing): all but
    /// the idle freedoms.
    pub states: Vec<usize>,
}

/// The pieces of one period of the loop: the period map is `exp(G (T − lag)) · lag event ·
/// exp(G lag) · sample`. The loop's state starts with the plant's `x` over the states of
/// [`active_states`] (in their order); the controller's memory and slots follow.
#[derive(Clone, Debug)]
pub struct PeriodPieces {
    /// `G`, the generator of the flow between events.
    pub generator: DMatrix<f64>,
    /// The sample at `kT`.
    pub sample: DMatrix<f64>,
    /// The lag event at `kT + lag`.
    pub lag_event: DMatrix<f64>,
}

/// The loop's multipliers at one period.
#[derive(Clone, Debug)]
pub struct Multipliers {
    /// The sampling period `T`, s.
    pub period: f64,
    /// All eigenvalues of the period map.
    pub values: Vec<Complex<f64>>,
    /// The largest modulus (the growth of an increment per period).
    pub spectral_radius: f64,
    /// The frequency of the dominant multiplier `μ`, `|arg μ| / (2π T)`, Hz (in `[0, 1/2T]`).
    pub frequency: f64,
}

impl LoopParts {
    /// The pieces of `linear` (at the closed-loop trim of a hexapod scene).
    pub fn new(linear: &LinearModel, scene: &Scene) -> Result<Self, LinearError> {
        let hexapod = scene.hexapod.as_ref().ok_or_else(|| {
            LinearError::NotApplicable(format!("scene {} has no hexapod", scene.name))
        })?;
        let BodyRef::Body(base) = hexapod.base else {
            return Err(LinearError::NotApplicable(
                "the hexapod's base is the ground: nothing to sample".into(),
            ));
        };
        let kept = active_states(&linear.a);
        let states = kept.len();
        let mut sampled = DMatrix::zeros(6, states);
        for (j, &k) in kept.iter().enumerate() {
            if let Some(&(body, axis)) = linear.coordinates.kinds().get(k) {
                if body == base {
                    sampled[(axis, j)] = 1.0;
                }
            }
        }
        let row = |name: &str| {
            linear
                .outputs
                .iter()
                .position(|o| o == name)
                .ok_or_else(|| LinearError::NotApplicable(format!("no output {name}")))
        };
        let legs = hexapod.legs.len();
        let mut lengths = DMatrix::zeros(legs, states);
        let mut rates = DMatrix::zeros(legs, states);
        for i in 0..legs {
            let length = row(&format!("leg{}.length", i + 1))?;
            let rate = row(&format!("leg{}.rate", i + 1))?;
            for (j, &k) in kept.iter().enumerate() {
                lengths[(i, j)] = linear.c[(length, k)];
                rates[(i, j)] = linear.c[(rate, k)];
            }
        }
        let q = &linear.point.q;
        let platform = Pose::initial(scene, BodyRef::Body(hexapod.platform))
            .ok_or_else(|| LinearError::NotApplicable("the platform is not a body".into()))?;
        let base_pose = Pose::of_body(q, hexapod.base);
        let ideal = |delta: &[f64; 6]| -> Vec<f64> {
            let g = model_spec::kinematics::g_matrix(&base_pose.orientation);
            let dp: Vector4<f64> =
                0.5 * g.transpose() * nalgebra::Vector3::new(delta[3], delta[4], delta[5]);
            let pose = Pose {
                position: base_pose.position + nalgebra::Vector3::new(delta[0], delta[1], delta[2]),
                orientation: (base_pose.orientation + dp).normalize(),
            };
            let mut qq = q.clone();
            pose.write_into(&mut qq, base);
            platform.write_into(&mut qq, hexapod.platform);
            (0..legs)
                .map(|i| {
                    (world_point(&qq, hexapod.base, &hexapod.base_points[i])
                        - world_point(
                            &qq,
                            BodyRef::Body(hexapod.platform),
                            &hexapod.platform_points[i],
                        ))
                    .norm()
                })
                .collect()
        };
        let mut ideal_legs = DMatrix::zeros(legs, 6);
        for j in 0..6 {
            let mut delta = [0.0; 6];
            delta[j] = STEP_POSE;
            let plus = ideal(&delta);
            delta[j] = -STEP_POSE;
            let minus = ideal(&delta);
            for i in 0..legs {
                ideal_legs[(i, j)] = (plus[i] - minus[i]) / (2.0 * STEP_POSE);
            }
        }
        Ok(LoopParts {
            a: linear.a.select_rows(&kept).select_columns(&kept),
            b: linear.b.select_rows(&kept),
            sampled,
            ideal_legs,
            lengths,
            rates,
            states: kept,
        })
    }

    /// The period map for the controller `spec` at its own period (module documentation).
    pub fn period_map(&self, spec: &ControllerSpec) -> Result<DMatrix<f64>, LinearError> {
        let pieces = self.pieces(spec)?;
        let (t, lag) = (spec.period, spec.lag);
        let before_lag = (&pieces.generator * lag).exp();
        let after_lag = (&pieces.generator * (t - lag)).exp();
        Ok(after_lag * pieces.lag_event * before_lag * pieces.sample)
    }

    /// The linear maps one period is made of, for `spec` (module documentation): for an analysis
    /// that adds states of its own to the loop's (a forcing, in [`super::response`]).
    pub fn pieces(&self, spec: &ControllerSpec) -> Result<PeriodPieces, LinearError> {
        if spec.feedforward != Feedforward::Static {
            return Err(LinearError::NotApplicable(
                "the period map is built for the static feedforward".into(),
            ));
        }
        let layout = Slots::new(self.a.nrows(), self.lengths.nrows());
        Ok(PeriodPieces {
            generator: self.generator(spec, &layout),
            sample: self.sample(spec, &layout),
            lag_event: self.lag_event(spec, &layout),
        })
    }

    /// The multipliers of [`LoopParts::period_map`].
    pub fn multipliers(&self, spec: &ControllerSpec) -> Result<Multipliers, LinearError> {
        let values = eigenvalues(&self.period_map(spec)?)?;
        let dominant = values
            .iter()
            .copied()
            .max_by(|a, b| a.norm().total_cmp(&b.norm()))
            .unwrap_or_default();
        Ok(Multipliers {
            period: spec.period,
            spectral_radius: dominant.norm(),
            frequency: dominant.arg().abs() / (std::f64::consts::TAU * spec.period),
            values,
        })
    }

    /// The generator of the flow between events.
    fn generator(&self, spec: &ControllerSpec, s: &Slots) -> DMatrix<f64> {
        let mut g = DMatrix::zeros(s.total, s.total);
        g.view_mut((0, 0), (s.x, s.x)).copy_from(&self.a);
        match spec.servo {
            Servo::Continuous => {
                let feedback = &self.lengths * spec.kp + &self.rates * spec.kv;
                let closed = &self.a - &self.b * feedback;
                g.view_mut((0, 0), (s.x, s.x)).copy_from(&closed);
                g.view_mut((0, s.signal), (s.x, 6))
                    .copy_from(&(&self.b * &self.ideal_legs * spec.kp));
                g.view_mut((0, s.signal + 6), (s.x, 6))
                    .copy_from(&(&self.b * &self.ideal_legs * spec.kv));
            }
            Servo::Sampled => {
                g.view_mut((0, s.held), (s.x, self.b.ncols()))
                    .copy_from(&self.b);
            }
        }
        if spec.ideal == IdealMode::Extrapolate {
            for k in 0..6 {
                g[(s.signal + k, s.signal + 6 + k)] = 1.0;
                g[(s.signal + 6 + k, s.signal + 12 + k)] = 1.0;
            }
        }
        g
    }

    /// The sample at `kT`: Eqs. 21–22 into the pending slot, the memory shifted, the legs measured.
    fn sample(&self, spec: &ControllerSpec, s: &Slots) -> DMatrix<f64> {
        let t = spec.period;
        let mut m = DMatrix::identity(s.total, s.total);
        let p = &self.sampled;
        let block = |m: &mut DMatrix<f64>, row: usize, col: usize, value: &DMatrix<f64>| {
            let mut view = m.view_mut((row, col), value.shape());
            view += value;
        };
        let eye = DMatrix::<f64>::identity(6, 6);
        // memory: r1 ← r, r2 ← r1, v1 ← v
        for slot in [s.r1, s.r2, s.v1] {
            m.view_mut((slot, 0), (6, s.total)).fill(0.0);
        }
        // the slots are empty at kT⁻: they are set, not carried
        m.view_mut((s.pending, 0), (s.total - s.pending, s.total))
            .fill(0.0);
        block(&mut m, s.r1, 0, p);
        block(&mut m, s.r2, s.r1, &eye);
        // v = (1.5 r − 2 r1 + 0.5 r2) / T, a = (v − v1) / T
        let (vr, v1, v2) = (p * (1.5 / t), &eye * (-2.0 / t), &eye * (0.5 / t));
        block(&mut m, s.v1, 0, &vr);
        block(&mut m, s.v1, s.r1, &v1);
        block(&mut m, s.v1, s.r2, &v2);
        let pending = s.pending;
        block(&mut m, pending, 0, p);
        block(&mut m, pending + 6, 0, &vr);
        block(&mut m, pending + 6, s.r1, &v1);
        block(&mut m, pending + 6, s.r2, &v2);
        block(&mut m, pending + 12, 0, &(&vr / t));
        block(&mut m, pending + 12, s.r1, &(&v1 / t));
        block(&mut m, pending + 12, s.r2, &(&v2 / t));
        block(&mut m, pending + 12, s.v1, &(&eye * (-1.0 / t)));
        if spec.servo == Servo::Sampled {
            let legs = self.lengths.nrows();
            block(&mut m, s.measured, 0, &self.lengths);
            block(&mut m, s.measured + legs, 0, &self.rates);
        }
        m
    }

    /// The lag event: the pending polynomial takes effect (and a sampled servo's force with it),
    /// the slots are emptied.
    fn lag_event(&self, spec: &ControllerSpec, s: &Slots) -> DMatrix<f64> {
        let tau = match spec.ideal {
            IdealMode::Extrapolate => spec.lag,
            IdealMode::Hold => spec.period,
        };
        let mut m = DMatrix::identity(s.total, s.total);
        let eye = DMatrix::<f64>::identity(6, 6);
        m.view_mut((s.signal, 0), (18, s.total)).fill(0.0);
        m.view_mut((s.pending, 0), (s.total - s.pending, s.total))
            .fill(0.0);
        // s0 = r + v τ + ½ a τ², s1 = v + a τ, s2 = a (0 when holding)
        let (pr, pv, pa) = (s.pending, s.pending + 6, s.pending + 12);
        let mut put = |row: usize, col: usize, c: f64| {
            m.view_mut((row, col), (6, 6)).copy_from(&(&eye * c));
        };
        put(s.signal, pr, 1.0);
        put(s.signal, pv, tau);
        put(s.signal, pa, 0.5 * tau * tau);
        put(s.signal + 6, pv, 1.0);
        put(s.signal + 6, pa, tau);
        if spec.ideal == IdealMode::Extrapolate {
            put(s.signal + 12, pa, 1.0);
        }
        if spec.servo == Servo::Sampled {
            // u_h = Kp (L s0 − l) + Kv (L s1 − l̇), of the new polynomial and the measured legs
            let legs = self.lengths.nrows();
            let l = &self.ideal_legs;
            let mut held = DMatrix::zeros(legs, s.total);
            let s0 = m.rows(s.signal, 6).into_owned();
            let s1 = m.rows(s.signal + 6, 6).into_owned();
            held += l * s0 * spec.kp + l * s1 * spec.kv;
            for i in 0..legs {
                held[(i, s.measured + i)] -= spec.kp;
                held[(i, s.measured + legs + i)] -= spec.kv;
            }
            m.rows_mut(s.held, legs).copy_from(&held);
        } else {
            m.rows_mut(s.held, self.b.ncols()).fill(0.0);
        }
        m
    }
}

/// The states of `A` (`x = (z, ż)`) that take part: all but the idle freedoms, a coordinate `z_k`
/// on which nothing depends and that nothing drives (columns `k` and `dof + k` of `A` zero but for
/// the kinematic `ż_k` entry, row `dof + k` zero; to 1e-7 of `A`'s scale, well above the central
/// differences' noise of ~1e-9): a lower leg part's spin.
/// Left in, each would add a multiplier 1 to every period map, a drift that does nothing.
/// Increasing: the kept coordinates, then their rates in the same order.
pub fn active_states(a: &DMatrix<f64>) -> Vec<usize> {
    let dof = a.nrows() / 2;
    let tiny = 1e-7 * a.amax();
    let idle = |k: usize| {
        let quiet_column = |c: usize, except: usize| {
            (0..a.nrows()).all(|r| r == except || a[(r, c)].abs() <= tiny)
        };
        quiet_column(k, usize::MAX)
            && quiet_column(dof + k, k)
            && (0..a.ncols()).all(|c| a[(dof + k, c)].abs() <= tiny)
    };
    (0..dof)
        .filter(|&k| !idle(k))
        .flat_map(|k| [k, dof + k])
        .collect::<std::collections::BTreeSet<_>>()
        .into_iter()
        .collect()
}

/// Where each part of the period map's state starts.
struct Slots {
    x: usize,
    r1: usize,
    r2: usize,
    v1: usize,
    signal: usize,
    held: usize,
    pending: usize,
    measured: usize,
    total: usize,
}

impl Slots {
    /// The scale of state `j` before a sample, for the steps of [`LoopParts::simulated_period_map`]
    /// (`None` for the states that are always zero there).
    fn scale(&self, j: usize, spec: &ControllerSpec) -> Option<f64> {
        let t = spec.period;
        let s2 = self.signal + 12;
        match j {
            _ if j < self.v1 => Some(1.0),
            _ if j < self.signal => Some(1.0 / t),
            _ if j < self.signal + 6 => Some(1.0),
            _ if j < s2 => Some(1.0 / t),
            _ if j < self.held => (spec.ideal == IdealMode::Extrapolate).then_some(1.0 / (t * t)),
            _ if j < self.pending => (spec.servo == Servo::Sampled).then_some(spec.kp),
            _ => None,
        }
    }

    fn new(x: usize, legs: usize) -> Self {
        let r1 = x;
        let held = r1 + 3 * 6 + 18;
        let pending = held + legs;
        let measured = pending + 18;
        Slots {
            x,
            r1,
            r2: r1 + 6,
            v1: r1 + 12,
            signal: r1 + 18,
            held,
            pending,
            measured,
            total: measured + 2 * legs,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::integrate::StepSettings;
    use crate::linear::fit::dominant_pole;
    use crate::linear::linearize::linearize;
    use crate::linear::trim::closed_loop_trim;
    use crate::linear::trim::steady_run;
    use crate::model::Model;
    use crate::reference::ReferenceModel;
    use crate::sim::{prepare_experiment, simulate, Observer, Sample, SimulationSettings, State};
    use crate::test_scenes::fast_cabin;

    /// The platform's x at every output sample.
    struct PlatformX(Vec<f64>);

    impl Observer for PlatformX {
        fn sample(&mut self, sample: &Sample<'_>) -> std::io::Result<()> {
            self.0.push(sample.q[7]);
            Ok(())
        }
    }

    /// Growth per period and frequency of a nonlinear run of `spec` from the closed-loop trim with
    /// the base kicked along x at `kick` m/s, sampled at the sampling instants, after `settle`
    /// periods.
    /// A kicked run's settings: `periods` sampling periods, one output sample per period, and
    /// tolerances well below the kick's motion.
    fn kicked_run_settings(spec: &ControllerSpec, periods: usize, kick: f64) -> SimulationSettings {
        SimulationSettings {
            t_end: periods as f64 * spec.period,
            output_interval: spec.period,
            step: StepSettings {
                rtol: 1e-3 * kick,
                atol: 1e-3 * kick,
                ..StepSettings::default()
            },
            ..SimulationSettings::default()
        }
    }

    fn simulated(
        model: &ReferenceModel,
        scene: &Scene,
        linear: &LinearModel,
        spec: &ControllerSpec,
        (periods, settle, kick): (usize, usize, f64),
    ) -> (f64, f64) {
        let mut run = steady_run(scene.run("wind").unwrap());
        run.controller = Some(spec.clone());
        let mut experiment = prepare_experiment(model, scene, &run).unwrap();
        let q = linear.point.q.clone();
        let mut zd = vec![0.0; linear.coordinates.dof()];
        zd[0] = kick;
        let mut qd = vec![0.0; q.len()];
        linear
            .coordinates
            .velocity(model, &q, &zd, &mut qd)
            .unwrap();
        let settings = kicked_run_settings(spec, periods, kick);
        let mut record = PlatformX(Vec::new());
        let start = State { t: 0.0, q, qd };
        simulate(
            model,
            scene,
            &mut experiment.inputs,
            &start,
            &settings,
            &mut record,
        )
        .unwrap();
        // the growing oscillation, apart from what still decays and the slow drifts
        let z = dominant_pole(&record.0[settle..], 8).unwrap();
        (
            z.norm(),
            z.arg().abs() / (std::f64::consts::TAU * spec.period),
        )
    }

    /// fast-cabin's `wind` run with its loop about the closed-loop trim: what every test here
    /// starts from.
    struct Loop {
        scene: Scene,
        model: ReferenceModel,
        run: model_spec::settings::Run,
        linear: LinearModel,
        parts: LoopParts,
    }

    fn fast_cabin_loop() -> Loop {
        let scene = fast_cabin();
        let model = ReferenceModel::new(&scene);
        let run = scene.run("wind").unwrap().clone();
        let point = closed_loop_trim(&model, &scene, &run).unwrap();
        let linear = linearize(&model, &scene, &point, 0).unwrap();
        let parts = LoopParts::new(&linear, &scene).unwrap();
        Loop {
            scene,
            model,
            run,
            linear,
            parts,
        }
    }

    /// The wind run's controller with the reference `ideal` and the servo `servo` at `period` (the
    /// lag capped at it).
    fn combination(
        run: &model_spec::settings::Run,
        ideal: IdealMode,
        servo: Servo,
        period: f64,
    ) -> ControllerSpec {
        let spec = ControllerSpec {
            ideal,
            servo,
            ..run.controller.clone().unwrap()
        };
        scan::at_period(&spec, period)
    }

    #[test]
    fn the_period_map_by_simulation_agrees_with_the_matrix_exponentials() {
        let Loop {
            scene,
            model,
            run,
            linear,
            parts,
        } = fast_cabin_loop();
        // continuous servos below and above their T* (0.064–0.074 s), sampled ones below theirs
        // (0.015 s): one period each is a short run
        for (ideal, servo, period) in [
            (IdealMode::Extrapolate, Servo::Continuous, 0.08),
            (IdealMode::Hold, Servo::Continuous, 0.05),
            (IdealMode::Extrapolate, Servo::Sampled, 0.01),
            (IdealMode::Hold, Servo::Sampled, 0.01),
        ] {
            let spec = combination(&run, ideal, servo, period);
            let exact = parts.period_map(&spec).unwrap();
            let simulated = parts
                .simulated_period_map(&model, &scene, &run, &linear, &spec)
                .unwrap();
            let radius = |m: &DMatrix<f64>| {
                eigenvalues(m)
                    .unwrap()
                    .iter()
                    .fold(0.0_f64, |a, z| a.max(z.norm()))
            };
            let (a, b) = (radius(&exact), radius(&simulated));
            let difference = (&exact - &simulated).amax() / exact.amax();
            eprintln!(
                "{ideal:?}/{servo:?} T = {period}: ρ {a} (exponentials) vs {b} (simulation), largest entry difference {difference:e} of the largest entry"
            );
            assert!((a - b).abs() < 1e-4, "{ideal:?}/{servo:?}: {a} vs {b}");
            assert!(
                difference < 1e-6,
                "{ideal:?}/{servo:?}: entries differ by {difference:e}"
            );
        }
    }

    /// The sum of the base's and the platform's pose increments (m, rad) at every output sample: a
    /// signal in which any mode of the loop shows.
    struct PoseSum<'a>(&'a crate::linear::coordinates::Coordinates, Vec<f64>);

    impl Observer for PoseSum<'_> {
        fn sample(&mut self, sample: &Sample<'_>) -> std::io::Result<()> {
            self.1
                .push(self.0.of_position(sample.q).iter().take(12).sum());
            Ok(())
        }
    }

    /// The growth per period and the frequency of a nonlinear run of `spec` over `periods` periods,
    /// kicked along the mode of the multiplier `mu`: the period map's state `kick · Re v / max |Re v|`
    /// (`v` its eigenvector) as the start of the plant and the controller's memory.
    #[allow(clippy::too_many_arguments)]
    fn along_mode(
        model: &dyn Model,
        scene: &Scene,
        run: &model_spec::settings::Run,
        linear: &LinearModel,
        parts: &LoopParts,
        spec: &ControllerSpec,
        mu: Complex<f64>,
        (periods, kick): (usize, f64),
    ) -> (f64, f64) {
        let v = crate::linear::eigen::eigenvector(&parts.period_map(spec).unwrap(), mu).unwrap();
        let re = v.map(|c| c.re);
        let direction = if re.amax() > 0.1 * v.iter().fold(0.0_f64, |m, c| m.max(c.norm())) {
            re
        } else {
            v.map(|c| c.im)
        };
        let state = &direction * (kick / direction.amax());
        let (mut inputs, trim, layout) = parts.nonlinear(model, scene, run, linear, spec).unwrap();
        let start = parts
            .start_of(model, linear, &layout, &trim, spec, &state, &mut inputs)
            .unwrap();
        let settings = kicked_run_settings(spec, periods, kick);
        let mut record = PoseSum(&linear.coordinates, Vec::new());
        simulate(model, scene, &mut inputs, &start, &settings, &mut record).unwrap();
        let z = dominant_pole(&record.1, 4).unwrap();
        (
            z.norm(),
            z.arg().abs() / (std::f64::consts::TAU * spec.period),
        )
    }

    /// The scan of `stewart stability`'s default range for the wind run's controller with
    /// `ideal` and `servo`.
    fn default_scan(l: &Loop, ideal: IdealMode, servo: Servo) -> scan::PeriodScan {
        let spec = combination(&l.run, ideal, servo, 0.1);
        let settings = scan::ScanSettings {
            range: [0.005, 0.2],
            steps: 40,
            resolution: 0.005 / 64.0,
            tolerance: 1e-6,
        };
        scan::scan_periods(&l.parts, &spec, &settings).unwrap()
    }

    /// At periods just below and just above the critical period of `ideal`/`servo` (and at
    /// `extra`), a run kicked along the multiplier that crosses the unit circle at `T*` decays and
    /// grows at its rate: within 2e-4 per period or 5 % of `|μ| − 1`, whichever is tighter.
    fn check_critical_period(l: &Loop, ideal: IdealMode, servo: Servo, extra: &[f64]) {
        let critical = default_scan(l, ideal, servo).critical.unwrap();
        // the multiplier that crosses the unit circle at T*, followed to either side by its
        // frequency
        let crossing = l
            .parts
            .multipliers(&combination(&l.run, ideal, servo, critical * 1.001))
            .unwrap();
        for &period in [critical * 0.95, critical * 1.05].iter().chain(extra) {
            let side = (period - critical).signum();
            let at = combination(&l.run, ideal, servo, period);
            let multipliers = l.parts.multipliers(&at).unwrap();
            let frequency_of = |z: &Complex<f64>| z.arg().abs() / (std::f64::consts::TAU * period);
            let mu = multipliers
                .values
                .iter()
                .copied()
                .filter(|z| z.im >= 0.0 && z.norm() > 0.5)
                .min_by(|a, b| {
                    (frequency_of(a) - crossing.frequency)
                        .abs()
                        .total_cmp(&(frequency_of(b) - crossing.frequency).abs())
                })
                .unwrap();
            // with it the multipliers within 1 % of its frequency: a nearly defective cluster (two
            // legs' triplets) that a run of a few hundred periods cannot tell apart
            let cluster: Vec<f64> = multipliers
                .values
                .iter()
                .filter(|z| z.im >= 0.0 && (frequency_of(z) / frequency_of(&mu) - 1.0).abs() < 0.01)
                .map(|z| z.norm())
                .collect();
            let (lowest, highest) = cluster.iter().fold((mu.norm(), mu.norm()), |(lo, hi), &r| {
                (lo.min(r), hi.max(r))
            });
            // five cycles of the mode and at least 100 periods, but no more than a growth by 100
            let cycles = (5.0 / (frequency_of(&mu) * period)).max(100.0);
            let count = cycles.min(100f64.ln() / mu.norm().ln().max(1e-12)) as usize;
            let (growth, frequency) = along_mode(
                &l.model,
                &l.scene,
                &l.run,
                &l.linear,
                &l.parts,
                &at,
                mu,
                (count, 1e-5),
            );
            eprintln!(
                "{ideal:?}/{servo:?}: T* = {critical:.5} s; T = {period:.5} s: the crossing multiplier {:.6} at {:.4} Hz (its cluster {lowest:.6}–{highest:.6}; ρ = {:.6}); a run of {count} periods {growth:.6} per period at {frequency:.4} Hz",
                mu.norm(),
                frequency_of(&mu),
                multipliers.spectral_radius,
            );
            // decays below T*, grows above, at the multipliers' rate
            assert_eq!(
                (growth - 1.0).signum(),
                side,
                "{ideal:?}/{servo:?} T = {period}"
            );
            let tolerance = (0.05 * (mu.norm() - 1.0).abs()).min(2e-4);
            assert!(
                growth > lowest - tolerance && growth < highest + tolerance,
                "{ideal:?}/{servo:?} T = {period}: run {growth} per period, multipliers {lowest}–{highest}"
            );
            assert!((frequency / frequency_of(&mu) - 1.0).abs() < 0.01);
            if side > 0.0 {
                // the growing cluster is the dominant one
                assert!((highest - multipliers.spectral_radius).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn just_below_and_above_the_critical_period_of_a_continuous_servo_runs_decay_and_grow_as_predicted(
    ) {
        let l = fast_cabin_loop();
        // with the study's grid period that its 200 s runs call bounded
        check_critical_period(&l, IdealMode::Extrapolate, Servo::Continuous, &[0.08]);
        check_critical_period(&l, IdealMode::Hold, Servo::Continuous, &[]);
    }

    #[test]
    fn just_below_and_above_the_critical_period_of_a_sampled_servo_runs_decay_and_grow_as_predicted(
    ) {
        let l = fast_cabin_loop();
        check_critical_period(&l, IdealMode::Hold, Servo::Sampled, &[]);
        check_critical_period(&l, IdealMode::Extrapolate, Servo::Sampled, &[]);
    }

    #[test]
    fn below_the_critical_period_every_period_is_stable_and_just_above_it_none() {
        let l = fast_cabin_loop();
        for ideal in [IdealMode::Extrapolate, IdealMode::Hold] {
            for servo in [Servo::Continuous, Servo::Sampled] {
                let scan = default_scan(&l, ideal, servo);
                let critical = scan.critical.unwrap();
                eprintln!(
                    "{ideal:?}/{servo:?}: T* = {critical:.6} s, stable {:?}, {} periods scanned",
                    scan.stable,
                    scan.samples.len()
                );
                assert_eq!(scan.stable[0], [0.005, critical]);
                let radius = |t: f64| {
                    l.parts
                        .multipliers(&combination(&l.run, ideal, servo, t))
                        .unwrap()
                        .spectral_radius
                };
                // an even grid far finer than the scan's own, from its low end up to T*
                for k in 0..200 {
                    let t = 0.005 + (critical - 0.005) * k as f64 / 200.0;
                    assert!(
                        radius(t) < 1.0,
                        "{ideal:?}/{servo:?}: ρ({t}) = {}",
                        radius(t)
                    );
                }
                assert!(radius(critical * (1.0 + 1e-4)) > 1.0);
            }
        }
    }

    #[test]
    fn at_the_papers_period_the_loop_diverges_at_the_rate_a_run_shows() {
        let Loop {
            scene,
            model,
            run,
            linear,
            parts,
        } = fast_cabin_loop();
        let spec = run.controller.clone().unwrap();
        let at = parts.multipliers(&spec).unwrap();
        eprintln!(
            "T = {} s: ρ = {}, {} Hz",
            spec.period, at.spectral_radius, at.frequency
        );
        let (growth, frequency) = simulated(&model, &scene, &linear, &spec, (300, 100, 1e-4));
        eprintln!("run: growth {growth} per period, {frequency} Hz");
        assert!(at.spectral_radius > 1.0);
        assert!((frequency / at.frequency - 1.0).abs() < 0.01);
        assert!(((growth - 1.0) / (at.spectral_radius - 1.0) - 1.0).abs() < 0.01);
        assert!(
            (at.frequency / 0.70 - 1.0).abs() < 0.05,
            "{} Hz",
            at.frequency
        );
    }

    #[test]
    fn a_sampled_servo_at_twice_the_rate_diverges_as_its_multipliers_say() {
        let Loop {
            scene,
            model,
            run,
            linear,
            parts,
        } = fast_cabin_loop();
        for ideal in [IdealMode::Extrapolate, IdealMode::Hold] {
            let spec = ControllerSpec {
                period: 0.02,
                lag: 0.02,
                servo: Servo::Sampled,
                ideal,
                ..run.controller.clone().unwrap()
            };
            let at = parts.multipliers(&spec).unwrap();
            let (growth, frequency) = simulated(&model, &scene, &linear, &spec, (60, 25, 1e-5));
            // a cluster of multipliers near 8 Hz grows within 1 % of each other (1.160, 1.153 per
            // period; the cluster is ill-conditioned, see the module documentation): a record of
            // 35 periods cannot tell them apart, and the platform's x follows one of them
            let run_pole =
                Complex::from_polar(growth, frequency * std::f64::consts::TAU * spec.period);
            let nearest = at
                .values
                .iter()
                .copied()
                .min_by(|a, b| (a - run_pole).norm().total_cmp(&(b - run_pole).norm()))
                .unwrap();
            let nearest_frequency = nearest.arg().abs() / (std::f64::consts::TAU * spec.period);
            eprintln!(
                "{ideal:?}: ρ = {} at {} Hz; run {growth} at {frequency} Hz, nearest multiplier {} at {} Hz",
                at.spectral_radius,
                at.frequency,
                nearest.norm(),
                nearest_frequency
            );
            assert!((frequency / nearest_frequency - 1.0).abs() < 0.01);
            assert!(((growth - 1.0) / (nearest.norm() - 1.0) - 1.0).abs() < 0.01);
            assert!(nearest.norm() > 1.0 && (nearest.norm() - at.spectral_radius).abs() < 0.01);
        }
    }
}
