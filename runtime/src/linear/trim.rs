//! Operating points that are equilibria.
//!
//! Every trim looks for a state at rest (`q̇ = 0`) where every body's acceleration vanishes: per
//! body the centre-of-mass acceleration `r̈` (m/s²) and the body-frame angular acceleration
//! `ω̇′ = 2 G p̈` (rad/s²), as the static solve weighs them ([`crate::statics`]). The loads are
//! the scene's own, the run's constant loads and, for a run with wind, the wind's mean force at
//! its body's centre of mass ([`steady_loads`]).
//!
//! - **Pose trim** ([`pose_trim`]), for a scene with a hexapod. Unknowns: the independent
//!   coordinates `z` of [`super::coordinates`] (base pose, platform pose, leg spins) and the
//!   actuator forces `u`. Equations: zero acceleration of every body (6 per body) and the platform
//!   at its ideal pose (the run's: the initial pose moved by its step; 3 position rows, 3 rows
//!   `2 G(p*) p` that vanish when the orientation is the ideal one). The base finds where the
//!   cables hold it with the platform's weight and the loads, the legs are assembled between the
//!   two, `u` holds the platform. Idle freedoms (the leg spins, on which nothing acts) stay where
//!   they are.
//! - **Closed-loop trim** ([`closed_loop_trim`]): the equilibrium of the run's controller. Unknowns:
//!   `z`. Equations: zero acceleration of every body, with `u` what the controller's law gives
//!   once every sample has seen the base at rest (`u = Kp (l̄ − l) + u_ff`: the ideal leg lengths of
//!   the base's pose with the platform at its ideal pose, the feedforward of the run). With the
//!   `model` feedforward it is the pose trim; with the paper's constant `u0` and the mean wind, the
//!   platform settles a little off its ideal pose. This is the point the sampled loop is linear
//!   periodic about, for every reference, servo and period.
//! - **Free trim** ([`free_trim`]): unknowns `z`, the actuator forces given.
//! - **Pretension trim** ([`pretension_trim`]): keep the pose, change the springs' rest lengths.
//!   Unknowns: the rest lengths `l0_j` (one per spring) and the actuator forces `u`. Equations:
//!   zero acceleration of every body (for fast-cabin 12 independent ones: the base's and the
//!   platform's balance; the legs follow), and the pattern that makes them determined: the tension
//!   changes `Δt_j = k_j (l_j − l0_j) − t⁰_j` minimize `Σ_j (Δt_j / t⁰_j)²` about the scene's own
//!   tensions `t⁰_j` at that pose (each cable changes by the least relative amount; slack cables
//!   and springs without stiffness keep their rest lengths). At rest the accelerations are affine
//!   in `u` and in the rest lengths, so one weighted least-squares solve gives them; a second one
//!   polishes the round-off.
//!
//! The nonlinear trims are Gauss–Newton iterations with central-difference Jacobians, on the chart
//! of the independent coordinates re-centred at every iterate, minimum-norm steps over the unknowns
//! whose columns do not vanish, until the residual stops falling below 1e-12 (at most 30).

use model_spec::kinematics::g_matrix;
use model_spec::settings::Run;
use model_spec::{BodyRef, Load, Scene};
use nalgebra::{DMatrix, DVector, Vector3};

use super::coordinates::Coordinates;
use super::LinearError;
use crate::forces::{add_point_force, apply_load};
use crate::model::Model;
use crate::reference::ReferenceModel;
use crate::sim::{prepare_experiment, prepare_run, Events, Inputs};
use crate::state::{body_parameters, body_position, world_point, Pose};
use crate::statics::{at_rest, static_actuator_forces, weighted};

/// Iterations of a nonlinear trim before [`LinearError::NoConvergence`].
const MAX_ITERATIONS: usize = 30;
/// Central-difference step of a trim's Jacobian in the independent coordinates, m or rad.
const STEP_Z: f64 = 1e-6;
/// Central-difference step in the actuator forces, N (the accelerations are affine in them).
const STEP_U: f64 = 1.0;

/// An equilibrium: a state at rest with its actuator forces and the constant loads it is under.
#[derive(Clone, Debug, PartialEq)]
pub struct OperatingPoint {
    /// Coordinates (7 per body), at rest.
    pub q: Vec<f64>,
    /// Actuator forces, N, in actuator order.
    pub u: Vec<f64>,
    /// Constant loads besides the scene's own: the run's and the wind's mean.
    pub loads: Vec<Load>,
    /// Largest acceleration left (m/s², rad/s²).
    pub residual: f64,
    /// Gauss–Newton iterations made.
    pub iterations: usize,
}

impl OperatingPoint {
    /// The generalized forces of [`OperatingPoint::loads`] at `q` (n entries).
    pub fn load_forces(&self, q: &[f64]) -> Vec<f64> {
        load_forces(&self.loads, q)
    }
}

/// The generalized forces of `loads` at `q`.
fn load_forces(loads: &[Load], q: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; q.len()];
    for load in loads {
        apply_load(q, load, &mut out);
    }
    out
}

/// The constant loads of `run` besides the scene's: its own loads and, with wind, the wind's mean
/// force (times its scale) at the centre of mass of the wind's body, named `wind.mean` (for a
/// recorded wind the record's mean force, and its mean torque `wind.mean_torque` if it has one).
pub fn steady_loads(run: &Run) -> Vec<Load> {
    let mut loads = run.loads.clone();
    if let Some(wind) = &run.wind {
        let (force, torque) = match &run.wind_record {
            Some(record) => record.mean(),
            None => (wind.mean.into(), [0.0; 3]),
        };
        loads.push(Load::Force {
            name: "wind.mean".to_string(),
            body: wind.body,
            point: Vector3::zeros(),
            force: Vector3::from(force) * run.wind_scale,
        });
        if run
            .wind_record
            .as_ref()
            .is_some_and(|r| r.torques.is_some())
        {
            loads.push(Load::Torque {
                name: "wind.mean_torque".to_string(),
                body: wind.body,
                torque: Vector3::from(torque) * run.wind_scale,
            });
        }
    }
    loads
}

/// `run` with its wind replaced by the wind's mean force as a constant load: the run whose
/// equilibrium the trims find and about which the closed loop is linearized.
pub fn steady_run(run: &Run) -> Run {
    let mut steady = run.clone();
    steady.loads = steady_loads(run);
    steady.wind = None;
    steady.wind_scale = 1.0;
    steady
}

/// The largest weighted acceleration at rest at `q` with forces `u` and `loads`.
pub fn rest_residual<M: Model + ?Sized>(
    model: &M,
    q: &[f64],
    u: &[f64],
    loads: &[Load],
) -> Result<f64, LinearError> {
    let (qdd, _) = at_rest(model, q, 0.0, u, &load_forces(loads, q))?;
    Ok(weighted(q, &qdd).amax())
}

/// Actuator forces as a function of the coordinates (a controller's law at rest).
type ForceLaw<'a> = &'a mut dyn FnMut(&[f64]) -> Result<Vec<f64>, LinearError>;

/// How the actuator forces of a trim are found.
enum Actuation<'a> {
    /// Unknowns of the trim.
    Unknown,
    /// A function of the state.
    Law(ForceLaw<'a>),
}

/// The nonlinear trim problem: its loads, actuation and held body.
struct Problem<'a> {
    loads: &'a [Load],
    actuation: Actuation<'a>,
    /// A body held at a pose (the platform at its ideal pose).
    held: Option<(usize, Pose)>,
}

impl Problem<'_> {
    /// The residual at `q` with the unknown forces `u` (used when unknown): weighted accelerations,
    /// then the held body's pose rows.
    fn residual<M: Model + ?Sized>(
        &mut self,
        model: &M,
        q: &[f64],
        u: &[f64],
    ) -> Result<(DVector<f64>, Vec<f64>), LinearError> {
        let u = match &mut self.actuation {
            Actuation::Unknown => u.to_vec(),
            Actuation::Law(law) => law(q)?,
        };
        let (qdd, _) = at_rest(model, q, 0.0, &u, &load_forces(self.loads, q))?;
        let mut r = weighted(q, &qdd);
        if let Some((k, pose)) = &self.held {
            let dr = body_position(q, *k) - pose.position;
            let dp = 2.0 * g_matrix(&pose.orientation) * body_parameters(q, *k);
            let rows = r.len();
            r = r.insert_rows(rows, 6, 0.0);
            r.fixed_rows_mut::<3>(rows).copy_from(&dr);
            r.fixed_rows_mut::<3>(rows + 3).copy_from(&dp);
        }
        Ok((r, u))
    }

    /// Gauss–Newton from `q`, `u` (see the module documentation).
    fn solve<M: Model + ?Sized>(
        &mut self,
        model: &M,
        mut q: Vec<f64>,
        mut u: Vec<f64>,
    ) -> Result<OperatingPoint, LinearError> {
        let unknown_u = matches!(self.actuation, Actuation::Unknown);
        let acceleration_rows = 6 * model.layout().bodies();
        let mut last = f64::INFINITY;
        for iteration in 0..MAX_ITERATIONS {
            let (r, forces) = self.residual(model, &q, &u)?;
            let residual = r.amax();
            let accelerations = r.rows(0, acceleration_rows).amax();
            if residual <= 1e-12 || (iteration > 0 && residual >= 0.5 * last && residual < 1e-8) {
                return Ok(OperatingPoint {
                    q,
                    u: forces,
                    loads: self.loads.to_vec(),
                    residual: accelerations,
                    iterations: iteration,
                });
            }
            last = residual;
            let chart = Coordinates::choose(model, &q, 0.0)?;
            let columns = chart.dof() + if unknown_u { u.len() } else { 0 };
            let mut jac = DMatrix::zeros(r.len(), columns);
            let mut qz = vec![0.0; q.len()];
            for j in 0..chart.dof() {
                let mut diff = DVector::zeros(r.len());
                for sign in [1.0, -1.0] {
                    let mut z = vec![0.0; chart.dof()];
                    z[j] = sign * STEP_Z;
                    chart.position(model, &z, &mut qz)?;
                    diff += sign * self.residual(model, &qz, &u)?.0;
                }
                jac.set_column(j, &(diff / (2.0 * STEP_Z)));
            }
            if unknown_u {
                for j in 0..u.len() {
                    let mut diff = DVector::zeros(r.len());
                    for sign in [1.0, -1.0] {
                        let mut shifted = u.clone();
                        shifted[j] += sign * STEP_U;
                        diff += sign * self.residual(model, &q, &shifted)?.0;
                    }
                    jac.set_column(chart.dof() + j, &(diff / (2.0 * STEP_U)));
                }
            }
            let step = minimum_norm_step(&jac, &r)?;
            let dz: Vec<f64> = step.rows(0, chart.dof()).iter().map(|v| -v).collect();
            chart.position(model, &dz, &mut qz)?;
            q.copy_from_slice(&qz);
            if unknown_u {
                let du = step.rows(chart.dof(), u.len());
                for (uj, s) in u.iter_mut().zip(du.iter()) {
                    *uj -= s;
                }
            }
        }
        Err(LinearError::NoConvergence {
            what: "the trim",
            iterations: MAX_ITERATIONS,
            residual: last,
        })
    }
}

/// The least-squares step `s` of `J s = r` with minimum norm over the columns that do not vanish
/// (a column below 1e-9 of the largest is an idle freedom: it does not move), each column scaled to
/// unit norm first (the unknowns have different units).
fn minimum_norm_step(jac: &DMatrix<f64>, r: &DVector<f64>) -> Result<DVector<f64>, LinearError> {
    let norms: Vec<f64> = jac.column_iter().map(|c| c.norm()).collect();
    let largest = norms.iter().cloned().fold(0.0, f64::max);
    let active: Vec<usize> = (0..norms.len())
        .filter(|&j| norms[j] > 1e-9 * largest)
        .collect();
    let scaled = DMatrix::from_fn(jac.nrows(), active.len(), |i, k| {
        jac[(i, active[k])] / norms[active[k]]
    });
    let svd = scaled.svd(true, true);
    let tolerance = svd.singular_values.max() * 1e-12;
    let solution = svd
        .solve(r, tolerance)
        .map_err(|e| LinearError::Singular(format!("trim least squares: {e}")))?;
    let mut step = DVector::zeros(jac.ncols());
    for (k, &j) in active.iter().enumerate() {
        step[j] = solution[k] / norms[j];
    }
    Ok(step)
}

/// The platform's ideal pose in `run` on `scene` (its initial pose moved by the run's step).
fn ideal_platform(scene: &Scene, run: &Run) -> Result<(usize, Pose), LinearError> {
    let hexapod = scene.hexapod.as_ref().ok_or_else(|| {
        LinearError::NotApplicable(format!("scene {} has no hexapod", scene.name))
    })?;
    let platform = hexapod.platform;
    let mut pose = Pose::initial(scene, BodyRef::Body(platform))
        .ok_or_else(|| LinearError::NotApplicable("the hexapod's platform is not a body".into()))?;
    pose.position += run.step;
    Ok((platform, pose))
}

/// The pose trim of `run` on `scene` (module documentation), from the scene's initial pose with
/// its static actuator forces.
pub fn pose_trim<M: Model + ?Sized>(
    model: &M,
    scene: &Scene,
    run: &Run,
) -> Result<OperatingPoint, LinearError> {
    let held = ideal_platform(scene, run)?;
    let mut q = scene.initial_coordinates();
    held.1.write_into(&mut q, held.0);
    let u = static_actuator_forces(model, &q, 0.0)?.forces;
    let loads = steady_loads(run);
    Problem {
        loads: &loads,
        actuation: Actuation::Unknown,
        held: Some(held),
    }
    .solve(model, q, u)
}

/// The equilibrium of `scene` under `run`'s constant loads with the actuator forces `u` (N) held,
/// from the scene's initial pose.
pub fn free_trim<M: Model + ?Sized>(
    model: &M,
    scene: &Scene,
    run: &Run,
    u: &[f64],
) -> Result<OperatingPoint, LinearError> {
    let loads = steady_loads(run);
    let mut law = |_: &[f64]| Ok(u.to_vec());
    Problem {
        loads: &loads,
        actuation: Actuation::Law(&mut law),
        held: None,
    }
    .solve(model, scene.initial_coordinates(), u.to_vec())
}

/// The closed-loop trim of `run` (a run with a controller) on `scene` (module documentation),
/// from its pose trim. The law is the run's own controller (`crate::control::controller`), fed a
/// base at rest at the state's pose: at its first sample the missing history counts as at rest,
/// so its prediction is that pose.
pub fn closed_loop_trim(
    model: &dyn Model,
    scene: &Scene,
    run: &Run,
) -> Result<OperatingPoint, LinearError> {
    let controller = run
        .controller
        .as_ref()
        .ok_or_else(|| LinearError::NotApplicable(format!("run {} has no controller", run.name)))?;
    let lag = controller.lag;
    let start = pose_trim(model, scene, run)?;
    let steady = steady_run(run);
    let experiment = prepare_experiment(model, scene, &steady)
        .map_err(|e| LinearError::NotApplicable(e.to_string()))?;
    let n = start.q.len();
    let mut law = |q: &[f64]| -> Result<Vec<f64>, LinearError> {
        let mut inputs = experiment.inputs.clone();
        let (mut q, mut qd) = (q.to_vec(), vec![0.0; n]);
        let controller_failed =
            |e: crate::sim::InputError| LinearError::NotApplicable(e.to_string());
        inputs
            .apply_time_event(0.0, &mut q, &mut qd)
            .map_err(controller_failed)?;
        if lag > 0.0 {
            inputs
                .apply_time_event(lag, &mut q, &mut qd)
                .map_err(controller_failed)?;
        }
        let mut u = vec![0.0; model.layout().actuators()];
        inputs
            .actuator_forces(lag, &q, &qd, &mut u)
            .map_err(controller_failed)?;
        Ok(u)
    };
    Problem {
        loads: &steady.loads,
        actuation: Actuation::Law(&mut law),
        held: None,
    }
    .solve(model, start.q, start.u)
}

/// The result of [`pretension_trim`].
#[derive(Clone, Debug, PartialEq)]
pub struct PretensionTrim {
    /// Rest lengths, m, one per spring in spec order.
    pub rest_lengths: Vec<f64>,
    /// Tensions at the pose before the trim (the scene's rest lengths), N.
    pub tensions_before: Vec<f64>,
    /// Tensions after, N.
    pub tensions: Vec<f64>,
    /// The actuator forces that hold the pose with them, N.
    pub u: Vec<f64>,
    /// Largest acceleration left at rest with the new rest lengths and `u` (m/s², rad/s²), on the
    /// reference model of the trimmed scene.
    pub residual: f64,
    /// The trimmed scene (`scene` with the new rest lengths).
    pub scene: Scene,
}

/// The pretension trim of `scene` at its initial pose, under `run`'s constant loads (module
/// documentation). The response to the rest lengths is evaluated on `model` as forces along the
/// springs, so the generated kernels of the original scene serve; the residual is that of the
/// reference model of the trimmed scene.
pub fn pretension_trim<M: Model + ?Sized>(
    model: &M,
    scene: &Scene,
    run: &Run,
) -> Result<PretensionTrim, LinearError> {
    let q = scene.initial_coordinates();
    let loads = steady_loads(run);
    let na = model.layout().actuators();
    let lengths: Vec<f64> = scene
        .springs
        .iter()
        .map(|s| {
            (world_point(&q, s.body_j, &s.point_j) - world_point(&q, s.body_i, &s.point_i)).norm()
        })
        .collect();
    let tension = |rest: &[f64]| -> Vec<f64> {
        scene
            .springs
            .iter()
            .zip(lengths.iter().zip(rest))
            .map(|(s, (l, l0))| {
                let t = s.stiffness * (l - l0);
                if s.tension_only {
                    t.max(0.0)
                } else {
                    t
                }
            })
            .collect()
    };
    let original: Vec<f64> = scene.springs.iter().map(|s| s.rest_length).collect();
    let before = tension(&original);
    // Δt_j = w_j s_j: the scale of each spring's change (0: it keeps its rest length)
    let weights: Vec<f64> = scene
        .springs
        .iter()
        .zip(&before)
        .map(|(s, t)| if s.stiffness > 0.0 { t.abs() } else { 0.0 })
        .collect();
    let mut rest = original.clone();
    let mut u = vec![0.0; na];
    for _ in 0..2 {
        let mut extra = load_forces(&loads, &q);
        for ((s, t), t0) in scene.springs.iter().zip(tension(&rest)).zip(&before) {
            add_tension(&q, s, t - t0, &mut extra);
        }
        let free = weighted(&q, &at_rest(model, &q, 0.0, &u, &extra)?.0);
        let mut response = DMatrix::zeros(free.len(), na + scene.springs.len());
        for k in 0..na {
            let mut unit = u.clone();
            unit[k] += 1.0;
            let column = weighted(&q, &at_rest(model, &q, 0.0, &unit, &extra)?.0) - &free;
            response.set_column(k, &column);
        }
        for (j, s) in scene.springs.iter().enumerate() {
            let mut unit = extra.clone();
            add_tension(&q, s, weights[j], &mut unit);
            let column = weighted(&q, &at_rest(model, &q, 0.0, &u, &unit)?.0) - &free;
            response.set_column(na + j, &column);
        }
        let (du, ds) = weighted_least_change(&response, &free, na)?;
        for (uk, d) in u.iter_mut().zip(du) {
            *uk += d;
        }
        for (j, s) in scene.springs.iter().enumerate() {
            if weights[j] > 0.0 {
                rest[j] -= weights[j] * ds[j] / s.stiffness;
            }
        }
    }
    let mut trimmed = scene.clone();
    for (spring, l0) in trimmed.springs.iter_mut().zip(&rest) {
        spring.rest_length = *l0;
    }
    let reference = ReferenceModel::new(&trimmed);
    let residual = rest_residual(&reference, &q, &u, &loads)?;
    Ok(PretensionTrim {
        tensions: tension(&rest),
        rest_lengths: rest,
        tensions_before: before,
        u,
        residual,
        scene: trimmed,
    })
}

/// Adds the generalized force of a tension change `dt` (N, positive pulls the two points together)
/// of spring `s` at `q` to `out`.
fn add_tension(q: &[f64], s: &model_spec::Spring, dt: f64, out: &mut [f64]) {
    let d = world_point(q, s.body_j, &s.point_j) - world_point(q, s.body_i, &s.point_i);
    let direction = d / d.norm();
    add_point_force(q, s.body_i, &s.point_i, &(direction * dt), out);
    add_point_force(q, s.body_j, &s.point_j, &(-direction * dt), out);
}

/// Solves `R [u; s] = −r` with `u` (the first `free` unknowns) unpenalized and `s` of least norm:
/// `s = −(P R_s)⁺ P r` with `P` the projector off the range of `R_u`, then `u` by least squares.
fn weighted_least_change(
    response: &DMatrix<f64>,
    r: &DVector<f64>,
    free: usize,
) -> Result<(Vec<f64>, Vec<f64>), LinearError> {
    let failed = |e: &str| LinearError::Singular(format!("pretension trim: {e}"));
    let ru = response.columns(0, free).into_owned();
    let rs = response.columns(free, response.ncols() - free).into_owned();
    let pinv = |m: &DMatrix<f64>| -> Result<DMatrix<f64>, LinearError> {
        if m.ncols() == 0 {
            return Ok(DMatrix::zeros(0, m.nrows()));
        }
        let svd = m.clone().svd(true, true);
        let tolerance = svd.singular_values.max() * 1e-12;
        svd.pseudo_inverse(tolerance).map_err(&failed)
    };
    let ru_pinv = pinv(&ru)?;
    let projector = DMatrix::identity(r.len(), r.len()) - &ru * &ru_pinv;
    let s = -pinv(&(&projector * &rs))? * (&projector * r);
    let u = -&ru_pinv * (r + &rs * &s);
    Ok((u.as_slice().to_vec(), s.as_slice().to_vec()))
}

/// The run a scene is trimmed for when none is named: its first default run, else a run of 1 s
/// with held actuators and no loads.
pub fn default_run(scene: &Scene) -> Run {
    scene
        .default_runs()
        .first()
        .map(|r| (*r).clone())
        .unwrap_or_else(|| Run {
            name: "rest".to_string(),
            t_end: 1.0,
            actuators: model_spec::settings::ActuatorMode::Held,
            initial_velocity: Vec::new(),
            loads: Vec::new(),
            wind: None,
            wind_scale: 1.0,
            wind_record: None,
            controller: None,
            step: Vector3::zeros(),
            scene: None,
            default: false,
            bench: false,
        })
}

/// The actuator forces of `run`'s set-up (held: the static forces at the initial pose; free: zero).
pub fn run_forces<M: Model + ?Sized>(
    model: &M,
    scene: &Scene,
    run: &Run,
) -> Result<Vec<f64>, LinearError> {
    Ok(prepare_run(model, scene, run)?.inputs.u)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_scenes::fast_cabin;

    fn scene(name: &str) -> Scene {
        Scene::load(&model_spec::find_scene(name).unwrap()).unwrap()
    }

    #[test]
    fn the_pose_trim_is_an_equilibrium_with_the_platform_at_its_ideal_pose() {
        let scene = fast_cabin();
        let model = ReferenceModel::new(&scene);
        let run = scene.run("wind").unwrap().clone();
        let point = pose_trim(&model, &scene, &run).unwrap();
        assert!(point.residual < 1e-9, "residual {:e}", point.residual);
        let again = rest_residual(&model, &point.q, &point.u, &point.loads).unwrap();
        assert!(again < 1e-9, "{again:e}");
        let (platform, ideal) = ideal_platform(&scene, &run).unwrap();
        let offset = body_position(&point.q, platform) - ideal.position;
        assert!(
            offset.amax() < 1e-10,
            "platform off its ideal pose by {offset}"
        );
        // the mean wind pushes the base: the trimmed base is not at the scene's pose
        let base = body_position(&point.q, 0);
        assert!(base.x.abs() > 1e-3, "base at {base}");
        let mut phi = vec![0.0; model.layout().constraints()];
        model.constraints(&point.q, 0.0, &mut phi);
        assert!(phi.iter().all(|v| v.abs() < 1e-12));
    }

    #[test]
    fn the_closed_loop_trim_is_an_equilibrium_of_the_controllers_law() {
        let scene = fast_cabin();
        let model = ReferenceModel::new(&scene);
        let run = scene.run("wind").unwrap().clone();
        let posed = pose_trim(&model, &scene, &run).unwrap();
        let point = closed_loop_trim(&model, &scene, &run).unwrap();
        assert!(point.residual < 1e-9, "residual {:e}", point.residual);
        // with the constant feedforward the mean wind moves the platform off its ideal pose
        let moved = (body_position(&point.q, 1) - body_position(&posed.q, 1)).norm();
        assert!(moved > 1e-6 && moved < 0.1, "platform moved by {moved} m");
    }

    #[test]
    fn a_pretension_trimmed_wide_cabin_starts_at_rest_to_round_off() {
        let wide = scene("fast-cabin-wide");
        let run = wide.run("held").unwrap().clone();
        let untrimmed = ReferenceModel::new(&wide);
        let q = wide.initial_coordinates();
        let u = run_forces(&untrimmed, &wide, &run).unwrap();
        let before = rest_residual(&untrimmed, &q, &u, &[]).unwrap();
        assert!(
            before > 1e-8,
            "the untrimmed scene is at rest already: {before:e}"
        );
        let trim = pretension_trim(&untrimmed, &wide, &run).unwrap();
        assert!(trim.residual < 1e-11, "residual {:e}", trim.residual);
        // the run of the trimmed scene, with its own held forces, starts at rest
        let model = ReferenceModel::new(&trim.scene);
        let u = run_forces(&model, &trim.scene, &run).unwrap();
        let after = rest_residual(&model, &q, &u, &[]).unwrap();
        assert!(
            after < 1e-11,
            "initial acceleration {after:e} (before the trim {before:e})"
        );
        // the pattern: every cable keeps its sign and changes by a small relative amount
        for (t0, t) in trim.tensions_before.iter().zip(&trim.tensions) {
            assert!(*t > 0.0 && ((t - t0) / t0).abs() < 0.2, "{t0} → {t}");
        }
    }
}
