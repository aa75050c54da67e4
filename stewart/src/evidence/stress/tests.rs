//! Tests of the suite: the stiff cases with their methods, an exceeded budget, the table, stale
//! kernels.

use model_spec::Scene;

use super::*;
use crate::evidence::precision::Setting;
use runtime::integrate::Method;
use runtime::model_choice::{ModelKind, SceneModels};
use runtime::sim::{simulate, SimulationError};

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
    // the suite expects the case to complete: the table says this run did not do as expected
    assert!(result.expected.completes && !result.as_expected);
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
    // each did what the suite expects of it
    assert!(rk4.as_expected && radau.as_expected && dopri.as_expected);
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

/// Every row of the table has its 15 columns, whatever the texts in it (an expectation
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
        result.expected.because = "‖Φ‖ and |pᵀp − 1| stay small";
        result.failure_kind = Some("a | b".to_string());
    }
    let text = report.markdown();
    let rows: Vec<&str> = text
        .lines()
        .filter(|l| l.starts_with("| conservative"))
        .collect();
    assert_eq!(rows.len(), 4);
    for row in rows {
        let cells = row.replace("\\|", "").matches('|').count() - 1;
        assert_eq!(cells, 15, "{row}");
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
    // the copy lies elsewhere: it names the shipped record by its path
    let text = text.replace(
        "\"records/wind-sine.csv\"",
        &format!(
            "{:?}",
            model_spec::scenes_dir().join("records/wind-sine.csv")
        ),
    );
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
        tight_solution: false,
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
        conditions: crate::conditions::Conditions::start().finish(),
    }
    .markdown();
    assert!(table.contains(&note), "{table}");
}

#[test]
fn near_singular_leg_jacobian_is_worse_conditioned_than_fast_cabin() {
    let near = case("near-singular").load().expect("scene");
    let fast = Scene::load(&model_spec::find_scene("fast-cabin").expect("shipped")).expect("valid");
    let k_near = leg_jacobian_condition(&near, &near.initial_coordinates()).expect("hexapod");
    let k_fast = leg_jacobian_condition(&fast, &fast.initial_coordinates()).expect("hexapod");
    eprintln!("condition: near-singular {k_near:.1}, fast-cabin {k_fast:.1}");
    assert!(k_near > 10.0 * k_fast, "{k_near} vs {k_fast}");
}
