//! The animation page of a real run in a real browser: `stewart run fast-cabin --run wind-fast`
//! (20 s) writes `animation.html`; headless Chromium opens it from `file://` with the network off
//! and must show it without a console error or a request, draw a canvas that is not blank, draw
//! different pictures at different times, draw each body where `trajectory.csv` puts it
//! (`window.stewartAnimation.pose(t)`, at frame times and between frames, at true scale and
//! magnified), and play and pause on the space bar.
//!
//! Needs Debian's `chromium` (`scripts/ci/install-chromium.sh`). Without it the test is skipped
//! with a note, except under `STEWART_CI=1` (set by `.ci/run`), where it fails. The ignored test
//! `readme_screenshot` makes the README's picture from the full run of `stewart run fast-cabin`.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use nalgebra::{Rotation3, UnitQuaternion, Vector3};
use serde_json::{json, Value};
use stewart::report::Trajectory;
use stewart_tests::browser::{chromium_available, Browser, Screenshot};

/// The frame rate `stewart run` embeds (the page shows the samples at multiples of 1/25 s).
const FPS: f64 = 25.0;

/// Whether the browser is there; without it outside CI, prints a note and says no.
fn browser_or_skip() -> bool {
    if chromium_available() {
        return true;
    }
    assert!(
        std::env::var_os("STEWART_CI").is_none(),
        "chromium is not installed: scripts/ci/install-chromium.sh installs it"
    );
    eprintln!("note: chromium is not installed, the browser test is skipped (scripts/ci/install-chromium.sh)");
    false
}

/// Runs `stewart ARGS` in-process and asserts that it succeeded.
fn stewart(args: &[&str]) {
    let code = stewart::cli::main_with(std::iter::once("stewart").chain(args.iter().copied()));
    assert_eq!(code, ExitCode::SUCCESS, "stewart {}", args.join(" "));
}

/// Body `body`'s pose at `t` as the page should draw it with magnification `k`: the displacement
/// and the rotation vector of `A A₀ᵀ` of the samples on the frame grid (rounded to f32, as the
/// page stores them), interpolated linearly between the two frames around `t`.
fn expected_pose(
    trajectory: &Trajectory,
    body: &str,
    t: f64,
    k: f64,
) -> (Vector3<f64>, Rotation3<f64>) {
    let times = trajectory.time();
    let poses = trajectory.poses(body).unwrap();
    let on_grid = |i: &usize| {
        let frames = (times[*i] - times[0]) * FPS;
        (frames - frames.round()).abs() < 1e-6
    };
    let frames: Vec<usize> = (0..times.len()).filter(on_grid).collect();
    let hi = frames
        .partition_point(|&i| times[i] <= t)
        .min(frames.len() - 1);
    let (lo, hi) = (frames[hi.saturating_sub(1)], frames[hi]);
    let s = if hi == lo {
        0.0
    } else {
        (t - times[lo]) / (times[hi] - times[lo])
    };
    let f32s = |v: Vector3<f64>| v.map(|x| x as f32 as f64);
    let start = &poses[0];
    let motion = |i: usize| {
        (
            f32s(poses[i].position - start.position),
            f32s((poses[i].orientation * start.orientation.inverse()).scaled_axis()),
        )
    };
    let ((d0, w0), (d1, w1)) = (motion(lo), motion(hi));
    let d = d0.lerp(&d1, s);
    let w = w0.lerp(&w1, s);
    (
        start.position + k * d,
        Rotation3::new(k * w) * start.orientation,
    )
}

/// Asserts that every body of `trajectory` is drawn at `t` as [`expected_pose`] says.
fn assert_poses(browser: &mut Browser, trajectory: &Trajectory, bodies: &[String], t: f64, k: f64) {
    let drawn = browser
        .evaluate(&format!("stewartAnimation.pose({t})"))
        .unwrap();
    assert_eq!(drawn["magnify"].as_f64(), Some(k));
    for name in bodies {
        let (position, rotation) = expected_pose(trajectory, name, t, k);
        let body = &drawn["bodies"][name];
        let position_error = (vector(&body["position"]) - position).norm();
        let rotation_error = rotation_of(&body["rotation"])
            .angle_to(&UnitQuaternion::from_rotation_matrix(&rotation));
        assert!(
            position_error < 1e-5,
            "{name} at t = {t}, x{k}: position off by {position_error} m"
        );
        assert!(
            rotation_error < 1e-5,
            "{name} at t = {t}, x{k}: rotation off by {rotation_error} rad"
        );
    }
}

/// The middle half of a screenshot (in each direction): the 3D view, clear of the panels.
fn middle(shot: &Screenshot) -> impl Iterator<Item = [u8; 3]> + '_ {
    let (w, h) = (shot.width, shot.height);
    (h / 4..3 * h / 4).flat_map(move |y| (w / 4..3 * w / 4).map(move |x| shot.pixel(x, y)))
}

/// The fraction of the middle's pixels that differ from the page's background colour (#f4f5f7).
fn drawn_fraction(shot: &Screenshot) -> f64 {
    let background = [244, 245, 247];
    let (drawn, all) = middle(shot).fold((0, 0), |(drawn, all), p| {
        let distance: i32 = p
            .iter()
            .zip(background)
            .map(|(&a, b)| (i32::from(a) - b).abs())
            .sum();
        (drawn + usize::from(distance > 12), all + 1)
    });
    drawn as f64 / all as f64
}

/// The fraction of the middle's pixels that differ between two screenshots of the same size.
fn differing_fraction(a: &Screenshot, b: &Screenshot) -> f64 {
    assert_eq!((a.width, a.height), (b.width, b.height));
    let (differ, all) = middle(a)
        .zip(middle(b))
        .fold((0, 0), |(differ, all), (p, q)| {
            (differ + usize::from(p != q), all + 1)
        });
    differ as f64 / all as f64
}

fn rotation_of(v: &Value) -> UnitQuaternion<f64> {
    UnitQuaternion::from_scaled_axis(vector(v))
}

fn vector(v: &Value) -> Vector3<f64> {
    let a: Vec<f64> = serde_json::from_value(v.clone()).expect("a 3-vector");
    Vector3::new(a[0], a[1], a[2])
}

#[test]
fn the_animation_of_a_fast_cabin_run_draws_it_in_a_browser() {
    if !browser_or_skip() {
        return;
    }
    // The run, its page and the screenshots stay in the target folder, to look at.
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("animation-page");
    let _ = fs::remove_dir_all(&dir);
    stewart(&[
        "run",
        "fast-cabin",
        "--run",
        "wind-fast",
        "--t-end",
        "20",
        "--out",
        dir.to_str().unwrap(),
        "--quiet",
    ]);
    let page = dir.join("animation.html");
    let trajectory = Trajectory::load(&dir.join("trajectory.csv")).unwrap();
    let bodies: Vec<String> = trajectory
        .names()
        .iter()
        .filter_map(|n| n.strip_suffix(".rz"))
        .map(str::to_string)
        .collect();
    assert_eq!(bodies.len(), 14, "{bodies:?}");

    let started = Instant::now();
    let mut browser = Browser::launch(1280, 720).expect("chromium starts");
    browser.open(&page).expect("the page loads");
    let hook = browser.evaluate("typeof window.stewartAnimation").unwrap();
    assert_eq!(
        hook,
        json!("object"),
        "the page set up its test hook; problems: {:?}",
        browser.problems()
    );

    // The drawn pose of every body, true scale: at frame times and between two frames.
    browser.evaluate("stewartAnimation.setMagnify(1)").unwrap();
    for t in [0.0, 7.52, 13.37] {
        assert_poses(&mut browser, &trajectory, &bodies, t, 1.0);
    }
    // Magnified x5: displacements and rotations about the initial pose x5.
    browser.evaluate("stewartAnimation.setMagnify(5)").unwrap();
    assert_poses(&mut browser, &trajectory, &bodies, 16.01, 5.0);

    // Pictures at the run's default magnification: something is drawn, and two times differ.
    let default = browser
        .evaluate("JSON.parse(document.getElementById('stewart-data').textContent).magnify")
        .unwrap();
    browser
        .evaluate(&format!("stewartAnimation.setMagnify({default})"))
        .unwrap();
    browser.evaluate("stewartAnimation.pose(2.0)").unwrap();
    let early = browser.screenshot().unwrap();
    browser.evaluate("stewartAnimation.pose(15.0)").unwrap();
    let late = browser.screenshot().unwrap();
    fs::write(dir.join("early.png"), &early.png).unwrap();
    fs::write(dir.join("late.png"), &late.png).unwrap();
    let drawn = drawn_fraction(&early);
    assert!(
        drawn > 0.05,
        "the 3D view is blank: {:.2} % of its middle drawn",
        100.0 * drawn
    );
    let differ = differing_fraction(&early, &late);
    eprintln!(
        "middle of the view: {:.1} % drawn, {:.1} % differ between t = 2 s and 15 s (x{default})",
        100.0 * drawn,
        100.0 * differ
    );
    assert!(
        differ > 0.01,
        "t = 2 s and t = 15 s look the same: {:.3} % of pixels differ",
        100.0 * differ
    );

    // Space plays from the slider's time, space again pauses.
    let play = "document.getElementById('play').textContent";
    let slider = "Number(document.getElementById('time').value)";
    browser.press(" ", "Space", 32).unwrap();
    assert_eq!(
        browser.evaluate(play).unwrap(),
        json!("Pause"),
        "space starts playing"
    );
    browser
        .evaluate("new Promise((done) => setTimeout(done, 500))")
        .unwrap();
    browser.press(" ", "Space", 32).unwrap();
    assert_eq!(
        browser.evaluate(play).unwrap(),
        json!("Play"),
        "space pauses"
    );
    let t = browser.evaluate(slider).unwrap().as_f64().unwrap();
    assert!(
        t > 15.1,
        "0.5 s of playing from t = 15 s reached only t = {t} s"
    );

    let problems = browser.problems();
    assert!(
        problems.is_empty(),
        "the page reported problems:\n{}",
        problems.join("\n")
    );
    eprintln!("browser part: {:.1} s", started.elapsed().as_secs_f64());
}

/// The README's picture, `docs/animation-wind-fast.png`: the page of the full `wind-fast` run that
/// `cargo run --release -- run fast-cabin` writes, at t = 120 s. Run it with `cargo test -p
/// stewart-tests --test animation_page -- --ignored` after that command.
#[test]
#[ignore = "needs the full run of `cargo run --release -- run fast-cabin`; writes docs/"]
fn readme_screenshot() {
    assert!(
        chromium_available(),
        "chromium is not installed: scripts/ci/install-chromium.sh installs it"
    );
    let root = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/.."));
    let page = root.join("out/fast-cabin/wind-fast/animation.html");
    assert!(
        page.is_file(),
        "{} is missing: run `cargo run --release -- run fast-cabin` first",
        page.display()
    );
    let mut browser = Browser::launch(1280, 720).expect("chromium starts");
    browser.open(&page).expect("the page loads");
    browser.evaluate("stewartAnimation.pose(120)").unwrap();
    let shot = browser.screenshot().unwrap();
    let problems = browser.problems();
    assert!(
        problems.is_empty(),
        "the page reported problems:\n{}",
        problems.join("\n")
    );
    assert!(drawn_fraction(&shot) > 0.05, "the 3D view is blank");
    fs::write(root.join("docs/animation-wind-fast.png"), &shot.png).unwrap();
}
