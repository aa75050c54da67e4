//! The shipped scenes: counts, the leg table of docs/plant.md, the hexapod's naming and order.

use model_spec::kinematics::rotation;
use model_spec::validate::initial_rank;
use model_spec::{constraint_residuals, find_scene, scenes_dir, BodyRef, Primitive, Scene};
use nalgebra::Vector3;

fn shipped(name: &str) -> Scene {
    let path = find_scene(name).unwrap_or_else(|e| panic!("{e}"));
    Scene::load(&path).unwrap_or_else(|e| panic!("{e}"))
}

/// bodies, coordinates, constraints, dof; the initial residual (≤ 1e-9) and the rank (full).
fn check_counts(name: &str, bodies: usize, coordinates: usize, constraints: usize, dof: usize) {
    let scene = shipped(name);
    assert_eq!(scene.name, name);
    assert_eq!(scene.bodies.len(), bodies, "{name}: bodies");
    assert_eq!(scene.coordinates(), coordinates, "{name}: coordinates");
    assert_eq!(
        scene.constraint_equations(),
        constraints,
        "{name}: constraints"
    );
    assert_eq!(scene.constraint_names().len(), constraints, "{name}: names");
    assert_eq!(scene.degrees_of_freedom(), dof, "{name}: dof");
    let phi = constraint_residuals(&scene, &scene.initial_coordinates());
    assert_eq!(phi.len(), constraints);
    let worst = phi.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    assert!(worst <= 1e-9, "{name}: initial residual {worst}");
    assert_eq!(initial_rank(&scene), constraints, "{name}: rank");
}

#[test]
fn planar_loops_of_revolute_joints_are_accepted_without_their_redundant_rows() {
    // 4 revolute joints (20 equations) and 3 normalizations for 21 coordinates, rank 20: the last
    // joint's z translation and out-of-plane rotations depend on the rest of the loop.
    check_counts("four-bar", 3, 21, 20, 1);
    let scene = shipped("four-bar");
    assert_eq!(
        scene.redundant_row_names(),
        ["D.sph.z", "D.dot1.1", "D.dot1.2"]
    );
    assert_eq!(scene.joints[3].equations(), 2);
    // the slider-crank: the translational guide is the last joint, so it loses its rows
    check_counts("slider-crank", 3, 21, 20, 1);
    assert_eq!(shipped("slider-crank").redundant_row_names().len(), 3);
    // a spatial loop with skew axes has none
    check_counts("spatial-rssr", 2, 14, 13, 1);
    assert!(shipped("spatial-rssr").redundant_row_names().is_empty());
}

#[test]
fn fast_cabin_counts() {
    check_counts("fast-cabin", 14, 98, 80, 18);
    let scene = shipped("fast-cabin");
    assert_eq!(scene.springs.len(), 12);
    assert!(scene
        .springs
        .iter()
        .all(|s| s.tension_only && s.body_i == BodyRef::Ground));
    assert_eq!(scene.actuators.len(), 6);
    assert!(scene.settings.wind.is_some() && scene.settings.controller.is_some());
    // docs/plant.md, Runs, the stress suite's three, and the two runs without a controller
    let names: Vec<&str> = scene
        .settings
        .runs
        .iter()
        .map(|r| r.name.as_str())
        .collect();
    assert_eq!(
        names,
        [
            "wind",
            "wind-fast",
            "wind-model-ff",
            "wind-locked",
            "step-x",
            "step-z",
            "stiff-servo",
            "storm",
            "long",
            "wind-soft",
            "held",
            "free",
            "held-wind"
        ]
    );
    let run = |name: &str| {
        scene
            .settings
            .runs
            .iter()
            .find(|r| r.name == name)
            .expect("listed")
    };
    let period = |name: &str| run(name).controller.as_ref().map(|c| c.period);
    assert_eq!(period("wind"), Some(0.1));
    assert_eq!(period("wind-fast"), Some(0.02));
    // the stress runs' overrides
    let servo = run("stiff-servo").controller.as_ref().expect("controlled");
    assert_eq!((servo.kp, servo.kv, servo.lag), (2.0e7, 2.45e6, 0.005));
    assert_eq!(run("storm").wind_scale, 20.0);
    assert_eq!(run("long").t_end, 3600.0);
    assert_eq!(
        run("wind-model-ff")
            .controller
            .as_ref()
            .map(|c| c.feedforward),
        Some(model_spec::settings::Feedforward::Model)
    );
    assert!(run("wind-locked").controller.is_none() && run("wind-locked").wind.is_some());
    assert_eq!(
        run("wind-locked").scene.as_deref(),
        Some("fast-cabin-locked")
    );
    assert_eq!(run("step-x").step, Vector3::new(0.5, 0.0, 0.0));
    assert!(run("step-z").wind.is_none());
    let defaults: Vec<&str> = scene
        .settings
        .runs
        .iter()
        .filter(|r| r.default)
        .map(|r| r.name.as_str())
        .collect();
    assert_eq!(defaults, ["wind", "wind-fast"]);
    // held-wind: the wind's mean only, its fluctuation left out
    let held_wind = run("held-wind").wind.as_ref().expect("wind on");
    assert_eq!(held_wind.mean, Vector3::new(15_000.0, 15_000.0, 15_000.0));
    assert_eq!(held_wind.std, Vector3::zeros());
    assert_eq!(run("wind").wind.as_ref().map(|w| w.std.x), Some(1_000.0));
    let bench: Vec<&str> = scene.bench_runs().iter().map(|r| r.name.as_str()).collect();
    assert_eq!(bench, ["wind-fast", "held-wind"]);
}

#[test]
fn fast_cabin_locked_counts() {
    // a distance joint per leg: 6 more equations, 6 fewer degrees of freedom (the lower-leg spins
    // and the base's 6 remain)
    check_counts("fast-cabin-locked", 14, 98, 86, 12);
    let scene = shipped("fast-cabin-locked");
    let locks: Vec<&str> = scene
        .joints
        .iter()
        .filter(|j| j.kind == model_spec::JointKind::Distance)
        .map(|j| j.name.as_str())
        .collect();
    assert_eq!(locks, ["L1", "L2", "L3", "L4", "L5", "L6"]);
}

#[test]
fn rigid_base_counts() {
    check_counts("rigid-base", 13, 91, 79, 12);
    let scene = shipped("rigid-base");
    assert_eq!(
        scene.hexapod.as_ref().map(|h| h.base),
        Some(BodyRef::Ground)
    );
    assert!(scene.springs.is_empty());
}

#[test]
fn fast_cabin_wide_counts() {
    check_counts("fast-cabin-wide", 14, 98, 80, 18);
    let hex = shipped("fast-cabin-wide").hexapod.expect("hexapod");
    assert!((hex.platform_points[0].norm() - 2.5).abs() < 1e-12);
    let angle = hex.base_points[1]
        .y
        .atan2(hex.base_points[1].x)
        .to_degrees();
    assert!((angle - 20.0).abs() < 1e-12, "base angle 2 = {angle}");
}

#[test]
fn pendulum_example_loads() {
    check_counts("pendulum", 1, 7, 6, 1);
}

/// The leg table of docs/plant.md: a_i (4 decimals), b_i world (4), d_i and h1 (5), as printed.
#[test]
fn fast_cabin_reproduces_the_leg_table() {
    #[rustfmt::skip]
    let table: [[[f64; 3]; 4]; 6] = [
        [[4.7330, -1.2682, 0.0], [1.2728, -1.2728, -7.0], [0.44314, 0.00059, 0.89645], [-0.00132, 1.00000, 0.0]],
        [[4.7330, 1.2682, 0.0], [1.2728, 1.2728, -7.0], [0.44314, -0.00059, 0.89645], [0.00132, 1.00000, 0.0]],
        [[-1.2682, 4.7330, 0.0], [0.4659, 1.7387, -7.0], [-0.22208, 0.38347, 0.89645], [-0.86536, -0.50115, 0.0]],
        [[-3.4648, 3.4648, 0.0], [-1.7387, 0.4659, -7.0], [-0.22106, 0.38406, 0.89645], [-0.86669, -0.49885, 0.0]],
        [[-3.4648, -3.4648, 0.0], [-1.7387, -0.4659, -7.0], [-0.22106, -0.38406, 0.89645], [0.86669, -0.49885, 0.0]],
        [[-1.2682, -4.7330, 0.0], [0.4659, -1.7387, -7.0], [-0.22208, -0.38347, 0.89645], [0.86536, -0.50115, 0.0]],
    ];
    let scene = shipped("fast-cabin");
    let hex = scene.hexapod.as_ref().expect("hexapod");
    let platform = &scene.bodies[hex.platform];
    let close = |got: &Vector3<f64>, want: &[f64; 3], tol: f64, what: &str| {
        let err = (got - Vector3::from(*want)).amax();
        assert!(err <= tol, "{what}: got {got:?}, table {want:?}");
    };
    for (k, [a, b, d, h1]) in table.iter().enumerate() {
        let leg = k + 1;
        close(&hex.base_points[k], a, 0.5e-4 + 1e-12, &format!("a_{leg}"));
        let b_world = platform.position + rotation(&platform.orientation) * hex.platform_points[k];
        close(&b_world, b, 0.5e-4 + 1e-12, &format!("b_{leg}"));
        let (upper, lower) = hex.legs[k];
        let z_upper = rotation(&scene.bodies[upper].orientation) * Vector3::z();
        let z_lower = rotation(&scene.bodies[lower].orientation) * Vector3::z();
        close(&z_upper, d, 0.5e-5 + 1e-12, &format!("d_{leg} (upper z)"));
        close(&z_lower, d, 0.5e-5 + 1e-12, &format!("d_{leg} (lower z)"));
        let u = &scene.joints[k];
        assert_eq!(u.name, format!("U{leg}"));
        let Primitive::Dot1 { a_i: h1_base, .. } = &u.primitives[1] else {
            panic!("U{leg}: second primitive is not a dot-1");
        };
        close(h1_base, h1, 0.5e-5 + 1e-12, &format!("h1 of U{leg}"));
    }
    // Nominal leg length, docs/plant.md: 7.8085 m.
    let a_world = hex.base_points[0];
    let b_world = platform.position + hex.platform_points[0];
    assert!(((a_world - b_world).norm() - 7.8085).abs() < 0.5e-4);
}

#[test]
fn hexapod_names_and_order() {
    let scene = shipped("fast-cabin");
    let names: Vec<&str> = scene.bodies.iter().map(|b| b.name.as_str()).collect();
    assert_eq!(&names[..4], ["base", "platform", "upper1", "lower1"]);
    assert_eq!(names[13], "lower6");
    let joints: Vec<&str> = scene.joints.iter().map(|j| j.name.as_str()).collect();
    let expected: Vec<String> = ["U", "C", "S"]
        .iter()
        .flat_map(|t| (1..=6).map(move |i| format!("{t}{i}")))
        .collect();
    assert_eq!(joints, expected);
    let hex = scene.hexapod.as_ref().expect("hexapod");
    assert_eq!(hex.legs[2], (6, 7));
    for (k, &a) in hex.actuators.iter().enumerate() {
        let act = &scene.actuators[a];
        assert_eq!(act.name, format!("leg{}", k + 1));
        assert_eq!(act.body_i, BodyRef::Body(hex.legs[k].0));
        assert_eq!(act.body_j, BodyRef::Body(hex.legs[k].1));
    }
    assert_eq!(
        &scene.constraint_names()[..4],
        ["U1.sph.x", "U1.sph.y", "U1.sph.z", "U1.dot1"]
    );
}

#[test]
fn find_scene_by_name_path_and_error() {
    let by_name = find_scene("rigid-base").expect("by name");
    assert_eq!(by_name, scenes_dir().join("rigid-base.toml"));
    let by_path = find_scene(by_name.to_str().expect("utf-8 path")).expect("by path");
    assert_eq!(by_path, by_name);
    // the stress suite's scenes by their names too (`stress/…` is a path from the folder)
    let stress = scenes_dir().join("stress").join("light-legs.toml");
    assert_eq!(find_scene("light-legs").expect("stress scene"), stress);
    assert_eq!(
        find_scene("stress/light-legs").expect("stress scene"),
        stress
    );
    let message = find_scene("no-such-scene")
        .expect_err("missing")
        .to_string();
    assert!(message.starts_with("no-such-scene: "), "{message}");
    assert!(
        message.contains("fast-cabin, fast-cabin-locked"),
        "{message}"
    );
}

/// Φ by hand for the pendulum example: shifting the bob by 0.1 m in x opens the hinge's spherical
/// rows by exactly that; scaling its Euler parameters shows in its normalization row only.
#[test]
fn constraint_residuals_follow_the_definitions() {
    let scene = shipped("pendulum");
    assert_eq!(
        scene.constraint_names(),
        [
            "hinge.sph.x",
            "hinge.sph.y",
            "hinge.sph.z",
            "hinge.dot1.1",
            "hinge.dot1.2",
            "bob.norm"
        ]
    );
    let mut q = scene.initial_coordinates();
    q[0] += 0.1;
    let phi = constraint_residuals(&scene, &q);
    let expected = [0.1, 0.0, 0.0, 0.0, 0.0, 0.0];
    for (row, (got, want)) in phi.iter().zip(expected).enumerate() {
        assert!((got - want).abs() < 1e-15, "row {row}: {got} vs {want}");
    }
    let mut q = scene.initial_coordinates();
    q[3..7].iter_mut().for_each(|e| *e *= 1.1);
    let phi = constraint_residuals(&scene, &q);
    assert!(
        (phi[5] - (1.21 - 1.0)).abs() < 1e-14,
        "normalization {}",
        phi[5]
    );
    // A = E Gᵀ scales by pᵀp off the sphere: the hinge point moves, the dot-1 rows stay 0.
    assert!(phi[3].abs() < 1e-15 && phi[4].abs() < 1e-15);
}

#[test]
fn runs_by_name_and_by_default() {
    let scene = shipped("fast-cabin");
    assert_eq!(scene.run("storm").expect("listed").name, "storm");
    let names = |runs: Vec<&model_spec::settings::Run>| -> Vec<String> {
        runs.iter().map(|r| r.name.clone()).collect()
    };
    assert_eq!(names(scene.default_runs()), ["wind", "wind-fast"]);
    let message = scene.run("gale").expect_err("unknown").to_string();
    assert!(
        message.starts_with("scene fast-cabin has no run \"gale\" (runs: wind, wind-fast, "),
        "{message}"
    );
    // without a `default = true` the first run listed
    let pendulum = shipped("pendulum");
    assert_eq!(
        names(pendulum.default_runs()),
        [pendulum.settings.runs[0].name.clone()]
    );
}
