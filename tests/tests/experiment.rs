//! The paper's experiment on fast-cabin (docs/plant.md, "Runs") with the generated model: the wind
//! runs, the locked baseline, the step, the `wind` run's verdict, the controller's events, and what
//! a run writes. DOPRI5 with partitioning at tolerance 1e-6, except the `wind` verdict, which is
//! pinned as `stewart run` gives it (the default settings).

use std::path::PathBuf;

use model_spec::settings::{Run, Servo};
use model_spec::{find_scene, Scene};
use nalgebra::{UnitQuaternion, Vector3};
use runtime::constraints::ConstraintHandling;
use runtime::integrate::Method;
use runtime::sim::{prepare_experiment, simulate, Observer, Sample, SimulationSettings};
use runtime::{GeneratedModel, Model};
use stewart::output::{output_files, write_summary, Outcome, Summary, TrajectoryCsv};
use stewart::report::{self, ReportOptions, RunReport, Trajectory, Verdict};

fn scene(name: &str) -> Scene {
    Scene::load(&find_scene(name).expect("shipped")).expect("valid")
}

fn fast_cabin_run(name: &str) -> (Scene, Run) {
    let scene = scene("fast-cabin");
    let run = scene
        .settings
        .runs
        .iter()
        .find(|r| r.name == name)
        .expect("a docs/plant.md run")
        .clone();
    (scene, run)
}

fn settings(t_end: f64) -> SimulationSettings {
    let mut s = SimulationSettings {
        method: Method::Dopri5,
        handling: ConstraintHandling::Partitioning,
        t_end,
        ..SimulationSettings::default()
    };
    s.step.rtol = 1e-6;
    s.step.atol = 1e-6;
    s
}

fn out_dir(run: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("stewart-experiment-{}-{run}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

/// Runs `run` with `settings` as `stewart run` does (trajectory.csv, summary.json, report) into a
/// fresh directory.
fn run_and_report(run: &Run, settings: &SimulationSettings) -> (PathBuf, RunReport) {
    let simulated = match &run.scene {
        Some(name) => scene(name),
        None => scene("fast-cabin"),
    };
    let model = GeneratedModel::find(&simulated.name).expect("compiled in");
    let mut experiment = prepare_experiment(&model, &simulated, run).expect("prepared");
    if run.controller.is_some() {
        experiment.inputs.stop_outside_stroke(&simulated);
    }
    let dir = out_dir(&run.name);
    let (csv_path, summary_path) = output_files(&dir);
    let mut csv =
        TrajectoryCsv::create_with_wind(&csv_path, &simulated, experiment.inputs.wind().cloned())
            .expect("csv");
    let start = experiment.start.clone();
    let result = simulate(
        &model,
        &simulated,
        &mut experiment.inputs,
        &start,
        settings,
        &mut csv,
    );
    drop(csv);
    let (outcome, diagnostics) = match &result {
        Ok(done) => (Outcome::Completed, &done.diagnostics),
        Err(f) => (Outcome::failed(f), &f.last_good.diagnostics),
    };
    write_summary(
        &summary_path,
        &Summary {
            scene: "fast-cabin",
            run: &run.name,
            model: "generated",
            crate_version: "test",
            settings,
            outcome,
            diagnostics,
            setup: None,
            final_state: None,
        },
    )
    .expect("summary");
    let mut options = ReportOptions::for_scene(&simulated);
    options.platform_step = experiment.step;
    let report = report::write_run_report(&dir, &options).expect("report");
    (dir, report)
}

/// The platform's RMS deviation from its initial pose over every row of a trajectory CSV,
/// computed without the report's code (text split by commas, nalgebra's quaternions): X, Y, Z in
/// m from `platform.x …`, θx, θy, θz in deg from the rotation vector of `A(t) A(0)ᵀ`, the CSV
/// giving each `A` as its rotation vector `platform.rx …`.
fn platform_rms_by_hand(csv: &str) -> [f64; 6] {
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().expect("a header").split(',').collect();
    let columns = ["x", "y", "z", "rx", "ry", "rz"].map(|c| {
        let name = format!("platform.{c}");
        header
            .iter()
            .position(|h| *h == name)
            .expect("a platform column")
    });
    let rows: Vec<[f64; 6]> = lines
        .map(|line| {
            let cells: Vec<&str> = line.split(',').collect();
            columns.map(|c| cells[c].parse().expect("a number"))
        })
        .collect();
    let attitude = |r: &[f64; 6]| UnitQuaternion::from_scaled_axis(Vector3::new(r[3], r[4], r[5]));
    let first = rows[0];
    let mut sums = [0.0; 6];
    for row in &rows {
        let turn = (attitude(row) * attitude(&first).inverse()).scaled_axis();
        for a in 0..3 {
            sums[a] += (row[a] - first[a]).powi(2);
            sums[3 + a] += turn[a].to_degrees().powi(2);
        }
    }
    sums.map(|s| (s / rows.len() as f64).sqrt())
}

fn reductions(report: &RunReport) -> [f64; 3] {
    std::array::from_fn(|i| report.reduction[i].expect("platform moves"))
}

#[test]
fn wind_fast_is_bounded_and_reduces_x_y_5_times_and_z_30_times() {
    let (_, run) = fast_cabin_run("wind-fast");
    let (dir, report) = run_and_report(&run, &settings(run.t_end));
    let r = reductions(&report);
    eprintln!("wind-fast reductions X Y Z {r:?} (paper: more than 15)");
    assert_eq!(report.verdict, Verdict::Bounded);
    assert!(report.t_range[1] >= 200.0 - 1e-9);
    let e = report.extremes.as_ref().expect("legs");
    assert!(e.excursions.is_empty() && e.min_length.value > 7.1 && e.max_length.value < 8.6);
    assert!(r[0] >= 5.0 && r[1] >= 5.0 && r[2] >= 30.0, "{r:?}");

    // report.md and every plot it names exist
    let markdown = std::fs::read_to_string(dir.join(report::REPORT_FILE)).expect("report.md");
    assert!(!report.plots.is_empty());
    for plot in &report.plots {
        assert!(
            markdown.contains(plot.as_str()),
            "{plot} named in report.md"
        );
        assert!(dir.join(plot).is_file(), "{plot} written");
    }
    // summary.json's RMS is the one computed here from trajectory.csv alone
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    let csv = std::fs::read_to_string(dir.join("trajectory.csv")).expect("csv");
    let by_hand = platform_rms_by_hand(&csv);
    let stored = &summary["report"]["rms"]["platform"];
    for (i, want) in by_hand.iter().enumerate() {
        let v = stored[i].as_f64().expect("a number");
        assert!(
            (v - want).abs() <= 1e-9 * want.abs(),
            "{i}: summary.json {v}, by hand {want}"
        );
    }
    let trajectory = Trajectory::load(&dir.join("trajectory.csv")).expect("csv");
    assert!(
        trajectory.wind().is_some(),
        "wind columns in trajectory.csv"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn model_feedforward_reduces_x_y_z_20_times() {
    let (_, run) = fast_cabin_run("wind-model-ff");
    let (dir, report) = run_and_report(&run, &settings(run.t_end));
    let r = reductions(&report);
    eprintln!("wind-model-ff reductions X Y Z {r:?}");
    assert_eq!(report.verdict, Verdict::Bounded);
    assert!(r.iter().all(|&f| f >= 20.0), "{r:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn locked_legs_carry_the_platform_with_the_base() {
    let (_, run) = fast_cabin_run("wind-locked");
    let (dir, report) = run_and_report(&run, &settings(run.t_end));
    let r = reductions(&report);
    eprintln!("wind-locked ratios X Y Z {r:?}");
    // the platform rides with the base: its translation is the base's plus the tilt's lever arm
    assert!(
        (0.7..=1.4).contains(&r[0]) && (0.7..=1.4).contains(&r[1]),
        "{r:?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn step_x_reaches_the_target_within_10_s_and_the_leg_force_converges() {
    let (_, run) = fast_cabin_run("step-x");
    let (dir, report) = run_and_report(&run, &settings(run.t_end));
    assert_eq!(report.verdict, Verdict::Bounded);
    let trajectory = Trajectory::load(&dir.join("trajectory.csv")).expect("csv");
    let (t, x) = (trajectory.time(), trajectory.require("platform.x").unwrap());
    let x0 = x[0];
    let worst_after_10 = t
        .iter()
        .zip(x)
        .filter(|(&t, _)| t >= 10.0)
        .map(|(_, &x)| (x - x0 - 0.5).abs())
        .fold(0.0, f64::max);
    eprintln!("step-x: largest |x − target| after 10 s {worst_after_10:.2e} m");
    assert!(worst_after_10 < 0.01, "{worst_after_10}");
    // Fig. 14: the force settles: over the last 5 s it moves by less than 5 % of its value and a
    // tenth of its swing in the first 5 s (what remains follows the base's lightly damped 0.2 Hz
    // sway)
    let spread = |force: &[f64], from: f64, to: f64| {
        let (lo, hi) = t
            .iter()
            .zip(force)
            .filter(|(&t, _)| t >= from && t < to)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), (_, &f)| {
                (a.min(f), b.max(f))
            });
        hi - lo
    };
    for leg in trajectory.legs() {
        let force = trajectory.require(&format!("{leg}.force")).unwrap();
        let end = force[force.len() - 1];
        let (early, late) = (spread(force, 0.0, 5.0), spread(force, 25.0, 31.0));
        eprintln!(
            "step-x {leg}: force {end:.0} N, swing {early:.0} N in 0–5 s, {late:.0} N in 25–30 s"
        );
        assert!(late < 0.05 * end.abs() && late < 0.1 * early, "{leg}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The README's headline: the paper's `wind` run (T = 0.1 s), simulated as `stewart run
/// fast-cabin` does (the default settings), diverges when leg 3 passes the top of its stroke just
/// before t = 57 s, after growing from a bounded start.
#[test]
fn wind_diverges_when_leg3_leaves_its_stroke_before_57_s() {
    let (_, run) = fast_cabin_run("wind");
    let defaults = SimulationSettings {
        t_end: run.t_end,
        ..SimulationSettings::default()
    };
    let (dir, report) = run_and_report(&run, &defaults);
    eprintln!("wind: {:?}", report.verdict);
    let Verdict::Diverged { t, reason } = &report.verdict else {
        panic!("wind stays bounded: {:?}", report.verdict);
    };
    assert!((56.9..57.0).contains(t), "diverged at t = {t} s");
    assert!(reason.contains("leg3 left the stroke"), "{reason}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    let outcome = &summary["outcome"];
    assert_eq!(outcome["status"], "failed", "{outcome}");
    assert_eq!(
        (
            &outcome["failure"]["kind"],
            &outcome["failure"]["leg"],
            &outcome["failure"]["side"]
        ),
        (&"left_stroke".into(), &3.into(), &"above".into()),
        "{outcome}"
    );

    let trajectory = Trajectory::load(&dir.join("trajectory.csv")).expect("csv");
    let time = trajectory.time();
    let t_last = time[trajectory.len() - 1];
    // the last sample is at most one output interval before the stop
    assert!(
        t - t_last <= defaults.output_interval + 1e-9,
        "{t} vs {t_last}"
    );
    let lengths: Vec<&[f64]> = trajectory
        .legs()
        .iter()
        .map(|leg| trajectory.require(&format!("{leg}.length")).unwrap())
        .collect();
    // every sample inside the stroke, leg 3 within 5 cm of its top at the end
    let (lo, hi) = (7.1, 8.6);
    assert!(lengths
        .iter()
        .all(|l| l.iter().all(|x| (lo..=hi).contains(x))));
    assert!(hi - lengths[2][trajectory.len() - 1] < 0.05);
    // and it grew: the largest spread of a leg length in the last 5 s is more than twice that
    // of the first 20 s
    let spread = |from: f64, to: f64| {
        lengths
            .iter()
            .map(|l| {
                let v: Vec<f64> = time
                    .iter()
                    .zip(*l)
                    .filter(|(&s, _)| s >= from && s < to)
                    .map(|(_, &x)| x)
                    .collect();
                v.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
                    - v.iter().cloned().fold(f64::INFINITY, f64::min)
            })
            .fold(0.0, f64::max)
    };
    let (early, late) = (spread(0.0, 20.0), spread(t_last - 5.0, t_last + 1.0));
    eprintln!("wind: leg length spread {early:.3} m in 0–20 s, {late:.3} m in the last 5 s");
    assert!(late > 2.0 * early, "{late} vs {early}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Records the time and the first leg's force of every output sample.
struct Forces(Vec<(f64, f64)>);

impl Observer for Forces {
    fn sample(&mut self, s: &Sample<'_>) -> std::io::Result<()> {
        self.0.push((s.t, s.u[0]));
        Ok(())
    }
}

#[test]
fn a_sampled_servo_applies_the_previous_force_until_the_lag_and_the_new_one_after() {
    let (scene, mut run) = fast_cabin_run("wind");
    let controller = run.controller.as_mut().expect("controlled");
    // the sampled servo diverges within about a second from T = 0.02 s up (`stewart study`); at
    // T = 0.01 s (the lag capped at the period, as the study does) it holds
    controller.servo = Servo::Sampled;
    controller.period = 0.01;
    controller.lag = 0.01;
    let (period, lag) = (controller.period, controller.lag);
    let model = GeneratedModel::find("fast-cabin").expect("compiled in");
    assert_eq!(model.layout().actuators(), 6);
    let mut experiment = prepare_experiment(&model, &scene, &run).expect("prepared");
    let mut settings = settings(1.0);
    settings.output_interval = 0.002;
    let mut forces = Forces(Vec::new());
    let start = experiment.start.clone();
    simulate(
        &model,
        &scene,
        &mut experiment.inputs,
        &start,
        &settings,
        &mut forces,
    )
    .expect("runs");
    // window k: (kT + lag, (k+1)T + lag]; at kT + lag itself the old force still applies
    let window = |t: f64| ((t - lag) / period - 1e-6).ceil() as i64 - 1;
    let mut by_window: std::collections::BTreeMap<i64, Vec<f64>> = Default::default();
    for &(t, u) in &forces.0 {
        by_window.entry(window(t)).or_default().push(u);
    }
    let values: Vec<(i64, f64)> = by_window
        .iter()
        .map(|(&k, us)| {
            assert!(
                us.iter().all(|&u| u == us[0]),
                "window {k}: one held force, got {us:?}"
            );
            (k, us[0])
        })
        .collect();
    assert!(values.len() >= 90);
    // each update brings a new force (the wind moves the base and the legs), but for the start:
    // before the first lag u = u_ff, and the samples at t = 0 and at the first lag see the base
    // still (nearly) at rest
    let changes = values.windows(2).filter(|w| w[0].1 != w[1].1).count();
    assert!(
        changes + 3 >= values.len(),
        "{changes} changes in {} windows",
        values.len()
    );
}
