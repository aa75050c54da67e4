//! Bad specs: every error is reported, each with its file, location or element, and value.

use std::path::Path;

use model_spec::kinematics::rotation;
use model_spec::Scene;

/// The rendered errors of `text` read as `t.toml` (panics if it is accepted).
fn errors(text: &str) -> Vec<String> {
    match Scene::from_toml_str(text, Path::new("t.toml")) {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => {
            let lines: Vec<String> = e.to_string().lines().map(str::to_string).collect();
            assert_eq!(lines.len(), e.errors.len(), "one line per error");
            lines
        }
    }
}

fn ok(text: &str) -> Scene {
    Scene::from_toml_str(text, Path::new("t.toml")).unwrap_or_else(|e| panic!("{e}"))
}

/// One body `b` of unit mass at the origin, then `rest`.
fn with_body(rest: &str) -> String {
    format!("[[bodies]]\nname = \"b\"\nmass = 1.0\ninertia = [1, 1, 1]\n{rest}")
}

#[track_caller]
fn assert_single(text: &str, expected: &str) {
    assert_eq!(errors(text), [expected.to_string()]);
}

#[test]
fn unknown_body_names_its_location() {
    let text = with_body(
        "\n[[joints]]\nname = \"U3\"\ntype = \"spherical\"\nbody_i = \"ground\"\nbody_j = \"bse\"\npoint_i = [0, 0, 0]\npoint_j = [0, 0, 0]\n",
    );
    assert_single(&text, "t.toml:10:10: joint \"U3\": unknown body \"bse\"");
}

#[test]
fn unknown_key_is_rejected_with_its_location() {
    let text = with_body("colour = \"red\"\n");
    let e = errors(&text);
    assert_eq!(e.len(), 1);
    assert!(
        e[0].starts_with("t.toml:5:1: unknown field `colour`"),
        "{}",
        e[0]
    );
}

#[test]
fn syntax_and_type_errors_have_locations() {
    let e = errors("[[bodies]]\nname = \"b\"\nmass = \"heavy\"\ninertia = [1, 1, 1]\n");
    assert_eq!(e.len(), 1);
    assert!(e[0].starts_with("t.toml:3:8: "), "{}", e[0]);
    let e = errors("gravity = [0, 0,\n");
    assert!(e[0].starts_with("t.toml:"), "{}", e[0]);
    let e = errors(&with_body("\n[[joints]]\nname = \"j\"\ntype = \"hinge\"\n"));
    assert!(
        e[0].starts_with("t.toml:8:8: unknown variant `hinge`"),
        "{}",
        e[0]
    );
}

#[test]
fn mass_must_be_positive() {
    let text = "[[bodies]]\nname = \"upper2\"\nmass = -3\ninertia = [1, 1, 1]\n";
    assert_single(text, "t.toml: body \"upper2\": mass must be > 0, got -3");
}

#[test]
fn inertia_checks() {
    let body = |inertia: &str| format!("[[bodies]]\nname = \"b\"\nmass = 1.0\n{inertia}\n");
    let e = errors(&body(
        "inertia_matrix = [[1, 0.5, 0], [0, 1, 0], [0, 0, 1]]",
    ));
    assert_eq!(e.len(), 1);
    assert!(
        e[0].starts_with("t.toml: body \"b\": inertia matrix must be symmetric"),
        "{}",
        e[0]
    );
    let e = errors(&body("inertia = [1, -1, 1]"));
    assert!(
        e[0].starts_with(
            "t.toml: body \"b\": inertia must be positive definite, smallest principal moment -1"
        ),
        "{}",
        e[0]
    );
    let e = errors(&body("inertia = [1, 1, 3]"));
    assert!(
        e[0].contains(
            "body \"b\": principal moments [1.0, 1.0, 3.0] violate the triangle inequality"
        ),
        "{}",
        e[0]
    );
    // A flat plate is the limit: J1 + J2 = J3 is allowed; a full matrix is diagonalized first.
    ok(&body("inertia = [1, 2, 3]"));
    ok(&body(
        "inertia_matrix = [[2, 0.5, 0], [0.5, 2, 0], [0, 0, 3]]",
    ));
    let e = errors(&body(
        "inertia = [1, 1, 1]\ninertia_matrix = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]",
    ));
    assert!(
        e[0].starts_with("t.toml:2:8: body \"b\": give exactly one of inertia, inertia_matrix"),
        "{}",
        e[0]
    );
}

#[test]
fn duplicate_and_reserved_names() {
    let text = format!("{}{}", with_body(""), with_body(""));
    assert_single(&text, "t.toml:6:8: body \"b\": duplicate name");
    let text = "[[bodies]]\nname = \"ground\"\nmass = 1.0\ninertia = [1, 1, 1]\n";
    assert_single(
        text,
        "t.toml:2:8: body \"ground\": the name is reserved for the fixed world",
    );
    let joint = "\n[[joints]]\nname = \"j\"\ntype = \"spherical\"\nbody_i = \"ground\"\nbody_j = \"b\"\npoint_i = [0, 0, 0]\npoint_j = [0, 0, 0]\n";
    assert_single(
        &with_body(&format!("{joint}{joint}")),
        "t.toml:15:8: joint \"j\": duplicate name",
    );
    // A listed joint may not take a name the hexapod generates.
    let text = std::fs::read_to_string(model_spec::scenes_dir().join("rigid-base.toml"))
        .expect("shipped scene")
        + "\n[[joints]]\nname = \"S2\"\ntype = \"distance\"\nbody_i = \"ground\"\nbody_j = \"platform\"\npoint_i = [0, 0, 0]\npoint_j = [0, 0, 0]\n";
    assert_single(&text, "t.toml: joint \"S2\": duplicate name");
}

#[test]
fn zero_axis_and_self_joint() {
    let joint = |body_j: &str, axis: &str| {
        with_body(&format!(
            "\n[[joints]]\nname = \"h\"\ntype = \"revolute\"\nbody_i = \"b\"\nbody_j = \"{body_j}\"\npoint_i = [0, 0, 0]\npoint_j = [0, 0, 0]\naxis_i = {axis}\n"
        ))
    };
    assert_single(
        &joint("ground", "[0, 0, 0]"),
        "t.toml: joint \"h\": axis_i must be a nonzero finite vector, got [0.0, 0.0, 0.0]",
    );
    assert_single(
        &joint("b", "[1, 0, 0]"),
        "t.toml:10:10: joint \"h\": joins body \"b\" to itself",
    );
    let spring = with_body(
        "\n[[springs]]\nname = \"s\"\nbody_i = \"b\"\npoint_i = [0, 0, 0]\nbody_j = \"b\"\npoint_j = [1, 0, 0]\nstiffness = 1\ndamping = 0\nrest_length = 1\n",
    );
    assert_single(
        &spring,
        "t.toml:10:10: spring \"s\": connects body \"b\" to itself",
    );
}

#[test]
fn axis_requirements_of_joint_types() {
    let joint = |kind: &str, axes: &str| {
        with_body(&format!(
            "\n[[joints]]\nname = \"j\"\ntype = \"{kind}\"\nbody_i = \"ground\"\nbody_j = \"b\"\npoint_i = [0, 0, 0]\npoint_j = [0, 0, 0]\n{axes}"
        ))
    };
    assert_single(
        &joint("cylindrical", ""),
        "t.toml:7:8: joint \"j\": a cylindrical joint needs axis_i",
    );
    assert_single(
        &joint("universal", "axis_i = [1, 0, 0]\n"),
        "t.toml:7:8: joint \"j\": a universal joint needs axis_j",
    );
    assert_single(
        &joint("spherical", "axis_i = [1, 0, 0]\n"),
        "t.toml:7:8: joint \"j\": a spherical joint takes no axis_i or axis_j",
    );
}

#[test]
fn non_finite_numbers() {
    let e = errors(
        "[[bodies]]\nname = \"b\"\nmass = 1.0\ninertia = [1, 1, 1]\nposition = [0, nan, 0]\n",
    );
    assert_eq!(e, ["t.toml: body \"b\": numbers must be finite, got [NaN]"]);
    let e = errors("[[bodies]]\nname = \"b\"\nmass = inf\ninertia = [1, 1, 1]\n");
    assert_eq!(
        e,
        ["t.toml: body \"b\": mass and inertia must be finite numbers"]
    );
}

#[test]
fn euler_parameters_must_be_unit() {
    let e = errors(&with_body("euler = [1, 0, 0, 1e-4]\n"));
    assert_eq!(e.len(), 1);
    assert!(e[0].starts_with("t.toml: body \"b\": euler parameters must be of unit length within 1e-9, got length 1.000000005"), "{}", e[0]);
    let e = errors(&with_body("euler = [1, 0, 0, 0]\nz_along = [0, 0, 1]\n"));
    assert_eq!(
        e,
        ["t.toml:2:8: body \"b\": give at most one of euler, axis_angle, z_along"]
    );
}

#[test]
fn orientation_forms_agree() {
    // A quarter turn about x turns z onto −y.
    let h = std::f64::consts::FRAC_1_SQRT_2;
    let forms = [
        format!("euler = [{h}, {h}, 0, 0]"),
        "axis_angle = { axis = [2, 0, 0], angle_deg = 90 }".to_string(),
        "z_along = [0, -3, 0]".to_string(),
    ];
    let a: Vec<_> = forms
        .iter()
        .map(|f| rotation(&ok(&with_body(&format!("{f}\n"))).bodies[0].orientation))
        .collect();
    for (k, ak) in a.iter().enumerate() {
        assert!((ak - a[0]).amax() < 1e-15, "form {k}: {ak} vs {}", a[0]);
    }
    assert!((a[0] * nalgebra::Vector3::z() + nalgebra::Vector3::y()).amax() < 1e-15);
}

#[test]
fn initial_pose_must_satisfy_the_joints() {
    let text = with_body(
        "position = [0, 0, -1]\n\n[[joints]]\nname = \"ball\"\ntype = \"spherical\"\nbody_i = \"ground\"\nbody_j = \"b\"\npoint_i = [0, 0, 0]\npoint_j = [0, 0, 0.9]\n",
    );
    let e = errors(&text);
    assert_eq!(e.len(), 1);
    assert!(
        e[0].starts_with(
            "t.toml: joint \"ball\": violated at the initial pose, residual 1.000e-1 (> 1e-9)"
        ),
        "{}",
        e[0]
    );
}

#[test]
fn redundant_rows_are_left_out_and_named() {
    // Two revolute hinges about the same axis: 10 joint equations of rank 5. The second hinge's
    // rows depend on the first's and are left out of Φ, which keeps 5 + 1 rows: one degree of
    // freedom, as with one hinge.
    let hinge = |name: &str, x: f64| {
        format!("\n[[joints]]\nname = \"{name}\"\ntype = \"revolute\"\nbody_i = \"ground\"\nbody_j = \"b\"\npoint_i = [{x}, 0, 0]\npoint_j = [{x}, 0, 0]\naxis_i = [1, 0, 0]\n")
    };
    let twice = ok(&with_body(&format!(
        "{}{}",
        hinge("h1", 0.0),
        hinge("h2", 1.0)
    )));
    assert_eq!(
        twice.redundant_row_names(),
        ["h2.sph.x", "h2.sph.y", "h2.sph.z", "h2.dot1.1", "h2.dot1.2"]
    );
    assert_eq!(twice.joints[1].equations(), 0);
    assert_eq!(twice.constraint_equations(), 6);
    assert_eq!(twice.degrees_of_freedom(), 1);
    assert_eq!(
        twice.constraint_names(),
        [
            "h1.sph.x",
            "h1.sph.y",
            "h1.sph.z",
            "h1.dot1.1",
            "h1.dot1.2",
            "b.norm"
        ]
    );
    let once = ok(&with_body(&hinge("h1", 0.0)));
    assert!(once.redundant_row_names().is_empty());
    assert_eq!(once.degrees_of_freedom(), 1);
    // the rows left out still hold along the hinge's motion, and are its rows
    let mut q = twice.initial_coordinates();
    let turn = model_spec::kinematics::from_axis_angle(&nalgebra::Vector3::x(), 0.7);
    q[3..7].copy_from_slice(turn.as_slice());
    let left_out = model_spec::redundant_residuals(&twice, &q);
    assert_eq!(left_out.len(), 5);
    assert!(left_out.iter().all(|r| r.abs() < 1e-15), "{left_out:?}");
    q[1] += 1e-3;
    let moved = model_spec::redundant_residuals(&twice, &q);
    assert!((moved[1] - 1e-3).abs() < 1e-15, "{moved:?}");
}

#[test]
fn nearly_dependent_constraints_name_the_joints() {
    // A ball joint and a rod of 1 nm beside it: the rod's row is independent of the ball's, but
    // a billionth of their size, too small to tell from a dependent one.
    let text = with_body(
        "\n[[joints]]\nname = \"ball\"\ntype = \"spherical\"\nbody_i = \"ground\"\nbody_j = \"b\"\npoint_i = [0, 0, 0]\npoint_j = [0, 0, 0]\n\
         \n[[joints]]\nname = \"rod\"\ntype = \"distance\"\nbody_i = \"ground\"\nbody_j = \"b\"\npoint_i = [1, 0, 1e-9]\npoint_j = [1, 0, 0]\n",
    );
    let e = errors(&text);
    assert_eq!(e.len(), 1, "{e:?}");
    assert!(
        e[0].starts_with("t.toml: constraints are nearly dependent at the initial pose"),
        "{}",
        e[0]
    );
    assert!(e[0].ends_with("joints involved: rod"), "{}", e[0]);
}

#[test]
fn hexapod_stroke_names_the_leg() {
    let text = std::fs::read_to_string(model_spec::scenes_dir().join("rigid-base.toml"))
        .expect("shipped scene")
        .replace("stroke = [7.1, 8.6]", "stroke = [7.9, 8.6]");
    let e = errors(&text);
    assert_eq!(e.len(), 6, "{e:?}");
    assert_eq!(
        e[0],
        "t.toml: hexapod leg 1: nominal length 7.808541 m outside the stroke [7.9, 8.6]"
    );
}

#[test]
fn all_errors_at_once() {
    let text = "[[bodies]]\nname = \"a\"\nmass = 0\ninertia = [1, 1, 1]\n\n\
                [[bodies]]\nname = \"c\"\nmass = 1\ninertia = [1, 1, 5]\n\n\
                [[loads]]\nname = \"push\"\nbody = \"nobody\"\nforce = [1, 0, 0]\n";
    let e = errors(text);
    assert_eq!(e.len(), 3, "{e:?}");
    assert_eq!(e[0], "t.toml: body \"a\": mass must be > 0, got 0");
    assert!(
        e[1].starts_with("t.toml: body \"c\": principal moments"),
        "{}",
        e[1]
    );
    assert_eq!(e[2], "t.toml:13:8: load \"push\": unknown body \"nobody\"");
}

#[test]
fn joint_types_expand_to_full_rank_sets_that_hold() {
    // Each type between a tilted body and the ground: its equations hold at the initial pose, and
    // the set has full rank (validation would reject it otherwise), so dof = 6 − equations.
    let cases = [
        ("spherical", "", 3),
        ("universal", "axis_i = [1, 0, 0]\naxis_j = [0, 1, 0]\n", 4),
        ("cylindrical", "axis_i = [1, 1, 0]\n", 4),
        ("revolute", "axis_i = [0, 1, 1]\n", 5),
        ("translational", "axis_i = [0, 0, 1]\n", 5),
        ("fixed", "", 6),
        ("distance", "length = 2.0\n", 1),
    ];
    for (kind, axes, equations) in cases {
        // The distance joint starts with its points apart (at its length 2 or, without a length,
        // the initial distance); the others with coinciding points.
        let point_i = if kind == "distance" {
            "[0.3, -0.2, 2.1]"
        } else {
            "[0.3, -0.2, 0.1]"
        };
        let text = format!(
            "[[bodies]]\nname = \"b\"\nmass = 1.0\ninertia = [1, 2, 2.5]\nposition = [0.3, -0.2, 0.1]\n\
             axis_angle = {{ axis = [1, 0, 0], angle_deg = 40 }}\n\n\
             [[joints]]\nname = \"j\"\ntype = \"{kind}\"\nbody_i = \"ground\"\nbody_j = \"b\"\n\
             point_i = {point_i}\npoint_j = [0, 0, 0]\n{axes}"
        );
        let scene = ok(&text);
        assert_eq!(scene.joint_equations(), equations, "{kind}");
        assert_eq!(scene.degrees_of_freedom(), 6 - equations, "{kind}");
    }
    // Without a length the rod keeps the initial distance; a wrong length is a violated joint.
    let rod = |length: &str| {
        with_body(&format!(
            "\n[[joints]]\nname = \"rod\"\ntype = \"distance\"\nbody_i = \"ground\"\nbody_j = \"b\"\n\
             point_i = [0, 0, 3]\npoint_j = [0, 0, 0]\n{length}"
        ))
    };
    let scene = ok(&rod(""));
    assert!(
        matches!(scene.joints[0].primitives[0], model_spec::Primitive::Distance { length, .. } if length == 3.0)
    );
    let e = errors(&rod("length = 2.5\n"));
    assert!(
        e[0].starts_with("t.toml: joint \"rod\": violated at the initial pose, residual 2.750e0"),
        "{}",
        e[0]
    );
}

#[test]
fn load_reports_io_errors_with_the_file() {
    let e = Scene::load(Path::new("/nonexistent/x.toml")).expect_err("missing file");
    assert_eq!(e.errors.len(), 1);
    assert!(
        e.to_string()
            .starts_with("/nonexistent/x.toml: cannot read: "),
        "{e}"
    );
}

#[test]
fn runs_wind_and_controller_are_typed() {
    let text = with_body(
        "\n[[runs]]\nname = \"go\"\nt_end = 2.0\nactuators = \"held\"\n\
         initial_velocity = [{ body = \"b\", linear = [1, 0, 0] }]\n\
         loads = [{ name = \"kick\", body = \"b\", torque = [0, 0, 1] }]\n\n\
         [controller]\nperiod = 0.1\nlag = 0.02\nkp = 2e5\nkv = 24500\nservo = \"sampled\"\n",
    );
    let scene = ok(&text);
    let run = &scene.settings.runs[0];
    assert_eq!(run.actuators, model_spec::settings::ActuatorMode::Held);
    assert_eq!(run.initial_velocity[0].body, 0);
    assert_eq!(run.loads.len(), 1);
    let ctl = scene.settings.controller.as_ref().expect("controller");
    assert_eq!(ctl.servo, model_spec::settings::Servo::Sampled);
    assert_eq!(ctl.ideal, model_spec::settings::IdealMode::Extrapolate);
    let e = errors(&text.replace("servo = \"sampled\"", "servo = \"fast\""));
    assert!(
        e[0].starts_with("t.toml:18:9: unknown variant `fast`"),
        "{}",
        e[0]
    );
    let e = errors(&text.replace("t_end = 2.0", "t_end = -1.0"));
    assert_eq!(e, ["t.toml: run \"go\": t_end must be > 0, got -1"]);
}

#[test]
fn controller_overrides_of_a_run_need_the_controller_and_stay_in_range() {
    let text = with_body(
        "\n[[runs]]\nname = \"go\"\nt_end = 2.0\ncontroller = true\nkp = 4e5\nkv = 1e3\nlag = 0.05\n\n\
         [controller]\nperiod = 0.1\nlag = 0.02\nkp = 2e5\nkv = 24500\n",
    );
    let scene = ok(&text);
    let ctl = scene.settings.runs[0]
        .controller
        .as_ref()
        .expect("controlled");
    assert_eq!((ctl.kp, ctl.kv, ctl.lag, ctl.period), (4e5, 1e3, 0.05, 0.1));
    let e = errors(&text.replace("kp = 4e5", "kp = -4e5"));
    assert_eq!(e, ["t.toml:10:6: run \"go\": kp must be > 0, got -400000"]);
    let e = errors(&text.replace("lag = 0.05", "lag = 0.5"));
    assert_eq!(
        e,
        ["t.toml: run \"go\": lag 0.5 s must not exceed the period 0.1 s"]
    );
    let e = errors(&text.replace("controller = true\n", ""));
    assert_eq!(e.len(), 3, "{e:?}");
    assert!(
        e[0].starts_with("t.toml:") && e[0].contains("run \"go\": lag needs controller = true"),
        "{e:?}"
    );
}

#[test]
fn wind_fluctuation_false_keeps_the_mean_only_and_needs_the_wind() {
    let text = with_body(
        "\n[[runs]]\nname = \"go\"\nt_end = 2.0\nwind = true\nwind_fluctuation = false\n\n\
         [wind]\nbody = \"b\"\nseed = 1\nmean = [1, 0, 0]\nstd = [0.1, 0, 0]\nu10 = 8.0\n\
         frequencies = 8\nfrequency_range = [0.01, 1.0]\n",
    );
    let scene = ok(&text);
    let wind = scene.settings.runs[0].wind.as_ref().expect("a wind");
    assert_eq!((wind.mean.x, wind.std.x), (1.0, 0.0));
    assert_eq!(scene.settings.wind.as_ref().map(|w| w.std.x), Some(0.1));
    let e = errors(&text.replace("wind = true\n", ""));
    assert_eq!(e.len(), 1, "{e:?}");
    assert!(
        e[0].starts_with("t.toml:")
            && e[0].ends_with("run \"go\": wind_fluctuation needs wind = true"),
        "{e:?}"
    );
}

#[test]
fn wind_overrides_of_a_run_need_the_wind_and_stay_in_range() {
    let text = with_body(
        "\n[[runs]]\nname = \"go\"\nt_end = 2.0\nwind = true\nseed = 7\nwind_scale = 2.0\n\n\
         [wind]\nbody = \"b\"\nseed = 1\nmean = [1, 0, 0]\nstd = [0.1, 0, 0]\nu10 = 8.0\n\
         frequencies = 8\nfrequency_range = [0.01, 1.0]\n",
    );
    let scene = ok(&text);
    let run = &scene.settings.runs[0];
    assert_eq!(run.wind.as_ref().map(|w| w.seed), Some(7));
    assert_eq!(run.wind_scale, 2.0);
    assert_eq!(scene.settings.wind.as_ref().map(|w| w.seed), Some(1));
    let e = errors(&text.replace("wind_scale = 2.0", "wind_scale = -2.0"));
    assert_eq!(
        e,
        ["t.toml:11:14: run \"go\": wind_scale must be ≥ 0, got -2"]
    );
    let e = errors(&text.replace("wind = true\n", ""));
    assert_eq!(
        e,
        [
            "t.toml:10:14: run \"go\": wind_scale needs wind = true",
            "t.toml:9:8: run \"go\": seed needs wind = true",
        ]
    );
    // a run that switches on a section the scene lacks: one error, not one per override
    let without_section = &text[..text.find("[wind]").expect("wind section")];
    assert_eq!(
        errors(without_section),
        ["t.toml: run \"go\": wind = true, but the scene has no [wind] section"]
    );
}

#[test]
fn a_spring_or_actuator_of_zero_length_is_an_error() {
    // both points at the body's centre of mass, at the origin
    let line = |kind: &str| {
        format!(
            "\n[[{kind}]]\nname = \"short\"\nbody_i = \"ground\"\npoint_i = [0, 0, 0]\n\
             body_j = \"b\"\npoint_j = [0, 0, 0]\n{}",
            if kind == "springs" {
                "stiffness = 1.0\ndamping = 0.0\nrest_length = 1.0\n"
            } else {
                ""
            }
        )
    };
    for (kind, name) in [("springs", "spring"), ("actuators", "actuator")] {
        let e = errors(&with_body(&line(kind)));
        assert_eq!(e.len(), 1, "{e:?}");
        assert!(
            e[0].starts_with(&format!(
                "t.toml: {name} \"short\": its two points coincide"
            )),
            "{}",
            e[0]
        );
    }
    // a millimetre is a length
    ok(&with_body(
        &line("springs").replace("point_i = [0, 0, 0]", "point_i = [0, 0, 1e-3]"),
    ));
}
