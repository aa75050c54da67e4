//! The state file of `stewart eval --state` and `stewart run --initial-state` (either also reads
//! a run's `summary.json`, taking its `final_state`), the format of `stewart eval --print-state`
//! and of `summary.json`'s `final_state`:
//! `{"t": .., "q": [..], "qd": [..], "u": [..]}`, per body `x y z e0 e1 e2 e3` in spec order (m,
//! unit Euler parameters), velocities likewise (m/s, 1/s), actuator forces in N; every key
//! optional.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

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
    #[error("{path}: `{key}` has {found} entries, the scene needs {needed}")]
    Length {
        /// The file.
        path: PathBuf,
        /// `q`, `qd` or `u`.
        key: &'static str,
        /// Its length.
        found: usize,
        /// The scene's.
        needed: usize,
    },
    /// A value is NaN or infinite.
    #[error("{path}: `{key}` is not finite")]
    NotFinite {
        /// The file.
        path: PathBuf,
        /// The key, with the index for a vector entry (`q[3]`).
        key: String,
    },
}

impl StateFile {
    /// Reads the state file at `path`: a state, or a run's `summary.json` (its `final_state`).
    pub fn read(path: &Path) -> Result<Self, StateFileError> {
        let text = std::fs::read_to_string(path).map_err(|source| StateFileError::Io {
            path: path.to_owned(),
            source,
        })?;
        /// A run's `summary.json`, of which only the final state counts.
        #[derive(Deserialize)]
        struct Summary {
            final_state: StateFile,
        }
        serde_json::from_str(&text).or_else(|as_state| {
            match serde_json::from_str::<Summary>(&text) {
                Ok(summary) => Ok(summary.final_state),
                // the error of reading it as a state, unless it is a summary with a bad state
                Err(_) if !text.contains("\"final_state\"") => Err(StateFileError::Json {
                    path: path.to_owned(),
                    source: as_state,
                }),
                Err(source) => Err(StateFileError::Json {
                    path: path.to_owned(),
                    source,
                }),
            }
        })
    }

    /// Checks the state (read from `path`) against a scene of `coordinates` coordinates and
    /// `actuators` actuators: every vector given has its length, every value is finite.
    pub fn check(
        &self,
        path: &Path,
        coordinates: usize,
        actuators: usize,
    ) -> Result<(), StateFileError> {
        if !self.t.is_finite() {
            return Err(StateFileError::NotFinite {
                path: path.to_owned(),
                key: "t".to_string(),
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
                return Err(StateFileError::Length {
                    path: path.to_owned(),
                    key,
                    found: values.len(),
                    needed,
                });
            }
            if let Some(i) = values.iter().position(|v| !v.is_finite()) {
                return Err(StateFileError::NotFinite {
                    path: path.to_owned(),
                    key: format!("{key}[{i}]"),
                });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_state_of_the_wrong_size_or_not_finite_is_named() {
        let path = Path::new("s.json");
        let state = StateFile {
            q: Some(vec![0.0; 7]),
            qd: Some(vec![0.0; 6]),
            ..StateFile::default()
        };
        let e = state.check(path, 7, 0).expect_err("short qd").to_string();
        assert_eq!(e, "s.json: `qd` has 6 entries, the scene needs 7");
        let state = StateFile {
            u: Some(vec![1.0, f64::NAN]),
            ..StateFile::default()
        };
        let e = state.check(path, 7, 2).expect_err("NaN").to_string();
        assert_eq!(e, "s.json: `u[1]` is not finite");
        assert!(StateFile::default().check(path, 7, 2).is_ok());
    }

    #[test]
    fn unknown_keys_and_bad_json_carry_the_place() {
        let e: serde_json::Error =
            serde_json::from_str::<StateFile>("{\"t\": 0,\n \"w\": 1}").expect_err("unknown key");
        assert!(e.to_string().contains("line 2"), "{e}");
    }
}
