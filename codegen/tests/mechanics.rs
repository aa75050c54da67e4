//! The generator's expressions evaluated by the graph interpreter against independent numerics:
//! finite differences of Φ for Φ_q and γ, nalgebra for the mass blocks, and a dense KKT solve of
//! Eq. (3) for the structured solve.

mod common;

use codegen::expr::{Arg, Var};
use codegen::mechanics::System;
use codegen::solve::Solve;
use model_spec::kinematics::g_matrix;
use model_spec::Scene;
use nalgebra::{DMatrix, DVector, Vector3, Vector4};

/// A small deterministic PRNG (xorshift64*), uniform in [−1, 1).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let x = self.0.wrapping_mul(0x2545_f491_4f6c_dd1d);
        (x >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

/// A random state near the initial pose (off the constraint manifold).
struct State {
    q: Vec<f64>,
    qd: Vec<f64>,
    u: Vec<f64>,
    forces: Vec<f64>,
}

fn random_state(scene: &Scene, rng: &mut Rng) -> State {
    let q = scene
        .initial_coordinates()
        .iter()
        .map(|x| x + 0.05 * rng.next())
        .collect();
    let n = scene.coordinates();
    State {
        q,
        qd: (0..n).map(|_| rng.next()).collect(),
        u: (0..scene.actuators.len())
            .map(|_| 100.0 * rng.next())
            .collect(),
        forces: (0..n).map(|_| 10.0 * rng.next()).collect(),
    }
}

fn input(state: &State) -> impl Fn(Var) -> f64 + '_ {
    move |v: Var| {
        let i = v.index as usize;
        match v.arg {
            Arg::Q => state.q[i],
            Arg::Qd => state.qd[i],
            Arg::U => state.u[i],
            Arg::Forces => state.forces[i],
            Arg::Lambda | Arg::Vector => panic!("these kernels read no {:?}", v.arg),
        }
    }
}

fn dense_jacobian(system: &System, state: &State, m: usize) -> DMatrix<f64> {
    let nodes: Vec<_> = system.jacobian.iter().map(|e| e.2).collect();
    let values = system.graph.eval(&nodes, input(state));
    let mut jac = DMatrix::zeros(m, system.coordinates);
    for (&(r, c, _), v) in system.jacobian.iter().zip(values) {
        jac[(r, c)] = v;
    }
    jac
}

fn scenes() -> Vec<Scene> {
    vec![
        common::chain(Vector3::new(0.0, 0.0, -9.81)),
        Scene::load(&model_spec::scenes_dir().join("fast-cabin.toml")).expect("valid scene"),
    ]
}

/// Φ_q against central differences of Φ: relative 1e-7 of the row's scale.
#[test]
fn jacobian_matches_finite_differences() {
    let mut rng = Rng(7);
    for scene in scenes() {
        let system = System::new(&scene);
        let m = scene.constraint_equations();
        let state = random_state(&scene, &mut rng);
        let jac = dense_jacobian(&system, &state, m);
        let h = 1e-6;
        for col in 0..scene.coordinates() {
            let shifted = |delta: f64| {
                let mut s = State {
                    q: state.q.clone(),
                    qd: state.qd.clone(),
                    u: state.u.clone(),
                    forces: state.forces.clone(),
                };
                s.q[col] += delta;
                system.graph.eval(&system.phi, input(&s))
            };
            let (plus, minus) = (shifted(h), shifted(-h));
            for row in 0..m {
                let fd = (plus[row] - minus[row]) / (2.0 * h);
                let scale = jac.row(row).amax().max(1.0);
                assert!(
                    (jac[(row, col)] - fd).abs() <= 1e-7 * scale,
                    "{}: Φ_q[{row}, {col}] = {} vs {fd}",
                    scene.name,
                    jac[(row, col)]
                );
            }
        }
    }
}

/// γ against −d/dt (Φ_q q̇) along q + τ q̇ by central differences: relative 1e-6.
#[test]
fn gamma_matches_finite_differences() {
    let mut rng = Rng(11);
    for scene in scenes() {
        let system = System::new(&scene);
        let m = scene.constraint_equations();
        let state = random_state(&scene, &mut rng);
        let gamma = system.graph.eval(&system.gamma, input(&state));
        let qd = DVector::from_column_slice(&state.qd);
        let h = 1e-5;
        let moved = |tau: f64| {
            let q = state
                .q
                .iter()
                .zip(&state.qd)
                .map(|(q, v)| q + tau * v)
                .collect();
            let s = State {
                q,
                qd: state.qd.clone(),
                u: state.u.clone(),
                forces: state.forces.clone(),
            };
            dense_jacobian(&system, &s, m) * &qd
        };
        let fd = -(moved(h) - moved(-h)) / (2.0 * h);
        for row in 0..m {
            let scale = fd.amax().max(1.0);
            assert!(
                (gamma[row] - fd[row]).abs() <= 1e-6 * scale,
                "{}: γ[{row}] = {} vs {}",
                scene.name,
                gamma[row],
                fd[row]
            );
        }
    }
}

/// Mass blocks and velocity terms against nalgebra with model-spec's `G`: relative 1e-13.
#[test]
fn mass_blocks_and_velocity_terms_match_nalgebra() {
    let mut rng = Rng(3);
    for scene in scenes() {
        let system = System::new(&scene);
        let state = random_state(&scene, &mut rng);
        let blocks = system.graph.eval(&system.mass_blocks, input(&state));
        let terms = system.graph.eval(&system.velocity_terms, input(&state));
        for (b, body) in scene.bodies.iter().enumerate() {
            let p = Vector4::from_column_slice(&state.q[7 * b + 3..7 * b + 7]);
            let pd = Vector4::from_column_slice(&state.qd[7 * b + 3..7 * b + 7]);
            let g = g_matrix(&p);
            let gd = g_matrix(&pd);
            let block = 4.0 * g.transpose() * body.inertia * g;
            let term = 8.0 * gd.transpose() * body.inertia * gd * p;
            for i in 0..4 {
                for j in 0..4 {
                    let x = blocks[16 * b + 4 * i + j];
                    assert!(
                        (x - block[(i, j)]).abs() <= 1e-13 * block.amax(),
                        "{x} vs {}",
                        block[(i, j)]
                    );
                }
                let x = terms[4 * b + i];
                assert!((x - term[i]).abs() <= 1e-13 * term.amax().max(1e-300));
            }
        }
    }
}

/// The structured solve against a dense LU of the KKT matrix of Eq. (3): relative 1e-8 of each
/// vector's largest entry (the KKT matrix of fast-cabin is badly scaled on purpose).
#[test]
fn structured_solve_matches_dense_kkt() {
    let mut rng = Rng(5);
    for scene in scenes() {
        let mut system = System::new(&scene);
        let solve = Solve::new(&scene, &mut system);
        let n = scene.coordinates();
        let m = scene.constraint_equations();
        for _ in 0..5 {
            let state = random_state(&scene, &mut rng);
            let eval = |nodes: &[codegen::expr::Node]| system.graph.eval(nodes, input(&state));
            let jac = dense_jacobian(&system, &state, m);
            let blocks = eval(&system.mass_blocks);
            let terms = eval(&system.velocity_terms);
            let gamma = eval(&system.gamma);
            let mut kkt = DMatrix::zeros(n + m, n + m);
            let mut rhs = DVector::zeros(n + m);
            for (b, body) in scene.bodies.iter().enumerate() {
                for k in 0..3 {
                    kkt[(7 * b + k, 7 * b + k)] = body.mass;
                }
                for i in 0..4 {
                    for j in 0..4 {
                        kkt[(7 * b + 3 + i, 7 * b + 3 + j)] = blocks[16 * b + 4 * i + j];
                    }
                    rhs[7 * b + 3 + i] += terms[4 * b + i];
                }
            }
            for i in 0..n {
                rhs[i] += state.forces[i];
            }
            kkt.view_mut((n, 0), (m, n)).copy_from(&jac);
            kkt.view_mut((0, n), (n, m)).copy_from(&jac.transpose());
            rhs.rows_mut(n, m).copy_from_slice(&gamma);
            let x = kkt.lu().solve(&rhs).expect("the KKT matrix is regular");
            let qdd = eval(&solve.qdd);
            let lambda = eval(&solve.lambda);
            let qdd_scale = x.rows(0, n).amax();
            let lambda_scale = x.rows(n, m).amax();
            for i in 0..n {
                assert!(
                    (qdd[i] - x[i]).abs() <= 1e-8 * qdd_scale,
                    "{}: q̈[{i}] = {} vs {}",
                    scene.name,
                    qdd[i],
                    x[i]
                );
            }
            for i in 0..m {
                assert!(
                    (lambda[i] - x[n + i]).abs() <= 1e-8 * lambda_scale,
                    "{}: λ[{i}] = {} vs {}",
                    scene.name,
                    lambda[i],
                    x[n + i]
                );
            }
        }
    }
}

/// A redundant constraint set (the chain's spherical joint listed twice) fails a pivot check, at a
/// row of one of the two copies; the chain itself passes every check.
#[test]
fn redundant_constraints_fail_a_pivot_check() {
    let mut rng = Rng(13);
    let regular = common::chain(Vector3::new(0.0, 0.0, -9.81));
    let mut redundant = regular.clone();
    redundant.joints.insert(1, redundant.joints[0].clone());
    for (scene, expect_failure) in [(regular, false), (redundant, true)] {
        let mut system = System::new(&scene);
        let solve = Solve::new(&scene, &mut system);
        let state = random_state(&scene, &mut rng);
        let nodes: Vec<_> = solve
            .guards
            .iter()
            .flat_map(|g| [g.value, g.bound])
            .collect();
        let values = system.graph.eval(&nodes, input(&state));
        let failed = solve
            .guards
            .iter()
            .zip(values.chunks(2))
            .find(|(_, v)| v[0].partial_cmp(&v[1]) != Some(std::cmp::Ordering::Greater))
            .map(|(g, _)| g.row);
        match failed {
            Some(row) => assert!(expect_failure && row < 6, "row {row} failed"),
            None => assert!(!expect_failure, "no pivot check failed"),
        }
    }
}

fn counts(scene: &Scene, kernel: &str) -> codegen::expr::OpCounts {
    let generated = codegen::generate(scene, "test", codegen::Sharing::Auto);
    generated
        .op_counts
        .iter()
        .find(|(k, _)| k == kernel)
        .map(|(_, c)| *c)
        .expect("kernel generated")
}

/// What a scene does not need is not emitted: no gravity code when gravity is zero, no cable code
/// without springs (a spring's length costs a square root).
#[test]
fn unneeded_terms_are_left_out() {
    let with_gravity = counts(
        &common::chain(Vector3::new(0.0, 0.0, -9.81)),
        "applied_forces",
    );
    let without = counts(&common::chain(Vector3::zeros()), "applied_forces");
    // b1 and b3 gain an add each (b2's weight folds into its constant load)
    assert_eq!(with_gravity.adds, without.adds + 2);
    let mut no_springs = common::chain(Vector3::zeros());
    no_springs.springs.clear();
    let bare = counts(&no_springs, "applied_forces");
    assert_eq!(without.sqrts, 3, "two springs and one actuator");
    assert_eq!(bare.sqrts, 1, "the actuator only");
    assert_eq!(
        counts(&no_springs, "constraints"),
        counts(&common::chain(Vector3::zeros()), "constraints")
    );
}
