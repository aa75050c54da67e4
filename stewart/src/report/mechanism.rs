//! The report of a run on a scene without a hexapod (a pendulum, a linkage): the range of every
//! body's motion, the largest constraint residual and the energy's change, from `trajectory.csv`
//! alone, with plots of the body trajectories (`bodies.svg`) and of the diagnostics
//! (`diagnostics.svg`). The hexapod's report ([`super::RunReport`]) measures against a base and a
//! platform such a scene does not have.

use std::fmt::Write as _;
use std::path::Path;

use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::plot_style::{line_color, PALETTE};

use super::markdown::{key_value_table, seconds, sig};
use super::plots::{draw, thin, Figure, Panel, Series};
use super::trajectory::Trajectory;
use super::{dir_name, outcome_of, read_summary, store_report, write, ReportError, REPORT_FILE};
use crate::output::Outcome;

/// The motion of one body over a run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BodyMotion {
    /// Body name.
    pub body: String,
    /// Smallest centre-of-mass coordinates X, Y, Z, m.
    pub min: [f64; 3],
    /// Largest centre-of-mass coordinates X, Y, Z, m.
    pub max: [f64; 3],
    /// Largest distance of the centre of mass from its initial position, m.
    pub max_displacement: f64,
    /// Largest angle of rotation from the initial orientation, deg (0–180).
    pub max_rotation_deg: f64,
}

/// The report of a run on a scene without a hexapod; `summary.json` holds it under `report`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MechanismReport {
    /// Run name (`summary.json`'s `run`, else the output directory's name).
    pub run: String,
    /// Scene name, when `summary.json` gives it.
    pub scene: Option<String>,
    /// Number of output samples.
    pub samples: usize,
    /// First and last sample time, s.
    pub t_range: [f64; 2],
    /// How the run ended, when `summary.json` says.
    pub outcome: Option<Outcome>,
    /// Every body of the trajectory, in column order.
    pub bodies: Vec<BodyMotion>,
    /// Largest `phi_max` over the samples (max-norm of Φ).
    pub max_constraint_residual: f64,
    /// Energy at the first and the last sample, J.
    pub energy: [f64; 2],
    /// Largest `|E − E(t₀)|` over the samples, J.
    pub max_energy_change: f64,
    /// The SVG plots written beside `report.md` (file names).
    pub plots: Vec<String>,
}

/// The names of the bodies of `trajectory`, in column order: every `NAME` with the six pose
/// columns.
fn body_names(trajectory: &Trajectory) -> Vec<String> {
    trajectory
        .names()
        .iter()
        .filter_map(|n| n.strip_suffix(".x"))
        .filter(|b| trajectory.has_body(b))
        .map(str::to_string)
        .collect()
}

impl MechanismReport {
    /// Computes the report of `trajectory` (which needs `phi_max` and `energy`); `summary` is the
    /// run's `summary.json`, `run` the name to use when it gives none.
    pub fn compute(
        trajectory: &Trajectory,
        summary: Option<&Value>,
        run: &str,
    ) -> Result<Self, ReportError> {
        let mut bodies = Vec::new();
        for body in body_names(trajectory) {
            let poses = trajectory.poses(&body)?;
            let first = poses[0];
            let mut min = [f64::INFINITY; 3];
            let mut max = [f64::NEG_INFINITY; 3];
            let (mut displacement, mut rotation) = (0.0_f64, 0.0_f64);
            for pose in &poses {
                for i in 0..3 {
                    min[i] = min[i].min(pose.position[i]);
                    max[i] = max[i].max(pose.position[i]);
                }
                displacement = displacement.max((pose.position - first.position).norm());
                rotation = rotation.max((first.orientation.inverse() * pose.orientation).angle());
            }
            bodies.push(BodyMotion {
                body,
                min,
                max,
                max_displacement: displacement,
                max_rotation_deg: rotation.to_degrees(),
            });
        }
        let phi = trajectory.require("phi_max")?;
        let energy = trajectory.require("energy")?;
        let t = trajectory.time();
        let text = |key: &str| summary?.get(key)?.as_str().map(str::to_string);
        Ok(MechanismReport {
            run: text("run").unwrap_or_else(|| run.to_string()),
            scene: text("scene"),
            samples: t.len(),
            t_range: [t[0], t[t.len() - 1]],
            outcome: outcome_of(summary, Path::new("summary.json"))?,
            bodies,
            max_constraint_residual: phi.iter().fold(0.0_f64, |a, v| a.max(v.abs())),
            energy: [energy[0], energy[energy.len() - 1]],
            max_energy_change: energy
                .iter()
                .fold(0.0_f64, |a, e| a.max((e - energy[0]).abs())),
            plots: Vec::new(),
        })
    }

    /// One phrase for the console and the overview: the outcome and the largest motions.
    pub fn describe(&self) -> String {
        let outcome = self
            .outcome
            .as_ref()
            .map_or("no outcome", Outcome::describe);
        let bodies: Vec<String> = self
            .bodies
            .iter()
            .map(|b| {
                format!(
                    "{} moved {} m, turned {}°",
                    b.body,
                    sig(b.max_displacement, 3),
                    sig(b.max_rotation_deg, 3)
                )
            })
            .collect();
        format!("{outcome}; {}", bodies.join("; "))
    }
}

/// The plots of a mechanism run: per body its position and its rotation columns, then `phi_max`
/// and the energy.
fn figures(trajectory: &Trajectory, report: &MechanismReport) -> Result<Vec<Figure>, ReportError> {
    let t = trajectory.time();
    let line = |label: &str, values: &[f64], scale: f64, k: usize| Series {
        label: label.to_string(),
        points: thin(t, values, scale),
        color: line_color(k),
        dashed: false,
    };
    let mut panels = Vec::new();
    for b in &report.bodies {
        let name = &b.body;
        let mut position = Vec::new();
        let mut rotation = Vec::new();
        for (k, c) in ["x", "y", "z"].iter().enumerate() {
            position.push(line(c, trajectory.require(&format!("{name}.{c}"))?, 1.0, k));
            let r = format!("r{c}");
            let values = trajectory.require(&format!("{name}.{r}"))?;
            rotation.push(line(&r, values, 1f64.to_degrees(), k));
        }
        panels.push(Panel {
            title: format!("{name}: centre of mass"),
            y_label: "position (m)".to_string(),
            series: position,
        });
        panels.push(Panel {
            title: format!("{name}: rotation vector"),
            y_label: "rotation (deg)".to_string(),
            series: rotation,
        });
    }
    let mut figures = Vec::new();
    if !panels.is_empty() {
        figures.push(Figure {
            file: "bodies.svg",
            title: "Body trajectories (world frame)".to_string(),
            columns: 2,
            panels,
        });
    }
    let single = |title: &str, y_label: &str, column: &str| -> Result<Panel, ReportError> {
        Ok(Panel {
            title: title.to_string(),
            y_label: y_label.to_string(),
            series: vec![Series {
                label: column.to_string(),
                points: thin(t, trajectory.require(column)?, 1.0),
                color: PALETTE[0],
                dashed: false,
            }],
        })
    };
    figures.push(Figure {
        file: "diagnostics.svg",
        title: "Constraint residual and energy".to_string(),
        columns: 1,
        panels: vec![
            single("max-norm of Φ", "|Φ|max", "phi_max")?,
            single("energy", "E (J)", "energy")?,
        ],
    });
    Ok(figures)
}

/// The markdown of `report`, with the settings and diagnostics of `summary`.
fn markdown(report: &MechanismReport, summary: Option<&Value>) -> String {
    let mut out = String::new();
    let scene = report.scene.as_deref().unwrap_or("a scene");
    let _ = writeln!(out, "# Run {} of {scene}\n", report.run);
    let outcome = report
        .outcome
        .as_ref()
        .map_or("not recorded", Outcome::describe);
    let _ = writeln!(
        out,
        "{} samples from t = {} s to {} s; outcome: {outcome}.\n",
        report.samples,
        seconds(report.t_range[0]),
        seconds(report.t_range[1])
    );
    let _ = writeln!(out, "## Bodies (trajectory.csv)\n");
    let _ = writeln!(
        out,
        "| body | X (m) | Y (m) | Z (m) | largest displacement (m) | largest rotation (deg) |\n\
         |---|---|---|---|---:|---:|"
    );
    for b in &report.bodies {
        let range = |i: usize| format!("{} … {}", sig(b.min[i], 4), sig(b.max[i], 4));
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {} | {} |",
            b.body,
            range(0),
            range(1),
            range(2),
            sig(b.max_displacement, 4),
            sig(b.max_rotation_deg, 4)
        );
    }
    let _ = writeln!(out, "\n## Constraints and energy (trajectory.csv)\n");
    let _ = writeln!(
        out,
        "Largest max-norm of Φ over the samples: {}. Energy {} J at the start, {} J at the end; \
         largest change {} J.\n",
        sig(report.max_constraint_residual, 3),
        sig(report.energy[0], 6),
        sig(report.energy[1], 6),
        sig(report.max_energy_change, 3)
    );
    if !report.plots.is_empty() {
        let _ = writeln!(out, "## Plots\n");
        for file in &report.plots {
            let caption = match file.as_str() {
                "bodies.svg" => "body positions and rotation vectors",
                _ => "constraint residual and energy",
            };
            let _ = writeln!(out, "![{caption}]({file})\n");
        }
    }
    if let Some(summary) = summary {
        let _ = writeln!(out, "## Settings and diagnostics (summary.json)\n");
        key_value_table(&mut out, "setting", summary.get("settings"));
        key_value_table(&mut out, "diagnostic", summary.get("diagnostics"));
    }
    out
}

/// Reports on the mechanism run in `dir` as [`super::write_run_report`] does on a hexapod's:
/// reads `dir/trajectory.csv` (and `dir/summary.json`), writes the plots and `dir/report.md`,
/// stores the report under `report` in `dir/summary.json` and returns it.
pub fn write_mechanism_report(dir: &Path) -> Result<MechanismReport, ReportError> {
    let trajectory = Trajectory::load(&dir.join("trajectory.csv"))?;
    let summary_path = dir.join("summary.json");
    let summary = read_summary(&summary_path)?;
    let mut report = MechanismReport::compute(&trajectory, summary.as_ref(), &dir_name(dir))?;
    for figure in figures(&trajectory, &report)? {
        draw(&dir.join(figure.file), &figure)?;
        report.plots.push(figure.file.to_string());
    }
    write(&dir.join(REPORT_FILE), markdown(&report, summary.as_ref()))?;
    store_report(&summary_path, summary, &report)?;
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A body turning at 1 rad/s about z for 2 s on a circle of radius 1 m.
    fn turning() -> Trajectory {
        let t: Vec<f64> = (0..=20).map(|k| 0.1 * k as f64).collect();
        let column = |f: &dyn Fn(f64) -> f64| t.iter().map(|&t| f(t)).collect::<Vec<f64>>();
        Trajectory::from_columns(
            "mem",
            vec![
                ("t".into(), t.clone()),
                ("arm.x".into(), column(&|t| t.cos())),
                ("arm.y".into(), column(&|t| t.sin())),
                ("arm.z".into(), column(&|_| 0.0)),
                ("arm.rx".into(), column(&|_| 0.0)),
                ("arm.ry".into(), column(&|_| 0.0)),
                ("arm.rz".into(), column(&|t| t)),
                ("phi_max".into(), column(&|t| 1e-12 * t)),
                ("energy".into(), column(&|t| 5.0 - 0.1 * t)),
            ],
        )
        .expect("valid")
    }

    #[test]
    fn the_motion_of_every_body_is_measured() {
        let report = MechanismReport::compute(&turning(), None, "spin").expect("report");
        assert_eq!(report.run, "spin");
        assert_eq!(report.bodies.len(), 1);
        let arm = &report.bodies[0];
        assert_eq!(arm.body, "arm");
        assert!((arm.max[0] - 1.0).abs() < 1e-15 && (arm.min[0] - 2f64.cos()).abs() < 1e-15);
        // the chord of the largest angle turned, 2 rad
        assert!((arm.max_displacement - 2.0 * 1f64.sin()).abs() < 1e-12);
        assert!((arm.max_rotation_deg - 2f64.to_degrees()).abs() < 1e-9);
        assert!((report.max_constraint_residual - 2e-12).abs() < 1e-24);
        assert_eq!(report.energy, [5.0, 4.8]);
        assert!((report.max_energy_change - 0.2).abs() < 1e-12);
    }

    #[test]
    fn a_mechanism_run_gets_its_plots_and_report() {
        let dir = std::env::temp_dir().join(format!("mechanism-report-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        std::fs::write(dir.join("trajectory.csv"), turning().to_csv()).expect("csv");
        let report = write_mechanism_report(&dir).expect("report");
        assert_eq!(report.plots, ["bodies.svg", "diagnostics.svg"]);
        let markdown = std::fs::read_to_string(dir.join(REPORT_FILE)).expect("report.md");
        assert!(markdown.contains("| arm |"), "{markdown}");
        assert!(markdown.contains("![body positions"), "{markdown}");
        let summary = read_summary(&dir.join("summary.json"))
            .expect("valid")
            .expect("written");
        assert_eq!(summary["report"]["bodies"][0]["body"], "arm");
        std::fs::remove_dir_all(&dir).expect("clean up");
    }
}
