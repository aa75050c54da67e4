//! Sweep files: expansion into cases with stable ids, and located errors for bad files.

use std::path::Path;

use model_spec::overrides::Override;
use model_spec::settings::{IdealMode, Servo};
use model_spec::sweep::{Keep, Sweep};

fn sweep(text: &str) -> Sweep {
    Sweep::from_toml_str(text, Path::new("s.toml")).unwrap_or_else(|e| panic!("{e}"))
}

/// The rendered errors of `text` read as `s.toml` (panics if it is accepted).
fn errors(text: &str) -> Vec<String> {
    match Sweep::from_toml_str(text, Path::new("s.toml")) {
        Ok(s) => panic!("accepted, {} cases:\n{text}", s.cases.len()),
        Err(e) => e.errors.iter().map(ToString::to_string).collect(),
    }
}

#[track_caller]
fn assert_single(text: &str, expected: &str) {
    assert_eq!(errors(text), [expected.to_string()]);
}

const STUDY: &str = r#"
scene = "fast-cabin"
run = "wind"

[settings]
integrator = "dopri5"
tol = 1e-6

[[cases]]
servo = ["continuous", "sampled"]
reference = ["extrapolate", "hold"]
period = [0.01, 0.02, 0.05, 0.08, 0.1, 0.12, 0.15, 0.2]
lag = [0.01, 0.02, 0.02, 0.02, 0.02, 0.02, 0.02, 0.02]
zip = ["period", "lag"]

[[cases]]
period = [0.1, 0.02]
measurement_noise = [0.001, 0.003]
"#;

#[test]
fn a_grid_varies_the_first_axis_slowest_and_zipped_axes_together() {
    let s = sweep(STUDY);
    assert_eq!(s.cases.len(), 4 * 8 + 4);
    assert_eq!(s.scene.name, "fast-cabin");
    assert_eq!(s.keep, Keep::ALL);
    assert_eq!(s.deviation_bound, None);
    assert_eq!(s.settings.tol, Some(1e-6));
    assert_eq!(
        s.settings.integrator.as_ref().map(|i| i.value.as_str()),
        Some("dopri5")
    );
    // period (with its lag) before reference before servo, whatever the order in the file
    assert_eq!(
        s.cases[0].overrides,
        [
            Override::Period(0.01),
            Override::Lag(0.01),
            Override::Ideal(IdealMode::Extrapolate),
            Override::Servo(Servo::Continuous),
        ]
    );
    assert_eq!(
        s.cases[1].label(),
        "run=wind period=0.01 lag=0.01 reference=extrapolate servo=sampled"
    );
    assert_eq!(
        s.cases[2].label(),
        "run=wind period=0.01 lag=0.01 reference=hold servo=continuous"
    );
    assert_eq!(
        s.cases[4].label(),
        "run=wind period=0.02 lag=0.02 reference=extrapolate servo=continuous"
    );
    assert_eq!(
        s.cases[33].label(),
        "run=wind period=0.1 measurement_noise=0.003"
    );
    for (k, case) in s.cases.iter().enumerate() {
        assert_eq!(case.index, k);
    }
    // the overrides are applied to the run that is simulated
    let c = &s.cases[2].run;
    let controller = c.controller.as_ref().expect("wind has a controller");
    assert_eq!(
        (controller.period, controller.lag, controller.ideal),
        (0.01, 0.01, IdealMode::Hold)
    );
    let noisy = s.cases[33].run.controller.as_ref().expect("controller");
    assert_eq!((noisy.period, noisy.measurement_noise), (0.1, 0.003));
    assert_eq!(noisy.lag, 0.02, "the run's own lag where no axis sets it");
}

#[test]
fn ids_depend_on_the_values_alone() {
    let s = sweep(STUDY);
    let ids: std::collections::HashSet<&str> = s.cases.iter().map(|c| c.id.as_str()).collect();
    assert_eq!(ids.len(), s.cases.len(), "ids are distinct");
    assert!(s.cases.iter().all(|c| c.id.len() == 16));
    // the noise block alone, first: the same cases keep their ids at other places
    let alone = sweep(
        "scene = \"fast-cabin\"\nrun = \"wind\"\n[[cases]]\nmeasurement_noise = [0.001, 0.003]\n\
         period = [0.1, 0.02]\n",
    );
    for case in &alone.cases {
        let same = s
            .cases
            .iter()
            .find(|c| c.label() == case.label())
            .expect("in the study");
        assert_eq!(same.id, case.id, "{}", case.label());
        assert_ne!(same.index, case.index);
    }
    // the fingerprint follows the content, not the layout
    let reordered = STUDY.replace(
        "servo = [\"continuous\", \"sampled\"]\nreference = [\"extrapolate\", \"hold\"]",
        "reference = [\"extrapolate\", \"hold\"]  # a comment\nservo = [\"continuous\", \"sampled\"]",
    );
    assert_ne!(reordered, STUDY);
    assert_eq!(sweep(&reordered).fingerprint, s.fingerprint);
    let moved = STUDY.replace("\n[settings]", "\n# the settings\n\n[settings]");
    assert_eq!(sweep(&moved).fingerprint, s.fingerprint);
    let other = STUDY.replace("0.003]", "0.004]");
    assert_ne!(sweep(&other).fingerprint, s.fingerprint);
    let looser = STUDY.replace("tol = 1e-6", "tol = 1e-5");
    assert_ne!(sweep(&looser).fingerprint, s.fingerprint);
    // the same cases on a scene file beside the sweep, once as shipped, once with other gains
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("sweep-scene");
    std::fs::create_dir_all(&dir).expect("folder");
    let shipped = std::fs::read_to_string(model_spec::scenes_dir().join("fast-cabin.toml"))
        .expect("fast-cabin.toml");
    let beside = |scene: &str| {
        std::fs::write(dir.join("my-cabin.toml"), scene).expect("scene file");
        let text = STUDY.replace("\"fast-cabin\"", "\"my-cabin.toml\"");
        Sweep::from_toml_str(&text, &dir.join("s.toml")).unwrap_or_else(|e| panic!("{e}"))
    };
    let same = beside(&shipped);
    assert_eq!(same.scene_file, dir.join("my-cabin.toml"));
    assert_eq!(
        same.fingerprint, s.fingerprint,
        "the same scene, read from elsewhere"
    );
    let stiffer = beside(&shipped.replace("kp = 200000.0", "kp = 250000.0"));
    assert_eq!(stiffer.cases.len(), s.cases.len());
    assert_ne!(stiffer.fingerprint, s.fingerprint);
}

#[test]
fn ranges_seeds_single_values_and_a_run_axis() {
    let s = sweep(
        r#"
scene = "fast-cabin"
keep = ["verdict", "rms"]
[[cases]]
run = ["wind-fast", "wind-model-ff"]
seed = { from = 1, to = 100 }
t_end = 50
"#,
    );
    assert_eq!(s.cases.len(), 200);
    assert_eq!(s.keep, [Keep::Rms, Keep::Verdict]);
    assert_eq!(s.cases[0].label(), "run=wind-fast t_end=50 seed=1");
    assert_eq!(s.cases[199].label(), "run=wind-model-ff t_end=50 seed=100");
    let run = &s.cases[199].run;
    assert_eq!(run.wind.as_ref().map(|w| w.seed), Some(100));
    assert_eq!(run.t_end, 50.0);
    let gains = sweep(
        r#"
scene = "fast-cabin"
run = "wind-fast"
[[cases]]
kp = { from = 1e5, to = 4e5, steps = 3, spacing = "log" }
kv = { from = 10000, to = 30000, steps = 3 }
"#,
    );
    let labels: Vec<String> = gains.cases.iter().map(|c| c.label()).collect();
    assert_eq!(labels.len(), 9);
    assert_eq!(labels[0], "run=wind-fast kp=100000 kv=10000");
    assert_eq!(labels[4], "run=wind-fast kp=200000 kv=20000");
    assert_eq!(labels[8], "run=wind-fast kp=400000 kv=30000");
    // an empty block is the base run itself
    let one = sweep("scene = \"fast-cabin\"\nrun = \"held\"\n[[cases]]\n");
    assert_eq!(one.cases.len(), 1);
    assert_eq!(one.cases[0].label(), "run=held");
}

#[test]
fn an_unknown_axis_names_the_valid_ones() {
    assert_single(
        "scene = \"fast-cabin\"\nrun = \"wind\"\n[[cases]]\nperod = [0.1]\n",
        "s.toml:4:1: unknown axis `perod`; the axes are run, t_end, period, lag, kp, kv, \
         reference, servo, feedforward, measurement_noise, wind_scale, seed (and `zip` groups \
         them)",
    );
}

#[test]
fn bad_values_are_located_at_the_value() {
    let head = "scene = \"fast-cabin\"\nrun = \"wind\"\n[[cases]]\n";
    assert_eq!(
        errors(&format!(
            "{head}period = [0.1, -0.2, \"fast\"]\nreference = [\"hold\", \"holdd\"]\n\
             seed = [-1]\n"
        )),
        [
            "s.toml:4:16: period must be > 0, got -0.2",
            "s.toml:4:22: period: expected a number, got \"fast\"",
            "s.toml:5:22: unknown variant `holdd`, expected `extrapolate` or `hold`",
            "s.toml:6:9: seed must be ≥ 0, got -1",
        ]
    );
    assert_single(
        &format!("{head}period = {{ from = 0.1, to = 0.2 }}\n"),
        "s.toml:4:10: period: a range of numbers needs steps (the count, ≥ 2)",
    );
    assert_single(
        &format!("{head}seed = {{ from = 1, to = 10, steps = 5 }}\n"),
        "s.toml:4:8: seed: an integer range takes every integer from..to; drop steps and spacing",
    );
    assert_single(
        &format!("{head}servo = {{ from = 1, to = 2 }}\n"),
        "s.toml:4:9: servo: a range needs a numeric axis; give a list",
    );
    assert_single(
        &format!("{head}kp = {{ from = 0, to = 1, steps = 3, spacing = \"log\" }}\n"),
        "s.toml:4:6: kp: a log range needs from and to > 0, got 0 and 1",
    );
    assert_single(
        &format!("{head}period = []\n"),
        "s.toml:4:10: period: the axis has no values",
    );
    let e = errors(&format!(
        "{head}kp = {{ from = 1, to = 2, steps = 3, by = 1 }}\n"
    ));
    assert!(
        e[0].starts_with("s.toml:4:37: unknown field `by`"),
        "{}",
        e[0]
    );
}

#[test]
fn zip_needs_axes_of_the_block_with_as_many_values() {
    let head = "scene = \"fast-cabin\"\nrun = \"wind\"\n[[cases]]\nperiod = [0.05, 0.1]\n";
    assert_single(
        &format!("{head}lag = [0.02]\nzip = [\"period\", \"lag\"]\n"),
        "s.toml:6:1: zip: zipped axes need as many values each; period has 2, lag has 1",
    );
    assert_single(
        &format!("{head}zip = [\"period\", \"kp\"]\n"),
        "s.toml:5:18: zip: \"kp\" is no axis of this block",
    );
    assert_single(
        &format!("{head}zip = [\"period\"]\n"),
        "s.toml:5:1: zip: name at least two axes of the block",
    );
}

#[test]
fn cases_are_checked_against_the_scene() {
    assert_single(
        "scene = \"fast-cabin\"\nrun = \"wnd\"\n[[cases]]\n[[cases]]\nkp = [1e5]\n",
        "s.toml:2:7: scene fast-cabin has no run \"wnd\" (runs: wind, wind-fast, \
         wind-model-ff, wind-locked, step-x, step-z, stiff-servo, storm, long, wind-soft, held, \
         free, held-wind)",
    );
    assert_single(
        "scene = \"fast-cabin\"\n[[cases]]\nrun = [\"held\", \"wind\"]\nperiod = [0.05]\n",
        "s.toml:4:10: period: run \"held\" has no controller (it needs controller = true)",
    );
    assert_single(
        "scene = \"fast-cabin\"\nrun = \"step-x\"\n[[cases]]\nseed = [2]\n",
        "s.toml:4:8: seed: run \"step-x\" has no wind (it needs wind = true)",
    );
    // the scene's lag is 0.02 s: too long for T = 0.01 s
    assert_single(
        "scene = \"fast-cabin\"\nrun = \"wind\"\n[[cases]]\nperiod = [0.01, 0.02]\n",
        "s.toml:3:1: case run=wind period=0.01: run \"wind\": lag 0.02 s must not exceed the \
         period 0.01 s",
    );
    assert_single(
        "scene = \"fast-cabin\"\n[[cases]]\nkp = [1e5]\n",
        "s.toml:2:1: no run: give `run = \"NAME\"` at the top of the file or a `run` axis",
    );
    assert_single(
        "scene = \"fast-cabin\"\nrun = \"wind\"\n[[cases]]\nkp = [1e5, 2e5]\n[[cases]]\nkp = [2e5]\n",
        "s.toml:5:1: case 2 (run=wind kp=200000) repeats case 1: each case once",
    );
    let e = errors("scene = \"fast-cabn\"\nrun = \"wind\"\n[[cases]]\n");
    assert_eq!(e.len(), 1);
    assert!(
        e[0].starts_with(
            "s.toml:1:9: scene \"fast-cabn\": no such file beside the sweep and no shipped scene \
             of that name; shipped: conservative, fast-cabin"
        ),
        "{}",
        e[0]
    );
}

#[test]
fn the_file_itself_is_checked_like_a_scene() {
    let e = errors("scene = \"fast-cabin\"\nrun = \"wind\"\ncolour = 1\n[[cases]]\n");
    assert!(
        e[0].starts_with("s.toml:3:1: unknown field `colour`"),
        "{}",
        e[0]
    );
    let e = errors("scene = \"fast-cabin\"\nkeep = [\"rms\", \"everything\"]\n[[cases]]\n");
    assert!(
        e[0].starts_with("s.toml:2:16: unknown variant `everything`, expected one of `rms`"),
        "{}",
        e[0]
    );
    assert_single(
        "scene = \"fast-cabin\"\nrun = \"wind\"\ndeviation_bound = -1.0\n[[cases]]\nkp = 1e5\n",
        "s.toml:3:19: deviation_bound must be > 0 (m), got -1",
    );
    assert_single(
        "scene = \"fast-cabin\"\nrun = \"wind\"\n[settings]\nstep = 0\n[[cases]]\n",
        "s.toml:4:8: settings: step must be > 0, got 0",
    );
    assert_eq!(
        errors("scene = \"fast-cabin\"\nrun = \"wind\"\n[settings]\ntol = 1e-6\nstep = 0.01\n[[cases]]\n"),
        ["s.toml:5:8: settings: give tol (adaptive steps) or step (fixed step), not both"]
    );
    assert_single(
        "scene = \"fast-cabin\"\nrun = \"wind\"\n",
        "s.toml: no [[cases]]: a sweep needs at least one block of cases",
    );
    let e = errors("scene = \"fast-cabin\"\nrun = [\n");
    assert!(e[0].starts_with("s.toml:2:"), "{}", e[0]);
}

#[test]
fn overrides_change_a_run_with_the_checks_of_a_scene_file() {
    let scene = model_spec::Scene::load(&model_spec::scenes_dir().join("fast-cabin.toml"))
        .unwrap_or_else(|e| panic!("{e}"));
    let run = |name: &str| scene.run(name).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(
        run("held").with_overrides(&[Override::Kp(1e5)]),
        Err("run \"held\": kp needs controller = true, and the run has none".to_string())
    );
    assert_eq!(
        run("step-x").with_overrides(&[Override::Seed(3)]),
        Err("run \"step-x\": seed needs wind = true, and the run has none".to_string())
    );
    assert_eq!(
        run("wind").with_overrides(&[Override::Period(-1.0)]),
        Err("run \"wind\": period must be > 0, got -1".to_string())
    );
    assert_eq!(
        run("wind").with_overrides(&[Override::MeasurementNoise(f64::NAN)]),
        Err("run \"wind\": measurement_noise must be ≥ 0, got NaN".to_string())
    );
    let changed = run("wind")
        .with_overrides(&[
            Override::TEnd(10.0),
            Override::Kv(1.0),
            Override::WindScale(2.0),
            Override::Seed(7),
        ])
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(changed.t_end, 10.0);
    assert_eq!(changed.wind_scale, 2.0);
    assert_eq!(changed.wind.as_ref().map(|w| w.seed), Some(7));
    assert_eq!(changed.controller.as_ref().map(|c| c.kv), Some(1.0));
    assert_eq!(run("wind").t_end, 200.0, "the scene's run is unchanged");
}

#[test]
fn the_shipped_sweeps_load() {
    let load = |name: &str| {
        Sweep::load(&model_spec::sweep::sweeps_dir().join(name)).unwrap_or_else(|e| panic!("{e}"))
    };
    let study = load("study.toml");
    assert_eq!(study.cases.len(), 36);
    assert_eq!(study.deviation_bound, Some(0.25));
    assert_eq!(
        study.cases[0].label(),
        "run=wind period=0.01 lag=0.01 reference=extrapolate servo=continuous"
    );
    let seeds = load("seeds.toml");
    assert_eq!(seeds.cases.len(), 200);
    assert_eq!(seeds.cases[100].label(), "run=wind-model-ff seed=1");
    let gains = load("gains.toml");
    assert_eq!(gains.cases.len(), 48);
    assert_eq!(
        gains.cases[5].label(),
        "run=wind period=0.02 kp=200000 kv=24500"
    );
    // every shipped file is one of these
    let files = std::fs::read_dir(model_spec::sweep::sweeps_dir())
        .expect("sweeps folder")
        .count();
    assert_eq!(files, 3);
}

#[test]
fn shards_split_the_cases_into_disjoint_slices() {
    use model_spec::sweep::Shard;
    let s = sweep(STUDY);
    let shards: Vec<Shard> = (0..4)
        .map(|i| Shard::parse(&format!("{i}/4")).unwrap_or_else(|e| panic!("{e}")))
        .collect();
    for case in &s.cases {
        let owners: Vec<&Shard> = shards.iter().filter(|sh| sh.contains(case)).collect();
        assert_eq!(owners.len(), 1, "case {} in exactly one shard", case.index);
    }
    let sizes: Vec<usize> = shards
        .iter()
        .map(|sh| s.cases.iter().filter(|c| sh.contains(c)).count())
        .collect();
    assert_eq!(sizes, [9, 9, 9, 9]);
    assert!(s.cases.iter().all(|c| Shard::WHOLE.contains(c)));
    assert_eq!(shards[3].to_string(), "3/4");
    assert_eq!(Shard::parse(" 1 / 2 "), Ok(Shard { index: 1, count: 2 }));
    for bad in ["4/4", "1", "a/2", "-1/2", "0/0"] {
        assert_eq!(
            Shard::parse(bad),
            Err(format!(
                "shard `{bad}`: expected I/N with 0 ≤ I < N, e.g. 0/4"
            ))
        );
    }
    // Slurm arrays (the variables as Slurm sets them): --array=0-3, --array=1-4, --array=0-6:2
    assert_eq!(
        Shard::from_slurm_array(2, 0, 3, 4, None),
        Ok(Shard { index: 2, count: 4 })
    );
    assert_eq!(
        Shard::from_slurm_array(1, 1, 4, 4, Some(1)),
        Ok(Shard { index: 0, count: 4 })
    );
    assert_eq!(
        Shard::from_slurm_array(6, 0, 6, 4, Some(2)),
        Ok(Shard { index: 3, count: 4 })
    );
    // --array=0,3,7: MIN 0, MAX 7, COUNT 3, STEP 1; refused by every task, the first too
    for id in [0, 3, 7] {
        assert_eq!(
            Shard::from_slurm_array(id, 0, 7, 3, Some(1)),
            Err(format!(
                "Slurm array task {id}: the array's 3 tasks from 0 to 7 are not evenly stepped \
                 by 1; submit the sweep as e.g. --array=0-2"
            ))
        );
    }
    assert!(Shard::from_slurm_array(3, 0, 6, 4, Some(2)).is_err());
}

#[test]
fn the_fingerprint_covers_the_scene_variant_a_run_names() {
    let dir = std::env::temp_dir().join(format!("stewart-sweep-variant-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a folder");
    let scenes = model_spec::scenes_dir();
    let variant = dir.join("variant.toml");
    let locked = std::fs::read_to_string(scenes.join("fast-cabin-locked.toml")).expect("shipped");
    std::fs::write(&variant, &locked).expect("written");
    let base = std::fs::read_to_string(scenes.join("fast-cabin.toml")).expect("shipped");
    let named = format!("scene = {:?}", variant.display().to_string());
    assert!(base.contains("scene = \"fast-cabin-locked\""));
    std::fs::write(
        dir.join("base.toml"),
        base.replace("scene = \"fast-cabin-locked\"", &named),
    )
    .expect("written");
    let text = "scene = \"base.toml\"\nrun = \"wind-locked\"\n[[cases]]\nwind_scale = [0.5, 1.0]\n";
    let path = dir.join("s.toml");
    let load = || Sweep::from_toml_str(text, &path).unwrap_or_else(|e| panic!("{e}"));
    let before = load();
    assert_eq!(before.variants.len(), 1);
    assert_eq!(before.scene_of(&before.cases[0]).name, "fast-cabin-locked");
    assert_eq!(load().fingerprint, before.fingerprint, "the same files");
    // one number of the variant changed: its first body's mass, 1 % more
    let k = locked.find("mass = ").expect("a mass");
    let end = k + locked[k..].find('\n').expect("a line end");
    let line = &locked[k..end];
    let value: f64 = line["mass = ".len()..]
        .split_whitespace()
        .next()
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("a number in {line:?}"));
    std::fs::write(
        &variant,
        format!("{}mass = {}{}", &locked[..k], value * 1.01, &locked[end..]),
    )
    .expect("written");
    let after = load();
    assert_ne!(after.fingerprint, before.fingerprint, "the variant changed");
    assert_eq!(after.cases, before.cases, "the same cases");
    std::fs::remove_dir_all(&dir).ok();
}
