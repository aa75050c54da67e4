//! The build script as a process. This test binary includes `build.rs` and, started again with
//! [`AS_BUILD_SCRIPT`] set, runs its `main` in the environment cargo gives a build script: what is
//! checked is what the build script itself prints and its exit code, not a library call.
//!
//! With a bad scene in `STEWART_SCENES` the build must stop with every error located as
//! `stewart check` prints it (`file:line:column` where there is one), exit with 1, show no panic,
//! and leave the output folder as it was.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::Instant;

#[path = "../build.rs"]
mod build_script;

/// Set in the child process: be the build script.
const AS_BUILD_SCRIPT: &str = "GENERATED_TEST_AS_BUILD_SCRIPT";

/// Two mistakes, one with a source location (the unknown body) and one without (the mass).
const BAD_SCENE: &str = r#"[[bodies]]
name = "b"
mass = -1.0
inertia = [1, 1, 1]

[[joints]]
name = "j"
type = "spherical"
body_i = "ground"
body_j = "nowhere"
point_i = [0, 0, 0]
point_j = [0, 0, 0]
"#;

/// A valid scene whose module name (`fast_cabin`) is taken by the shipped `fast-cabin`.
const CLASHING_SCENE: &str = r#"name = "fast_cabin"

[[bodies]]
name = "b"
mass = 1.0
inertia = [1, 1, 1]
"#;

fn main() {
    if std::env::var_os(AS_BUILD_SCRIPT).is_some() {
        build_script::main();
        return;
    }
    let tests: [(&str, fn()); 2] = [
        (
            "bad_scenes_stop_the_build_with_their_errors",
            bad_scenes_stop_the_build_with_their_errors,
        ),
        (
            "an_unknown_sharing_stops_the_build",
            an_unknown_sharing_stops_the_build,
        ),
    ];
    for (name, test) in tests {
        let started = Instant::now();
        test();
        println!(
            "test {name} ... ok ({:.1} s)",
            started.elapsed().as_secs_f64()
        );
    }
}

/// A fresh, empty folder for this test.
fn temp_dir() -> PathBuf {
    let dir = std::env::temp_dir().join(format!("generated-build-script-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

/// Runs this binary as the build script with `STEWART_SCENES` listing `scenes`.
fn run_build_script(scenes: &[&Path], out_dir: &Path) -> Output {
    build_script_command(scenes, out_dir)
        .output()
        .expect("start the build script")
}

/// This binary as the build script with `STEWART_SCENES` listing `scenes`.
fn build_script_command(scenes: &[&Path], out_dir: &Path) -> Command {
    let mut command = Command::new(std::env::current_exe().expect("own path"));
    command
        .env(AS_BUILD_SCRIPT, "1")
        .env("OUT_DIR", out_dir)
        .env("CARGO_MANIFEST_DIR", env!("CARGO_MANIFEST_DIR"))
        .env(
            "STEWART_SCENES",
            std::env::join_paths(scenes).expect("paths without separators"),
        )
        // a panic would print its backtrace
        .env("RUST_BACKTRACE", "1");
    command
}

/// `STEWART_SHARE_GROUPS` other than auto, always or never stops the build with one line naming
/// the accepted values, before anything is generated.
fn an_unknown_sharing_stops_the_build() {
    let dir = temp_dir();
    let output = build_script_command(&[], &dir)
        .env(codegen::Sharing::VARIABLE, "sometimes")
        .output()
        .expect("start the build script");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(1), "stderr:\n{stderr}");
    assert_eq!(
        stderr.trim_end(),
        "STEWART_SHARE_GROUPS=sometimes: expected auto, always or never"
    );
    let files = std::fs::read_dir(&dir).expect("out dir").count();
    assert_eq!(files, 0, "nothing written");
    std::fs::remove_dir_all(&dir).ok();
}

fn bad_scenes_stop_the_build_with_their_errors() {
    let dir = temp_dir();
    let bad = dir.join("bad.toml");
    let clashing = dir.join("clashing.toml");
    std::fs::write(&bad, BAD_SCENE).expect("write");
    std::fs::write(&clashing, CLASHING_SCENE).expect("write");
    let out_dir = dir.join("out");
    std::fs::create_dir_all(&out_dir).expect("out dir");
    let earlier = out_dir.join("fast_cabin.rs");
    std::fs::write(&earlier, "// an earlier build's output\n").expect("write");

    let output = run_build_script(&[&bad, &clashing], &out_dir);
    let stderr = String::from_utf8_lossy(&output.stderr);
    let stdout = String::from_utf8_lossy(&output.stdout);

    assert_eq!(
        output.status.code(),
        Some(1),
        "exit status; stderr:\n{stderr}"
    );
    let expected = [
        format!(
            "{}:3:8: body \"b\": mass must be > 0, got -1",
            bad.display()
        ),
        format!(
            "{}:10:10: joint \"j\": unknown body \"nowhere\"",
            bad.display()
        ),
        format!(
            "{}: scene `fast_cabin` has the module name `fast_cabin` of scene `fast-cabin` \
             compiled before",
            clashing.display()
        ),
    ];
    assert_eq!(stderr.lines().collect::<Vec<_>>(), expected, "stderr");
    assert!(
        !stderr.contains("panicked") && !stderr.contains("backtrace"),
        "{stderr}"
    );
    // cargo is told to run the script again once the files are fixed
    for scene in [&bad, &clashing] {
        let line = format!("cargo:rerun-if-changed={}", scene.display());
        assert!(stdout.lines().any(|l| l == line), "{line} in\n{stdout}");
    }
    // nothing written: the earlier output stays, no registry appears
    let files: Vec<_> = std::fs::read_dir(&out_dir)
        .expect("out dir")
        .map(|e| e.expect("entry").file_name())
        .collect();
    assert_eq!(files, ["fast_cabin.rs"], "files in OUT_DIR");
    assert_eq!(
        std::fs::read_to_string(&earlier).expect("read"),
        "// an earlier build's output\n"
    );
    std::fs::remove_dir_all(&dir).ok();
}
