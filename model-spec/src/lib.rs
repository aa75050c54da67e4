//! `model-spec` turns a declarative TOML description of a mechanism into a validated, resolved
//! [`Scene`]: bodies with their inertia and initial pose, joints expanded into Haug's four primitive
//! constraints (dot-1, dot-2, spherical, distance), force elements and the scene's run settings.
//!
//! The resolved types in [`model`] are the contract between the spec and everything that consumes it:
//! the build-time generator (`codegen`) and the run-time reference assembler (`runtime::reference`)
//! read the same [`Scene`] and must produce the same numbers. The file format is described in
//! [`raw`]; the shipped scenes are in [`scenes_dir`].
//!
//! A sweep ([`sweep`]) is many runs of one scene: a base run with some of its settings varied
//! ([`overrides`]), read from a TOML file of its own and validated like a scene. A load record
//! ([`record`]) is a force on a body as a CSV time series, e.g. a measured wind to replay.
//!
//! Conventions (Haug, Vol. 1; the seed paper's Appendix A): every body has the coordinates
//! `x y z e0 e1 e2 e3` (centre of mass in the world frame, Euler parameters), in the order the bodies
//! are listed; the fixed `ground` has none. `A = E Gᵀ` maps body-frame vectors to the world frame.

#![forbid(unsafe_code)]

pub mod error;
mod hexapod;
mod joints;
pub mod kinematics;
pub mod model;
pub mod overrides;
pub mod raw;
pub mod record;
mod residuals;
mod resolve;
pub mod settings;
pub mod sweep;
pub mod validate;

use std::path::{Path, PathBuf};

pub use error::{Location, SpecError, SpecErrors};
pub use model::*;
pub use residuals::constraint_residuals;
pub use resolve::GROUND;

impl Scene {
    /// Parses and validates a scene from `text`; `path` is used in messages and for the default
    /// name (its file stem). Every problem is reported at once (a syntax error stops there).
    pub fn from_toml_str(text: &str, path: &Path) -> Result<Scene, SpecErrors> {
        resolve::scene_from_str(text, path)
    }

    /// Reads, parses and validates the scene file at `path`.
    pub fn load(path: &Path) -> Result<Scene, SpecErrors> {
        let text = std::fs::read_to_string(path).map_err(|e| {
            SpecErrors::single(path.display().to_string(), format!("cannot read: {e}"))
        })?;
        Scene::from_toml_str(&text, path)
    }
}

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
