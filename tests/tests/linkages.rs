//! Mechanisms other than hexapods, through the whole stack: the shipped linkages (`four-bar` and
//! `slider-crank`, planar loops of revolute joints whose redundant rows validation leaves out, and
//! `spatial-rssr`, a spatial loop with none) driven through full revolutions of their cranks.
//!
//! - Every integrator × every constraint handling completes the torque-driven `turn` run and ends
//!   where projection with DOPRI5 at a tolerance of 1e-13 ends (the crank passes through every
//!   angle, so its Euler parameter e0 through zero, where partitioning used to fail).
//! - The generated kernels and the reference assembler give the same run.
//! - Each adaptive method's error against that reference falls as its tolerance is tightened
//!   (tolerance proportionality), down to the floor its documentation states. The error of a run
//!   is its largest over the output samples: the error at one instant of a turning crank
//!   oscillates along the run (Adams at 1e-10 on spatial-rssr: 5e-9 at 1.6 s, 1e-10 at 2 s).
//!
//! Horizons are short and the cranks fast, so that the whole file stays cheap in CI (`cargo test`
//! builds tests optimised: `[profile.test]`).

use model_spec::{find_scene, Scene};
use runtime::constraints::ConstraintHandling;
use runtime::integrate::{Method, StepSettings};
use runtime::reference::ReferenceModel;
use runtime::sim::{prepare_run, simulate, Observer, RunState, Sample, SimulationSettings};
use runtime::{GeneratedModel, Model};

const LINKAGES: [&str; 3] = ["four-bar", "slider-crank", "spatial-rssr"];
/// Time of the `turn` runs simulated here, s: the cranks turn several times from rest.
const T_END: f64 = 2.0;
/// Tolerance of the reference runs: below the tightest compared.
const REFERENCE_TOL: f64 = 1e-13;
/// Full turns of each crank in that time, at least.
const MIN_TURNS: f64 = 2.0;

fn load(name: &str) -> Scene {
    Scene::load(&find_scene(name).expect("shipped scene")).expect("valid scene")
}

fn generated(name: &str) -> GeneratedModel {
    GeneratedModel::find(name).expect("compiled in")
}

/// Counts the turns of the crank (body 0, turning about world z: its angle is `2 atan2(e3, e0)`)
/// from the output samples, unwrapping the angle between them; keeps the samples' coordinates.
#[derive(Default)]
struct CrankTurns {
    last: Option<f64>,
    angle: f64,
    samples: Vec<Vec<f64>>,
}

impl CrankTurns {
    fn turns(&self) -> f64 {
        self.angle.abs() / std::f64::consts::TAU
    }
}

impl Observer for CrankTurns {
    fn sample(&mut self, sample: &Sample<'_>) -> std::io::Result<()> {
        let angle = 2.0 * sample.q[6].atan2(sample.q[3]);
        if let Some(last) = self.last {
            let step = angle - last;
            self.angle += step - std::f64::consts::TAU * (step / std::f64::consts::TAU).round();
        }
        self.last = Some(angle);
        self.samples.push(sample.q.to_vec());
        Ok(())
    }
}

/// The `turn` run of `scene` on `model` to [`T_END`] with `method`, `handling` and the tolerance
/// `tol` (rtol = atol; RK4: its fixed step); the crank's turns are counted into `turns`.
fn turn(
    model: &dyn Model,
    scene: &Scene,
    method: Method,
    handling: ConstraintHandling,
    tol: f64,
    turns: &mut CrankTurns,
) -> Result<RunState, String> {
    let run = scene.run("turn").expect("a turn run");
    let mut prepared = prepare_run(model, scene, run).map_err(|e| e.to_string())?;
    let step = match method {
        Method::Rk4 => StepSettings {
            fixed_step: Some(tol),
            ..StepSettings::default()
        },
        _ => StepSettings {
            rtol: tol,
            atol: tol,
            ..StepSettings::default()
        },
    };
    let settings = SimulationSettings {
        method,
        step,
        handling,
        t_end: T_END,
        ..SimulationSettings::default()
    };
    simulate(
        model,
        scene,
        &mut prepared.inputs,
        &prepared.start,
        &settings,
        turns,
    )
    .map_err(|failure| failure.to_string())
}

/// The largest difference of the bodies' positions (m) and Euler parameters between two states.
fn distance(a: &RunState, b: &RunState) -> f64 {
    a.state
        .q
        .iter()
        .zip(&b.state.q)
        .fold(0.0, |m, (x, y)| m.max((x - y).abs()))
}

/// The largest difference of the bodies' positions and Euler parameters between two runs' output
/// samples (on the same grid) and final states.
fn run_distance(a: (&RunState, &CrankTurns), b: (&RunState, &CrankTurns)) -> f64 {
    assert_eq!(a.1.samples.len(), b.1.samples.len(), "the same output grid");
    (a.1.samples.iter().zip(&b.1.samples))
        .map(|(x, y)| {
            x.iter()
                .zip(y)
                .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
        })
        .fold(distance(a.0, b.0), f64::max)
}

/// The reference of every comparison: projection with DOPRI5 at [`REFERENCE_TOL`], and its
/// samples. Also checks that the crank turns at least [`MIN_TURNS`] times.
fn reference(name: &str, scene: &Scene) -> (RunState, CrankTurns) {
    let mut turns = CrankTurns::default();
    let out = turn(
        &generated(name),
        scene,
        Method::Dopri5,
        ConstraintHandling::Projection,
        REFERENCE_TOL,
        &mut turns,
    )
    .unwrap_or_else(|e| panic!("{name}: reference run: {e}"));
    eprintln!(
        "{name}: the crank turns {:.2} times in {T_END} s",
        turns.turns()
    );
    assert!(
        turns.turns() >= MIN_TURNS,
        "{name}: {:.2} turns",
        turns.turns()
    );
    (out, turns)
}

fn handlings() -> [ConstraintHandling; 4] {
    [
        ConstraintHandling::Projection,
        ConstraintHandling::Partitioning,
        ConstraintHandling::from_name("baumgarte").expect("baumgarte"),
        ConstraintHandling::None,
    ]
}

#[test]
fn every_integrator_and_constraint_handling_turns_the_cranks_and_agrees_with_projection() {
    let mut failures = Vec::new();
    for name in LINKAGES {
        let scene = load(name);
        let model = generated(name);
        let (reference, _) = reference(name, &scene);
        for method in Method::ALL {
            for handling in handlings() {
                let tol = if method == Method::Rk4 { 2e-4 } else { 1e-10 };
                let case = format!("{name} {} {}", method.name(), handling.name());
                let mut turns = CrankTurns::default();
                match turn(&model, &scene, method, handling, tol, &mut turns) {
                    Ok(out) => {
                        let error = distance(&out, &reference);
                        let d = &out.diagnostics;
                        eprintln!(
                            "{case}: error {error:.1e}, {} steps, {} f, {} repartitions, |Φ| {:.1e}",
                            d.integrator.accepted,
                            d.integrator.rhs_evaluations,
                            d.repartitions,
                            d.max_constraint_residual
                        );
                        // RK4's fixed step leaves more than the adaptive methods' tolerance
                        let bound = if method == Method::Rk4 { 1e-5 } else { 1e-6 };
                        if error.is_nan() || error >= bound {
                            failures.push(format!("{case}: error {error:e}"));
                        }
                    }
                    Err(e) => {
                        eprintln!("{case}: {e}");
                        failures.push(format!("{case}: {e}"));
                    }
                }
            }
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn generated_kernels_and_reference_assembler_give_the_same_runs() {
    // the redundant rows are left out of both alike: the planar loops run on both models
    for name in LINKAGES {
        let scene = load(name);
        let finals: Vec<RunState> = [&generated(name) as &dyn Model, &ReferenceModel::new(&scene)]
            .into_iter()
            .map(|model| {
                let mut turns = CrankTurns::default();
                let (method, handling) = (Method::Dopri5, ConstraintHandling::Partitioning);
                turn(model, &scene, method, handling, 1e-10, &mut turns)
                    .unwrap_or_else(|e| panic!("{name}: {e}"))
            })
            .collect();
        let difference = distance(&finals[0], &finals[1]);
        eprintln!("{name}: generated against reference after {T_END} s: {difference:.1e}");
        assert!(difference < 1e-9, "{name}: {difference:e}");
    }
}

/// Tolerances of the proportionality test, loosest first.
const TOLERANCES: [f64; 9] = [1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12];

#[test]
fn each_adaptive_methods_error_falls_as_its_tolerance_is_tightened() {
    let mut failures = Vec::new();
    for name in LINKAGES {
        let scene = load(name);
        let model = generated(name);
        let reference = reference(name, &scene);
        let reference = (&reference.0, &reference.1);
        for method in [Method::Dopri5, Method::Adams, Method::Radau5] {
            let errors: Vec<f64> = TOLERANCES
                .iter()
                .map(|&tol| {
                    let mut turns = CrankTurns::default();
                    turn(
                        &model,
                        &scene,
                        method,
                        ConstraintHandling::Projection,
                        tol,
                        &mut turns,
                    )
                    .map_or(f64::INFINITY, |out| run_distance((&out, &turns), reference))
                })
                .collect();
            let table: Vec<String> = errors.iter().map(|e| format!("{e:.1e}")).collect();
            eprintln!("{name} {}: {}", method.name(), table.join(" "));
            // tightened tenfold, the error never grows more than threefold, and over the eight
            // decades it falls at least a thousandfold
            for (k, pair) in errors.windows(2).enumerate() {
                if pair[1].is_nan() || pair[1] > 3.0 * pair[0] {
                    failures.push(format!(
                        "{name} {}: {:e} → {:e}: error {:.1e} → {:.1e}",
                        method.name(),
                        TOLERANCES[k],
                        TOLERANCES[k + 1],
                        pair[0],
                        pair[1]
                    ));
                }
            }
            if errors[8].is_nan() || errors[8] > 1e-3 * errors[0] {
                failures.push(format!("{name} {}: {table:?}", method.name()));
            }
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}
