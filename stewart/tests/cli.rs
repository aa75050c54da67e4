//! The `stewart` binary as a user runs it: exit codes, JSON keys, error messages.

use std::path::PathBuf;

mod common;
use common::{json_of, stewart};

/// A scratch file in the target directory, unique per test.
fn scratch(name: &str, contents: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"));
    let path = dir.join(name);
    std::fs::write(&path, contents).expect("write scratch file");
    path
}

#[test]
fn check_reports_the_fast_cabin_counts() {
    let report = json_of(&stewart(&["check", "fast-cabin", "--json"]));
    assert_eq!(report["bodies"], 14);
    assert_eq!(report["coordinates"], 98);
    assert_eq!(report["constraints"], 80);
    assert_eq!(report["dof"], 18);
    assert_eq!(report["rank"], 80);
    assert!(report["constraint_residual"].as_f64().expect("number") <= 1e-9);
    assert!(report["smallest_singular_value"].as_f64().expect("number") > 0.0);
    let forces = report["static_forces"].as_array().expect("array");
    assert_eq!(forces.len(), 6);
    assert!(report["static_residual"].as_f64().expect("number") <= 1e-6);
}

#[test]
fn check_human_table_names_the_scene() {
    let output = stewart(&["check", "fast-cabin"]);
    assert!(output.status.success());
    let text = String::from_utf8_lossy(&output.stdout);
    assert!(text.contains("fast-cabin") && text.contains("98"), "{text}");
}

#[test]
fn check_of_a_planar_four_bar_notes_the_redundant_rows_it_leaves_out() {
    // written with revolute joints only: the last joint's out-of-plane rows repeat the others'
    let report = json_of(&stewart(&["check", "four-bar", "--json"]));
    assert_eq!(
        report["redundant_rows"],
        serde_json::json!(["D.sph.z", "D.dot1.1", "D.dot1.2"])
    );
    assert_eq!(report["constraints"], 20);
    assert_eq!(report["rank"], 20);
    assert_eq!(report["dof"], 1);
    let output = stewart(&["check", "four-bar"]);
    assert!(output.status.success());
    let text = String::from_utf8_lossy(&output.stdout);
    assert!(
        text.contains("note: 3 redundant joint rows left out of Φ")
            && text.contains("D.sph.z, D.dot1.1, D.dot1.2"),
        "{text}"
    );
    let fast_cabin = json_of(&stewart(&["check", "fast-cabin", "--json"]));
    assert_eq!(fast_cabin["redundant_rows"], serde_json::json!([]));
}

#[test]
fn check_of_an_invalid_scene_exits_1_with_every_error() {
    let path = scratch(
        "invalid.toml",
        "[[bodies]]\nname = \"a\"\nmass = -1.0\ninertia = [1.0, 1.0, 1.0]\nposition = [0.0, 0.0, 0.0]\n\
         euler = [1.0, 0.0, 0.0, 0.0]\n\n[[joints]]\nname = \"j\"\ntype = \"spherical\"\nbody_i = \"ground\"\n\
         body_j = \"nobody\"\npoint_i = [0.0, 0.0, 0.0]\npoint_j = [0.0, 0.0, 0.0]\n",
    );
    let output = stewart(&["check", path.to_str().expect("utf-8 path")]);
    assert_eq!(output.status.code(), Some(1));
    let err = String::from_utf8_lossy(&output.stderr);
    assert!(err.contains("invalid.toml"), "{err}");
    assert!(err.contains("mass") && err.contains("-1"), "{err}");
    assert!(err.contains("nobody"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn eval_with_released_actuators_drops_the_platform() {
    let report = json_of(&stewart(&["eval", "fast-cabin"]));
    let bodies = report["body_accelerations"].as_array().expect("array");
    let platform = bodies
        .iter()
        .find(|b| b["body"] == "platform")
        .expect("platform listed");
    let base = bodies
        .iter()
        .find(|b| b["body"] == "base")
        .expect("base listed");
    assert!(platform["linear"][2].as_f64().expect("number") < -0.1);
    assert!(base["linear"][2].as_f64().expect("number") > 0.0);
    assert_eq!(report["qdd"].as_array().expect("array").len(), 98);
    assert_eq!(report["lambda"].as_array().expect("array").len(), 80);
    assert!(!report["reactions"].as_array().expect("array").is_empty());
}

#[test]
fn eval_round_trips_the_printed_state() {
    let state = stewart(&["eval", "fast-cabin", "--print-state"]);
    let path = scratch(
        "state.json",
        std::str::from_utf8(&state.stdout).expect("utf-8"),
    );
    let report = json_of(&stewart(&[
        "eval",
        "fast-cabin",
        "--state",
        path.to_str().expect("utf-8 path"),
    ]));
    assert!(report["constraint_residual"].as_f64().expect("number") <= 1e-9);
}

#[test]
fn eval_rejects_a_state_of_the_wrong_size() {
    let path = scratch("short.json", r#"{"q": [0.0, 1.0]}"#);
    let output = stewart(&[
        "eval",
        "fast-cabin",
        "--state",
        path.to_str().expect("utf-8 path"),
    ]);
    assert_eq!(output.status.code(), Some(1));
    let err = String::from_utf8_lossy(&output.stderr);
    assert!(
        err.contains("`q` has 2 entries") && err.contains("98"),
        "{err}"
    );
}

/// A run directory in the target directory holding `csv` as its `trajectory.csv`.
fn run_dir(name: &str, csv: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    std::fs::create_dir_all(&dir).expect("run dir");
    std::fs::write(dir.join("trajectory.csv"), csv).expect("trajectory.csv");
    dir
}

#[test]
fn report_of_a_run_directory_prints_the_rms_table_and_writes_report_md() {
    let dir = run_dir(
        // two samples: the base moves 0.1 m in X, the platform 0.01 m
        "report-run",
        "t,base.x,base.y,base.z,base.rx,base.ry,base.rz,\
         platform.x,platform.y,platform.z,platform.rx,platform.ry,platform.rz\n\
         0,0,0,0,0,0,0,0,0,-7,0,0,0\n\
         0.02,0.1,0,0,0,0,0,0.01,0,-7,0,0,0\n",
    );
    let dir_text = dir.to_string_lossy().into_owned();
    let report = json_of(&stewart(&["report", &dir_text, "--json"]));
    // RMS of (0, 0.1) is 0.1/√2; the reduction 10 (1e-12 relative: rounding only)
    let base_x = report["rms"]["base"][0].as_f64().expect("number");
    assert!((base_x - 0.1 / 2f64.sqrt()).abs() < 1e-12, "{base_x}");
    let reduction = report["reduction"][0].as_f64().expect("number");
    assert!((reduction - 10.0).abs() < 1e-9, "{reduction}");
    assert!(report["reduction"][1].is_null());
    assert_eq!(report["verdict"]["status"], "bounded");
    assert!(
        report["rms_after"].is_null(),
        "a 0.02 s run has no t ≥ 50 s window"
    );
    assert!(dir.join("report.md").is_file() && dir.join("motion.svg").is_file());
    // the same report as a page, the plots embedded; no animation in this folder, no link to one
    let html = std::fs::read_to_string(dir.join("report.html")).expect("report.html");
    assert!(html.contains("<h1>Run report: report-run</h1>"), "{html}");
    assert!(html.contains("src=\"data:image/svg+xml;base64,"));
    assert!(!html.contains("animation.html"));

    // a step run with a negative step: the platform's ideal X is −0.01 m, its deviations 0.01, 0.02
    let step = json_of(&stewart(&[
        "report",
        &dir_text,
        "--step",
        "-0.01,0,0",
        "--json",
    ]));
    assert_eq!(step["step"], true);
    let platform_x = step["rms"]["platform"][0].as_f64().expect("number");
    assert!(
        (platform_x - (2.5e-4f64).sqrt()).abs() < 1e-12,
        "{platform_x}"
    );
    assert!(dir.join("step-response.svg").is_file());

    let output = stewart(&["report", &dir_text]);
    assert!(output.status.success());
    let text = String::from_utf8_lossy(&output.stdout);
    assert!(
        text.contains("reduction") && text.contains("paper's Table 1"),
        "{text}"
    );
}

#[test]
fn report_of_a_malformed_trajectory_exits_1_naming_file_line_and_column() {
    let dir = run_dir("report-bad", "t,base.x\n0,0\n0.02,x\n");
    let output = stewart(&["report", &dir.to_string_lossy()]);
    assert_eq!(output.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("trajectory.csv:3:6: column \"base.x\""),
        "{stderr}"
    );
}

#[test]
fn eval_generated_and_reference_agree_and_default_to_generated() {
    let default = json_of(&stewart(&["eval", "fast-cabin"]));
    let reference = json_of(&stewart(&["eval", "fast-cabin", "--model", "reference"]));
    assert_eq!(default["model"], "generated");
    assert_eq!(reference["model"], "reference");
    let (a, b) = (
        default["qdd"].as_array().expect("array"),
        reference["qdd"].as_array().expect("array"),
    );
    for (x, y) in a.iter().zip(b) {
        let (x, y) = (x.as_f64().expect("number"), y.as_f64().expect("number"));
        assert!((x - y).abs() <= 1e-9 * (1.0 + y.abs()), "{x} vs {y}");
    }
}

#[test]
fn eval_of_a_scene_not_compiled_in_says_so_and_uses_the_reference() {
    let text =
        std::fs::read_to_string(model_spec::find_scene("pendulum").expect("pendulum is shipped"))
            .expect("read pendulum")
            .replace("name = \"pendulum\"", "name = \"not-compiled\"");
    let path = scratch("not-compiled.toml", &text);
    let path = path.to_str().expect("utf-8 path");
    let output = stewart(&["eval", path]);
    let err = String::from_utf8_lossy(&output.stderr).to_string();
    assert!(
        err.contains("not compiled in") && err.contains("STEWART_SCENES"),
        "{err}"
    );
    assert_eq!(json_of(&output)["model"], "reference");
    let asked = stewart(&["eval", path, "--model", "generated"]);
    assert_eq!(asked.status.code(), Some(1));
}
