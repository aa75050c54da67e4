//! The scene: a mechanism and its run-time settings together, as every other crate reads it — the
//! counts of coordinates and constraints, the names of coordinates and constraint rows, the initial
//! coordinates and the lookup of runs.
//!
//! Uses [`crate::mechanism`] and [`crate::settings`]; parsing ([`crate::raw`], `resolve`) and
//! validation ([`crate::validate`]) build on it.

use crate::mechanism::{Actuator, Body, Hexapod, Joint, Load, Spring};
use crate::settings::{Run, Settings};
use nalgebra::Vector3;

/// A validated, fully resolved scene.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    /// Scene name (file stem unless the file says otherwise), e.g. `fast-cabin`.
    pub name: String,
    /// Gravity acceleration, world frame, m/s².
    pub gravity: Vector3<f64>,
    /// Moving bodies in coordinate order.
    pub bodies: Vec<Body>,
    /// Joints in constraint-row order.
    pub joints: Vec<Joint>,
    /// Spring-dampers and cables.
    pub springs: Vec<Spring>,
    /// Actuators, in the order of the actuator-force vector `u`.
    pub actuators: Vec<Actuator>,
    /// Constant applied loads.
    pub loads: Vec<Load>,
    /// Present when the scene was written with a `hexapod` section.
    pub hexapod: Option<Hexapod>,
    /// The scene's run-time settings (runs, wind, controller): what the runtime reads beyond the
    /// mechanism.
    pub settings: Settings,
}

/// A run asked for by a name the scene does not have.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("scene {scene} has no run {run:?} (runs: {})", known.join(", "))]
pub struct UnknownRun {
    /// The scene's name.
    pub scene: String,
    /// The name asked for.
    pub run: String,
    /// The scene's runs, in file order.
    pub known: Vec<String>,
}

impl Scene {
    /// The run called `name`.
    pub fn run(&self, name: &str) -> Result<&Run, UnknownRun> {
        let runs = &self.settings.runs;
        runs.iter()
            .find(|r| r.name == name)
            .ok_or_else(|| UnknownRun {
                scene: self.name.clone(),
                run: name.to_string(),
                known: runs.iter().map(|r| r.name.clone()).collect(),
            })
    }

    /// The runs a command runs when none is named: those marked `default = true`, else the first
    /// one listed (none when the scene has no runs).
    pub fn default_runs(&self) -> Vec<&Run> {
        let runs = &self.settings.runs;
        let defaults: Vec<_> = runs.iter().filter(|r| r.default).collect();
        if defaults.is_empty() {
            runs.first().into_iter().collect()
        } else {
            defaults
        }
    }

    /// The runs `stewart bench --runs` times when none is named: those marked `bench = true`, else
    /// the default runs.
    pub fn bench_runs(&self) -> Vec<&Run> {
        let marked: Vec<_> = self.settings.runs.iter().filter(|r| r.bench).collect();
        if marked.is_empty() {
            self.default_runs()
        } else {
            marked
        }
    }

    /// Number of generalized coordinates (7 per moving body).
    pub fn coordinates(&self) -> usize {
        7 * self.bodies.len()
    }

    /// Number of joint equations (rows of Φ before the normalizations; redundant rows are not
    /// rows of Φ).
    pub fn joint_equations(&self) -> usize {
        self.joints.iter().map(Joint::equations).sum()
    }

    /// Number of constraint equations: joint equations then one Euler-parameter normalization per body.
    pub fn constraint_equations(&self) -> usize {
        self.joint_equations() + self.bodies.len()
    }

    /// Degrees of freedom for a constraint set of full rank.
    pub fn degrees_of_freedom(&self) -> usize {
        self.coordinates()
            .saturating_sub(self.constraint_equations())
    }

    /// Names of the coordinates, `base.x`, `base.e0`, …
    pub fn coordinate_names(&self) -> Vec<String> {
        const AXES: [&str; 7] = ["x", "y", "z", "e0", "e1", "e2", "e3"];
        self.bodies
            .iter()
            .flat_map(|b| AXES.iter().map(move |a| format!("{}.{a}", b.name)))
            .collect()
    }

    /// Names of the constraint rows in row order: `U1.sph.x`, `U1.dot1`, …, then `base.norm`, …
    /// (see [`Joint::written_row_names`]).
    pub fn constraint_names(&self) -> Vec<String> {
        let mut names: Vec<String> = self.joints.iter().flat_map(Joint::row_names).collect();
        names.extend(self.bodies.iter().map(|b| format!("{}.norm", b.name)));
        names
    }

    /// Names of the written joint rows left out of Φ as redundant ([`Joint::redundant`]), in
    /// joint order.
    pub fn redundant_row_names(&self) -> Vec<String> {
        self.joints
            .iter()
            .flat_map(|joint| {
                let names = joint.written_row_names();
                joint.redundant.iter().map(move |&row| names[row].clone())
            })
            .collect()
    }

    /// The initial generalized coordinates `q0` (per body `x y z e0 e1 e2 e3`).
    pub fn initial_coordinates(&self) -> Vec<f64> {
        self.bodies
            .iter()
            .flat_map(|b| b.position.iter().chain(b.orientation.iter()).copied())
            .collect()
    }

    /// Index of the body called `name`.
    pub fn body_index(&self, name: &str) -> Option<usize> {
        self.bodies.iter().position(|b| b.name == name)
    }
}
