//! `stewart animate` on every shipped scene (the browser is not needed: the page's data is read
//! back from the file and checked against the scene and the trajectory), and the pages
//! `stewart run` writes by default.

mod common;
use std::path::Path;

use base64::Engine as _;
use common::{out_dir, stewart};
use model_spec::{scene_names, scenes_dir, Scene};
use serde_json::Value;

/// The data the page embeds (its `<script id="stewart-data">`).
fn page_data(page: &str) -> Value {
    let open = r#"<script type="application/json" id="stewart-data">"#;
    let start = page.find(open).expect("the data element") + open.len();
    let end = start + page[start..].find("</script>").expect("its end");
    serde_json::from_str(&page[start..end]).expect("the data is JSON")
}

/// The frame rows of the page's data, as f32.
fn frames(data: &Value) -> Vec<Vec<f32>> {
    let bytes = base64::engine::general_purpose::STANDARD
        .decode(data["frames"]["data"].as_str().expect("base64"))
        .expect("valid base64");
    let stride = data["frames"]["stride"].as_u64().unwrap() as usize;
    let numbers: Vec<f32> = bytes
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect();
    assert_eq!(
        numbers.len(),
        stride * data["frames"]["count"].as_u64().unwrap() as usize
    );
    numbers.chunks(stride).map(<[f32]>::to_vec).collect()
}

/// The rows of a trajectory CSV by column name.
fn csv_column(csv: &str, name: &str) -> Vec<f64> {
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let c = header
        .iter()
        .position(|&h| h == name)
        .unwrap_or_else(|| panic!("column {name}"));
    lines
        .map(|l| l.split(',').nth(c).unwrap().parse().unwrap())
        .collect()
}

/// Checks the animation page of the run in `dir`, a run of `scene`: every body, spring and
/// actuator in it, frames at 25 fps from 0 to the end, the first body's last displacement and
/// each line's last force as the CSV has them.
fn check_page(dir: &Path, scene: &Scene) {
    let page = std::fs::read_to_string(dir.join("animation.html")).expect("animation.html");
    assert!(
        !page.contains("/*@"),
        "{}: a template place left unfilled",
        scene.name
    );
    // everything inline: no script or style to fetch (the browser test checks no request is made)
    assert!(!page.contains("<script src") && !page.contains("<link"));
    let data = page_data(&page);
    assert_eq!(data["format"], 1);
    let names = |key: &str| -> Vec<String> {
        data[key]
            .as_array()
            .unwrap()
            .iter()
            .map(|b| b["name"].as_str().unwrap().to_string())
            .collect()
    };
    let bodies: Vec<String> = scene.bodies.iter().map(|b| b.name.clone()).collect();
    assert_eq!(names("bodies"), bodies, "{}", scene.name);
    let lines: Vec<String> = scene
        .springs
        .iter()
        .map(|s| s.name.clone())
        .chain(scene.actuators.iter().map(|a| a.name.clone()))
        .collect();
    assert_eq!(names("lines"), lines, "{}", scene.name);
    let rows = frames(&data);
    let csv = std::fs::read_to_string(dir.join("trajectory.csv")).unwrap();
    let t = csv_column(&csv, "t");
    let t_end = *t.last().unwrap();
    assert!(
        (rows.len() as f64 - (25.0 * t_end + 1.0)).abs() <= 1.0,
        "{}: {} frames for {t_end} s",
        scene.name,
        rows.len()
    );
    let last = rows.last().unwrap();
    assert_eq!(f64::from(last[0]), t_end as f32 as f64);
    let first = &scene.bodies[0].name;
    let x = csv_column(&csv, &format!("{first}.x"));
    let dx = (x[x.len() - 1] - x[0]) as f32;
    assert!(
        (last[1] - dx).abs() <= 1e-6 * dx.abs().max(1.0),
        "{}: {first} moved {dx} m, the page says {}",
        scene.name,
        last[1]
    );
    let line_column = 1 + 6 * scene.bodies.len();
    for (l, line) in data["lines"].as_array().unwrap().iter().enumerate() {
        let name = line["name"].as_str().unwrap();
        let column = if line["kind"] == "actuator" {
            format!("{name}.force")
        } else {
            format!("{name}.tension")
        };
        let force = *csv_column(&csv, &column).last().unwrap() as f32;
        assert_eq!(
            last[line_column + l],
            force,
            "{}: {name}'s force",
            scene.name
        );
    }
}

#[test]
fn animate_draws_every_shipped_scene() {
    let stress = scenes_dir().join("stress");
    let mut scenes: Vec<String> = scene_names();
    for entry in std::fs::read_dir(&stress).expect("the stress scenes") {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            scenes.push(path.to_string_lossy().into_owned());
        }
    }
    assert!(scenes.len() >= 9, "{scenes:?}");
    // every scene is animated: with its own runs, or (a scene without runs, e.g.
    // fast-cabin-locked) with the run of another scene that is simulated on it
    let mut animated = Vec::new();
    for name in &scenes {
        let scene = Scene::load(&model_spec::find_scene(name).unwrap()).expect("a valid scene");
        if scene.settings.runs.is_empty() {
            continue;
        }
        let dir = out_dir(&format!("animate-{}", scene.name));
        let dir_arg = dir.to_str().unwrap();
        let run = stewart(&[
            "run",
            name,
            "--all",
            "--t-end",
            "0.3",
            "--out",
            dir_arg,
            "--quiet",
            "--no-animation",
        ]);
        assert!(
            run.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&run.stderr)
        );
        // one run writes to DIR, several to DIR/<run>/: animate each
        let run_dirs: Vec<_> = if dir.join("trajectory.csv").is_file() {
            vec![dir.clone()]
        } else {
            std::fs::read_dir(&dir)
                .unwrap()
                .map(|e| e.unwrap().path())
                .collect()
        };
        for run_dir in run_dirs {
            assert!(!run_dir.join("animation.html").exists(), "--no-animation");
            let animate = stewart(&["animate", run_dir.to_str().unwrap()]);
            assert!(
                animate.status.success(),
                "{name}: {}",
                String::from_utf8_lossy(&animate.stderr)
            );
            let stdout = String::from_utf8_lossy(&animate.stdout);
            assert!(stdout.contains("animation.html"), "{stdout}");
            let simulated = run_scene(&scene, &run_dir);
            check_page(&run_dir, &simulated);
            animated.push(simulated.name);
        }
    }
    for name in &scenes {
        let scene = Scene::load(&model_spec::find_scene(name).unwrap()).unwrap();
        assert!(
            animated.contains(&scene.name),
            "{} never animated",
            scene.name
        );
    }
}

/// The scene a run in `dir` was simulated on: `scene`, or the variant its run names.
fn run_scene(scene: &Scene, dir: &Path) -> Scene {
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    let run = scene.run(summary["run"].as_str().unwrap()).unwrap();
    match &run.scene {
        Some(variant) => Scene::load(&model_spec::find_scene(variant).unwrap()).unwrap(),
        None => scene.clone(),
    }
}

#[test]
fn run_writes_the_animation_and_the_report_page_and_prints_the_page_to_open() {
    let dir = out_dir("run-pages");
    let output = stewart(&[
        "run",
        "fast-cabin",
        "--run",
        "wind-fast",
        "--t-end",
        "0.5",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let stdout = String::from_utf8_lossy(&output.stdout);
    let hint = stdout
        .lines()
        .find_map(|l| l.trim().strip_prefix("open in a browser: "))
        .unwrap_or_else(|| panic!("no page to open in:\n{stdout}"));
    assert!(Path::new(hint).is_absolute() && hint.ends_with("report.html"));
    assert!(Path::new(hint).is_file());
    let scene = Scene::load(&model_spec::find_scene("fast-cabin").unwrap()).unwrap();
    check_page(&dir, &scene);
    let data = page_data(&std::fs::read_to_string(dir.join("animation.html")).unwrap());
    assert_eq!(data["title"], "fast-cabin · wind-fast");
    assert_eq!(data["ideal"]["body"], 1, "the platform's ideal pose");
    assert_eq!(data["wind"]["body"], 0, "the wind on the cabin");
    assert_eq!(data["base"], 0);

    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    let markdown = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(html.contains(r#"href="animation.html""#));
    assert!(html.contains("<table>"));
    // the same content: every heading of report.md, its verdict, and every plot embedded
    for heading in markdown.lines().filter_map(|l| l.strip_prefix("## ")) {
        assert!(
            html.contains(&format!(">{heading}</h2>")),
            "{heading} in report.html"
        );
    }
    assert!(html.contains("Verdict: "));
    let plots = markdown.matches("![").count();
    assert!(plots >= 4);
    assert_eq!(
        html.matches("src=\"data:image/svg+xml;base64,").count(),
        plots
    );
}

#[test]
fn run_animates_a_scene_without_a_hexapod() {
    // the pendulum has no base and no platform: a mechanism's report, and its animation
    let dir = out_dir("run-pendulum-page");
    let output = stewart(&[
        "run",
        "pendulum",
        "--t-end",
        "0.5",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(output.status.success());
    assert!(dir.join("report.md").exists());
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        stdout.contains("open in a browser: ") && stdout.contains("animation.html"),
        "{stdout}"
    );
    let scene = Scene::load(&model_spec::find_scene("pendulum").unwrap()).unwrap();
    check_page(&dir, &scene);
}
