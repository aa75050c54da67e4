//! Generated kernels against the reference assembler on fast-cabin: each kernel, the solve of
//! Eq. (3) given the applied forces (`solve`), and the full evaluation "state → q̈, λ" (applied
//! forces, then the solve). The `reference_sparse` group times the solve and the full evaluation of
//! the generic sparse route (the reference's kernels with the generated solve's method at run time,
//! `--model reference-sparse`): the generated group's ratio to it is what code generation itself
//! buys. A `flop_rate` group times the mul-add chains of `stewart::bench` so that each kernel's time
//! can be set against its op-count limit (flops ÷ rate); the limits are printed before the groups
//! run.
//!
//! `cargo bench -p stewart --bench dynamics`

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use model_spec::{find_scene, Scene};
use runtime::model_choice::SceneModels;
use runtime::Model;
use stewart::bench::{flop_rate, mul_add_chains, FLOPS_PER_ITERATION};

const SCENE: &str = "fast-cabin";

fn kernels(c: &mut Criterion) {
    let path = find_scene(SCENE).expect("fast-cabin is shipped");
    let scene = Scene::load(&path).expect("fast-cabin is valid");
    let models = SceneModels::of(&scene);
    let generated = models
        .generated()
        .expect("fast-cabin is compiled in and current");
    let reference = models.reference();
    let rate = flop_rate(Duration::from_millis(500));
    println!("scalar rate: {rate:.2} flops/ns; op-count limits:");
    for op in generated.kernels().op_counts {
        println!(
            "  {:<15} {:>6} flops  {:>8.0} ns",
            op.kernel,
            op.flops(),
            op.flops() as f64 / rate
        );
    }
    let layout = generated.layout().clone();
    let (n, m, nb) = (layout.coordinates(), layout.constraints(), layout.bodies());
    let q = scene.initial_coordinates();
    let qd: Vec<f64> = (0..n).map(|i| 0.01 * ((i % 7) as f64 - 3.0)).collect();
    let u = vec![-8_900.0; layout.actuators()];
    let t = 0.0;
    let solves = |group: &mut criterion::BenchmarkGroup<'_, _>, model: &dyn Model| {
        let mut forces = vec![0.0; n];
        let mut qdd = vec![0.0; n];
        let mut lambda = vec![0.0; m];
        model.applied_forces(&q, &qd, t, &u, &mut forces);
        let applied = forces.clone();
        group.bench_function("solve", |b| {
            b.iter(|| model.accelerations(black_box(&q), &qd, t, &applied, &mut qdd, &mut lambda))
        });
        group.bench_function("state_to_qdd_lambda", |b| {
            b.iter(|| {
                model.applied_forces(black_box(&q), &qd, t, &u, &mut forces);
                model.accelerations(&q, &qd, t, &forces, &mut qdd, &mut lambda)
            })
        });
    };
    for (label, model) in [
        ("generated", generated as &dyn Model),
        ("reference", reference),
    ] {
        let mut group = c.benchmark_group(label);
        let mut out = vec![0.0; m];
        let mut values = vec![0.0; model.jacobian_pattern().len()];
        let mut blocks = vec![0.0; 16 * nb];
        let mut terms = vec![0.0; 4 * nb];
        let mut forces = vec![0.0; n];
        group.bench_function("constraints", |b| {
            b.iter(|| model.constraints(black_box(&q), t, &mut out))
        });
        group.bench_function("jacobian", |b| {
            b.iter(|| model.jacobian_values(black_box(&q), t, &mut values))
        });
        group.bench_function("gamma", |b| {
            b.iter(|| model.gamma(black_box(&q), &qd, t, &mut out))
        });
        group.bench_function("mass_blocks", |b| {
            b.iter(|| model.mass_blocks(black_box(&q), &mut blocks))
        });
        group.bench_function("velocity_terms", |b| {
            b.iter(|| model.velocity_terms(black_box(&q), &qd, &mut terms))
        });
        group.bench_function("applied_forces", |b| {
            b.iter(|| model.applied_forces(black_box(&q), &qd, t, &u, &mut forces))
        });
        solves(&mut group, model);
        group.finish();
    }
    let mut group = c.benchmark_group("reference_sparse");
    solves(&mut group, models.reference_sparse());
    group.finish();
}

fn rate(c: &mut Criterion) {
    let iterations = 10_000;
    let mut group = c.benchmark_group("flop_rate");
    group.throughput(criterion::Throughput::Elements(
        (iterations * FLOPS_PER_ITERATION) as u64,
    ));
    group.bench_function("mul_add_chains", |b| {
        b.iter(|| mul_add_chains(black_box(iterations)))
    });
    group.finish();
}

criterion_group!(benches, rate, kernels);
criterion_main!(benches);
