//! A quick timing of a generated model against the reference without criterion (what
//! `stewart bench` prints): per kernel the generator's operation count, the time per call of each
//! model, their ratio, and the op-count limit, the time the kernel's flops take at this machine's
//! measured scalar floating-point rate. The solve of Eq. (3) given the applied forces is reported
//! as `solve`, the full evaluation "state → q̈, λ" (applied forces, then the solve) as
//! `accelerations`. Each reference kernel computes its own quantity alone. The solve and the full
//! evaluation are also timed on the generic sparse route ([`ModelKind::ReferenceSparse`]: the
//! reference's kernels with the generated solve's method done at run time), so that the generated
//! route's ratio to it is what code generation itself buys, beside its ratio to the dense
//! reference. A scene without current generated kernels ([`SceneModels::note`]) has its reference
//! models timed alone.
//!
//! Times are medians of several batches, each long enough to make the clock's resolution
//! negligible; they vary with the machine's load, so they are a report, never a test. The report
//! judges the kernels against the project's targets ([`SPEEDUP_TARGET`], [`LIMIT_TARGET`]) and
//! records the conditions it was measured under. Whole runs are timed in
//! [`crate::evidence::runs`].

use std::hint::black_box;
use std::time::{Duration, Instant};

use generated::OpCount;
use serde::Serialize;

use crate::conditions::Conditions;
use runtime::model::Model;
#[cfg(doc)]
use runtime::model_choice::ModelKind;
use runtime::model_choice::SceneModels;

/// The target for the full evaluation "state → q̈, λ": at least this many times faster than the
/// reference assembler's dense route.
pub const SPEEDUP_TARGET: f64 = 50.0;
/// The target for every kernel: at most this many times its op-count limit.
pub const LIMIT_TARGET: f64 = 3.0;

/// One kernel's timing.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct KernelTiming {
    /// Kernel name; `solve` is the solve of Eq. (3) given the applied forces, `accelerations` the
    /// full evaluation (applied forces + solve).
    pub kernel: String,
    /// Floating-point operations of the generated kernel (adds, muls, divs, sqrts); this and the
    /// fields below but `reference_sparse_ns` are `None` without generated kernels.
    pub flops: Option<usize>,
    /// Generated model, ns per call.
    pub generated_ns: Option<f64>,
    /// Reference model (dense solve), ns per call.
    pub reference_ns: f64,
    /// `reference_ns / generated_ns`.
    pub speedup: Option<f64>,
    /// The generic sparse route (the reference's kernels, the generated solve's method at run
    /// time), ns per call; `None` for the kernels it shares with the reference.
    pub reference_sparse_ns: Option<f64>,
    /// `reference_sparse_ns / generated_ns`: what code generation itself buys.
    pub speedup_over_sparse: Option<f64>,
    /// The op-count limit `flops / flop_rate`, ns.
    pub limit_ns: Option<f64>,
    /// `generated_ns / limit_ns` (1 would be the machine's peak scalar rate).
    pub over_limit: Option<f64>,
}

/// One generated derivative kernel's timing (the reference has none: it takes differences).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DerivativeTiming {
    /// Kernel name (`applied_forces_derivatives`, …).
    pub kernel: String,
    /// Floating-point operations (adds, muls, divs, sqrts).
    pub flops: usize,
    /// ns per call.
    pub generated_ns: f64,
}

/// What [`compare`] measured.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BenchReport {
    /// Scene name.
    pub scene: String,
    /// Measured scalar floating-point rate, flops per ns (see [`flop_rate`]).
    pub flop_rate: f64,
    /// Per kernel, in the order of the `Model` trait, then `solve` and `accelerations`.
    pub kernels: Vec<KernelTiming>,
    /// The generated derivative kernels (none without generated kernels).
    pub derivatives: Vec<DerivativeTiming>,
    /// Where and under what load it was measured.
    pub conditions: Conditions,
}

/// Independent chains in [`mul_add_chains`]: enough to hide the latency of a multiply-add.
const CHAINS: usize = 12;

/// Floating-point operations of one iteration of [`mul_add_chains`].
pub const FLOPS_PER_ITERATION: usize = 2 * CHAINS;

/// `iterations` rounds of `xᵢ ← xᵢ c + d` on independent chains (a multiply and an add each, no
/// dependency between chains): the peak rate of scalar arithmetic without memory traffic. Returns
/// a sum so that nothing is optimised away.
pub fn mul_add_chains(iterations: usize) -> f64 {
    let c = black_box(0.999_999_9);
    let d = black_box(1e-9);
    let mut x: [f64; CHAINS] = std::array::from_fn(|i| black_box(1.0 + i as f64));
    for _ in 0..iterations {
        for xi in &mut x {
            *xi = *xi * c + d;
        }
    }
    x.iter().sum()
}

/// The machine's scalar floating-point rate, flops per ns, from [`mul_add_chains`] run for about
/// `budget`.
pub fn flop_rate(budget: Duration) -> f64 {
    let iterations = 100_000;
    let ns = time_per_call(budget, || {
        black_box(mul_add_chains(black_box(iterations)));
    });
    (iterations * FLOPS_PER_ITERATION) as f64 / ns
}

/// Median ns per call of `f` over batches that together take about `budget`.
pub fn time_per_call(budget: Duration, mut f: impl FnMut()) -> f64 {
    const BATCHES: usize = 7;
    f(); // warm up caches and branch predictors
    let mut calls = 1usize;
    loop {
        let start = Instant::now();
        for _ in 0..calls {
            f();
        }
        if start.elapsed() * (BATCHES as u32) >= budget / 4 || calls >= 1 << 30 {
            break;
        }
        calls *= 2;
    }
    let mut samples: Vec<f64> = (0..BATCHES)
        .map(|_| {
            let start = Instant::now();
            for _ in 0..calls {
                f();
            }
            start.elapsed().as_nanos() as f64 / calls as f64
        })
        .collect();
    samples.sort_by(f64::total_cmp);
    samples[BATCHES / 2]
}

/// A fixed state for timing: `q` as given, velocities and actuator forces small and non-zero.
struct BenchState {
    q: Vec<f64>,
    qd: Vec<f64>,
    u: Vec<f64>,
}

impl BenchState {
    fn new(model: &dyn Model, q: &[f64]) -> Self {
        let layout = model.layout();
        let n = layout.coordinates();
        BenchState {
            q: q.to_vec(),
            qd: (0..n).map(|i| 0.01 * ((i % 7) as f64 - 3.0)).collect(),
            u: (0..layout.actuators())
                .map(|i| -8_900.0 + i as f64)
                .collect(),
        }
    }
}

/// Times one model's kernels at `state`: `(kernel, ns per call)` in report order, the solves
/// ([`time_solves`]) last.
fn time_model(model: &dyn Model, state: &BenchState, budget: Duration) -> Vec<(&'static str, f64)> {
    let layout = model.layout();
    let (n, m, nb) = (layout.coordinates(), layout.constraints(), layout.bodies());
    let (q, qd, u, t) = (&state.q[..], &state.qd[..], &state.u[..], 0.0);
    let mut out_m = vec![0.0; m];
    let mut values = vec![0.0; model.jacobian_pattern().len()];
    let mut blocks = vec![0.0; 16 * nb];
    let mut terms = vec![0.0; 4 * nb];
    let mut forces = vec![0.0; n];
    let budget = budget / 8;
    let mut times = vec![
        (
            "constraints",
            time_per_call(budget, || model.constraints(black_box(q), t, &mut out_m)),
        ),
        (
            "jacobian",
            time_per_call(budget, || {
                model.jacobian_values(black_box(q), t, &mut values)
            }),
        ),
        (
            "gamma",
            time_per_call(budget, || model.gamma(black_box(q), qd, t, &mut out_m)),
        ),
        (
            "mass_blocks",
            time_per_call(budget, || model.mass_blocks(black_box(q), &mut blocks)),
        ),
        (
            "velocity_terms",
            time_per_call(budget, || {
                model.velocity_terms(black_box(q), qd, &mut terms)
            }),
        ),
        (
            "applied_forces",
            time_per_call(budget, || {
                model.applied_forces(black_box(q), qd, t, u, &mut forces)
            }),
        ),
    ];
    times.extend(time_solves(model, state, budget * 2));
    times
}

/// Times one model's `solve` (Eq. (3) given the applied forces at `state`) and `accelerations`
/// (the full evaluation), in about `budget` together.
fn time_solves(
    model: &dyn Model,
    state: &BenchState,
    budget: Duration,
) -> [(&'static str, f64); 2] {
    let layout = model.layout();
    let (n, m) = (layout.coordinates(), layout.constraints());
    let (q, qd, u) = (&state.q[..], &state.qd[..], &state.u[..]);
    let mut forces = vec![0.0; n];
    let mut qdd = vec![0.0; n];
    let mut lambda = vec![0.0; m];
    model.applied_forces(q, qd, 0.0, u, &mut forces);
    let applied = forces.clone();
    [
        (
            "solve",
            time_per_call(budget / 2, || {
                // a singular state only changes what is timed, never the report's validity
                black_box(model.accelerations(
                    black_box(q),
                    qd,
                    0.0,
                    &applied,
                    &mut qdd,
                    &mut lambda,
                ))
                .ok();
            }),
        ),
        (
            "accelerations",
            time_per_call(budget / 2, || {
                full_evaluation(model, state, &mut forces, &mut qdd, &mut lambda)
            }),
        ),
    ]
}

/// One evaluation `state → q̈, λ`: the applied forces, then the solve of Eq. (3).
fn full_evaluation(
    model: &dyn Model,
    state: &BenchState,
    forces: &mut [f64],
    qdd: &mut [f64],
    lambda: &mut [f64],
) {
    let (q, qd, u) = (black_box(&state.q[..]), &state.qd[..], &state.u[..]);
    model.applied_forces(q, qd, 0.0, u, forces);
    // a singular state only changes what is timed, never the report's validity
    black_box(model.accelerations(q, qd, 0.0, forces, qdd, lambda)).ok();
}

/// Times the generated derivative kernels of `kernels` at `state` (`generated::Derivatives`).
fn time_derivatives(
    kernels: &generated::Kernels,
    state: &BenchState,
    budget: Duration,
) -> Vec<DerivativeTiming> {
    let d = kernels.derivatives;
    let (q, qd, u) = (&state.q[..], &state.qd[..], &state.u[..]);
    let (n, m) = (kernels.coordinates, kernels.constraint_rows);
    let lambda: Vec<f64> = (0..m).map(|i| 1_000.0 * ((i % 5) as f64 - 2.0)).collect();
    let a: Vec<f64> = (0..n).map(|i| 0.1 * ((i % 3) as f64 - 1.0)).collect();
    let values = |p: &generated::Pattern| vec![0.0; p.rows.len()];
    let (mut f_q, mut f_qd) = (values(&d.applied_forces_q), values(&d.applied_forces_qd));
    let (mut v_q, mut v_qd) = (values(&d.velocity_terms_q), values(&d.velocity_terms_qd));
    let (mut g_q, mut g_qd) = (values(&d.gamma_q), values(&d.gamma_qd));
    let mut stiffness = values(&d.constraint_forces_q);
    let mut product = values(&d.jacobian_product_q);
    let mut mass = values(&d.mass_product_q);
    let budget = budget / 6;
    let times = [
        (
            "applied_forces_derivatives",
            time_per_call(budget, || {
                (d.applied_forces)(black_box(q), qd, u, &mut f_q, &mut f_qd)
            }),
        ),
        (
            "velocity_terms_derivatives",
            time_per_call(budget, || {
                (d.velocity_terms)(black_box(q), qd, &mut v_q, &mut v_qd)
            }),
        ),
        (
            "gamma_derivatives",
            time_per_call(budget, || (d.gamma)(black_box(q), qd, &mut g_q, &mut g_qd)),
        ),
        (
            "constraint_forces_derivative",
            time_per_call(budget, || {
                (d.constraint_forces)(black_box(q), &lambda, &mut stiffness)
            }),
        ),
        (
            "jacobian_product_derivative",
            time_per_call(budget, || {
                (d.jacobian_product)(black_box(q), &a, &mut product)
            }),
        ),
        (
            "mass_product_derivative",
            time_per_call(budget, || (d.mass_product)(black_box(q), &a, &mut mass)),
        ),
    ];
    times
        .into_iter()
        .map(|(kernel, generated_ns)| DerivativeTiming {
            kernel: kernel.to_string(),
            flops: kernels
                .op_counts
                .iter()
                .find(|c| c.kernel == kernel)
                .map_or(0, OpCount::flops),
            generated_ns,
        })
        .collect()
}

/// The time of one full evaluation (applied forces and accelerations) of `model` at the
/// coordinates `q` (the state of [`compare`]), ns per call, measured for about `budget`.
pub fn evaluation_ns(model: &dyn Model, q: &[f64], budget: Duration) -> f64 {
    let state = BenchState::new(model, q);
    let layout = model.layout();
    let (n, m) = (layout.coordinates(), layout.constraints());
    let (mut forces, mut qdd, mut lambda) = (vec![0.0; n], vec![0.0; n], vec![0.0; m]);
    time_per_call(budget, || {
        full_evaluation(model, &state, &mut forces, &mut qdd, &mut lambda)
    })
}

/// Times a scene's generated kernels against its reference model at the coordinates `q`, in
/// about `budget` in all, with the generator's operation counts; the reference alone when the
/// generated kernels cannot be used. The full evaluation's count is that of `applied_forces` plus
/// `accelerations`.
pub fn compare(models: &SceneModels, q: &[f64], budget: Duration) -> BenchReport {
    let conditions = Conditions::start();
    let reference = models.reference();
    let generated = models.generated().ok();
    let state = BenchState::new(reference, q);
    let flop_rate = flop_rate(budget / 10);
    let generated_times = generated.map(|g| (g, time_model(g, &state, budget * 2 / 10)));
    let derivatives = generated.map_or_else(Vec::new, |g| {
        time_derivatives(g.kernels(), &state, budget / 20)
    });
    let sparse_times = time_solves(models.reference_sparse(), &state, budget / 10);
    let reference_budget = if generated.is_some() { 6 } else { 8 };
    let reference_times = time_model(reference, &state, budget * reference_budget / 10);
    let kernels = reference_times
        .iter()
        .enumerate()
        .map(|(k, &(kernel, reference_ns))| {
            let reference_sparse_ns = sparse_times
                .iter()
                .find(|(name, _)| *name == kernel)
                .map(|&(_, ns)| ns);
            let Some((g, times)) = &generated_times else {
                return KernelTiming {
                    kernel: kernel.to_string(),
                    flops: None,
                    generated_ns: None,
                    reference_ns,
                    speedup: None,
                    reference_sparse_ns,
                    speedup_over_sparse: None,
                    limit_ns: None,
                    over_limit: None,
                };
            };
            let ops = g.kernels().op_counts;
            let count = |kernel: &str| {
                ops.iter()
                    .find(|c| c.kernel == kernel)
                    .map_or(0, OpCount::flops)
            };
            let flops = match kernel {
                "solve" => count("accelerations"),
                "accelerations" => count("applied_forces") + count("accelerations"),
                _ => count(kernel),
            };
            let generated_ns = times[k].1;
            let limit_ns = flops as f64 / flop_rate;
            KernelTiming {
                kernel: kernel.to_string(),
                flops: Some(flops),
                generated_ns: Some(generated_ns),
                reference_ns,
                speedup: Some(reference_ns / generated_ns),
                reference_sparse_ns,
                speedup_over_sparse: reference_sparse_ns.map(|ns| ns / generated_ns),
                limit_ns: Some(limit_ns),
                over_limit: Some(generated_ns / limit_ns),
            }
        })
        .collect();
    BenchReport {
        scene: reference.layout().scene.clone(),
        flop_rate,
        kernels,
        derivatives,
        conditions: conditions.finish(),
    }
}

/// `ns` with a unit that keeps it short: ns, µs or ms.
fn duration(ns: f64) -> String {
    match ns {
        ns if ns >= 1e6 => format!("{:.3} ms", ns / 1e6),
        ns if ns >= 1e3 => format!("{:.3} µs", ns / 1e3),
        ns => format!("{ns:.0} ns"),
    }
}

impl BenchReport {
    /// The full evaluation's timing (`accelerations`).
    fn full_evaluation(&self) -> Option<&KernelTiming> {
        self.kernels.iter().find(|k| k.kernel == "accelerations")
    }

    /// The report as markdown (`bench.md`): the table, the scalar rate and the targets, met or
    /// not, and the conditions.
    pub fn markdown(&self) -> String {
        let mut out = format!(
            "Kernels of `{}`, generated against the reference assembler (dense solve) and against \
             the generic sparse route: median ns per call over batches. {}\n\n\
             | kernel | flops | generated | reference | speedup | generic sparse | speedup over \
             generic sparse | × op-count limit |\n\
             |---|---|---|---|---|---|---|---|\n",
            self.scene,
            self.conditions.sentence()
        );
        let cell = |v: Option<String>| v.unwrap_or_else(|| "–".to_string());
        for k in &self.kernels {
            let name = match k.kernel.as_str() {
                "solve" => "solve (given Q)",
                "accelerations" => "state → q̈, λ",
                name => name,
            };
            out += &format!(
                "| {name} | {} | {} | {} | {} | {} | {} | {} |\n",
                cell(k.flops.map(|v| v.to_string())),
                cell(k.generated_ns.map(duration)),
                duration(k.reference_ns),
                cell(k.speedup.map(|v| format!("{v:.1}×"))),
                cell(k.reference_sparse_ns.map(duration)),
                cell(k.speedup_over_sparse.map(|v| format!("{v:.1}×"))),
                cell(k.over_limit.map(|v| format!("{v:.2}")))
            );
        }
        out +=
            "\nEach reference kernel computes its own quantity alone. The generic sparse route is \
                the reference's kernels with the generated solve's method done at run time: \
                per-body elimination, then the joint rows' Schur complement factored by a sparse \
                LU whose order and fill are analysed once; it shares the reference's other \
                kernels.";
        if let Some(over_sparse) = self.full_evaluation().and_then(|k| k.speedup_over_sparse) {
            out += &format!(
                " Against it the full evaluation is {over_sparse:.1}× faster: what code generation \
                 itself buys."
            );
        }
        out += &format!(
            " The op-count limit is a kernel's flops at this machine's scalar rate, {:.2} flops/ns \
             (independent mul-add chains).",
            self.flop_rate
        );
        let speedup = self.full_evaluation().and_then(|k| k.speedup);
        let worst = self
            .kernels
            .iter()
            .filter_map(|k| k.over_limit)
            .reduce(f64::max);
        match (speedup, worst) {
            (Some(speedup), Some(worst)) => {
                let met = |ok: bool| if ok { "met" } else { "**not met**" };
                out += &format!(
                    " Targets: the full evaluation at least {SPEEDUP_TARGET}× faster than the \
                     reference ({}: {speedup:.1}×); every kernel within {LIMIT_TARGET}× of its \
                     op-count limit ({}: at most {worst:.2}×).",
                    met(speedup >= SPEEDUP_TARGET),
                    met(worst <= LIMIT_TARGET)
                );
            }
            _ => out += " Without generated kernels the targets cannot be judged.",
        }
        out += "\n";
        if !self.derivatives.is_empty() {
            out += "\nThe generated derivative kernels (sparse Jacobians of the terms above; the \
                    reference takes differences instead):\n\n\
                    | kernel | flops | generated | × op-count limit |\n|---|---|---|---|\n";
            for k in &self.derivatives {
                let over_limit = match k.flops {
                    0 => "–".to_string(),
                    flops => format!("{:.2}", k.generated_ns * self.flop_rate / flops as f64),
                };
                out += &format!(
                    "| {} | {} | {} | {over_limit} |\n",
                    k.kernel,
                    k.flops,
                    duration(k.generated_ns),
                );
            }
        }
        out
    }
}

impl std::fmt::Display for BenchReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "{}: scalar rate {:.2} flops/ns (mul-add chains)",
            self.scene, self.flop_rate
        )?;
        writeln!(f, "{}", self.conditions.sentence())?;
        writeln!(
            f,
            "{:<15} {:>7} {:>12} {:>12} {:>9} {:>9} {:>9} {:>10} {:>9}",
            "kernel",
            "flops",
            "generated ns",
            "reference ns",
            "speedup",
            "sparse ns",
            "× sparse",
            "limit ns",
            "× limit"
        )?;
        let cell = |v: Option<String>| v.unwrap_or_else(|| "–".to_string());
        for k in &self.kernels {
            writeln!(
                f,
                "{:<15} {:>7} {:>12} {:>12.0} {:>9} {:>9} {:>9} {:>10} {:>9}",
                k.kernel,
                cell(k.flops.map(|v| v.to_string())),
                cell(k.generated_ns.map(|v| format!("{v:.0}"))),
                k.reference_ns,
                cell(k.speedup.map(|v| format!("{v:.1}"))),
                cell(k.reference_sparse_ns.map(|v| format!("{v:.0}"))),
                cell(k.speedup_over_sparse.map(|v| format!("{v:.1}"))),
                cell(k.limit_ns.map(|v| format!("{v:.0}"))),
                cell(k.over_limit.map(|v| format!("{v:.2}")))
            )?;
        }
        for k in &self.derivatives {
            writeln!(
                f,
                "{:<29} {:>7} {:>12.0}",
                k.kernel, k.flops, k.generated_ns
            )?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn report_covers_every_kernel_with_its_op_count() {
        let path = model_spec::find_scene("pendulum").expect("shipped");
        let scene = model_spec::Scene::load(&path).expect("valid");
        let models = SceneModels::of(&scene);
        let ops = models.generated().expect("compiled in").kernels().op_counts;
        let report = compare(
            &models,
            &scene.initial_coordinates(),
            Duration::from_millis(20),
        );
        let names: Vec<&str> = report.kernels.iter().map(|k| k.kernel.as_str()).collect();
        assert_eq!(
            names,
            [
                "constraints",
                "jacobian",
                "gamma",
                "mass_blocks",
                "velocity_terms",
                "applied_forces",
                "solve",
                "accelerations"
            ]
        );
        let flops = |k: &str| ops.iter().find(|c| c.kernel == k).map_or(0, OpCount::flops);
        assert_eq!(report.kernels[6].flops, Some(flops("accelerations")));
        assert_eq!(
            report.kernels[7].flops,
            Some(flops("applied_forces") + flops("accelerations"))
        );
        assert!(report
            .kernels
            .iter()
            .all(|k| k.generated_ns.is_some_and(|ns| ns > 0.0) && k.reference_ns > 0.0));
        // the generic sparse route where it differs from the reference: the solves
        for k in &report.kernels {
            let solves = k.kernel == "solve" || k.kernel == "accelerations";
            assert_eq!(k.reference_sparse_ns.is_some(), solves, "{k:?}");
            assert_eq!(k.speedup_over_sparse.is_some(), solves, "{k:?}");
        }
        assert!(report
            .markdown()
            .contains("what code generation itself buys"));
        assert!(report.flop_rate > 0.0);
        assert_eq!(report.derivatives.len(), 6);
        assert!(report.derivatives.iter().all(|k| k.generated_ns > 0.0));
    }

    /// A scene whose kernels are stale (a moved joint point) is timed on the reference alone.
    #[test]
    fn without_current_kernels_only_the_reference_is_timed() {
        let path = model_spec::find_scene("pendulum").expect("shipped");
        let mut scene = model_spec::Scene::load(&path).expect("valid");
        let model_spec::Primitive::Spherical { s_j, .. } = &mut scene.joints[0].primitives[0]
        else {
            panic!("the pendulum hangs from a spherical joint");
        };
        s_j.z += 0.01;
        let models = SceneModels::of(&scene);
        assert!(models.note().is_some());
        let report = compare(
            &models,
            &scene.initial_coordinates(),
            Duration::from_millis(20),
        );
        assert_eq!(report.kernels.len(), 8);
        assert!(report.derivatives.is_empty());
        assert!(report.kernels.iter().all(|k| k.generated_ns.is_none()
            && k.flops.is_none()
            && k.speedup_over_sparse.is_none()
            && k.reference_ns > 0.0));
        assert!(report.kernels[6..]
            .iter()
            .all(|k| k.reference_sparse_ns.is_some_and(|ns| ns > 0.0)));
        assert!(report.to_string().contains("–"));
    }
}
