//! `stewart linearize` as a user runs it: the files it writes, their names, and the two routes to
//! A, B and E — the generated derivatives (`--model generated`) and central differences of the
//! reference model (`--model reference`) — giving the same matrices.

use serde_json::Value;

mod common;
use common::{json_of, out_dir, stewart};

/// A matrix of `linear.json` (rows of numbers).
fn matrix(json: &Value, key: &str) -> Vec<Vec<f64>> {
    json[key]
        .as_array()
        .unwrap_or_else(|| panic!("{key} is an array"))
        .iter()
        .map(|row| {
            row.as_array()
                .expect("a row is an array")
                .iter()
                .map(|v| v.as_f64().expect("a number"))
                .collect()
        })
        .collect()
}

/// `max |a − b| / max |b|` over the entries of two matrices of the same shape.
fn relative_difference(a: &[Vec<f64>], b: &[Vec<f64>]) -> f64 {
    assert_eq!(a.len(), b.len(), "rows");
    let (mut diff, mut largest) = (0.0_f64, 0.0_f64);
    for (ra, rb) in a.iter().zip(b) {
        assert_eq!(ra.len(), rb.len(), "columns");
        for (x, y) in ra.iter().zip(rb) {
            diff = diff.max((x - y).abs());
            largest = largest.max(y.abs());
        }
    }
    diff / largest.max(1e-300)
}

fn linearize(model: &str) -> Value {
    let dir = out_dir(&format!("linearize-{model}"));
    let out = dir.to_str().expect("utf-8 path");
    let json = json_of(&stewart(&[
        "linearize",
        "fast-cabin",
        "--model",
        model,
        "--out",
        out,
        "--json",
    ]));
    for name in ["A", "B", "C", "D", "E"] {
        let path = dir.join(format!("{name}.csv"));
        let text =
            std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert_eq!(
            text.lines().count(),
            matrix(&json, &name.to_lowercase()).len(),
            "{name}.csv has a line per row"
        );
    }
    assert!(dir.join("linear.json").is_file());
    json
}

#[test]
fn generated_derivatives_and_differences_give_the_same_linear_model() {
    let generated = linearize("generated");
    let reference = linearize("reference");
    assert_eq!(generated["derivation"], "generated derivatives");
    assert_eq!(reference["derivation"], "central differences");
    for key in ["states", "inputs", "disturbances", "outputs"] {
        assert_eq!(generated[key], reference[key], "{key}");
    }
    let states = generated["states"].as_array().expect("names").len();
    assert_eq!(states, 36, "fast-cabin: 18 coordinates and their rates");
    for key in ["a", "b", "e", "c"] {
        let (g, r) = (matrix(&generated, key), matrix(&reference, key));
        let difference = relative_difference(&g, &r);
        eprintln!("{key}: relative difference {difference:e}");
        assert!(
            difference <= 1e-6,
            "{key}: generated and differences differ by {difference:e} (relative)"
        );
    }
}
