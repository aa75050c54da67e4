//! Running the suite: each case on its scene's fastest model, with every integrator inside the
//! case's budget, against the tight solution where there is one.

use model_spec::{BodyRef, Scene};
use nalgebra::{Matrix6, Vector3};
use serde::Serialize;

use super::super::precision::Setting;
use super::super::{pose_errors, tracked_bodies, EvidenceError, PoseError, PoseRecorder};
use super::suite::{expectation, Expectation, StressCase, StressOptions};
use crate::conditions::Conditions;
use crate::output::failure_tag;
use runtime::integrate::{Method, StepSettings};
use runtime::model_choice::{GeneratedUnavailable, ModelKind, SceneModels};
use runtime::sim::{simulate, Budget, Experiment};
use runtime::state::world_point;
use runtime::Model;

/// One integrator on one case.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StressResult {
    /// Case name.
    pub case: &'static str,
    /// Integrator name.
    pub method: &'static str,
    /// Its setting.
    pub setting: Setting,
    /// What the method is expected to do.
    pub expected: Expectation,
    /// Whether it reached the end time.
    pub completed: bool,
    /// Whether it did what [`Self::expected`] says (completed or failed).
    pub as_expected: bool,
    /// The error it stopped with (names the time and the reason).
    pub failure: Option<String>,
    /// That error's kind, as summary.json's outcome names it (`non_finite`, `budget_exceeded`, …).
    pub failure_kind: Option<String>,
    /// Time reached, s.
    pub t_reached: f64,
    /// Wall time, s.
    pub wall_s: f64,
    /// Accepted steps.
    pub steps: usize,
    /// Right-hand-side evaluations.
    pub rhs_evaluations: usize,
    /// Smallest accepted step, s (`None` before the first).
    pub min_step: Option<f64>,
    /// Largest max-norm of the joint rows of Φ at step ends.
    pub max_constraint_residual: f64,
    /// Largest |pᵀp − 1| at step ends.
    pub max_norm_error: f64,
    /// Relative energy drift (of the largest kinetic energy) when conservative.
    pub energy_drift: Option<f64>,
    /// Cable slack/taut events located.
    pub state_events: usize,
    /// Whether a leg left its stroke.
    pub stroke_excursion: Option<bool>,
    /// Every output sample finite (nothing NaN written).
    pub finite_output: bool,
    /// Pose error against the tight solution, over the samples both reached.
    pub error: Option<PoseError>,
}

/// One case's results.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CaseReport {
    /// The case.
    pub case: StressCase,
    /// Model used.
    pub model: ModelKind,
    /// Why it is not the generated one, when it is not.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub model_note: Option<String>,
    /// Simulated time of each run, s.
    pub t_end: f64,
    /// Condition number of the 6×6 leg Jacobian at the initial pose (scenes with a hexapod).
    pub leg_jacobian_condition: Option<f64>,
    /// How the tight solution ended (`None`: completed).
    #[serde(rename = "reference_failure")]
    pub tight_failure: Option<String>,
    /// Per integrator.
    pub results: Vec<StressResult>,
}

/// The whole suite's report.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StressReport {
    /// The options.
    pub options: StressOptions,
    /// Per case.
    pub cases: Vec<CaseReport>,
    /// Where and under what load it was measured.
    pub conditions: Conditions,
}

/// The condition number (σ_max / σ_min) of the hexapod's 6×6 leg Jacobian at `q`: row `i` is
/// `[uᵢᵀ, (A bᵢ × uᵢ)ᵀ]` with `uᵢ` the unit leg direction (world) and `A bᵢ` the platform point
/// relative to the platform's centre of mass; it maps the platform's twist to the leg rates.
pub fn leg_jacobian_condition(scene: &Scene, q: &[f64]) -> Option<f64> {
    let h = scene.hexapod.as_ref()?;
    if h.base_points.len() != 6 {
        return None;
    }
    let platform = BodyRef::Body(h.platform);
    let centre = world_point(q, platform, &Vector3::zeros());
    let mut j = Matrix6::zeros();
    for (i, (a, b)) in h.base_points.iter().zip(&h.platform_points).enumerate() {
        let bw = world_point(q, platform, b);
        let u = (bw - world_point(q, h.base, a)).normalize();
        let m = (bw - centre).cross(&u);
        for k in 0..3 {
            j[(i, k)] = u[k];
            j[(i, 3 + k)] = m[k];
        }
    }
    let s = j.singular_values();
    Some(s.max() / s.min())
}

/// Runs `setting` on `experiment` (a fresh preparation of `case`; samples every 0.02 s, largest
/// step 0.1 s) within the case's budget; the result (without its error against the tight solution) and
/// the samples.
pub fn run_case(
    model: &dyn Model,
    scene: &Scene,
    case: &StressCase,
    mut experiment: Experiment<'_>,
    setting: Setting,
    options: &StressOptions,
) -> (StressResult, PoseRecorder) {
    let mut settings = setting.simulation(experiment.t_end, 0.02);
    settings.step.max_step = StepSettings::default().max_step;
    let (max_evaluations, max_wall_s) = case.budget(options, experiment.t_end);
    settings.budget = Budget {
        max_evaluations: Some(max_evaluations),
        max_wall_s: Some(max_wall_s),
    };
    let mut samples = PoseRecorder::default();
    let result = simulate(
        model,
        scene,
        &mut experiment.inputs,
        &experiment.start,
        &settings,
        &mut samples,
    );
    let (d, failure, failure_kind) = match &result {
        Ok(done) => (&done.diagnostics, None, None),
        Err(f) => (
            &f.last_good.diagnostics,
            Some(f.to_string()),
            Some(failure_tag(&f.error.kind())),
        ),
    };
    let finite_output = samples.q.iter().flatten().all(|v| v.is_finite());
    let expected = expectation(case.name, setting.method);
    (
        StressResult {
            case: case.name,
            method: setting.method.name(),
            setting,
            expected,
            completed: failure.is_none(),
            as_expected: expected.completes == failure.is_none(),
            failure,
            failure_kind,
            t_reached: d.t_final,
            wall_s: d.wall_time_s,
            steps: d.integrator.accepted,
            rhs_evaluations: d.integrator.rhs_evaluations,
            min_step: d
                .integrator
                .min_step
                .is_finite()
                .then_some(d.integrator.min_step),
            max_constraint_residual: d.max_constraint_residual,
            max_norm_error: d.max_norm_error,
            energy_drift: d.energy.map(|e| e.relative_drift),
            state_events: d.state_events.len(),
            stroke_excursion: d.stroke.map(|s| s.excursion),
            finite_output,
            error: None,
        },
        samples,
    )
}

/// The settings each integrator runs with.
pub fn settings(options: &StressOptions) -> Vec<Setting> {
    Method::ALL
        .iter()
        .map(|&m| match m {
            Method::Rk4 => Setting::rk4(options.rk4_step),
            m => Setting::tol(m, options.tol),
        })
        .collect()
}

/// What [`run_suite`] reports as it goes.
pub enum SuiteProgress<'a> {
    /// A case starts, on `model`; `note` says why that is not the generated one.
    Case {
        /// The case.
        case: &'a StressCase,
        /// The model it runs on.
        model: ModelKind,
        /// Why the generated kernels cannot be used, when they cannot.
        note: Option<&'a GeneratedUnavailable>,
    },
    /// An integrator finished the case.
    Result(&'a StressResult),
}

/// Runs the suite; `progress` hears of every case and result.
pub fn run_suite(
    options: &StressOptions,
    progress: &mut dyn FnMut(SuiteProgress<'_>),
) -> Result<StressReport, EvidenceError> {
    let suite = StressCase::suite();
    if let Some(unknown) = options
        .cases
        .iter()
        .find(|name| !suite.iter().any(|c| c.name == name.as_str()))
    {
        let names: Vec<&str> = suite.iter().map(|c| c.name).collect();
        return Err(EvidenceError::Options(format!(
            "no stress case {unknown:?} (cases: {})",
            names.join(", ")
        )));
    }
    let conditions = Conditions::start();
    let mut cases = Vec::new();
    for case in suite {
        if !options.cases.is_empty() && !options.cases.iter().any(|c| c == case.name) {
            continue;
        }
        cases.push(run_stress_case(case, options, progress)?);
    }
    Ok(StressReport {
        options: options.clone(),
        cases,
        conditions: conditions.finish(),
    })
}

/// Runs one case with every integrator, on its scene's fastest model ([`SceneModels::fastest`]:
/// the reference when the generated kernels are not compiled in or stale).
pub fn run_stress_case(
    case: StressCase,
    options: &StressOptions,
    progress: &mut dyn FnMut(SuiteProgress<'_>),
) -> Result<CaseReport, EvidenceError> {
    let scene = case.load()?;
    let models = SceneModels::of(&scene);
    let (model, kind) = models.fastest();
    progress(SuiteProgress::Case {
        case: &case,
        model: kind,
        note: models.note(),
    });
    let tight = if case.tight_solution {
        let setting = Setting::tol(Method::Radau5, options.tight_tol);
        let experiment = case.prepare(model, &scene, options)?;
        Some(run_case(model, &scene, &case, experiment, setting, options))
    } else {
        None
    };
    let bodies = tracked_bodies(&scene);
    let mut results = Vec::new();
    for setting in settings(options) {
        let experiment = case.prepare(model, &scene, options)?;
        let (mut result, samples) = run_case(model, &scene, &case, experiment, setting, options);
        if let Some((r, tight_samples)) = &tight {
            if r.completed {
                result.error = Some(pose_errors(&samples, tight_samples, &bodies));
            }
        }
        progress(SuiteProgress::Result(&result));
        results.push(result);
    }
    Ok(CaseReport {
        t_end: case.t_end(&scene, options)?,
        leg_jacobian_condition: leg_jacobian_condition(&scene, &scene.initial_coordinates()),
        case,
        model: kind,
        model_note: models.note().map(ToString::to_string),
        tight_failure: tight.and_then(|(r, _)| r.failure),
        results,
    })
}
