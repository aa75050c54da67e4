//! The README quotes measurements only from the files the commands write (the convention of
//! `stewart_tests::readme`, documented in ARCHITECTURE.md): every fragment equals its file under
//! `docs/evidence/`, a command writing into `docs/evidence` is named before each, and no measured
//! number stands in the prose outside them, nor in any `--help` text.
//!
//! After a command rewrote its files, bring the README's fragments up to date with
//! `STEWART_OVERWRITE_README=1 cargo test -p stewart-tests --test readme`.

use std::path::{Path, PathBuf};

use stewart_tests::readme::{fragments, stray_numbers, with_fragments_from};

/// Inputs the README's prose may quote: settings of the shipped scenes and of the commands, and
/// the paper's statements — numbers nobody measured here.
const ALLOWED: &[&str] = &[
    // the radio telescope's aperture, from the paper
    "500 m",
];

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ sits in the workspace")
        .to_path_buf()
}

fn readme() -> String {
    std::fs::read_to_string(root().join("README.md")).expect("README.md")
}

fn evidence(file: &str) -> Result<String, String> {
    std::fs::read_to_string(root().join(file)).map_err(|e| format!("{file}: {e}"))
}

#[test]
fn every_fragment_of_the_readme_is_its_file() {
    let text = readme();
    let updated = with_fragments_from(&text, evidence).unwrap_or_else(|e| panic!("README.md: {e}"));
    if std::env::var_os("STEWART_OVERWRITE_README").is_some() {
        std::fs::write(root().join("README.md"), updated).expect("write README.md");
        return;
    }
    let found = fragments(&text).expect("well formed");
    assert!(found.len() >= 5, "{} fragments", found.len());
    for fragment in &found {
        let file = evidence(&fragment.file).expect("the fragment's file");
        assert!(
            text[fragment.text.clone()] == file,
            "README.md line {}: the fragment differs from {}; bring it up to date with \
             STEWART_OVERWRITE_README=1 cargo test -p stewart-tests --test readme",
            fragment.line,
            fragment.file
        );
    }
    assert_eq!(updated, text);
}

/// Between one fragment and the next, the README shows the command that writes it: a code span
/// naming `docs/evidence`.
#[test]
fn every_fragment_names_the_command_that_writes_it() {
    let text = readme();
    let mut from = 0;
    for fragment in fragments(&text).expect("well formed") {
        let before = &text[from..fragment.text.start];
        let named = before
            .split('`')
            .skip(1)
            .step_by(2)
            .any(|code| code.contains("docs/evidence"));
        assert!(
            named,
            "README.md line {}: no command writing into docs/evidence before the fragment {}",
            fragment.line, fragment.file
        );
        from = fragment.text.end;
    }
}

#[test]
fn no_measured_number_stands_in_the_readme_prose() {
    let found = stray_numbers(&readme(), ALLOWED).expect("well formed");
    let lines: Vec<String> = found
        .iter()
        .map(|(line, token)| format!("README.md:{line}: {token}"))
        .collect();
    assert!(
        lines.is_empty(),
        "measured-looking numbers outside the fragments (move them into the file a command \
         writes, or, for an input, into ALLOWED):\n{}",
        lines.join("\n")
    );
}

#[test]
fn no_help_text_quotes_a_measured_number() {
    let mut found = Vec::new();
    for (command, help) in stewart::cli::help_texts() {
        // clap's own `[default: …]` shows a setting, not a measurement
        let text: String = help
            .lines()
            .map(|l| l.split("[default:").next().unwrap_or(l))
            .collect::<Vec<_>>()
            .join("\n");
        for (line, token) in stray_numbers(&text, &[]).expect("no markers") {
            found.push(format!("stewart {command} --help, line {line}: {token}"));
        }
    }
    assert!(found.is_empty(), "{}", found.join("\n"));
}
