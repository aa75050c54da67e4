//! The workspace's shape, read from its sources (see `stewart_tests::architecture`): no import
//! cycle between the modules of any crate, and a runtime that reads in one sitting.

use std::path::{Path, PathBuf};

use stewart_tests::architecture::{
    crate_sources, cycles, function_lengths, module_graphs, non_test_lines, workspace_cycles,
};

/// Longest function allowed in `runtime/src` outside tests, lines.
const MAX_FUNCTION_LINES: usize = 120;
/// Most non-blank lines allowed in a file of `runtime/src` outside its tests.
const MAX_FILE_LINES: usize = 700;

fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ sits in the workspace")
        .to_path_buf()
}

/// The member crates of the workspace's `Cargo.toml`.
fn member_dirs() -> Vec<PathBuf> {
    let root = workspace_root();
    let manifest = std::fs::read_to_string(root.join("Cargo.toml")).expect("workspace manifest");
    let members = manifest
        .lines()
        .find_map(|l| l.trim().strip_prefix("members = "))
        .expect("a members list");
    members
        .trim_matches(['[', ']'])
        .split(',')
        .map(|m| m.trim().trim_matches('"'))
        .filter(|m| !m.is_empty())
        .map(|m| root.join(m))
        .collect()
}

#[test]
fn no_crate_has_an_import_cycle() {
    let dirs = member_dirs();
    assert!(dirs.len() >= 5, "{dirs:?}");
    let found = workspace_cycles(&dirs);
    assert!(found.is_empty(), "import cycles:\n{}", found.join("\n"));
}

/// The scanner finds a cycle where there is one: `a` uses `b` through a `use` group, `b` uses
/// `a` through `super::` from a directory module's child, and a cycle inside a directory module.
#[test]
fn the_scan_finds_a_planted_cycle_and_ignores_comments_strings_and_tests() {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("planted-cycle");
    let _ = std::fs::remove_dir_all(&dir);
    let src = dir.join("src");
    std::fs::create_dir_all(src.join("b")).expect("folders");
    let write = |path: &str, text: &str| std::fs::write(src.join(path), text).expect("write");
    write(
        "lib.rs",
        "pub mod a;\npub mod b;\npub mod c;\npub use c::Thing;\n",
    );
    write("a.rs", "use crate::{b::x::X, Thing};\n");
    write("b/mod.rs", "pub mod x;\npub mod y;\n");
    write(
        "b/x.rs",
        "pub struct X;\nfn f() { super::super::a::g(); super::y::h(); }\n",
    );
    write("b/y.rs", "use super::x::X;\n");
    write(
        "c.rs",
        "pub struct Thing;\n// crate::a::never\nconst S: &str = \"crate::a::never\";\n\
         #[cfg(test)]\nmod tests { use crate::a::f; }\n",
    );
    let sources = crate_sources(&dir);
    let graphs = module_graphs(&sources);
    let root: Vec<Vec<String>> = cycles(&graphs[&Vec::new()]);
    assert_eq!(root, vec![vec!["a".to_string(), "b".into(), "a".into()]]);
    let inner = cycles(&graphs[&vec!["b".to_string()]]);
    assert_eq!(inner, vec![vec!["x".to_string(), "y".into(), "x".into()]]);
    assert!(!graphs[&Vec::new()].iter().any(|(from, _)| from == "c"));
    let text = workspace_cycles(&[dir]);
    assert_eq!(
        text,
        [
            "planted-cycle: a → b → a",
            "planted-cycle: b::x → b::y → b::x"
        ]
    );
}

#[test]
fn runtime_functions_and_files_are_short() {
    let sources = crate_sources(&workspace_root().join("runtime"));
    let mut problems = Vec::new();
    for file in sources.files.iter().filter(|f| !f.test_only) {
        let lines = non_test_lines(file);
        if lines > MAX_FILE_LINES {
            problems.push(format!(
                "{}: {lines} lines outside tests (at most {MAX_FILE_LINES})",
                file.path.display()
            ));
        }
        for f in function_lengths(file) {
            if f.lines > MAX_FUNCTION_LINES {
                problems.push(format!(
                    "{}:{}: fn {} has {} lines (at most {MAX_FUNCTION_LINES})",
                    f.path.display(),
                    f.line,
                    f.name,
                    f.lines
                ));
            }
        }
    }
    assert!(sources.files.len() > 10, "{} files", sources.files.len());
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

/// ARCHITECTURE.md describes every crate's modules: each top-level module of each library appears,
/// as inline code, in its crate's section (`### \`runtime\``, …), so that a new module gets its
/// line there.
#[test]
fn architecture_md_names_every_module() {
    let text =
        std::fs::read_to_string(workspace_root().join("ARCHITECTURE.md")).expect("ARCHITECTURE.md");
    let mut missing = Vec::new();
    for crate_name in ["model-spec", "codegen", "runtime", "stewart"] {
        let heading = format!("### `{crate_name}`");
        let start = text
            .find(&heading)
            .unwrap_or_else(|| panic!("ARCHITECTURE.md has no section {heading}"));
        let section = &text[start + heading.len()..];
        let section = &section[..section.find("\n#").unwrap_or(section.len())];
        let sources = crate_sources(&workspace_root().join(crate_name));
        for file in sources
            .files
            .iter()
            .filter(|f| f.module.len() == 1 && !f.test_only)
        {
            let name = &file.module[0];
            if !section.contains(&format!("`{name}`")) {
                missing.push(format!("{crate_name}::{name}"));
            }
        }
    }
    assert!(
        missing.is_empty(),
        "modules ARCHITECTURE.md does not describe: {}",
        missing.join(", ")
    );
}
