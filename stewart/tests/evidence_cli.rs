//! `stewart precision`, `stewart stress` and `stewart bench --runs` as a user runs them: files
//! written, JSON keys, a located error for an unknown run.

mod common;
use common::{json_of, out_dir, stewart};

#[test]
fn precision_writes_its_files_and_every_point_has_an_error_or_a_failure() {
    let dir = out_dir("precision-cli");
    let report = json_of(&stewart(&[
        "precision",
        "fast-cabin",
        "--t-end",
        "0.3",
        "--reference-t-end",
        "0",
        "--repeats",
        "1",
        "--json",
        "--out",
        dir.to_str().expect("utf-8 path"),
    ]));
    for file in [
        "precision.csv",
        "precision.md",
        "precision.json",
        "precision.svg",
    ] {
        assert!(dir.join(file).is_file(), "{file}");
    }
    let points = report["points"].as_array().expect("points");
    // the standard ladder on the generated model only: 5 RK4 steps + 3 methods × 8 tolerances
    assert_eq!(points.len(), 29);
    for p in points {
        assert_eq!(p["model"], "generated");
        assert!(
            p["error"]["position"].is_number() || p["failure"].is_string(),
            "{p}"
        );
    }
    let agreement = report["reference"]["agreement"]["position"]
        .as_f64()
        .expect("number");
    assert!(agreement < 1e-9, "{agreement}");
}

#[test]
fn precision_names_the_runs_of_the_scene_for_an_unknown_one() {
    let output = stewart(&["precision", "fast-cabin", "--run", "no-such-run"]);
    assert!(!output.status.success());
    let err = String::from_utf8_lossy(&output.stderr);
    assert!(
        err.contains("no run \"no-such-run\"") && err.contains("held"),
        "{err}"
    );
}

#[test]
fn stress_reports_every_case_it_runs_with_each_integrator() {
    let dir = out_dir("stress-cli");
    let report = json_of(&stewart(&[
        "stress",
        "--cases",
        "conservative,stiff-servo",
        "--t-end",
        "0.2",
        "--json",
        "--out",
        dir.to_str().expect("utf-8 path"),
    ]));
    assert!(dir.join("stress.md").is_file() && dir.join("stress.json").is_file());
    let cases = report["cases"].as_array().expect("cases");
    assert_eq!(cases.len(), 2);
    let results = |name: &str| {
        cases
            .iter()
            .find(|c| c["case"]["name"] == name)
            .and_then(|c| c["results"].as_array())
            .cloned()
            .expect(name)
    };
    let conservative = results("conservative");
    assert_eq!(conservative.len(), 4);
    for r in &conservative {
        assert_eq!(r["completed"], true, "{r}");
        assert_eq!(r["finite_output"], true);
        assert!(
            r["energy_drift"].as_f64().expect("conservative") < 1e-4,
            "{r}"
        );
    }
    // the stiff servo: RK4 at the controller's period fails cleanly, Radau IIA completes
    let servo = results("stiff-servo");
    let by_method = |m: &str| servo.iter().find(|r| r["method"] == m).expect(m);
    assert_eq!(by_method("rk4")["completed"], false);
    assert!(by_method("rk4")["failure"].is_string());
    assert_eq!(by_method("rk4")["finite_output"], true);
    assert_eq!(by_method("radau5")["completed"], true);
}

#[test]
fn bench_runs_times_every_integrator_and_handling_and_writes_its_files() {
    let dir = out_dir("bench-runs-cli");
    let dir_arg = dir.to_str().expect("utf-8");
    let report = json_of(&stewart(&[
        "bench",
        "fast-cabin",
        "--runs",
        "--run",
        "held-wind",
        "--t-end",
        "0.3",
        "--max-step",
        "0.05",
        "--repeats",
        "1",
        "--out",
        dir_arg,
        "--json",
    ]));
    assert_eq!(report["model"], "generated");
    assert_eq!(report["options"]["max_step"], 0.05);
    assert!(
        report["conditions"]["load_start"].is_number(),
        "Linux has /proc/loadavg"
    );
    let timings = report["timings"].as_array().expect("array");
    let settings: Vec<(String, String)> = timings
        .iter()
        .map(|t| (t["method"].to_string(), t["handling"].to_string()))
        .collect();
    assert_eq!(settings.len(), 6, "{settings:?}");
    for t in timings {
        assert_eq!(t["run"], "held-wind");
        assert!(t["failure"].is_null(), "{t}");
        assert!((t["t_end"].as_f64().expect("number") - 0.3).abs() < 1e-12);
        // steps of at most 0.05 s
        assert!(t["steps"].as_u64().expect("number") >= 6, "{t}");
        assert!(t["evaluations"].as_u64().expect("number") >= t["steps"].as_u64().expect("n"));
        for key in [
            "simulate_ms",
            "output_ms",
            "us_per_evaluation",
            "over_kernel",
        ] {
            assert!(t[key].as_f64().expect("number") > 0.0, "{key}: {t}");
        }
        let errors = t["position_error_m"].as_array().expect("array");
        let bodies: Vec<&str> = errors
            .iter()
            .map(|e| e[0].as_str().expect("name"))
            .collect();
        assert_eq!(bodies, ["base", "platform"]);
        for e in errors {
            assert!(e[1].as_f64().expect("number") < 1e-4, "{t}");
        }
    }
    let markdown = std::fs::read_to_string(dir.join("bench-runs.md")).expect("written");
    assert!(markdown.contains("load average") && markdown.contains("| held-wind | rk4 |"));
    assert!(dir.join("bench-runs.json").exists());
}
