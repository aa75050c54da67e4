//! `stewart run` as a user runs it: the files it writes, its error for a diverging run.

mod common;
use common::{out_dir, stewart};

/// Every data row of a trajectory CSV, parsed; asserts that every field is a finite number.
fn rows(csv: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut lines = csv.lines();
    let header: Vec<String> = lines
        .next()
        .expect("a header")
        .split(',')
        .map(String::from)
        .collect();
    let rows = lines
        .map(|line| {
            let row: Vec<f64> = line
                .split(',')
                .map(|f| f.parse().expect("a number"))
                .collect();
            assert_eq!(row.len(), header.len(), "{line}");
            assert!(row.iter().all(|v| v.is_finite()), "{line}");
            row
        })
        .collect();
    (header, rows)
}

#[test]
fn run_writes_the_trajectory_and_the_summary() {
    let dir = out_dir("run-held");
    let dir_arg = dir.to_str().expect("utf-8 path");
    let output = stewart(&[
        "run",
        "fast-cabin",
        "--run",
        "held",
        "--t-end",
        "0.2",
        "--out",
        dir_arg,
        "--quiet",
    ]);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let csv = std::fs::read_to_string(dir.join("trajectory.csv")).expect("trajectory.csv");
    let (header, rows) = rows(&csv);
    assert_eq!(header[0], "t");
    for column in [
        "base.x",
        "platform.rz",
        "leg1.length",
        "leg6.force",
        "cable1.tension",
        "cable12.tension",
        "phi_max",
        "energy",
    ] {
        assert!(
            header.iter().any(|h| h == column),
            "column {column} in {header:?}"
        );
    }
    // samples every 0.02 s from 0 to 0.2 s
    assert_eq!(rows.len(), 11);
    assert!((rows[10][0] - 0.2).abs() < 1e-12);
    // held: the legs keep their nominal length (docs/plant.md: 7.8085 m) and the static force
    let leg1 = header.iter().position(|h| h == "leg1.length").unwrap();
    assert!((rows[10][leg1] - 7.8085).abs() < 1e-3, "{}", rows[10][leg1]);
    // at rest every cable is taut: its tension carries the cabin
    let column = |name: &str| header.iter().position(|h| h == name).unwrap();
    assert!(column("cable12.tension") < column("phi_max"));
    for i in 1..=12 {
        let tension = rows[10][column(&format!("cable{i}.tension"))];
        assert!(tension > 1e3, "cable{i} at rest: {tension} N");
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).expect("summary"))
            .expect("JSON");
    assert_eq!(summary["outcome"]["status"], "completed");
    assert_eq!(summary["run"], "held");
    assert_eq!(summary["settings"]["method"], "dopri5");
    assert_eq!(summary["model"], "generated");
    assert!(
        summary["diagnostics"]["max_constraint_residual"]
            .as_f64()
            .unwrap()
            <= 1e-10
    );
    assert!(summary["crate_version"].is_string());
    let stroke = &summary["diagnostics"]["stroke"];
    assert_eq!(stroke["excursion"], false);
    assert!((stroke["max_length"].as_f64().unwrap() - 7.8085).abs() < 1e-3);
}

#[test]
fn a_diverging_run_is_reported_with_the_time_and_keeps_finite_output() {
    let dir = out_dir("run-diverging");
    let dir_arg = dir.to_str().expect("utf-8 path");
    let output = stewart(&[
        "run",
        "pendulum",
        "--integrator",
        "rk4",
        "--step",
        "1.0",
        "--t-end",
        "1000",
        "--constraints",
        "none",
        "--out",
        dir_arg,
        "--quiet",
    ]);
    // a divergence is reported, not an error of the command
    assert!(output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("simulation stopped at t = "), "{stderr}");
    let (_, rows) = rows(&std::fs::read_to_string(dir.join("trajectory.csv")).expect("csv"));
    assert!(!rows.is_empty());
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).expect("summary"))
            .expect("JSON");
    let outcome = &summary["outcome"];
    assert_eq!(outcome["status"], "failed");
    assert!(outcome["message"]
        .as_str()
        .unwrap()
        .starts_with("simulation stopped"));
    assert!(outcome["failure"]["kind"].is_string(), "{outcome}");
    assert_eq!(outcome["t"], summary["diagnostics"]["t_final"]);
}

#[test]
fn an_unknown_run_is_named_with_the_known_ones() {
    let output = stewart(&["run", "fast-cabin", "--run", "nope", "--quiet"]);
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("no run \"nope\"") && stderr.contains("held"),
        "{stderr}"
    );
}
