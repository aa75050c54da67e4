//! The stress suite (`stewart stress`): stiff and extreme variants of fast-cabin (scene files in
//! `model-spec/scenes/stress/`, compiled by `generated` like the shipped scenes), each
//! run with every integrator inside a [`Budget`] of evaluations and wall time and the step-size
//! floor of [`StepSettings::min_step`], so that a method that cannot cope ends with a located error
//! (time and reason) and finite output instead of hanging.
//!
//! The cases with the wind and the controller (`stiff-servo`, `long`, `storm`) are runs of
//! fast-cabin itself, simulated with [`runtime::sim::prepare_experiment`] as `stewart run` does, except that a leg
//! leaving its stroke is reported, not a stop.
//!
//! Each result reports: completed or the error, the time reached, wall time, steps, the smallest
//! step, max ‖Φ‖ (joint rows), max |pᵀp − 1|, the energy drift where the run is conservative, the
//! cables' slack/taut events, whether a leg left its stroke, and the pose error against a
//! reference solution (Radau IIA at a tight tolerance) where that completed.

use model_spec::{BodyRef, Scene};
use nalgebra::{Matrix6, Vector3};
use serde::Serialize;

use super::precision::Setting;
use super::{pose_errors, prepare_case, tracked_bodies, EvidenceError, PoseError, PoseRecorder};
use runtime::integrate::{Method, StepSettings};
use runtime::model_choice::{GeneratedUnavailable, ModelKind, SceneModels};
use runtime::sim::Experiment;
use runtime::sim::{simulate, Budget};
use runtime::state::world_point;
use runtime::Model;

/// How long a case simulates.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CaseTime {
    /// The suite's window, [`StressOptions::t_end`].
    Window,
    /// The whole run, to the `t_end` its scene file gives.
    WholeRun,
    /// This many seconds.
    Seconds(f64),
}

/// One case of the suite.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StressCase {
    /// Case name.
    pub name: &'static str,
    /// Scene name or path (`stress/stiff-cables`, `conservative`).
    pub scene: String,
    /// The scene's run (its wind and controller included).
    pub run: &'static str,
    /// Give the base the kick of [`super::kick_base`] at the start.
    pub kick: bool,
    /// How long it simulates.
    pub time: CaseTime,
    /// Wall-time budget per run, s, for a case that needs more than the suite's
    /// ([`StressOptions::max_wall_s`]); its evaluation budget then grows with its simulated time.
    pub max_wall_s: Option<f64>,
    /// Whether the case is judged against a reference solution (`false` when one would cost more
    /// than the case itself).
    pub reference: bool,
    /// What the case stresses.
    pub purpose: &'static str,
}

/// What each integrator is expected to do on a case (written next to its result).
pub fn expectation(case: &str, method: Method) -> &'static str {
    match (case, method) {
        ("stiff-cables", Method::Rk4) => {
            "fails: h = 0.01 s is far beyond the stability limit of ~200 Hz modes (h ω ≲ 2.8)"
        }
        ("stiff-cables", Method::Dopri5 | Method::Adams) => {
            "completes only with steps held to ~1 ms by stability (or runs out of budget)"
        }
        ("stiff-cables", Method::Radau5) => {
            "completes with steps set by the slow motion (L-stable)"
        }
        ("stiff-servo", Method::Rk4) => {
            "fails: h = 0.005 s (the period) is beyond the stability limit of the servo's damping \
             (~3 000 /s: h ≲ 1 ms)"
        }
        ("stiff-servo", Method::Dopri5 | Method::Adams) => {
            "completes with steps held below ~1 ms by stability, not accuracy"
        }
        ("stiff-servo", Method::Radau5) => {
            "completes with steps up to the controller's 5 ms period (L-stable)"
        }
        ("light-legs", _) => {
            "completes like fast-cabin: a light part's own freedom is its spin about the leg (no \
             stiffness on it), so the scaling shows in the conditioning of the solve, not in the steps"
        }
        ("near-singular", _) => "completes; large leg forces, constraint Jacobian itself regular",
        ("storm" | "long", Method::Adams) => {
            "completes; restarted at every controller event (two per period), it runs on its starter \
             (DOPRI5) nearly all the time"
        }
        ("long", _) => {
            "completes; ‖Φ‖ and |pᵀp − 1| stay at round-off over the hour (the constraints are \
             enforced at every step, so nothing drifts)"
        }
        ("storm", _) => {
            "completes through the cables' slack/taut events; legs leave their stroke (reported)"
        }
        ("conservative", Method::Rk4) => "completes; energy drift of order h⁴",
        ("conservative", Method::Radau5) => {
            "completes; the largest energy drift of the four (L-stable: it damps what it does not \
             resolve)"
        }
        ("conservative", _) => {
            "completes; energy drift above the tolerance (a local error control does not bound \
             the global drift) but far below 1e-4"
        }
        _ => "completes",
    }
}

impl StressCase {
    /// The suite: stiff-cables, stiff-servo, light-legs, near-singular, long, storm, conservative.
    pub fn suite() -> Vec<StressCase> {
        let case = |name, scene: &str, run, kick, purpose| StressCase {
            name,
            scene: scene.to_string(),
            run,
            kick,
            time: CaseTime::Window,
            max_wall_s: None,
            reference: true,
            purpose,
        };
        vec![
            // no kick: any initial velocity, once projected onto the constraints, moves the base
            // and sets the fast cable modes ringing, which every accurate method must resolve.
            // From the static equilibrium the stiff modes are present but not excited: an explicit
            // method's step is held by stability, an L-stable method's is not.
            case(
                "stiff-cables",
                "stress/stiff-cables",
                "held",
                false,
                "cable stiffness ×10⁶: base modes in the 100 Hz range, started at rest in equilibrium",
            ),
            case(
                "stiff-servo",
                "fast-cabin",
                "stiff-servo",
                false,
                "wind, PD gains ×100 at T = 0.005 s (at 0.02 s these gains make the sampled loop \
                 diverge within 0.6 s)",
            ),
            case(
                "light-legs",
                "stress/light-legs",
                "held",
                true,
                "lower legs of 0.02 kg, inertias ×10⁻³: mass matrix over ~10⁹",
            ),
            case(
                "near-singular",
                "stress/near-singular",
                "held",
                true,
                "platform pairs at a 44.5° half-angle, 0.5° from the architecture singularity",
            ),
            StressCase {
                time: CaseTime::WholeRun,
                max_wall_s: Some(300.0),
                reference: false,
                ..case(
                    "long",
                    "fast-cabin",
                    "long",
                    false,
                    "wind-fast for one simulated hour (`wind` itself diverges at 57 s): drift of \
                     ‖Φ‖ and |pᵀp − 1|",
                )
            },
            StressCase {
                time: CaseTime::Seconds(20.0),
                ..case(
                    "storm",
                    "fast-cabin",
                    "storm",
                    false,
                    "wind-fast with twenty times the wind: slack cables, stroke limits reached \
                     (ten times leaves every cable taut for 200 s)",
                )
            },
            case(
                "conservative",
                "conservative",
                "kick",
                false,
                "no damping, no wind, legs locked, a kick: energy drift",
            ),
        ]
    }

    /// The case's scene.
    pub fn load(&self) -> Result<Scene, EvidenceError> {
        let path = model_spec::find_scene(&self.scene)
            .map_err(|e| EvidenceError::Options(e.to_string()))?;
        Scene::load(&path).map_err(|e| EvidenceError::Options(e.to_string()))
    }

    /// Simulated time of the case on its scene, s.
    pub fn t_end(&self, scene: &Scene, options: &StressOptions) -> Result<f64, EvidenceError> {
        Ok(match self.time {
            CaseTime::Window => options.t_end,
            CaseTime::WholeRun => scene.run(self.run)?.t_end,
            CaseTime::Seconds(t) => t,
        })
    }

    /// The case's budget per run when it simulates `t_end` (s): (evaluations, wall time in s).
    pub fn budget(&self, options: &StressOptions, t_end: f64) -> (usize, f64) {
        match self.max_wall_s {
            Some(wall) => {
                let ratio = (t_end / options.t_end).max(1.0);
                ((options.max_evaluations as f64 * ratio) as usize, wall)
            }
            None => (options.max_evaluations, options.max_wall_s),
        }
    }

    /// The case's run for `model`, prepared afresh (its controller keeps state).
    pub fn prepare<'m>(
        &self,
        model: &'m dyn Model,
        scene: &Scene,
        options: &StressOptions,
    ) -> Result<Experiment<'m>, EvidenceError> {
        let t_end = self.t_end(scene, options)?;
        prepare_case(model, scene, self.run, Some(t_end), self.kick)
    }
}

/// How the suite runs.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StressOptions {
    /// Simulated time per run, s. Default 2 s.
    pub t_end: f64,
    /// Tolerance of the adaptive methods (rtol = atol). Default 1e-8.
    pub tol: f64,
    /// RK4's step, s. Default 0.01 s.
    pub rk4_step: f64,
    /// Budget of right-hand-side evaluations per run. Default 200 000.
    pub max_evaluations: usize,
    /// Budget of wall time per run, s. Default 20 s.
    pub max_wall_s: f64,
    /// Tolerance of the reference solution (Radau IIA). Default 1e-10.
    pub reference_tol: f64,
    /// Only these cases (all when empty).
    pub cases: Vec<String>,
}

impl Default for StressOptions {
    fn default() -> Self {
        StressOptions {
            t_end: 2.0,
            tol: 1e-8,
            rk4_step: 0.01,
            max_evaluations: 200_000,
            max_wall_s: 20.0,
            reference_tol: 1e-10,
            cases: Vec::new(),
        }
    }
}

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
    pub expected: &'static str,
    /// Whether it reached the end time.
    pub completed: bool,
    /// The error it stopped with (names the time and the reason).
    pub failure: Option<String>,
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
    /// Pose error against the reference solution, over the samples both reached.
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
    /// How the reference solution ended (`None`: completed).
    pub reference_failure: Option<String>,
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
/// step 0.1 s) within the case's budget; the result (without its error against the reference) and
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
    let (d, failure) = match &result {
        Ok(done) => (&done.diagnostics, None),
        Err(f) => (&f.last_good.diagnostics, Some(f.to_string())),
    };
    let finite_output = samples.q.iter().flatten().all(|v| v.is_finite());
    (
        StressResult {
            case: case.name,
            method: setting.method.name(),
            setting,
            expected: expectation(case.name, setting.method),
            completed: failure.is_none(),
            failure,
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
    let reference = if case.reference {
        let setting = Setting::tol(Method::Radau5, options.reference_tol);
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
        if let Some((r, reference_samples)) = &reference {
            if r.completed {
                result.error = Some(pose_errors(&samples, reference_samples, &bodies));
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
        reference_failure: reference.and_then(|(r, _)| r.failure),
        results,
    })
}

/// `text` as the content of a markdown table cell (its `|` escaped).
fn table_cell(text: &str) -> String {
    text.replace('|', "\\|")
}

impl StressReport {
    /// The markdown table, one row per case and integrator.
    pub fn markdown(&self) -> String {
        let o = &self.options;
        let mut out = format!(
            "Each run to t = {} s unless its case sets a time: RK4 at h = {} s, the adaptive \
             methods at rtol = atol = {:e}, partitioning (the paper's constraint handling); budget \
             {} evaluations and {} s of wall time per run unless the case sets more; error against \
             Radau IIA at {:e} (max over the samples of the base and platform position error).\n\n",
            o.t_end, o.rk4_step, o.tol, o.max_evaluations, o.max_wall_s, o.reference_tol
        );
        out.push_str(
            "| case | method | expected | outcome | t reached (s) | wall (s) | steps | smallest step (s) | max ‖Φ‖ | max \\|pᵀp−1\\| | energy drift | cable events | left stroke | error vs ref (m) |\n\
             |---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
        );
        for c in &self.cases {
            for r in &c.results {
                let outcome = match &r.failure {
                    None => "completed".to_string(),
                    Some(f) => format!("failed: {}", table_cell(f)),
                };
                let opt = |v: Option<f64>| v.map_or("–".to_string(), |v| format!("{v:.1e}"));
                out.push_str(&format!(
                    "| {} | {} | {} | {} | {:.3} | {:.2} | {} | {} | {:.1e} | {:.1e} | {} | {} | {} | {} |\n",
                    c.case.name,
                    r.method,
                    table_cell(r.expected),
                    outcome,
                    r.t_reached,
                    r.wall_s,
                    r.steps,
                    opt(r.min_step),
                    r.max_constraint_residual,
                    r.max_norm_error,
                    opt(r.energy_drift),
                    r.state_events,
                    r.stroke_excursion
                        .map_or("–", |left| if left { "yes" } else { "no" }),
                    opt(r.error.filter(|e| e.samples > 0).map(|e| e.position)),
                ));
            }
        }
        out.push('\n');
        for c in &self.cases {
            let (evaluations, wall) = c.case.budget(o, c.t_end);
            if let Some(note) = &c.model_note {
                out.push_str(&format!("- {}: {note}\n", c.case.name));
            }
            out.push_str(&format!(
                "- {} ({}, run `{}`, {} model, to t = {} s, budget {} evaluations and {} s): {}",
                c.case.name,
                c.case.scene,
                c.case.run,
                c.model.name(),
                c.t_end,
                evaluations,
                wall,
                c.case.purpose
            ));
            if let Some(k) = c.leg_jacobian_condition {
                out.push_str(&format!(
                    "; condition number of the 6×6 leg Jacobian at the start {k:.1}"
                ));
            }
            match (&c.reference_failure, c.case.reference) {
                (Some(f), _) => out.push_str(&format!("; the reference run failed: {f}")),
                (None, false) => {
                    out.push_str("; no reference solution (it would cost more than the case)")
                }
                (None, true) => {}
            }
            out.push('\n');
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use runtime::sim::SimulationError;

    fn case(name: &str) -> StressCase {
        StressCase::suite()
            .into_iter()
            .find(|c| c.name == name)
            .expect("a case")
    }

    /// RK4 at h = 0.01 s on stiff-cables (h ω ≫ 2.8) stops with a step error before 0.5 s, and
    /// every sample written to the trajectory CSV is a finite number.
    #[test]
    fn rk4_with_a_large_step_fails_cleanly_on_stiff_cables() {
        let case = case("stiff-cables");
        let scene = case.load().expect("scene");
        let models = SceneModels::of(&scene);
        let model = models.reference();
        let mut prepared = case
            .prepare(model, &scene, &StressOptions::default())
            .expect("run");
        let mut settings = Setting::rk4(0.01).simulation(0.5, 0.01);
        settings.step.max_step = 0.1;
        let mut csv = crate::output::TrajectoryCsv::new(Vec::new(), &scene).expect("csv");
        let failure = simulate(
            model,
            &scene,
            &mut prepared.inputs,
            &prepared.start,
            &settings,
            &mut csv,
        )
        .expect_err("RK4 is unstable here");
        eprintln!("{failure}");
        let SimulationError::Step { t, .. } = failure.error else {
            panic!("a step error: {failure}");
        };
        assert!(t < 0.5, "{t}");
        let text = String::from_utf8(csv.into_inner()).expect("utf-8");
        for row in text.lines().skip(1) {
            for field in row.split(',') {
                let v: f64 = field.parse().expect("a number");
                assert!(v.is_finite(), "{row}");
            }
        }
        assert!(failure.last_good.state.q.iter().all(|v| v.is_finite()));
    }

    /// Radau IIA completes stiff-cables over 0.2 s with steps far above the explicit stability
    /// limit (~1 ms) and keeps the constraints to 1e-9.
    #[test]
    fn radau_completes_stiff_cables_on_a_short_window() {
        let case = case("stiff-cables");
        let scene = case.load().expect("scene");
        let models = SceneModels::of(&scene);
        let model = models.reference();
        let options = StressOptions {
            t_end: 0.2,
            tol: 1e-6,
            ..StressOptions::default()
        };
        let prepared = case.prepare(model, &scene, &options).expect("run");
        let (result, samples) = run_case(
            model,
            &scene,
            &case,
            prepared,
            Setting::tol(Method::Radau5, options.tol),
            &options,
        );
        eprintln!("{result:?}");
        assert!(result.completed, "{:?}", result.failure);
        assert!(result.steps < 100, "{} steps", result.steps);
        assert!(result.max_constraint_residual < 1e-9);
        assert!(result.finite_output && samples.times.len() == 11);
    }

    /// A budget of 50 evaluations stops a run cleanly with the budget's message.
    #[test]
    fn an_exceeded_budget_is_a_clean_error() {
        let case = case("conservative");
        let scene = case.load().expect("scene");
        let models = SceneModels::of(&scene);
        let model = models.reference();
        let options = StressOptions {
            max_evaluations: 50,
            ..StressOptions::default()
        };
        let prepared = case.prepare(model, &scene, &options).expect("run");
        let (result, _) = run_case(
            model,
            &scene,
            &case,
            prepared,
            Setting::tol(Method::Dopri5, 1e-8),
            &options,
        );
        let failure = result.failure.expect("stopped");
        assert!(
            failure.contains("budget exceeded: more than 50 evaluations"),
            "{failure}"
        );
        assert!(result.t_reached < options.t_end && result.finite_output);
    }

    /// Runs `method` on a case of fast-cabin (generated model when compiled in) over `t_end`.
    fn fast_cabin_case(name: &str, setting: Setting, t_end: f64) -> StressResult {
        let case = StressCase {
            time: CaseTime::Seconds(t_end),
            ..case(name)
        };
        let scene = case.load().expect("scene");
        let models = SceneModels::of(&scene);
        let (model, _) = models.fastest();
        let options = StressOptions::default();
        let prepared = case.prepare(model, &scene, &options).expect("run");
        let (result, _) = run_case(model, &scene, &case, prepared, setting, &options);
        eprintln!("{result:?}");
        result
    }

    /// With the PD gains ×100 the servo is stiff: RK4 at the 5 ms period blows up (cleanly, with
    /// finite output), Radau IIA runs with steps near the period and DOPRI5's steps stay below
    /// 1 ms.
    #[test]
    fn stiff_servo_holds_the_explicit_methods_steps_but_not_radaus() {
        let rk4 = fast_cabin_case("stiff-servo", Setting::rk4(0.01), 0.2);
        assert!(!rk4.completed && rk4.finite_output, "{:?}", rk4.failure);
        let radau = fast_cabin_case("stiff-servo", Setting::tol(Method::Radau5, 1e-6), 0.2);
        assert!(radau.completed, "{:?}", radau.failure);
        assert!(radau.steps < 100, "{} steps", radau.steps);
        let dopri = fast_cabin_case("stiff-servo", Setting::tol(Method::Dopri5, 1e-6), 0.2);
        assert!(
            dopri.completed && dopri.steps > 2 * radau.steps,
            "{}",
            dopri.steps
        );
    }

    /// Ten times the wind: the run completes through cable events and reports legs outside their
    /// stroke instead of stopping.
    #[test]
    fn storm_completes_through_slack_cables_and_reports_the_stroke() {
        let result = fast_cabin_case("storm", Setting::tol(Method::Dopri5, 1e-6), 10.0);
        assert!(result.completed, "{:?}", result.failure);
        assert!(result.state_events > 0);
        assert_eq!(result.stroke_excursion, Some(true));
    }

    /// Every row of the table has its 14 columns, whatever the texts in it (an expectation
    /// quoting |pᵀp − 1| included).
    #[test]
    fn every_table_row_has_all_its_cells() {
        let options = StressOptions {
            t_end: 0.1,
            cases: vec!["conservative".to_string()],
            ..StressOptions::default()
        };
        let mut report = run_suite(&options, &mut |_| {}).expect("suite");
        for result in &mut report.cases[0].results {
            result.expected = expectation("long", Method::Rk4);
            result.failure = Some("a | b".to_string());
        }
        let text = report.markdown();
        let rows: Vec<&str> = text
            .lines()
            .filter(|l| l.starts_with("| conservative"))
            .collect();
        assert_eq!(rows.len(), 4);
        for row in rows {
            let cells = row.replace("\\|", "").matches('|').count() - 1;
            assert_eq!(cells, 14, "{row}");
        }
    }

    #[test]
    fn an_unknown_case_is_named_with_the_known_ones() {
        let options = StressOptions {
            cases: vec!["conservative".to_string(), "stiff-cable".to_string()],
            ..StressOptions::default()
        };
        let message = run_suite(&options, &mut |_| {})
            .expect_err("unknown")
            .to_string();
        assert!(
            message.contains("\"stiff-cable\"") && message.contains("stiff-cables, stiff-servo"),
            "{message}"
        );
    }

    /// A case whose scene file was edited without a rebuild (fast-cabin with its first platform
    /// point turned by 1°, its name kept) runs on the reference model, says why as it starts,
    /// and its report and table keep the note.
    #[test]
    fn a_case_on_a_scene_with_stale_kernels_runs_on_the_reference_with_the_note() {
        let shipped = model_spec::find_scene("fast-cabin").expect("shipped");
        let text = std::fs::read_to_string(shipped).expect("read fast-cabin.toml");
        let edited = text.replace(
            "platform_angles_deg = [-45, 45, 75, 165, 195, 285]",
            "platform_angles_deg = [-44, 45, 75, 165, 195, 285]",
        );
        assert_ne!(edited, text);
        let dir = std::env::temp_dir().join(format!("stewart-stale-stress-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("folder");
        let path = dir.join("fast-cabin.toml");
        std::fs::write(&path, edited).expect("write the edited scene");
        let case = StressCase {
            scene: path.to_string_lossy().into_owned(),
            run: "held",
            kick: true,
            time: CaseTime::Seconds(0.02),
            reference: false,
            ..case("light-legs")
        };
        let options = StressOptions::default();
        let mut started = Vec::new();
        let report = run_stress_case(case, &options, &mut |progress| {
            if let SuiteProgress::Case { model, note, .. } = progress {
                started.push((model, note.map(ToString::to_string)));
            }
        })
        .expect("the case runs");
        let _ = std::fs::remove_dir_all(&dir);
        assert_eq!(report.model, ModelKind::Reference);
        let note = report.model_note.clone().expect("a note");
        assert!(
            note.contains("another version") && note.contains("cargo build --release"),
            "{note}"
        );
        assert_eq!(started, [(ModelKind::Reference, Some(note.clone()))]);
        assert!(report.results.iter().all(|r| r.completed), "{report:?}");
        let table = StressReport {
            options,
            cases: vec![report],
        }
        .markdown();
        assert!(table.contains(&note), "{table}");
    }

    #[test]
    fn near_singular_leg_jacobian_is_worse_conditioned_than_fast_cabin() {
        let near = case("near-singular").load().expect("scene");
        let fast =
            Scene::load(&model_spec::find_scene("fast-cabin").expect("shipped")).expect("valid");
        let k_near = leg_jacobian_condition(&near, &near.initial_coordinates()).expect("hexapod");
        let k_fast = leg_jacobian_condition(&fast, &fast.initial_coordinates()).expect("hexapod");
        eprintln!("condition: near-singular {k_near:.1}, fast-cabin {k_fast:.1}");
        assert!(k_near > 10.0 * k_fast, "{k_near} vs {k_fast}");
    }
}
