//! The numbers of a run's report (docs/plant.md, Runs): RMS deviations of the base and the platform from
//! their ideal poses, reduction factors, leg extremes against the stroke, wind statistics.

use nalgebra::{Rotation3, Vector3};
use serde::{Deserialize, Serialize};

use super::trajectory::{BodyPose, Trajectory};
use super::ReportError;

/// The six components of a pose deviation, in the order of every `[f64; 6]` here: X, Y, Z (m), then
/// θx, θy, θz (deg).
pub const AXES: [&str; 6] = ["X", "Y", "Z", "θx", "θy", "θz"];

/// Units of [`AXES`].
pub const AXIS_UNITS: [&str; 6] = ["m", "m", "m", "deg", "deg", "deg"];

/// A pose a body should keep: centre of mass (m) and rotation vector of its orientation `A` (rad).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct IdealPose {
    /// Centre of mass, world frame, m.
    pub position: [f64; 3],
    /// Rotation vector (axis times angle) of `A`, rad.
    pub rotation: [f64; 3],
}

impl IdealPose {
    /// The pose of a stored sample.
    pub fn of(pose: &BodyPose) -> Self {
        IdealPose {
            position: pose.position.into(),
            rotation: pose.orientation.scaled_axis().into(),
        }
    }

    /// Position and orientation matrix of this pose.
    pub fn body_pose(&self) -> BodyPose {
        BodyPose {
            position: Vector3::from(self.position),
            orientation: Rotation3::new(Vector3::from(self.rotation)),
        }
    }
}

/// Deviation of every sample from `reference`, per component of [`AXES`]: `r(t) − r_ref` (m) and
/// the rotation vector of `A(t) A_refᵀ` (deg).
pub fn deviations(poses: &[BodyPose], reference: &IdealPose) -> [Vec<f64>; 6] {
    let reference = reference.body_pose();
    let mut out: [Vec<f64>; 6] = Default::default();
    for pose in poses {
        let dr = pose.position - reference.position;
        let dtheta = (pose.orientation * reference.orientation.inverse()).scaled_axis();
        for i in 0..3 {
            out[i].push(dr[i]);
            out[i + 3].push(dtheta[i].to_degrees());
        }
    }
    out
}

/// Root mean square `sqrt(mean(v²))`; 0 for no values.
pub fn rms(values: impl ExactSizeIterator<Item = f64>) -> f64 {
    let n = values.len();
    if n == 0 {
        return 0.0;
    }
    (values.map(|v| v * v).sum::<f64>() / n as f64).sqrt()
}

/// RMS deviations of the base and the platform, per component of [`AXES`] (m, deg): the layout of
/// the paper's Table 1.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RmsTable {
    /// The base (cable car), X Y Z (m) θx θy θz (deg).
    pub base: [f64; 6],
    /// The stabilized platform, same order and units.
    pub platform: [f64; 6],
}

impl RmsTable {
    /// RMS over the samples whose index `keep` accepts.
    pub fn over(base: &[Vec<f64>; 6], platform: &[Vec<f64>; 6], keep: &[bool]) -> Self {
        let of = |dev: &[Vec<f64>; 6]| -> [f64; 6] {
            std::array::from_fn(|i| {
                let kept: Vec<f64> = dev[i]
                    .iter()
                    .zip(keep)
                    .filter(|(_, &k)| k)
                    .map(|(&v, _)| v)
                    .collect();
                rms(kept.into_iter())
            })
        };
        RmsTable {
            base: of(base),
            platform: of(platform),
        }
    }

    /// Base RMS over platform RMS per component; `None` where the platform's RMS is 0.
    pub fn reduction(&self) -> [Option<f64>; 6] {
        std::array::from_fn(|i| (self.platform[i] > 0.0).then(|| self.base[i] / self.platform[i]))
    }
}

/// An extreme value of one leg's signal and when it first occurs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Extreme {
    /// The leg (e.g. `leg3`).
    pub leg: String,
    /// The value (m, m/s or N, by the signal).
    pub value: f64,
    /// First time it occurs, s.
    pub t: f64,
}

/// One leg's extremes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LegExtremes {
    /// The leg.
    pub leg: String,
    /// Shortest length, m.
    pub min_length: Extreme,
    /// Longest length, m.
    pub max_length: Extreme,
    /// Stroke used, `max − min` length, m (the paper's "elongation").
    pub stroke_used: f64,
    /// Largest |length rate|, m/s (the paper's "sliding velocity").
    pub max_abs_rate: Extreme,
    /// Largest |actuator force|, N.
    pub max_abs_force: Extreme,
}

/// A leg outside the stroke limits.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StrokeExcursion {
    /// The leg.
    pub leg: String,
    /// `below` the shorter limit or `above` the longer.
    pub side: String,
    /// The limit crossed, m.
    pub limit: f64,
    /// First sample outside, s, and the length there, m.
    pub first: Extreme,
    /// Farthest outside: the length (m) and its time.
    pub worst: Extreme,
}

/// Leg extremes against the limits of the paper's Section 5.1.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Extremes {
    /// Stroke limits, shortest and longest leg length, m (paper: 7.1, 8.6).
    pub stroke: [f64; 2],
    /// Largest elongation the paper required, m (1.5).
    pub elongation_limit: f64,
    /// Sliding velocity the paper required, m/s (1).
    pub sliding_velocity_limit: f64,
    /// Shortest length of any leg, m.
    pub min_length: Extreme,
    /// Longest length of any leg, m.
    pub max_length: Extreme,
    /// Largest stroke used by one leg, m, and that leg.
    pub max_stroke_used: f64,
    /// The leg of `max_stroke_used`.
    pub max_stroke_used_leg: String,
    /// Largest |rate| of any leg, m/s.
    pub max_abs_rate: Extreme,
    /// Largest |force| of any leg, N.
    pub max_abs_force: Extreme,
    /// Every leg outside the stroke, in leg order (empty: none).
    pub excursions: Vec<StrokeExcursion>,
    /// Per leg.
    pub legs: Vec<LegExtremes>,
}

/// Limits the extremes are compared against.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LegLimits {
    /// Shortest and longest leg length, m.
    pub stroke: [f64; 2],
    /// Largest elongation, m.
    pub elongation: f64,
    /// Largest sliding velocity, m/s.
    pub sliding_velocity: f64,
}

/// The first sample where `score` is largest (ties keep the earliest).
fn largest(t: &[f64], values: &[f64], leg: &str, score: impl Fn(f64) -> f64) -> Extreme {
    let mut best = 0;
    for (k, &v) in values.iter().enumerate() {
        if score(v) > score(values[best]) {
            best = k;
        }
    }
    Extreme {
        leg: leg.to_string(),
        value: values[best],
        t: t[best],
    }
}

fn excursion(
    t: &[f64],
    lengths: &[f64],
    leg: &str,
    side: &str,
    limit: f64,
    outside: impl Fn(f64) -> f64,
) -> Option<StrokeExcursion> {
    let first = lengths.iter().position(|&l| outside(l) > 0.0)?;
    Some(StrokeExcursion {
        leg: leg.to_string(),
        side: side.to_string(),
        limit,
        first: Extreme {
            leg: leg.to_string(),
            value: lengths[first],
            t: t[first],
        },
        worst: largest(t, lengths, leg, outside),
    })
}

/// Extremes of every leg of `trajectory`; `None` when it has no legs.
pub fn extremes(
    trajectory: &Trajectory,
    limits: &LegLimits,
) -> Result<Option<Extremes>, ReportError> {
    let t = trajectory.time();
    let [short, long] = limits.stroke;
    let mut legs = Vec::new();
    let mut excursions = Vec::new();
    for leg in trajectory.legs() {
        let length = trajectory.require(&format!("{leg}.length"))?;
        let rate = trajectory.require(&format!("{leg}.rate"))?;
        let force = trajectory.require(&format!("{leg}.force"))?;
        let min_length = largest(t, length, &leg, |l| -l);
        let max_length = largest(t, length, &leg, |l| l);
        excursions.extend(excursion(t, length, &leg, "below", short, |l| short - l));
        excursions.extend(excursion(t, length, &leg, "above", long, |l| l - long));
        legs.push(LegExtremes {
            stroke_used: max_length.value - min_length.value,
            min_length,
            max_length,
            max_abs_rate: largest(t, rate, &leg, f64::abs),
            max_abs_force: largest(t, force, &leg, f64::abs),
            leg,
        });
    }
    let Some(first) = legs.first() else {
        return Ok(None);
    };
    let pick = |get: &dyn Fn(&LegExtremes) -> &Extreme, score: &dyn Fn(f64) -> f64| {
        let mut best = get(first);
        for l in &legs {
            if score(get(l).value) > score(best.value) {
                best = get(l);
            }
        }
        best.clone()
    };
    let widest = legs.iter().fold(
        first,
        |a, b| if b.stroke_used > a.stroke_used { b } else { a },
    );
    Ok(Some(Extremes {
        stroke: limits.stroke,
        elongation_limit: limits.elongation,
        sliding_velocity_limit: limits.sliding_velocity,
        min_length: pick(&|l| &l.min_length, &|v| -v),
        max_length: pick(&|l| &l.max_length, &|v| v),
        max_stroke_used: widest.stroke_used,
        max_stroke_used_leg: widest.leg.clone(),
        max_abs_rate: pick(&|l| &l.max_abs_rate, &f64::abs),
        max_abs_force: pick(&|l| &l.max_abs_force, &f64::abs),
        excursions,
        legs,
    }))
}

/// Mean and standard deviation of each wind component, N.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct WindStats {
    /// Mean of X, Y, Z, N (docs/plant.md: 15 000 each).
    pub mean: [f64; 3],
    /// Standard deviation (population) of X, Y, Z, N (docs/plant.md: 1 000 each).
    pub std: [f64; 3],
}

/// Wind statistics of `trajectory`, when it has the wind columns.
pub fn wind_stats(trajectory: &Trajectory) -> Option<WindStats> {
    let wind = trajectory.wind()?;
    let n = trajectory.len() as f64;
    let mean: [f64; 3] = std::array::from_fn(|i| wind[i].iter().sum::<f64>() / n);
    let std = std::array::from_fn(|i| rms(wind[i].iter().map(|v| v - mean[i])));
    Some(WindStats { mean, std })
}

/// How a run ended, as the report judges it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "status", rename_all = "lowercase")]
pub enum Verdict {
    /// The run finished and every leg stayed inside its stroke.
    Bounded,
    /// The run failed, or a leg left its stroke: the earliest such time (s) and why.
    Diverged {
        /// When, s.
        t: f64,
        /// Why (the run's error message, or the stroke excursion).
        reason: String,
    },
}

impl Verdict {
    /// The earliest of a run failure (time and message) and the stroke excursions.
    pub fn judge(failure: Option<(f64, String)>, extremes: Option<&Extremes>) -> Self {
        let excursions = extremes.into_iter().flat_map(|e| &e.excursions).map(|x| {
            let t = x.first.t;
            let reason = format!(
                "{} length {:.4} m {} the stroke limit {} m at t = {t} s",
                x.leg, x.first.value, x.side, x.limit
            );
            (t, reason)
        });
        failure
            .into_iter()
            .chain(excursions)
            .fold(None, |best: Option<(f64, String)>, next| match best {
                Some(b) if b.0 <= next.0 => Some(b),
                _ => Some(next),
            })
            .map_or(Verdict::Bounded, |(t, reason)| Verdict::Diverged {
                t,
                reason,
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn still(n: usize) -> Vec<BodyPose> {
        vec![
            BodyPose {
                position: Vector3::zeros(),
                orientation: Rotation3::identity(),
            };
            n
        ]
    }

    #[test]
    fn rms_of_a_sine_over_whole_periods_is_amplitude_over_root_two() {
        let a = 0.3;
        let n = 1000;
        // 5 whole periods sampled evenly (the endpoint left out): the mean of sin² is exactly 1/2
        let v = (0..n).map(|k| a * (10.0 * std::f64::consts::PI * k as f64 / n as f64).sin());
        assert_relative_eq!(rms(v), a / 2f64.sqrt(), max_relative = 1e-12);
        assert_eq!(rms(std::iter::empty()), 0.0);
    }

    #[test]
    fn rotation_deviation_is_that_of_a_t_a0_transposed() {
        // a body starting rotated 30° about z, then turning a further 2° about the world x axis
        let a0 = Rotation3::new(Vector3::z() * 30f64.to_radians());
        let turn = Rotation3::new(Vector3::x() * 2f64.to_radians());
        let mut poses = still(2);
        poses[0].orientation = a0;
        poses[1].orientation = turn * a0;
        let dev = deviations(&poses, &IdealPose::of(&poses[0]));
        assert_relative_eq!(dev[3][1], 2.0, epsilon = 1e-12);
        assert_relative_eq!(dev[4][1], 0.0, epsilon = 1e-12);
        assert_relative_eq!(dev[5][1], 0.0, epsilon = 1e-12);
        assert_eq!([dev[3][0], dev[4][0], dev[5][0]], [0.0; 3]);
        // the stored rotation vectors alone would differ in every component
        let raw = poses[1].orientation.scaled_axis() - poses[0].orientation.scaled_axis();
        assert!(raw.y.abs().to_degrees() > 0.1, "{raw}");
    }

    #[test]
    fn a_constant_rotation_of_two_degrees_about_x_has_an_rms_of_two_degrees() {
        let mut poses = still(50);
        for p in &mut poses {
            p.orientation = Rotation3::new(Vector3::x() * 2f64.to_radians());
        }
        let identity = IdealPose {
            position: [0.0; 3],
            rotation: [0.0; 3],
        };
        let dev = deviations(&poses, &identity);
        assert_relative_eq!(rms(dev[3].iter().copied()), 2.0, max_relative = 1e-12);
        assert!(rms(dev[4].iter().copied()) < 1e-12 && rms(dev[5].iter().copied()) < 1e-12);
        // from its own start it has not moved
        let dev = deviations(&poses, &IdealPose::of(&poses[0]));
        assert!(rms(dev[3].iter().copied()) < 1e-12);
    }

    #[test]
    fn reduction_is_base_over_platform_and_none_for_a_still_platform() {
        let table = RmsTable {
            base: [0.3, 0.2, 0.1, 1.5, 1.0, 0.0],
            platform: [0.01, 0.02, 0.0, 0.1, 0.5, 0.0],
        };
        let r = table.reduction();
        assert_relative_eq!(r[0].expect("finite"), 30.0, max_relative = 1e-12);
        assert_relative_eq!(r[1].expect("finite"), 10.0, max_relative = 1e-12);
        assert_eq!(r[2], None);
        assert_relative_eq!(r[3].expect("finite"), 15.0, max_relative = 1e-12);
        assert_relative_eq!(r[4].expect("finite"), 2.0, max_relative = 1e-12);
        assert_eq!(r[5], None);
    }

    #[test]
    fn stroke_excursion_is_found_with_its_first_time_and_the_verdict_takes_the_earliest() {
        let t: Vec<f64> = (0..6).map(|k| k as f64 * 0.5).collect();
        let column = |name: &str, v: [f64; 6]| (name.to_string(), v.to_vec());
        let trajectory = Trajectory::from_columns(
            "mem",
            vec![
                ("t".to_string(), t),
                column("leg1.length", [7.8, 7.8, 7.8, 7.8, 7.8, 7.8]),
                column("leg1.rate", [0.0, 0.5, -1.2, 0.3, 0.0, 0.0]),
                column("leg1.force", [-9e3, -9e3, -9e3, -9e3, -9e3, 2e4]),
                column("leg2.length", [7.8, 8.0, 8.7, 8.9, 8.65, 8.0]),
                column("leg2.rate", [0.0; 6]),
                column("leg2.force", [1.0; 6]),
                column("leg3.length", [7.8, 7.5, 7.0, 7.8, 7.8, 7.8]),
                column("leg3.rate", [0.0; 6]),
                column("leg3.force", [1.0; 6]),
            ],
        )
        .expect("valid");
        let limits = LegLimits {
            stroke: [7.1, 8.6],
            elongation: 1.5,
            sliding_velocity: 1.0,
        };
        let e = extremes(&trajectory, &limits)
            .expect("columns")
            .expect("legs");
        assert_eq!(e.legs.len(), 3);
        assert_eq!(e.excursions.len(), 2);
        let above = &e.excursions[0];
        assert_eq!((above.leg.as_str(), above.side.as_str()), ("leg2", "above"));
        assert_eq!((above.first.t, above.first.value), (1.0, 8.7));
        assert_eq!((above.worst.t, above.worst.value), (1.5, 8.9));
        let below = &e.excursions[1];
        assert_eq!((below.leg.as_str(), below.side.as_str()), ("leg3", "below"));
        assert_eq!(below.first.t, 1.0);
        assert_eq!(
            (e.max_length.leg.as_str(), e.max_length.value),
            ("leg2", 8.9)
        );
        assert_eq!((e.min_length.leg.as_str(), e.min_length.t), ("leg3", 1.0));
        assert_relative_eq!(e.max_stroke_used, 8.9 - 7.8, epsilon = 1e-12);
        assert_eq!(e.max_stroke_used_leg, "leg2");
        assert_eq!((e.max_abs_rate.value, e.max_abs_rate.t), (-1.2, 1.0));
        assert_eq!((e.max_abs_force.value, e.max_abs_force.t), (2e4, 2.5));

        match Verdict::judge(None, Some(&e)) {
            Verdict::Diverged { t, reason } => {
                assert_eq!(t, 1.0);
                assert!(reason.starts_with("leg2 length 8.7000 m above"), "{reason}");
            }
            Verdict::Bounded => panic!("excursions missed"),
        }
        let failure = (0.7, "at t = 0.7 s: step size too small".to_string());
        assert_eq!(
            Verdict::judge(Some(failure.clone()), Some(&e)),
            Verdict::Diverged {
                t: failure.0,
                reason: failure.1
            }
        );
        let mut inside = e.clone();
        inside.excursions.clear();
        assert_eq!(Verdict::judge(None, Some(&inside)), Verdict::Bounded);
    }
}
