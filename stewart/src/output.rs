//! What a run writes: `trajectory.csv` (one row per output sample, flushed as it goes) and
//! `summary.json` (settings, setup, diagnostics, outcome, final state and crate version), in one
//! output directory.
//! The outcome is typed ([`Outcome`]): `{"status": "running"}` while the run goes,
//! `{"status": "completed"}`, `{"status": "interrupted", "t": …}` (Ctrl-C), or
//! `{"status": "failed", "t": …, "failure": {"kind": …}, "message": …}`.
//!
//! CSV columns: `t` (s); per body `NAME.x NAME.y NAME.z` (centre of mass, m) and
//! `NAME.rx NAME.ry NAME.rz` (rotation vector of `A(t)`, rad, from the Euler parameters, unwrapped:
//! of the vectors `n (θ + 2πk)` that give `A(t)`, the one nearest the previous sample's, so that a
//! body turning several times has continuous columns whose length grows past π, as long as it
//! turns less than π between samples); with velocities ([`TrajectoryCsv::with_options`],
//! `--output-velocities`) then per body `NAME.vx NAME.vy NAME.vz` (velocity of the centre of mass,
//! world, m/s) and `NAME.wx NAME.wy NAME.wz` (angular velocity `ω = 2 E ṗ`, world, rad/s); for a scene
//! with a hexapod per leg `legI.length` (m), `legI.rate` (m/s), `legI.force` (N, positive lengthens);
//! for a run with wind `wind.x wind.y wind.z` (N, world); per spring or cable `NAME.tension` (N,
//! positive pulls its points together, 0 for a slack cable); per actuator that is not a hexapod leg
//! `NAME.force` (N, positive pushes its points apart); then `phi_max` (max-norm of Φ) and `energy`
//! (J). Readers take columns by name: more may come.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use model_spec::kinematics::e_matrix;
use model_spec::{Hexapod, Scene, Spring};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::run_setup::RunSetup;
use crate::state_file::StateFile;
use runtime::control::wind::RunWind;
use runtime::forces::spring_tension;
use runtime::sim::{
    Diagnostics, FailureKind, Observer, Sample, SimulationFailure, SimulationSettings,
};
use runtime::state::{
    body_parameters, body_position, leg_length_and_rate, line_length_and_rate, rotation_vector,
};

/// Writes the trajectory CSV (an [`Observer`]).
pub struct TrajectoryCsv<W: Write> {
    out: W,
    bodies: usize,
    /// Each body's rotation vector at the previous sample (the unwrapping's reference).
    rotations: Vec<Option<Vector3<f64>>>,
    velocities: bool,
    hexapod: Option<Hexapod>,
    wind: Option<RunWind>,
    springs: Vec<Spring>,
    /// The actuators that are not hexapod legs (index in the scene's actuators).
    free_actuators: Vec<usize>,
    line: String,
}

impl TrajectoryCsv<BufWriter<File>> {
    /// Creates `path` and writes the header for `scene`.
    pub fn create(path: &Path, scene: &Scene) -> std::io::Result<Self> {
        TrajectoryCsv::new(BufWriter::new(File::create(path)?), scene)
    }

    /// Creates `path` and writes the header for `scene` with the columns `wind.x wind.y wind.z`
    /// (N) of `wind`.
    pub fn create_with_wind(
        path: &Path,
        scene: &Scene,
        wind: Option<RunWind>,
    ) -> std::io::Result<Self> {
        TrajectoryCsv::with_wind(BufWriter::new(File::create(path)?), scene, wind)
    }

    /// Creates `path` and writes the header as [`TrajectoryCsv::with_options`] does.
    pub fn create_with_options(
        path: &Path,
        scene: &Scene,
        wind: Option<RunWind>,
        velocities: bool,
    ) -> std::io::Result<Self> {
        TrajectoryCsv::with_options(BufWriter::new(File::create(path)?), scene, wind, velocities)
    }
}

impl<W: Write> TrajectoryCsv<W> {
    /// Writes the header for `scene` to `out`.
    pub fn new(out: W, scene: &Scene) -> std::io::Result<Self> {
        TrajectoryCsv::with_wind(out, scene, None)
    }

    /// Writes the header for `scene` to `out`, with the wind columns when `wind` is given.
    pub fn with_wind(out: W, scene: &Scene, wind: Option<RunWind>) -> std::io::Result<Self> {
        TrajectoryCsv::with_options(out, scene, wind, false)
    }

    /// Writes the header for `scene` to `out`, with the wind columns when `wind` is given and the
    /// bodies' velocities when `velocities` is true.
    pub fn with_options(
        mut out: W,
        scene: &Scene,
        wind: Option<RunWind>,
        velocities: bool,
    ) -> std::io::Result<Self> {
        let mut header = vec!["t".to_string()];
        for b in &scene.bodies {
            for c in ["x", "y", "z", "rx", "ry", "rz"] {
                header.push(format!("{}.{c}", b.name));
            }
        }
        if velocities {
            for b in &scene.bodies {
                for c in ["vx", "vy", "vz", "wx", "wy", "wz"] {
                    header.push(format!("{}.{c}", b.name));
                }
            }
        }
        if let Some(h) = &scene.hexapod {
            for &a in &h.actuators {
                let name = &scene.actuators[a].name;
                for c in ["length", "rate", "force"] {
                    header.push(format!("{name}.{c}"));
                }
            }
        }
        if wind.is_some() {
            header.extend(["wind.x", "wind.y", "wind.z"].map(String::from));
        }
        header.extend(scene.springs.iter().map(|s| format!("{}.tension", s.name)));
        let legs = scene.hexapod.as_ref().map_or(&[][..], |h| &h.actuators[..]);
        let free_actuators: Vec<usize> = (0..scene.actuators.len())
            .filter(|a| !legs.contains(a))
            .collect();
        header.extend(
            free_actuators
                .iter()
                .map(|&a| format!("{}.force", scene.actuators[a].name)),
        );
        header.push("phi_max".to_string());
        header.push("energy".to_string());
        writeln!(out, "{}", header.join(","))?;
        out.flush()?;
        Ok(TrajectoryCsv {
            out,
            bodies: scene.bodies.len(),
            rotations: vec![None; scene.bodies.len()],
            velocities,
            hexapod: scene.hexapod.clone(),
            wind,
            springs: scene.springs.clone(),
            free_actuators,
            line: String::new(),
        })
    }

    /// The writer (e.g. to read back what an in-memory CSV holds).
    pub fn into_inner(self) -> W {
        self.out
    }
}

impl<W: Write> Observer for TrajectoryCsv<W> {
    fn sample(&mut self, s: &Sample<'_>) -> std::io::Result<()> {
        use std::fmt::Write as _;
        let line = &mut self.line;
        line.clear();
        let mut push = |v: f64| {
            // `{:?}` is the shortest round-trip form, with an exponent for large and small values
            let _ = write!(line, ",{v:?}");
        };
        for k in 0..self.bodies {
            let r = body_position(s.q, k);
            let rv = unwrapped(rotation_vector(&body_parameters(s.q, k)), self.rotations[k]);
            self.rotations[k] = Some(rv);
            r.iter().chain(rv.iter()).for_each(|&v| push(v));
        }
        if self.velocities {
            for k in 0..self.bodies {
                let omega = 2.0 * e_matrix(&body_parameters(s.q, k)) * body_parameters(s.qd, k);
                body_position(s.qd, k)
                    .iter()
                    .chain(omega.iter())
                    .for_each(|&v| push(v));
            }
        }
        if let Some(h) = &self.hexapod {
            for (i, &a) in h.actuators.iter().enumerate() {
                let (l, rate) = leg_length_and_rate(h, i, s.q, s.qd);
                push(l);
                push(rate);
                push(s.u[a]);
            }
        }
        if let Some(wind) = &self.wind {
            // a time the run reached is one its wind covers
            let force = wind.force(s.t).map_err(std::io::Error::other)?;
            force.into_iter().for_each(&mut push);
        }
        for spring in &self.springs {
            let (length, rate) = line_length_and_rate(
                s.q,
                s.qd,
                (spring.body_i, &spring.point_i),
                (spring.body_j, &spring.point_j),
            );
            push(spring_tension(spring, length, rate));
        }
        for &a in &self.free_actuators {
            push(s.u[a]);
        }
        push(s.constraint_residual);
        push(s.energy);
        writeln!(self.out, "{:?}{}", s.t, self.line)?;
        self.out.flush()
    }
}

/// Of the rotation vectors that give the same rotation as `rv` (angle in `[0, π]`), `n (θ + 2πk)`
/// for every integer `k`, the one nearest `previous` (`rv` itself without one). Near `θ = 0` the
/// axis is the previous vector's.
pub fn unwrapped(rv: Vector3<f64>, previous: Option<Vector3<f64>>) -> Vector3<f64> {
    use std::f64::consts::TAU;
    let Some(previous) = previous else {
        return rv;
    };
    let angle = rv.norm();
    let axis = if angle > 1e-6 {
        rv / angle
    } else if previous.norm() > 0.0 {
        // rv is small, so rv + 2πk n is within 1e-6 rad of a rotation about n by 2πk
        previous.normalize()
    } else {
        return rv;
    };
    // along the axis the candidates are θ + 2πk; the nearest to the previous vector's component
    let along = previous.dot(&axis);
    let k = ((along - angle) / TAU).round();
    rv + axis * (k * TAU)
}

/// What `summary.json` holds.
#[derive(Clone, Debug, Serialize)]
pub struct Summary<'a> {
    /// Scene name.
    pub scene: &'a str,
    /// Run name.
    pub run: &'a str,
    /// Which model evaluated Eq. (3) (`generated`, `reference` or `reference-sparse`).
    pub model: &'a str,
    /// Version of the `runtime` crate.
    pub crate_version: &'static str,
    /// The settings of the run.
    pub settings: &'a SimulationSettings,
    /// How the run ended (or that it is running).
    pub outcome: Outcome,
    /// Diagnostics (up to the failure, if any).
    pub diagnostics: &'a Diagnostics,
    /// What else made the run: scene file, controller, wind, … (`stewart run` records it).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub setup: Option<&'a RunSetup>,
    /// The state reached (the last good one of a failed run), in the format of `stewart eval
    /// --state`, from which `stewart run --initial-state` continues.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub final_state: Option<StateFile>,
}

/// How a run ended, as `summary.json` records it under `outcome` (tag `status`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum Outcome {
    /// The run has started and not ended (what `stewart run` writes first, so that an interrupted
    /// run still says what it was).
    Running,
    /// The run reached its end time.
    Completed,
    /// The run was stopped by Ctrl-C (SIGINT); the CSV holds the samples up to `t`.
    Interrupted {
        /// Time of the last state reached, s.
        t: f64,
    },
    /// The run stopped early.
    Failed {
        /// Time of the last good state, s.
        t: f64,
        /// Why, as data.
        failure: FailureKind,
        /// Why, in words (the error's message).
        message: String,
    },
}

impl Outcome {
    /// The outcome of a failed run.
    pub fn failed(failure: &SimulationFailure) -> Self {
        Outcome::Failed {
            t: failure.last_good.state.t,
            failure: failure.error.kind(),
            message: failure.to_string(),
        }
    }

    /// One phrase for a report: `ok`, `running`, or the failure's message.
    pub fn describe(&self) -> &str {
        match self {
            Outcome::Running => "running",
            Outcome::Interrupted { .. } => "interrupted (Ctrl-C)",
            Outcome::Completed => "ok",
            Outcome::Failed { message, .. } => message,
        }
    }
}

/// The stable snake_case tag of `kind` (`non_finite`, `left_stroke`, …), as `summary.json`
/// writes it under `outcome.failure.kind`.
pub fn failure_tag(kind: &FailureKind) -> String {
    serde_json::to_value(kind)
        .ok()
        .and_then(|v| v["kind"].as_str().map(String::from))
        .unwrap_or_default()
}

/// Writes `summary` as pretty JSON to `path`.
pub fn write_summary(path: &Path, summary: &Summary<'_>) -> std::io::Result<()> {
    let text = serde_json::to_string_pretty(summary).map_err(std::io::Error::other)?;
    std::fs::write(path, text + "\n")
}

/// The files of an output directory.
pub fn output_files(dir: &Path) -> (PathBuf, PathBuf) {
    (dir.join("trajectory.csv"), dir.join("summary.json"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn a_turning_rotation_vector_grows_past_pi() {
        // a turn about z by 0.9π per sample: wrapped, the vectors jump between ±π
        let mut previous = None;
        for k in 0..12 {
            let angle = 0.9 * PI * k as f64;
            let wrapped = angle.rem_euclid(2.0 * PI);
            let (axis, theta) = if wrapped > PI {
                (-Vector3::z(), 2.0 * PI - wrapped)
            } else {
                (Vector3::z(), wrapped)
            };
            let rv = unwrapped(axis * theta, previous);
            assert!(
                (rv - Vector3::z() * angle).norm() < 1e-12,
                "sample {k}: {rv}"
            );
            previous = Some(rv);
        }
        // through the identity the axis is the previous one
        let near_zero = unwrapped(
            Vector3::new(0.0, 0.0, 1e-9),
            Some(Vector3::z() * (2.0 * PI)),
        );
        assert!((near_zero - Vector3::z() * (2.0 * PI + 1e-9)).norm() < 1e-12);
    }
}
