//! The state file of `stewart eval --state` and `stewart run --initial-state` (either also reads
//! a run's `summary.json`, taking its `final_state`), the format of `stewart eval --print-state`
//! and of `summary.json`'s `final_state`:
//! `{"t": .., "q": [..], "qd": [..], "u": [..]}`, per body `x y z e0 e1 e2 e3` in spec order (m,
//! unit Euler parameters), velocities likewise (m/s, 1/s), actuator forces in N; every key
//! optional. The final state of a run with a controller also holds `controller`
//! ([`SavedController`]): the controller's whole state and what it belongs to, so that
//! `stewart run --initial-state` goes on as the run would have (the wind is a function of time
//! alone and needs nothing).

use std::path::{Path, PathBuf};

use model_spec::Location;
use runtime::control::controller::ControllerState;
use serde::{Deserialize, Serialize};
use serde_json::value::RawValue;

/// A state as the file holds it (see the module documentation).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StateFile {
    /// Time, s (default 0).
    #[serde(default)]
    pub t: f64,
    /// Coordinates, 7 per body.
    pub q: Option<Vec<f64>>,
    /// Velocities, 7 per body.
    pub qd: Option<Vec<f64>>,
    /// Actuator forces, N, one per actuator.
    pub u: Option<Vec<f64>>,
    /// The controller of the run the state was taken from, if it had one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub controller: Option<SavedController>,
}

/// A controller's state in a state file, with what it belongs to: a run continues from it only
/// on the same scene, with the same controller settings and step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SavedController {
    /// The fingerprint of the scene simulated on (as `summary.json`'s `setup` has it).
    pub scene_fingerprint: String,
    /// The controller's settings, as `setup.controller` records them.
    pub settings: serde_json::Value,
    /// The step of the platform's ideal position, m.
    pub step: [f64; 3],
    /// The controller's state at the file's `t`.
    pub state: ControllerState,
}

/// Why a state file cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum StateFileError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        source: std::io::Error,
    },
    /// The file is not a state (with line and column from the JSON parser).
    #[error("{path}: {source}")]
    Json {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        source: serde_json::Error,
    },
    /// A vector does not have the scene's length.
    #[error("{path}{}: `{key}` has {found} entries, the scene needs {needed}", Suffix(.location))]
    Length {
        /// The file.
        path: PathBuf,
        /// Where the vector starts in the file.
        location: Option<Location>,
        /// `q`, `qd` or `u`.
        key: &'static str,
        /// Its length.
        found: usize,
        /// The scene's.
        needed: usize,
    },
    /// A value is NaN or infinite.
    #[error("{path}{}: `{key}` is not finite", Suffix(.location))]
    NotFinite {
        /// The file.
        path: PathBuf,
        /// Where the value is in the file.
        location: Option<Location>,
        /// The key, with the index for a vector entry (`q[3]`).
        key: String,
    },
}

/// Renders `:line:column` or nothing.
struct Suffix<'a>(&'a Option<Location>);

impl std::fmt::Display for Suffix<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.0 {
            Some(l) => write!(f, ":{}:{}", l.line, l.column),
            None => Ok(()),
        }
    }
}

/// A value of the state that does not fit the scene: its key, the entry of a vector, and what
/// is wrong with it.
#[derive(Debug, PartialEq)]
struct Misfit {
    key: &'static str,
    index: Option<usize>,
    kind: MisfitKind,
}

#[derive(Debug, PartialEq)]
enum MisfitKind {
    Length { found: usize, needed: usize },
    NotFinite,
}

impl StateFile {
    /// Reads the state file at `path` (a state, or a run's `summary.json`: its `final_state`) and
    /// checks it against a scene of `coordinates` coordinates and `actuators` actuators: every
    /// vector given has its length, every value is finite. Errors name the file and, for a value,
    /// its line and column.
    pub fn load(path: &Path, coordinates: usize, actuators: usize) -> Result<Self, StateFileError> {
        let text = std::fs::read_to_string(path).map_err(|source| StateFileError::Io {
            path: path.to_owned(),
            source,
        })?;
        StateFile::from_json_str(&text, path, coordinates, actuators)
    }

    /// [`StateFile::load`] of the text of the file `path`.
    pub fn from_json_str(
        text: &str,
        path: &Path,
        coordinates: usize,
        actuators: usize,
    ) -> Result<Self, StateFileError> {
        /// A run's `summary.json`, of which only the final state counts.
        #[derive(Deserialize)]
        struct Summary {
            final_state: StateFile,
        }
        let json_error = |source| StateFileError::Json {
            path: path.to_owned(),
            source,
        };
        let (state, within) = match serde_json::from_str::<StateFile>(text) {
            Ok(state) => (state, None),
            Err(as_state) => match serde_json::from_str::<Summary>(text) {
                Ok(summary) => (summary.final_state, Some("final_state")),
                // the error of reading it as a state, unless it is a summary with a bad state
                Err(_) if !text.contains("\"final_state\"") => return Err(json_error(as_state)),
                Err(source) => return Err(json_error(source)),
            },
        };
        let Err(misfit) = state.check(coordinates, actuators) else {
            return Ok(state);
        };
        let location = value_offset(text, within, misfit.key, misfit.index)
            .map(|offset| Location::of_offset(text, offset));
        let path = path.to_owned();
        Err(match misfit.kind {
            MisfitKind::Length { found, needed } => StateFileError::Length {
                path,
                location,
                key: misfit.key,
                found,
                needed,
            },
            MisfitKind::NotFinite => StateFileError::NotFinite {
                path,
                location,
                key: match misfit.index {
                    Some(i) => format!("{}[{i}]", misfit.key),
                    None => misfit.key.to_string(),
                },
            },
        })
    }

    /// The first value that does not fit a scene of `coordinates` coordinates and `actuators`
    /// actuators.
    fn check(&self, coordinates: usize, actuators: usize) -> Result<(), Misfit> {
        if !self.t.is_finite() {
            return Err(Misfit {
                key: "t",
                index: None,
                kind: MisfitKind::NotFinite,
            });
        }
        let vectors = [
            ("q", &self.q, coordinates),
            ("qd", &self.qd, coordinates),
            ("u", &self.u, actuators),
        ];
        for (key, values, needed) in vectors {
            let Some(values) = values else { continue };
            if values.len() != needed {
                return Err(Misfit {
                    key,
                    index: None,
                    kind: MisfitKind::Length {
                        found: values.len(),
                        needed,
                    },
                });
            }
            if let Some(i) = values.iter().position(|v| !v.is_finite()) {
                return Err(Misfit {
                    key,
                    index: Some(i),
                    kind: MisfitKind::NotFinite,
                });
            }
        }
        Ok(())
    }
}

/// The byte offset in `text` of the value at `key` (of the object at `within`, if given), or of
/// its entry `index`: the JSON parser hands out the values as slices of `text`.
fn value_offset(
    text: &str,
    within: Option<&str>,
    key: &str,
    index: Option<usize>,
) -> Option<usize> {
    type Object<'a> = std::collections::HashMap<String, &'a RawValue>;
    let mut object: Object = serde_json::from_str(text).ok()?;
    if let Some(within) = within {
        object = serde_json::from_str(object.get(within)?.get()).ok()?;
    }
    let mut value: &RawValue = object.get(key)?;
    if let Some(i) = index {
        value = serde_json::from_str::<Vec<&RawValue>>(value.get())
            .ok()?
            .get(i)?;
    }
    (value.get().as_ptr() as usize).checked_sub(text.as_ptr() as usize)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_state_of_the_wrong_size_or_not_finite_is_named_at_its_place() {
        let path = Path::new("s.json");
        let read = |text: &str| StateFile::from_json_str(text, path, 7, 2);
        let e = read("{\"q\": [0, 0, 0, 0, 0, 0, 0],\n \"qd\": [0, 0, 0, 0, 0, 0]}")
            .expect_err("short qd")
            .to_string();
        assert_eq!(e, "s.json:2:8: `qd` has 6 entries, the scene needs 7");
        // in a summary, at the place of its final state's value
        let e = read("{\"outcome\": {},\n\"final_state\": {\"t\": 1,\n  \"u\": [1]}}")
            .expect_err("short u")
            .to_string();
        assert_eq!(e, "s.json:3:8: `u` has 1 entries, the scene needs 2");
        let state = StateFile {
            u: Some(vec![1.0, f64::NAN]),
            ..StateFile::default()
        };
        let misfit = state.check(7, 2).expect_err("NaN");
        assert_eq!((misfit.key, misfit.index), ("u", Some(1)));
        assert!(read("{}").is_ok());
    }

    #[test]
    fn unknown_keys_and_bad_json_carry_the_place() {
        let e: serde_json::Error =
            serde_json::from_str::<StateFile>("{\"t\": 0,\n \"w\": 1}").expect_err("unknown key");
        assert!(e.to_string().contains("line 2"), "{e}");
    }
}
