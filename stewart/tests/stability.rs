//! `stewart stability` as a user runs it, beside `stewart study`: on a few cells of the study the
//! spectral radius of the loop's period map and the study's verdict (bounds and measured growth)
//! agree.

use std::path::Path;

mod common;
use common::{json_of, out_dir, stewart};

#[test]
fn the_study_and_the_analysis_agree_on_a_few_cells_of_the_study() {
    let dir = out_dir("stability-vs-study");
    let sweep = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/sweeps/study-cells.toml");
    let dir_arg = dir.to_str().unwrap();
    let study = stewart(&["study", sweep.to_str().unwrap(), "--out", dir_arg, "--json"]);
    json_of(&study);
    let report = json_of(&stewart(&[
        "stability",
        "fast-cabin",
        "--study",
        dir_arg,
        "--out",
        dir_arg,
        "--steps",
        "8",
        "--json",
    ]));
    let cells = report["study_cases"].as_array().expect("study_cases");
    assert_eq!(cells.len(), 3);
    for cell in cells {
        eprintln!("{cell}");
        assert!(cell["agree"].as_bool().unwrap(), "{cell}");
    }
    // the slowly growing cell is unstable to both
    let growing = &cells[1];
    assert_eq!(growing["period"].as_f64(), Some(0.08));
    assert!(growing["spectral_radius"].as_f64().unwrap() > 1.0);
    assert_eq!(growing["study"].as_str(), Some("growing"));
    let table = std::fs::read_to_string(dir.join("stability-vs-study.md")).unwrap();
    assert!(table.contains("agree on 3 of 3 cases"), "{table}");
}
