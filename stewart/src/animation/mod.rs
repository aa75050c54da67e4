//! The animation page of a run, `animation.html`: one self-contained file (three.js, the page's
//! script and the run's data inlined, no network) that draws the scene's bodies, joints, cables and
//! actuators in 3D and plays the trajectory (`stewart/assets/`, whose `animation.js` defines the
//! data format).
//!
//! Everything is drawn from the scene and from the run's `trajectory.csv` (columns by name): the
//! bodies' shapes ([`Shape`]), the cables' tensions (`NAME.tension`) and the actuators' forces
//! (`NAME.force`), the wind (`wind.x …`), downsampled to a frame rate. `summary.json` adds the
//! title and the events (cables going slack or taut, the end of a failed run).

mod shapes;

use std::path::{Path, PathBuf};

use base64::Engine as _;
use nalgebra::Vector3;
use serde::Serialize;
use serde_json::Value;

use model_spec::settings::Run;
use model_spec::{BodyRef, Primitive, Scene};

use crate::report::{BodyPose, ReportError, Trajectory};
pub use shapes::Shape;

/// The file the animation is written to, in the run's output directory.
pub const ANIMATION_FILE: &str = "animation.html";

/// The default frame rate of the embedded trajectory, frames per second.
pub const DEFAULT_FPS: f64 = 25.0;

const PAGE: &str = include_str!("../../assets/animation.html");
const SCRIPT: &str = include_str!("../../assets/animation.js");
const THREE: &str = include_str!("../../assets/vendor/three.min.js");

/// Why an animation could not be made.
#[derive(Debug, thiserror::Error)]
pub enum AnimationError {
    /// The trajectory or the summary could not be read, or lacks a column the page needs.
    #[error(transparent)]
    Report(#[from] ReportError),
    /// The page could not be written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        source: std::io::Error,
    },
    /// An option is out of range.
    #[error("{0}")]
    InvalidOption(String),
}

/// How the trajectory is shown.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AnimationOptions {
    /// Frames per second of the embedded trajectory (> 0).
    pub fps: f64,
    /// Magnification of displacements about the initial pose (≥ 1; 1 = true scale); `None`: chosen
    /// so that the largest displacement shows as a tenth of the mechanism's size.
    pub magnify: Option<f64>,
}

impl Default for AnimationOptions {
    fn default() -> Self {
        AnimationOptions {
            fps: DEFAULT_FPS,
            magnify: None,
        }
    }
}

/// A body point: `body` an index into the scene's bodies, `None` the fixed world.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct End {
    /// The body, `None` for the world.
    pub body: Option<usize>,
    /// The point in the body's frame (the world's for `None`), m.
    pub point: [f64; 3],
}

/// A body as the page draws it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BodyData {
    /// The scene's name.
    pub name: String,
    /// Centre of mass at the first sample, world, m.
    pub position: [f64; 3],
    /// Rotation vector of `A` at the first sample, rad.
    pub rotation: [f64; 3],
    /// The solid, in the body frame.
    pub shape: Shape,
}

/// A joint's marker.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct JointData {
    /// The joint's name.
    pub name: String,
    /// Where the marker sits.
    #[serde(flatten)]
    pub at: End,
}

/// What a line is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum LineKind {
    /// A tension-only spring: dashed when slack.
    Cable,
    /// A spring-damper.
    Spring,
    /// An actuator (force positive pushing its points apart).
    Actuator,
}

/// A spring, cable or actuator.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LineData {
    /// The scene's name.
    pub name: String,
    /// What it is.
    pub kind: LineKind,
    /// One end.
    pub a: End,
    /// The other end.
    pub b: End,
    /// The bodies that carry an actuator (a hexapod leg's parts): coloured by its force, no line.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub bodies: Vec<usize>,
}

/// The body the wind acts on.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct WindData {
    /// Index into the bodies.
    pub body: usize,
}

/// A controlled body's ideal pose (drawn as a ghost).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct IdealData {
    /// Index into the bodies.
    pub body: usize,
    /// Centre of mass, world, m.
    pub position: [f64; 3],
    /// Rotation vector of `A`, rad.
    pub rotation: [f64; 3],
}

/// The frame table: `count` rows of `stride` little-endian float32, base64.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Frames {
    /// Number of rows.
    pub count: usize,
    /// Numbers per row.
    pub stride: usize,
    /// The rows, base64 of little-endian float32.
    pub data: String,
}

/// An event marked on the time slider.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Event {
    /// Time, s.
    pub t: f64,
    /// What happened.
    pub label: String,
}

/// The run's data as the page reads it (data format 1 of `stewart/assets/animation.js`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AnimationData {
    /// Data format, 1.
    pub format: u32,
    /// The heading: scene and run.
    pub title: String,
    /// The default magnification of displacements about the initial pose.
    pub magnify: f64,
    /// Every body of the scene, in its order.
    pub bodies: Vec<BodyData>,
    /// Joint markers.
    pub joints: Vec<JointData>,
    /// Springs and cables, then actuators, in the scene's order.
    pub lines: Vec<LineData>,
    /// Where the wind acts, when the trajectory has the wind columns.
    pub wind: Option<WindData>,
    /// The platform's ideal pose, for a run with a controller.
    pub ideal: Option<IdealData>,
    /// The base whose displacement the readout shows (a hexapod's moving base).
    pub base: Option<usize>,
    /// The trajectory, downsampled.
    pub frames: Frames,
    /// Events of the run.
    pub events: Vec<Event>,
}

/// The column of each line's force: `NAME.tension` for springs, `NAME.force` for actuators.
fn force_column(line: &LineData) -> String {
    match line.kind {
        LineKind::Actuator => format!("{}.force", line.name),
        LineKind::Cable | LineKind::Spring => format!("{}.tension", line.name),
    }
}

fn array(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

fn end(body: BodyRef, point: &Vector3<f64>) -> End {
    End {
        body: match body {
            BodyRef::Ground => None,
            BodyRef::Body(i) => Some(i),
        },
        point: array(point),
    }
}

/// The joint markers: a joint's point (its first spherical, or the point of its first dot-2),
/// both ends of a distance joint.
fn joint_markers(scene: &Scene) -> Vec<JointData> {
    let mut markers = Vec::new();
    for joint in &scene.joints {
        let marker = |body, point| JointData {
            name: joint.name.clone(),
            at: end(body, point),
        };
        let point = joint.primitives.iter().find_map(|p| match p {
            Primitive::Spherical { s_i, .. } | Primitive::Dot2 { s_i, .. } => Some(s_i),
            _ => None,
        });
        if let Some(s_i) = point {
            markers.push(marker(joint.body_i, s_i));
        }
        for p in &joint.primitives {
            if let Primitive::Distance { s_i, s_j, .. } = p {
                markers.push(marker(joint.body_i, s_i));
                markers.push(marker(joint.body_j, s_j));
            }
        }
    }
    markers
}

/// The springs and cables, then the actuators; a hexapod leg's actuator is carried by its parts.
fn lines(scene: &Scene) -> Vec<LineData> {
    let springs = scene.springs.iter().map(|s| LineData {
        name: s.name.clone(),
        kind: if s.tension_only {
            LineKind::Cable
        } else {
            LineKind::Spring
        },
        a: end(s.body_i, &s.point_i),
        b: end(s.body_j, &s.point_j),
        bodies: Vec::new(),
    });
    let actuators = scene.actuators.iter().enumerate().map(|(a, actuator)| {
        let leg = scene
            .hexapod
            .as_ref()
            .and_then(|h| h.actuators.iter().position(|&x| x == a).map(|i| h.legs[i]));
        LineData {
            name: actuator.name.clone(),
            kind: LineKind::Actuator,
            a: end(actuator.body_i, &actuator.point_i),
            b: end(actuator.body_j, &actuator.point_j),
            bodies: leg.map_or_else(Vec::new, |(upper, lower)| vec![upper, lower]),
        }
    });
    springs.chain(actuators).collect()
}

/// The sample indices of the frames: the first sample at or after each multiple of `1 / fps`
/// from the first time, and the last sample.
fn frame_samples(t: &[f64], fps: f64) -> Vec<usize> {
    let mut picked = Vec::new();
    let mut k = 0usize;
    loop {
        let tau = t[0] + k as f64 / fps;
        let i = t.partition_point(|&s| s < tau - 1e-9);
        if i >= t.len() {
            break;
        }
        if picked.last() != Some(&i) {
            picked.push(i);
        }
        k += 1;
    }
    if picked.last() != Some(&(t.len() - 1)) {
        picked.push(t.len() - 1);
    }
    picked
}

/// Displacement and rotation vector of `pose` about `start` (rotation of `A A₀ᵀ`).
fn motion(pose: &BodyPose, start: &BodyPose) -> (Vector3<f64>, Vector3<f64>) {
    (
        pose.position - start.position,
        (pose.orientation * start.orientation.inverse()).scaled_axis(),
    )
}

/// The default magnification: the largest displacement of a body point (its centre's, and its
/// rotation's at its shape's reach) shows as a tenth of the mechanism's size, rounded down to
/// 1, 2 or 5 times a power of ten, between 1 and 1000.
fn default_magnify(bodies: &[BodyData], poses: &[Vec<BodyPose>]) -> f64 {
    let size = shapes::mechanism_size(bodies);
    let mut largest: f64 = 0.0;
    for (body, poses) in bodies.iter().zip(poses) {
        let reach = body.shape.reach();
        for pose in poses {
            let (d, w) = motion(pose, &poses[0]);
            largest = largest.max(d.norm() + w.norm() * reach);
        }
    }
    if largest <= 0.0 {
        return 1.0;
    }
    let wanted = (0.1 * size / largest).clamp(1.0, 1000.0);
    let decade = 10f64.powf(wanted.log10().floor());
    let step = [5.0, 2.0, 1.0]
        .into_iter()
        .find(|&m| m * decade <= wanted * (1.0 + 1e-12))
        .unwrap_or(1.0);
    step * decade
}

/// The events of `summary.json`: cables going slack or taut (its state events), and the time a
/// failed run stopped.
fn events_of(scene: &Scene, summary: Option<&Value>) -> Vec<Event> {
    let mut events = Vec::new();
    let Some(summary) = summary else {
        return events;
    };
    let state_events = summary
        .pointer("/diagnostics/state_events")
        .and_then(Value::as_array);
    for e in state_events.into_iter().flatten() {
        let (Some(t), Some(name)) = (e["t"].as_f64(), e["name"].as_str()) else {
            continue;
        };
        let rising = e["rising"].as_bool().unwrap_or(false);
        let cable = scene
            .springs
            .iter()
            .any(|s| s.tension_only && s.name == name);
        let what = match (cable, rising) {
            (true, true) => "taut",
            (true, false) => "slack",
            (false, true) => "rises through 0",
            (false, false) => "falls through 0",
        };
        events.push(Event {
            t,
            label: format!("{name} {what}"),
        });
    }
    if summary.pointer("/outcome/status").and_then(Value::as_str) == Some("failed") {
        if let Some(t) = summary.pointer("/outcome/t").and_then(Value::as_f64) {
            let message = summary
                .pointer("/outcome/message")
                .and_then(Value::as_str)
                .unwrap_or("failed");
            events.push(Event {
                t,
                label: format!("stopped: {message}"),
            });
        }
    }
    events
}

impl AnimationData {
    /// The data of `trajectory`, a run of `scene` (`run`: the scene's run it was, for the wind's
    /// body and the controller's ideal pose), with the title and events of its `summary.json`.
    pub fn new(
        scene: &Scene,
        run: Option<&Run>,
        trajectory: &Trajectory,
        summary: Option<&Value>,
        options: &AnimationOptions,
    ) -> Result<Self, AnimationError> {
        if !(options.fps > 0.0 && options.fps.is_finite()) {
            return Err(AnimationError::InvalidOption(format!(
                "the frame rate must be positive, not {}",
                options.fps
            )));
        }
        if let Some(k) = options.magnify.filter(|k| !(*k >= 1.0 && k.is_finite())) {
            return Err(AnimationError::InvalidOption(format!(
                "the magnification must be at least 1 (1 = true scale), not {k}"
            )));
        }
        let poses = scene
            .bodies
            .iter()
            .map(|b| trajectory.poses(&b.name))
            .collect::<Result<Vec<_>, _>>()?;
        let bodies: Vec<BodyData> = scene
            .bodies
            .iter()
            .enumerate()
            .map(|(i, b)| BodyData {
                name: b.name.clone(),
                position: array(&poses[i][0].position),
                rotation: array(&poses[i][0].orientation.scaled_axis()),
                shape: shapes::shape_of(scene, i),
            })
            .collect();
        let lines = lines(scene);
        let forces = lines
            .iter()
            .map(|l| trajectory.require(&force_column(l)))
            .collect::<Result<Vec<_>, _>>()?;
        let wind_columns = trajectory.wind();
        let wind_body = run
            .and_then(|r| r.wind.as_ref())
            .or(scene.settings.wind.as_ref())
            .map(|w| w.body)
            .filter(|&b| b < bodies.len() && wind_columns.is_some());

        let t = trajectory.time();
        let samples = frame_samples(t, options.fps);
        let mut rows: Vec<f64> = Vec::new();
        for &k in &samples {
            rows.push(t[k]);
            for body in &poses {
                let (d, w) = motion(&body[k], &body[0]);
                rows.extend(d.iter().chain(w.iter()));
            }
            rows.extend(forces.iter().map(|f| f[k]));
            if let (Some(_), Some(wind)) = (wind_body, wind_columns) {
                rows.extend(wind.iter().map(|c| c[k]));
            }
        }
        let bytes: Vec<u8> = rows
            .iter()
            .flat_map(|&v| (v as f32).to_le_bytes())
            .collect();

        let hexapod = scene.hexapod.as_ref();
        let controlled = run.is_some_and(|r| r.controller.is_some());
        let ideal = hexapod.filter(|_| controlled).map(|h| {
            let start = &poses[h.platform][0];
            IdealData {
                body: h.platform,
                position: array(&(start.position + run.map_or(Vector3::zeros(), |r| r.step))),
                rotation: array(&start.orientation.scaled_axis()),
            }
        });
        let base = hexapod.and_then(|h| match h.base {
            BodyRef::Ground => None,
            BodyRef::Body(i) => Some(i),
        });
        let text = |key: &str| summary?.get(key)?.as_str().map(str::to_string);
        let title = match (text("scene"), text("run")) {
            (Some(scene), Some(run)) => format!("{scene} · {run}"),
            _ => scene.name.clone(),
        };
        let magnify = options
            .magnify
            .unwrap_or_else(|| default_magnify(&bodies, &poses));
        Ok(AnimationData {
            format: 1,
            title,
            magnify,
            joints: joint_markers(scene),
            lines,
            wind: wind_body.map(|body| WindData { body }),
            ideal,
            base,
            frames: Frames {
                count: samples.len(),
                stride: rows.len() / samples.len(),
                data: base64::engine::general_purpose::STANDARD.encode(bytes),
            },
            events: events_of(scene, summary),
            bodies,
        })
    }

    /// The page: the template with three.js, this data and the page's script inlined.
    pub fn page(&self) -> String {
        // `<` escaped so that no string in the data can end the <script> element
        let json = serde_json::to_string(self)
            .expect("the data serializes")
            .replace('<', "\\u003c");
        PAGE.replacen("/*@three*/", THREE, 1)
            .replacen("/*@animation*/", SCRIPT, 1)
            .replacen("/*@data*/", &json, 1)
    }
}

/// Writes `dir/animation.html` for the run in `dir` (its `trajectory.csv` and, if present,
/// `summary.json`), a run of `scene` (`run`: which of its runs, when known); returns the path.
pub fn write_animation(
    dir: &Path,
    scene: &Scene,
    run: Option<&Run>,
    options: &AnimationOptions,
) -> Result<PathBuf, AnimationError> {
    let trajectory = Trajectory::load(&dir.join("trajectory.csv"))?;
    let summary = crate::report::read_summary(&dir.join("summary.json"))?;
    let data = AnimationData::new(scene, run, &trajectory, summary.as_ref(), options)?;
    let path = dir.join(ANIMATION_FILE);
    std::fs::write(&path, data.page()).map_err(|source| AnimationError::Io {
        path: path.clone(),
        source,
    })?;
    Ok(path)
}

#[cfg(test)]
mod tests;
