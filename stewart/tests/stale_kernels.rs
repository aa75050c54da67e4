//! A scene file edited without a rebuild: fast-cabin with one joint point moved (the platform's
//! first point turned by 1°) and its name kept, so that kernels of that name are compiled in but
//! were generated from the shipped file. Every command notices (the fingerprint differs), says so
//! on standard error with the rebuild command, and runs on the reference model; asking for the
//! generated model is an error.

use std::path::PathBuf;
use std::process::Output;

mod common;
use common::{json_of, out_dir, stewart};

/// The edited copy of fast-cabin.toml, in a folder of its own.
fn moved_joint_point(name: &str) -> PathBuf {
    let shipped = model_spec::find_scene("fast-cabin").expect("fast-cabin is shipped");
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
    assert_ne!(
        edited, text,
        "the platform angles are where this test expects them"
    );
    let dir = out_dir(name);
    std::fs::create_dir_all(&dir).expect("folder");
    let path = dir.join("fast-cabin.toml");
    std::fs::write(&path, edited).expect("write the edited scene");
    path
}

/// Asserts that `output` carries the note on stale kernels and the rebuild command.
fn assert_stale_note(output: &Output) {
    let err = String::from_utf8_lossy(&output.stderr);
    assert!(
        err.contains(
            "note: the generated kernels of `fast-cabin` were generated from another version"
        ) && err.contains("cargo build --release"),
        "{err}"
    );
}

#[test]
fn eval_notes_stale_kernels_uses_the_reference_and_refuses_them_when_asked() {
    let path = moved_joint_point("stale-eval");
    let path = path.to_str().expect("utf-8 path");
    let output = stewart(&["eval", path]);
    assert_stale_note(&output);
    assert_eq!(json_of(&output)["model"], "reference");

    let asked = stewart(&["eval", path, "--model", "generated"]);
    assert_eq!(asked.status.code(), Some(1));
    let err = String::from_utf8_lossy(&asked.stderr);
    assert!(err.contains("another version"), "{err}");

    // the shipped file itself runs on its kernels, without a note
    let shipped = stewart(&["eval", "fast-cabin"]);
    assert!(!String::from_utf8_lossy(&shipped.stderr).contains("note:"));
    assert_eq!(json_of(&shipped)["model"], "generated");
}

#[test]
fn run_notes_stale_kernels_and_records_the_reference_model() {
    let path = moved_joint_point("stale-run");
    let out = path.parent().expect("folder").join("out");
    let output = stewart(&[
        "run",
        path.to_str().expect("utf-8 path"),
        "--run",
        "held",
        "--t-end",
        "0.05",
        "--out",
        out.to_str().expect("utf-8 path"),
        "--quiet",
    ]);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    assert_stale_note(&output);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).expect("summary"))
            .expect("JSON");
    assert_eq!(summary["model"], "reference");
    assert_eq!(summary["outcome"]["status"], "completed");
}

#[test]
fn precision_notes_stale_kernels_and_leaves_the_generated_ladder_out() {
    let path = moved_joint_point("stale-precision");
    let out = path.parent().expect("folder").join("out");
    let output = stewart(&[
        "precision",
        path.to_str().expect("utf-8 path"),
        "--run",
        "held",
        "--kick",
        "--t-end",
        "0.05",
        "--reference-t-end",
        "0",
        "--repeats",
        "1",
        "--json",
        "--out",
        out.to_str().expect("utf-8 path"),
    ]);
    assert_stale_note(&output);
    let report = json_of(&output);
    assert_eq!(report["reference"]["model"], "reference");
    let points = report["points"].as_array().expect("points");
    assert!(
        points.iter().all(|p| p["model"] != "generated"),
        "{points:?}"
    );
}

#[test]
fn bench_notes_stale_kernels_and_times_the_reference_alone() {
    let path = moved_joint_point("stale-bench");
    let out = path.with_file_name("bench");
    let output = stewart(&[
        "bench",
        path.to_str().expect("utf-8 path"),
        "--seconds",
        "0.05",
        "--out",
        out.to_str().expect("utf-8 path"),
        "--json",
    ]);
    assert_stale_note(&output);
    let report = json_of(&output);
    let kernels = report["kernels"].as_array().expect("kernels");
    assert_eq!(kernels.len(), 8);
    for k in kernels {
        assert!(k["generated_ns"].is_null() && k["flops"].is_null(), "{k}");
        assert!(k["reference_ns"].as_f64().expect("number") > 0.0, "{k}");
    }
    let markdown = std::fs::read_to_string(out.join("bench.md")).expect("bench.md written");
    assert!(
        markdown.contains("Without generated kernels the targets cannot be judged"),
        "{markdown}"
    );
}
