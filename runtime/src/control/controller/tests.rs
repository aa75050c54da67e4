//! Tests of the controller against independently computed geometry and the documented schedule.

use super::*;
use model_spec::kinematics::from_axis_angle;
use model_spec::settings::Feedforward;
use nalgebra::Vector4;

const T: f64 = 0.1;
const LAG: f64 = 0.02;
const KP: f64 = 200_000.0;
const KV: f64 = 24_500.0;
/// docs/plant.md's u0 order of magnitude, N (any constant serves these tests).
const U0: f64 = -8_900.0;

fn settings(mode: IdealMode, servo: Servo) -> ControllerSpec {
    ControllerSpec {
        period: T,
        lag: LAG,
        kp: KP,
        kv: KV,
        measurement_noise: 0.0,
        ideal: mode,
        servo,
        feedforward: Feedforward::Static,
    }
}

fn on_circle(radius: f64, degrees: f64) -> Vector3<f64> {
    let a = degrees.to_radians();
    Vector3::new(radius * a.cos(), radius * a.sin(), 0.0)
}

/// docs/plant.md's hexapod: base points at 4.9 m, platform points at 1.8 m.
fn hexapod() -> Hexapod {
    Hexapod {
        base: BodyRef::Body(0),
        platform: 1,
        base_points: [-15.0, 15.0, 105.0, 135.0, 225.0, 255.0]
            .map(|a| on_circle(4.9, a))
            .to_vec(),
        platform_points: [-45.0, 45.0, 75.0, 165.0, 195.0, 285.0]
            .map(|a| on_circle(1.8, a))
            .to_vec(),
        legs: Vec::new(),
        actuators: Vec::new(),
        stroke: [7.1, 8.6],
    }
}

fn ideal_platform() -> Pose {
    Pose {
        position: Vector3::new(0.0, 0.0, -7.0),
        orientation: Vector4::new(1.0, 0.0, 0.0, 0.0),
    }
}

fn controller(mode: IdealMode, servo: Servo) -> Controller<ConstantForces> {
    Controller::new(
        &settings(mode, servo),
        &hexapod(),
        &Pose::identity(),
        &ideal_platform(),
        ConstantForces(vec![U0; 6]),
        0,
    )
    .expect("valid controller")
}

/// A base motion: pose, velocity (m/s) and world angular velocity (rad/s) at t.
struct Motion {
    pose: Pose,
    velocity: Vector3<f64>,
    angular_velocity: Vector3<f64>,
}

/// Leg lengths and rates computed here from scratch: `|r + A a_i − (r_b + b_i)|` and its derivative
/// `dᵀ(v + ω × A a_i) / l`, platform at the ideal pose (identity orientation) at rest.
fn geometry(motion: &Motion) -> ([f64; 6], [f64; 6]) {
    let h = hexapod();
    let a = rotation(&motion.pose.orientation);
    let mut lengths = [0.0; 6];
    let mut rates = [0.0; 6];
    for i in 0..6 {
        let arm = a * h.base_points[i];
        let d = motion.pose.position + arm - (ideal_platform().position + h.platform_points[i]);
        lengths[i] = d.norm();
        rates[i] = d.dot(&(motion.velocity + motion.angular_velocity.cross(&arm))) / lengths[i];
    }
    (lengths, rates)
}

fn ideal_at<F: StaticForces>(c: &Controller<F>, t: f64) -> ([f64; 6], [f64; 6]) {
    let mut lengths = [0.0; 6];
    let mut rates = [0.0; 6];
    c.ideal_legs(t, &mut lengths, &mut rates)
        .expect("ideal in range");
    (lengths, rates)
}

fn max_difference(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// Quadratic translation from an offset, constant tilted orientation.
fn quadratic_motion(t: f64) -> Motion {
    let r0 = Vector3::new(0.05, -0.02, 0.1);
    let v0 = Vector3::new(0.2, 0.1, -0.15);
    let acc = Vector3::new(-0.3, 0.25, 0.4);
    Motion {
        pose: Pose {
            position: r0 + v0 * t + acc * (0.5 * t * t),
            orientation: from_axis_angle(&Vector3::new(1.0, 2.0, 0.5).normalize(), 0.03),
        },
        velocity: v0 + acc * t,
        angular_velocity: Vector3::zeros(),
    }
}

/// A smooth non-polynomial motion: translation and rotation about a fixed axis, at 0.2 Hz.
fn swaying_motion(t: f64) -> Motion {
    let omega = std::f64::consts::TAU * 0.2;
    let axis = Vector3::new(0.3, -1.0, 0.2).normalize();
    let (s, c) = (omega * t).sin_cos();
    Motion {
        pose: Pose {
            position: Vector3::new(0.3 * s, 0.2 * c, -0.25 * s),
            orientation: from_axis_angle(&axis, 0.02 * s),
        },
        velocity: Vector3::new(0.3 * c, -0.2 * s, -0.25 * c) * omega,
        angular_velocity: axis * (0.02 * omega * c),
    }
}

/// Drives `c` through samples 0 … `samples − 1` of `motion` (legs measured at the geometric
/// values), handling every lag event, and stops just after the last sample's lag event.
fn drive<F: StaticForces>(c: &mut Controller<F>, motion: fn(f64) -> Motion, samples: u64) {
    for k in 0..samples {
        let sample = c.next_event();
        assert_eq!((sample.kind, sample.index), (EventKind::Sample, k));
        let m = motion(sample.time);
        let (l, ld) = geometry(&m);
        c.on_sample(sample.time, &m.pose, &l, &ld)
            .expect("on schedule");
        let lag = c.next_event();
        c.on_lag(lag.time).expect("on schedule");
    }
}

#[test]
fn events_are_samples_at_k_t_and_lags_at_k_t_plus_lag() {
    let c = controller(IdealMode::Extrapolate, Servo::Continuous);
    let mut t = -1.0;
    for n in 0..2000u64 {
        let e = c.next_event_after(t);
        let k = n / 2;
        let (kind, time) = if n % 2 == 0 {
            (EventKind::Sample, k as f64 * T)
        } else {
            (EventKind::Lag, k as f64 * T + LAG)
        };
        assert_eq!((e.kind, e.index, e.time), (kind, k, time), "event {n}");
        assert!(e.time > t);
        t = e.time;
    }
    // Between events, at an event given with rounding, and with no lag (samples only).
    assert_eq!(c.next_event_after(0.05).time, T);
    let e = c.next_event_after(0.3);
    assert_eq!(
        (e.kind, e.index, e.time),
        (EventKind::Lag, 3, 3.0 * T + LAG)
    );
    let mut s = settings(IdealMode::Extrapolate, Servo::Continuous);
    s.lag = 0.0;
    let no_lag = Controller::new(
        &s,
        &hexapod(),
        &Pose::identity(),
        &ideal_platform(),
        ConstantForces(vec![U0; 6]),
        0,
    )
    .expect("valid controller");
    let e = no_lag.next_event_after(0.31);
    assert_eq!((e.kind, e.index, e.time), (EventKind::Sample, 4, 4.0 * T));
}

#[test]
fn before_the_first_update_the_ideal_is_that_of_the_initial_pose_at_rest() {
    let mut c = controller(IdealMode::Extrapolate, Servo::Continuous);
    let initial = ideal_at(&c, 0.0);
    let m = swaying_motion(0.0);
    let (l, ld) = geometry(&m);
    c.on_sample(0.0, &m.pose, &l, &ld).expect("on schedule");
    let (l, ld) = ideal_at(&c, 0.01);
    assert_eq!((l, ld), initial);
    // docs/plant.md: nominal leg length 7.8085 m.
    for (length, rate) in l.iter().zip(&ld) {
        assert!((length - 7.8085).abs() < 1e-4, "length {length}");
        assert_eq!(*rate, 0.0);
    }
    let measured = l.map(|x| x - 0.001);
    let mut u = [0.0; 6];
    c.force(0.0, &measured, &[0.1; 6], &mut u)
        .expect("in range");
    for ui in u {
        assert!((ui - (KP * 0.001 - KV * 0.1 + U0)).abs() < 1e-6, "u {ui}");
    }
}

#[test]
fn predicted_lengths_are_the_geometric_ones_for_a_base_at_rest() {
    let at_rest = |_t: f64| Motion {
        pose: Pose {
            position: Vector3::new(0.4, -0.3, 0.2),
            orientation: from_axis_angle(&Vector3::new(0.0, 1.0, 1.0).normalize(), 0.05),
        },
        velocity: Vector3::zeros(),
        angular_velocity: Vector3::zeros(),
    };
    for mode in [IdealMode::Extrapolate, IdealMode::Hold] {
        let mut c = controller(mode, Servo::Continuous);
        drive(&mut c, at_rest, 5);
        let (l, ld) = geometry(&at_rest(0.0));
        for t in [0.42, 0.47, 0.5] {
            let (rl, rld) = ideal_at(&c, t);
            assert!(max_difference(&rl, &l) < 1e-12);
            assert!(max_difference(&rld, &ld) < 1e-12);
        }
    }
}

#[test]
fn predicted_lengths_are_the_geometric_ones_on_quadratic_motion_after_start_up() {
    let mut extrapolate = controller(IdealMode::Extrapolate, Servo::Continuous);
    let mut hold = controller(IdealMode::Hold, Servo::Continuous);
    // Samples 0 … 3 handled; from sample 3 on, Eq. (22) is exact, so the prediction is.
    drive(&mut extrapolate, quadratic_motion, 4);
    drive(&mut hold, quadratic_motion, 4);
    let (held_l, held_ld) = geometry(&quadratic_motion(4.0 * T));
    for t in [0.32, 0.35, 0.4] {
        let (l, ld) = geometry(&quadratic_motion(t));
        let (rl, rld) = ideal_at(&extrapolate, t);
        assert!(max_difference(&rl, &l) < 1e-12, "t = {t}");
        assert!(max_difference(&rld, &ld) < 1e-12, "t = {t}");
        // Hold: the prediction at (k+1)T all through the window.
        let (hl, hld) = ideal_at(&hold, t);
        assert!(max_difference(&hl, &held_l) < 1e-12, "t = {t}");
        assert!(max_difference(&hld, &held_ld) < 1e-12, "t = {t}");
    }
    // One sample earlier (k = 2) the acceleration is not yet exact.
    let mut early = controller(IdealMode::Extrapolate, Servo::Continuous);
    drive(&mut early, quadratic_motion, 3);
    let (l, _) = geometry(&quadratic_motion(0.3));
    assert!(max_difference(&ideal_at(&early, 0.3).0, &l) > 1e-6);
}

#[test]
fn ideal_rates_are_the_time_derivatives_of_the_ideal_lengths() {
    let mut c = controller(IdealMode::Extrapolate, Servo::Continuous);
    drive(&mut c, swaying_motion, 8);
    let h = 1e-5;
    for t in [0.73, 0.76, 0.79] {
        let (plus, _) = ideal_at(&c, t + h);
        let (minus, _) = ideal_at(&c, t - h);
        let (_, rate) = ideal_at(&c, t);
        for i in 0..6 {
            let fd = (plus[i] - minus[i]) / (2.0 * h);
            // Central difference: error ~ h² l‴, far below 1e-8 m/s here.
            assert!((fd - rate[i]).abs() < 1e-8, "leg {i}: {fd} vs {}", rate[i]);
        }
    }
}

#[test]
fn between_a_sample_and_its_lag_the_previous_prediction_acts_and_then_the_new_one() {
    let mut c = controller(IdealMode::Extrapolate, Servo::Continuous);
    drive(&mut c, quadratic_motion, 4);
    let before = c.clone();
    let m = quadratic_motion(0.4);
    let (l, ld) = geometry(&m);
    c.on_sample(0.4, &m.pose, &l, &ld).expect("on schedule");
    // Between 0.4 and 0.42 the old polynomial continues (it is exact here too, so compare it with
    // the controller from before the sample, evaluated without the schedule check).
    for t in [0.405, 0.42] {
        let (rl, rld) = ideal_at(&c, t);
        let mut old = ([0.0; 6], [0.0; 6]);
        before.for_each_ideal(t, |i, a, b| {
            old.0[i] = a;
            old.1[i] = b;
        });
        assert_eq!((rl, rld), old, "t = {t}");
        assert_eq!(c.active.prediction.sample_time, 3.0 * T);
    }
    c.on_lag(0.42).expect("on schedule");
    assert_eq!(c.active.prediction.sample_time, 4.0 * T);

    // With motion the prediction cannot follow exactly, the switch shows in the force.
    let mut c = controller(IdealMode::Extrapolate, Servo::Continuous);
    drive(&mut c, swaying_motion, 4);
    let m = swaying_motion(0.4);
    let (l, ld) = geometry(&m);
    let (mut old, mut new) = ([0.0; 6], [0.0; 6]);
    c.on_sample(0.4, &m.pose, &l, &ld).expect("on schedule");
    let old_ideal = ideal_at(&c, 0.42);
    c.force(0.42, &l, &ld, &mut old).expect("in range");
    c.on_lag(0.42).expect("on schedule");
    c.force(0.42, &l, &ld, &mut new).expect("in range");
    let new_ideal = ideal_at(&c, 0.42);
    for i in 0..6 {
        let expected_old = KP * (old_ideal.0[i] - l[i]) + KV * (old_ideal.1[i] - ld[i]) + U0;
        let expected_new = KP * (new_ideal.0[i] - l[i]) + KV * (new_ideal.1[i] - ld[i]) + U0;
        assert!((old[i] - expected_old).abs() < 1e-6);
        assert!((new[i] - expected_new).abs() < 1e-6);
        assert!((old[i] - new[i]).abs() > 1e-3, "leg {i}: no switch");
    }
}

#[test]
fn hold_is_the_extrapolation_at_the_next_sample_held_over_the_window() {
    let mut extrapolate = controller(IdealMode::Extrapolate, Servo::Continuous);
    let mut hold = controller(IdealMode::Hold, Servo::Continuous);
    drive(&mut extrapolate, swaying_motion, 6);
    drive(&mut hold, swaying_motion, 6);
    // Window of sample 5: [0.52, 0.62); the extrapolation at 0.6 = (k+1)T.
    let at_next = ideal_at(&extrapolate, 0.6);
    let m = swaying_motion(6.0 * T);
    let (l, ld) = geometry(&m);
    for t in [0.52, 0.55, 0.6, 0.61, 0.62] {
        if t == 0.61 {
            // The window runs on past the next sample until its lag event.
            hold.on_sample(6.0 * T, &m.pose, &l, &ld)
                .expect("on schedule");
        }
        let held = ideal_at(&hold, t);
        assert!(max_difference(&held.0, &at_next.0) < 1e-12, "t = {t}");
        assert!(max_difference(&held.1, &at_next.1) < 1e-12, "t = {t}");
    }
    let start = ideal_at(&extrapolate, 0.52);
    assert!(max_difference(&start.0, &at_next.0) > 1e-4);
    assert!(max_difference(&start.1, &at_next.1) > 1e-4);
}

#[test]
fn sampled_servo_holds_the_law_evaluated_with_the_sampled_legs() {
    for mode in [IdealMode::Extrapolate, IdealMode::Hold] {
        let mut sampled = controller(mode, Servo::Sampled);
        let mut continuous = controller(mode, Servo::Continuous);
        drive(&mut sampled, swaying_motion, 5);
        drive(&mut continuous, swaying_motion, 5);
        let m = swaying_motion(0.5);
        let (l, ld) = geometry(&m);
        let measured_l = l.map(|x| x + 0.003);
        let measured_ld = ld.map(|x| x - 0.01);
        sampled
            .on_sample(0.5, &m.pose, &measured_l, &measured_ld)
            .expect("on schedule");
        continuous
            .on_sample(0.5, &m.pose, &measured_l, &measured_ld)
            .expect("on schedule");
        sampled.on_lag(0.52).expect("on schedule");
        continuous.on_lag(0.52).expect("on schedule");
        // Expected: the continuous law at the instant the update takes effect with the sampled legs
        // (for Hold the ideal is constant, so any instant of the window).
        let mut expected = [0.0; 6];
        continuous
            .force(0.52, &measured_l, &measured_ld, &mut expected)
            .expect("in range");
        for t in [0.52, 0.57, 0.6] {
            let mut u = [0.0; 6];
            sampled
                .force(t, &[7.0; 6], &[1.0; 6], &mut u)
                .expect("in range");
            assert!(max_difference(&u, &expected) < 1e-6, "{mode:?}, t = {t}");
        }
    }
}

#[test]
fn model_feedforward_is_asked_for_the_pose_one_period_ahead_and_acts_after_the_lag() {
    let calls = std::cell::RefCell::new(Vec::new());
    let model = |base: &Pose, out: &mut [f64]| -> Result<(), FeedforwardError> {
        calls.borrow_mut().push(*base);
        out.fill(U0 + 1_000.0 * base.position[2]);
        Ok(())
    };
    let mut c = Controller::new(
        &ControllerSpec {
            feedforward: Feedforward::Model,
            ..settings(IdealMode::Extrapolate, Servo::Continuous)
        },
        &hexapod(),
        &Pose::identity(),
        &ideal_platform(),
        model,
        0,
    )
    .expect("valid controller");
    assert_eq!(calls.borrow().len(), 1);
    assert_eq!(c.feedforward(), &[U0; 6]);
    drive(&mut c, quadratic_motion, 4);
    assert_eq!(calls.borrow().len(), 5);
    // Sample 3's request: the exact pose at 0.4 s.
    let asked = calls.borrow()[4];
    let truth = quadratic_motion(0.4).pose;
    assert!((asked.position - truth.position).norm() < 1e-12);
    assert!((asked.orientation - truth.orientation).norm() < 1e-12);
    let expected = U0 + 1_000.0 * truth.position[2];
    let (l, ld) = ideal_at(&c, 0.35);
    let mut u = [0.0; 6];
    c.force(0.35, &l, &ld, &mut u).expect("in range");
    assert!(max_difference(&u, &[expected; 6]) < 1e-9);
    // The next sample's feedforward waits for its lag.
    let m = quadratic_motion(0.4);
    let (l, ld) = geometry(&m);
    c.on_sample(0.4, &m.pose, &l, &ld).expect("on schedule");
    assert_eq!(c.feedforward(), &[expected; 6]);
    c.on_lag(0.42).expect("on schedule");
    let next = U0 + 1_000.0 * quadratic_motion(0.5).pose.position[2];
    assert!(max_difference(c.feedforward(), &[next; 6]) < 1e-9);
}

#[test]
fn a_failing_feedforward_is_reported_with_the_time_and_changes_nothing() {
    let fail_after_start = std::cell::Cell::new(0);
    let model = |_: &Pose, out: &mut [f64]| -> Result<(), FeedforwardError> {
        fail_after_start.set(fail_after_start.get() + 1);
        if fail_after_start.get() > 1 {
            return Err(FeedforwardError::Model(ModelError::Singular {
                t: 0.0,
                detail: "no static equilibrium".to_string(),
            }));
        }
        out.fill(U0);
        Ok(())
    };
    let mut c = Controller::new(
        &ControllerSpec {
            feedforward: Feedforward::Model,
            measurement_noise: 0.001,
            ..settings(IdealMode::Extrapolate, Servo::Continuous)
        },
        &hexapod(),
        &Pose::identity(),
        &ideal_platform(),
        model,
        0,
    )
    .expect("valid controller");
    let noise_before = c.noise.clone();
    let m = quadratic_motion(0.0);
    let (l, ld) = geometry(&m);
    let err = c.on_sample(0.0, &m.pose, &l, &ld).unwrap_err();
    assert!(matches!(err, ControllerError::Feedforward { t, .. } if t == 0.0));
    assert!(err.to_string().contains("no static equilibrium"), "{err}");
    assert_eq!(c.next_event().kind, EventKind::Sample);
    assert!(c.position.last().is_none());
    assert_eq!(c.noise, noise_before);
}

#[test]
fn prediction_error_of_the_pose_is_third_order_in_the_period() {
    // Sample up to t = 2 s, compare the prediction at 2 + T with the truth (see estimate.rs for the
    // error expansion); position and orientation sway at 0.2 Hz.
    let error = |period: f64| -> (f64, f64) {
        let mut s = settings(IdealMode::Extrapolate, Servo::Continuous);
        s.period = period;
        s.lag = 0.2 * period;
        let mut c = Controller::new(
            &s,
            &hexapod(),
            &swaying_motion(0.0).pose,
            &ideal_platform(),
            ConstantForces(vec![U0; 6]),
            0,
        )
        .expect("valid controller");
        drive(&mut c, swaying_motion, (2.0 / period).round() as u64 + 1);
        let predicted = c.predicted_base_pose(2.0 + period).expect("in range");
        let truth = swaying_motion(2.0 + period).pose;
        (
            (predicted.position - truth.position).norm(),
            (predicted.orientation - truth.orientation).norm(),
        )
    };
    let (p1, o1) = error(0.1);
    let (p2, o2) = error(0.05);
    let (p3, o3) = error(0.025);
    for (what, ratio) in [
        ("position 0.1/0.05", p1 / p2),
        ("position 0.05/0.025", p2 / p3),
        ("orientation 0.1/0.05", o1 / o2),
        ("orientation 0.05/0.025", o2 / o3),
    ] {
        eprintln!("{what}: error ratio {ratio:.3}");
        // 8 within 10 % (the phase at t = 2 s is not where the T⁴ term vanishes for every
        // component; measured 7.95–7.98).
        assert!((ratio - 8.0).abs() < 0.8, "{what}: ratio {ratio}");
    }
}

#[test]
fn measurement_noise_has_the_set_deviation_and_repeats_with_its_seed() {
    let sigma = 0.001;
    let mut s = settings(IdealMode::Extrapolate, Servo::Continuous);
    s.measurement_noise = sigma;
    let make = |seed| {
        Controller::new(
            &s,
            &hexapod(),
            &Pose::identity(),
            &ideal_platform(),
            ConstantForces(vec![U0; 6]),
            seed,
        )
        .expect("valid controller")
    };
    let at_rest = |_t: f64| Motion {
        pose: Pose::identity(),
        velocity: Vector3::zeros(),
        angular_velocity: Vector3::zeros(),
    };
    let n = 3000;
    let mut c = make(5);
    let mut errors = Vec::new();
    for _ in 0..n {
        drive_one(&mut c, at_rest);
        errors.extend(c.active.prediction.position.value.iter().copied());
    }
    let count = errors.len() as f64;
    let mean = errors.iter().sum::<f64>() / count;
    let std = (errors.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / count).sqrt();
    // 9 000 deviates: mean within 5 standard errors, deviation within 5 %.
    assert!(mean.abs() < 5.0 * sigma / count.sqrt(), "mean {mean}");
    assert!((std / sigma - 1.0).abs() < 0.05, "std {std}");

    let mut a = make(9);
    let mut b = make(9);
    let mut other = make(10);
    for _ in 0..3 {
        drive_one(&mut a, at_rest);
        drive_one(&mut b, at_rest);
        drive_one(&mut other, at_rest);
    }
    let t = a.next_event().time;
    assert_eq!(ideal_at(&a, t), ideal_at(&b, t));
    assert_ne!(ideal_at(&a, t), ideal_at(&other, t));
}

/// One sample and its lag.
fn drive_one<F: StaticForces>(c: &mut Controller<F>, motion: fn(f64) -> Motion) {
    let sample = c.next_event();
    let m = motion(sample.time);
    let (l, ld) = geometry(&m);
    c.on_sample(sample.time, &m.pose, &l, &ld)
        .expect("on schedule");
    let lag = c.next_event();
    c.on_lag(lag.time).expect("on schedule");
}

#[test]
fn euler_parameters_of_either_sign_give_the_same_ideal() {
    let flipped = |t: f64| {
        let mut m = swaying_motion(t);
        if ((t / T).round() as u64) % 2 == 1 {
            m.pose.orientation = -m.pose.orientation;
        }
        m
    };
    let mut a = controller(IdealMode::Extrapolate, Servo::Continuous);
    let mut b = controller(IdealMode::Extrapolate, Servo::Continuous);
    drive(&mut a, swaying_motion, 6);
    drive(&mut b, flipped, 6);
    let (la, lda) = ideal_at(&a, 0.55);
    let (lb, ldb) = ideal_at(&b, 0.55);
    assert!(max_difference(&la, &lb) < 1e-12);
    assert!(max_difference(&lda, &ldb) < 1e-12);
}

#[test]
fn off_schedule_calls_and_bad_input_are_errors() {
    let mut c = controller(IdealMode::Extrapolate, Servo::Continuous);
    let m = quadratic_motion(0.0);
    let (l, ld) = geometry(&m);
    assert!(matches!(
        c.on_lag(0.02),
        Err(ControllerError::OffSchedule { expected, .. }) if expected.kind == EventKind::Sample
    ));
    assert!(matches!(
        c.on_sample(0.001, &m.pose, &l, &ld),
        Err(ControllerError::OffSchedule { .. })
    ));
    assert!(matches!(
        c.on_sample(0.0, &m.pose, &l[..5], &ld),
        Err(ControllerError::LegCount {
            got: 5,
            expected: 6,
            ..
        })
    ));
    c.on_sample(0.0, &m.pose, &l, &ld).expect("on schedule");
    let mut u = [0.0; 6];
    assert!(c.force(0.02, &l, &ld, &mut u).is_ok());
    assert!(matches!(
        c.force(0.03, &l, &ld, &mut u),
        Err(ControllerError::MissedEvent { missed, .. }) if missed.kind == EventKind::Lag
    ));
    assert!(matches!(
        c.on_sample(0.1, &m.pose, &l, &ld),
        Err(ControllerError::OffSchedule { .. })
    ));

    let mut s = settings(IdealMode::Hold, Servo::Sampled);
    s.lag = 1.5 * T;
    let err = Controller::new(
        &s,
        &hexapod(),
        &Pose::identity(),
        &ideal_platform(),
        ConstantForces(vec![U0; 6]),
        0,
    )
    .unwrap_err();
    assert!(err.to_string().contains("lag"), "{err}");
    let err = Controller::new(
        &settings(IdealMode::Hold, Servo::Sampled),
        &hexapod(),
        &Pose::identity(),
        &ideal_platform(),
        ConstantForces(vec![U0; 5]),
        0,
    )
    .unwrap_err();
    assert!(
        err.to_string().contains("5 static forces for 6 legs"),
        "{err}"
    );
}

#[test]
fn the_pose_of_a_body_is_read_from_its_coordinates() {
    let q = [
        9.0, 9.0, 9.0, 1.0, 0.0, 0.0, 0.0, 1.0, 2.0, 3.0, 0.6, 0.0, 0.8, 0.0,
    ];
    let pose = Pose::of_body(&q, BodyRef::Body(1));
    assert_eq!(pose.position, Vector3::new(1.0, 2.0, 3.0));
    assert_eq!(pose.orientation, Vector4::new(0.6, 0.0, 0.8, 0.0));
    assert_eq!(Pose::of_body(&q, BodyRef::Ground), Pose::identity());
}

/// The world positions of actuator `k`'s two points in `scene` at its initial pose, m.
fn actuator_length(scene: &Scene, k: usize) -> f64 {
    let actuator = &scene.actuators[k];
    let world = |body: BodyRef, point: &Vector3<f64>| {
        let pose = Pose::initial(scene, body).expect("body in the scene");
        pose.position + rotation(&pose.orientation) * point
    };
    (world(actuator.body_i, &actuator.point_i) - world(actuator.body_j, &actuator.point_j)).norm()
}

#[test]
fn on_fast_cabin_the_initial_ideal_is_the_actuator_geometry_and_the_step_moves_it() {
    let scene = crate::test_scenes::fast_cabin();
    let settings = scene
        .settings
        .controller
        .clone()
        .expect("fast-cabin has a controller");
    let hexapod = scene.hexapod.clone().expect("fast-cabin has a hexapod");
    let make = |offset: Vector3<f64>| {
        Controller::for_scene(&settings, &scene, offset, ConstantForces(vec![U0; 6]), 0)
            .expect("valid controller")
    };
    let (l, ld) = ideal_at(&make(Vector3::zeros()), 0.0);
    for (i, &k) in hexapod.actuators.iter().enumerate() {
        assert!((l[i] - actuator_length(&scene, k)).abs() < 1e-12, "leg {i}");
        assert!(
            (l[i] - 7.8085).abs() < 1e-4,
            "docs/plant.md's nominal length"
        );
        assert_eq!(ld[i], 0.0);
    }
    // Step target: the platform points move with the offset (base at its initial pose, identity).
    let offset = Vector3::new(0.5, 0.0, 0.0);
    let (stepped, _) = ideal_at(&make(offset), 0.0);
    let platform = Pose::initial(&scene, BodyRef::Body(hexapod.platform)).expect("platform");
    for i in 0..6 {
        let b = platform.position
            + offset
            + rotation(&platform.orientation) * hexapod.platform_points[i];
        let expected = (hexapod.base_points[i] - b).norm();
        assert!((stepped[i] - expected).abs() < 1e-12, "leg {i}");
        assert!(
            (stepped[i] - l[i]).abs() > 0.1,
            "leg {i} unchanged by the step"
        );
    }
}

#[test]
fn with_no_lag_a_sample_takes_effect_at_once() {
    let mut s = settings(IdealMode::Extrapolate, Servo::Continuous);
    s.lag = 0.0;
    let mut c = Controller::new(
        &s,
        &hexapod(),
        &Pose::identity(),
        &ideal_platform(),
        ConstantForces(vec![U0; 6]),
        0,
    )
    .expect("valid controller");
    for k in 0..4 {
        let t = k as f64 * T;
        let m = quadratic_motion(t);
        let (l, ld) = geometry(&m);
        c.on_sample(t, &m.pose, &l, &ld).expect("on schedule");
        assert_eq!(c.active.prediction.sample_time, t);
        assert_eq!(c.next_event().kind, EventKind::Sample);
    }
    // From sample 3 the prediction is exact (quadratic motion).
    let (l, _) = geometry(&quadratic_motion(0.35));
    assert!(max_difference(&ideal_at(&c, 0.35).0, &l) < 1e-12);
}

#[test]
fn a_memory_set_from_another_controller_makes_it_act_as_that_one() {
    for (mode, servo) in [
        (IdealMode::Extrapolate, Servo::Continuous),
        (IdealMode::Hold, Servo::Sampled),
    ] {
        // two controllers on the same schedule, one of a swaying base, one of a base at rest
        let (mut swaying, mut resting) = (controller(mode, servo), controller(mode, servo));
        drive(&mut swaying, swaying_motion, 5);
        drive(&mut resting, |_| quadratic_motion(0.0), 5);
        let memory = swaying.memory().expect("between a lag event and a sample");
        let (lengths, rates) = geometry(&swaying_motion(4.0 * T + LAG));
        let forces = |c: &Controller<ConstantForces>, t: f64| {
            let mut u = [0.0; 6];
            c.force(t, &lengths, &rates, &mut u).expect("in the window");
            u
        };
        let t = 4.0 * T + 0.05;
        assert!(max_difference(&forces(&swaying, t), &forces(&resting, t)) > 1.0);
        resting
            .set_memory(&memory)
            .expect("between a lag event and a sample");
        assert_eq!(resting.memory().as_ref(), Some(&memory));
        assert!(max_difference(&forces(&swaying, t), &forces(&resting, t)) < 1e-9);
        assert_eq!(ideal_at(&swaying, t), ideal_at(&resting, t));
        // the next sample is differenced against the memory: both go on alike
        let next = swaying_motion(5.0 * T);
        let (l, r) = geometry(&next);
        for c in [&mut swaying, &mut resting] {
            c.on_sample(5.0 * T, &next.pose, &l, &r)
                .expect("on schedule");
            assert!(c.memory().is_none(), "a result waits for its lag event");
            assert!(matches!(
                c.set_memory(&memory),
                Err(ControllerError::MemoryWhilePending { .. })
            ));
            c.on_lag(5.0 * T + LAG).expect("on schedule");
        }
        let t = 5.0 * T + 0.05;
        assert!(max_difference(&forces(&swaying, t), &forces(&resting, t)) < 1e-9);
        assert_eq!(swaying.memory(), resting.memory());
    }
}
