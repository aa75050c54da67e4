//! `stewart trim`: the scenes it writes read back as the same numbers and start at rest.

use model_spec::Scene;
use runtime::linear::trim::{rest_residual, steady_loads};
use runtime::reference::ReferenceModel;
use runtime::sim::prepare_run;
use runtime::state::{body_parameters, body_position};
use serde_json::Value;

mod common;
use common::{json_of, out_dir, stewart};

/// The number `value` holds (fails the test otherwise).
fn number(value: &Value) -> f64 {
    value
        .as_f64()
        .unwrap_or_else(|| panic!("not a number: {value}"))
}

/// The numbers of a JSON array.
fn numbers(value: &Value) -> Vec<f64> {
    value
        .as_array()
        .unwrap_or_else(|| panic!("not an array: {value}"))
        .iter()
        .map(number)
        .collect()
}

/// The numbers of key `key` of the `[[section]]` entry named `name` in the TOML text `text`, as
/// written (Rust's exact parse of the file's digits).
fn written(text: &str, section: &str, name: &str, key: &str) -> Vec<f64> {
    let doc: toml_edit::DocumentMut = text.parse().expect("TOML");
    let entry = doc[section]
        .as_array_of_tables()
        .expect("an array of tables")
        .iter()
        .find(|t| t.get("name").and_then(|n| n.as_str()) == Some(name))
        .unwrap_or_else(|| panic!("no [[{section}]] {name}"));
    match entry[key].as_value().expect("a value") {
        toml_edit::Value::Array(a) => a.iter().map(|v| v.as_float().expect("a float")).collect(),
        v => vec![v.as_float().expect("a float")],
    }
}

/// `a` and `b` agree to the last bits that JSON's default float parsing may lose.
fn close(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .all(|(x, y)| (x - y).abs() <= 4.0 * f64::EPSILON * x.abs().max(y.abs()))
}

#[test]
fn a_pretension_trimmed_wide_cabin_rereads_exactly_and_starts_at_rest() {
    let dir = out_dir("trim-pretension");
    std::fs::create_dir_all(&dir).expect("output folder");
    let path = dir.join("wide-trimmed.toml");
    let out = path.to_str().expect("utf-8 path");
    let report = json_of(&stewart(&[
        "trim",
        "fast-cabin-wide",
        "--pretension",
        "--out",
        out,
        "--json",
    ]));
    assert_eq!(report["trim"], "pretension");
    assert_eq!(report["run"], "held");
    let before = number(&report["residual_before"]);
    assert!(
        before > 1e-8,
        "the untrimmed scene is at rest already: {before:e}"
    );
    assert!(number(&report["residual"]) < 1e-11, "{report}");

    // the file re-reads: every rest length is the trim's, to the bit, and the comments stay
    let text = std::fs::read_to_string(&path).expect("the trimmed scene");
    assert!(text.contains("# docs/plant.md, Cables:"), "{text}");
    let trimmed = Scene::load(&path).expect("the trimmed scene loads");
    let springs = report["springs"].as_array().expect("springs");
    assert_eq!(springs.len(), trimmed.springs.len());
    for (spring, reported) in trimmed.springs.iter().zip(springs) {
        assert_eq!(spring.name, reported["name"].as_str().expect("a name"));
        let in_file = written(&text, "springs", &spring.name, "rest_length");
        assert_eq!(
            spring.rest_length.to_bits(),
            in_file[0].to_bits(),
            "{}",
            spring.name
        );
        assert!(
            close(&in_file, &[number(&reported["rest_length"])]),
            "{}",
            spring.name
        );
        assert_ne!(spring.rest_length, number(&reported["rest_length_before"]));
    }

    // its held run starts at rest to round-off, with its own static forces
    let model = ReferenceModel::new(&trimmed);
    let run = trimmed.run("held").expect("the held run");
    let start = prepare_run(&model, &trimmed, run).expect("the run sets up");
    let initial = rest_residual(&model, &start.start.q, &start.inputs.u, &[]).expect("evaluates");
    assert!(
        initial < 1e-11,
        "initial acceleration {initial:e} (untrimmed {before:e})"
    );
    let check = json_of(&stewart(&["check", out, "--json"]));
    assert!(number(&check["static_residual"]) < 1e-11, "{check}");
}

#[test]
fn a_pose_trimmed_cabin_under_the_mean_wind_rereads_exactly_and_is_an_equilibrium() {
    let dir = out_dir("trim-pose");
    std::fs::create_dir_all(&dir).expect("output folder");
    let path = dir.join("cabin-trimmed.toml");
    let out = path.to_str().expect("utf-8 path");
    let report = json_of(&stewart(&[
        "trim",
        "fast-cabin",
        "--run",
        "held-wind",
        "--out",
        out,
        "--json",
    ]));
    assert_eq!(report["trim"], "pose");
    let before = number(&report["residual_before"]);
    assert!(
        before > 1e-3,
        "the mean wind does not push the cabin: {before:e}"
    );
    assert!(number(&report["residual"]) < 1e-9, "{report}");

    let text = std::fs::read_to_string(&path).expect("the trimmed scene");
    let trimmed = Scene::load(&path).expect("the trimmed scene loads");
    let q = trimmed.initial_coordinates();
    let bodies = report["bodies"].as_array().expect("bodies");
    assert_eq!(bodies.len(), 2, "base and platform: {report}");
    for reported in bodies {
        let name = reported["name"].as_str().expect("a name");
        let k = trimmed
            .bodies
            .iter()
            .position(|b| b.name == name)
            .expect("the body");
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        // the scene reads back exactly what the file says (its normalization changes nothing)
        for (key, value) in [
            ("position", body_position(&q, k).as_slice().to_vec()),
            ("euler", body_parameters(&q, k).as_slice().to_vec()),
        ] {
            let in_file = written(&text, "bodies", name, key);
            assert_eq!(bits(&value), bits(&in_file), "{name}.{key}");
            assert!(close(&in_file, &numbers(&reported[key])), "{name}.{key}");
        }
    }
    // the base moved under the mean wind; at the re-read pose, with the trim's forces and the
    // run's mean wind, nothing accelerates
    let base = numbers(&bodies[0]["position"]);
    assert!(base[0] > 1e-3, "base at {base:?}");
    let model = ReferenceModel::new(&trimmed);
    let run = trimmed.run("held-wind").expect("the run");
    let u = numbers(&report["actuator_forces"]);
    let left = rest_residual(&model, &q, &u, &steady_loads(run)).expect("evaluates");
    assert!(
        left < 1e-9,
        "acceleration at the re-read pose {left:e} (before {before:e})"
    );
}

#[test]
fn a_pose_trim_of_a_step_run_is_refused() {
    let output = stewart(&["trim", "fast-cabin", "--run", "step-x"]);
    assert_eq!(output.status.code(), Some(1));
    let err = String::from_utf8_lossy(&output.stderr);
    assert!(err.contains("step-x") && err.contains("step"), "{err}");
}
