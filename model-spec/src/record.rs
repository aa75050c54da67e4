//! Load records: a force (and optionally a torque) on a body as a time series in a CSV file, for
//! replaying a measured wind.
//!
//! ```text
//! # comment lines start with '#'
//! #! repeat                       optional: the record repeats (see below)
//! t,fx,fy,fz                      the header: t, fx, fy, fz and optionally tx, ty, tz
//! 0.000,15000,15000,15000         t in s, force in N, torque in N m, world frame
//! 0.001,15000.314,15000.314,15000.314
//! ```
//!
//! Times increase strictly (the spacing need not be even); at least two rows. Between two rows the
//! load is interpolated linearly (piecewise linear in time: continuous, exact at the rows). A time
//! before the first row or after the last is an error ([`OutOfRange`]) unless the file has the
//! line `#! repeat`: the record then repeats with the period `last t − first t`, the last row
//! serving only as the end of the last interval (for a seamless loop it repeats the first row's
//! values). Blank lines are ignored; any other line starting with `#!` is an error.

use std::fmt;
use std::path::{Path, PathBuf};

use crate::error::{Location, SpecError, SpecErrors};

/// The columns of a record without and with torques.
const COLUMNS: [&str; 7] = ["t", "fx", "fy", "fz", "tx", "ty", "tz"];
/// Problems reported before a file's reading stops.
const MAX_ERRORS: usize = 20;

/// A validated load record.
#[derive(Clone, PartialEq)]
pub struct LoadRecord {
    /// The file as given.
    pub file: PathBuf,
    /// Sample times, s, strictly increasing.
    pub times: Vec<f64>,
    /// Force at each time, world frame, N.
    pub forces: Vec<[f64; 3]>,
    /// Torque at each time, world frame, N m (`None`: the file has no torque columns).
    pub torques: Option<Vec<[f64; 3]>>,
    /// Whether the record repeats (`#! repeat`).
    pub repeats: bool,
}

/// The record's content without its file: the same record read from elsewhere prints the same
/// (a sweep's fingerprint hashes this text).
impl fmt::Debug for LoadRecord {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("LoadRecord")
            .field("times", &self.times)
            .field("forces", &self.forces)
            .field("torques", &self.torques)
            .field("repeats", &self.repeats)
            .finish_non_exhaustive()
    }
}

/// A time a non-repeating record does not cover.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error(
    "{file}: t = {t} s is outside the record's {start} … {end} s (a file with the line \
     `#! repeat` repeats)"
)]
pub struct OutOfRange {
    /// The record's file.
    pub file: String,
    /// The time asked for, s.
    pub t: f64,
    /// The record's first time, s.
    pub start: f64,
    /// The record's last time, s.
    pub end: f64,
}

impl LoadRecord {
    /// Reads and validates the record at `path`.
    pub fn load(path: &Path) -> Result<LoadRecord, SpecErrors> {
        let text = std::fs::read_to_string(path).map_err(|e| {
            SpecErrors::single(path.display().to_string(), format!("cannot read: {e}"))
        })?;
        LoadRecord::from_csv_str(&text, path)
    }

    /// The record a scene or sweep file names as `name`, a CSV file relative to `dir` (the folder
    /// of the naming file). `Err`: one message per problem, for the place that names it — the file
    /// cannot be read, or each of its own problems with its `file:line:column`.
    pub fn named(dir: &Path, name: &str) -> Result<LoadRecord, Vec<String>> {
        let path = dir.join(name);
        let text = std::fs::read_to_string(&path)
            .map_err(|e| vec![format!("cannot read the record {}: {e}", path.display())])?;
        LoadRecord::from_csv_str(&text, &path)
            .map_err(|e| e.errors.iter().map(|e| format!("the record {e}")).collect())
    }

    /// Parses and validates a record from `text`; `path` names the file in messages. Problems are
    /// reported with their line and column, up to twenty at once.
    pub fn from_csv_str(text: &str, path: &Path) -> Result<LoadRecord, SpecErrors> {
        let mut reader = Reader {
            file: path.display().to_string(),
            errors: Vec::new(),
        };
        let mut record = LoadRecord {
            file: path.to_path_buf(),
            times: Vec::new(),
            forces: Vec::new(),
            torques: None,
            repeats: false,
        };
        let mut columns = None;
        for (k, line) in text.lines().enumerate() {
            if reader.errors.len() >= MAX_ERRORS {
                reader.error(k + 1, 1, "stopping here: too many errors".to_string());
                break;
            }
            let trimmed = line.trim();
            if let Some(directive) = trimmed.strip_prefix("#!") {
                match directive.trim() {
                    "repeat" => record.repeats = true,
                    other => reader.error(
                        k + 1,
                        1,
                        format!("unknown directive `#! {other}`; the one directive is `#! repeat`"),
                    ),
                }
                continue;
            }
            if trimmed.is_empty() || trimmed.starts_with('#') {
                continue;
            }
            match columns {
                None => {
                    columns = reader.header(k + 1, line);
                    if columns == Some(COLUMNS.len()) {
                        record.torques = Some(Vec::new());
                    }
                    if columns.is_none() {
                        break;
                    }
                }
                Some(n) => reader.row(k + 1, line, n, &mut record),
            }
        }
        if reader.errors.is_empty() {
            if columns.is_none() {
                reader
                    .errors
                    .push(reader.unlocated("no header line `t,fx,fy,fz[,tx,ty,tz]`"));
            } else if record.times.len() < 2 {
                reader.errors.push(reader.unlocated(&format!(
                    "a record needs at least two rows, got {}",
                    record.times.len()
                )));
            }
        }
        if reader.errors.is_empty() {
            Ok(record)
        } else {
            Err(SpecErrors {
                errors: reader.errors,
            })
        }
    }

    /// The first and last time, s.
    pub fn time_range(&self) -> (f64, f64) {
        (self.times[0], self.times[self.times.len() - 1])
    }

    /// Checks that every time in `[t0, t1]` is covered (always so for a repeating record).
    pub fn covers(&self, t0: f64, t1: f64) -> Result<(), OutOfRange> {
        self.index(t0)?;
        self.index(t1).map(|_| ())
    }

    /// The force and torque at `t` (s), interpolated linearly; a record without torques gives a
    /// zero torque.
    pub fn at(&self, t: f64) -> Result<([f64; 3], [f64; 3]), OutOfRange> {
        let (k, f) = self.index(t)?;
        let lerp = |v: &[[f64; 3]]| std::array::from_fn(|a| v[k][a] + f * (v[k + 1][a] - v[k][a]));
        let torque = self.torques.as_deref().map_or([0.0; 3], lerp);
        Ok((lerp(&self.forces), torque))
    }

    /// The mean force and torque over the record's time range (exact for the linear
    /// interpolation: the trapezoidal rule over the rows).
    pub fn mean(&self) -> ([f64; 3], [f64; 3]) {
        let (start, end) = self.time_range();
        let mean = |v: &[[f64; 3]]| {
            std::array::from_fn(|a| {
                let area: f64 = (1..self.times.len())
                    .map(|k| (self.times[k] - self.times[k - 1]) * (v[k][a] + v[k - 1][a]) / 2.0)
                    .sum();
                area / (end - start)
            })
        };
        let torque = self.torques.as_deref().map_or([0.0; 3], mean);
        (mean(&self.forces), torque)
    }

    /// The interval `k` (between rows `k` and `k + 1`) holding `t`, and the fraction of it at `t`.
    fn index(&self, t: f64) -> Result<(usize, f64), OutOfRange> {
        let (start, end) = self.time_range();
        let t = if self.repeats && t.is_finite() {
            start + (t - start).rem_euclid(end - start)
        } else {
            t
        };
        if !(start..=end).contains(&t) {
            return Err(OutOfRange {
                file: self.file.display().to_string(),
                t,
                start,
                end,
            });
        }
        let k = self
            .times
            .partition_point(|&ti| ti <= t)
            .clamp(1, self.times.len() - 1)
            - 1;
        let (a, b) = (self.times[k], self.times[k + 1]);
        Ok((k, (t - a) / (b - a)))
    }
}

/// Collects a record file's problems.
struct Reader {
    file: String,
    errors: Vec<SpecError>,
}

impl Reader {
    fn error(&mut self, line: usize, column: usize, message: String) {
        self.errors.push(SpecError {
            file: self.file.clone(),
            location: Some(Location { line, column }),
            message,
        });
    }

    fn unlocated(&self, message: &str) -> SpecError {
        SpecError {
            file: self.file.clone(),
            location: None,
            message: message.to_string(),
        }
    }

    /// The number of columns of the header `line` (4 or 7), or `None` after reporting it.
    fn header(&mut self, line_number: usize, line: &str) -> Option<usize> {
        let names: Vec<&str> = line.split(',').map(str::trim).collect();
        if names == COLUMNS[..4] || names == COLUMNS {
            Some(names.len())
        } else {
            self.error(
                line_number,
                1,
                format!(
                    "the header must be `t,fx,fy,fz` or `t,fx,fy,fz,tx,ty,tz`, got `{}`",
                    line.trim()
                ),
            );
            None
        }
    }

    /// Reads one data row of `n` columns into `record`.
    fn row(&mut self, line_number: usize, line: &str, n: usize, record: &mut LoadRecord) {
        let mut values = Vec::with_capacity(n);
        let mut column = 1;
        for field in line.split(',') {
            let text = field.trim();
            let start = column + field.len() - field.trim_start().len();
            match text.parse::<f64>() {
                Ok(v) if v.is_finite() => values.push(v),
                _ => {
                    let name = COLUMNS.get(values.len()).copied().unwrap_or("extra column");
                    self.error(
                        line_number,
                        start,
                        format!("{name}: expected a finite number, got `{text}`"),
                    );
                    return;
                }
            }
            column += field.chars().count() + 1;
        }
        if values.len() != n {
            self.error(
                line_number,
                1,
                format!("expected {n} values as in the header, got {}", values.len()),
            );
            return;
        }
        if let Some(&last) = record.times.last() {
            if values[0] <= last {
                self.error(
                    line_number,
                    1,
                    format!(
                        "t = {} s does not follow the previous row's {last} s: times must increase",
                        values[0]
                    ),
                );
                return;
            }
        }
        record.times.push(values[0]);
        record.forces.push([values[1], values[2], values[3]]);
        if let Some(torques) = record.torques.as_mut() {
            torques.push([values[4], values[5], values[6]]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(text: &str) -> LoadRecord {
        LoadRecord::from_csv_str(text, Path::new("r.csv")).unwrap_or_else(|e| panic!("{e}"))
    }

    fn errors(text: &str) -> Vec<String> {
        match LoadRecord::from_csv_str(text, Path::new("r.csv")) {
            Ok(r) => panic!("accepted: {r:?}"),
            Err(e) => e.errors.iter().map(ToString::to_string).collect(),
        }
    }

    #[test]
    fn linear_between_rows_and_exact_at_them() {
        let r = record("t,fx,fy,fz\n0,0,10,-2\n1,4,10,2\n3,0,0,0\n");
        assert_eq!(r.at(0.0), Ok(([0.0, 10.0, -2.0], [0.0; 3])));
        assert_eq!(r.at(1.0), Ok(([4.0, 10.0, 2.0], [0.0; 3])));
        assert_eq!(r.at(0.25), Ok(([1.0, 10.0, -1.0], [0.0; 3])));
        assert_eq!(r.at(2.0), Ok(([2.0, 5.0, 1.0], [0.0; 3])));
        assert_eq!(r.at(3.0), Ok(([0.0; 3], [0.0; 3])));
    }

    #[test]
    fn the_mean_is_that_of_the_interpolation() {
        // a triangle 0 → 4 → 0 over 0..1..3 s: area 6 N s over 3 s
        let r = record("t,fx,fy,fz,tx,ty,tz\n0,0,1,0,0,0,2\n1,4,1,0,0,0,2\n3,0,1,0,0,0,2\n");
        assert_eq!(r.mean(), ([2.0, 1.0, 0.0], [0.0, 0.0, 2.0]));
    }

    #[test]
    fn torques_when_the_header_has_them() {
        let r = record("# a comment\n\nt, fx, fy, fz, tx, ty, tz\n0,0,0,0,1,2,3\n2,0,0,0,3,2,1\n");
        assert_eq!(r.at(1.0), Ok(([0.0; 3], [2.0, 2.0, 2.0])));
    }

    #[test]
    fn outside_the_record_is_an_error_unless_it_repeats() {
        let text = "t,fx,fy,fz\n1,0,0,0\n2,1,0,0\n3,0,0,0\n";
        let once = record(text);
        let e = once.at(3.5).expect_err("after the end");
        assert_eq!(
            e.to_string(),
            "r.csv: t = 3.5 s is outside the record's 1 … 3 s (a file with the line `#! repeat` \
             repeats)"
        );
        assert!(once.at(0.5).is_err());
        assert!(once.covers(1.0, 3.0).is_ok());
        assert!(once.covers(0.0, 3.0).is_err());
        let looped = record(&format!("#! repeat\n{text}"));
        // period 2 s: 3.5 s is 1.5 s, 0.5 s is 2.5 s, 7 s is 1 s
        assert_eq!(looped.at(3.5), Ok(([0.5, 0.0, 0.0], [0.0; 3])));
        assert_eq!(looped.at(0.5), Ok(([0.5, 0.0, 0.0], [0.0; 3])));
        assert_eq!(looped.at(7.0), Ok(([0.0; 3], [0.0; 3])));
        assert!(looped.covers(0.0, 1e6).is_ok());
    }

    #[test]
    fn bad_files_are_located() {
        assert_eq!(
            errors("t,fx,fy\n0,0,0\n"),
            ["r.csv:1:1: the header must be `t,fx,fy,fz` or `t,fx,fy,fz,tx,ty,tz`, got `t,fx,fy`"]
        );
        assert_eq!(
            errors("t,fx,fy,fz\n0,0,0,0\n1, 2,abc,0\n0,0,0,0\n2,0,0\n"),
            [
                "r.csv:3:6: fy: expected a finite number, got `abc`",
                "r.csv:4:1: t = 0 s does not follow the previous row's 0 s: times must increase",
                "r.csv:5:1: expected 4 values as in the header, got 3",
            ]
        );
        assert_eq!(
            errors("#! loop\nt,fx,fy,fz\n0,0,0,0\n1,0,0,inf\n"),
            [
                "r.csv:1:1: unknown directive `#! loop`; the one directive is `#! repeat`",
                "r.csv:4:7: fz: expected a finite number, got `inf`",
            ]
        );
        assert_eq!(
            errors("t,fx,fy,fz\n0,0,0,0\n"),
            ["r.csv: a record needs at least two rows, got 1"]
        );
        assert_eq!(
            errors("# only a comment\n"),
            ["r.csv: no header line `t,fx,fy,fz[,tx,ty,tz]`"]
        );
    }

    #[test]
    fn reading_stops_after_twenty_errors() {
        let text = format!("t,fx,fy,fz\n{}", "x,0,0,0\n".repeat(100));
        let e = errors(&text);
        assert_eq!(e.len(), MAX_ERRORS + 1);
        assert_eq!(e[MAX_ERRORS], "r.csv:22:1: stopping here: too many errors");
    }
}
