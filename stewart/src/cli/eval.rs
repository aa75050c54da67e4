//! `stewart eval SCENE`: one evaluation of Eq. (3) at a state given in a JSON file (or the initial
//! state at rest): accelerations, multipliers, constraint residual and joint reactions.

use std::path::PathBuf;
use std::process::ExitCode;

use serde::Serialize;

use super::{choose_model, load_scene, model_arg, print_json, CliError};
use crate::state_file::StateFile;
use runtime::model_choice::{ModelKind, SceneModels};
use runtime::reactions::{joint_reactions, JointReaction};

/// Arguments of `stewart eval`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Scene file, or the name of a scene in model-spec/scenes/ (e.g. fast-cabin).
    scene: String,
    /// State file `{"t": .., "q": [..], "qd": [..], "u": [..]}` (as `--print-state` prints and
    /// `summary.json` holds under `final_state`); every key optional (default: the initial pose at
    /// rest, zero actuator forces).
    #[arg(long, conflicts_with = "print_state")]
    state: Option<PathBuf>,
    /// Print the initial state in the `--state` format instead of evaluating.
    #[arg(long)]
    print_state: bool,
    /// Which implementation of Eq. (3): `generated` (the scene's compiled kernels), `reference`
    /// (the run-time reference assembler, dense solve) or `reference-sparse` (the reference's
    /// kernels with the generated kernels' sparse solve, done at run time); default: generated
    /// when the scene is compiled in, else reference.
    #[arg(long, value_parser = model_arg())]
    model: Option<ModelKind>,
    /// Output is always JSON; accepted for symmetry with the other commands.
    #[arg(long)]
    json: bool,
}

/// Acceleration of one body, in the body order of the scene.
#[derive(Debug, Serialize)]
struct BodyAcceleration {
    body: String,
    /// r̈ in the world frame, m/s².
    linear: [f64; 3],
}

/// What `stewart eval` prints; the key names are stable.
#[derive(Debug, Serialize)]
struct EvalReport {
    scene: String,
    model: &'static str,
    t: f64,
    /// q̈, per body `x y z e0 e1 e2 e3`.
    qdd: Vec<f64>,
    /// λ (joint rows) then λᵖ (one per body), in constraint-row order.
    lambda: Vec<f64>,
    /// max |Φ(q, t)|.
    constraint_residual: f64,
    body_accelerations: Vec<BodyAcceleration>,
    reactions: Vec<JointReaction>,
}

/// Runs `stewart eval`.
pub fn run(args: &Args) -> Result<ExitCode, CliError> {
    let scene = load_scene(&args.scene)?;
    let models = SceneModels::of(&scene);
    let (model, kind) = choose_model(&models, args.model)?;
    let layout = model.layout();
    let (n, m, k) = (
        layout.coordinates(),
        layout.constraints(),
        layout.actuators(),
    );

    if args.print_state {
        let state = StateFile {
            t: 0.0,
            q: Some(scene.initial_coordinates()),
            qd: Some(vec![0.0; n]),
            u: Some(vec![0.0; k]),
            controller: None,
        };
        print_json(&state)?;
        return Ok(ExitCode::SUCCESS);
    }

    let state = match &args.state {
        Some(path) => StateFile::load(path, n, k)?,
        None => StateFile::default(),
    };
    let q = state.q.unwrap_or_else(|| scene.initial_coordinates());
    let qd = state.qd.unwrap_or_else(|| vec![0.0; n]);
    let u = state.u.unwrap_or_else(|| vec![0.0; k]);
    let t = state.t;

    let mut forces = vec![0.0; n];
    model.applied_forces(&q, &qd, t, &u, &mut forces);
    let mut qdd = vec![0.0; n];
    let mut lambda = vec![0.0; m];
    model.accelerations(&q, &qd, t, &forces, &mut qdd, &mut lambda)?;
    let mut phi = vec![0.0; m];
    model.constraints(&q, t, &mut phi);

    let report = EvalReport {
        scene: scene.name.clone(),
        model: kind.name(),
        t,
        body_accelerations: layout
            .body_names
            .iter()
            .enumerate()
            .map(|(b, name)| BodyAcceleration {
                body: name.clone(),
                linear: [qdd[7 * b], qdd[7 * b + 1], qdd[7 * b + 2]],
            })
            .collect(),
        reactions: joint_reactions(model, &scene, &q, t, &lambda)?,
        constraint_residual: phi.iter().fold(0.0_f64, |a, v| a.max(v.abs())),
        qdd,
        lambda,
    };
    print_json(&report)?;
    Ok(ExitCode::SUCCESS)
}
