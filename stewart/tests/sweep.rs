//! `stewart sweep` as a user runs it: results that do not depend on the number of jobs or the
//! sharding, a sweep killed with SIGKILL that resumes with exactly the missing cases, merging
//! that refuses results of another sweep.

use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

mod common;
use common::{canonical, lines, out_dir, stewart, without_wall};
use serde_json::Value;

/// A sweep file of these tests.
fn sweep_file(name: &str) -> String {
    format!("{}/tests/sweeps/{name}", env!("CARGO_MANIFEST_DIR"))
}

/// Runs `stewart` with `args`, failing the test with its stderr unless it succeeds.
fn ok(args: &[&str]) -> String {
    let out = stewart(args);
    assert!(
        out.status.success(),
        "stewart {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

#[test]
fn results_are_the_same_whatever_the_jobs_and_the_shards() {
    let file = sweep_file("short.toml");
    let serial = out_dir("sweep-serial");
    let parallel = out_dir("sweep-parallel");
    let sharded = out_dir("sweep-sharded");
    let run = |dir: &PathBuf, extra: &[&str]| {
        let mut args = vec![
            "sweep",
            &file,
            "--quiet",
            "--out",
            dir.to_str().expect("path"),
        ];
        args.extend(extra);
        ok(&args)
    };
    run(&serial, &["--jobs", "1"]);
    run(&parallel, &["--jobs", "2"]);
    for shard in ["2/3", "0/3", "1/3"] {
        run(&sharded, &["--jobs", "1", "--shard", shard]);
    }
    let merged = ok(&["sweep", "merge", sharded.to_str().expect("path")]);
    assert!(merged.contains("8 of 8 cases"), "{merged}");

    let expected = canonical(&serial.join("results.jsonl"));
    assert_eq!(expected.len(), 8);
    assert_eq!(canonical(&parallel.join("results.jsonl")), expected);
    let merged_lines: Vec<String> = lines(&sharded.join("merged.jsonl"))
        .iter()
        .map(|l| without_wall(l))
        .collect();
    assert_eq!(merged_lines, expected, "merged.jsonl is in sweep order");
    // a shard holds the cases k ≡ I (mod N)
    let shard_1 = canonical(&sharded.join("results.shard-1-of-3.jsonl"));
    assert_eq!(
        shard_1,
        [
            expected[1].clone(),
            expected[4].clone(),
            expected[7].clone()
        ]
    );
    // the sampled servo at T = 0.02 s diverges: recorded with its time, the sweep went on
    let diverged: Vec<Value> = expected
        .iter()
        .map(|l| serde_json::from_str::<Value>(l).expect("JSON"))
        .filter(|v| v["verdict"]["status"] == "diverged")
        .collect();
    assert!(!diverged.is_empty() && diverged.len() < 8, "{expected:?}");
    assert!(diverged
        .iter()
        .all(|v| v["verdict"]["t"].as_f64().is_some()));
}

#[test]
fn merging_refuses_results_of_another_sweep() {
    let dir = out_dir("sweep-mixed");
    let file = sweep_file("short.toml");
    let d = dir.to_str().expect("path");
    ok(&["sweep", &file, "--quiet", "--shard", "0/4", "--out", d]);
    let other = out_dir("sweep-mixed-other");
    ok(&[
        "sweep",
        &sweep_file("long.toml"),
        "--quiet",
        "--shard",
        "0/6",
        "--out",
        other.to_str().expect("path"),
    ]);
    std::fs::copy(
        other.join("results.shard-0-of-6.jsonl"),
        dir.join("results.shard-1-of-4.jsonl"),
    )
    .expect("copy");
    let out = stewart(&["sweep", "merge", d]);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("another sweep"), "{stderr}");
    // and a sweep does not resume into another sweep's results
    std::fs::copy(
        other.join("results.shard-0-of-6.jsonl"),
        dir.join("results.jsonl"),
    )
    .expect("copy");
    let out = stewart(&["sweep", &file, "--quiet", "--out", d]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("another sweep"));
}

/// The ids of a results file's lines, in file order.
fn ids(lines: &[String]) -> Vec<String> {
    lines
        .iter()
        .map(|l| {
            serde_json::from_str::<Value>(l).expect("a complete JSON line")["id"]
                .as_str()
                .expect("an id")
                .to_string()
        })
        .collect()
}

#[test]
fn a_sweep_killed_with_sigkill_resumes_with_exactly_the_missing_cases() {
    let file = sweep_file("long.toml");
    let dir = out_dir("sweep-killed");
    let results = dir.join("results.jsonl");
    let mut child = Command::new(env!("CARGO_BIN_EXE_stewart"))
        .args(["sweep", &file, "--quiet", "--jobs", "1", "--out"])
        .arg(&dir)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("stewart runs");
    // kill it once two cases are written, in the middle of the third
    let start = Instant::now();
    while std::fs::read_to_string(&results).map_or(0, |t| t.lines().count()) < 2 {
        assert!(child.try_wait().expect("status").is_none(), "ended early");
        assert!(start.elapsed() < Duration::from_secs(120), "no results");
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().expect("SIGKILL");
    child.wait().expect("reaped");
    let before = lines(&results);
    assert!(
        (2..6).contains(&before.len()),
        "killed mid-sweep: {} of 6 cases written",
        before.len()
    );

    let output = ok(&[
        "sweep",
        &file,
        "--quiet",
        "--jobs",
        "1",
        "--out",
        dir.to_str().expect("path"),
    ]);
    let missing = 6 - before.len();
    assert!(
        output.contains(&format!("{missing} run now")),
        "the rerun ran the {missing} missing cases: {output}"
    );
    let after = lines(&results);
    assert_eq!(
        after[..before.len()],
        before[..],
        "finished cases kept as they were"
    );
    let all = ids(&after);
    assert_eq!(all.len(), 6);
    assert_eq!(
        all.iter().collect::<HashSet<_>>().len(),
        6,
        "each case once"
    );

    // the resumed sweep's results are those of an uninterrupted one
    let whole = out_dir("sweep-uninterrupted");
    ok(&[
        "sweep",
        &file,
        "--quiet",
        "--out",
        whole.to_str().expect("path"),
    ]);
    let sorted = |path: &Path| {
        let mut l = lines(path);
        l.sort();
        l
    };
    assert_eq!(sorted(&results), sorted(&whole.join("results.jsonl")));

    // the report on a seed axis: the distribution of each reduction factor, and its plot
    let report_dir = out_dir("sweep-report");
    let printed = ok(&[
        "sweep",
        "report",
        whole.to_str().expect("path"),
        "--out",
        report_dir.to_str().expect("path"),
    ]);
    assert!(printed.contains("reductions.svg"), "{printed}");
    let section = std::fs::read_to_string(report_dir.join("seed-distributions.md")).expect("md");
    assert!(section.contains("| all | 6 / 6 | X |"), "{section}");
    let md = std::fs::read_to_string(report_dir.join("sweep.md")).expect("sweep.md");
    assert!(md.contains(&section) && md.contains("## Cases"), "{md}");
    let svg = std::fs::read_to_string(report_dir.join("reductions.svg")).expect("svg");
    assert!(svg.contains("reduction X"));
}

#[test]
fn a_line_cut_short_by_a_kill_is_run_again() {
    let file = sweep_file("short.toml");
    let dir = out_dir("sweep-cut");
    let d = dir.to_str().expect("path");
    ok(&["sweep", &file, "--quiet", "--out", d]);
    let results = dir.join("results.jsonl");
    let text = std::fs::read_to_string(&results).expect("results");
    let cut = text.len() - text.lines().last().expect("a line").len() / 2 - 1;
    std::fs::write(&results, &text.as_bytes()[..cut]).expect("cut");
    let output = ok(&["sweep", &file, "--quiet", "--out", d]);
    assert!(output.contains("1 run now"), "{output}");
    assert_eq!(canonical(&results).len(), 8);
}

#[test]
fn a_changed_scene_variant_makes_the_sweep_refuse_its_old_results() {
    let dir = out_dir("sweep-variant");
    std::fs::create_dir_all(&dir).expect("a folder");
    let scenes = model_spec::scenes_dir();
    let variant = dir.join("variant.toml");
    let locked = std::fs::read_to_string(scenes.join("fast-cabin-locked.toml")).expect("shipped");
    std::fs::write(&variant, &locked).expect("written");
    let base = std::fs::read_to_string(scenes.join("fast-cabin.toml")).expect("shipped");
    let named = format!("scene = {:?}", variant.display().to_string());
    std::fs::write(
        dir.join("base.toml"),
        base.replace("scene = \"fast-cabin-locked\"", &named),
    )
    .expect("written");
    let file = dir.join("s.toml");
    std::fs::write(
        &file,
        "scene = \"base.toml\"\nrun = \"wind-locked\"\n[[cases]]\nt_end = 0.2\n",
    )
    .expect("written");
    let out = dir.join("out");
    let args = [
        "sweep",
        file.to_str().expect("path"),
        "--quiet",
        "--out",
        out.to_str().expect("path"),
    ];
    ok(&args);
    assert!(ok(&args).contains("0 run now"), "the same files resume");
    // the variant's first mass 1 % larger: the old results are another sweep's
    std::fs::write(
        &variant,
        locked.replacen("mass = 46300.0", "mass = 46763.0", 1),
    )
    .expect("written");
    let again = stewart(&args);
    assert!(!again.status.success());
    let stderr = String::from_utf8_lossy(&again.stderr);
    assert!(stderr.contains("another sweep"), "{stderr}");
}

#[test]
fn the_cases_start_longest_first_and_merge_in_sweep_order() {
    let dir = out_dir("sweep-longest-first");
    std::fs::create_dir_all(&dir).expect("a folder");
    let file = dir.join("s.toml");
    // estimated costs (t_end / period): 10, 25, 50, 40 controller samples
    std::fs::write(
        &file,
        "scene = \"fast-cabin\"\nrun = \"wind-fast\"\n\
         [[cases]]\nt_end = 0.5\nperiod = 0.05\n\
         [[cases]]\nt_end = 0.5\nperiod = 0.02\n\
         [[cases]]\nt_end = 1.0\nperiod = 0.02\n\
         [[cases]]\nt_end = 0.8\nperiod = 0.02\n",
    )
    .expect("written");
    let out = dir.join("out");
    let d = out.to_str().expect("path");
    ok(&[
        "sweep",
        file.to_str().expect("path"),
        "--quiet",
        "--jobs",
        "1",
        "--out",
        d,
    ]);
    let order: Vec<u64> = lines(&out.join("results.jsonl"))
        .iter()
        .map(|l| {
            serde_json::from_str::<Value>(l).expect("JSON")["index"]
                .as_u64()
                .expect("index")
        })
        .collect();
    assert_eq!(order, [2, 3, 1, 0], "one job runs the longest first");
    ok(&["sweep", "merge", d]);
    let merged: Vec<u64> = lines(&out.join("merged.jsonl"))
        .iter()
        .map(|l| {
            serde_json::from_str::<Value>(l).expect("JSON")["index"]
                .as_u64()
                .expect("index")
        })
        .collect();
    assert_eq!(merged, [0, 1, 2, 3]);
}
