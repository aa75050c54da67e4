//! The scenes shipped with the crate: their folder, their names, and finding a scene file by name
//! or path. Uses only [`crate::error`].

use std::path::{Path, PathBuf};

use crate::error::SpecErrors;

/// The folder of the shipped scenes (`model-spec/scenes`).
pub fn scenes_dir() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes"))
}

/// Names of the shipped scenes (file stems in [`scenes_dir`]), sorted.
pub fn scene_names() -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(scenes_dir())
        .into_iter()
        .flatten()
        .flatten()
        .map(|entry| entry.path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .filter_map(|p| p.file_stem().map(|s| s.to_string_lossy().into_owned()))
        .collect();
    names.sort();
    names
}

/// The scene file for `name_or_path`: an existing path as is, else `scenes_dir()/<name>.toml`,
/// else the stress suite's `scenes_dir()/stress/<name>.toml` (compiled like the shipped scenes).
pub fn find_scene(name_or_path: &str) -> Result<PathBuf, SpecErrors> {
    let path = Path::new(name_or_path);
    if path.is_file() {
        return Ok(path.to_path_buf());
    }
    let file = format!("{name_or_path}.toml");
    for shipped in [
        scenes_dir().join(&file),
        scenes_dir().join("stress").join(&file),
    ] {
        if shipped.is_file() {
            return Ok(shipped);
        }
    }
    Err(SpecErrors::single(
        name_or_path,
        format!(
            "no such scene file or shipped scene; available: {}",
            scene_names().join(", ")
        ),
    ))
}
