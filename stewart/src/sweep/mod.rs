//! What a sweep ([`model_spec::sweep`]) writes and reads: one JSON line per finished case
//! ([`CaseResult`]) in a results file of the output folder (`results.jsonl`, or
//! `results.shard-I-of-N.jsonl` for one of N shards), appended and flushed as each case ends
//! ([`ResultsLog`]), so that a sweep that is killed keeps every case it finished and the same
//! command resumes with the missing ones; the union of a folder's results files ([`merge`]) and
//! the report on it ([`report`]).
//!
//! A result line holds the sweep's fingerprint, the case's place, id, label, base run and
//! overrides, and what [`Keep`] asks for: `rms` (the RMS table of base and platform, whole run
//! and `t ≥ 50 s`, and the reduction factors), `verdict` (bounded, or diverged with the time, the
//! reason and the frequency of the growing oscillation; with a `deviation_bound`, also
//! `platform_deviation`; for a controlled run, `growth`: the growth per sampling period of the
//! platform's motion over the run's second half, [`GrowthCheck`]), `extremes` (the legs'), `steps` (accepted, rejected, right-hand-side
//! evaluations) and `wall_s`. Everything but `wall_s` depends on the sweep file alone: the same
//! case gives the same line whatever the number of jobs, the order of completion or the shard.

pub mod report;
pub mod views;

use std::collections::{BTreeMap, HashSet};
use std::fs::File;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use model_spec::overrides::Override;
use model_spec::sweep::{Case, Keep, Shard, Sweep};
use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::output::Outcome;
use crate::report::{
    analyse_divergence, growth_check, Extremes, GrowthCheck, ReportError, ReportOptions, RmsTable,
    RunReport, Trajectory, Verdict,
};
use runtime::sim::Diagnostics;

/// The results file of a whole sweep.
pub const RESULTS_FILE: &str = "results.jsonl";
/// The file `stewart sweep merge` writes: every case's line, in sweep order.
pub const MERGED_FILE: &str = "merged.jsonl";

/// The results file of `shard` in an output folder.
pub fn results_file(shard: Shard) -> String {
    if shard == Shard::WHOLE {
        RESULTS_FILE.to_string()
    } else {
        format!("results.shard-{}-of-{}.jsonl", shard.index, shard.count)
    }
}

/// One finished case: a line of a results file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CaseResult {
    /// The sweep's fingerprint ([`Sweep::fingerprint`]).
    pub sweep: String,
    /// How many cases the sweep has.
    pub cases: usize,
    /// The case's place in the sweep, from 0.
    pub index: usize,
    /// The case's id ([`Case::id`]).
    pub id: String,
    /// The case's label ([`Case::label`]).
    pub label: String,
    /// The base run.
    pub run: String,
    /// The overrides, by name (numbers as numbers, choices as their names).
    pub overrides: BTreeMap<String, Value>,
    /// `done`, or `failed` when the case could not be set up or reported on (`error` says why);
    /// a run that diverges is `done`, with its verdict.
    pub status: CaseStatus,
    /// Why the case failed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// How the simulation ended, as `summary.json` records it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub outcome: Option<Outcome>,
    /// RMS table and reduction factors (`keep` has `rms`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rms: Option<RmsResults>,
    /// Bounded or diverged (`keep` has `verdict`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub verdict: Option<CaseVerdict>,
    /// The platform's largest deviation against the sweep's `deviation_bound` (with `verdict`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub platform_deviation: Option<DeviationCheck>,
    /// The growth of the platform's motion over the run's second half, per sampling period
    /// (with `verdict`, for a controlled run).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub growth: Option<GrowthCheck>,
    /// The legs' extremes (`keep` has `extremes`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub extremes: Option<Extremes>,
    /// The integrator's work (`keep` has `steps`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub steps: Option<Steps>,
    /// Wall-clock time of the case, s (`keep` has `wall`): the one value that differs between
    /// two runs of the same case.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wall_s: Option<f64>,
}

/// Whether a case ran.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CaseStatus {
    /// Simulated and reported on (bounded or diverged).
    Done,
    /// Could not be set up or reported on.
    Failed,
}

/// The RMS deviations of a case (as `stewart report` computes them).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RmsResults {
    /// Over the whole run (m, deg).
    pub rms: RmsTable,
    /// Over `t ≥ 50 s`; `None` when the run ended before.
    pub rms_after: Option<RmsTable>,
    /// Base over platform per axis, whole run.
    pub reduction: [Option<f64>; 6],
    /// The same over `t ≥ 50 s`.
    pub reduction_after: Option<[Option<f64>; 6]>,
}

/// A case's verdict: the report's (run failure, a leg out of its stroke) and the sweep's
/// deviation bound, whichever came first.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "status", rename_all = "lowercase")]
pub enum CaseVerdict {
    /// Ran to its end within its bounds.
    Bounded,
    /// Diverged.
    Diverged {
        /// When, s.
        t: f64,
        /// Why.
        reason: String,
        /// Frequency of the growing oscillation of the leg lengths before, Hz (when found).
        frequency_hz: Option<f64>,
    },
}

/// The platform's deviation from its ideal position against the sweep's bound.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DeviationCheck {
    /// The bound, m.
    pub bound: f64,
    /// The largest deviation of the platform's centre of mass over the run, m.
    pub max: f64,
    /// The first output time at which it exceeded the bound, s.
    pub beyond_at: Option<f64>,
}

/// The integrator's counters.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Steps {
    /// Accepted steps.
    pub accepted: usize,
    /// Rejected steps.
    pub rejected: usize,
    /// Evaluations of the right-hand side.
    pub rhs_evaluations: usize,
}

impl CaseResult {
    /// The line of `case` without results yet: failed with `error` until they are added.
    fn of_case(sweep: &Sweep, case: &Case, error: String) -> CaseResult {
        CaseResult {
            sweep: sweep.fingerprint.clone(),
            cases: sweep.cases.len(),
            index: case.index,
            id: case.id.clone(),
            label: case.label(),
            run: case.base.clone(),
            overrides: case
                .overrides
                .iter()
                .map(|o| (o.name().to_string(), override_value(o)))
                .collect(),
            status: CaseStatus::Failed,
            error: Some(error),
            outcome: None,
            rms: None,
            verdict: None,
            platform_deviation: None,
            growth: None,
            extremes: None,
            steps: None,
            wall_s: None,
        }
    }

    /// A case that could not be set up or reported on, and why.
    pub fn failed(sweep: &Sweep, case: &Case, error: String) -> CaseResult {
        CaseResult::of_case(sweep, case, error)
    }

    /// The result of `case`, simulated into `trajectory` with `outcome` and `diagnostics`, judged
    /// as `stewart report` judges a run (with `options`) and against the sweep's deviation bound;
    /// `wall_s` is the case's wall time.
    pub fn simulated(
        sweep: &Sweep,
        case: &Case,
        trajectory: &Trajectory,
        outcome: Outcome,
        diagnostics: &Diagnostics,
        options: &ReportOptions,
        wall_s: f64,
    ) -> Result<CaseResult, ReportError> {
        let summary = serde_json::json!({ "run": case.base, "outcome": outcome });
        let report = RunReport::compute(trajectory, Some(&summary), &case.base, options)?;
        let deviation = sweep
            .deviation_bound
            .map(|bound| deviation_check(trajectory, options, bound))
            .transpose()?;
        let mut diverged = match &report.verdict {
            Verdict::Bounded => None,
            Verdict::Diverged { t, reason } => Some((*t, reason.clone())),
        };
        if let Some(DeviationCheck {
            bound,
            max: _,
            beyond_at: Some(t),
        }) = &deviation
        {
            if diverged.as_ref().is_none_or(|(first, _)| t < first) {
                diverged = Some((*t, format!("platform beyond {bound} m at t = {t:.2} s")));
            }
        }
        let verdict = match diverged {
            None => CaseVerdict::Bounded,
            Some((t, reason)) => {
                let period = case.run.controller.as_ref().map(|c| c.period);
                let growth = analyse_divergence(trajectory, options, t, period);
                CaseVerdict::Diverged {
                    t,
                    reason,
                    frequency_hz: growth.and_then(|g| g.frequency_hz),
                }
            }
        };
        let growth = case
            .run
            .controller
            .as_ref()
            .and_then(|c| growth_check(trajectory, options, c.period));
        let kept = |k: Keep| sweep.keep.contains(&k);
        let s = &diagnostics.integrator;
        Ok(CaseResult {
            status: CaseStatus::Done,
            error: None,
            outcome: Some(outcome),
            rms: kept(Keep::Rms).then_some(RmsResults {
                rms: report.rms,
                rms_after: report.rms_after,
                reduction: report.reduction,
                reduction_after: report.reduction_after,
            }),
            verdict: kept(Keep::Verdict).then_some(verdict),
            platform_deviation: deviation.filter(|_| kept(Keep::Verdict)),
            growth: growth.filter(|_| kept(Keep::Verdict)),
            extremes: report.extremes.filter(|_| kept(Keep::Extremes)),
            steps: kept(Keep::Steps).then_some(Steps {
                accepted: s.accepted,
                rejected: s.rejected,
                rhs_evaluations: s.rhs_evaluations,
            }),
            wall_s: kept(Keep::Wall).then_some(wall_s),
            ..CaseResult::of_case(sweep, case, String::new())
        })
    }

    /// The line as written (no newline).
    pub fn to_line(&self) -> String {
        serde_json::to_string(self).expect("a case result serializes")
    }
}

/// An override's value as JSON: numbers as numbers, choices as their names in a scene file.
fn override_value(o: &Override) -> Value {
    match o {
        Override::TEnd(v)
        | Override::Period(v)
        | Override::Lag(v)
        | Override::Kp(v)
        | Override::Kv(v)
        | Override::MeasurementNoise(v)
        | Override::WindScale(v) => Value::from(*v),
        Override::Ideal(mode) => Value::from(mode.name()),
        Override::Servo(servo) => Value::from(servo.name()),
        Override::Feedforward(ff) => Value::from(ff.name()),
        Override::Seed(seed) => Value::from(*seed),
        Override::WindRecord { file, .. } => Value::from(file.as_str()),
    }
}

/// The platform centre of mass's largest distance from its initial position over `trajectory`,
/// and the first sample time at which it exceeds `bound`.
fn deviation_check(
    trajectory: &Trajectory,
    options: &ReportOptions,
    bound: f64,
) -> Result<DeviationCheck, ReportError> {
    let platform = &options.platform;
    let columns = ["x", "y", "z"].map(|c| trajectory.require(&format!("{platform}.{c}")));
    let [x, y, z] = columns;
    let (x, y, z) = (x?, y?, z?);
    let t = trajectory.time();
    let mut check = DeviationCheck {
        bound,
        max: 0.0,
        beyond_at: None,
    };
    for k in 0..t.len() {
        let d = [x[k] - x[0], y[k] - y[0], z[k] - z[0]];
        let norm = d.iter().map(|v| v * v).sum::<f64>().sqrt();
        check.max = check.max.max(norm);
        if norm > bound && check.beyond_at.is_none() {
            check.beyond_at = Some(t[k]);
        }
    }
    Ok(check)
}

/// Why results could not be read, written or merged.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        source: std::io::Error,
    },
    /// A complete line of a results file is no case result.
    #[error("{path}:{line}: not a case result: {message}")]
    Line {
        /// The file.
        path: PathBuf,
        /// The line, from 1.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// Results of different sweeps in one place.
    #[error(
        "{path} holds results of another sweep (fingerprint {found}, not {expected}): give each \
         sweep file its own output folder"
    )]
    Mixed {
        /// The file.
        path: PathBuf,
        /// The fingerprint expected.
        expected: String,
        /// The fingerprint found.
        found: String,
    },
    /// The same case with different results in two files.
    #[error("case {index} ({label}) has different results in {first} and {second}")]
    Conflict {
        /// The case's place.
        index: usize,
        /// Its label.
        label: String,
        /// One file.
        first: PathBuf,
        /// The other.
        second: PathBuf,
    },
    /// No results file in the folder.
    #[error("{0}: no results file (results*.jsonl)")]
    NoResults(PathBuf),
}

/// The complete lines of a results file, and the length in bytes they take: a line cut short
/// by a kill (no newline at the end of the file) is left out.
fn read_results(path: &Path) -> Result<(Vec<CaseResult>, u64), SweepError> {
    let text = std::fs::read_to_string(path).map_err(|source| SweepError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let complete = text.rfind('\n').map_or(0, |k| k + 1);
    let mut results = Vec::new();
    for (k, line) in text[..complete].lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let result: CaseResult = serde_json::from_str(line).map_err(|e| SweepError::Line {
            path: path.to_path_buf(),
            line: k + 1,
            message: e.to_string(),
        })?;
        results.push(result);
    }
    Ok((results, complete as u64))
}

/// The results file of a running sweep, shared by its jobs: each finished case is one line,
/// written whole and flushed at once.
pub struct ResultsLog {
    path: PathBuf,
    file: Mutex<File>,
}

impl ResultsLog {
    /// Opens `dir`'s results file of `shard` for `sweep`, creating it if needed, and returns it
    /// with the ids of the cases it already holds. A line cut short by a kill is removed; results
    /// of another sweep are an error.
    pub fn resume(
        dir: &Path,
        sweep: &Sweep,
        shard: Shard,
    ) -> Result<(ResultsLog, HashSet<String>), SweepError> {
        let path = dir.join(results_file(shard));
        let io = |source| SweepError::Io {
            path: path.clone(),
            source,
        };
        std::fs::create_dir_all(dir).map_err(|source| SweepError::Io {
            path: dir.to_path_buf(),
            source,
        })?;
        let mut done = HashSet::new();
        if path.exists() {
            let (results, complete) = read_results(&path)?;
            for r in results {
                if r.sweep != sweep.fingerprint {
                    return Err(SweepError::Mixed {
                        path,
                        expected: sweep.fingerprint.clone(),
                        found: r.sweep,
                    });
                }
                done.insert(r.id);
            }
            let file = std::fs::OpenOptions::new()
                .write(true)
                .open(&path)
                .map_err(io)?;
            file.set_len(complete).map_err(io)?;
        }
        let file = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&path)
            .map_err(io)?;
        Ok((
            ResultsLog {
                path,
                file: Mutex::new(file),
            },
            done,
        ))
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Appends `result` as one line and flushes it.
    pub fn append(&self, result: &CaseResult) -> Result<(), SweepError> {
        let line = result.to_line() + "\n";
        let mut file = self
            .file
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner());
        file.write_all(line.as_bytes())
            .and_then(|()| file.flush())
            .map_err(|source| SweepError::Io {
                path: self.path.clone(),
                source,
            })
    }
}

/// The union of an output folder's results files.
#[derive(Clone, Debug)]
pub struct Merged {
    /// The files read.
    pub files: Vec<PathBuf>,
    /// The sweep's fingerprint.
    pub sweep: String,
    /// How many cases the sweep has.
    pub cases: usize,
    /// One result per case found, in sweep order.
    pub results: Vec<CaseResult>,
}

impl Merged {
    /// The places of the cases without a result.
    pub fn missing(&self) -> Vec<usize> {
        let found: HashSet<usize> = self.results.iter().map(|r| r.index).collect();
        (0..self.cases).filter(|k| !found.contains(k)).collect()
    }

    /// The results as lines, in sweep order.
    pub fn lines(&self) -> String {
        self.results
            .iter()
            .map(|r| r.to_line() + "\n")
            .collect::<String>()
    }
}

/// Two results of one case that agree but for the wall time.
fn same_but_wall(a: &CaseResult, b: &CaseResult) -> bool {
    CaseResult {
        wall_s: None,
        ..a.clone()
    } == CaseResult {
        wall_s: None,
        ..b.clone()
    }
}

/// Reads every results file of `dir` (`results*.jsonl`: the whole sweep's and the shards') and
/// unions them: one result per case, in sweep order. Files of different sweeps, or one case with
/// different results, are refused.
pub fn merge(dir: &Path) -> Result<Merged, SweepError> {
    let entries = std::fs::read_dir(dir).map_err(|source| SweepError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("results") && n.ends_with(".jsonl"))
        })
        .collect();
    files.sort();
    let Some(first_file) = files.first() else {
        return Err(SweepError::NoResults(dir.to_path_buf()));
    };
    let mut sweep: Option<(String, usize)> = None;
    let mut by_index: BTreeMap<usize, (CaseResult, &PathBuf)> = BTreeMap::new();
    for file in &files {
        for r in read_results(file)?.0 {
            let (expected, _) = sweep.get_or_insert_with(|| (r.sweep.clone(), r.cases));
            if r.sweep != *expected {
                return Err(SweepError::Mixed {
                    path: file.clone(),
                    expected: expected.clone(),
                    found: r.sweep,
                });
            }
            match by_index.get(&r.index) {
                Some((seen, _)) if same_but_wall(seen, &r) => {}
                Some((seen, seen_in)) => {
                    return Err(SweepError::Conflict {
                        index: r.index,
                        label: seen.label.clone(),
                        first: (*seen_in).clone(),
                        second: file.clone(),
                    })
                }
                None => {
                    by_index.insert(r.index, (r, file));
                }
            }
        }
    }
    let Some((sweep, cases)) = sweep else {
        return Err(SweepError::NoResults(first_file.clone()));
    };
    Ok(Merged {
        files: files.clone(),
        sweep,
        cases,
        results: by_index.into_values().map(|(r, _)| r).collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 200 s of the platform swaying about an offset at 0.7 Hz, its amplitude growing by
    /// `growth` per 0.08 s period, beside a bounded sway at 0.19 Hz.
    fn swaying(growth: f64) -> Trajectory {
        let rate = growth.ln() / 0.08;
        let t: Vec<f64> = (0..10_001).map(|k| k as f64 * 0.02).collect();
        let x = t
            .iter()
            .map(|&s| {
                0.3 + 0.002 * (rate * s).exp() * (std::f64::consts::TAU * 0.7 * s).sin()
                    + 0.02 * (std::f64::consts::TAU * 0.19 * s).cos()
            })
            .collect();
        let flat = vec![0.0; t.len()];
        let columns = vec![
            ("t".to_string(), t),
            ("platform.x".to_string(), x),
            ("platform.y".to_string(), flat.clone()),
            ("platform.z".to_string(), flat),
        ];
        Trajectory::from_columns("swaying", columns).expect("a trajectory")
    }

    #[test]
    fn a_bounded_run_whose_motion_grows_is_growing() {
        let options = ReportOptions::default();
        let growing = growth_check(&swaying(1.0017), &options, 0.08).expect("a fit");
        assert!(growing.growing, "{growing:?}");
        // the bounded sway still carries part of the envelope early in the second half: the fit
        // reads less than the mode's own growth, never more
        assert!(growing.per_period <= 1.0017 + 1e-4, "{growing:?}");
        assert_eq!(growing.span, [100.0, 200.0]);
        let steady = growth_check(&swaying(1.0), &options, 0.08).expect("a fit");
        assert!(!steady.growing, "{steady:?}");
    }
}
