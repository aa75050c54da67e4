//! Evidence on the numerics: what the integrators and the two models cost and how accurate they are.
//!
//! - [`precision`]: work–precision data (error at a set of output times against the median wall
//!   time) for every integrator, a ladder of tolerances (or RK4 steps) and both models, against a
//!   tight reference solution confirmed by a second method (`stewart precision`).
//! - [`stress`]: stiff and extreme scenes run with every integrator inside step and wall-time
//!   budgets, each ending completed or with a located error (`stewart stress`).
//! - [`scaling`]: stacked hexapods of 1, 2, 4, 8 stages: sizes, op counts and time per evaluation
//!   against the stage count with fitted growth exponents (`stewart scaling`).
//! - [`runs`]: whole runs timed with every integrator and constraint handling, set-up, simulation
//!   and output apart, with their error against a tight solution (`stewart bench --runs`).
//!
//! Shared here: the pose samples a run is compared by
//! ([`PoseRecorder`], [`pose_errors`]), the log–log plot ([`plot::log_log`]) and the fit of a
//! growth exponent ([`fit_exponent`]).

pub mod plot;
pub mod precision;
pub mod runs;
pub mod scaling;
pub mod stress;

use model_spec::{BodyRef, Scene};
use nalgebra::Vector3;

use runtime::model::Model;
use runtime::sim::{prepare_experiment, Experiment, ExperimentError, Observer, Sample};
use runtime::state::{body_parameters, body_position};

/// Why an evidence command failed.
#[derive(Debug, thiserror::Error)]
pub enum EvidenceError {
    /// The scene has no run of that name.
    #[error(transparent)]
    UnknownRun(#[from] model_spec::UnknownRun),
    /// The options make no sense (empty ladder, non-positive time, …).
    #[error("invalid options: {0}")]
    Options(String),
    /// The tight solution the errors are taken against could not be computed.
    #[error("tight solution ({method}, tolerance {tol:e}) failed: {message}")]
    TightSolution {
        /// Integrator name.
        method: &'static str,
        /// Its tolerance.
        tol: f64,
        /// The failure.
        message: String,
    },
    /// The model could not evaluate (e.g. the static forces of a held run).
    #[error(transparent)]
    Model(#[from] runtime::ModelError),
    /// The run could not be set up (its wind, its controller's feedforward).
    #[error(transparent)]
    Experiment(#[from] ExperimentError),
    /// A plot could not be drawn.
    #[error(transparent)]
    Plot(#[from] crate::plot_style::PlotError),
}

/// The bodies whose poses a run is judged by: the hexapod's base (when it is a body) and platform,
/// else every body.
pub fn tracked_bodies(scene: &Scene) -> Vec<usize> {
    match &scene.hexapod {
        Some(h) => {
            let mut bodies = Vec::new();
            if let BodyRef::Body(b) = h.base {
                bodies.push(b);
            }
            bodies.push(h.platform);
            bodies
        }
        None => (0..scene.bodies.len()).collect(),
    }
}

/// Keeps the coordinates of every output sample (an [`Observer`]).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PoseRecorder {
    /// Sample times, s.
    pub times: Vec<f64>,
    /// Coordinates at each sample.
    pub q: Vec<Vec<f64>>,
}

impl Observer for PoseRecorder {
    fn sample(&mut self, sample: &Sample<'_>) -> std::io::Result<()> {
        self.times.push(sample.t);
        self.q.push(sample.q.to_vec());
        Ok(())
    }
}

/// Position error (m) and rotation error (rad) of one run against a reference.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct PoseError {
    /// Largest `‖r − r_ref‖` over the compared samples and bodies, m.
    pub position: f64,
    /// Largest angle of `A_refᵀ A` over the compared samples and bodies, rad.
    pub rotation: f64,
    /// Samples compared (those at equal times, after the first).
    pub samples: usize,
}

/// The angle (rad) of the rotation between Euler parameters `p_ref` and `p`:
/// `2 atan2(‖E(p_ref) p‖, |p_refᵀ p|)`, accurate for small angles.
pub fn rotation_angle(p_ref: &nalgebra::Vector4<f64>, p: &nalgebra::Vector4<f64>) -> f64 {
    let v = model_spec::kinematics::e_matrix(p_ref) * p;
    2.0 * v.norm().atan2(p_ref.dot(p).abs())
}

/// The errors of `run` against `reference` at the samples both have at the same time (within
/// 1e-9 s), leaving out the initial one, for `bodies`.
pub fn pose_errors(run: &PoseRecorder, reference: &PoseRecorder, bodies: &[usize]) -> PoseError {
    let mut error = PoseError {
        position: 0.0,
        rotation: 0.0,
        samples: 0,
    };
    for (k, (&t, q)) in run.times.iter().zip(&run.q).enumerate().skip(1) {
        let Some(r) = reference
            .times
            .get(k)
            .filter(|&&tr| (tr - t).abs() <= 1e-9)
            .map(|_| &reference.q[k])
        else {
            continue;
        };
        error.samples += 1;
        for &b in bodies {
            let dr: Vector3<f64> = body_position(q, b) - body_position(r, b);
            error.position = error.position.max(dr.norm());
            error.rotation = error.rotation.max(rotation_angle(
                &body_parameters(r, b),
                &body_parameters(q, b),
            ));
        }
    }
    error
}

/// Least-squares slope of `ln y` against `ln x`: the exponent `a` of `y ≈ c xᵃ`. `None` with fewer
/// than two usable (positive, finite) points.
pub fn fit_exponent(points: &[(f64, f64)]) -> Option<f64> {
    let logs: Vec<(f64, f64)> = points
        .iter()
        .filter(|(x, y)| *x > 0.0 && *y > 0.0 && x.is_finite() && y.is_finite())
        .map(|(x, y)| (x.ln(), y.ln()))
        .collect();
    if logs.len() < 2 {
        return None;
    }
    let n = logs.len() as f64;
    let (mx, my) = logs
        .iter()
        .fold((0.0, 0.0), |(a, b), (x, y)| (a + x / n, b + y / n));
    let sxx: f64 = logs.iter().map(|(x, _)| (x - mx).powi(2)).sum();
    let sxy: f64 = logs.iter().map(|(x, y)| (x - mx) * (y - my)).sum();
    (sxx > 0.0).then(|| sxy / sxx)
}

/// Median of `values` (NaN when empty).
pub fn median(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => v[n / 2],
        n => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}

/// The run `name` of `scene` for `model`, its wind and controller included, ending at `t_end`
/// (s; `None`: the run's own end), with the base kicked ([`kick_base`]) when `kick`. A run is
/// prepared afresh for every simulation (its controller keeps state).
pub fn prepare_case<'m>(
    model: &'m dyn Model,
    scene: &Scene,
    name: &str,
    t_end: Option<f64>,
    kick: bool,
) -> Result<Experiment<'m>, EvidenceError> {
    let run = scene.run(name)?;
    if let Some(variant) = &run.scene {
        return Err(EvidenceError::Options(format!(
            "run {name} of {} is simulated on the scene {variant}: give that scene a run instead",
            scene.name
        )));
    }
    let mut run = run.clone();
    if let Some(t_end) = t_end {
        run.t_end = t_end;
    }
    let mut experiment = prepare_experiment(model, scene, &run)?;
    if kick {
        kick_base(scene, &experiment.start.q, &mut experiment.start.qd);
    }
    Ok(experiment)
}

/// The kick the evidence runs give a `held` run without initial velocities, so that something
/// moves: the body `base` at 0.2 m/s along x and 0.02 rad/s about y (`q̇` is projected onto the
/// constraints by the simulation). Returns whether the scene has a body `base` to kick.
pub fn kick_base(scene: &Scene, q: &[f64], qd: &mut [f64]) -> bool {
    let Some(base) = scene.body_index("base") else {
        return false;
    };
    let e = model_spec::kinematics::e_matrix(&body_parameters(q, base));
    qd[7 * base] += 0.2;
    let pd = 0.5 * e.transpose() * Vector3::new(0.0, 0.02, 0.0);
    for (k, v) in pd.iter().enumerate() {
        qd[7 * base + 3 + k] += v;
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector4;

    #[test]
    fn exponent_of_a_power_law_is_recovered() {
        let points: Vec<(f64, f64)> = [1.0, 2.0, 4.0, 8.0]
            .iter()
            .map(|&x: &f64| (x, 3.0 * x.powf(1.7)))
            .collect();
        let a = fit_exponent(&points).expect("fit");
        assert!((a - 1.7).abs() < 1e-12, "{a}");
        assert_eq!(fit_exponent(&[(1.0, 1.0)]), None);
    }

    #[test]
    fn rotation_angle_of_a_small_turn() {
        let angle = 1e-9_f64;
        let p = Vector4::new((angle / 2.0).cos(), 0.0, (angle / 2.0).sin(), 0.0);
        let one = Vector4::new(1.0, 0.0, 0.0, 0.0);
        let got = rotation_angle(&one, &p);
        assert!((got - angle).abs() < 1e-20, "{got}");
        // −p is the same rotation
        assert!(rotation_angle(&p, &(-p)) < 1e-15);
    }

    #[test]
    fn median_of_odd_and_even_counts() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), 2.5);
        assert!(median(&[]).is_nan());
    }
}
