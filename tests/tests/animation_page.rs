//! The animation page (`stewart/assets/`) in a real browser: headless Chromium opens it from
//! `file://` with the network off and must show it without a console error, draw a canvas that is
//! not blank, draw different pictures at different times, draw each body where the trajectory puts
//! it (`window.stewartAnimation.pose(t)`), at true scale and magnified, and play and pause on the
//! space bar.
//!
//! Needs Debian's `chromium` (`scripts/ci/install-chromium.sh`). Without it the test is skipped
//! with a note, except under `STEWART_CI=1` (set by `.ci/run`), where it fails.

use std::fs;
use std::path::{Path, PathBuf};

use base64::Engine as _;
use nalgebra::{UnitQuaternion, Vector3};
use serde_json::{json, Value};
use stewart_tests::browser::{chromium_available, Browser, Screenshot};

const ASSETS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../stewart/assets");

/// The synthetic run the page shows: a cabin (box) swinging in four cables, one of which goes
/// slack from 4 s to 6 s, a platform (disc) below it with its ideal pose, one leg of two parts
/// carried by an actuator, a free actuator drawn as a line, and a wind force on the cabin.
struct Run {
    /// Output times, s.
    times: Vec<f64>,
}

const BODIES: [(&str, [f64; 3]); 4] = [
    ("cabin", [0.0, 0.0, 0.0]),
    ("platform", [0.0, 0.0, -7.0]),
    ("upper1", [3.0, 0.0, -2.0]),
    ("lower1", [1.5, 0.0, -5.5]),
];
const FPS: f64 = 25.0;
const T_END: f64 = 10.0;

impl Run {
    fn new() -> Run {
        let n = (T_END * FPS).round() as usize;
        Run {
            times: (0..=n).map(|k| k as f64 / FPS).collect(),
        }
    }

    /// Displacement (m) and rotation vector about the initial pose (rad) of body `i` at `t`.
    fn motion(i: usize, t: f64) -> (Vector3<f64>, Vector3<f64>) {
        let scale = [1.0, 0.1, 0.6, 0.3][i];
        let d = Vector3::new(
            0.3 * (0.5 * t).sin(),
            0.2 * (0.7 * t).sin(),
            0.05 * (1.1 * t).sin(),
        );
        let w = Vector3::new(0.01 * (0.9 * t).sin(), 0.02 * (0.6 * t).sin(), 0.005 * t);
        (scale * d, scale * w)
    }

    /// The forces of the lines (cable1..4, leg1, push) at `t`, N.
    fn forces(t: f64) -> [f64; 6] {
        let slack = (4.0..6.0).contains(&t);
        [
            150e3 + 20e3 * t.sin(),
            150e3 - 20e3 * t.sin(),
            if slack { 0.0 } else { 40e3 },
            170e3,
            -9e3 + 3e3 * (0.8 * t).sin(),
            500.0 * t,
        ]
    }

    fn wind(t: f64) -> [f64; 3] {
        [15e3 + 1e3 * (2.0 * t).sin(), 15e3, 15e3 - 1e3 * t.cos()]
    }

    /// The page's data (format 1, see `stewart/assets/animation.js`).
    fn data(&self) -> Value {
        let mut rows = Vec::new();
        for &t in &self.times {
            rows.push(t);
            for i in 0..BODIES.len() {
                let (d, w) = Run::motion(i, t);
                rows.extend(d.iter().chain(w.iter()));
            }
            rows.extend(Run::forces(t));
            rows.extend(Run::wind(t));
        }
        let bytes: Vec<u8> = rows
            .iter()
            .flat_map(|&v| (v as f32).to_le_bytes())
            .collect();
        let leg =
            |z: f64, r: f64| json!({"cylinder": {"from": [0, 0, 0], "to": [0, 0, z], "radius": r}});
        let corner = |x: f64, y: f64| json!({"body": 0, "point": [x, y, 0]});
        let anchor = |x: f64, y: f64, z: f64| json!({"body": null, "point": [x, y, z]});
        json!({
            "format": 1,
            "title": "synthetic cabin · test",
            "magnify": 5,
            "bodies": BODIES.iter().enumerate().map(|(i, (name, position))| json!({
                "name": name,
                "position": position,
                "rotation": [0, 0, 0],
                "shape": match i {
                    0 => json!({"box": {"min": [-7.5, -4, -0.75], "max": [7.5, 4, 0.75]}}),
                    1 => json!({"cylinder": {"from": [0, 0, -0.1], "to": [0, 0, 0.1], "radius": 1.8}}),
                    2 => leg(-2.0, 0.15),
                    _ => leg(2.0, 0.1),
                },
            })).collect::<Vec<_>>(),
            "joints": [
                {"name": "U1", "body": 0, "point": [3, 0, 0]},
                {"name": "S1", "body": 1, "point": [1.5, 0, 0]},
            ],
            "lines": [
                {"name": "cable1", "kind": "cable", "a": corner(7.5, 4.0), "b": anchor(250.0, 100.0, 150.0)},
                {"name": "cable2", "kind": "cable", "a": corner(-7.5, 4.0), "b": anchor(-250.0, 100.0, 150.0)},
                {"name": "cable3", "kind": "cable", "a": corner(-7.5, -4.0), "b": anchor(-60.0, -57.0, -130.0)},
                {"name": "cable4", "kind": "cable", "a": corner(7.5, -4.0), "b": anchor(250.0, -100.0, 150.0)},
                {"name": "leg1", "kind": "actuator", "a": {"body": 0, "point": [3, 0, 0]},
                 "b": {"body": 1, "point": [1.5, 0, 0]}, "bodies": [2, 3]},
                {"name": "push", "kind": "actuator", "a": {"body": null, "point": [-8, 0, -7]},
                 "b": {"body": 1, "point": [-1.8, 0, 0]}},
            ],
            "wind": {"body": 0},
            "ideal": {"body": 1, "position": [0, 0, -7], "rotation": [0, 0, 0]},
            "base": 0,
            "frames": {
                "count": self.times.len(),
                "stride": rows.len() / self.times.len(),
                "data": base64::engine::general_purpose::STANDARD.encode(bytes),
            },
            "events": [{"t": 4.0, "label": "cable3 slack"}, {"t": 6.0, "label": "cable3 taut"}],
        })
    }

    /// Body `i`'s true pose at `t` as the page should draw it with magnification `k`: the frames'
    /// values (rounded to f32) interpolated linearly between the two frames around `t`.
    fn expected_pose(&self, i: usize, t: f64, k: f64) -> (Vector3<f64>, Vector3<f64>) {
        let hi = self
            .times
            .partition_point(|&s| s <= t)
            .min(self.times.len() - 1);
        let lo = hi.saturating_sub(1);
        let s = (t - self.times[lo]) / (self.times[hi] - self.times[lo]);
        let f32s = |v: Vector3<f64>| v.map(|x| x as f32 as f64);
        let (d0, w0) = Run::motion(i, self.times[lo]);
        let (d1, w1) = Run::motion(i, self.times[hi]);
        let d = f32s(d0).lerp(&f32s(d1), s);
        let w = f32s(w0).lerp(&f32s(w1), s);
        (Vector3::from(BODIES[i].1) + k * d, k * w)
    }
}

/// The page with `data` filled in, as the app writes it.
fn write_page(dir: &Path, data: &Value) -> PathBuf {
    let read = |name: &str| fs::read_to_string(Path::new(ASSETS).join(name)).expect(name);
    let json = serde_json::to_string(data).unwrap().replace('<', "\\u003c");
    let page = read("animation.html")
        .replacen("/*@three*/", &read("vendor/three.min.js"), 1)
        .replacen("/*@animation*/", &read("animation.js"), 1)
        .replacen("/*@data*/", &json, 1);
    let path = dir.join("animation.html");
    fs::write(&path, page).unwrap();
    path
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
fn the_animation_page_draws_the_run_in_a_browser() {
    if !chromium_available() {
        assert!(
            std::env::var_os("STEWART_CI").is_none(),
            "chromium is not installed: scripts/ci/install-chromium.sh installs it"
        );
        eprintln!("note: chromium is not installed, the browser test is skipped (scripts/ci/install-chromium.sh)");
        return;
    }
    // The page and its screenshots stay in the target folder, to look at.
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("animation-page");
    fs::create_dir_all(&dir).unwrap();
    let run = Run::new();
    let page = write_page(&dir, &run.data());

    let mut browser = Browser::launch(1280, 720).expect("chromium starts");
    browser.open(&page).expect("the page loads");
    let hook = browser.evaluate("typeof window.stewartAnimation").unwrap();
    assert_eq!(
        hook,
        json!("object"),
        "the page set up its test hook; problems: {:?}",
        browser.problems()
    );

    // The drawn pose of every body at three times, true scale, against the frames.
    browser.evaluate("stewartAnimation.setMagnify(1)").unwrap();
    for t in [0.0, 2.51, 7.777] {
        let drawn = browser
            .evaluate(&format!("stewartAnimation.pose({t})"))
            .unwrap();
        for (i, (name, _)) in BODIES.iter().enumerate() {
            let (position, rotation) = run.expected_pose(i, t, 1.0);
            let body = &drawn["bodies"][name];
            let position_error = (vector(&body["position"]) - position).norm();
            let rotation_error = rotation_of(&body["rotation"])
                .angle_to(&UnitQuaternion::from_scaled_axis(rotation));
            assert!(
                position_error < 1e-5,
                "{name} at t = {t}: position off by {position_error} m"
            );
            assert!(
                rotation_error < 1e-5,
                "{name} at t = {t}: rotation off by {rotation_error} rad"
            );
        }
    }

    // Magnified ×5 (the run's default): displacements and rotations about the initial pose × 5.
    browser.evaluate("stewartAnimation.setMagnify(5)").unwrap();
    let drawn = browser.evaluate("stewartAnimation.pose(3.3)").unwrap();
    let (position, rotation) = run.expected_pose(0, 3.3, 5.0);
    assert!((vector(&drawn["bodies"]["cabin"]["position"]) - position).norm() < 1e-5);
    assert!(
        rotation_of(&drawn["bodies"]["cabin"]["rotation"])
            .angle_to(&UnitQuaternion::from_scaled_axis(rotation))
            < 1e-5
    );

    // Pictures: something is drawn, and two times give two different pictures.
    browser.evaluate("stewartAnimation.pose(1.0)").unwrap();
    let early = browser.screenshot().unwrap();
    browser.evaluate("stewartAnimation.pose(5.0)").unwrap();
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
        "middle of the view: {:.1} % drawn, {:.1} % differ between t = 1 s and 5 s",
        100.0 * drawn,
        100.0 * differ
    );
    assert!(
        differ > 0.01,
        "t = 1 s and t = 5 s look the same: {:.3} % of pixels differ",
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
        t > 5.1,
        "0.5 s of playing from t = 5 s reached only t = {t} s"
    );

    let problems = browser.problems();
    assert!(
        problems.is_empty(),
        "the page reported problems:\n{}",
        problems.join("\n")
    );
}
