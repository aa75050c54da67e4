//! The Jacobian of a mechanism's ODE from the generated derivatives (`MechanismOde`'s
//! `OdeSystem::jacobian`, Radau IIA's Newton matrix) against central differences of the ODE's
//! right side, under projection (state `(q, q̇)`) and under partitioning (state `(v, v̇)`, through
//! the solve for the dependent coordinates), with actuator forces that depend on the state (a
//! servo on the leg lengths, so the inputs' part is in it too); and Radau IIA runs with it to the
//! same result as with forward differences, for fewer evaluations.

use model_spec::{find_scene, Scene};
use nalgebra::DMatrix;
use runtime::constraints::ConstraintHandling;
use runtime::integrate::{Method, OdeSystem, StepSettings};
use runtime::sim::{Events, InputError, Inputs, MechanismOde, NewtonMatrix};
use runtime::state::leg_length_and_rate;
use runtime::{static_actuator_forces, GeneratedModel};

/// Leg forces `u₀ − k (l − l₀) − c l̇`: actuator forces that depend on `q` and `q̇`.
struct Servo {
    scene: Scene,
    u0: Vec<f64>,
    l0: Vec<f64>,
}

impl Servo {
    const STIFFNESS: f64 = 2.0e6;
    const DAMPING: f64 = 3.0e5;

    fn new(scene: &Scene, q0: &[f64], u0: Vec<f64>) -> Self {
        let hexapod = scene.hexapod.as_ref().expect("a hexapod scene");
        let l0 = (0..hexapod.legs.len())
            .map(|i| leg_length_and_rate(hexapod, i, q0, &vec![0.0; q0.len()]).0)
            .collect();
        Servo {
            scene: scene.clone(),
            u0,
            l0,
        }
    }
}

impl Inputs for Servo {
    fn actuator_forces(
        &mut self,
        _t: f64,
        q: &[f64],
        qd: &[f64],
        u: &mut [f64],
    ) -> Result<(), InputError> {
        let hexapod = self.scene.hexapod.as_ref().expect("a hexapod scene");
        for (i, ui) in u.iter_mut().enumerate() {
            let (l, rate) = leg_length_and_rate(hexapod, i, q, qd);
            *ui = self.u0[i] - Self::STIFFNESS * (l - self.l0[i]) - Self::DAMPING * rate;
        }
        Ok(())
    }
}

impl Events for Servo {}

fn fast_cabin() -> (Scene, GeneratedModel, Vec<f64>, Vec<f64>) {
    let scene = Scene::load(&find_scene("fast-cabin").expect("shipped")).expect("valid");
    let model = GeneratedModel::find("fast-cabin").expect("compiled in");
    let q0 = scene.initial_coordinates();
    let u0 = static_actuator_forces(&model, &q0, 0.0)
        .expect("static forces")
        .forces;
    (scene, model, q0, u0)
}

/// A state of the ODE near the initial pose: `q₀`, with a velocity along the mechanism's motion.
fn state(
    ode: &mut MechanismOde<'_, GeneratedModel, Servo>,
    q0: &[f64],
    model: &GeneratedModel,
) -> Vec<f64> {
    let n = q0.len();
    let mut q = q0.to_vec();
    let mut qd: Vec<f64> = (0..n).map(|k| 0.05 * ((k as f64) * 0.7).sin()).collect();
    runtime::constraints::Projector::new(model)
        .project(model, 0.0, &mut q, &mut qd)
        .expect("projects");
    let mut y = vec![0.0; ode.state_len()];
    ode.state_of(&q, &qd, &mut y);
    y
}

/// `∂f/∂y` by central differences of `ode`'s right side (steps 1e-5 of `max(|y|, 1)`: the whole
/// solve's round-off needs them that large; under partitioning the dependent coordinates are
/// solved to the reconstruction's tolerance, which limits the differences to about 1e-5).
fn central_jacobian(ode: &mut dyn OdeSystem, y: &[f64]) -> DMatrix<f64> {
    let dim = y.len();
    let mut jac = DMatrix::zeros(dim, dim);
    let (mut plus, mut minus) = (vec![0.0; dim], vec![0.0; dim]);
    let mut shifted = y.to_vec();
    for j in 0..dim {
        let h = 1e-5 * y[j].abs().max(1.0);
        shifted[j] = y[j] + h;
        ode.rhs(0.0, &shifted, &mut plus).expect("rhs");
        shifted[j] = y[j] - h;
        ode.rhs(0.0, &shifted, &mut minus).expect("rhs");
        shifted[j] = y[j];
        for i in 0..dim {
            jac[(i, j)] = (plus[i] - minus[i]) / (2.0 * h);
        }
    }
    jac
}

#[test]
fn the_generated_newton_matrix_is_the_jacobian_of_the_ode() {
    let (scene, model, q0, u0) = fast_cabin();
    for handling in [
        ConstraintHandling::Projection,
        ConstraintHandling::Partitioning,
    ] {
        let mut inputs = Servo::new(&scene, &q0, u0.clone());
        let mut ode = MechanismOde::new(&model, &mut inputs, handling, &q0, 0.0).expect("ode");
        let y = state(&mut ode, &q0, &model);
        let dim = y.len();
        let mut f0 = vec![0.0; dim];
        ode.rhs(0.0, &y, &mut f0).expect("rhs");
        let mut jac = vec![0.0; dim * dim];
        let mut work = vec![0.0; 2 * dim];
        let evaluations = ode
            .jacobian(0.0, &y, &f0, &mut jac, &mut work)
            .expect("jacobian");
        assert_eq!(evaluations, 1, "{}: one evaluation", handling.name());
        let generated = DMatrix::from_row_slice(dim, dim, &jac);
        let fd = central_jacobian(&mut ode, &y);
        let error = (&generated - &fd).amax() / fd.amax();
        eprintln!("{}: relative difference {error:e}", handling.name());
        assert!(
            error <= 1e-4,
            "{}: generated Newton matrix differs from central differences by {error:e}",
            handling.name()
        );
    }
}

#[test]
fn radau_with_the_generated_newton_matrix_reaches_the_same_state_for_fewer_evaluations() {
    let (scene, model, q0, u0) = fast_cabin();
    let settings = StepSettings {
        rtol: 1e-8,
        atol: 1e-8,
        ..StepSettings::default()
    };
    for handling in [
        ConstraintHandling::Projection,
        ConstraintHandling::Partitioning,
    ] {
        let run = |source: NewtonMatrix| {
            let mut inputs = Servo::new(&scene, &q0, u0.clone());
            let mut ode = MechanismOde::new(&model, &mut inputs, handling, &q0, 0.0)
                .expect("ode")
                .with_newton_matrix(source);
            let y0 = state(&mut ode, &q0, &model);
            let mut integrator = Method::Radau5.build(y0.len(), settings);
            integrator.start(&mut ode, 0.0, &y0).expect("start");
            while integrator.t() < 0.5 {
                integrator.step(&mut ode, 0.5).expect("step");
            }
            let n = q0.len();
            let (mut q, mut qd) = (vec![0.0; n], vec![0.0; n]);
            ode.full_state(integrator.t(), integrator.y(), &mut q, &mut qd)
                .expect("state");
            (q, *integrator.stats())
        };
        let (q_generated, generated) = run(NewtonMatrix::Generated);
        let (q_differences, differences) = run(NewtonMatrix::Differences);
        let moved = q_generated
            .iter()
            .zip(&q_differences)
            .fold(0.0_f64, |a, (x, y)| a.max((x - y).abs()));
        eprintln!(
            "{}: generated {generated:?}\n differences {differences:?}\n largest difference {moved:e}",
            handling.name()
        );
        assert!(
            moved <= 1e-6,
            "{}: the runs differ by {moved:e}",
            handling.name()
        );
        assert!(
            generated.rhs_evaluations < differences.rhs_evaluations,
            "{}: {} evaluations with the generated matrix, {} with differences",
            handling.name(),
            generated.rhs_evaluations,
            differences.rhs_evaluations
        );
    }
}
