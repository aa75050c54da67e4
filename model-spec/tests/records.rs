//! The shipped load record `scenes/records/wind-sine.csv`: fast-cabin's mean wind (15 kN on each
//! world axis) plus a 1 kN sine at 0.05 Hz on X, Y and Z, sampled every 1 ms over one period
//! (20 s) and repeating. The file must be what [`wind_sine`] writes; after a deliberate change,
//! refresh it with `STEWART_OVERWRITE_SNAPSHOTS=1 cargo test -p model-spec --test records`.

use std::f64::consts::TAU;
use std::path::PathBuf;

use model_spec::record::LoadRecord;

/// Mean force per axis, N (fast-cabin's `[wind] mean`).
const MEAN: f64 = 15_000.0;
/// Amplitude of the sine, N.
const AMPLITUDE: f64 = 1_000.0;
/// Frequency of the sine, Hz.
const FREQUENCY: f64 = 0.05;
/// Sampling interval, ms.
const STEP_MS: u32 = 1;

fn force(t: f64) -> f64 {
    MEAN + AMPLITUDE * (TAU * FREQUENCY * t).sin()
}

/// The record's text: one period, the last row equal to the first.
fn wind_sine() -> String {
    let period_ms = (1000.0 / FREQUENCY) as u32;
    let mut text = format!(
        "# fast-cabin's mean wind plus a {AMPLITUDE} N sine at {FREQUENCY} Hz on X, Y and Z, every \
         {STEP_MS} ms over one period; written by model-spec/tests/records.rs\n#! repeat\nt,fx,fy,fz\n"
    );
    for ms in (0..=period_ms).step_by(STEP_MS as usize) {
        let t = f64::from(ms) / 1000.0;
        // the sine of the whole period's end is that of its start: the loop is seamless
        let f = if ms == period_ms {
            force(0.0)
        } else {
            force(t)
        };
        text += &format!("{t:.3},{f:.3},{f:.3},{f:.3}\n");
    }
    text
}

fn path() -> PathBuf {
    model_spec::scenes_dir().join("records/wind-sine.csv")
}

#[test]
fn the_shipped_record_is_current() {
    let expected = wind_sine();
    if std::env::var_os("STEWART_OVERWRITE_SNAPSHOTS").is_some() {
        std::fs::write(path(), &expected).expect("write the record");
        return;
    }
    let current = std::fs::read_to_string(path()).unwrap_or_default();
    assert!(
        current == expected,
        "{} is stale; refresh it with STEWART_OVERWRITE_SNAPSHOTS=1 cargo test -p model-spec \
         --test records",
        path().display()
    );
}

#[test]
fn the_shipped_record_replays_its_sine() {
    let record = LoadRecord::load(&path()).unwrap_or_else(|e| panic!("{e}"));
    assert!(record.repeats);
    assert_eq!(record.time_range(), (0.0, 20.0));
    assert!(record.torques.is_none());
    // linear interpolation of the sine between 1 ms samples: within h²/8 max|f''| ≈ 1.2e-5 N, plus
    // the file's rounding to 1 mN
    let bound = 1e-3_f64.powi(2) / 8.0 * AMPLITUDE * (TAU * FREQUENCY).powi(2) + 5e-4;
    for t in [
        0.0, 0.0004, 3.7005, 5.0, 12.3456, 19.9999, 20.0, 25.0, 123.4567, 7200.25,
    ] {
        let (f, torque) = record.at(t).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(torque, [0.0; 3]);
        for (axis, value) in f.iter().enumerate() {
            assert!(
                (value - force(t)).abs() <= bound,
                "t = {t} s, axis {axis}: {value} N against {} N",
                force(t)
            );
        }
    }
}

#[test]
fn the_shipped_record_is_fast_cabins_mean_wind_plus_the_sine_and_its_wind_record_run_replays_it() {
    let scene = model_spec::Scene::load(&model_spec::scenes_dir().join("fast-cabin.toml"))
        .unwrap_or_else(|e| panic!("{e}"));
    let wind = scene.settings.wind.as_ref().expect("fast-cabin has a wind");
    assert_eq!(wind.mean, nalgebra::Vector3::repeat(MEAN));
    let record = LoadRecord::load(&path()).unwrap_or_else(|e| panic!("{e}"));
    // over its whole period the sine averages out (up to the file's rounding to 1 mN)
    let (mean, torque) = record.mean();
    assert_eq!(torque, [0.0; 3]);
    for m in mean {
        assert!((m - MEAN).abs() < 1e-3, "mean {m} N");
    }
    let run = scene.run("wind-record").unwrap_or_else(|e| panic!("{e}"));
    let replayed = run
        .wind_record
        .as_deref()
        .expect("the run replays a record");
    assert_eq!(replayed.file, path());
    assert_eq!(replayed, &record);
}
