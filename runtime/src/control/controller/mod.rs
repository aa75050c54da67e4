//! The platform controller of docs/plant.md (the seed paper's Section 4) as a state machine that knows
//! nothing of the integrator: the simulation loop stops at the instants
//! [`Controller::next_event_after`] gives, hands over what is measured there
//! ([`Controller::on_sample`], [`Controller::on_lag`]), and asks for the actuator forces at any
//! time in between ([`Controller::force`]).
//!
//! - Every period `T` (s) the base pose is sampled (`kT`, k = 0, 1, …), optionally with Gaussian
//!   noise of standard deviation σ (m) on each position component (seeded, see [`crate::control::noise`]).
//! - Velocity and acceleration of the position and of the Euler parameters by Eqs. (21), (22); the
//!   missing history at start-up counts as at rest (see [`estimate::Differentiator`]).
//! - The base pose is predicted by Eq. (16), `r̂ + v̂ τ + ½ â τ²` with τ the time since the sample;
//!   the Euler parameters by the same polynomial, normalized. Observed Euler parameters are
//!   sign-aligned with the previous sample (p and −p are the same rotation) before differencing.
//! - Predicted leg lengths by Eq. (18): `l̄_i = |r̄_a + A(p̄_a) a_i − (r_b* + A(p_b*) b_i)|` with
//!   the platform at its ideal pose `(r_b*, p_b*)`, at rest. Rates:
//!   `l̄̇_i = d_iᵀ (v̄_a + ω̄_a × A(p̄_a) a_i) / l̄_i`, the exact time derivative of `l̄_i` along the
//!   prediction, with `v̄_a = v̂ + â τ` and `ω̄_a = 2 E(p̄) ṗ̄` from the normalized Euler-parameter
//!   polynomial. (Eq. (19) as printed uses `v̂(k)`, the rate at τ = 0; the two differ by `â τ`.
//!   Using the derivative keeps the D term consistent with the P term.)
//! - What is computed from the sample at `kT` takes effect at `kT + lag` (the lag event) and stays
//!   in effect until the next sample's lag event. Before the first lag event the ideal leg lengths
//!   are those of the initial base pose at rest.
//! - The ideal `l̄_i`, `l̄̇_i` between updates ([`IdealMode`], the scene's `reference`): `Extrapolate` (default) evaluates the prediction at
//!   τ = t − kT, continuously (τ runs from `lag` to `T + lag`); `Hold` uses its value at τ = T,
//!   `l̄_i(k+1)` and `l̄̇_i(k+1)`, constant over the whole window.
//! - Law (Eq. 23, corrected): `u_i = Kp (l̄_i − l_i) + Kv (l̄̇_i − l̇_i) + u_ff,i`, N; a positive
//!   force lengthens the leg. Servo ([`Servo`]): `Continuous` (default) evaluates it at every
//!   instant with the actual `l_i`, `l̇_i`; `Sampled` evaluates it once per sample with the `l_i`,
//!   `l̇_i` measured at `kT` and the ideal at the instant the result takes effect (τ = lag for
//!   `Extrapolate`, τ = T for `Hold`: the paper's `u_i(k+1)` read literally), and holds `u` until
//!   the next update (before the first update, `u = u_ff`).
//! - Feedforward `u_ff` ([`StaticForces`]): computed once per sample for the base pose predicted
//!   one period ahead (`r̄_a(k+1)`, `p̄_a(k+1)`), in effect with the rest of that sample's result.
//!   [`ConstantForces`] gives the paper's constant `u0` (the `static` setting); a closure that
//!   solves the statics for the given base pose gives the `model` setting. The settings'
//!   `feedforward` field tells the caller which of the two to pass; the controller itself does not
//!   read it.
//!
//! # Driving it from a simulation loop
//!
//! Integrate up to each event exactly, then tell the controller; ask for forces at any stage time
//! in between. Here the "plant" is six legs, each a 500 kg slider pushed by `u − u0` (explicit
//! Euler, for brevity), under a base at rest:
//!
//! ```
//! use nalgebra::{Vector3, Vector4};
//! use model_spec::settings::{ControllerSpec, Feedforward, IdealMode, Servo};
//! use runtime::control::controller::{ConstantForces, Controller, EventKind};
//! use runtime::state::Pose;
//! # fn main() -> Result<(), runtime::control::controller::ControllerError> {
//! # let ring = |r: f64, degrees: [f64; 6]| {
//! #     let point = |d: f64| Vector3::new(r * d.to_radians().cos(), r * d.to_radians().sin(), 0.0);
//! #     degrees.map(point).to_vec()
//! # };
//! # let hexapod = model_spec::Hexapod {
//! #     base: model_spec::BodyRef::Body(0),
//! #     platform: 1,
//! #     base_points: ring(4.9, [-15.0, 15.0, 105.0, 135.0, 225.0, 255.0]),
//! #     platform_points: ring(1.8, [-45.0, 45.0, 75.0, 165.0, 195.0, 285.0]),
//! #     legs: Vec::new(),
//! #     actuators: Vec::new(),
//! #     stroke: [7.1, 8.6],
//! # };
//! # let settings = ControllerSpec {
//! #     period: 0.1, lag: 0.02, kp: 200_000.0, kv: 24_500.0, measurement_noise: 0.0,
//! #     ideal: IdealMode::Extrapolate, servo: Servo::Continuous,
//! #     feedforward: Feedforward::Static,
//! # };
//! let u0 = [-8_900.0; 6];
//! let platform = Pose {
//!     position: Vector3::new(0.0, 0.0, -7.0),
//!     orientation: Vector4::new(1.0, 0.0, 0.0, 0.0),
//! };
//! let mut controller = Controller::new(
//!     &settings, &hexapod, &Pose::identity(), &platform, ConstantForces(u0.to_vec()), 1,
//! )?;
//! let (mut lengths, mut rates, mut u) = ([0.0; 6], [0.0; 6], [0.0; 6]);
//! controller.ideal_legs(0.0, &mut lengths, &mut rates)?;
//! for l in &mut lengths {
//!     *l += 0.01; // start 1 cm long
//! }
//! let (mut t, t_end, h): (f64, f64, f64) = (0.0, 2.0, 1e-3);
//! while t < t_end {
//!     let event = controller.next_event();
//!     let stop = event.time.min(t_end);
//!     while t < stop {
//!         let step = h.min(stop - t);
//!         controller.force(t, &lengths, &rates, &mut u)?;
//!         for i in 0..6 {
//!             lengths[i] += step * rates[i];
//!             rates[i] += step * (u[i] - u0[i]) / 500.0;
//!         }
//!         t = if stop - (t + step) < 1e-12 { stop } else { t + step };
//!     }
//!     if stop < event.time {
//!         break;
//!     }
//!     match event.kind {
//!         EventKind::Sample => controller.on_sample(t, &Pose::identity(), &lengths, &rates)?,
//!         EventKind::Lag => controller.on_lag(t)?,
//!     }
//! }
//! let mut nominal = [0.0; 6];
//! controller.ideal_legs(t, &mut nominal, &mut rates)?;
//! assert!((lengths[0] - nominal[0]).abs() < 1e-4); // settled (ζ ≈ 1.2, ω ≈ 20 rad/s)
//! # Ok(())
//! # }
//! ```

pub mod estimate;
mod memory;
mod snapshot;

use model_spec::settings::{ControllerSpec, IdealMode, Servo};

use model_spec::kinematics::rotation;
use model_spec::{BodyRef, Hexapod, Scene};
use nalgebra::Vector3;

use crate::control::noise::Rng;
use crate::model::ModelError;
use crate::state::Pose;
use estimate::{BaseMotion, BasePrediction, Differentiator};
pub use memory::Memory;
pub use snapshot::{ControllerState, StageState};

/// Why a [`StaticForces`] has no forces for a base pose.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FeedforwardError {
    /// The static solve failed (the assembly of the legs, a singular configuration).
    #[error(transparent)]
    Model(#[from] ModelError),
    /// Constant forces for another number of legs.
    #[error("{got} static forces for {expected} legs")]
    LegCount {
        /// Forces given.
        got: usize,
        /// Legs.
        expected: usize,
    },
}

/// Slack when matching a time given to [`Controller::on_sample`], [`Controller::on_lag`] or
/// [`Controller::force`] against the schedule: `1e-9 (1 + |t|)` s.
fn tolerance(t: f64) -> f64 {
    1e-9 * (1.0 + t.abs())
}

/// The feedforward: static actuator forces that hold the platform at its ideal pose.
pub trait StaticForces {
    /// Writes into `out` (one entry per leg, N, positive lengthens the leg) the static actuator
    /// forces for the base at `base` and the platform at its ideal pose.
    fn static_forces(&mut self, base: &Pose, out: &mut [f64]) -> Result<(), FeedforwardError>;
}

/// The paper's feedforward (`feedforward = "static"`): the constant forces `u0` (N, one per leg),
/// found elsewhere by a static solve at the initial base pose.
#[derive(Clone, Debug, PartialEq)]
pub struct ConstantForces(pub Vec<f64>);

impl StaticForces for ConstantForces {
    fn static_forces(&mut self, _base: &Pose, out: &mut [f64]) -> Result<(), FeedforwardError> {
        if self.0.len() != out.len() {
            return Err(FeedforwardError::LegCount {
                got: self.0.len(),
                expected: out.len(),
            });
        }
        out.copy_from_slice(&self.0);
        Ok(())
    }
}

/// A closure `(base pose, out) -> Result` is a model feedforward (`feedforward = "model"`).
impl<F> StaticForces for F
where
    F: FnMut(&Pose, &mut [f64]) -> Result<(), FeedforwardError>,
{
    fn static_forces(&mut self, base: &Pose, out: &mut [f64]) -> Result<(), FeedforwardError> {
        self(base, out)
    }
}

/// Which instant of the schedule.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EventKind {
    /// The base pose is sampled at `kT`: call [`Controller::on_sample`].
    Sample,
    /// The result of sample k takes effect at `kT + lag`: call [`Controller::on_lag`].
    Lag,
}

/// An instant at which the simulation loop must stop and tell the controller.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Event {
    /// Sample or lag.
    pub kind: EventKind,
    /// The sample index k.
    pub index: u64,
    /// The instant, s: `k as f64 * T` or that plus the lag.
    pub time: f64,
}

/// What went wrong in the controller.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ControllerError {
    /// A setting is out of its range.
    #[error("controller: {what} = {value} is out of range ({expected})")]
    OutOfRange {
        /// Which setting.
        what: &'static str,
        /// The value given.
        value: f64,
        /// What it must be.
        expected: &'static str,
    },
    /// A per-leg slice or the hexapod's point lists have the wrong length.
    #[error("controller: {what} has {got} entries for {expected} legs")]
    LegCount {
        /// Which argument.
        what: &'static str,
        /// Entries given.
        got: usize,
        /// Number of legs.
        expected: usize,
    },
    /// The scene has no hexapod to control.
    #[error("controller: scene `{scene}` has no hexapod")]
    NoHexapod {
        /// Scene name.
        scene: String,
    },
    /// `on_sample` or `on_lag` was called at a time or in an order that is not the schedule's.
    #[error("controller: event at t = {t} s, but the next one due is {expected:?}")]
    OffSchedule {
        /// The time given, s.
        t: f64,
        /// The event the controller waits for.
        expected: Event,
    },
    /// Forces were asked for past an event that was not handled.
    #[error("controller: force at t = {t} s, past the unhandled {missed:?}")]
    MissedEvent {
        /// The time asked for, s.
        t: f64,
        /// The event passed over.
        missed: Event,
    },
    /// [`Controller::set_memory`] was called while a sample's result waits for its lag event.
    #[error("controller: memory set while the result of a sample waits for {pending:?}")]
    MemoryWhilePending {
        /// The lag event waited for.
        pending: Event,
    },
    /// A [`ControllerState`] does not fit the controller it was given to.
    #[error("controller state: {0}")]
    State(String),
    /// The feedforward could not be computed.
    #[error("controller: static forces for the sample at t = {t} s failed: {source}")]
    Feedforward {
        /// Time of the sample, s.
        t: f64,
        /// The feedforward's error.
        source: FeedforwardError,
    },
}

fn check(
    what: &'static str,
    value: f64,
    ok: bool,
    expected: &'static str,
) -> Result<(), ControllerError> {
    if ok && value.is_finite() {
        Ok(())
    } else {
        Err(ControllerError::OutOfRange {
            what,
            value,
            expected,
        })
    }
}

fn check_legs(what: &'static str, got: usize, expected: usize) -> Result<(), ControllerError> {
    if got == expected {
        Ok(())
    } else {
        Err(ControllerError::LegCount {
            what,
            got,
            expected,
        })
    }
}

/// The leg geometry: base points in the base frame, platform points at the ideal pose (world).
#[derive(Clone, Debug, PartialEq)]
struct Legs {
    base_points: Vec<Vector3<f64>>,
    platform_points: Vec<Vector3<f64>>,
}

impl Legs {
    fn count(&self) -> usize {
        self.base_points.len()
    }

    /// `(l̄_i, l̄̇_i)` for the base moving as `motion` and the platform at rest at its ideal pose.
    fn ideal(&self, motion: &BaseMotion, i: usize) -> (f64, f64) {
        let arm = motion.rotation * self.base_points[i];
        let d = motion.position + arm - self.platform_points[i];
        let length = d.norm();
        let point_velocity = motion.velocity + motion.angular_velocity.cross(&arm);
        (length, d.dot(&point_velocity) / length)
    }
}

/// What one sample's computation gives, in effect from its lag event to the next one.
#[derive(Clone, Debug, PartialEq)]
struct Stage {
    prediction: BasePrediction,
    /// `u_ff`, N.
    feedforward: Vec<f64>,
    /// `l̄_i(k+1)`, m (the `Hold` ideal).
    held_length: Vec<f64>,
    /// `l̄̇_i(k+1)`, m/s.
    held_rate: Vec<f64>,
    /// The `Sampled` servo's force, N.
    held_force: Vec<f64>,
}

/// The sampled PD controller with prediction (see the module documentation). `F` supplies the
/// feedforward.
#[derive(Clone, Debug)]
pub struct Controller<F> {
    settings: ControllerSpec,
    legs: Legs,
    static_forces: F,
    noise: Rng,
    position: Differentiator<3>,
    orientation: Differentiator<4>,
    /// Index of the next sample.
    next_sample: u64,
    /// In effect now.
    active: Stage,
    /// Computed from the last sample, waiting for its lag event when `pending_ready`.
    pending: Stage,
    pending_ready: bool,
}

impl<F: StaticForces> Controller<F> {
    /// A controller for `hexapod` (its base points `a_i` and platform points `b_i`, one leg per
    /// pair).
    ///
    /// - `settings`: period `T` (> 0, s; docs/plant.md 0.1), lag (`0 ≤ lag ≤ T`, s; 0.02; with 0 a
    ///   sample takes effect at once, with `T` at the next sample, just before it is taken), gains `Kp`, `Kv` (≥ 0; 200 000 N/m, 24 500 N s/m),
    ///   measurement noise (≥ 0, m; 0), ideal and servo modes.
    /// - `initial_base`: the base pose at t = 0: the ideal's until the first lag event.
    /// - `ideal_platform`: where the platform should stay (its initial pose, or the step target).
    /// - `static_forces`: the feedforward, called now for `initial_base` and then once per sample.
    /// - `noise_seed`: seed of the measurement noise (unused when the noise is 0).
    pub fn new(
        settings: &ControllerSpec,
        hexapod: &Hexapod,
        initial_base: &Pose,
        ideal_platform: &Pose,
        mut static_forces: F,
        noise_seed: u64,
    ) -> Result<Self, ControllerError> {
        let s = settings;
        check("period", s.period, s.period > 0.0, "> 0, s")?;
        check(
            "lag",
            s.lag,
            s.lag >= 0.0 && s.lag <= s.period,
            "0 ≤ lag ≤ period, s",
        )?;
        check("kp", s.kp, s.kp >= 0.0, "≥ 0, N/m")?;
        check("kv", s.kv, s.kv >= 0.0, "≥ 0, N s/m")?;
        check(
            "measurement noise",
            s.measurement_noise,
            s.measurement_noise >= 0.0,
            "≥ 0, m",
        )?;
        let count = hexapod.base_points.len();
        check_legs("platform points", hexapod.platform_points.len(), count)?;
        let platform_rotation = rotation(&ideal_platform.orientation.normalize());
        let legs = Legs {
            base_points: hexapod.base_points.clone(),
            platform_points: hexapod
                .platform_points
                .iter()
                .map(|b| ideal_platform.position + platform_rotation * b)
                .collect(),
        };
        let prediction = BasePrediction::at_rest(initial_base);
        let mut feedforward = vec![0.0; count];
        static_forces
            .static_forces(initial_base, &mut feedforward)
            .map_err(|source| ControllerError::Feedforward { t: 0.0, source })?;
        let rest = prediction.at(0.0);
        let (held_length, held_rate) = (0..count).map(|i| legs.ideal(&rest, i)).unzip();
        let active = Stage {
            prediction,
            held_force: feedforward.clone(),
            feedforward,
            held_length,
            held_rate,
        };
        Ok(Controller {
            settings: settings.clone(),
            legs,
            static_forces,
            noise: Rng::new(noise_seed),
            position: Differentiator::new(s.period),
            orientation: Differentiator::new(s.period),
            next_sample: 0,
            pending: active.clone(),
            active,
            pending_ready: false,
        })
    }

    /// The controller for `scene`'s hexapod: the base at its initial pose, the platform's ideal
    /// pose its initial one moved by `target_offset` (world frame, m; zero for the wind runs, 0.5 m
    /// along X or Z for `step-x`, `step-z`).
    pub fn for_scene(
        settings: &ControllerSpec,
        scene: &Scene,
        target_offset: Vector3<f64>,
        static_forces: F,
        noise_seed: u64,
    ) -> Result<Self, ControllerError> {
        let no_hexapod = || ControllerError::NoHexapod {
            scene: scene.name.clone(),
        };
        let hexapod = scene.hexapod.as_ref().ok_or_else(no_hexapod)?;
        let base = Pose::initial(scene, hexapod.base).ok_or_else(no_hexapod)?;
        let mut platform =
            Pose::initial(scene, BodyRef::Body(hexapod.platform)).ok_or_else(no_hexapod)?;
        platform.position += target_offset;
        Controller::new(
            settings,
            hexapod,
            &base,
            &platform,
            static_forces,
            noise_seed,
        )
    }

    /// Number of legs (entries of every per-leg slice). Per-leg slices are in the hexapod's leg
    /// order (that of its `base_points`); leg i drives the actuator `hexapod.actuators[i]`.
    pub fn legs(&self) -> usize {
        self.legs.count()
    }

    fn sample_event(&self, index: u64) -> Event {
        Event {
            kind: EventKind::Sample,
            index,
            time: index as f64 * self.settings.period,
        }
    }

    fn lag_event(&self, index: u64) -> Event {
        Event {
            kind: EventKind::Lag,
            index,
            time: index as f64 * self.settings.period + self.settings.lag,
        }
    }

    /// The first instant of the schedule after `t` (s): samples at `k T`, lag events at `k T + lag`
    /// (none when the lag is 0), k = 0, 1, …. Times are computed as `k as f64 * T`, never
    /// accumulated; an event within the schedule's slack (`1e-9 (1 + |t|)` s) of `t` counts as at
    /// `t`, not after it, so `t = 0.3` and `3.0 * 0.1` are the same instant.
    pub fn next_event_after(&self, t: f64) -> Event {
        let first = if t < 0.0 {
            0
        } else {
            ((t / self.settings.period).floor() as u64).saturating_sub(1)
        };
        let has_lag = self.settings.lag > 0.0;
        (first..first + 4)
            .flat_map(|k| [self.sample_event(k), self.lag_event(k)])
            .filter(|e| has_lag || e.kind == EventKind::Sample)
            .find(|e| e.time > t + tolerance(t))
            .unwrap_or_else(|| self.sample_event(first + 4))
    }

    /// The event the controller waits for now: the lag of the last sample if its result is not yet
    /// in effect, otherwise the next sample.
    pub fn next_event(&self) -> Event {
        if self.pending_ready {
            self.lag_event(self.next_sample - 1)
        } else {
            self.sample_event(self.next_sample)
        }
    }

    /// The sample at `t = kT` (s): `base` is the base pose the tracker sees (noise is added here
    /// when set), `leg_lengths` (m) and `leg_rates` (m/s) the legs' measured state (used by the
    /// `Sampled` servo). Computes the prediction, the feedforward and the held values; they take
    /// effect at the lag event (at once when the lag is 0).
    pub fn on_sample(
        &mut self,
        t: f64,
        base: &Pose,
        leg_lengths: &[f64],
        leg_rates: &[f64],
    ) -> Result<(), ControllerError> {
        let due = self.next_event();
        if due.kind != EventKind::Sample || (t - due.time).abs() > tolerance(due.time) {
            return Err(ControllerError::OffSchedule { t, expected: due });
        }
        check_legs("leg lengths", leg_lengths.len(), self.legs())?;
        check_legs("leg rates", leg_rates.len(), self.legs())?;

        // Work on copies of the noise generator and the differentiators, committed at the end, so
        // that a failing feedforward leaves the controller as it was.
        let mut noise = self.noise.clone();
        let sigma = self.settings.measurement_noise;
        let mut observed = base.position;
        if sigma > 0.0 {
            observed += Vector3::from_fn(|_, _| sigma * noise.normal());
        }
        let mut orientation = base.orientation;
        if self
            .orientation
            .last()
            .is_some_and(|last| last.dot(&orientation) < 0.0)
        {
            orientation = -orientation;
        }
        let (mut position_diff, mut orientation_diff) =
            (self.position.clone(), self.orientation.clone());
        let prediction = BasePrediction {
            sample_time: due.time,
            position: position_diff.push(observed),
            orientation: orientation_diff.push(orientation),
        };
        let period = self.settings.period;
        let ahead = prediction.at(period);
        let ahead_pose = Pose {
            position: ahead.position,
            orientation: ahead.orientation,
        };
        let stage = &mut self.pending;
        self.static_forces
            .static_forces(&ahead_pose, &mut stage.feedforward)
            .map_err(|source| ControllerError::Feedforward { t, source })?;
        for i in 0..self.legs.count() {
            (stage.held_length[i], stage.held_rate[i]) = self.legs.ideal(&ahead, i);
        }
        if self.settings.servo == Servo::Sampled {
            let servo_tau = match self.settings.ideal {
                IdealMode::Extrapolate => self.settings.lag,
                IdealMode::Hold => period,
            };
            let effect = prediction.at(servo_tau);
            let (kp, kv) = (self.settings.kp, self.settings.kv);
            for i in 0..self.legs.count() {
                let (length, rate) = self.legs.ideal(&effect, i);
                stage.held_force[i] = kp * (length - leg_lengths[i])
                    + kv * (rate - leg_rates[i])
                    + stage.feedforward[i];
            }
        }
        stage.prediction = prediction;
        self.noise = noise;
        self.position = position_diff;
        self.orientation = orientation_diff;
        self.next_sample += 1;
        self.pending_ready = true;
        if self.settings.lag == 0.0 {
            self.activate();
        }
        Ok(())
    }

    /// The lag event at `t = kT + lag` (s): the result of sample k takes effect.
    pub fn on_lag(&mut self, t: f64) -> Result<(), ControllerError> {
        let due = self.next_event();
        if due.kind != EventKind::Lag || (t - due.time).abs() > tolerance(due.time) {
            return Err(ControllerError::OffSchedule { t, expected: due });
        }
        self.activate();
        Ok(())
    }

    fn activate(&mut self) {
        std::mem::swap(&mut self.active, &mut self.pending);
        self.pending_ready = false;
    }

    /// Errors when `t` lies past the event the controller waits for.
    fn check_time(&self, t: f64) -> Result<(), ControllerError> {
        let due = self.next_event();
        if t > due.time + tolerance(due.time) {
            return Err(ControllerError::MissedEvent { t, missed: due });
        }
        Ok(())
    }

    /// Calls `f(i, l̄_i, l̄̇_i)` for the ideal in effect at `t` (s).
    fn for_each_ideal(&self, t: f64, mut f: impl FnMut(usize, f64, f64)) {
        let stage = &self.active;
        match self.settings.ideal {
            IdealMode::Hold => {
                for (i, (&l, &r)) in stage.held_length.iter().zip(&stage.held_rate).enumerate() {
                    f(i, l, r);
                }
            }
            IdealMode::Extrapolate => {
                let motion = stage.prediction.at(t - stage.prediction.sample_time);
                for i in 0..self.legs.count() {
                    let (l, r) = self.legs.ideal(&motion, i);
                    f(i, l, r);
                }
            }
        }
    }

    /// The actuator forces at `t` (s) into `out` (N, one per leg, positive lengthens), given the
    /// legs' actual lengths (m) and rates (m/s) (ignored by the `Sampled` servo). `t` must not lie
    /// past the event the controller waits for ([`Controller::next_event`]); at that instant itself
    /// the old result still applies (the left limit). Allocation-free.
    pub fn force(
        &self,
        t: f64,
        leg_lengths: &[f64],
        leg_rates: &[f64],
        out: &mut [f64],
    ) -> Result<(), ControllerError> {
        check_legs("leg lengths", leg_lengths.len(), self.legs())?;
        check_legs("leg rates", leg_rates.len(), self.legs())?;
        check_legs("force output", out.len(), self.legs())?;
        self.check_time(t)?;
        match self.settings.servo {
            Servo::Sampled => out.copy_from_slice(&self.active.held_force),
            Servo::Continuous => {
                let (kp, kv, ff) = (self.settings.kp, self.settings.kv, &self.active.feedforward);
                self.for_each_ideal(t, |i, length, rate| {
                    out[i] = kp * (length - leg_lengths[i]) + kv * (rate - leg_rates[i]) + ff[i];
                });
            }
        }
        Ok(())
    }

    /// The ideal leg lengths in effect at `t` (s): `l̄_i` (m) into `lengths`, `l̄̇_i` (m/s) into
    /// `rates`.
    /// Same time rule as [`Controller::force`]. Allocation-free.
    pub fn ideal_legs(
        &self,
        t: f64,
        lengths: &mut [f64],
        rates: &mut [f64],
    ) -> Result<(), ControllerError> {
        check_legs("ideal lengths", lengths.len(), self.legs())?;
        check_legs("ideal rates", rates.len(), self.legs())?;
        self.check_time(t)?;
        self.for_each_ideal(t, |i, length, rate| {
            lengths[i] = length;
            rates[i] = rate;
        });
        Ok(())
    }

    /// The feedforward `u_ff` in effect (N, one per leg).
    pub fn feedforward(&self) -> &[f64] {
        &self.active.feedforward
    }

    /// The predicted base pose the ideal in effect at `t` (s) is built on (τ = t − kT for
    /// `Extrapolate`, τ = T for `Hold`). Same time rule as [`Controller::force`].
    pub fn predicted_base_pose(&self, t: f64) -> Result<Pose, ControllerError> {
        self.check_time(t)?;
        let prediction = &self.active.prediction;
        let tau = match self.settings.ideal {
            IdealMode::Extrapolate => t - prediction.sample_time,
            IdealMode::Hold => self.settings.period,
        };
        let motion = prediction.at(tau);
        Ok(Pose {
            position: motion.position,
            orientation: motion.orientation,
        })
    }
}

#[cfg(test)]
mod tests;
