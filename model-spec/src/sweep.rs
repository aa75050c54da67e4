//! Sweeps: many runs of one scene, each a base run with some [`Override`]s — the file format, its
//! validation (every error at once, with `file:line:column`) and its expansion into [`Case`]s with
//! stable ids.
//!
//! ```toml
//! scene = "fast-cabin"           # a shipped scene's name, or a file relative to this file
//! run = "wind"                   # the run each case starts from (a block's `run` axis varies it)
//! keep = ["rms", "verdict"]      # results kept per case (default: all of them, see `Keep`)
//! deviation_bound = 0.25         # m (optional): a case whose platform's centre of mass gets
//!                                # farther from its ideal position is classified diverged then
//!
//! [settings]                     # how every case is simulated: `stewart run`'s options, same
//! integrator = "dopri5"          # names and defaults: integrator, constraints, model, tol or
//! tol = 1e-6                     # step (not both), output_interval, baumgarte_alpha and
//!                                # baumgarte_beta (1/s, with constraints = "baumgarte")
//!
//! [[cases]]                      # a block: every combination of its axes' values (a grid)
//! reference = ["extrapolate", "hold"]
//! period = [0.01, 0.02, 0.05, 0.1]
//! lag = [0.01, 0.02, 0.02, 0.02]
//! zip = ["period", "lag"]        # these axes vary together, value by value (same lengths)
//!
//! [[cases]]                      # the next block's cases follow the first's
//! run = ["wind-fast", "wind-model-ff"]
//! seed = { from = 1, to = 100 }  # an integer range: every integer from..to
//! kp = { from = 1e5, to = 4e5, steps = 4, spacing = "log" }   # or "linear" (the default)
//! t_end = 50.0                   # a single value: the same for every case of the block
//! ```
//!
//! The axes are `run` (a run of the scene) and the run overrides [`Override::NAMES`] (`t_end`,
//! the controller's `period`, `lag`, `kp`, `kv`, `reference`, `servo`, `feedforward`,
//! `measurement_noise`, the wind's `wind_scale` and `seed`), with the values and units of a scene
//! file's `[[runs]]`; any other key of a block is an error naming them. An axis takes a list, a
//! single value, or a range: numbers `{ from, to, steps }` (both ends included, `steps` ≥ 2,
//! `spacing` linear or log, values rounded to 12 significant digits so that a range meets the
//! numbers a list would give), seeds `{ from, to }` (every integer). Every case is checked against
//! the scene when the sweep is read: its run exists, has the controller or wind its axes change,
//! and its lag does not exceed its period.
//!
//! The cases are the blocks' in file order; in a block the first axis of the list above varies
//! slowest and the last fastest (whatever the order in the file), a zipped group at the place of
//! its first axis. A case's id is a hash of its run and override values alone (not of its place),
//! so it stays the same when other cases are added, reordered or split into shards; a case given
//! twice is an error. A [`Shard`] is one of N disjoint slices of the cases, for a job array.

use std::collections::{BTreeMap, HashMap};
use std::fmt;
use std::ops::Range;
use std::path::{Path, PathBuf};

use serde::de::{self, DeserializeOwned, IntoDeserializer, MapAccess, SeqAccess, Visitor};
use serde::Deserialize;
use toml::Spanned;

use crate::error::{Collector, Location, SpecError, SpecErrors};
use crate::fingerprint::fnv1a;
use crate::overrides::Override;
use crate::settings::Run;
use crate::Scene;

/// The name of the axis that varies the base run.
const RUN_AXIS: &str = "run";
/// The key of a block that zips axes.
const ZIP_KEY: &str = "zip";
/// Significant digits range values are rounded to.
const RANGE_DIGITS: usize = 12;

/// The folder of the shipped sweeps (`model-spec/sweeps`): `study.toml` (the controller's
/// stability study), `seeds.toml` (100 wind seeds of two runs), `gains.toml` (Kp × Kv × T).
pub fn sweeps_dir() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/sweeps"))
}

/// A validated sweep: its scene and the cases to run on it.
#[derive(Clone, Debug, PartialEq)]
pub struct Sweep {
    /// The sweep file as given.
    pub file: PathBuf,
    /// The scene file the cases run on.
    pub scene_file: PathBuf,
    /// The scene, loaded and validated.
    pub scene: Scene,
    /// How every case is simulated.
    pub settings: SweepSettings,
    /// The results kept per case, in the order of [`Keep::ALL`].
    pub keep: Vec<Keep>,
    /// `deviation_bound`, m: a case whose platform's centre of mass gets farther than this from
    /// its ideal position is classified as diverged at the first output sample where it does
    /// (the run itself goes on as `stewart run` runs it); `None`: no such classification.
    pub deviation_bound: Option<f64>,
    /// The cases, in sweep order (module documentation).
    pub cases: Vec<Case>,
    /// The scene variants the cases' runs are simulated on (a run's `scene = "…"`), by name,
    /// loaded once for the whole sweep.
    pub variants: BTreeMap<String, Scene>,
    /// A hash of the resolved scene (every number of it, its runs included), of every scene
    /// variant a case runs on, the settings, what is kept and every case's label: two sweeps with
    /// the same fingerprint run the same cases the same way (16 hex digits).
    pub fingerprint: String,
}

/// One case: a base run with overrides.
#[derive(Clone, Debug, PartialEq)]
pub struct Case {
    /// Place in the sweep, from 0.
    pub index: usize,
    /// Hash of [`Case::label`], 16 hex digits: the same for the same run and values.
    pub id: String,
    /// The name of the base run.
    pub base: String,
    /// The overrides, in the order of [`Override::NAMES`].
    pub overrides: Vec<Override>,
    /// The base run with the overrides applied: what is simulated.
    pub run: Run,
}

impl Case {
    /// The case of `base` with `overrides` (in the order of [`Override::NAMES`]), simulated as
    /// `run`; index 0 until the sweep places it.
    fn new(base: &Run, overrides: Vec<Override>, run: Run) -> Case {
        let mut case = Case {
            index: 0,
            id: String::new(),
            base: base.name.clone(),
            overrides,
            run,
        };
        case.id = format!("{:016x}", fnv1a(case.label().as_bytes()));
        case
    }

    /// An a-priori estimate of the case's cost, to start the longest cases first: the run's
    /// controller samples (simulated time over the sampling period: each sample ends an
    /// integrator step, and the step size follows it), or its simulated time in seconds without a
    /// controller. A case that diverges early costs less than its estimate; the order of the
    /// estimates, not their size, is what counts.
    pub fn estimated_cost(&self) -> f64 {
        match &self.run.controller {
            Some(controller) => self.run.t_end / controller.period,
            None => self.run.t_end,
        }
    }

    /// `run=NAME` and the overrides' `name=value`, space separated: the canonical text of the
    /// case, which its id hashes.
    pub fn label(&self) -> String {
        let mut label = format!("{RUN_AXIS}={}", self.base);
        for o in &self.overrides {
            label += &format!(" {o}");
        }
        label
    }
}

/// One of `count` disjoint slices of a sweep's cases, for running a sweep on several machines (a
/// Slurm job array): case `k` (its [`Case::index`]) belongs to slice `k mod count`, so that
/// neighbouring cases, often of similar cost, are spread over the slices. Indices count from 0.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// Which slice, `0 ≤ index < count`.
    pub index: usize,
    /// How many slices.
    pub count: usize,
}

impl Shard {
    /// All cases in one slice.
    pub const WHOLE: Shard = Shard { index: 0, count: 1 };

    /// `I/N` (e.g. `0/4`: the first of four slices).
    pub fn parse(text: &str) -> Result<Shard, String> {
        let problem = || format!("shard `{text}`: expected I/N with 0 ≤ I < N, e.g. 0/4");
        let (index, count) = text.split_once('/').ok_or_else(problem)?;
        let index: usize = index.trim().parse().map_err(|_| problem())?;
        let count: usize = count.trim().parse().map_err(|_| problem())?;
        if index < count {
            Ok(Shard { index, count })
        } else {
            Err(problem())
        }
    }

    /// The slice of a Slurm job-array task, from its variables `SLURM_ARRAY_TASK_ID`, `…_MIN`,
    /// `…_MAX`, `…_COUNT` and `…_STEP` (1 when not set): tasks `MIN, MIN + STEP, …, MAX` are
    /// slices `0, 1, …` of `COUNT`. An array that is not evenly stepped (a list of ids such as
    /// `--array=0,3,7`) is refused by every task, naming it.
    pub fn from_slurm_array(
        task_id: u64,
        task_min: u64,
        task_max: u64,
        task_count: u64,
        task_step: Option<u64>,
    ) -> Result<Shard, String> {
        let step = task_step.unwrap_or(1).max(1);
        let evenly_stepped = task_count > 0
            && task_min.checked_add((task_count - 1).saturating_mul(step)) == Some(task_max);
        let offset = task_id.checked_sub(task_min).filter(|o| o % step == 0);
        match (evenly_stepped, offset) {
            (true, Some(offset)) if offset / step < task_count => Ok(Shard {
                index: usize::try_from(offset / step).map_err(|e| e.to_string())?,
                count: usize::try_from(task_count).map_err(|e| e.to_string())?,
            }),
            _ => Err(format!(
                "Slurm array task {task_id}: the array's {task_count} tasks from {task_min} to \
                 {task_max} are not evenly stepped by {step}; submit the sweep as e.g. \
                 --array=0-{}",
                task_count.saturating_sub(1)
            )),
        }
    }

    /// Whether `case` belongs to this slice.
    pub fn contains(&self, case: &Case) -> bool {
        case.index % self.count == self.index
    }
}

/// `I/N`, as [`Shard::parse`] reads it.
impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// The `[settings]` section: the options of `stewart run` that apply to every case (`None`: the
/// command's default). Names of integrators, constraint handlings and models are checked by the
/// program that runs the sweep, which knows them; their locations are kept for its messages.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SweepSettings {
    /// `integrator`: the integrator's name.
    pub integrator: Option<Located<String>>,
    /// `constraints`: the constraint handling's name.
    pub constraints: Option<Located<String>>,
    /// `model`: `generated` or `reference`.
    pub model: Option<Located<String>>,
    /// `tol`: relative and absolute tolerance of the adaptive integrators (> 0).
    pub tol: Option<f64>,
    /// `step`: fixed step, s (> 0; not with `tol`).
    pub step: Option<f64>,
    /// `output_interval`: interval of the output samples, s (> 0).
    pub output_interval: Option<f64>,
    /// `baumgarte_alpha`, `baumgarte_beta`: Baumgarte's feedbacks α and β, 1/s (≥ 0; with
    /// `constraints = "baumgarte"`, which the program running the sweep checks).
    pub baumgarte: [Option<f64>; 2],
}

impl SweepSettings {
    /// The values without their places: what the fingerprint hashes.
    fn canonical(&self) -> String {
        let name = |v: &Option<Located<String>>| v.as_ref().map(|v| v.value.clone());
        let text = format!(
            "integrator={:?} constraints={:?} model={:?} tol={:?} step={:?} output_interval={:?}",
            name(&self.integrator),
            name(&self.constraints),
            name(&self.model),
            self.tol,
            self.step,
            self.output_interval
        );
        // only when given, so that a sweep without them keeps its fingerprint
        match self.baumgarte {
            [None, None] => text,
            [alpha, beta] => format!("{text} baumgarte={alpha:?},{beta:?}"),
        }
    }
}

/// A value of a sweep file with its place, for messages about it found later.
#[derive(Clone, Debug, PartialEq)]
pub struct Located<T> {
    /// The value as written.
    pub value: T,
    /// The sweep file.
    pub file: String,
    /// Where in it.
    pub location: Location,
}

impl<T> Located<T> {
    /// An error about this value, at its place.
    pub fn error(&self, message: impl Into<String>) -> SpecErrors {
        single_error(&self.file, Some(self.location), message.into())
    }
}

/// A result a sweep keeps per case (`keep = [..]`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Keep {
    /// The RMS table of base and platform and the reduction factors.
    Rms,
    /// Bounded or diverged, with the time and the frequency of the growing oscillation.
    Verdict,
    /// The legs' extremes: length, stroke used, rate, force.
    Extremes,
    /// The case's wall time.
    Wall,
    /// The integrator's steps and right-hand-side evaluations.
    Steps,
}

impl Keep {
    /// Every result, in the order of the results file.
    pub const ALL: [Keep; 5] = [
        Keep::Rms,
        Keep::Verdict,
        Keep::Extremes,
        Keep::Wall,
        Keep::Steps,
    ];

    /// The name in a sweep file.
    pub fn name(self) -> &'static str {
        match self {
            Keep::Rms => "rms",
            Keep::Verdict => "verdict",
            Keep::Extremes => "extremes",
            Keep::Wall => "wall",
            Keep::Steps => "steps",
        }
    }
}

impl Sweep {
    /// Reads and validates the sweep file at `path`, with its scene.
    pub fn load(path: &Path) -> Result<Sweep, SpecErrors> {
        let text = std::fs::read_to_string(path).map_err(|e| {
            SpecErrors::single(path.display().to_string(), format!("cannot read: {e}"))
        })?;
        Sweep::from_toml_str(&text, path)
    }

    /// Parses and validates a sweep from `text`; `path` names the file in messages, and a scene
    /// given as a file is found relative to its folder. Every problem is reported at once (a
    /// syntax error, or a scene that does not load, stops there).
    pub fn from_toml_str(text: &str, path: &Path) -> Result<Sweep, SpecErrors> {
        let file = path.display().to_string();
        let at = |span: Range<usize>| Location::of_offset(text, span.start);
        let raw: RawSweep = toml::from_str(text)
            .map_err(|e| single_error(&file, e.span().map(at), e.message().trim().to_string()))?;
        let scene_file = scene_file(path, raw.scene.get_ref())
            .map_err(|message| single_error(&file, Some(at(raw.scene.span())), message))?;
        let scene = Scene::load(&scene_file)?;
        let mut c = Collector::new(file.clone(), text);
        let settings = settings(&mut c, &raw.settings, &file, text);
        let keep = match &raw.keep {
            None => Keep::ALL.to_vec(),
            Some(keep) => {
                let mut kept: Vec<Keep> = keep.iter().map(|k| *k.get_ref()).collect();
                kept.sort();
                kept.dedup();
                kept
            }
        };
        let deviation_bound = raw.deviation_bound.as_ref().map(|bound| {
            let value = *bound.get_ref();
            if !(value > 0.0 && value.is_finite()) {
                c.at(
                    bound.span(),
                    format!("deviation_bound must be > 0 (m), got {value}"),
                );
            }
            value
        });
        let mut cases = Vec::new();
        if raw.cases.is_empty() {
            c.error("no [[cases]]: a sweep needs at least one block of cases");
        }
        let base = match &raw.run {
            None => Base::Missing,
            Some(name) => match scene.run(name.get_ref()) {
                Ok(run) => Base::Run(run),
                Err(e) => {
                    c.at(name.span(), e.to_string());
                    Base::Unknown
                }
            },
        };
        let mut first: HashMap<String, usize> = HashMap::new();
        for block in &raw.cases {
            for mut case in block_cases(&mut c, block, base, &scene) {
                case.index = cases.len();
                if let Some(k) = first.insert(case.id.clone(), case.index) {
                    c.at(
                        block.span(),
                        format!(
                            "case {} ({}) repeats case {k}: each case once",
                            case.index,
                            case.label()
                        ),
                    );
                }
                cases.push(case);
            }
        }
        let mut variants = BTreeMap::new();
        for case in &cases {
            let Some(name) = &case.run.scene else {
                continue;
            };
            if variants.contains_key(name) {
                continue;
            }
            match crate::find_scene(name).and_then(|p| Scene::load(&p)) {
                Ok(variant) => {
                    variants.insert(name.clone(), variant);
                }
                Err(e) => c.error(format!(
                    "case {} ({}): its scene `{name}` does not load: {e}",
                    case.index,
                    case.label()
                )),
            }
        }
        let mut canonical = format!(
            "{scene:?}\n{}\nkeep={keep:?}\ndeviation_bound={deviation_bound:?}\n",
            settings.canonical()
        );
        for (name, variant) in &variants {
            canonical += &format!("variant {name}: {variant:?}\n");
        }
        for case in &cases {
            canonical += &case.label();
            canonical.push('\n');
        }
        c.finish(Sweep {
            file: path.to_path_buf(),
            scene_file,
            scene,
            settings,
            keep,
            deviation_bound,
            cases,
            variants,
            fingerprint: format!("{:016x}", fnv1a(canonical.as_bytes())),
        })
    }

    /// The scene `case` is simulated on: its run's variant, else the sweep's scene.
    pub fn scene_of(&self, case: &Case) -> &Scene {
        case.run
            .scene
            .as_ref()
            .and_then(|name| self.variants.get(name))
            .unwrap_or(&self.scene)
    }
}

/// A single error of `file`, at `location` when known.
fn single_error(file: &str, location: Option<Location>, message: String) -> SpecErrors {
    SpecErrors {
        errors: vec![SpecError {
            file: file.to_string(),
            location,
            message,
        }],
    }
}

/// The scene file a sweep names: a file relative to the sweep's folder, else a shipped scene.
fn scene_file(sweep: &Path, scene: &str) -> Result<PathBuf, String> {
    let relative = sweep.parent().unwrap_or(Path::new("")).join(scene);
    if relative.is_file() {
        return Ok(relative);
    }
    crate::find_scene(scene).map_err(|_| {
        format!(
            "scene \"{scene}\": no such file beside the sweep and no shipped scene of that name; \
             shipped: {}",
            crate::scene_names().join(", ")
        )
    })
}

/// The `[settings]` section, range-checked.
fn settings(c: &mut Collector, raw: &RawSettings, file: &str, source: &str) -> SweepSettings {
    let located = |v: &Option<Spanned<String>>| {
        v.as_ref().map(|v| Located {
            value: v.get_ref().clone(),
            file: file.to_string(),
            location: Location::of_offset(source, v.span().start),
        })
    };
    let mut positive = |key: &str, v: &Option<Spanned<f64>>| {
        let v = v.as_ref()?;
        let value = *v.get_ref();
        if !(value > 0.0 && value.is_finite()) {
            c.at(
                v.span(),
                format!("settings: {key} must be > 0, got {value}"),
            );
        }
        Some(value)
    };
    let tol = positive("tol", &raw.tol);
    let step = positive("step", &raw.step);
    let output_interval = positive("output_interval", &raw.output_interval);
    if let (Some(_), Some(s)) = (&raw.tol, &raw.step) {
        c.at(
            s.span(),
            "settings: give tol (adaptive steps) or step (fixed step), not both",
        );
    }
    let mut gain = |key: &str, v: &Option<Spanned<f64>>| {
        let v = v.as_ref()?;
        let value = *v.get_ref();
        if !(value >= 0.0 && value.is_finite()) {
            c.at(
                v.span(),
                format!("settings: {key} must be finite and ≥ 0, got {value}"),
            );
        }
        Some(value)
    };
    let baumgarte = [
        gain("baumgarte_alpha", &raw.baumgarte_alpha),
        gain("baumgarte_beta", &raw.baumgarte_beta),
    ];
    SweepSettings {
        integrator: located(&raw.integrator),
        constraints: located(&raw.constraints),
        model: located(&raw.model),
        tol,
        step,
        output_interval,
        baumgarte,
    }
}

/// The top-level `run`, the base of blocks without a `run` axis.
#[derive(Clone, Copy)]
enum Base<'s> {
    /// Not given.
    Missing,
    /// Given, but the scene has no such run (reported once).
    Unknown,
    /// The scene's run of that name.
    Run(&'s Run),
}

/// One value of an axis.
#[derive(Clone, Debug, PartialEq)]
enum AxisValue {
    /// A base run's name.
    Run(String),
    /// An override.
    Set(Override),
}

/// How an axis reads its values.
enum AxisType {
    /// Run names.
    Run,
    /// Numbers.
    Number(fn(f64) -> Override),
    /// Non-negative integers.
    Integer(fn(u64) -> Override),
    /// Names of a setting's choices.
    Choice(fn(&str) -> Result<Override, String>),
}

/// The axis called `name`, `None` if there is none.
fn axis_type(name: &str) -> Option<AxisType> {
    Some(match name {
        RUN_AXIS => AxisType::Run,
        "t_end" => AxisType::Number(Override::TEnd),
        "period" => AxisType::Number(Override::Period),
        "lag" => AxisType::Number(Override::Lag),
        "kp" => AxisType::Number(Override::Kp),
        "kv" => AxisType::Number(Override::Kv),
        "reference" => AxisType::Choice(|s| choice(s).map(Override::Ideal)),
        "servo" => AxisType::Choice(|s| choice(s).map(Override::Servo)),
        "feedforward" => AxisType::Choice(|s| choice(s).map(Override::Feedforward)),
        "measurement_noise" => AxisType::Number(Override::MeasurementNoise),
        "wind_scale" => AxisType::Number(Override::WindScale),
        "seed" => AxisType::Integer(Override::Seed),
        _ => return None,
    })
}

/// The axes in grid order: `run`, then the overrides.
fn axis_names() -> impl Iterator<Item = &'static str> {
    std::iter::once(RUN_AXIS).chain(Override::NAMES)
}

/// A setting's choice by its name in a scene file (serde's message lists the choices).
fn choice<T: DeserializeOwned>(name: &str) -> Result<T, String> {
    T::deserialize(name.into_deserializer()).map_err(|e: de::value::Error| e.to_string())
}

impl AxisType {
    /// One value, checked.
    fn value(&self, name: &str, scalar: &Scalar) -> Result<AxisValue, String> {
        let value = match (self, scalar) {
            (AxisType::Run, Scalar::Text(s)) => return Ok(AxisValue::Run(s.clone())),
            (AxisType::Number(make), Scalar::Float(x)) => make(*x),
            (AxisType::Number(make), Scalar::Integer(i)) => make(*i as f64),
            (AxisType::Integer(make), Scalar::Integer(i)) => match u64::try_from(*i) {
                Ok(i) => make(i),
                Err(_) => return Err(format!("{name} must be ≥ 0, got {i}")),
            },
            (AxisType::Choice(make), Scalar::Text(s)) => make(s)?,
            (_, other) => {
                let expected = match self {
                    AxisType::Run => "a run's name",
                    AxisType::Number(_) => "a number",
                    AxisType::Integer(_) => "an integer",
                    AxisType::Choice(_) => "a name",
                };
                return Err(format!("{name}: expected {expected}, got {other}"));
            }
        };
        value.check()?;
        Ok(AxisValue::Set(value))
    }

    /// The values of a range.
    fn range(&self, name: &str, range: &RawRange) -> Result<Vec<Scalar>, String> {
        let number = |s: &Scalar| match *s {
            Scalar::Float(x) => Some(x),
            Scalar::Integer(i) => Some(i as f64),
            _ => None,
        };
        match self {
            AxisType::Integer(_) => {
                let (Scalar::Integer(from), Scalar::Integer(to)) = (&range.from, &range.to) else {
                    return Err(format!(
                        "{name}: a range of integers needs integer from and to"
                    ));
                };
                if range.steps.is_some() || range.spacing.is_some() {
                    return Err(format!(
                        "{name}: an integer range takes every integer from..to; \
                         drop steps and spacing"
                    ));
                }
                if from > to {
                    return Err(format!("{name}: range from {from} to {to} is empty"));
                }
                Ok((*from..=*to).map(Scalar::Integer).collect())
            }
            AxisType::Number(_) => {
                let (Some(from), Some(to)) = (number(&range.from), number(&range.to)) else {
                    return Err(format!("{name}: a range needs numbers from and to"));
                };
                let steps = range.steps.ok_or_else(|| {
                    format!("{name}: a range of numbers needs steps (the count, ≥ 2)")
                })?;
                if steps < 2 || from == to {
                    return Err(format!(
                        "{name}: a range needs steps ≥ 2 and from ≠ to, got {steps} steps \
                         from {from} to {to}"
                    ));
                }
                let log = range.spacing == Some(Spacing::Log);
                if log && !(from > 0.0 && to > 0.0) {
                    return Err(format!(
                        "{name}: a log range needs from and to > 0, got {from} and {to}"
                    ));
                }
                let last = (steps - 1) as f64;
                Ok((0..steps)
                    .map(|k| {
                        let f = k as f64 / last;
                        let x = match (k, log) {
                            (0, _) => from,
                            (k, _) if k == steps - 1 => to,
                            (_, true) => from * (to / from).powf(f),
                            (_, false) => from + (to - from) * f,
                        };
                        Scalar::Float(round_significant(x))
                    })
                    .collect())
            }
            AxisType::Run | AxisType::Choice(_) => {
                Err(format!("{name}: a range needs a numeric axis; give a list"))
            }
        }
    }
}

/// `x` rounded to [`RANGE_DIGITS`] significant digits.
fn round_significant(x: f64) -> f64 {
    format!("{x:.*e}", RANGE_DIGITS - 1).parse().unwrap_or(x)
}

/// One axis of a block: its name, where it is written and its values.
struct Axis {
    name: &'static str,
    span: Range<usize>,
    values: Vec<AxisValue>,
}

/// The cases of one `[[cases]]` block, checked against the scene (their indices are set by the
/// caller).
fn block_cases(
    c: &mut Collector,
    block: &Spanned<RawBlock>,
    base: Base,
    scene: &Scene,
) -> Vec<Case> {
    let mut axes = Vec::new();
    let mut zip = None;
    let mut failed = false;
    let mut entries: Vec<_> = block.get_ref().iter().collect();
    entries.sort_by_key(|(key, _)| key.span().start);
    for (key, value) in entries {
        if key.get_ref() == ZIP_KEY {
            zip = Some((key, value));
            continue;
        }
        let Some(name) = axis_names().find(|n| n == key.get_ref()) else {
            c.at(
                key.span(),
                format!(
                    "unknown axis `{}`; the axes are {} (and `{ZIP_KEY}` groups them)",
                    key.get_ref(),
                    axis_names().collect::<Vec<_>>().join(", ")
                ),
            );
            failed = true;
            continue;
        };
        match axis_values(c, name, value) {
            Some(values) => axes.push(Axis {
                name,
                span: value.span(),
                values,
            }),
            None => failed = true,
        }
    }
    if failed {
        return Vec::new();
    }
    axes.sort_by_key(|a| axis_names().position(|n| n == a.name));
    let Some(dimensions) = dimensions(c, &axes, zip) else {
        return Vec::new();
    };
    let runs = base_runs(c, block, &axes, base, scene);
    if runs.is_empty() {
        return Vec::new();
    }
    if !check_sections(c, &axes, &runs) {
        return Vec::new();
    }

    let mut cases = Vec::new();
    for combination in product(&dimensions) {
        let mut base_run = match base {
            Base::Run(run) => Some(run),
            Base::Missing | Base::Unknown => None,
        };
        let mut overrides = Vec::new();
        for value in combination {
            match value {
                // an unknown run was reported by `base_runs`
                AxisValue::Run(name) => base_run = scene.run(name).ok(),
                AxisValue::Set(o) => overrides.push(*o),
            }
        }
        overrides.sort_by_key(|o| Override::NAMES.iter().position(|n| *n == o.name()));
        let Some(base_run) = base_run else {
            continue;
        };
        match base_run.with_overrides(&overrides) {
            Ok(run) => cases.push(Case::new(base_run, overrides, run)),
            Err(e) => {
                let label = Case::new(base_run, overrides, base_run.clone()).label();
                c.at(block.span(), format!("case {label}: {e}"));
            }
        }
    }
    cases
}

/// The values of axis `name`, checked (`None` after reporting a problem).
fn axis_values(c: &mut Collector, name: &str, raw: &Spanned<RawAxis>) -> Option<Vec<AxisValue>> {
    let axis_type = axis_type(name)?;
    let scalars: Vec<(Scalar, Range<usize>)> = match raw.get_ref() {
        RawAxis::One(s) => vec![(s.clone(), raw.span())],
        RawAxis::List(list) => list
            .iter()
            .map(|s| (s.get_ref().clone(), s.span()))
            .collect(),
        RawAxis::Range(range) => match axis_type.range(name, range) {
            Ok(values) => values.into_iter().map(|s| (s, raw.span())).collect(),
            Err(e) => {
                c.at(raw.span(), e);
                return None;
            }
        },
    };
    if scalars.is_empty() {
        c.at(raw.span(), format!("{name}: the axis has no values"));
        return None;
    }
    let mut values = Vec::new();
    let mut ok = true;
    for (scalar, span) in &scalars {
        match axis_type.value(name, scalar) {
            Ok(v) => values.push(v),
            Err(e) => {
                c.at(span.clone(), e);
                ok = false;
            }
        }
    }
    ok.then_some(values)
}

/// The block's grid dimensions, in the order of `axes`: each a list of value tuples (one value,
/// or one per axis of the zipped group, which sits at the place of its first axis).
fn dimensions(
    c: &mut Collector,
    axes: &[Axis],
    zip: Option<(&Spanned<String>, &Spanned<RawAxis>)>,
) -> Option<Vec<Vec<Vec<AxisValue>>>> {
    let zipped = match zip {
        Some((key, names)) => zip_group(c, axes, key, names)?,
        None => Vec::new(),
    };
    let mut dimensions = Vec::new();
    for axis in axes {
        if !zipped.iter().any(|z| z.name == axis.name) {
            dimensions.push(axis.values.iter().map(|v| vec![v.clone()]).collect());
        } else if zipped[0].name == axis.name {
            dimensions.push(
                (0..axis.values.len())
                    .map(|k| zipped.iter().map(|a| a.values[k].clone()).collect())
                    .collect(),
            );
        }
    }
    Some(dimensions)
}

/// Every combination of one tuple of each dimension, the last dimension varying fastest.
fn product(dimensions: &[Vec<Vec<AxisValue>>]) -> Vec<Vec<&AxisValue>> {
    dimensions
        .iter()
        .fold(vec![Vec::new()], |partial, dimension| {
            partial
                .iter()
                .flat_map(|p| {
                    dimension
                        .iter()
                        .map(move |tuple| p.iter().copied().chain(tuple).collect())
                })
                .collect()
        })
}

/// The axes `zip = [..]` names, in the order of `axes`, checked: at least two axes of the block,
/// each once, with as many values each.
fn zip_group<'a>(
    c: &mut Collector,
    axes: &'a [Axis],
    key: &Spanned<String>,
    names: &Spanned<RawAxis>,
) -> Option<Vec<&'a Axis>> {
    let RawAxis::List(names) = names.get_ref() else {
        c.at(key.span(), "zip: expected a list of axis names");
        return None;
    };
    let mut named: Vec<&str> = Vec::new();
    for name in names {
        match name.get_ref() {
            Scalar::Text(n) if named.contains(&n.as_str()) => {
                c.at(name.span(), format!("zip: `{n}` is listed twice"));
                return None;
            }
            Scalar::Text(n) if axes.iter().any(|a| a.name == n) => named.push(n),
            other => {
                c.at(
                    name.span(),
                    format!("zip: {other} is no axis of this block"),
                );
                return None;
            }
        }
    }
    let group: Vec<&Axis> = axes.iter().filter(|a| named.contains(&a.name)).collect();
    if group.len() < 2 {
        c.at(key.span(), "zip: name at least two axes of the block");
        return None;
    }
    if group
        .iter()
        .any(|a| a.values.len() != group[0].values.len())
    {
        let lengths: Vec<String> = group
            .iter()
            .map(|a| format!("{} has {}", a.name, a.values.len()))
            .collect();
        c.at(
            key.span(),
            format!(
                "zip: zipped axes need as many values each; {}",
                lengths.join(", ")
            ),
        );
        return None;
    }
    Some(group)
}

/// The runs a block's cases start from, each checked to exist (reported where it is named).
fn base_runs<'s>(
    c: &mut Collector,
    block: &Spanned<RawBlock>,
    axes: &[Axis],
    base: Base<'s>,
    scene: &'s Scene,
) -> Vec<&'s Run> {
    let Some(axis) = axes.iter().find(|a| a.name == RUN_AXIS) else {
        return match base {
            Base::Run(run) => vec![run],
            Base::Unknown => Vec::new(),
            Base::Missing => {
                c.at(
                    block.span(),
                    "no run: give `run = \"NAME\"` at the top of the file or a `run` axis",
                );
                Vec::new()
            }
        };
    };
    let mut runs = Vec::new();
    for value in &axis.values {
        if let AxisValue::Run(name) = value {
            match scene.run(name) {
                Ok(run) => runs.push(run),
                Err(e) => c.at(axis.span.clone(), e.to_string()),
            }
        }
    }
    runs
}

/// Reports, at the axis, an override that a base run has no section for (a controller setting on
/// a run without controller, a wind setting without wind); `false` if there was one.
fn check_sections(c: &mut Collector, axes: &[Axis], runs: &[&Run]) -> bool {
    let mut ok = true;
    for axis in axes {
        let Some(AxisValue::Set(o)) = axis.values.first() else {
            continue;
        };
        for run in runs {
            if let Err(section) = o.set(&mut (*run).clone()) {
                c.at(
                    axis.span.clone(),
                    format!(
                        "{}: run \"{}\" has no {section} (it needs {section} = true)",
                        axis.name, run.name
                    ),
                );
                ok = false;
            }
        }
    }
    ok
}

/// The whole file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSweep {
    scene: Spanned<String>,
    run: Option<Spanned<String>>,
    keep: Option<Vec<Spanned<Keep>>>,
    deviation_bound: Option<Spanned<f64>>,
    #[serde(default)]
    settings: RawSettings,
    #[serde(default)]
    cases: Vec<Spanned<RawBlock>>,
}

/// `[settings]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSettings {
    integrator: Option<Spanned<String>>,
    constraints: Option<Spanned<String>>,
    model: Option<Spanned<String>>,
    tol: Option<Spanned<f64>>,
    step: Option<Spanned<f64>>,
    output_interval: Option<Spanned<f64>>,
    baumgarte_alpha: Option<Spanned<f64>>,
    baumgarte_beta: Option<Spanned<f64>>,
}

/// A `[[cases]]` block: axis name → values (and `zip`).
type RawBlock = BTreeMap<Spanned<String>, Spanned<RawAxis>>;

/// An axis as written: one value, a list or a range table.
#[derive(Clone, Debug)]
enum RawAxis {
    One(Scalar),
    List(Vec<Spanned<Scalar>>),
    Range(RawRange),
}

/// `{ from, to, steps, spacing }`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRange {
    from: Scalar,
    to: Scalar,
    steps: Option<usize>,
    spacing: Option<Spacing>,
}

/// How a range of numbers is spaced.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
enum Spacing {
    Linear,
    Log,
}

/// One value as written.
#[derive(Clone, Debug, PartialEq)]
enum Scalar {
    Integer(i64),
    Float(f64),
    Text(String),
    Bool(bool),
}

impl fmt::Display for Scalar {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Scalar::Integer(i) => write!(f, "{i}"),
            Scalar::Float(x) => write!(f, "{x}"),
            Scalar::Text(s) => write!(f, "\"{s}\""),
            Scalar::Bool(b) => write!(f, "{b}"),
        }
    }
}

/// Visits one TOML scalar.
struct ScalarVisitor;

impl<'de> Visitor<'de> for ScalarVisitor {
    type Value = Scalar;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a number, a string or a boolean")
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> Result<Scalar, E> {
        Ok(Scalar::Integer(v))
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> Result<Scalar, E> {
        i64::try_from(v)
            .map(Scalar::Integer)
            .map_err(|_| E::custom(format!("integer {v} is too large")))
    }
    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Scalar, E> {
        Ok(Scalar::Float(v))
    }
    fn visit_str<E: de::Error>(self, v: &str) -> Result<Scalar, E> {
        Ok(Scalar::Text(v.to_string()))
    }
    fn visit_bool<E: de::Error>(self, v: bool) -> Result<Scalar, E> {
        Ok(Scalar::Bool(v))
    }
}

impl<'de> Deserialize<'de> for Scalar {
    fn deserialize<D: de::Deserializer<'de>>(d: D) -> Result<Scalar, D::Error> {
        d.deserialize_any(ScalarVisitor)
    }
}

/// Visits an axis: a scalar, a list of scalars or a range table.
struct AxisVisitor;

impl<'de> Visitor<'de> for AxisVisitor {
    type Value = RawAxis;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a value, a list of values or a range { from, to, steps }")
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> Result<RawAxis, E> {
        ScalarVisitor.visit_i64(v).map(RawAxis::One)
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> Result<RawAxis, E> {
        ScalarVisitor.visit_u64(v).map(RawAxis::One)
    }
    fn visit_f64<E: de::Error>(self, v: f64) -> Result<RawAxis, E> {
        ScalarVisitor.visit_f64(v).map(RawAxis::One)
    }
    fn visit_str<E: de::Error>(self, v: &str) -> Result<RawAxis, E> {
        ScalarVisitor.visit_str(v).map(RawAxis::One)
    }
    fn visit_bool<E: de::Error>(self, v: bool) -> Result<RawAxis, E> {
        ScalarVisitor.visit_bool(v).map(RawAxis::One)
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<RawAxis, A::Error> {
        let mut values = Vec::new();
        while let Some(v) = seq.next_element()? {
            values.push(v);
        }
        Ok(RawAxis::List(values))
    }
    fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<RawAxis, A::Error> {
        RawRange::deserialize(de::value::MapAccessDeserializer::new(map)).map(RawAxis::Range)
    }
}

impl<'de> Deserialize<'de> for RawAxis {
    fn deserialize<D: de::Deserializer<'de>>(d: D) -> Result<RawAxis, D::Error> {
        d.deserialize_any(AxisVisitor)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_override_is_an_axis_of_its_own_name() {
        for name in Override::NAMES {
            let axis = axis_type(name).unwrap_or_else(|| panic!("no axis {name}"));
            let scalar = match axis {
                AxisType::Number(_) => Scalar::Float(0.5),
                AxisType::Integer(_) => Scalar::Integer(3),
                AxisType::Choice(_) => Scalar::Text(
                    match name {
                        "reference" => "hold",
                        "servo" => "sampled",
                        _ => "model",
                    }
                    .into(),
                ),
                AxisType::Run => panic!("{name} is no run"),
            };
            match axis.value(name, &scalar) {
                Ok(AxisValue::Set(o)) => assert_eq!(o.name(), name),
                other => panic!("{name}: {other:?}"),
            }
        }
        assert!(axis_type("perod").is_none());
    }

    #[test]
    fn ranges_include_both_ends_and_round_to_twelve_digits() {
        let range = |from, to, steps, spacing| RawRange {
            from: Scalar::Float(from),
            to: Scalar::Float(to),
            steps: Some(steps),
            spacing,
        };
        let axis = AxisType::Number(Override::Period);
        assert_eq!(
            axis.range("period", &range(0.1, 0.4, 4, None)),
            Ok(vec![0.1, 0.2, 0.3, 0.4]
                .into_iter()
                .map(Scalar::Float)
                .collect::<Vec<_>>())
        );
        assert_eq!(
            axis.range("period", &range(0.01, 10.0, 4, Some(Spacing::Log))),
            Ok(vec![0.01, 0.1, 1.0, 10.0]
                .into_iter()
                .map(Scalar::Float)
                .collect::<Vec<_>>())
        );
        let seeds = AxisType::Integer(Override::Seed).range(
            "seed",
            &RawRange {
                from: Scalar::Integer(1),
                to: Scalar::Integer(4),
                steps: None,
                spacing: None,
            },
        );
        assert_eq!(seeds, Ok((1..=4).map(Scalar::Integer).collect::<Vec<_>>()));
    }
}
