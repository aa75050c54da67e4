//! Every error about a value names `file:line:column` of that value: one case per kind of check,
//! each a valid scene with one value changed and the place the error must point at. A check that
//! is about an element as a whole (a violated joint, a spring of zero length, nearly dependent
//! constraints) points at the element's entry.

use std::path::Path;

use model_spec::{Location, Scene};

/// A scene with one of everything that has numbers: two bodies (principal moments and a full
/// tensor, an axis-angle orientation), a hinge, a spring, an actuator, a load, a run with the
/// wind and the controller, and both sections.
const SCENE: &str = r#"gravity = [0, 0, -9.81]

[[bodies]]
name = "b"
mass = 2.0
inertia = [0.1, 0.1, 0.02]
position = [0, 0, -1]

[[bodies]]
name = "c"
mass = 1.5
inertia_matrix = [[0.3, 0, 0], [0, 0.3, 0], [0, 0, 0.2]]
position = [2, 0, -1]
axis_angle = { axis = [0, 0, 1], angle_deg = 30 }

[[joints]]
name = "hinge"
type = "revolute"
body_i = "ground"
body_j = "b"
point_i = [0, 0, 0]
point_j = [0, 0, 1]
axis_i = [1, 0, 0]

[[springs]]
name = "cable"
body_i = "ground"
point_i = [3, 0, 0]
body_j = "c"
point_j = [0, 0, 0]
stiffness = 100.0
damping = 1.0
rest_length = 2.5

[[actuators]]
name = "push"
body_i = "b"
point_i = [0.5, 0, 0]
body_j = "c"
point_j = [-0.25, 0, 0]

[[loads]]
name = "weight2"
body = "b"
force = [0, 0, -5]
point = [0, 0, 0.125]

[[runs]]
name = "swing"
t_end = 10.0
initial_velocity = [{ body = "b", linear = [0, 1, 0], angular = [1, 0, 0] }]
wind = true
controller = true
step = [0.5, 0, 0]

[wind]
body = "c"
seed = 7
mean = [10, 0, 0]
std = [2, 0, 0]
u10 = 8.0
frequencies = 16
frequency_range = [0.01, 1.0]

[controller]
period = 0.1
lag = 0.02
kp = 2e5
kv = 24500
"#;

/// One mutation: text replacements, the text the error must point at (its first occurrence in
/// the mutated file) and a part of the message.
struct Case {
    replace: &'static [(&'static str, &'static str)],
    at: &'static str,
    says: &'static str,
}

const fn case(
    replace: &'static [(&'static str, &'static str)],
    at: &'static str,
    says: &'static str,
) -> Case {
    Case { replace, at, says }
}

/// Checks every case against `base`: errors, all at the place of `at`, one saying `says`.
fn check(base: &str, cases: &[Case]) {
    assert!(
        Scene::from_toml_str(base, Path::new("t.toml")).is_ok(),
        "the base scene loads"
    );
    for case in cases {
        let mut text = base.to_string();
        for (old, new) in case.replace {
            assert!(text.contains(old), "{old:?} is in the base scene");
            text = text.replacen(old, new, 1);
        }
        let offset = text
            .find(case.at)
            .expect("the place is in the mutated scene");
        let expected = Location::of_offset(&text, offset);
        let errors = Scene::from_toml_str(&text, Path::new("t.toml"))
            .expect_err(case.says)
            .errors;
        assert!(!errors.is_empty());
        for error in &errors {
            assert_eq!(
                error.location,
                Some(expected),
                "{:?}: {error}, expected at {}:{}",
                case.replace,
                expected.line,
                expected.column
            );
        }
        assert!(
            errors.iter().any(|e| e.message.contains(case.says)),
            "{:?}: {errors:?}",
            case.replace
        );
    }
}

#[test]
fn errors_about_values_of_a_scene_point_at_the_value() {
    check(
        SCENE,
        &[
            case(
                &[("-9.81]", "nan]")],
                "nan]",
                "gravity: numbers must be finite",
            ),
            case(&[("mass = 2.0", "mass = -2.0")], "-2.0", "mass must be > 0"),
            case(
                &[("mass = 1.5", "mass = inf")],
                "inf",
                "mass must be a finite",
            ),
            case(
                &[("[0.1, 0.1, 0.02]", "[0.1, -0.1, 0.02]")],
                "[0.1, -0.1",
                "positive definite",
            ),
            case(
                &[("[[0.3, 0, 0],", "[[0.3, 0.1, 0],")],
                "[[0.3, 0.1",
                "must be symmetric",
            ),
            case(&[("[2, 0, -1]", "[2, 0, -inf]")], "-inf", "finite"),
            case(&[("angle_deg = 30", "angle_deg = nan")], "nan", "finite"),
            case(
                &[("axis = [0, 0, 1]", "axis = [0, 0, 0.0]")],
                "[0, 0, 0.0]",
                "axis_angle.axis must be a nonzero finite vector",
            ),
            case(
                &[(
                    "axis_angle = { axis = [0, 0, 1], angle_deg = 30 }",
                    "euler = [1, 0, 0, 0.5]",
                )],
                "[1, 0, 0, 0.5]",
                "unit length",
            ),
            case(
                &[(
                    "axis_angle = { axis = [0, 0, 1], angle_deg = 30 }",
                    "z_along = [0.0, 0.0, 0.0]",
                )],
                "[0.0, 0.0, 0.0]",
                "z_along must be a nonzero finite vector",
            ),
            case(
                &[("[0, 0, 1]\naxis_i", "[0, nan, 1]\naxis_i")],
                "nan",
                "finite",
            ),
            case(
                &[("axis_i = [1, 0, 0]", "axis_i = [0.0, 0.0, 0.0]")],
                "[0.0, 0.0, 0.0]",
                "axis_i must be a nonzero",
            ),
            case(&[("[3, 0, 0]", "[3, 0, inf]")], "inf", "finite"),
            case(&[("100.0", "-100.0")], "-100.0", "stiffness must be ≥ 0"),
            case(
                &[("damping = 1.0", "damping = nan")],
                "nan",
                "damping must be ≥ 0",
            ),
            case(&[("2.5", "-2.5")], "-2.5", "rest_length must be ≥ 0"),
            case(&[("[-0.25, 0, 0]", "[-0.25, 0, nan]")], "nan", "finite"),
            case(&[("[0, 0, -5]", "[0, 0, nan]")], "nan", "finite"),
            case(&[("[0, 0, 0.125]", "[0, inf, 0.125]")], "inf", "finite"),
            case(
                &[("t_end = 10.0", "t_end = -10.0")],
                "-10.0",
                "t_end must be > 0",
            ),
            case(
                &[("linear = [0, 1, 0]", "linear = [0, nan, 0]")],
                "nan",
                "finite",
            ),
            case(
                &[("angular = [1, 0, 0]", "angular = [inf, 0, 0]")],
                "inf",
                "finite",
            ),
            case(&[("[0.5, 0, 0]", "[0.5, nan, 0]")], "nan", "finite"),
            case(&[("step", "kp = -1.0\nstep")], "-1.0", "kp must be > 0"),
            case(
                &[("step", "lag = 0.75\nstep")],
                "0.75",
                "must not exceed the period",
            ),
            case(&[("u10 = 8.0", "u10 = -8.0")], "-8.0", "u10 must be > 0"),
            case(
                &[("= 16", "= 0")],
                "0\nfrequency_range",
                "frequencies must be > 0",
            ),
            case(
                &[("[0.01, 1.0]", "[1.0, 0.01]")],
                "[1.0, 0.01]",
                "frequency_range",
            ),
            case(
                &[("[2, 0, 0]", "[-2, 0, 0]")],
                "[-2, 0, 0]",
                "std must be ≥ 0",
            ),
            case(&[("[10, 0, 0]", "[10, nan, 0]")], "nan", "finite"),
            case(
                &[("period = 0.1", "period = -0.1")],
                "-0.1",
                "period must be > 0",
            ),
            case(&[("kp = 2e5", "kp = -2e5")], "-2e5", "kp must be > 0"),
            case(&[("kv = 24500", "kv = nan")], "nan", "kv must be > 0"),
            case(
                &[("lag = 0.02", "lag = 0.5")],
                "0.5\nkp",
                "must not exceed the period",
            ),
            // about an element as a whole: at its entry
            case(
                &[("point_i = [3, 0, 0]", "point_i = [2, 0, -1]")],
                "[[springs]]",
                "its two points coincide",
            ),
            case(
                &[
                    ("point_i = [0.5, 0, 0]", "point_i = [2, 0, 0]"),
                    ("point_j = [-0.25, 0, 0]", "point_j = [0, 0, 0]"),
                ],
                "[[actuators]]",
                "its two points coincide",
            ),
            case(
                &[("[0, 0, 1]\naxis_i", "[0, 0, 1.5]\naxis_i")],
                "[[joints]]",
                "violated at the initial pose",
            ),
            case(
                &[(
                    "[[springs]]",
                    "[[joints]]\nname = \"rod\"\ntype = \"distance\"\nbody_i = \"ground\"\n\
                     body_j = \"c\"\npoint_i = [2, 0, -1.000000001]\npoint_j = [0, 0, 0]\n\n\
                     [[joints]]\nname = \"ball\"\ntype = \"spherical\"\nbody_i = \"ground\"\n\
                     body_j = \"c\"\npoint_i = [2, 0, -1]\npoint_j = [0, 0, 0]\n\n[[springs]]",
                )],
                "[[joints]]\nname = \"rod\"",
                "nearly dependent",
            ),
        ],
    );
}

#[test]
fn errors_about_values_of_a_hexapod_point_at_the_value() {
    let base = std::fs::read_to_string(model_spec::scenes_dir().join("rigid-base.toml"))
        .expect("shipped scene");
    check(
        &base,
        &[
            case(
                &[("base_radius = 4.9", "base_radius = nan")],
                "nan",
                "finite",
            ),
            case(&[("[-15, 15,", "[-15, inf,")], "inf", "finite"),
            case(
                &[("[7.1, 8.6]", "[7.9, 8.6]")],
                "[7.9, 8.6]",
                "outside the stroke",
            ),
            case(
                &[("[7.1, 8.6]", "[8.6, 7.1]")],
                "[8.6, 7.1]",
                "0 < min < max",
            ),
            case(
                &[("mass = 500.0", "mass = -500.0")],
                "-500.0",
                "hexapod.upper: mass",
            ),
            case(
                &[("[5.0, 5.0, 0.5]", "[5.0, 5.0, -0.5]")],
                "[5.0, 5.0, -0.5]",
                "hexapod.lower: inertia must be positive definite",
            ),
            case(
                &[("com_offset = 0.2", "com_offset = -0.2")],
                "-0.2",
                "com_offset",
            ),
            case(
                &[("[-45, 45, 75, 165, 195, 285]", "[-45, 45]")],
                "[-45, 45]",
                "the same number",
            ),
        ],
    );
}
