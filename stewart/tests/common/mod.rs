//! What the command-line tests share: running the `stewart` binary, reading its JSON, a fresh
//! output folder. Each test binary uses part of it.
#![allow(dead_code)]

use std::path::PathBuf;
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
