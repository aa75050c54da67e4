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

#[test]
fn a_scene_without_a_hexapod_gets_a_report_of_its_own_and_no_warning() {
    let dir = out_dir("run-pendulum-report");
    let output = stewart(&[
        "run",
        "pendulum",
        "--t-end",
        "1",
        "--out",
        dir.to_str().expect("utf-8 path"),
        "--no-animation",
    ]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{stderr}");
    assert!(stderr.trim().is_empty(), "no warning: {stderr}");
    let report = std::fs::read_to_string(dir.join("report.md")).expect("report.md");
    assert!(report.contains("| bob |"), "{report}");
    assert!(report.contains("Largest max-norm of Φ"), "{report}");
    for plot in ["bodies.svg", "diagnostics.svg", "report.html"] {
        assert!(dir.join(plot).is_file(), "{plot}");
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).expect("summary"))
            .expect("JSON");
    let bob = &summary["report"]["bodies"][0];
    assert_eq!(bob["body"], "bob");
    // the bob swings from its initial velocity of 1 rad/s
    assert!(
        bob["max_rotation_deg"].as_f64().expect("a number") > 1.0,
        "{bob}"
    );
    assert_eq!(summary["report"]["outcome"]["status"], "completed");
}

/// `summary.json` of the run in `dir`.
fn summary_of(dir: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).expect("summary"))
        .expect("JSON")
}

/// Runs the pendulum's swing at a tight tolerance into `dir` with the `extra` arguments.
fn swing(dir: &std::path::Path, extra: &[&str]) {
    let mut args = vec![
        "run",
        "pendulum",
        "--tol",
        "1e-10",
        "--no-animation",
        "--quiet",
        "--out",
        dir.to_str().expect("utf-8 path"),
    ];
    args.extend_from_slice(extra);
    let output = stewart(&args);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
}

#[test]
fn a_run_continued_from_its_final_state_ends_where_the_whole_run_ends() {
    let whole = out_dir("run-continue-whole");
    let first = out_dir("run-continue-first");
    let second = out_dir("run-continue-second");
    swing(&whole, &["--t-end", "2"]);
    swing(&first, &["--t-end", "1"]);
    let from = first.join("summary.json");
    swing(
        &second,
        &["--t-end", "2", "--initial-state", from.to_str().unwrap()],
    );
    let state = |dir: &std::path::Path| summary_of(dir)["final_state"].clone();
    assert_eq!(state(&first)["t"], 1.0);
    let (a, b) = (state(&whole), state(&second));
    assert_eq!(a["t"], 2.0);
    assert_eq!(b["t"], 2.0);
    for key in ["q", "qd", "u"] {
        let (a, b) = (a[key].as_array().unwrap(), b[key].as_array().unwrap());
        assert_eq!(a.len(), b.len(), "{key}");
        for (x, y) in a.iter().zip(b) {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            // the two runs take different steps after t = 1 s: agreement to the tolerance's order
            assert!((x - y).abs() < 1e-7, "{key}: {x} against {y}");
        }
    }
    // the continued run starts at the state's time and says where it came from
    let csv = std::fs::read_to_string(second.join("trajectory.csv")).expect("csv");
    let (_, rows) = rows(&csv);
    assert_eq!(rows[0][0], 1.0);
    let setup = &summary_of(&second)["setup"];
    assert!(setup["initial_state"]
        .as_str()
        .unwrap()
        .ends_with("summary.json"));
}

#[test]
fn summary_json_records_what_made_the_run() {
    let held = out_dir("run-setup-held");
    swing(&held, &["--t-end", "0.1"]);
    let setup = &summary_of(&held)["setup"];
    assert!(setup["scene_file"]
        .as_str()
        .unwrap()
        .ends_with("pendulum.toml"));
    assert_eq!(setup["scene_fingerprint"].as_str().map(str::len), Some(16));
    assert_eq!(setup["actuators"], "free");
    assert_eq!(setup["initial_velocity"][0]["body"], "bob");
    assert_eq!(setup["controller"], serde_json::Value::Null);
    // two fast-cabin runs that differ in their controller and wind only
    let paper = out_dir("run-setup-wind");
    let fast = out_dir("run-setup-wind-fast");
    for (dir, run) in [(&paper, "wind"), (&fast, "wind-fast")] {
        let output = stewart(&[
            "run",
            "fast-cabin",
            "--run",
            run,
            "--t-end",
            "0.05",
            "--no-animation",
            "--quiet",
            "--out",
            dir.to_str().unwrap(),
        ]);
        assert!(output.status.success(), "{run}");
    }
    let (a, b) = (summary_of(&paper), summary_of(&fast));
    assert_eq!(a["settings"], b["settings"]);
    assert_ne!(a["setup"], b["setup"]);
    for setup in [&a["setup"], &b["setup"]] {
        for key in [
            "period",
            "lag",
            "kp",
            "kv",
            "reference",
            "servo",
            "feedforward",
        ] {
            assert!(!setup["controller"][key].is_null(), "controller.{key}");
        }
        for key in ["seed", "scale", "fluctuation", "mean", "std"] {
            assert!(!setup["wind"][key].is_null(), "wind.{key}");
        }
    }
    // a controlled run is not continued from a state file: its controller's memory is not there
    let output = stewart(&[
        "run",
        "fast-cabin",
        "--run",
        "wind",
        "--initial-state",
        paper.join("summary.json").to_str().unwrap(),
        "--quiet",
        "--out",
        out_dir("run-setup-continue").to_str().unwrap(),
    ]);
    assert_eq!(output.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("has a controller"), "{stderr}");
}

#[test]
fn velocities_and_continuous_rotations_in_the_csv() {
    let dir = out_dir("run-velocities");
    swing(&dir, &["--t-end", "1", "--output-velocities"]);
    let (header, rows) = rows(&std::fs::read_to_string(dir.join("trajectory.csv")).unwrap());
    let column = |name: &str| header.iter().position(|h| h == name).expect(name);
    // the swing starts turning about the hinge's x axis (the initial velocity made consistent)
    assert!(rows[0][column("bob.wx")] > 0.1);
    // the hinge is 1 m above the centre of mass: v = ω × (0, 0, −1 m) = (0, ωx, 0) at the start,
    // and |v| = |ωx| at every sample, the rotation about x only
    assert!((rows[0][column("bob.vy")] - rows[0][column("bob.wx")]).abs() < 1e-9);
    for row in &rows {
        let v = (row[column("bob.vy")].powi(2) + row[column("bob.vz")].powi(2)).sqrt();
        assert!((v - row[column("bob.wx")].abs()).abs() < 1e-6, "{v}");
        assert!(row[column("bob.vx")].abs() < 1e-9 && row[column("bob.wy")].abs() < 1e-9);
    }
    // the velocity columns come after the pose columns, before the others
    assert!(column("bob.rz") < column("bob.vx") && column("bob.wz") < column("phi_max"));
}

#[test]
fn baumgarte_gains_are_options_recorded_in_the_settings() {
    let dir = out_dir("run-baumgarte");
    swing(
        &dir,
        &[
            "--t-end",
            "0.1",
            "--constraints",
            "baumgarte",
            "--baumgarte-alpha",
            "3",
            "--baumgarte-beta",
            "4.5",
        ],
    );
    let handling = &summary_of(&dir)["settings"]["handling"];
    assert_eq!(handling["baumgarte"]["alpha"], 3.0, "{handling}");
    assert_eq!(handling["baumgarte"]["beta"], 4.5, "{handling}");
    for (args, expected) in [
        (&["--baumgarte-alpha", "3"][..], "need baumgarte"),
        (
            &["--constraints", "baumgarte", "--baumgarte-beta=-1"][..],
            "must be finite and ≥ 0",
        ),
    ] {
        let mut all = vec!["run", "pendulum", "--quiet", "--t-end", "0.1"];
        all.extend_from_slice(args);
        all.extend_from_slice(&["--out", dir.to_str().unwrap()]);
        let output = stewart(&all);
        assert_eq!(output.status.code(), Some(1), "{args:?}");
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(stderr.contains(expected), "{stderr}");
    }
}

#[test]
fn ctrl_c_leaves_a_valid_csv_and_a_summary_marked_interrupted() {
    let dir = out_dir("run-interrupted");
    // a run of hours: small fixed steps over a long time
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_stewart"))
        .args([
            "run",
            "pendulum",
            "--integrator",
            "rk4",
            "--step",
            "1e-4",
            "--t-end",
            "1e6",
            "--no-animation",
            "--quiet",
            "--out",
            dir.to_str().unwrap(),
        ])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("stewart starts");
    let csv_path = dir.join("trajectory.csv");
    let started = std::time::Instant::now();
    while std::fs::read_to_string(&csv_path).map_or(0, |t| t.lines().count()) < 3 {
        assert!(started.elapsed().as_secs() < 120, "no samples after 2 min");
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let kill = std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .expect("kill runs");
    assert!(kill.success());
    let output = child.wait_with_output().expect("stewart ends");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(130), "{stderr}");
    assert!(stderr.contains("interrupted"), "{stderr}");
    let (_, rows) = rows(&std::fs::read_to_string(&csv_path).expect("csv"));
    let last = rows.last().expect("samples")[0];
    let summary = summary_of(&dir);
    assert_eq!(summary["outcome"]["status"], "interrupted", "{summary}");
    let t = summary["outcome"]["t"].as_f64().expect("a time");
    assert!(t >= last && t < 1e6, "{t} against the last sample {last}");
    assert_eq!(summary["final_state"]["t"].as_f64(), Some(t));
}
