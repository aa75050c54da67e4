//! Jobs on a real Slurm cluster: the single-node cluster of `scripts/slurm/up.sh`, named by
//! `SLURM_CONF`. `.ci/run` installs and starts it and sets `STEWART_CI=1`, so that in CI a missing
//! cluster fails these tests; on a developer machine without one they print a note and pass.
//! To run them by hand:
//!
//! ```sh
//! scripts/slurm/install.sh && export SLURM_CONF="$(scripts/slurm/up.sh)/slurm.conf"
//! cargo test -p stewart --test slurm
//! scripts/slurm/down.sh "$(dirname "$SLURM_CONF")"
//! ```

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use model_spec::sweep::Shard;

mod common;
use common::canonical;

/// How long a test waits for its jobs before it cancels them and fails.
const JOB_TIMEOUT: Duration = Duration::from_secs(180);

/// The cluster's configuration file, or `None` (with a note) on a developer machine without one.
/// Panics in CI (`STEWART_CI=1`), where `.ci/run` must have started the cluster.
fn cluster() -> Option<PathBuf> {
    let conf = std::env::var_os("SLURM_CONF").filter(|c| !c.is_empty());
    let problem = match conf.map(PathBuf::from) {
        None => "SLURM_CONF is not set".to_string(),
        Some(conf) if !conf.is_file() => format!("SLURM_CONF {} is no file", conf.display()),
        Some(conf) => match Command::new("sinfo").arg("--noheader").output() {
            Ok(out) if out.status.success() => return Some(conf),
            Ok(out) => format!(
                "sinfo failed with {}: {}",
                conf.display(),
                String::from_utf8_lossy(&out.stderr).trim()
            ),
            Err(e) => format!("sinfo cannot run: {e}"),
        },
    };
    let advice = "start one with scripts/slurm/install.sh and \
                  export SLURM_CONF=\"$(scripts/slurm/up.sh)/slurm.conf\"";
    if std::env::var("STEWART_CI").is_ok_and(|v| v == "1") {
        panic!("no Slurm cluster in CI ({problem}): .ci/run must {advice}");
    }
    eprintln!("note: Slurm test skipped, no cluster ({problem}); to run it, {advice}");
    None
}

/// A fresh folder in the target directory, shared with the jobs (same machine).
fn job_dir(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("job folder");
    dir
}

/// Submits `script` with its `script_args` by `sbatch --wait` and the extra `args`, from `dir`,
/// and returns once every job has ended; fails the test if that takes longer than
/// [`JOB_TIMEOUT`] (after cancelling them) or if sbatch reports a failed job.
fn sbatch_wait(dir: &Path, args: &[&str], script: &Path, script_args: &[&str]) {
    let mut child = Command::new("sbatch")
        .arg("--wait")
        .arg("--parsable")
        .args(args)
        .arg(script)
        .args(script_args)
        .current_dir(dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("sbatch runs");
    let start = Instant::now();
    while child.try_wait().expect("sbatch status").is_none() {
        if start.elapsed() > JOB_TIMEOUT {
            let _ = Command::new("scancel")
                .args(["--name", "stewart-test"])
                .status();
            let _ = child.kill();
            panic!(
                "jobs of {} not done after {JOB_TIMEOUT:?}",
                script.display()
            );
        }
        std::thread::sleep(Duration::from_millis(200));
    }
    let out = child.wait_with_output().expect("sbatch output");
    assert!(
        out.status.success(),
        "sbatch --wait {}: {}\n{}",
        script.display(),
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
}

/// A job array of 4 tasks: each task runs once, and its Slurm variables name a distinct slice of
/// 4 ([`Shard::from_slurm_array`], which chooses a sweep shard's cases). The array starts at 2 and
/// steps by 3 so that the mapping from task ids to slices is exercised.
#[test]
fn an_array_of_four_runs_each_task_once_as_its_own_shard() {
    let Some(_conf) = cluster() else { return };
    let dir = job_dir("slurm-array");
    let script = dir.join("task.sh");
    std::fs::write(
        &script,
        "#!/bin/sh\n\
         echo \"$SLURM_ARRAY_TASK_ID $SLURM_ARRAY_TASK_MIN $SLURM_ARRAY_TASK_MAX \
         $SLURM_ARRAY_TASK_COUNT $SLURM_ARRAY_TASK_STEP\" >> \"task-$SLURM_ARRAY_TASK_ID.txt\"\n",
    )
    .expect("job script");
    sbatch_wait(
        &dir,
        &[
            "--job-name=stewart-test",
            "--array=2-11:3",
            "--output=slurm-%A_%a.out",
        ],
        &script,
        &[],
    );
    let mut shards = Vec::new();
    for task in [2, 5, 8, 11] {
        let file = dir.join(format!("task-{task}.txt"));
        let text = std::fs::read_to_string(&file)
            .unwrap_or_else(|e| panic!("task {task} left no {}: {e}", file.display()));
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 1, "task {task} ran once: {text}");
        let v: Vec<u64> = lines[0]
            .split_whitespace()
            .map(|x| x.parse().expect("a number"))
            .collect();
        assert_eq!(v[..4], [task, 2, 11, 4], "task {task}: id, min, max, count");
        let shard = Shard::from_slurm_array(v[0], v[1], v[2], v[3], v.get(4).copied())
            .unwrap_or_else(|e| panic!("{e}"));
        shards.push(shard);
    }
    let expected: Vec<Shard> = (0..4).map(|index| Shard { index, count: 4 }).collect();
    assert_eq!(shards, expected);
    let tasks = std::fs::read_dir(&dir)
        .expect("job folder")
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with("task-"))
        .count();
    assert_eq!(tasks, 4, "one file per task");
}

/// The shipped job-array script runs a sweep as an array of 4 tasks, each its own shard into its
/// own results file; merged, they equal a local run of the same sweep file with `--jobs 2`.
#[test]
fn a_sweep_as_an_array_of_four_equals_a_local_run_with_two_jobs() {
    let Some(_conf) = cluster() else { return };
    let dir = job_dir("slurm-sweep");
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let sweep = root.join("tests/sweeps/short.toml");
    let script = root.join("../scripts/slurm/sweep.sbatch");
    let binary = env!("CARGO_BIN_EXE_stewart");
    let (array, local) = (dir.join("array"), dir.join("local"));
    let path = |p: &Path| p.to_str().expect("a UTF-8 path").to_string();
    sbatch_wait(
        &dir,
        &[
            "--job-name=stewart-test",
            "--array=0-3",
            &format!("--export=ALL,STEWART={binary}"),
        ],
        &script,
        &[&path(&sweep), &path(&array)],
    );
    for task in 0..4 {
        let file = array.join(format!("results.shard-{task}-of-4.jsonl"));
        assert!(file.is_file(), "task {task} wrote {}", file.display());
    }
    let run = |args: &[&str]| {
        let out = Command::new(binary)
            .args(args)
            .output()
            .expect("stewart runs");
        assert!(
            out.status.success(),
            "stewart {args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    };
    run(&["sweep", "merge", &path(&array)]);
    run(&[
        "sweep",
        &path(&sweep),
        "--jobs",
        "2",
        "--quiet",
        "--out",
        &path(&local),
    ]);
    let merged = canonical(&array.join("merged.jsonl"));
    assert_eq!(merged.len(), 8, "every case of the sweep");
    assert_eq!(merged, canonical(&local.join("results.jsonl")));
}
