//! The generated derivative kernels (`generated::Derivatives`, through
//! `runtime::derivatives::ModelDerivatives`) against central differences of the full nonlinear
//! evaluation, on every compiled scene at a few random states near the initial pose (off the
//! constraint manifold: q perturbed by up to 0.02 in every coordinate; random q̇ up to 0.1, u, λ
//! and a), by
//! two routes: differences of the generated kernels themselves, and differences of the reference
//! model (Haug's closed forms, the independent route). Each derivative agrees to a relative 1e-6 of
//! the largest entry of its matrix; and so do `∂q̈/∂q`, `∂q̈/∂q̇` (one solve with the generated
//! derivatives) with differences of the generated `accelerations`, the whole structured solve.
//! Run with `--nocapture` to see the worst error per scene.

use model_spec::{find_scene, Scene};
use nalgebra::{DMatrix, DVector};
use runtime::control::noise::Rng;
use runtime::reference::ReferenceModel;
use runtime::{GeneratedModel, Model};

/// Central-difference step of the terms (m, rad, m/s): truncation ~1e-10, round-off ~1e-11
/// relative.
const STEP: f64 = 1e-5;
/// Central-difference step in `q̇` of the terms, m/s. They are affine (forces) or quadratic
/// (velocity terms, γ) in `q̇`, where central differences have no truncation error, so the step
/// can be large, which keeps the round-off of the stiff cables' large forces small.
const RATE_STEP: f64 = 1e-3;
/// Central-difference step of the whole solve for `q̈`, whose round-off (amplified by the
/// conditioning of light legs) needs a larger step: truncation ~1e-8.
const SOLVE_STEP: f64 = 1e-4;
/// Largest relative difference allowed.
const TOLERANCE: f64 = 1e-6;
/// Random states per scene.
const STATES: usize = 3;

fn load(name: &str) -> Scene {
    let path = find_scene(name).expect("shipped scene");
    Scene::load(&path).expect("valid scene")
}

fn random_vector(rng: &mut Rng, len: usize, scale: f64) -> Vec<f64> {
    (0..len).map(|_| scale * rng.symmetric()).collect()
}

/// The central-difference Jacobian of `f` at `x` (`rows × x.len()`).
fn differences(x: &[f64], rows: usize, f: impl Fn(&[f64]) -> Vec<f64>) -> DMatrix<f64> {
    differences_with(STEP, x, rows, f)
}

/// [`differences`] with the step `step`.
fn differences_with(
    step: f64,
    x: &[f64],
    rows: usize,
    f: impl Fn(&[f64]) -> Vec<f64>,
) -> DMatrix<f64> {
    let mut jac = DMatrix::zeros(rows, x.len());
    let mut shifted = x.to_vec();
    for j in 0..x.len() {
        shifted[j] = x[j] + step;
        let plus = f(&shifted);
        shifted[j] = x[j] - step;
        let minus = f(&shifted);
        shifted[j] = x[j];
        for i in 0..rows {
            jac[(i, j)] = (plus[i] - minus[i]) / (2.0 * step);
        }
    }
    jac
}

/// The worst relative error per quantity and route, printed per scene (`--nocapture`).
#[derive(Default)]
struct Worst(Vec<(String, f64)>);

impl Worst {
    #[track_caller]
    fn check(&mut self, what: &str, scene: &str, exact: &DMatrix<f64>, fd: &DMatrix<f64>) {
        assert_eq!(exact.shape(), fd.shape(), "{scene}: {what} shapes");
        let largest = fd.amax().max(exact.amax()).max(1e-300);
        let err = (exact - fd).amax() / largest;
        assert!(
            err <= TOLERANCE,
            "{scene}: {what} differs from central differences by {err:e} (relative to the largest \
             entry {largest:e}), tolerance {TOLERANCE:e}"
        );
        match self.0.iter_mut().find(|(w, _)| w == what) {
            Some((_, worst)) => *worst = worst.max(err),
            None => self.0.push((what.to_string(), err)),
        }
    }
}

/// `M a` of `model` at `q` (translational blocks `m I₃`, rotational `4 Gᵀ J′ G`).
fn mass_times(model: &dyn Model, q: &[f64], a: &[f64]) -> Vec<f64> {
    let layout = model.layout();
    let mut blocks = vec![0.0; 16 * layout.bodies()];
    model.mass_blocks(q, &mut blocks);
    let mut out = vec![0.0; q.len()];
    for (b, mass) in layout.body_masses.iter().enumerate() {
        for i in 0..3 {
            out[7 * b + i] = mass * a[7 * b + i];
        }
        for i in 0..4 {
            out[7 * b + 3 + i] = (0..4)
                .map(|j| blocks[16 * b + 4 * i + j] * a[7 * b + 3 + j])
                .sum();
        }
    }
    out
}

/// Every derivative kernel against differences of `model`'s nonlinear terms, at one state.
#[allow(clippy::too_many_arguments)]
fn check_terms(
    worst: &mut Worst,
    route: &str,
    scene: &str,
    generated: &GeneratedModel,
    model: &dyn Model,
    (q, qd, u): (&[f64], &[f64], &[f64]),
    lambda: &[f64],
    a: &[f64],
) {
    let derivatives = generated.derivatives().expect("generated derivatives");
    let layout = model.layout();
    let (n, m, nb) = (layout.coordinates(), layout.constraints(), layout.bodies());
    let name = |what: &str| format!("{what} ({route})");
    let [forces_q, forces_qd] = derivatives.applied_forces(q, qd, u);
    let applied = |q: &[f64], qd: &[f64]| {
        let mut out = vec![0.0; n];
        model.applied_forces(q, qd, 0.0, u, &mut out);
        out
    };
    let fd = differences(q, n, |x| applied(x, qd));
    worst.check(&name("∂Q/∂q"), scene, &forces_q, &fd);
    let fd = differences_with(RATE_STEP, qd, n, |x| applied(q, x));
    worst.check(&name("∂Q/∂q̇"), scene, &forces_qd, &fd);

    let [velocity_q, velocity_qd] = derivatives.velocity_terms(q, qd);
    let velocity = |q: &[f64], qd: &[f64]| {
        let mut out = vec![0.0; 4 * nb];
        model.velocity_terms(q, qd, &mut out);
        out
    };
    let fd = differences(q, 4 * nb, |x| velocity(x, qd));
    worst.check(&name("∂v/∂q"), scene, &velocity_q, &fd);
    let fd = differences_with(RATE_STEP, qd, 4 * nb, |x| velocity(q, x));
    worst.check(&name("∂v/∂q̇"), scene, &velocity_qd, &fd);

    let [gamma_q, gamma_qd] = derivatives.gamma(q, qd);
    let gamma = |q: &[f64], qd: &[f64]| {
        let mut out = vec![0.0; m];
        model.gamma(q, qd, 0.0, &mut out);
        out
    };
    let fd = differences(q, m, |x| gamma(x, qd));
    worst.check(&name("∂γ/∂q"), scene, &gamma_q, &fd);
    let fd = differences_with(RATE_STEP, qd, m, |x| gamma(q, x));
    worst.check(&name("∂γ/∂q̇"), scene, &gamma_qd, &fd);

    let lambda_v = DVector::from_column_slice(lambda);
    let fd = differences(q, n, |x| {
        (model.jacobian_dense(x, 0.0).transpose() * &lambda_v)
            .as_slice()
            .to_vec()
    });
    let stiffness = derivatives.constraint_forces(q, lambda);
    worst.check(&name("∂(Φ_qᵀλ)/∂q"), scene, &stiffness, &fd);

    let a_v = DVector::from_column_slice(a);
    let fd = differences(q, m, |x| {
        (model.jacobian_dense(x, 0.0) * &a_v).as_slice().to_vec()
    });
    let product = derivatives.jacobian_product(q, a);
    worst.check(&name("∂(Φ_q a)/∂q"), scene, &product, &fd);

    let fd = differences(q, n, |x| mass_times(model, x, a));
    let mass = derivatives.mass_product(q, a);
    worst.check(&name("∂(M a)/∂q"), scene, &mass, &fd);
}

/// `∂q̈/∂q` and `∂q̈/∂q̇` from the derivatives against differences of the generated
/// `accelerations` (the structured solve of Eq. 3 under the applied forces).
fn check_accelerations(
    worst: &mut Worst,
    scene: &str,
    model: &GeneratedModel,
    (q, qd, u): (&[f64], &[f64], &[f64]),
) {
    let layout = model.layout();
    let (n, m) = (layout.coordinates(), layout.constraints());
    let solve = |q: &[f64], qd: &[f64]| {
        let mut forces = vec![0.0; n];
        model.applied_forces(q, qd, 0.0, u, &mut forces);
        let (mut qdd, mut lambda) = (vec![0.0; n], vec![0.0; m]);
        model
            .accelerations(q, qd, 0.0, &forces, &mut qdd, &mut lambda)
            .unwrap_or_else(|e| panic!("{scene}: {e}"));
        (qdd, lambda)
    };
    let (qdd, lambda) = solve(q, qd);
    let zero = [DMatrix::zeros(n, n), DMatrix::zeros(n, n)];
    let response = model
        .derivatives()
        .expect("generated derivatives")
        .accelerations((q, qd, u), &zero, &qdd, &lambda)
        .unwrap_or_else(|e| panic!("{scene}: {e}"));
    let fd = differences_with(SOLVE_STEP, q, n, |x| solve(x, qd).0);
    worst.check("∂q̈/∂q", scene, &response.qdd_q, &fd);
    let fd = differences_with(RATE_STEP, qd, n, |x| solve(q, x).0);
    worst.check("∂q̈/∂q̇", scene, &response.qdd_qd, &fd);
}

#[test]
fn generated_derivatives_agree_with_central_differences_on_every_compiled_scene() {
    assert!(
        generated::SCENES.len() >= 4,
        "the shipped scenes are compiled"
    );
    for kernels in generated::SCENES.iter().copied() {
        let name = kernels.name;
        let scene = load(name);
        let reference = ReferenceModel::new(&scene);
        let generated = GeneratedModel::new(kernels);
        let layout = reference.layout();
        let (n, m) = (layout.coordinates(), layout.constraints());
        let q0 = scene.initial_coordinates();
        // states of each scene drawn from its own seed, so that they do not change when the set
        // of compiled scenes does
        let mut rng = Rng::new(0xd1ff ^ model_spec::fingerprint::fnv1a(name.as_bytes()));
        let mut worst = Worst::default();
        for _ in 0..STATES {
            let q: Vec<f64> = q0.iter().map(|x| x + 0.02 * rng.symmetric()).collect();
            let qd = random_vector(&mut rng, n, 0.1);
            let u = random_vector(&mut rng, layout.actuators(), 10_000.0);
            let lambda = random_vector(&mut rng, m, 10_000.0);
            let a = random_vector(&mut rng, n, 10.0);
            let state = (q.as_slice(), qd.as_slice(), u.as_slice());
            for (route, model) in [
                ("generated", &generated as &dyn Model),
                ("reference", &reference as &dyn Model),
            ] {
                check_terms(
                    &mut worst, route, name, &generated, model, state, &lambda, &a,
                );
            }
            check_accelerations(&mut worst, name, &generated, state);
        }
        eprintln!("{name}: worst relative errors {:?}", worst.0);
    }
}

#[test]
fn the_reference_model_has_no_generated_derivatives() {
    let reference = ReferenceModel::new(&load("fast-cabin"));
    assert!(reference.derivatives().is_none());
}
