//! Runs the generator on every `*.toml` of `model_spec::scenes_dir()` and of its `stress/` folder,
//! and on the files listed in `STEWART_SCENES` (separated as in `PATH`), with the sharing of repeated
//! groups `STEWART_SHARE_GROUPS` chooses (`codegen::Sharing`), writing
//! `$OUT_DIR/<scene>.rs` and `$OUT_DIR/scenes.rs` (each only if its contents changed). Relative
//! paths in `STEWART_SCENES` are taken from the workspace root. An invalid spec prints the same
//! errors `stewart check` gives and fails the build without a backtrace, writing nothing
//! (`tests/build_script.rs` runs this file as a process and checks that).

use std::path::{Path, PathBuf};

/// The `*.toml` files of `dir`, sorted (none when it cannot be read).
fn scene_files(dir: &Path) -> Vec<PathBuf> {
    println!("cargo:rerun-if-changed={}", dir.display());
    let mut specs: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|entries| {
            entries
                .flatten()
                .map(|e| e.path())
                .filter(|p| p.extension().is_some_and(|e| e == "toml"))
                .collect()
        })
        .unwrap_or_default();
    specs.sort();
    specs
}

/// `pub(crate)` so that `tests/build_script.rs`, which includes this file as a module, can run it.
pub(crate) fn main() {
    let dir = model_spec::scenes_dir();
    println!("cargo:rerun-if-env-changed=STEWART_SCENES");
    // the shipped scenes and the stress suite's (`stewart stress`); not the stacks of
    // `stewart scaling`, which compile only when listed
    let mut specs = scene_files(&dir);
    specs.extend(scene_files(&dir.join("stress")));
    if let Some(extra) = std::env::var_os("STEWART_SCENES") {
        // a build script runs in its package's folder: relative paths are taken from the workspace
        // root, where a user runs `cargo build`
        let root = PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").unwrap_or_default());
        let root = root.parent().unwrap_or(&root).to_path_buf();
        specs.extend(
            std::env::split_paths(&extra)
                .filter(|p| !p.as_os_str().is_empty())
                .map(|p| root.join(p)),
        );
    }
    let out_dir = PathBuf::from(std::env::var_os("OUT_DIR").unwrap_or_default());
    println!("cargo:rerun-if-env-changed={}", codegen::Sharing::VARIABLE);
    let sharing = codegen::Sharing::from_env().unwrap_or_else(|message| {
        eprintln!("{message}");
        std::process::exit(1);
    });

    let mut generated: Vec<codegen::Generated> = Vec::new();
    let mut failed = false;
    for spec in &specs {
        println!("cargo:rerun-if-changed={}", spec.display());
        match codegen::generate_file(spec, sharing) {
            Ok(g) => match generated.iter().find(|other| other.module == g.module) {
                Some(other) if other.source != g.source => {
                    eprintln!(
                        "{}: scene `{}` has the module name `{}` of scene `{}` compiled before",
                        spec.display(),
                        g.scene,
                        g.module,
                        other.scene
                    );
                    failed = true;
                }
                Some(_) => {} // the same scene listed twice
                None => generated.push(g),
            },
            Err(errors) => {
                eprintln!("{errors}");
                failed = true;
            }
        }
    }
    if failed {
        std::process::exit(1);
    }
    for g in &generated {
        write_if_changed(&out_dir.join(format!("{}.rs", g.module)), &g.source);
    }
    write_if_changed(&out_dir.join("scenes.rs"), &codegen::registry(&generated));
}

/// Writes `contents` to `path` unless it already holds exactly that (so that rustc's inputs keep
/// their timestamps when nothing changed).
fn write_if_changed(path: &Path, contents: &str) {
    if std::fs::read_to_string(path).is_ok_and(|old| old == contents) {
        return;
    }
    if let Err(e) = std::fs::write(path, contents) {
        eprintln!("{}: cannot write: {e}", path.display());
        std::process::exit(1);
    }
}
