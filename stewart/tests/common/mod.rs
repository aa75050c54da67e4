//! What the command-line tests share: running the `stewart` binary, reading its JSON, a fresh
//! output folder. Each test binary uses part of it.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

/// Runs the `stewart` binary with `args`.
pub fn stewart(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_stewart"))
        .args(args)
        .output()
        .expect("the stewart binary runs")
}

/// The JSON a successful run printed (fails the test with its stderr otherwise).
pub fn json_of(output: &Output) -> Value {
    assert!(
        output.status.success(),
        "stewart failed: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    serde_json::from_slice(&output.stdout).expect("stdout is JSON")
}

/// An empty output folder in the target directory, unique per test: files found there afterwards
/// were written by the test.
pub fn out_dir(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// The lines of a results file (`stewart sweep`).
pub fn lines(path: &Path) -> Vec<String> {
    std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .lines()
        .map(str::to_string)
        .collect()
}

/// A result line without its wall time, the one value that may differ between runs.
pub fn without_wall(line: &str) -> String {
    let mut value: Value = serde_json::from_str(line).expect("a JSON line");
    value
        .as_object_mut()
        .expect("an object")
        .remove("wall_s")
        .expect("the sweep keeps wall times");
    value.to_string()
}

/// The lines of a results file in sweep order, without wall times.
pub fn canonical(path: &Path) -> Vec<String> {
    let mut lines: Vec<(u64, String)> = lines(path)
        .iter()
        .map(|l| {
            let index = serde_json::from_str::<Value>(l).expect("JSON")["index"]
                .as_u64()
                .expect("an index");
            (index, without_wall(l))
        })
        .collect();
    lines.sort();
    lines.into_iter().map(|(_, l)| l).collect()
}
