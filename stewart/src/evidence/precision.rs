//! Work–precision data of a scene's run (`stewart precision`), after Hairer and Wanner's diagrams:
//! for each integrator, a ladder of tolerances (or steps for RK4) and both models, the error at a
//! grid of output times against the median wall time of repeated runs.
//!
//! The tight solution the errors are taken against comes from one method at a tight tolerance
//! ([`PrecisionOptions::tight`]) on the generated model when the scene is compiled in (else the
//! reference model), and is confirmed by a second, different method
//! ([`PrecisionOptions::confirmation`]); their difference is reported as the floor below which
//! errors mean nothing. The error of a run is the largest, over the output times (after t0) and
//! the tracked bodies ([`super::tracked_bodies`]), of the position error (m) and of the rotation
//! angle between the run's and the tight solution's attitude (rad). (The JSON keeps its key
//! `reference` for the tight solution; "reference" in the code is the reference assembler.)

use model_spec::Scene;
use serde::Serialize;

use super::{
    median, pose_errors, prepare_case, tracked_bodies, EvidenceError, PoseError, PoseRecorder,
};
use crate::conditions::Conditions;
use runtime::constraints::ConstraintHandling;
use runtime::integrate::{Method, StepSettings};
use runtime::model_choice::{ModelKind, SceneModels};
use runtime::sim::{simulate, Budget, Experiment, SimulationSettings};
use runtime::Model;

/// Largest step of the adaptive methods in the work–precision runs, s.
pub const MAX_STEP: f64 = 1.0;

/// The position error the summary compares the methods at, m: per method the cheapest setting
/// whose error is at most this ([`PrecisionReport::summary`]).
pub const SUMMARY_ERROR: f64 = 2e-8;

/// One integrator setting: a tolerance of an adaptive method or a step of RK4.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Setting {
    /// Integrator.
    pub method: Method,
    /// rtol = atol of an adaptive method.
    pub tol: Option<f64>,
    /// Fixed step of RK4, s.
    pub step: Option<f64>,
}

impl Setting {
    /// An adaptive method at rtol = atol = `tol`.
    pub fn tol(method: Method, tol: f64) -> Self {
        Setting {
            method,
            tol: Some(tol),
            step: None,
        }
    }

    /// RK4 at the fixed step `h` (s).
    pub fn rk4(h: f64) -> Self {
        Setting {
            method: Method::Rk4,
            tol: None,
            step: Some(h),
        }
    }

    /// `tol 1e-6` or `h 0.01`.
    pub fn label(&self) -> String {
        match (self.tol, self.step) {
            (Some(tol), _) => format!("tol {tol:e}"),
            (_, Some(h)) => format!("h {h}"),
            _ => String::new(),
        }
    }

    /// The simulation settings of this setting up to `t_end`, sampling every `interval`, with
    /// [`MAX_STEP`] as the largest step (the default 0.1 s would cap the loose tolerances' steps
    /// and flatten the diagram; the samples come from the dense output).
    pub fn simulation(&self, t_end: f64, interval: f64) -> SimulationSettings {
        let mut step = StepSettings {
            max_step: MAX_STEP,
            ..StepSettings::default()
        };
        if let Some(tol) = self.tol {
            step.rtol = tol;
            step.atol = tol;
        }
        if let Some(h) = self.step {
            step.fixed_step = Some(h);
            step.max_step = step.max_step.max(h);
        }
        SimulationSettings {
            method: self.method,
            step,
            handling: ConstraintHandling::Partitioning,
            t_end,
            output_interval: interval,
            ..SimulationSettings::default()
        }
    }
}

/// What `stewart precision` does.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PrecisionOptions {
    /// The scene's run (default: `held`), its wind and controller included ([`prepare_case`]).
    pub run: String,
    /// Give the body `base` the kick of [`super::kick_base`] (for a run in which nothing moves).
    /// Default true.
    pub kick: bool,
    /// End time of the generated model's runs, s. Default 10 s.
    pub t_end: f64,
    /// End time of the reference model's runs, s (about 130× slower per evaluation). Default 1 s.
    pub reference_model_t_end: f64,
    /// Interval of the output times the error is taken at, s. Default 0.1 s.
    pub interval: f64,
    /// The generated model's ladder.
    pub generated: Vec<Setting>,
    /// The reference model's (shorter) ladder.
    pub reference_model: Vec<Setting>,
    /// Runs per setting; the wall time is their median. Default 3 (1 for the reference model).
    pub repeats: usize,
    /// Runs per setting of the reference model. Default 1.
    pub reference_model_repeats: usize,
    /// The method and tolerance of the tight solution. Default DOPRI5 at 1e-12.
    #[serde(rename = "reference")]
    pub tight: Setting,
    /// The second method that confirms it. Default Radau IIA at 1e-11.
    pub confirmation: Setting,
    /// Wall-time budget of one run, s (a run over it stops and is reported failed). Default 60 s.
    pub max_wall_s: f64,
}

impl PrecisionOptions {
    /// The default ladders: adaptive methods at 1e-3 … 1e-10 (1e-4 … 1e-8 for the reference model),
    /// RK4 at 0.05 … 0.002 s (0.02 and 0.005 s for the reference model).
    pub fn standard() -> Self {
        let adaptive = [Method::Dopri5, Method::Adams, Method::Radau5];
        let ladder = |tols: &[f64], steps: &[f64]| {
            let mut v: Vec<Setting> = steps.iter().map(|&h| Setting::rk4(h)).collect();
            for m in adaptive {
                v.extend(tols.iter().map(|&t| Setting::tol(m, t)));
            }
            v
        };
        PrecisionOptions {
            run: "held".to_string(),
            kick: true,
            t_end: 10.0,
            reference_model_t_end: 1.0,
            interval: 0.1,
            generated: ladder(
                &[1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10],
                &[0.05, 0.02, 0.01, 0.005, 0.002],
            ),
            reference_model: ladder(&[1e-4, 1e-6, 1e-8], &[0.02, 0.005]),
            repeats: 3,
            reference_model_repeats: 1,
            tight: Setting::tol(Method::Dopri5, 1e-12),
            confirmation: Setting::tol(Method::Radau5, 1e-11),
            max_wall_s: 60.0,
        }
    }
}

/// One point of the diagram.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PrecisionPoint {
    /// `generated` or `reference`.
    pub model: ModelKind,
    /// Integrator name.
    pub method: &'static str,
    /// The setting.
    pub setting: Setting,
    /// End time of the run, s.
    pub t_end: f64,
    /// Median wall time of the repeats, s.
    pub wall_s: f64,
    /// Accepted steps.
    pub steps: usize,
    /// Right-hand-side evaluations.
    pub rhs_evaluations: usize,
    /// Errors against the tight solution (`None` when the run failed).
    pub error: Option<PoseError>,
    /// The failure, when the run stopped early.
    pub failure: Option<String>,
}

/// The tight solution and its confirmation.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TightSolution {
    /// Model it was computed with.
    pub model: ModelKind,
    /// Method and tolerance.
    pub setting: Setting,
    /// Its wall time, s.
    pub wall_s: f64,
    /// Accepted steps.
    pub steps: usize,
    /// The confirming method and tolerance.
    pub confirmation: Setting,
    /// The difference between the two (the floor of the diagram).
    pub agreement: PoseError,
}

/// What `stewart precision` measured.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PrecisionReport {
    /// Scene name.
    pub scene: String,
    /// The options.
    pub options: PrecisionOptions,
    /// Names of the bodies the error is taken over.
    pub bodies: Vec<String>,
    /// The tight solution.
    #[serde(rename = "reference")]
    pub tight: TightSolution,
    /// The points, generated model first.
    pub points: Vec<PrecisionPoint>,
    /// Where and under what load it was measured.
    pub conditions: Conditions,
}

/// A model's ladder: kind, the model when available, settings, end time (s), repeats.
type Ladder<'a> = (ModelKind, Option<&'a dyn Model>, &'a [Setting], f64, usize);

/// One run of `setting`: its samples, or the failure; with its statistics.
struct Outcome {
    samples: PoseRecorder,
    wall_s: f64,
    steps: usize,
    rhs_evaluations: usize,
    failure: Option<String>,
}

/// Runs `experiment` with `settings` and at most `max_wall_s` of wall time.
fn run_once(
    model: &dyn Model,
    scene: &Scene,
    mut experiment: Experiment<'_>,
    settings: &SimulationSettings,
    max_wall_s: f64,
) -> Outcome {
    let settings = SimulationSettings {
        budget: Budget {
            max_evaluations: None,
            max_wall_s: Some(max_wall_s),
        },
        ..*settings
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
    let (diagnostics, failure) = match &result {
        Ok(done) => (&done.diagnostics, None),
        Err(f) => (&f.last_good.diagnostics, Some(f.to_string())),
    };
    Outcome {
        wall_s: diagnostics.wall_time_s,
        steps: diagnostics.integrator.accepted,
        rhs_evaluations: diagnostics.integrator.rhs_evaluations,
        samples,
        failure,
    }
}

/// Measures the work–precision data of `scene` on its `models` with `options` (the generated
/// model's ladder only when its kernels can be used); `progress` hears of every point.
pub fn measure(
    scene: &Scene,
    models: &SceneModels,
    options: &PrecisionOptions,
    progress: &mut dyn FnMut(&PrecisionPoint),
) -> Result<PrecisionReport, EvidenceError> {
    let valid = options.t_end > 0.0
        && options.interval > 0.0
        && options.repeats > 0
        && options.reference_model_repeats > 0
        && options.tight.tol.is_some()
        && options.confirmation.tol.is_some();
    if !valid {
        return Err(EvidenceError::Options(
            "need t_end > 0, interval > 0, repeats ≥ 1, and adaptive methods for the tight solution"
                .into(),
        ));
    }
    let conditions = Conditions::start();
    let t_ref = options.t_end.max(options.reference_model_t_end);
    let (best, best_kind) = models.fastest();
    let solve = |setting: &Setting| -> Result<Outcome, EvidenceError> {
        let out = run_once(
            best,
            scene,
            prepare_case(best, scene, &options.run, Some(t_ref), options.kick)?,
            &setting.simulation(t_ref, options.interval),
            3600.0,
        );
        match out.failure {
            Some(message) => Err(EvidenceError::TightSolution {
                method: setting.method.name(),
                tol: setting.tol.unwrap_or(f64::NAN),
                message,
            }),
            None => Ok(out),
        }
    };
    let tight = solve(&options.tight)?;
    let confirmation = solve(&options.confirmation)?;
    let bodies = tracked_bodies(scene);
    let agreement = pose_errors(&confirmation.samples, &tight.samples, &bodies);

    let mut points = Vec::new();
    // (model kind, model when available, ladder, end time, repeats)
    let ladders: [Ladder<'_>; 2] = [
        (
            ModelKind::Generated,
            models.generated().ok().map(|g| g as &dyn Model),
            &options.generated,
            options.t_end,
            options.repeats,
        ),
        (
            ModelKind::Reference,
            Some(models.reference()),
            &options.reference_model,
            options.reference_model_t_end,
            options.reference_model_repeats,
        ),
    ];
    for (kind, model, ladder, t_end, repeats) in ladders {
        let Some(model) = model else { continue };
        if t_end <= 0.0 {
            continue;
        }
        for setting in ladder {
            let settings = setting.simulation(t_end, options.interval);
            let mut walls = Vec::with_capacity(repeats);
            let mut last = None;
            for _ in 0..repeats {
                let experiment =
                    prepare_case(model, scene, &options.run, Some(t_end), options.kick)?;
                let out = run_once(model, scene, experiment, &settings, options.max_wall_s);
                walls.push(out.wall_s);
                let failed = out.failure.is_some();
                last = Some(out);
                if failed {
                    break;
                }
            }
            let Some(out) = last else { continue };
            let point = PrecisionPoint {
                model: kind,
                method: setting.method.name(),
                setting: *setting,
                t_end,
                wall_s: median(&walls),
                steps: out.steps,
                rhs_evaluations: out.rhs_evaluations,
                error: out
                    .failure
                    .is_none()
                    .then(|| pose_errors(&out.samples, &tight.samples, &bodies)),
                failure: out.failure,
            };
            progress(&point);
            points.push(point);
        }
    }
    Ok(PrecisionReport {
        scene: scene.name.clone(),
        options: options.clone(),
        bodies: bodies
            .iter()
            .map(|&b| scene.bodies[b].name.clone())
            .collect(),
        tight: TightSolution {
            model: best_kind,
            setting: options.tight,
            wall_s: tight.wall_s,
            steps: tight.steps,
            confirmation: options.confirmation,
            agreement,
        },
        points,
        conditions: conditions.finish(),
    })
}

impl PrecisionReport {
    /// One CSV row per point: `model,method,setting,t_end,wall_s,steps,rhs_evaluations,
    /// position_error_m,rotation_error_rad,failure` (errors empty for a failed run).
    pub fn csv(&self) -> String {
        let mut out = String::from(
            "model,method,setting,t_end,wall_s,steps,rhs_evaluations,position_error_m,rotation_error_rad,failure\n",
        );
        for p in &self.points {
            let (pos, rot) = p.error.map_or((String::new(), String::new()), |e| {
                (format!("{:e}", e.position), format!("{:e}", e.rotation))
            });
            out.push_str(&format!(
                "{},{},{},{},{:e},{},{},{},{},\"{}\"\n",
                p.model.name(),
                p.method,
                p.setting.label(),
                p.t_end,
                p.wall_s,
                p.steps,
                p.rhs_evaluations,
                pos,
                rot,
                p.failure.as_deref().unwrap_or("").replace('"', "'")
            ));
        }
        out
    }

    /// The markdown table (with the tight solution and its agreement above it).
    pub fn markdown(&self) -> String {
        let r = &self.tight;
        let o = &self.options;
        let mut out = format!(
            "Work–precision of `{}` run `{}`{}: error = max over the output times (every {} s) and \
             the bodies {} of the position error (m) and of the rotation angle (rad), against a \
             reference solution by {} at {} on the {} model ({} steps, {:.2} s), confirmed by {} at \
             {}: agreement {:.1e} m, {:.1e} rad. Generated model to t = {} s ({} runs per setting, \
             median wall time); reference model to t = {} s ({} run per setting). {}\n\n",
            self.scene,
            o.run,
            if o.kick { " with the base kicked" } else { "" },
            o.interval,
            self.bodies.join(", "),
            r.setting.method.name(),
            r.setting.label(),
            r.model.name(),
            r.steps,
            r.wall_s,
            r.confirmation.method.name(),
            r.confirmation.label(),
            r.agreement.position,
            r.agreement.rotation,
            o.t_end,
            o.repeats,
            o.reference_model_t_end,
            o.reference_model_repeats,
            self.conditions.sentence(),
        );
        out.push_str(
            "| model | method | setting | t_end (s) | wall (s) | steps | evaluations | position error (m) | rotation error (rad) |\n\
             |---|---|---|---|---|---|---|---|---|\n",
        );
        for p in &self.points {
            let (pos, rot) = match (&p.error, &p.failure) {
                (Some(e), _) => (format!("{:.2e}", e.position), format!("{:.2e}", e.rotation)),
                (None, Some(f)) => (format!("failed: {f}"), String::new()),
                _ => (String::new(), String::new()),
            };
            out.push_str(&format!(
                "| {} | {} | {} | {} | {:.3} | {} | {} | {} | {} |\n",
                p.model.name(),
                p.method,
                p.setting.label(),
                p.t_end,
                p.wall_s,
                p.steps,
                p.rhs_evaluations,
                pos,
                rot
            ));
        }
        out
    }

    /// The summary the README embeds (`precision-summary.md`): per method, the cheapest setting
    /// of the generated model's ladder whose position error is at most [`SUMMARY_ERROR`], with
    /// its cost per evaluation, beside the tight solution; and the cost per evaluation of each
    /// model in a run (median over its completed points).
    pub fn summary(&self) -> String {
        let r = &self.tight;
        let generated: Vec<&PrecisionPoint> = self
            .points
            .iter()
            .filter(|p| p.model == ModelKind::Generated && p.error.is_some())
            .collect();
        let mut out = format!(
            "`{}` run `{}`, generated model to t = {} s: per method the cheapest setting of the \
             ladder whose position error is at most {SUMMARY_ERROR:e} m, against a tight solution \
             by {} at {} ({} steps, {:.2} s) that {} at {} confirms to {:.1e} m and {:.1e} rad. {}\n\n\
             | method | setting | wall (s) | steps | evaluations | µs per evaluation | position error (m) | rotation error (rad) |\n\
             |---|---|---|---|---|---|---|---|\n",
            self.scene,
            self.options.run,
            self.options.t_end,
            r.setting.method.name(),
            r.setting.label(),
            r.steps,
            r.wall_s,
            r.confirmation.method.name(),
            r.confirmation.label(),
            r.agreement.position,
            r.agreement.rotation,
            self.conditions.sentence()
        );
        for method in Method::ALL {
            let cheapest = generated
                .iter()
                .filter(|p| p.method == method.name())
                .filter(|p| p.error.is_some_and(|e| e.position <= SUMMARY_ERROR))
                .min_by(|a, b| a.wall_s.total_cmp(&b.wall_s));
            match cheapest {
                Some(p) => {
                    let e = p.error.expect("filtered");
                    out += &format!(
                        "| {} | {} | {:.3} | {} | {} | {:.1} | {:.1e} | {:.1e} |\n",
                        p.method,
                        p.setting.label(),
                        p.wall_s,
                        p.steps,
                        p.rhs_evaluations,
                        per_evaluation_us(p),
                        e.position,
                        e.rotation
                    )
                }
                None => {
                    out += &format!(
                        "| {} | none of the ladder reaches it | | | | | | |\n",
                        method.name()
                    )
                }
            }
        }
        let cost = |kind: ModelKind| {
            let costs: Vec<f64> = self
                .points
                .iter()
                .filter(|p| p.model == kind && p.error.is_some())
                .map(per_evaluation_us)
                .collect();
            (!costs.is_empty()).then(|| (median(&costs), costs.len()))
        };
        for kind in [ModelKind::Generated, ModelKind::Reference] {
            if let Some((us, n)) = cost(kind) {
                out += &format!(
                    "\nIn a run, the {} model costs {us:.1} µs per evaluation of the right-hand side \
                     (median over its {n} completed points).",
                    kind.name()
                );
            }
        }
        out + "\n"
    }

    /// The lines of the work–precision plot: per model and method, `(wall s, error)` of the
    /// completed runs, for the position (`rotation = false`) or rotation error.
    pub fn lines(&self, rotation: bool) -> Vec<(String, Vec<(f64, f64)>)> {
        let mut lines: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
        for p in &self.points {
            let Some(e) = p.error else { continue };
            let label = format!("{} {}", p.method, p.model.name());
            let y = if rotation { e.rotation } else { e.position };
            match lines.iter_mut().find(|(l, _)| *l == label) {
                Some((_, pts)) => pts.push((p.wall_s, y)),
                None => lines.push((label, vec![(p.wall_s, y)])),
            }
        }
        lines
    }
}

/// Wall time per right-hand-side evaluation of a point, µs.
fn per_evaluation_us(p: &PrecisionPoint) -> f64 {
    p.wall_s / p.rhs_evaluations.max(1) as f64 * 1e6
}

#[cfg(test)]
mod tests {
    use super::*;

    /// DOPRI5 on the kicked fast-cabin over 0.5 s: each tightening of the tolerance by 100 lowers
    /// the position error (tolerance 1e-3 → 1e-5 → 1e-7), and the tight solution agrees with its
    /// confirmation far below the loosest error.
    #[test]
    fn error_decreases_with_tolerance_for_an_adaptive_method() {
        let path = model_spec::find_scene("fast-cabin").expect("shipped");
        let scene = Scene::load(&path).expect("valid");
        let options = PrecisionOptions {
            t_end: 0.5,
            reference_model_t_end: 0.0,
            interval: 0.1,
            generated: [1e-3, 1e-5, 1e-7]
                .iter()
                .map(|&t| Setting::tol(Method::Dopri5, t))
                .collect(),
            reference_model: Vec::new(),
            repeats: 1,
            tight: Setting::tol(Method::Dopri5, 1e-11),
            confirmation: Setting::tol(Method::Adams, 1e-11),
            ..PrecisionOptions::standard()
        };
        let report =
            measure(&scene, &SceneModels::of(&scene), &options, &mut |_| {}).expect("measured");
        let errors: Vec<f64> = report
            .points
            .iter()
            .map(|p| p.error.expect("completed").position)
            .collect();
        eprintln!("errors {errors:?}, agreement {:?}", report.tight.agreement);
        assert_eq!(errors.len(), 3);
        assert!(errors[0] > errors[1] && errors[1] > errors[2], "{errors:?}");
        assert!(report.tight.agreement.position < 1e-3 * errors[0]);
        assert!(report.points.iter().all(|p| p.error.unwrap().samples == 5));
        assert!(report.csv().lines().count() == 4);
        // the summary picks DOPRI5's cheapest setting below its error, and leaves out no method
        let summary = report.summary();
        let rows: Vec<&str> = summary.lines().filter(|l| l.starts_with("| ")).collect();
        assert_eq!(rows.len(), 5, "{summary}");
        let cheapest = report
            .points
            .iter()
            .filter(|p| p.error.unwrap().position <= SUMMARY_ERROR)
            .min_by(|a, b| a.wall_s.total_cmp(&b.wall_s))
            .map(|p| p.setting.label());
        match cheapest {
            Some(label) => assert!(
                rows[2].starts_with(&format!("| dopri5 | {label} |")),
                "{summary}"
            ),
            None => assert!(rows[2].contains("none of the ladder"), "{summary}"),
        }
        assert!(rows[1].contains("rk4 | none of the ladder"), "{summary}");
    }
}
