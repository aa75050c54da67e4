//! From the parsed file ([`crate::raw`]) to a validated [`Scene`]: names resolved, orientations and
//! inertias computed, joints and the hexapod expanded, then the initial pose checked. All problems
//! are collected and reported together.
//!
//! The top of the crate's module graph: nothing in the crate uses it but the crate root, which
//! re-exports [`GROUND`].

use std::collections::HashMap;
use std::path::Path;

use nalgebra::{Matrix3, Vector3, Vector4};

use crate::error::{Collector, SpecErrors};
use crate::hexapod::{expand, Attachment};
use crate::joints::{primitives, Frame, JointGeometry};
use crate::kinematics::{from_axis_angle, rotation, z_onto};
use crate::mechanism::{Actuator, Body, BodyRef, Joint, Load, Spring};
use crate::overrides::{Override, Section};
use crate::raw::{Name, RawBody, RawJoint, RawLoad, RawPointPair, RawRun, RawScene};
use crate::scene::Scene;
use crate::settings::{ActuatorMode, InitialVelocity, Run, Settings, WindSpec};
use crate::validate::{body_properties, initial_pose, redundant_rows, zero_lengths};
use toml::Spanned;

/// The reserved name of the fixed world body.
pub const GROUND: &str = "ground";
/// Tolerance on the length of given Euler parameters.
const EULER_UNIT_TOLERANCE: f64 = 1e-9;

impl Scene {
    /// Parses and validates a scene from `text`; `path` is used in messages and for the default
    /// name (its file stem). Every problem is reported at once (a syntax error stops there).
    pub fn from_toml_str(text: &str, path: &Path) -> Result<Scene, SpecErrors> {
        let file = path.display().to_string();
        let mut c = Collector::new(file, text);
        let raw: RawScene = match toml::from_str(text) {
            Ok(raw) => raw,
            Err(e) => {
                let message = e.message().trim().to_string();
                match e.span() {
                    Some(span) => c.at(span, message),
                    None => c.error(message),
                }
                return c.finish(Scene::empty());
            }
        };
        let default_name = path
            .file_stem()
            .map_or_else(|| "scene".to_string(), |s| s.to_string_lossy().into_owned());
        let mut scene = Resolver {
            c: &mut c,
            names: HashMap::new(),
        }
        .scene(raw, default_name);
        if c.is_empty() {
            for message in zero_lengths(&scene).into_iter().chain(initial_pose(&scene)) {
                c.error(message);
            }
        }
        if c.is_empty() {
            match redundant_rows(&scene) {
                Ok(rows) => {
                    for (joint, row) in rows {
                        scene.joints[joint].redundant.push(row);
                    }
                }
                Err(message) => c.error(message),
            }
        }
        c.finish(scene)
    }

    /// Reads, parses and validates the scene file at `path`.
    pub fn load(path: &Path) -> Result<Scene, SpecErrors> {
        let text = std::fs::read_to_string(path).map_err(|e| {
            SpecErrors::single(path.display().to_string(), format!("cannot read: {e}"))
        })?;
        Scene::from_toml_str(&text, path)
    }

    /// A scene with nothing in it (the placeholder when resolution failed).
    fn empty() -> Scene {
        Scene {
            name: String::new(),
            gravity: Vector3::zeros(),
            bodies: Vec::new(),
            joints: Vec::new(),
            springs: Vec::new(),
            actuators: Vec::new(),
            loads: Vec::new(),
            hexapod: None,
            settings: Settings::default(),
        }
    }
}

fn vector(v: [f64; 3]) -> Vector3<f64> {
    Vector3::from(v)
}

struct Resolver<'c, 'a> {
    c: &'c mut Collector<'a>,
    /// Moving bodies by name.
    names: HashMap<String, usize>,
}

impl Resolver<'_, '_> {
    fn scene(&mut self, raw: RawScene, default_name: String) -> Scene {
        let mut scene = Scene::empty();
        scene.name = raw.name.clone().unwrap_or(default_name);
        scene.gravity = vector(raw.gravity.unwrap_or([0.0, 0.0, -9.81]));
        self.finite("gravity", scene.gravity.as_slice());
        for (k, body) in raw.bodies.iter().enumerate() {
            scene.bodies.push(self.body(body));
            self.register(&body.name, k);
        }

        let mut hexapod_joints = Vec::new();
        let mut hexapod_actuators = Vec::new();
        if let Some(hex) = &raw.hexapod {
            let base = self.body_ref("hexapod", &hex.base);
            let platform = self.body_ref("hexapod", &hex.platform);
            if platform == Some(BodyRef::Ground) {
                self.c.at(
                    hex.platform.span(),
                    "hexapod: the platform must be a moving body, not the ground",
                );
            }
            if let (Some(base), Some(BodyRef::Body(platform))) = (base, platform) {
                let attachment = Attachment {
                    base,
                    base_frame: frame(&scene.bodies, base),
                    platform,
                    platform_frame: frame(&scene.bodies, BodyRef::Body(platform)),
                    first_body: scene.bodies.len(),
                    first_actuator: raw.actuators.len(),
                };
                match expand(hex, &attachment) {
                    Ok(expanded) => {
                        for body in expanded.bodies {
                            if self.names.contains_key(&body.name) {
                                self.c.error(format!(
                                    "hexapod: body \"{}\" is already defined",
                                    body.name
                                ));
                            }
                            self.names.insert(body.name.clone(), scene.bodies.len());
                            scene.bodies.push(body);
                        }
                        hexapod_joints = expanded.joints;
                        hexapod_actuators = expanded.actuators;
                        scene.hexapod = Some(expanded.hexapod);
                    }
                    Err(messages) => messages.into_iter().for_each(|m| self.c.error(m)),
                }
            }
        }

        for joint in &raw.joints {
            if let Some(j) = self.joint(joint, &scene.bodies) {
                scene.joints.push(j);
            }
        }
        let generated = hexapod_joints.iter().map(|j| (j.name.as_str(), None));
        self.unique("joint", spanned(&raw.joints, |j| &j.name).chain(generated));
        scene.joints.extend(hexapod_joints);

        for spring in &raw.springs {
            if let Some(s) = self.spring(spring) {
                scene.springs.push(s);
            }
        }
        self.unique("spring", spanned(&raw.springs, |s| &s.name));
        for actuator in &raw.actuators {
            if let Some((body_i, body_j)) = self.pair("actuator", actuator) {
                self.no_spring_constants(actuator);
                scene.actuators.push(Actuator {
                    name: actuator.name.get_ref().clone(),
                    body_i,
                    point_i: vector(actuator.point_i),
                    body_j,
                    point_j: vector(actuator.point_j),
                });
            }
        }
        let generated = hexapod_actuators.iter().map(|a| (a.name.as_str(), None));
        self.unique(
            "actuator",
            spanned(&raw.actuators, |a| &a.name).chain(generated),
        );
        scene.actuators.extend(hexapod_actuators);
        scene.loads = self.loads(&raw.loads, "load");
        scene.settings = self.settings(&raw);
        scene
    }

    fn settings(&mut self, raw: &RawScene) -> Settings {
        let mut settings = Settings::default();
        if let Some(w) = &raw.wind {
            self.finite("wind", &[w.mean, w.std].concat());
            let [f_lo, f_hi] = w.frequency_range;
            if !(w.u10 > 0.0 && w.u10.is_finite()) {
                self.c
                    .error(format!("wind: u10 must be > 0, got {}", w.u10));
            }
            if !(0.0 < f_lo && f_lo < f_hi && f_hi.is_finite()) || w.frequencies == 0 {
                self.c.error(format!(
                    "wind: need frequencies > 0 and 0 < frequency_range[0] < frequency_range[1], got {} in [{f_lo}, {f_hi}]",
                    w.frequencies
                ));
            }
            if w.std.iter().any(|s| *s < 0.0) {
                self.c
                    .error(format!("wind: std must be ≥ 0, got {:?}", w.std));
            }
            if let Some(body) = self.moving_body("wind", &w.body) {
                settings.wind = Some(WindSpec {
                    body,
                    seed: w.seed,
                    mean: vector(w.mean),
                    std: vector(w.std),
                    u10: w.u10,
                    frequencies: w.frequencies,
                    frequency_range: w.frequency_range,
                });
            }
        }
        if let Some(ctl) = &raw.controller {
            for problem in ctl.problems() {
                self.c.error(format!("controller: {problem}"));
            }
            settings.controller = Some(ctl.clone());
        }
        for run in &raw.runs {
            let resolved = self.run(run, &settings);
            settings.runs.push(resolved);
        }
        self.unique("run", spanned(&raw.runs, |r| &r.name));
        settings
    }

    /// One `[[runs]]` entry, with the scene's resolved wind and controller sections.
    fn run(&mut self, run: &RawRun, scene: &Settings) -> Run {
        let what = format!("run \"{}\"", run.name.get_ref());
        if let Err(e) = Override::TEnd(run.t_end).check() {
            self.c.error(format!("{what}: {e}"));
        }
        let mut initial_velocity = Vec::new();
        for v in &run.initial_velocity {
            self.finite(&what, &[v.linear, v.angular].concat());
            if let Some(body) = self.moving_body(&what, &v.body) {
                initial_velocity.push(InitialVelocity {
                    body,
                    linear: vector(v.linear),
                    angular: vector(v.angular),
                });
            }
        }
        let loads = self.loads(&run.loads, &format!("{what}: load"));
        let wind = match (run.wind, &scene.wind) {
            (false, _) => None,
            (true, Some(w)) => {
                let mut w = w.clone();
                if run.wind_fluctuation.as_ref().is_some_and(|f| !*f.get_ref()) {
                    w.std = Vector3::zeros();
                }
                Some(w)
            }
            (true, None) => {
                self.c.error(format!(
                    "{what}: wind = true, but the scene has no [wind] section"
                ));
                None
            }
        };
        let controller = match (run.controller, &scene.controller) {
            (false, _) => None,
            (true, Some(c)) => Some(c.clone()),
            (true, None) => {
                self.c.error(format!(
                    "{what}: controller = true, but the scene has no [controller] section"
                ));
                None
            }
        };
        if let (false, Some(f)) = (run.wind, &run.wind_fluctuation) {
            self.c.at(
                f.span(),
                format!("{what}: wind_fluctuation needs wind = true"),
            );
        }
        if let (true, Some(actuators)) = (run.controller, &run.actuators) {
            self.c.at(
                actuators.span(),
                format!("{what}: the controller drives the actuators; drop `actuators`"),
            );
        }
        let mut resolved = Run {
            name: run.name.get_ref().clone(),
            t_end: run.t_end,
            actuators: run
                .actuators
                .as_ref()
                .map_or(ActuatorMode::Held, |a| *a.get_ref()),
            initial_velocity,
            loads,
            wind,
            wind_scale: 1.0,
            controller,
            step: Vector3::zeros(),
            scene: run.scene.clone(),
            default: run.default,
            bench: run.bench,
        };
        self.run_overrides(&what, run, &mut resolved);
        if let Some(step) = &run.step {
            if run.controller {
                resolved.step = vector(*step.get_ref());
                self.finite(&what, resolved.step.as_slice());
            } else {
                self.c
                    .at(step.span(), format!("{what}: step needs controller = true"));
            }
        }
        resolved
    }

    /// Applies a run's overrides of its wind and controller sections (`seed`, `period`, …), each
    /// checked where it is written, then the resulting lag against the period.
    fn run_overrides(&mut self, what: &str, raw: &RawRun, run: &mut Run) {
        fn given<T: Copy>(
            value: &Option<Spanned<T>>,
            make: fn(T) -> Override,
        ) -> Option<(Override, Span)> {
            value.as_ref().map(|v| (make(*v.get_ref()), v.span()))
        }
        let overrides = [
            given(&raw.period, Override::Period),
            given(&raw.lag, Override::Lag),
            given(&raw.kp, Override::Kp),
            given(&raw.kv, Override::Kv),
            given(&raw.reference, Override::Ideal),
            given(&raw.servo, Override::Servo),
            given(&raw.feedforward, Override::Feedforward),
            given(&raw.measurement_noise, Override::MeasurementNoise),
            given(&raw.wind_scale, Override::WindScale),
            given(&raw.seed, Override::Seed),
        ];
        for (o, span) in overrides.into_iter().flatten() {
            if let Err(e) = o.check() {
                self.c.at(span.clone(), format!("{what}: {e}"));
            }
            if let Err(section) = o.set(run) {
                // a section switched on that the scene lacks is reported once, by `run`
                let switched_on = match section {
                    Section::Controller => raw.controller,
                    Section::Wind => raw.wind,
                };
                if !switched_on {
                    self.c
                        .at(span, format!("{what}: {} needs {section} = true", o.name()));
                }
            }
        }
        if let Some(c) = &run.controller {
            if let Err(e) = c.check_lag() {
                self.c.error(format!("{what}: {e}"));
            }
        }
    }

    /// Reports non-finite numbers of `what`.
    fn finite(&mut self, what: &str, values: &[f64]) -> bool {
        let bad: Vec<f64> = values.iter().copied().filter(|x| !x.is_finite()).collect();
        if !bad.is_empty() {
            self.c
                .error(format!("{what}: numbers must be finite, got {bad:?}"));
        }
        bad.is_empty()
    }

    fn register(&mut self, name: &Name, index: usize) {
        let n = name.get_ref();
        if n == GROUND {
            self.c.at(
                name.span(),
                format!("body \"{GROUND}\": the name is reserved for the fixed world"),
            );
        } else if self.names.insert(n.clone(), index).is_some() {
            self.c
                .at(name.span(), format!("body \"{n}\": duplicate name"));
        }
    }

    /// Reports names given more than once among `names` (one kind of element), at the repeat
    /// when it was written in the file (generated names have no span).
    fn unique<'n>(&mut self, kind: &str, names: impl Iterator<Item = (&'n str, Option<Span>)>) {
        let mut seen = HashMap::new();
        for (name, span) in names {
            let count = seen.entry(name).or_insert(0);
            *count += 1;
            if *count == 2 {
                let message = format!("{kind} \"{name}\": duplicate name");
                match span {
                    Some(span) => self.c.at(span, message),
                    None => self.c.error(message),
                }
            }
        }
    }

    fn body_ref(&mut self, what: &str, name: &Name) -> Option<BodyRef> {
        let n = name.get_ref();
        if n == GROUND {
            return Some(BodyRef::Ground);
        }
        match self.names.get(n) {
            Some(&k) => Some(BodyRef::Body(k)),
            None => {
                self.c
                    .at(name.span(), format!("{what}: unknown body \"{n}\""));
                None
            }
        }
    }

    fn moving_body(&mut self, what: &str, name: &Name) -> Option<usize> {
        match self.body_ref(what, name)? {
            BodyRef::Body(k) => Some(k),
            BodyRef::Ground => {
                self.c.at(
                    name.span(),
                    format!("{what}: needs a moving body, not the ground"),
                );
                None
            }
        }
    }

    fn body(&mut self, raw: &RawBody) -> Body {
        let what = format!("body \"{}\"", raw.name.get_ref());
        let inertia = match (raw.inertia, raw.inertia_matrix) {
            (Some(j), None) => Matrix3::from_diagonal(&vector(j)),
            (None, Some(m)) => Matrix3::from_fn(|r, c| m[r][c]),
            _ => {
                self.c.at(
                    raw.name.span(),
                    format!("{what}: give exactly one of inertia, inertia_matrix"),
                );
                Matrix3::identity()
            }
        };
        for message in body_properties(&what, raw.mass, &inertia) {
            self.c.error(message);
        }
        self.finite(&what, &raw.position);
        Body {
            name: raw.name.get_ref().clone(),
            mass: raw.mass,
            inertia,
            position: vector(raw.position),
            orientation: self.orientation(&what, raw),
        }
    }

    fn orientation(&mut self, what: &str, raw: &RawBody) -> Vector4<f64> {
        let given = [
            raw.euler.is_some(),
            raw.axis_angle.is_some(),
            raw.z_along.is_some(),
        ];
        if given.iter().filter(|g| **g).count() > 1 {
            self.c.at(
                raw.name.span(),
                format!("{what}: give at most one of euler, axis_angle, z_along"),
            );
            return Vector4::new(1.0, 0.0, 0.0, 0.0);
        }
        if let Some(e) = raw.euler {
            let p = Vector4::from(e);
            let norm = p.norm();
            if !(norm.is_finite() && (norm - 1.0).abs() <= EULER_UNIT_TOLERANCE) {
                self.c.error(format!(
                    "{what}: euler parameters must be of unit length within {EULER_UNIT_TOLERANCE:e}, got length {norm}"
                ));
                return Vector4::new(1.0, 0.0, 0.0, 0.0);
            }
            return p / norm;
        }
        if let Some(aa) = &raw.axis_angle {
            let finite = self.finite(what, &[aa.angle_deg]);
            return match self.unit(what, "axis_angle.axis", aa.axis) {
                Some(axis) if finite => from_axis_angle(&axis, aa.angle_deg.to_radians()),
                _ => Vector4::new(1.0, 0.0, 0.0, 0.0),
            };
        }
        if let Some(z) = raw.z_along {
            return self
                .unit(what, "z_along", z)
                .map_or(Vector4::new(1.0, 0.0, 0.0, 0.0), |d| z_onto(&d));
        }
        Vector4::new(1.0, 0.0, 0.0, 0.0)
    }

    /// The unit vector along `v`, or an error for a zero or non-finite `v`.
    fn unit(&mut self, what: &str, key: &str, v: [f64; 3]) -> Option<Vector3<f64>> {
        let v = vector(v);
        let norm = v.norm();
        if !(norm > 0.0 && norm.is_finite()) {
            self.c.error(format!(
                "{what}: {key} must be a nonzero finite vector, got {:?}",
                v.as_slice()
            ));
            return None;
        }
        Some(v / norm)
    }

    fn joint(&mut self, raw: &RawJoint, bodies: &[Body]) -> Option<Joint> {
        let what = format!("joint \"{}\"", raw.name.get_ref());
        let body_i = self.body_ref(&what, &raw.body_i);
        let body_j = self.body_ref(&what, &raw.body_j);
        let (body_i, body_j) = (body_i?, body_j?);
        if body_i == body_j {
            self.c.at(
                raw.body_j.span(),
                format!("{what}: joins body \"{}\" to itself", raw.body_i.get_ref()),
            );
            return None;
        }
        let mut ok = self.finite(&what, &[raw.point_i, raw.point_j].concat());
        let mut axis = |s: &mut Self, key: &str, a: &Option<toml::Spanned<[f64; 3]>>| match a {
            None => None,
            Some(a) => {
                let unit = s.unit(&what, key, *a.get_ref());
                ok &= unit.is_some();
                unit
            }
        };
        let axis_i = axis(self, "axis_i", &raw.axis_i);
        let axis_j = axis(self, "axis_j", &raw.axis_j);
        let geometry = JointGeometry {
            point_i: vector(raw.point_i),
            point_j: vector(raw.point_j),
            axis_i,
            axis_j,
            length: raw.length.as_ref().map(|l| *l.get_ref()),
        };
        if !ok {
            return None;
        }
        match primitives(
            raw.kind,
            &geometry,
            &frame(bodies, body_i),
            &frame(bodies, body_j),
        ) {
            Ok(primitives) => Some(Joint {
                name: raw.name.get_ref().clone(),
                kind: raw.kind,
                body_i,
                body_j,
                primitives,
                redundant: Vec::new(),
            }),
            Err(message) => {
                self.c.at(raw.name.span(), format!("{what}: {message}"));
                None
            }
        }
    }

    /// The two bodies of a spring or actuator, distinct, with finite points.
    fn pair(&mut self, kind: &str, raw: &RawPointPair) -> Option<(BodyRef, BodyRef)> {
        let what = format!("{kind} \"{}\"", raw.name.get_ref());
        let body_i = self.body_ref(&what, &raw.body_i);
        let body_j = self.body_ref(&what, &raw.body_j);
        let (body_i, body_j) = (body_i?, body_j?);
        if body_i == body_j {
            self.c.at(
                raw.body_j.span(),
                format!(
                    "{what}: connects body \"{}\" to itself",
                    raw.body_i.get_ref()
                ),
            );
            return None;
        }
        self.finite(&what, &[raw.point_i, raw.point_j].concat())
            .then_some((body_i, body_j))
    }

    fn no_spring_constants(&mut self, raw: &RawPointPair) {
        if raw.stiffness.is_some()
            || raw.damping.is_some()
            || raw.rest_length.is_some()
            || raw.tension_only.is_some()
        {
            self.c.at(
                raw.name.span(),
                format!("actuator \"{}\": stiffness, damping, rest_length, tension_only belong to springs", raw.name.get_ref()),
            );
        }
    }

    fn spring(&mut self, raw: &RawPointPair) -> Option<Spring> {
        let what = format!("spring \"{}\"", raw.name.get_ref());
        let (body_i, body_j) = self.pair("spring", raw)?;
        let constant = |s: &mut Self, key: &str, value: Option<f64>| match value {
            None => {
                s.c.at(raw.name.span(), format!("{what}: missing {key}"));
                None
            }
            Some(v) if !(v >= 0.0 && v.is_finite()) => {
                s.c.error(format!("{what}: {key} must be ≥ 0, got {v}"));
                None
            }
            Some(v) => Some(v),
        };
        let stiffness = constant(self, "stiffness", raw.stiffness);
        let damping = constant(self, "damping", raw.damping);
        let rest_length = constant(self, "rest_length", raw.rest_length);
        Some(Spring {
            name: raw.name.get_ref().clone(),
            body_i,
            point_i: vector(raw.point_i),
            body_j,
            point_j: vector(raw.point_j),
            stiffness: stiffness?,
            damping: damping?,
            rest_length: rest_length?,
            tension_only: raw.tension_only.unwrap_or(false),
        })
    }

    /// Loads; `kind` prefixes the messages (`load`, `run "x": load`).
    fn loads(&mut self, raws: &[RawLoad], kind: &str) -> Vec<Load> {
        let mut loads = Vec::new();
        for raw in raws {
            let name = raw.name.get_ref().clone();
            let what = format!("{kind} \"{name}\"");
            let Some(body) = self.moving_body(&what, &raw.body) else {
                continue;
            };
            let numbers = [raw.force, raw.point, raw.torque]
                .iter()
                .flatten()
                .flatten()
                .copied()
                .collect::<Vec<_>>();
            if !self.finite(&what, &numbers) {
                continue;
            }
            match (raw.force, raw.torque) {
                (Some(force), None) => loads.push(Load::Force {
                    name,
                    body,
                    point: vector(raw.point.unwrap_or_default()),
                    force: vector(force),
                }),
                (None, Some(torque)) if raw.point.is_none() => loads.push(Load::Torque {
                    name,
                    body,
                    torque: vector(torque),
                }),
                _ => self.c.at(
                    raw.name.span(),
                    format!("{what}: give either force (with an optional point) or torque"),
                ),
            }
        }
        self.unique(kind, spanned(raws, |l| &l.name));
        loads
    }
}

/// A byte range of the source.
type Span = std::ops::Range<usize>;

/// The names of `items` with their spans.
fn spanned<'n, T>(
    items: &'n [T],
    name: impl Fn(&'n T) -> &'n Name + 'n,
) -> impl Iterator<Item = (&'n str, Option<Span>)> + 'n {
    items.iter().map(move |item| {
        let n = name(item);
        (n.get_ref().as_str(), Some(n.span()))
    })
}

/// The initial frame of `body`.
fn frame(bodies: &[Body], body: BodyRef) -> Frame {
    match body {
        BodyRef::Ground => Frame::ground(),
        BodyRef::Body(k) => Frame {
            r: bodies[k].position,
            a: rotation(&bodies[k].orientation),
        },
    }
}
