//! The report of a run (docs/plant.md, Runs; the seed paper's Section 5): from a run's `trajectory.csv`
//! (and `summary.json` when present) the RMS deviations of the base and the platform in the layout
//! of the paper's Table 1, the reduction factors, the leg extremes against the stroke 7.1–8.6 m,
//! the elongation 1.5 m and the sliding velocity 1 m/s, a verdict, SVG plots of the paper's
//! Figs. 8–14 and a `report.md` that puts it all beside the paper's numbers, and the same as a
//! page, `report.html` ([`write_report_html`]).
//!
//! Independent of how the trajectory was produced: [`write_run_report`] works on any output
//! directory, [`RunReport::compute`] on a [`Trajectory`] in memory.

mod divergence;
mod growth;
mod html;
mod markdown;
mod mechanism;
mod plots;
mod runs;
mod stats;
mod trajectory;

use std::path::{Path, PathBuf};

use model_spec::{BodyRef, Scene};
use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::output::Outcome;
use crate::plot_style::PlotError;

pub use divergence::{analyse_divergence, Growth};
pub use growth::{growth_check, GrowthCheck, GROWTH_TOLERANCE, GROWTH_WINDOW};
pub use html::{report_html, write_report_html, REPORT_HTML_FILE};
pub use markdown::{console_table, report_markdown};
pub use mechanism::{write_mechanism_report, BodyMotion, MechanismReport};
pub use runs::{runs_summary, RunLine};
pub use stats::{
    deviations, extremes, rms, wind_stats, Extreme, Extremes, IdealPose, LegExtremes, LegLimits,
    RmsTable, StrokeExcursion, Verdict, WindStats, AXES, AXIS_UNITS,
};
pub use trajectory::{BodyPose, Trajectory};

/// The seed paper's Table 1 (docs/plant.md's reading): RMS deviations under wind with PD control.
pub const PAPER_TABLE_1: RmsTable = RmsTable {
    base: [0.094, 0.122, 0.279, 1.68, 1.32, 0.004],
    platform: [0.0064, 0.0067, 0.0035, 0.09, 0.08, 0.006],
};

/// The paper's claim: "the amplitude of the vibration could be reduced more than 15 times".
pub const PAPER_REDUCTION: f64 = 15.0;

/// What the report measures against; [`Default`] gives the fast-cabin values of docs/plant.md.
#[derive(Clone, Debug, PartialEq)]
pub struct ReportOptions {
    /// Name of the moving base in the trajectory's columns; `None`: the base is the ground (it
    /// does not move, and every reduction factor is 0). Default `base`.
    pub base: Option<String>,
    /// Name of the stabilized platform. Default `platform`.
    pub platform: String,
    /// Start of the "after start-up" window of `rms_after`, s. Default 50 s (after the wind's
    /// start-up). Samples with `t ≥ after − 1e-9 s` count.
    pub after: f64,
    /// Step of the platform's ideal position from its initial one, world frame, m (docs/plant.md's
    /// `step-x`: `[0.5, 0, 0]`); its ideal orientation stays the initial one. `None` (default): the
    /// ideal pose is the initial pose. A step makes the run a step run: the report then plots step
    /// responses (Figs. 12–14) instead of Fig. 9.
    pub platform_step: Option<[f64; 3]>,
    /// Stroke, elongation and sliding-velocity limits. Default 7.1–8.6 m, 1.5 m, 1 m/s.
    pub limits: LegLimits,
    /// The leg shown alone (Figs. 11 and 14); `None` (default): the first leg.
    pub typical_leg: Option<String>,
}

impl Default for ReportOptions {
    fn default() -> Self {
        ReportOptions {
            base: Some("base".to_string()),
            platform: "platform".to_string(),
            after: 50.0,
            platform_step: None,
            limits: LegLimits {
                stroke: [7.1, 8.6],
                elongation: 1.5,
                sliding_velocity: 1.0,
            },
            typical_leg: None,
        }
    }
}

impl ReportOptions {
    /// The defaults with the base, the platform and the stroke of `scene`'s hexapod (the defaults
    /// alone when it has none).
    pub fn for_scene(scene: &Scene) -> Self {
        let mut options = ReportOptions::default();
        if let Some(h) = &scene.hexapod {
            options.base = match h.base {
                BodyRef::Ground => None,
                BodyRef::Body(i) => Some(scene.bodies[i].name.clone()),
            };
            options.platform = scene.bodies[h.platform].name.clone();
            options.limits.stroke = h.stroke;
        }
        options
    }

    /// The name the plots give the base.
    fn base_name(&self) -> &str {
        self.base.as_deref().unwrap_or("ground")
    }

    /// The base's pose at every sample of `trajectory` (the world frame for a ground base).
    fn base_poses(&self, trajectory: &Trajectory) -> Result<Vec<BodyPose>, ReportError> {
        match &self.base {
            Some(name) => trajectory.poses(name),
            None => Ok(vec![
                BodyPose {
                    position: nalgebra::Vector3::zeros(),
                    orientation: nalgebra::Rotation3::identity(),
                };
                trajectory.len()
            ]),
        }
    }
}

/// Why a report could not be made.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        source: std::io::Error,
    },
    /// A line of a trajectory CSV is malformed.
    #[error("{file}:{line}:{column}: {message}")]
    Csv {
        /// The file.
        file: String,
        /// Line, from 1.
        line: usize,
        /// Character column, from 1.
        column: usize,
        /// What is wrong, with the column's name.
        message: String,
    },
    /// A trajectory lacks a column the report needs, or its columns do not fit together.
    #[error("{file}: {message}")]
    Trajectory {
        /// The file, or the name of an in-memory trajectory.
        file: String,
        /// What is wrong.
        message: String,
    },
    /// `summary.json` is not valid JSON, or not an object.
    #[error("{path}: {message}")]
    Summary {
        /// The file.
        path: PathBuf,
        /// What is wrong (with line and column from the JSON parser).
        message: String,
    },
    /// A plot could not be drawn.
    #[error(transparent)]
    Plot(#[from] PlotError),
}

/// The ideal poses the deviations are measured from.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Ideals {
    /// The base's: its initial pose.
    pub base: IdealPose,
    /// The platform's: its initial pose, or the step target.
    pub platform: IdealPose,
}

/// The report of one run; `summary.json` holds it under the key `report`. Rotations in degrees,
/// everything else SI; every 6-array is ordered X, Y, Z, θx, θy, θz ([`AXES`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunReport {
    /// Run name (`summary.json`'s `run`, else the output directory's name).
    pub run: String,
    /// Scene name, when `summary.json` gives it.
    pub scene: Option<String>,
    /// Number of output samples.
    pub samples: usize,
    /// First and last sample time, s.
    pub t_range: [f64; 2],
    /// Whether the run is a step run ([`ReportOptions::platform_step`] given).
    pub step: bool,
    /// The poses deviations are measured from.
    pub ideal: Ideals,
    /// RMS deviations over the whole run (m, deg).
    pub rms: RmsTable,
    /// Start of the `rms_after` window, s.
    pub after: f64,
    /// RMS deviations over `t ≥ after`; `None` when the run ends before `after`.
    pub rms_after: Option<RmsTable>,
    /// Base RMS over platform RMS per axis, whole run; `null` where the platform's RMS is 0.
    pub reduction: [Option<f64>; 6],
    /// The same over `t ≥ after`.
    pub reduction_after: Option<[Option<f64>; 6]>,
    /// Leg extremes; `None` when the trajectory has no legs.
    pub extremes: Option<Extremes>,
    /// Wind statistics, when the trajectory has the wind columns.
    pub wind: Option<WindStats>,
    /// Bounded, or diverged with the time and the reason.
    pub verdict: Verdict,
    /// The SVG plots written beside `report.md` (file names; empty from [`RunReport::compute`]).
    pub plots: Vec<String>,
}

impl RunReport {
    /// Computes the report of `trajectory`; `summary` is the run's `summary.json` (its `run`,
    /// `scene`, `outcome` and `diagnostics.t_final` are used when present: a failed outcome makes
    /// the verdict `diverged` at its time, a run still `running` at `t_final`), `run` the name to
    /// use when it gives none. An outcome that is not a typed [`Outcome`] (a string, from a
    /// `stewart` before typed outcomes) is an error naming it.
    pub fn compute(
        trajectory: &Trajectory,
        summary: Option<&Value>,
        run: &str,
        options: &ReportOptions,
    ) -> Result<Self, ReportError> {
        let base = options.base_poses(trajectory)?;
        let platform = trajectory.poses(&options.platform)?;
        let mut platform_ideal = IdealPose::of(&platform[0]);
        if let Some(step) = options.platform_step {
            for (p, s) in platform_ideal.position.iter_mut().zip(step) {
                *p += s;
            }
        }
        let ideal = Ideals {
            base: IdealPose::of(&base[0]),
            platform: platform_ideal,
        };
        let base_dev = deviations(&base, &ideal.base);
        let platform_dev = deviations(&platform, &ideal.platform);
        let t = trajectory.time();
        let rms = RmsTable::over(&base_dev, &platform_dev, &vec![true; t.len()]);
        let cutoff = options.after - 1e-9;
        let late: Vec<bool> = t.iter().map(|&t| t >= cutoff).collect();
        let rms_after = late
            .contains(&true)
            .then(|| RmsTable::over(&base_dev, &platform_dev, &late));
        let extremes = extremes(trajectory, &options.limits)?;
        let text = |key: &str| summary?.get(key)?.as_str().map(str::to_string);
        let failure = match outcome_of(summary, Path::new("summary.json"))? {
            None | Some(Outcome::Completed) => None,
            Some(Outcome::Failed { t, message, .. }) => Some((t, message)),
            Some(Outcome::Interrupted { t }) => {
                Some((t, "the run was interrupted (Ctrl-C)".to_string()))
            }
            Some(Outcome::Running) => {
                // `stewart run` writes this at the start and replaces it at the end
                let t_final = summary
                    .and_then(|s| s.pointer("/diagnostics/t_final"))
                    .and_then(Value::as_f64)
                    .unwrap_or(t[t.len() - 1]);
                let reason = "the run did not finish (summary.json's outcome is still \
                              \"running\")";
                Some((t_final, reason.to_string()))
            }
        };
        Ok(RunReport {
            run: text("run").unwrap_or_else(|| run.to_string()),
            scene: text("scene"),
            samples: t.len(),
            t_range: [t[0], t[t.len() - 1]],
            step: options.platform_step.is_some(),
            ideal,
            reduction: rms.reduction(),
            rms,
            after: options.after,
            reduction_after: rms_after.as_ref().map(RmsTable::reduction),
            rms_after,
            verdict: Verdict::judge(failure, extremes.as_ref()),
            extremes,
            wind: wind_stats(trajectory),
            plots: Vec::new(),
        })
    }
}

/// The typed outcome of the `summary.json` at `path` (`None` when it has none).
fn outcome_of(summary: Option<&Value>, path: &Path) -> Result<Option<Outcome>, ReportError> {
    let Some(outcome) = summary.and_then(|s| s.get("outcome")) else {
        return Ok(None);
    };
    let summary_error = |message: String| ReportError::Summary {
        path: path.to_path_buf(),
        message,
    };
    if let Some(text) = outcome.as_str() {
        return Err(summary_error(format!(
            "`outcome` is the string {text:?}, not an object with a `status`: summary.json was \
             written by an older stewart; run the run again"
        )));
    }
    Outcome::deserialize(outcome)
        .map(Some)
        .map_err(|e| summary_error(format!("`outcome`: {e}")))
}

/// The report file written beside the trajectory.
pub const REPORT_FILE: &str = "report.md";

/// Reports on the run in `dir`: reads `dir/trajectory.csv` (and `dir/summary.json` if present),
/// writes the SVG plots and `dir/report.md`, stores the report under the key `report` of
/// `dir/summary.json` (keeping its other keys; creating it if absent) and returns it.
pub fn write_run_report(dir: &Path, options: &ReportOptions) -> Result<RunReport, ReportError> {
    let trajectory = Trajectory::load(&dir.join("trajectory.csv"))?;
    let summary_path = dir.join("summary.json");
    let summary = read_summary(&summary_path)?;
    let mut report = RunReport::compute(&trajectory, summary.as_ref(), &dir_name(dir), options)?;
    report.plots = plots::write_plots(dir, &trajectory, &report, options)?;
    let markdown = report_markdown(&report, summary.as_ref());
    write(&dir.join(REPORT_FILE), markdown)?;
    store_report(&summary_path, summary, &report)?;
    Ok(report)
}

/// The name of the output directory `dir` (`run` when it has none): a run's name when its
/// `summary.json` gives none.
fn dir_name(dir: &Path) -> String {
    dir.canonicalize()
        .ok()
        .and_then(|d| d.file_name().map(|n| n.to_string_lossy().into_owned()))
        .unwrap_or_else(|| "run".to_string())
}

/// Writes `summary` (a run's `summary.json`, or nothing) to `path` with `report` under the key
/// `report`, keeping its other keys.
fn store_report(
    path: &Path,
    summary: Option<Value>,
    report: &impl Serialize,
) -> Result<(), ReportError> {
    let summary_error = |e: serde_json::Error| ReportError::Summary {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let value = serde_json::to_value(report).map_err(summary_error)?;
    let mut object = match summary {
        Some(Value::Object(map)) => map,
        _ => serde_json::Map::new(),
    };
    object.insert("report".to_string(), value);
    let text = serde_json::to_string_pretty(&Value::Object(object)).map_err(summary_error)?;
    write(path, text + "\n")
}

/// The run's `summary.json`, `None` when there is none; an error when it is not a JSON object.
pub fn read_summary(path: &Path) -> Result<Option<Value>, ReportError> {
    let text = match std::fs::read_to_string(path) {
        Ok(text) => text,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(source) => {
            return Err(ReportError::Io {
                path: path.to_path_buf(),
                source,
            })
        }
    };
    let value: Value = serde_json::from_str(&text).map_err(|e| ReportError::Summary {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    if !value.is_object() {
        return Err(ReportError::Summary {
            path: path.to_path_buf(),
            message: "not a JSON object".to_string(),
        });
    }
    outcome_of(Some(&value), path)?;
    Ok(Some(value))
}

fn write(path: &Path, text: String) -> Result<(), ReportError> {
    std::fs::write(path, text).map_err(|source| ReportError::Io {
        path: path.to_path_buf(),
        source,
    })
}

#[cfg(test)]
mod tests;
