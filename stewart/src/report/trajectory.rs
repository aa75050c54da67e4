//! A run's output samples as named columns: read from `trajectory.csv` (by column name, so the
//! report does not depend on the column order) or built in memory.

use std::fmt::Write as _;
use std::path::Path;

use nalgebra::{Rotation3, Vector3};

use super::ReportError;

/// Output samples of a run: a time column `t` (s) and further named columns of equal length, all
/// finite. Column names follow `stewart run`'s CSV: `BODY.x BODY.y BODY.z` (m), `BODY.rx BODY.ry
/// BODY.rz` (a rotation vector of `A(t)`, rad, unwrapped or not), `LEG.length` (m), `LEG.rate` (m/s), `LEG.force` (N),
/// `wind.x wind.y wind.z` (N), `SPRING.tension` (N), `ACTUATOR.force` (N), `phi_max`, `energy`.
#[derive(Clone, Debug, PartialEq)]
pub struct Trajectory {
    /// Where the samples came from (a file path, or a name for one built in memory); used in errors.
    source: String,
    names: Vec<String>,
    columns: Vec<Vec<f64>>,
}

/// The pose of one body at one sample: centre of mass (m) and orientation matrix `A`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodyPose {
    /// Position of the centre of mass, m.
    pub position: Vector3<f64>,
    /// Orientation `A` (body to world).
    pub orientation: Rotation3<f64>,
}

impl Trajectory {
    /// Builds a trajectory from named columns; `source` names it in errors. Needs a column `t`, at
    /// least one sample, unique names, equal lengths and finite values.
    pub fn from_columns(
        source: impl Into<String>,
        columns: Vec<(String, Vec<f64>)>,
    ) -> Result<Self, ReportError> {
        let source = source.into();
        let invalid = |message: String| ReportError::Trajectory {
            file: source.clone(),
            message,
        };
        let (names, columns): (Vec<String>, Vec<Vec<f64>>) = columns.into_iter().unzip();
        for (i, name) in names.iter().enumerate() {
            if names[..i].contains(name) {
                return Err(invalid(format!("column {name:?} appears twice")));
            }
        }
        let t = names
            .iter()
            .position(|n| n == "t")
            .ok_or_else(|| invalid("no column \"t\"".to_string()))?;
        let samples = columns[t].len();
        if samples == 0 {
            return Err(invalid("no samples".to_string()));
        }
        for (name, column) in names.iter().zip(&columns) {
            if column.len() != samples {
                return Err(invalid(format!(
                    "column {name:?} has {} values, \"t\" has {samples}",
                    column.len()
                )));
            }
            if let Some(k) = column.iter().position(|v| !v.is_finite()) {
                return Err(invalid(format!(
                    "column {name:?}, sample {k}: value {} is not finite",
                    column[k]
                )));
            }
        }
        Ok(Trajectory {
            source,
            names,
            columns,
        })
    }

    /// Reads a trajectory CSV: a header line of column names, then one line of numbers per sample.
    /// Errors name the file, the line, the character column and the column's name.
    pub fn load(path: &Path) -> Result<Self, ReportError> {
        let text = std::fs::read_to_string(path).map_err(|source| ReportError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse(&path.display().to_string(), &text)
    }

    /// Parses the text of a trajectory CSV; `source` names it in errors (usually the file path).
    pub fn parse(source: &str, text: &str) -> Result<Self, ReportError> {
        let error = |line: usize, column: usize, message: String| ReportError::Csv {
            file: source.to_string(),
            line,
            column,
            message,
        };
        let mut lines = text.lines().enumerate();
        let (_, header) = lines
            .next()
            .ok_or_else(|| error(1, 1, "empty file: no header line".to_string()))?;
        let names: Vec<String> = header.split(',').map(|n| n.trim().to_string()).collect();
        let mut columns: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
        for (index, line) in lines {
            let line_number = index + 1;
            if line.trim().is_empty() {
                continue;
            }
            let mut start = 0;
            let mut fields = 0;
            for (k, field) in line.split(',').enumerate() {
                let at = start + 1;
                start += field.len() + 1;
                fields += 1;
                let Some(name) = names.get(k) else {
                    continue;
                };
                let value: f64 = field.trim().parse().map_err(|_| {
                    error(
                        line_number,
                        at,
                        format!("column {name:?}: {:?} is not a number", field.trim()),
                    )
                })?;
                if !value.is_finite() {
                    return Err(error(
                        line_number,
                        at,
                        format!("column {name:?}: {value} is not finite"),
                    ));
                }
                columns[k].push(value);
            }
            if fields != names.len() {
                return Err(error(
                    line_number,
                    line.len().min(start.saturating_sub(1)) + 1,
                    format!("{fields} fields, the header has {}", names.len()),
                ));
            }
        }
        Self::from_columns(source, names.into_iter().zip(columns).collect())
    }

    /// The CSV text of this trajectory (header, then one line per sample; shortest round-trip numbers).
    pub fn to_csv(&self) -> String {
        let mut text = self.names.join(",");
        text.push('\n');
        for k in 0..self.len() {
            for (i, column) in self.columns.iter().enumerate() {
                let separator = if i == 0 { "" } else { "," };
                let _ = write!(text, "{separator}{:?}", column[k]);
            }
            text.push('\n');
        }
        text
    }

    /// Where the samples came from.
    pub fn source(&self) -> &str {
        &self.source
    }

    /// Column names in file order.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// Number of samples (at least 1).
    pub fn len(&self) -> usize {
        self.columns[0].len()
    }

    /// Always false: a trajectory has at least one sample.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The column called `name`, if present.
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        let i = self.names.iter().position(|n| n == name)?;
        Some(&self.columns[i])
    }

    /// The column called `name`, or an error naming the trajectory and the column.
    pub fn require(&self, name: &str) -> Result<&[f64], ReportError> {
        self.column(name).ok_or_else(|| ReportError::Trajectory {
            file: self.source.clone(),
            message: format!("no column {name:?}"),
        })
    }

    /// Sample times, s.
    pub fn time(&self) -> &[f64] {
        // `from_columns` guarantees the column
        self.column("t").unwrap_or(&[])
    }

    /// Whether the trajectory has the six pose columns of `body`.
    pub fn has_body(&self, body: &str) -> bool {
        POSE_COMPONENTS
            .iter()
            .all(|c| self.column(&format!("{body}.{c}")).is_some())
    }

    /// The poses of `body` at every sample (`A` rebuilt from the stored rotation vector).
    pub fn poses(&self, body: &str) -> Result<Vec<BodyPose>, ReportError> {
        let mut pose_columns = Vec::with_capacity(6);
        for c in POSE_COMPONENTS {
            pose_columns.push(self.require(&format!("{body}.{c}"))?);
        }
        Ok((0..self.len())
            .map(|k| {
                let v = |i: usize| pose_columns[i][k];
                BodyPose {
                    position: Vector3::new(v(0), v(1), v(2)),
                    orientation: Rotation3::new(Vector3::new(v(3), v(4), v(5))),
                }
            })
            .collect())
    }

    /// Names of the legs, in column order: every `NAME` with `NAME.length`, `NAME.rate` and
    /// `NAME.force` columns.
    pub fn legs(&self) -> Vec<String> {
        self.names
            .iter()
            .filter_map(|n| n.strip_suffix(".length"))
            .filter(|leg| {
                self.column(&format!("{leg}.rate")).is_some()
                    && self.column(&format!("{leg}.force")).is_some()
            })
            .map(str::to_string)
            .collect()
    }

    /// The wind force columns `wind.x wind.y wind.z` (N), when all three are present.
    pub fn wind(&self) -> Option<[&[f64]; 3]> {
        Some([
            self.column("wind.x")?,
            self.column("wind.y")?,
            self.column("wind.z")?,
        ])
    }
}

/// Suffixes of a body's pose columns: position (m), then rotation vector (rad).
const POSE_COMPONENTS: [&str; 6] = ["x", "y", "z", "rx", "ry", "rz"];

#[cfg(test)]
mod tests {
    use super::*;

    fn parse_error(text: &str) -> String {
        match Trajectory::parse("run/trajectory.csv", text) {
            Ok(_) => panic!("parsed {text:?}"),
            Err(e) => e.to_string(),
        }
    }

    #[test]
    fn reads_columns_by_name_in_any_order() {
        let t = Trajectory::parse("x.csv", "a,t\n1.5,0\n2.5,0.02\n").expect("valid");
        assert_eq!(t.time(), &[0.0, 0.02]);
        assert_eq!(t.column("a"), Some(&[1.5, 2.5][..]));
        assert_eq!(t.column("b"), None);
        let back = Trajectory::parse("x.csv", &t.to_csv()).expect("round trip");
        assert_eq!(back, t);
    }

    #[test]
    fn malformed_csv_gives_located_errors() {
        let e = parse_error("t,base.x\n0,1\n0.02,abc\n");
        assert_eq!(
            e,
            "run/trajectory.csv:3:6: column \"base.x\": \"abc\" is not a number"
        );
        let e = parse_error("t,base.x\n0,1\n0.02\n");
        assert!(e.starts_with("run/trajectory.csv:3:"), "{e}");
        assert!(e.contains("1 fields, the header has 2"), "{e}");
        let e = parse_error("t,base.x\n0,1,2\n");
        assert!(e.contains("3 fields"), "{e}");
        let e = parse_error("t,base.x\n0,NaN\n");
        assert_eq!(
            e,
            "run/trajectory.csv:2:3: column \"base.x\": NaN is not finite"
        );
        let e = parse_error("t,base.x\n0,inf\n");
        assert!(e.contains("inf is not finite"), "{e}");
        let e = parse_error("");
        assert!(e.starts_with("run/trajectory.csv:1:1: empty file"), "{e}");
        let e = parse_error("time,x\n0,1\n");
        assert!(e.contains("no column \"t\""), "{e}");
        let e = parse_error("t,x,x\n0,1,2\n");
        assert!(e.contains("appears twice"), "{e}");
        let e = parse_error("t,x\n");
        assert!(e.contains("no samples"), "{e}");
    }

    #[test]
    fn in_memory_columns_are_checked() {
        let unequal =
            Trajectory::from_columns("mem", vec![("t".into(), vec![0.0]), ("x".into(), vec![])]);
        assert!(unequal.is_err());
        let infinite = Trajectory::from_columns(
            "mem",
            vec![("t".into(), vec![0.0]), ("x".into(), vec![f64::INFINITY])],
        );
        let message = infinite.expect_err("not finite").to_string();
        assert!(
            message.starts_with("mem: column \"x\", sample 0"),
            "{message}"
        );
    }

    #[test]
    fn poses_rebuild_the_orientation_from_the_rotation_vector() {
        let angle = 0.3_f64;
        let csv = format!("t,b.x,b.y,b.z,b.rx,b.ry,b.rz\n0,1,2,3,{angle},0,0\n");
        let t = Trajectory::parse("x.csv", &csv).expect("valid");
        assert!(t.has_body("b"));
        assert!(!t.has_body("c"));
        let pose = t.poses("b").expect("pose columns")[0];
        assert_eq!(pose.position, Vector3::new(1.0, 2.0, 3.0));
        let y = pose.orientation * Vector3::y();
        // a rotation about x turns y towards z
        assert!((y - Vector3::new(0.0, angle.cos(), angle.sin())).norm() < 1e-15);
        let e = t.poses("c").expect_err("no body c").to_string();
        assert_eq!(e, "x.csv: no column \"c.x\"");
    }
}
