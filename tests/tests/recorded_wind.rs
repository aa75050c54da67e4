//! A run's wind replayed from a record (`wind_record`): what the dynamics gets is the record's
//! linear interpolation, between rows too; a time a record that does not repeat lacks stops the
//! run, naming the file and the time, and a run longer than such a record is refused at set-up.
//! fast-cabin's `wind-record` run with the generated model.

use std::path::Path;
use std::sync::Arc;

use model_spec::record::LoadRecord;
use model_spec::settings::Run;
use model_spec::{find_scene, Scene};
use runtime::sim::{
    prepare_experiment, simulate, FailureKind, InputError, Inputs, NoOutput, SimulationSettings,
};
use runtime::GeneratedModel;

fn wind_record_run() -> (Scene, Run) {
    let scene = Scene::load(&find_scene("fast-cabin").expect("shipped")).expect("valid");
    let run = scene.run("wind-record").expect("a fast-cabin run").clone();
    (scene, run)
}

/// The rows of the shipped record, read here on their own: `(t, [fx, fy, fz])`.
fn shipped_rows() -> Vec<(f64, [f64; 3])> {
    let path = model_spec::scenes_dir().join("records/wind-sine.csv");
    let text = std::fs::read_to_string(path).expect("the shipped record");
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with('t'))
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().expect("a number")).collect();
            (v[0], [v[1], v[2], v[3]])
        })
        .collect()
}

/// The force at `t` interpolated linearly between the rows around it, the record repeating every
/// `period`.
fn interpolated(rows: &[(f64, [f64; 3])], period: f64, t: f64) -> [f64; 3] {
    let t = t % period;
    let k = rows.iter().rposition(|(ti, _)| *ti <= t).expect("t ≥ 0");
    let ((t0, f0), (t1, f1)) = (rows[k], rows[k + 1]);
    let s = (t - t0) / (t1 - t0);
    std::array::from_fn(|a| f0[a] + s * (f1[a] - f0[a]))
}

#[test]
fn the_dynamics_gets_the_records_interpolation_between_its_rows() {
    let (scene, run) = wind_record_run();
    let model = GeneratedModel::find(&scene.name).expect("compiled in");
    let mut experiment = prepare_experiment(&model, &scene, &run).expect("prepared");
    let base = scene.body_index("base").expect("the wind's body");
    let q = scene.initial_coordinates();
    let qd = vec![0.0; q.len()];
    let rows = shipped_rows();
    assert_eq!(rows.len(), 20_001);
    // between rows (every 1 ms), and past the 20 s period (the record repeats)
    for t in [0.0004, 3.7005, 12.3456, 19.9997, 25.0007, 137.4321] {
        let mut out = vec![0.0; q.len()];
        experiment
            .inputs
            .add_forces(t, &q, &qd, &mut out)
            .expect("a repeating record covers every time");
        let expected = interpolated(&rows, 20.0, t);
        for axis in 0..3 {
            let applied = out[7 * base + axis];
            assert!(
                (applied - expected[axis]).abs() <= 1e-9 * expected[axis].abs(),
                "t = {t} s, axis {axis}: {applied} N applied, {} N interpolated",
                expected[axis]
            );
        }
        // at the centre of mass, without torque: nothing on the Euler parameters, nothing on
        // any other body
        for (i, value) in out.iter().enumerate() {
            if !(7 * base..7 * base + 3).contains(&i) {
                assert!(value.abs() < 1e-9, "t = {t} s: entry {i} is {value}");
            }
        }
        let wind = experiment.inputs.wind().expect("a wind");
        assert_eq!(wind.force(t), Ok(base_force(&out, base)));
    }
}

/// The base's applied force in `out`.
fn base_force(out: &[f64], base: usize) -> [f64; 3] {
    [out[7 * base], out[7 * base + 1], out[7 * base + 2]]
}

/// A record of 1 s that does not repeat, named `short.csv`: 15 kN on each axis, rising to 16 kN.
fn one_second() -> Arc<LoadRecord> {
    let text = "t,fx,fy,fz\n0,15000,15000,15000\n1,16000,16000,16000\n";
    Arc::new(LoadRecord::from_csv_str(text, Path::new("short.csv")).expect("valid"))
}

#[test]
fn a_record_that_does_not_repeat_must_cover_the_run() {
    let (scene, mut run) = wind_record_run();
    let model = GeneratedModel::find(&scene.name).expect("compiled in");
    run.wind_record = Some(one_second());
    run.t_end = 2.0;
    let error = prepare_experiment(&model, &scene, &run)
        .err()
        .expect("refused at set-up");
    assert_eq!(
        error.to_string(),
        "run wind-record: its wind_record is too short: short.csv: t = 2 s is outside the \
         record's 0 … 1 s (a file with the line `#! repeat` repeats)"
    );

    // covered: the run goes, and a time past the record (e.g. `stewart run --t-end`) stops it
    run.t_end = 1.0;
    let mut experiment = prepare_experiment(&model, &scene, &run).expect("covered");
    let q = scene.initial_coordinates();
    let qd = vec![0.0; q.len()];
    let mut out = vec![0.0; q.len()];
    experiment
        .inputs
        .add_forces(0.25, &q, &qd, &mut out)
        .expect("inside");
    let base = scene.body_index("base").expect("the wind's body");
    assert_eq!(base_force(&out, base), [15_250.0; 3]);
    match experiment.inputs.add_forces(1.5, &q, &qd, &mut out) {
        Err(InputError::Record(e)) => assert_eq!(
            e.to_string(),
            "short.csv: t = 1.5 s is outside the record's 0 … 1 s (a file with the line \
             `#! repeat` repeats)"
        ),
        other => panic!("not an out-of-range error: {other:?}"),
    }
    let settings = SimulationSettings {
        t_end: 1.1,
        ..SimulationSettings::default()
    };
    let failure = simulate(
        &model,
        &scene,
        &mut experiment.inputs,
        &experiment.start,
        &settings,
        &mut NoOutput,
    )
    .expect_err("the record ends at 1 s");
    assert_eq!(failure.error.kind(), FailureKind::Inputs);
    let message = failure.error.to_string();
    assert!(
        message.contains("short.csv: t = ") && message.contains("outside the record's 0 … 1 s"),
        "{message}"
    );
    assert!(
        failure.last_good.state.t <= 1.0 && failure.last_good.state.t > 0.9,
        "stopped at {} s",
        failure.last_good.state.t
    );
}
