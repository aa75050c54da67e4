//! The generated kernels (symbolic differentiation, structured solve) against the run-time reference
//! (Haug's closed forms, dense KKT solve): two independent derivations of the same numbers; and the
//! reference's sparse solve (the generated solve's method at run time) against both.
//!
//! For every compiled scene, at 1 000 random states near the initial pose (off the constraint
//! manifold: q perturbed by up to 0.02 in every coordinate; random q̇ and u), every kernel agrees to a
//! relative 1e-12 of the largest entry of its output, and q̈ and λ to 1e-9 of their largest entries,
//! those of the sparse solve with the dense and the generated ones alike (run with `--nocapture` to
//! see the worst per scene).

use generated::Kernels;
use model_spec::{find_scene, Scene};
use runtime::control::noise::Rng;
use runtime::reference::{ReferenceModel, ReferenceSolve};
use runtime::{GeneratedModel, Model};

/// `len` entries uniform in `[−scale, scale)`.
fn random_vector(rng: &mut Rng, len: usize, scale: f64) -> Vec<f64> {
    (0..len).map(|_| scale * rng.symmetric()).collect()
}

fn load(name: &str) -> Scene {
    let path = find_scene(name).expect("shipped scene");
    Scene::load(&path).expect("valid scene")
}

/// `max |a − b| / max(|a|, floor)`.
fn relative_error(a: &[f64], b: &[f64], floor: f64) -> f64 {
    let largest = a.iter().fold(floor, |m, x| m.max(x.abs()));
    let diff = a
        .iter()
        .zip(b)
        .fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()));
    diff / largest
}

/// The worst relative error seen per quantity, printed per scene (`--nocapture`).
#[derive(Default)]
struct Worst(Vec<(&'static str, f64)>);

impl Worst {
    #[track_caller]
    fn check(
        &mut self,
        what: &'static str,
        scene: &str,
        generated: &[f64],
        reference: &[f64],
        tolerance: f64,
    ) {
        assert_eq!(generated.len(), reference.len(), "{scene}: {what} sizes");
        let err = relative_error(reference, generated, 1e-300);
        assert!(
            err <= tolerance,
            "{scene}: {what} differs by {err:e} (relative), tolerance {tolerance:e}"
        );
        match self.0.iter_mut().find(|(w, _)| *w == what) {
            Some((_, worst)) => *worst = worst.max(err),
            None => self.0.push((what, err)),
        }
    }
}

fn compiled_scenes() -> Vec<&'static Kernels> {
    generated::SCENES.to_vec()
}

#[test]
fn every_kernel_agrees_with_the_reference_at_random_states() {
    let mut rng = Rng::new(0x5eed);
    for kernels in compiled_scenes() {
        let scene = load(kernels.name);
        let name = kernels.name;
        let reference = ReferenceModel::new(&scene);
        let sparse = ReferenceModel::with_solve(&scene, ReferenceSolve::Sparse);
        let generated = GeneratedModel::new(kernels);
        assert_eq!(generated.layout(), reference.layout(), "{name}: layouts");
        let layout = reference.layout();
        let (n, m, nb) = (layout.coordinates(), layout.constraints(), layout.bodies());
        let q0 = scene.initial_coordinates();
        let mut worst = Worst::default();
        for _ in 0..1000 {
            let q: Vec<f64> = q0.iter().map(|x| x + 0.02 * rng.symmetric()).collect();
            let qd = random_vector(&mut rng, n, 1.0);
            let u = random_vector(&mut rng, layout.actuators(), 10_000.0);
            let t = 0.0;
            let pair = |f: &dyn Fn(&dyn Model, &mut [f64]), len: usize| {
                let mut a = vec![0.0; len];
                let mut b = vec![0.0; len];
                f(&generated, &mut a);
                f(&reference, &mut b);
                (a, b)
            };
            let (a, b) = pair(&|model, out| model.constraints(&q, t, out), m);
            worst.check("Φ", name, &a, &b, 1e-12);
            let jg = generated.jacobian_dense(&q, t);
            let jr = reference.jacobian_dense(&q, t);
            worst.check("Φ_q", name, jg.as_slice(), jr.as_slice(), 1e-12);
            let (a, b) = pair(&|model, out| model.gamma(&q, &qd, t, out), m);
            worst.check("γ", name, &a, &b, 1e-12);
            let (a, b) = pair(&|model, out| model.mass_blocks(&q, out), 16 * nb);
            worst.check("mass blocks", name, &a, &b, 1e-12);
            let (a, b) = pair(&|model, out| model.velocity_terms(&q, &qd, out), 4 * nb);
            worst.check("velocity terms", name, &a, &b, 1e-12);
            let (forces, b) = pair(&|model, out| model.applied_forces(&q, &qd, t, &u, out), n);
            worst.check("applied forces", name, &forces, &b, 1e-12);

            let solve = |model: &dyn Model| {
                let mut qdd = vec![0.0; n];
                let mut lambda = vec![0.0; m];
                model
                    .accelerations(&q, &qd, t, &forces, &mut qdd, &mut lambda)
                    .unwrap_or_else(|e| panic!("{name}: {e}"));
                (qdd, lambda)
            };
            let (qdd_g, lambda_g) = solve(&generated);
            let (qdd_r, lambda_r) = solve(&reference);
            worst.check("q̈", name, &qdd_g, &qdd_r, 1e-9);
            worst.check("λ", name, &lambda_g, &lambda_r, 1e-9);
            let (qdd_s, lambda_s) = solve(&sparse);
            worst.check("q̈ sparse/dense", name, &qdd_s, &qdd_r, 1e-9);
            worst.check("λ sparse/dense", name, &lambda_s, &lambda_r, 1e-9);
            worst.check("q̈ sparse/generated", name, &qdd_s, &qdd_g, 1e-9);
            worst.check("λ sparse/generated", name, &lambda_s, &lambda_g, 1e-9);
        }
        eprintln!("{name}: worst relative errors {:?}", worst.0);
    }
}

#[test]
fn geometry_comes_from_the_spec() {
    let narrow = GeneratedModel::find("fast-cabin").expect("compiled in");
    let wide = GeneratedModel::find("fast-cabin-wide").expect("compiled in");
    let scene = load("fast-cabin");
    let q = scene.initial_coordinates();
    let m = narrow.layout().constraints();
    assert_eq!(wide.layout().constraints(), m);
    let mut a = vec![0.0; m];
    let mut b = vec![0.0; m];
    narrow.constraints(&q, 0.0, &mut a);
    wide.constraints(&q, 0.0, &mut b);
    let largest = a
        .iter()
        .zip(&b)
        .fold(0.0_f64, |d, (x, y)| d.max((x - y).abs()));
    assert!(
        largest > 1e-3,
        "fast-cabin and fast-cabin-wide give the same Φ at fast-cabin's q0"
    );
}

fn flops(kernels: &Kernels, kernel: &str) -> usize {
    kernels
        .op_counts
        .iter()
        .find(|c| c.kernel == kernel)
        .map_or(0, |c| c.flops())
}

#[test]
fn rigid_base_is_smaller_than_fast_cabin() {
    let rigid = generated::find("rigid-base").expect("compiled in");
    let cabin = generated::find("fast-cabin").expect("compiled in");
    assert_eq!(rigid.coordinates, 91);
    assert_eq!(rigid.constraint_rows, 79);
    assert_eq!(rigid.body_names.len(), 13);
    assert!(rigid.coordinates < cabin.coordinates);
    for kernel in [
        "constraints",
        "jacobian",
        "gamma",
        "applied_forces",
        "accelerations",
    ] {
        assert!(
            flops(rigid, kernel) < flops(cabin, kernel),
            "{kernel}: rigid-base {} flops, fast-cabin {}",
            flops(rigid, kernel),
            flops(cabin, kernel)
        );
    }
}
