//! `stewart check SCENE`: is the scene valid, what are its sizes, is its constraint set of full rank
//! at the initial pose, and which actuator forces hold it at rest there.

use std::process::ExitCode;

use nalgebra::DMatrix;
use serde::Serialize;

use super::{load_scene, print_json, print_text, CliError};
use runtime::model::Model;
use runtime::model_choice::SceneModels;
use runtime::statics::static_actuator_forces;

/// Arguments of `stewart check`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Scene file, or the name of a scene in model-spec/scenes/ (e.g. fast-cabin).
    scene: String,
    /// Print machine-readable JSON instead of the table.
    #[arg(long)]
    json: bool,
}

/// What `stewart check --json` prints; the key names are stable.
#[derive(Debug, Serialize)]
struct CheckReport {
    scene: String,
    bodies: usize,
    coordinates: usize,
    /// All constraint rows: joint equations plus one normalization per body (the redundant rows
    /// left out).
    constraints: usize,
    joint_constraints: usize,
    /// The joint rows left out of Φ because they depend on the others at the initial pose
    /// (`JOINT.sph.z`, `JOINT.dot1.2`, …; empty for most scenes).
    redundant_rows: Vec<String>,
    dof: usize,
    /// Numerical rank of Φ_q at the initial pose (singular values above `rank_tolerance`).
    rank: usize,
    rank_tolerance: f64,
    smallest_singular_value: f64,
    /// max |Φ| at the initial pose.
    constraint_residual: f64,
    /// Actuator forces (N, spec order) that hold the scene at rest in its initial pose.
    static_forces: Vec<f64>,
    actuator_names: Vec<String>,
    /// Largest acceleration left with the static forces applied (m/s², rad/s²).
    static_residual: f64,
}

/// Runs `stewart check`.
pub fn run(args: &Args) -> Result<ExitCode, CliError> {
    let scene = load_scene(&args.scene)?;
    // the reference assembler, independent of the generated kernels it checks the scene for
    let models = SceneModels::of(&scene);
    let model = models.reference();
    let layout = model.layout();
    let q = scene.initial_coordinates();

    let mut phi = vec![0.0; layout.constraints()];
    model.constraints(&q, 0.0, &mut phi);
    let constraint_residual = phi.iter().fold(0.0_f64, |m, v| m.max(v.abs()));

    let (rank, rank_tolerance, smallest_singular_value) = rank_of(&model.jacobian_dense(&q, 0.0));
    let statics = static_actuator_forces(model, &q, 0.0)?;

    let report = CheckReport {
        scene: scene.name.clone(),
        bodies: layout.bodies(),
        coordinates: layout.coordinates(),
        constraints: layout.constraints(),
        joint_constraints: layout.joint_constraints(),
        redundant_rows: scene.redundant_row_names(),
        dof: scene.degrees_of_freedom(),
        rank,
        rank_tolerance,
        smallest_singular_value,
        constraint_residual,
        static_forces: statics.forces,
        actuator_names: layout.actuator_names.clone(),
        static_residual: statics.residual,
    };
    if args.json {
        print_json(&report)?;
    } else {
        print_text(&table(&report))?;
    }
    Ok(ExitCode::SUCCESS)
}

/// Numerical rank with the usual tolerance `max(m, n) · ε · σ_max`, that tolerance, and the smallest
/// of the `min(m, n)` singular values.
fn rank_of(jacobian: &DMatrix<f64>) -> (usize, f64, f64) {
    let sv = jacobian.clone().singular_values();
    let largest = sv.max();
    let tolerance = jacobian.nrows().max(jacobian.ncols()) as f64 * f64::EPSILON * largest;
    let rank = sv.iter().filter(|&&s| s > tolerance).count();
    (rank, tolerance, sv.min())
}

/// The human-readable form of the report.
fn table(r: &CheckReport) -> String {
    let mut s = format!(
        "scene {}\n  bodies             {}\n  coordinates        {}\n  \
         constraints        {} ({} joint + {} normalization)\n  degrees of freedom {}\n  \
         rank of Φ_q        {} (smallest singular value {:.3e})\n  \
         residual           {:.3e} (max |Φ| at the initial pose)\n",
        r.scene,
        r.bodies,
        r.coordinates,
        r.constraints,
        r.joint_constraints,
        r.constraints - r.joint_constraints,
        r.dof,
        r.rank,
        r.smallest_singular_value,
        r.constraint_residual,
    );
    if !r.redundant_rows.is_empty() {
        s.push_str(&format!(
            "note: {} redundant joint rows left out of Φ (they depend on the others at the initial \
             pose; both models solve without them, and the reactions they would carry are \
             reported by the rows kept): {}\n",
            r.redundant_rows.len(),
            r.redundant_rows.join(", ")
        ));
    }
    if r.static_forces.is_empty() {
        s.push_str("  no actuators\n");
        return s;
    }
    s.push_str("static actuator forces (N) holding the initial pose at rest:\n");
    for (name, force) in r.actuator_names.iter().zip(&r.static_forces) {
        s.push_str(&format!("  {name:<10} {force:>14.3}\n"));
    }
    s.push_str(&format!(
        "  remaining acceleration {:.3e} (largest, m/s² or rad/s²)\n",
        r.static_residual
    ));
    s
}
