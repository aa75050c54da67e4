//! `stewart trim SCENE`: an operating point that is really an equilibrium, written back as a scene.
//!
//! Two trims of [`runtime::linear::trim`], both at rest under gravity, the scene's loads and the
//! run's constant loads (its own and, for a run with wind, the wind's mean force at its body's
//! centre of mass); the equations are the zero acceleration of every body (per body the
//! centre-of-mass acceleration and the body-frame angular acceleration):
//!
//! - **pose trim** (the default; a scene with a hexapod): the unknowns are the independent
//!   coordinates (the base's and the platform's pose, the lower legs' spins) and the actuator
//!   forces; six more equations hold the platform at its ideal pose (the scene's initial pose).
//!   The base settles where its cables hold it with the platform's weight and the loads; the legs
//!   are assembled between the two. The trimmed scene has the new initial pose of every body
//!   listed in `[[bodies]]` (`position`, and the orientation as unit `euler` parameters); the
//!   `[hexapod]` section assembles the legs between them again. A run with a `step` is refused:
//!   its ideal pose is not the initial one.
//! - **pretension trim** (`--pretension`, for a swapped geometry): the pose is kept; the unknowns
//!   are every spring's rest length and the actuator forces, and since more rest lengths than
//!   equations are free, the tension changes are the least in the relative sense
//!   (`Σ (Δtⱼ / tⱼ)²` smallest about the scene's own tensions at that pose; slack cables and
//!   springs without stiffness keep their rest lengths). The trimmed scene has the new
//!   `rest_length` of every `[[springs]]` entry; its `held` runs (static actuator forces at the
//!   initial pose) then start at rest.
//!
//! The trimmed scene is the input file edited in place (`toml_edit`): its comments, layout, name
//! and every other number are kept, a header line says which trim wrote it, and the new numbers
//! are written in the shortest form that reads back as the same `f64` (Euler parameters as a unit
//! vector that the reader's normalization leaves unchanged). `stewart check` on the trimmed scene
//! reports the acceleration that remains with its static actuator forces.

use std::path::PathBuf;
use std::process::ExitCode;

use model_spec::settings::Run;
use model_spec::Scene;
use nalgebra::Vector4;
use serde::Serialize;

use super::{io_error, print_json, print_text, CliError};
use runtime::linear::trim::{default_run, pose_trim, pretension_trim, rest_residual, steady_loads};
use runtime::model::Model;
use runtime::model_choice::SceneModels;
use runtime::state::{body_parameters, body_position};
use runtime::statics::static_actuator_forces;

/// Arguments of `stewart trim`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Scene file, or the name of a scene in model-spec/scenes/ (e.g. fast-cabin-wide).
    scene: String,
    /// The run whose constant loads (and the wind's mean force) the equilibrium is under
    /// (default: the scene's first default run).
    #[arg(long)]
    run: Option<String>,
    /// Keep the pose and change the springs' rest lengths (default: keep the parameters and find
    /// the pose).
    #[arg(long)]
    pretension: bool,
    /// Write the trimmed scene to this TOML file.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print machine-readable JSON instead of the summary.
    #[arg(long)]
    json: bool,
}

/// What `stewart trim --json` prints; the key names are stable.
#[derive(Debug, Serialize)]
struct TrimReport {
    scene: String,
    run: String,
    /// `pose` or `pretension`.
    trim: &'static str,
    /// Largest acceleration at the scene's initial pose with its static actuator forces under the
    /// run's constant loads (m/s², rad/s²).
    residual_before: f64,
    /// Largest acceleration left at the trimmed point.
    residual: f64,
    /// Actuator forces that hold it, N.
    actuator_names: Vec<String>,
    actuator_forces: Vec<f64>,
    /// Pose trim: the new initial pose of each listed body.
    bodies: Vec<BodyPose>,
    /// Pretension trim: the springs' rest lengths and tensions before and after.
    springs: Vec<SpringTrim>,
    /// The trimmed scene's file, when written.
    out: Option<PathBuf>,
}

/// A body's trimmed initial pose.
#[derive(Debug, Serialize)]
struct BodyPose {
    name: String,
    /// Centre of mass, m.
    position: [f64; 3],
    /// Unit Euler parameters.
    euler: [f64; 4],
}

/// A spring's trimmed rest length.
#[derive(Debug, Serialize)]
struct SpringTrim {
    name: String,
    rest_length_before: f64,
    rest_length: f64,
    /// N, at the kept pose.
    tension_before: f64,
    tension: f64,
}

/// Runs `stewart trim`.
pub fn run(args: &Args) -> Result<ExitCode, CliError> {
    let path = model_spec::find_scene(&args.scene)?;
    let scene = Scene::load(&path)?;
    let run = match &args.run {
        Some(name) => scene.run(name)?.clone(),
        None => default_run(&scene),
    };
    let models = SceneModels::of(&scene);
    let model = models.reference();
    let trimmed = if args.pretension {
        pretension(model, &scene, &run)?
    } else {
        pose(model, &scene, &run)?
    };
    let report = TrimReport {
        scene: scene.name.clone(),
        run: run.name.clone(),
        trim: if args.pretension {
            "pretension"
        } else {
            "pose"
        },
        residual_before: residual_before(model, &scene, &run)?,
        residual: trimmed.residual,
        actuator_names: model.layout().actuator_names.clone(),
        actuator_forces: trimmed.u,
        bodies: trimmed.bodies,
        springs: trimmed.springs,
        out: args.out.clone(),
    };
    if let Some(out) = &args.out {
        let source = std::fs::read_to_string(&path).map_err(io_error(&path))?;
        let text = trimmed_scene(&source, &report)
            .map_err(|e| CliError::Input(format!("{}: {e}", path.display())))?;
        if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(io_error(dir))?;
        }
        std::fs::write(out, text).map_err(io_error(out))?;
    }
    if args.json {
        print_json(&report)?;
    } else {
        print_text(&summary(&report))?;
    }
    Ok(ExitCode::SUCCESS)
}

/// The largest acceleration at `scene`'s initial pose with its static actuator forces, under the
/// run's constant loads: how far the scene is from the trim's equilibrium before it.
fn residual_before(model: &dyn Model, scene: &Scene, run: &Run) -> Result<f64, CliError> {
    let q = scene.initial_coordinates();
    let u = static_actuator_forces(model, &q, 0.0)?.forces;
    Ok(rest_residual(model, &q, &u, &steady_loads(run))?)
}

/// What a trim found: the largest acceleration left, the actuator forces and the new numbers.
struct Trimmed {
    residual: f64,
    u: Vec<f64>,
    bodies: Vec<BodyPose>,
    springs: Vec<SpringTrim>,
}

/// The pose trim (module documentation).
fn pose(model: &dyn Model, scene: &Scene, run: &Run) -> Result<Trimmed, CliError> {
    if run.step.norm() > 0.0 {
        return Err(CliError::Input(format!(
            "run {} steps the platform's ideal pose: trim for a run without a step",
            run.name
        )));
    }
    let point = pose_trim(model, scene, run)?;
    let bodies = scene
        .bodies
        .iter()
        .enumerate()
        .take(listed_bodies(scene))
        .map(|(k, body)| BodyPose {
            name: body.name.clone(),
            position: body_position(&point.q, k).into(),
            euler: stored_euler(&body_parameters(&point.q, k)),
        })
        .collect();
    Ok(Trimmed {
        residual: point.residual,
        u: point.u,
        bodies,
        springs: Vec::new(),
    })
}

/// The pretension trim (module documentation).
fn pretension(model: &dyn Model, scene: &Scene, run: &Run) -> Result<Trimmed, CliError> {
    let trim = pretension_trim(model, scene, run)?;
    let springs = scene
        .springs
        .iter()
        .enumerate()
        .map(|(j, s)| SpringTrim {
            name: s.name.clone(),
            rest_length_before: s.rest_length,
            rest_length: trim.rest_lengths[j],
            tension_before: trim.tensions_before[j],
            tension: trim.tensions[j],
        })
        .collect();
    Ok(Trimmed {
        residual: trim.residual,
        u: trim.u,
        bodies: Vec::new(),
        springs,
    })
}

/// How many of `scene`'s bodies its file lists in `[[bodies]]`: all but the hexapod's leg parts,
/// which follow them.
fn listed_bodies(scene: &Scene) -> usize {
    let legs = scene.hexapod.as_ref().map_or(0, |h| 2 * h.legs.len());
    scene.bodies.len() - legs
}

/// Unit Euler parameters along `p` that the scene reader's normalization (`p / |p|`) leaves
/// bit for bit unchanged, so that the file reads back as the same numbers: `p / |p|` itself, or
/// the nearest such vector within one unit in the last place of each component (normalizing
/// can alternate between two neighbours without settling).
fn stored_euler(p: &Vector4<f64>) -> [f64; 4] {
    let unit = p / p.norm();
    let step = |x: f64, by: i64| f64::from_bits(x.to_bits().wrapping_add_signed(by));
    let fixed = |e: &Vector4<f64>| e / e.norm() == *e;
    (0..81)
        .map(|k: i64| Vector4::from_fn(|i, _| step(unit[i], (k / 3_i64.pow(i as u32)) % 3 - 1)))
        .filter(fixed)
        .min_by(|a, b| (a - unit).norm().total_cmp(&(b - unit).norm()))
        .unwrap_or(unit)
        .into()
}

/// `source` (the scene file) with the trim's numbers written in: the listed bodies' poses or the
/// springs' rest lengths, found by name; a header line names the trim.
fn trimmed_scene(source: &str, report: &TrimReport) -> Result<String, String> {
    let mut doc: toml_edit::DocumentMut = source.parse().map_err(|e| format!("{e}"))?;
    for body in &report.bodies {
        let table = entry(&mut doc, "bodies", &body.name)?;
        set(table, "position", numbers(&body.position));
        for other in ["axis_angle", "z_along"] {
            table.remove(other);
        }
        set(table, "euler", numbers(&body.euler));
    }
    for spring in &report.springs {
        let table = entry(&mut doc, "springs", &spring.name)?;
        set(
            table,
            "rest_length",
            toml_edit::Value::from(spring.rest_length),
        );
    }
    Ok(format!(
        "# Written by `stewart trim`: the {} trim of {} at rest under run {}'s constant loads;\n\
         # everything else is the scene file's.\n{doc}",
        report.trim, report.scene, report.run
    ))
}

/// The entry `[[section]]` of `doc` whose `name` is `name`.
fn entry<'d>(
    doc: &'d mut toml_edit::DocumentMut,
    section: &str,
    name: &str,
) -> Result<&'d mut toml_edit::Table, String> {
    doc.get_mut(section)
        .and_then(|item| item.as_array_of_tables_mut())
        .and_then(|tables| {
            tables
                .iter_mut()
                .find(|t| t.get("name").and_then(|n| n.as_str()) == Some(name))
        })
        .ok_or_else(|| format!("no [[{section}]] entry named {name:?}"))
}

/// Sets `key` of `table` to `value`, keeping the comment after the old value.
fn set(table: &mut toml_edit::Table, key: &str, mut value: toml_edit::Value) {
    match table.get_mut(key).and_then(|item| item.as_value_mut()) {
        Some(old) => {
            *value.decor_mut() = old.decor().clone();
            *old = value;
        }
        None => {
            table.insert(key, toml_edit::Item::Value(value));
        }
    }
}

/// An inline array of numbers.
fn numbers(values: &[f64]) -> toml_edit::Value {
    let mut array: toml_edit::Array = values.iter().copied().collect();
    array.fmt();
    toml_edit::Value::Array(array)
}

/// The human-readable summary.
fn summary(r: &TrimReport) -> String {
    let mut s = format!(
        "{} trim of {} for run {}: largest acceleration {:.3e} before, {:.3e} after \
         (m/s² or rad/s²)\n",
        r.trim, r.scene, r.run, r.residual_before, r.residual
    );
    for body in &r.bodies {
        let [x, y, z] = body.position;
        let [e0, e1, e2, e3] = body.euler;
        s.push_str(&format!(
            "  {:<10} position [{x:.6}, {y:.6}, {z:.6}] m, euler [{e0:.9}, {e1:.9}, {e2:.9}, \
             {e3:.9}]\n",
            body.name
        ));
    }
    if !r.springs.is_empty() {
        s.push_str("  spring     rest length (m)                tension (N)\n");
    }
    for spring in &r.springs {
        s.push_str(&format!(
            "  {:<10} {:.9} → {:.9}   {:.3} → {:.3}\n",
            spring.name,
            spring.rest_length_before,
            spring.rest_length,
            spring.tension_before,
            spring.tension
        ));
    }
    s.push_str("actuator forces (N) that hold it:\n");
    for (name, force) in r.actuator_names.iter().zip(&r.actuator_forces) {
        s.push_str(&format!("  {name:<10} {force:>14.3}\n"));
    }
    if let Some(out) = &r.out {
        s.push_str(&format!("wrote {}\n", out.display()));
    }
    s
}
