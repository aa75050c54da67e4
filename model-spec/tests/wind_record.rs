//! A run's `wind_record` (a CSV file relative to the scene file) and a sweep's `wind_record` axis
//! (files relative to the sweep file): read when the file is, errors at the key (a missing file)
//! or in the record (a bad row, with its line), and the sweep's fingerprint covers the records'
//! content.

use std::path::{Path, PathBuf};

use model_spec::overrides::Override;
use model_spec::sweep::Sweep;
use model_spec::Scene;

/// One body `b`, a `[wind]` on it and a run `go` with the wind and `extra` (line 10 onwards).
fn scene_text(extra: &str) -> String {
    format!(
        "[[bodies]]\nname = \"b\"\nmass = 1.0\ninertia = [1, 1, 1]\n\n[[runs]]\nname = \"go\"\n\
         t_end = 2.0\nwind = true\n{extra}\n\n[wind]\nbody = \"b\"\nseed = 1\n\
         mean = [1, 0, 0]\nstd = [0.1, 0, 0]\nu10 = 8.0\nfrequencies = 8\n\
         frequency_range = [0.01, 1.0]\n"
    )
}

/// A fresh folder with `files` (name, text) in it.
fn folder(name: &str, files: &[(&str, &str)]) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("stewart-{name}-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    std::fs::create_dir_all(dir.join("r")).expect("a folder");
    for (file, text) in files {
        std::fs::write(dir.join(file), text).expect("written");
    }
    dir
}

const GUST: &str = "t,fx,fy,fz\n0,0,0,0\n2,100,-20,4\n";

fn errors(path: &Path) -> Vec<String> {
    match Scene::load(path) {
        Ok(_) => panic!("{} accepted", path.display()),
        Err(e) => e.errors.iter().map(ToString::to_string).collect(),
    }
}

#[test]
fn a_run_replays_a_record_beside_the_scene_file() {
    let dir = folder(
        "wind-record-ok",
        &[
            ("scene.toml", &scene_text("wind_record = \"r/gust.csv\"")),
            ("r/gust.csv", GUST),
        ],
    );
    let scene = Scene::load(&dir.join("scene.toml")).unwrap_or_else(|e| panic!("{e}"));
    let run = &scene.settings.runs[0];
    let record = run.wind_record.as_ref().expect("a record");
    assert_eq!(record.file, dir.join("r/gust.csv"));
    assert_eq!(record.at(0.5), Ok(([25.0, -5.0, 1.0], [0.0; 3])));
    // the wind keeps its body and seed
    assert_eq!(run.wind.as_ref().map(|w| (w.body, w.seed)), Some((0, 1)));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_missing_record_is_an_error_at_the_key_and_a_bad_row_at_its_line() {
    let dir = folder(
        "wind-record-bad",
        &[
            ("missing.toml", &scene_text("wind_record = \"r/none.csv\"")),
            ("bad.toml", &scene_text("wind_record = \"r/bad.csv\"")),
            ("r/bad.csv", "t,fx,fy,fz\n0,0,0,0\n1,2,x,0\n"),
            (
                "fluctuation.toml",
                &scene_text("wind_record = \"r/gust.csv\"\nwind_fluctuation = false"),
            ),
            ("r/gust.csv", GUST),
        ],
    );
    let missing = errors(&dir.join("missing.toml"));
    assert_eq!(missing.len(), 1, "{missing:?}");
    let at_key = format!(
        "{}:10:15: run \"go\": wind_record: cannot read the record {}: ",
        dir.join("missing.toml").display(),
        dir.join("r/none.csv").display()
    );
    assert!(missing[0].starts_with(&at_key), "{missing:?}");

    assert_eq!(
        errors(&dir.join("bad.toml")),
        [format!(
            "{}:10:15: run \"go\": wind_record: the record {}:3:5: fy: expected a finite number, \
             got `x`",
            dir.join("bad.toml").display(),
            dir.join("r/bad.csv").display()
        )]
    );
    assert_eq!(
        errors(&dir.join("fluctuation.toml")),
        [format!(
            "{}:11:20: run \"go\": wind_fluctuation does not apply to a wind_record",
            dir.join("fluctuation.toml").display()
        )]
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn wind_record_needs_the_wind() {
    let dir = folder(
        "wind-record-needs-wind",
        &[
            (
                "scene.toml",
                &scene_text("wind_record = \"r/gust.csv\"").replace("wind = true\n", ""),
            ),
            ("r/gust.csv", GUST),
        ],
    );
    // without the wind the record is not read
    assert_eq!(
        errors(&dir.join("scene.toml")),
        [format!(
            "{}:9:15: run \"go\": wind_record needs wind = true",
            dir.join("scene.toml").display()
        )]
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_sweep_varies_the_record_and_its_fingerprint_covers_the_content() {
    let sweep_text = "scene = \"scene.toml\"\nrun = \"go\"\n[[cases]]\n\
                      wind_record = [\"r/a.csv\", \"r/b.csv\"]\n";
    let dir = folder(
        "wind-record-sweep",
        &[
            ("scene.toml", &scene_text("")),
            ("r/a.csv", GUST),
            ("r/b.csv", &GUST.replace("100", "200")),
            ("s.toml", sweep_text),
        ],
    );
    let load = || Sweep::load(&dir.join("s.toml")).unwrap_or_else(|e| panic!("{e}"));
    let before = load();
    let labels: Vec<String> = before.cases.iter().map(|c| c.label()).collect();
    assert_eq!(
        labels,
        ["run=go wind_record=r/a.csv", "run=go wind_record=r/b.csv"]
    );
    let forces: Vec<f64> = before
        .cases
        .iter()
        .map(|c| c.run.wind_record.as_ref().expect("a record").at(1.0))
        .map(|at| at.expect("covered").0[0])
        .collect();
    assert_eq!(forces, [50.0, 100.0]);
    assert!(matches!(
        &before.cases[1].overrides[..],
        [Override::WindRecord { file, .. }] if file == "r/b.csv"
    ));
    assert_eq!(load().fingerprint, before.fingerprint, "the same files");

    // one number of one record changed: the same cases (ids), another fingerprint
    std::fs::write(dir.join("r/b.csv"), GUST.replace("100", "201")).expect("written");
    let after = load();
    assert_eq!(
        after.cases.iter().map(|c| &c.id).collect::<Vec<_>>(),
        before.cases.iter().map(|c| &c.id).collect::<Vec<_>>()
    );
    assert_ne!(after.fingerprint, before.fingerprint, "a record changed");

    // a missing file is located at its value
    std::fs::write(dir.join("s.toml"), sweep_text.replace("r/b.csv", "r/c.csv")).expect("written");
    let e = Sweep::load(&dir.join("s.toml")).expect_err("a missing record");
    let e: Vec<String> = e.errors.iter().map(ToString::to_string).collect();
    assert_eq!(e.len(), 1, "{e:?}");
    let expected = format!(
        "{}:4:27: wind_record: cannot read the record {}: ",
        dir.join("s.toml").display(),
        dir.join("r/c.csv").display()
    );
    assert!(e[0].starts_with(&expected), "{e:?}");
    std::fs::remove_dir_all(&dir).ok();
}
