//! Reports on synthetic trajectories with known answers, in memory and through the files.

use std::f64::consts::PI;
use std::path::PathBuf;

use approx::assert_relative_eq;
use nalgebra::{Rotation3, Vector3};
use serde_json::json;

use super::*;

/// Output interval, s, and length of the synthetic runs, s (past the 50 s start-up window).
const DT: f64 = 0.02;
const T_END: f64 = 60.0;
/// Base sway: X amplitude (m) and θx amplitude (deg) at 0.1 Hz (whole periods in 0–60 s and 50–60 s).
const SWAY: f64 = 0.3;
const TILT_DEG: f64 = 1.5;
const FREQUENCY: f64 = 0.1;
/// The platform moves `SWAY / REDUCTION` in X.
const REDUCTION: f64 = 20.0;

fn samples() -> usize {
    (T_END / DT).round() as usize + 1
}

/// RMS over the samples `k = 0..=n` of `amplitude · sin(2π k / per_period)` when `n` covers whole
/// periods: the sum of sin² over whole periods is exactly half the count without the endpoint.
fn sine_rms(amplitude: f64, n: usize) -> f64 {
    amplitude * (n as f64 / (2.0 * (n as f64 + 1.0))).sqrt()
}

/// Pose columns of a body: position and rotation vector per sample.
fn body_columns(
    name: &str,
    pose: impl Fn(f64) -> (Vector3<f64>, Rotation3<f64>),
) -> Vec<(String, Vec<f64>)> {
    let t: Vec<f64> = (0..samples()).map(|k| k as f64 * DT).collect();
    let poses: Vec<_> = t.iter().map(|&t| pose(t)).collect();
    ["x", "y", "z", "rx", "ry", "rz"]
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let values = poses
                .iter()
                .map(|(r, a)| if i < 3 { r[i] } else { a.scaled_axis()[i - 3] })
                .collect();
            (format!("{name}.{c}"), values)
        })
        .collect()
}

/// A synthetic wind run: the base sways in X and tilts about the world x axis from a start
/// rotated 30° about z; the platform sways `1/REDUCTION` as much in X and, after its first sample,
/// sits rotated 2° about x; six legs, leg 4 leaving the stroke at t = 40 s; wind columns.
fn synthetic(leg4_peak: f64) -> Trajectory {
    let omega = 2.0 * PI * FREQUENCY;
    let start = Rotation3::new(Vector3::z() * 30f64.to_radians());
    let tilt = 2f64.to_radians();
    let t: Vec<f64> = (0..samples()).map(|k| k as f64 * DT).collect();
    let mut columns = vec![("t".to_string(), t.clone())];
    columns.extend(body_columns("base", |t| {
        let turn = Rotation3::new(Vector3::x() * (TILT_DEG.to_radians() * (omega * t).sin()));
        (
            Vector3::new(SWAY * (omega * t).sin(), 0.0, 0.0),
            turn * start,
        )
    }));
    columns.extend(body_columns("platform", |t| {
        (
            Vector3::new(SWAY / REDUCTION * (omega * t).sin(), 0.0, -7.0),
            Rotation3::new(Vector3::x() * if t > 0.0 { tilt } else { 0.0 }),
        )
    }));
    for leg in 1..=6 {
        let length: Vec<f64> = t
            .iter()
            .map(|&t| match leg {
                4 if t >= 40.0 => leg4_peak,
                _ => 7.8085 + 0.1 * (omega * t + leg as f64).sin(),
            })
            .collect();
        columns.push((format!("leg{leg}.length"), length));
        columns.push((
            format!("leg{leg}.rate"),
            t.iter().map(|&t| 0.1 * omega * (omega * t).cos()).collect(),
        ));
        columns.push((
            format!("leg{leg}.force"),
            t.iter()
                .map(|&t| -8882.68 + 500.0 * (omega * t).sin())
                .collect(),
        ));
    }
    for (i, axis) in ["x", "y", "z"].iter().enumerate() {
        let wind = t
            .iter()
            .map(|&t| 15_000.0 + 1_000.0 * 2f64.sqrt() * (omega * t + i as f64).sin())
            .collect();
        columns.push((format!("wind.{axis}"), wind));
    }
    columns.push(("phi_max".to_string(), vec![1e-12; t.len()]));
    Trajectory::from_columns("synthetic", columns).expect("valid synthetic trajectory")
}

/// A fresh, empty directory under the system's temp dir.
fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("stewart-report-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

#[test]
fn rms_of_sines_and_rotations_have_their_known_values() {
    let trajectory = synthetic(7.9);
    // the platform's ideal sits 0.5 m along Y from its start (a step), and keeps the start's
    // orientation
    let options = ReportOptions {
        platform_step: Some([0.0, 0.5, 0.0]),
        ..ReportOptions::default()
    };
    let report = RunReport::compute(&trajectory, None, "synthetic", &options).expect("report");
    let n = samples() - 1;
    // tolerance 1e-12 relative: only rounding separates the sums from their exact values
    assert_relative_eq!(report.rms.base[0], sine_rms(SWAY, n), max_relative = 1e-12);
    // the base starts rotated 30° about z: A(t) A(0)ᵀ is the tilt about x alone
    assert_relative_eq!(
        report.rms.base[3],
        sine_rms(TILT_DEG, n),
        max_relative = 1e-12
    );
    assert!(
        report.rms.base[4] < 1e-12 && report.rms.base[5] < 1e-12,
        "{:?}",
        report.rms
    );
    // 2° about x at all samples but the first
    let n1 = n as f64 + 1.0;
    assert_relative_eq!(
        report.rms.platform[3],
        2.0 * (n as f64 / n1).sqrt(),
        max_relative = 1e-12
    );
    assert!(report.rms.platform[4] < 1e-12 && report.rms.platform[5] < 1e-12);
    assert_relative_eq!(
        report.rms.platform[0],
        sine_rms(SWAY / REDUCTION, n),
        max_relative = 1e-12
    );
    // 0.5 m short of the step target at every sample
    assert_relative_eq!(report.rms.platform[1], 0.5, max_relative = 1e-12);
    assert_relative_eq!(
        report.reduction[0].expect("moves"),
        REDUCTION,
        max_relative = 1e-12
    );
    assert_eq!(report.reduction[1], Some(0.0));
    assert_eq!(report.reduction[2], None);
    // 50–60 s: one whole period plus the endpoint, 501 samples
    let after = report.rms_after.expect("samples after 50 s");
    assert_relative_eq!(after.base[0], sine_rms(SWAY, 500), max_relative = 1e-9);
    assert!(report.step);

    let report = RunReport::compute(&trajectory, None, "synthetic", &ReportOptions::default())
        .expect("report");
    assert_eq!(report.rms.platform[1], 0.0);
    assert!(!report.step);
    // wind statistics: a sine of amplitude √2 σ has standard deviation σ over whole periods
    let wind = report.wind.expect("wind columns");
    assert_relative_eq!(wind.mean[0], 15_000.0, max_relative = 1e-3);
    assert_relative_eq!(wind.std[0], 1_000.0, max_relative = 1e-3);
}

#[test]
fn write_run_report_writes_every_file_it_names_and_keeps_the_summary() {
    let dir = temp_dir("files");
    let trajectory = synthetic(7.9);
    std::fs::write(dir.join("trajectory.csv"), trajectory.to_csv()).expect("csv");
    let summary = json!({
        "scene": "fast-cabin",
        "run": "wind",
        "model": "reference",
        "outcome": {"status": "completed"},
        "settings": {"method": "adams", "t_end": T_END, "step": {"rtol": 1e-8}},
        "diagnostics": {"t_final": T_END, "state_events": [{"t": 1.0}]}
    });
    std::fs::write(dir.join("summary.json"), summary.to_string()).expect("summary");

    let report = write_run_report(&dir, &ReportOptions::default()).expect("report");
    assert_eq!(report.run, "wind");
    assert_eq!(report.verdict, Verdict::Bounded);
    let markdown = std::fs::read_to_string(dir.join(REPORT_FILE)).expect("report.md");
    let linked: Vec<&str> = markdown
        .split("](")
        .skip(1)
        .filter_map(|rest| rest.split(')').next())
        .collect();
    for file in [
        "wind.svg",
        "motion.svg",
        "leg-forces.svg",
        "leg-rate.svg",
        "leg-lengths.svg",
    ] {
        assert!(
            linked.contains(&file),
            "report.md does not link {file}: {linked:?}"
        );
    }
    assert_eq!(linked.len(), report.plots.len());
    for file in &linked {
        let svg = std::fs::read_to_string(dir.join(file)).expect("linked plot exists");
        assert!(svg.starts_with("<svg") && svg.contains("<text"), "{file}");
    }
    assert!(markdown.contains("| base, paper | 0.0940 | 0.122 | 0.279 | 1.68 | 1.32 | 0.00400 |"));
    assert!(
        markdown.contains("## Settings and diagnostics"),
        "settings section"
    );
    assert!(
        markdown.contains("| `step.rtol` | 1e-8 |"),
        "settings table"
    );

    // summary.json keeps its keys, and its RMS table is the one recomputed from trajectory.csv
    let merged: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).expect("summary"))
            .expect("json");
    assert_eq!(merged["settings"], summary["settings"]);
    assert_eq!(merged["outcome"], json!({"status": "completed"}));
    let stored: RunReport = serde_json::from_value(merged["report"].clone()).expect("report key");
    let reloaded = Trajectory::load(&dir.join("trajectory.csv")).expect("csv");
    let recomputed = RunReport::compute(&reloaded, Some(&summary), "x", &ReportOptions::default())
        .expect("report");
    // serde_json's default float parser may be 1 ulp off the shortest-round-trip text: 1e-15 relative
    let after = |r: &RunReport| r.rms_after.expect("samples after 50 s");
    let tables = [
        (stored.rms, recomputed.rms),
        (after(&stored), after(&recomputed)),
    ];
    for (s, r) in tables {
        for i in 0..6 {
            assert_relative_eq!(s.base[i], r.base[i], max_relative = 1e-15);
            assert_relative_eq!(s.platform[i], r.platform[i], max_relative = 1e-15);
        }
    }
    for (s, r) in stored.reduction.iter().zip(&recomputed.reduction) {
        match (s, r) {
            (Some(s), Some(r)) => assert_relative_eq!(*s, *r, max_relative = 1e-15),
            _ => assert_eq!(s, r),
        }
    }
    for key in ["rms", "rms_after", "reduction", "extremes", "verdict"] {
        assert!(merged["report"].get(key).is_some(), "report.{key}");
    }
    assert_eq!(
        merged["report"]["rms"]["base"].as_array().map(Vec::len),
        Some(6)
    );
    let table = console_table(&report);
    assert!(
        table.contains("reduction") && table.contains("verdict: bounded"),
        "{table}"
    );
    assert!(
        table.contains("legs: 7.7085–7.9085 m (stroke 7.1–8.6 m)"),
        "{table}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn divergence_comes_from_the_summary_or_the_stroke() {
    let dir = temp_dir("diverged");
    std::fs::write(dir.join("trajectory.csv"), synthetic(8.7).to_csv()).expect("csv");
    // no summary.json: the stroke excursion of leg 4 at t = 40 s decides
    let report = write_run_report(&dir, &ReportOptions::default()).expect("report");
    match &report.verdict {
        Verdict::Diverged { t, reason } => {
            assert_relative_eq!(*t, 40.0, epsilon = 1e-9);
            assert!(
                reason.contains("leg4") && reason.contains("above"),
                "{reason}"
            );
        }
        Verdict::Bounded => panic!("excursion missed"),
    }
    let created: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).expect("created"))
            .expect("json");
    assert_eq!(created["report"]["verdict"]["status"], "diverged");

    // an earlier failure of the run wins, with its own message
    let message = "at t = 12.5 s after 900 steps and 5400 evaluations: step size too small";
    let summary = json!({
        "outcome": {
            "status": "failed",
            "t": 12.5,
            "failure": {"kind": "step_size_underflow", "h": 1e-12, "rejected": 12},
            "message": message
        },
        "diagnostics": {"t_final": 12.5}
    });
    std::fs::write(dir.join("summary.json"), summary.to_string()).expect("summary");
    let report = write_run_report(&dir, &ReportOptions::default()).expect("report");
    assert_eq!(
        report.verdict,
        Verdict::Diverged {
            t: 12.5,
            reason: message.to_string()
        }
    );

    // an interrupted run (`stewart run` writes "running" first)
    let summary = json!({"outcome": {"status": "running"}, "diagnostics": {"t_final": 0.0}});
    std::fs::write(dir.join("summary.json"), summary.to_string()).expect("summary");
    let report = write_run_report(&dir, &ReportOptions::default()).expect("report");
    match &report.verdict {
        Verdict::Diverged { t, reason } => {
            assert_eq!(*t, 0.0);
            assert!(reason.contains("did not finish"), "{reason}");
        }
        Verdict::Bounded => panic!("an unfinished run is not bounded"),
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn step_runs_get_the_step_plots() {
    let dir = temp_dir("step");
    std::fs::write(dir.join("trajectory.csv"), synthetic(7.9).to_csv()).expect("csv");
    let options = ReportOptions {
        platform_step: Some([0.5, 0.0, 0.0]),
        typical_leg: Some("leg2".to_string()),
        ..ReportOptions::default()
    };
    let report = write_run_report(&dir, &options).expect("report");
    assert!(report.plots.contains(&"step-response.svg".to_string()));
    assert!(report.plots.contains(&"leg-force.svg".to_string()));
    assert!(!report.plots.contains(&"motion.svg".to_string()));
    let svg = std::fs::read_to_string(dir.join("leg-force.svg")).expect("leg-force.svg");
    assert!(svg.contains("leg2"));
    let unknown = ReportOptions {
        typical_leg: Some("leg9".to_string()),
        ..options
    };
    let e = write_run_report(&dir, &unknown)
        .expect_err("no leg9")
        .to_string();
    assert!(e.contains("no leg \"leg9\""), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_inputs_give_located_errors() {
    let dir = temp_dir("bad");
    let missing = write_run_report(&dir, &ReportOptions::default()).expect_err("no csv");
    assert!(missing.to_string().contains("trajectory.csv"), "{missing}");
    std::fs::write(dir.join("trajectory.csv"), "t,base.x\n0,0\n0.02,1e\n").expect("csv");
    let e = write_run_report(&dir, &ReportOptions::default()).expect_err("bad number");
    let path = dir.join("trajectory.csv");
    assert_eq!(
        e.to_string(),
        format!(
            "{}:3:6: column \"base.x\": \"1e\" is not a number",
            path.display()
        )
    );
    std::fs::write(dir.join("trajectory.csv"), synthetic(7.9).to_csv()).expect("csv");
    std::fs::write(dir.join("summary.json"), "{\"run\": ").expect("summary");
    let e = write_run_report(&dir, &ReportOptions::default())
        .expect_err("bad json")
        .to_string();
    assert!(e.contains("summary.json") && e.contains("line 1"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn options_for_a_scene_take_its_hexapod_and_a_ground_base_does_not_move() {
    let scene = model_spec::Scene::load(&model_spec::find_scene("fast-cabin").expect("shipped"))
        .expect("valid");
    let options = ReportOptions::for_scene(&scene);
    assert_eq!(options.base.as_deref(), Some("base"));
    assert_eq!(options.platform, "platform");
    assert_eq!(options.limits.stroke, [7.1, 8.6]);
    let path = model_spec::find_scene("rigid-base").expect("rigid-base is shipped");
    let rigid = model_spec::Scene::load(&path).expect("rigid-base is valid");
    assert_eq!(
        ReportOptions::for_scene(&rigid).base,
        None,
        "its hexapod stands on the ground"
    );

    let ground = ReportOptions {
        base: None,
        ..ReportOptions::default()
    };
    let report = RunReport::compute(&synthetic(7.9), None, "synthetic", &ground).expect("report");
    assert_eq!(report.rms.base, [0.0; 6]);
    assert_eq!(report.reduction[0], Some(0.0));
}

#[test]
fn a_summary_with_an_untyped_outcome_is_refused_naming_the_file() {
    let dir = temp_dir("untyped-outcome");
    std::fs::write(dir.join("trajectory.csv"), synthetic(7.9).to_csv()).expect("csv");
    // what `stewart` wrote before outcomes were typed
    let summary = json!({"outcome": "ok", "diagnostics": {"t_final": T_END}});
    std::fs::write(dir.join("summary.json"), summary.to_string()).expect("summary");
    let err = write_run_report(&dir, &ReportOptions::default())
        .expect_err("a string outcome")
        .to_string();
    assert!(
        err.contains("summary.json") && err.contains("older stewart"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A run whose legs oscillate at 0.7 Hz, leg 2 and the platform's Y with an amplitude that grows
/// tenfold over the last 5 s: the analysis finds the frequency, the leg and the growing component,
/// and its paragraph states nothing but what it computed (every number in it is one of the
/// analysis' own, formatted).
#[test]
fn a_divergence_is_described_by_what_its_trajectory_shows() {
    let (f, t_stop) = (0.7, 30.0);
    let t: Vec<f64> = (0..=(t_stop / DT).round() as usize)
        .map(|k| k as f64 * DT)
        .collect();
    let amplitude = |t: f64| 0.01 * 10f64.powf(((t - 25.0) / 5.0).max(0.0));
    let steady = |t: f64, phase: f64| 0.01 * (2.0 * PI * f * t + phase).sin();
    let growing = |t: f64, phase: f64| amplitude(t) * (2.0 * PI * f * t + phase).sin();
    let column = |name: &str, value: &dyn Fn(f64) -> f64| {
        (name.to_string(), t.iter().map(|&s| value(s)).collect())
    };
    let mut columns = vec![
        column("t", &|s| s),
        column("platform.x", &|_| 0.0),
        column("platform.y", &|s| growing(s, 0.3)),
        column("platform.z", &|_| -7.0),
        column("platform.rx", &|_| 0.0),
        column("platform.ry", &|_| 0.0),
        column("platform.rz", &|_| 0.0),
    ];
    for leg in 1..=6 {
        let name = format!("leg{leg}.length");
        columns.push(match leg {
            2 => column(&name, &|s| 7.8 + growing(s, 1.0)),
            _ => column(&name, &|s| 7.8 + steady(s, leg as f64)),
        });
        // a leg's columns come in threes (Trajectory::legs)
        columns.push(column(&format!("leg{leg}.rate"), &|_| 0.0));
        columns.push(column(&format!("leg{leg}.force"), &|_| -8_900.0));
    }
    let trajectory = Trajectory::from_columns("growing", columns).expect("valid");
    let growth = analyse_divergence(&trajectory, &ReportOptions::default(), t_stop, Some(0.1))
        .expect("enough samples");
    assert_eq!(growth.leg.as_deref(), Some("leg2"));
    let measured = growth.frequency_hz.expect("an oscillation");
    assert!((measured - f).abs() < 0.05, "{measured} Hz");
    let axes: Vec<&str> = growth.growing.iter().map(|g| g.0.as_str()).collect();
    assert_eq!(axes, ["Y"]);

    let mut computed = vec![
        format!("{:.2}", growth.t),
        format!("{:.1}", growth.window[1] - growth.window[0]),
        format!("{:.1}", growth.window[0]),
        format!("{:.1}", growth.window[1]),
        format!("{measured:.2}"),
        format!("{:.2}", measured * 0.1),
        "0.1".to_string(),
        format!("{:.1}", 0.5 / 0.1),
    ];
    computed.extend(growth.growing.iter().map(|g| format!("{:.1}", g.1)));
    let text = growth.describe().replace("leg2", "the leg");
    for number in text
        .split(|c: char| !(c.is_ascii_digit() || c == '.'))
        .map(|w| w.trim_matches('.'))
        .filter(|w| w.chars().any(|c| c.is_ascii_digit()))
    {
        assert!(
            computed.iter().any(|c| c == number),
            "{number} in {text:?} is none of the analysis' numbers {computed:?}"
        );
    }
    // without a controller there is no sampling to compare with
    let free = Growth {
        period: None,
        ..growth
    };
    assert!(!free.describe().contains("sampling"), "{}", free.describe());
}
