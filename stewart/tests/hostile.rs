//! Hostile input never panics: property-based tests that mutate the shipped scenes, a state file,
//! the shipped sweep files and the shipped load record (delete keys, swap types, NaN, ±inf,
//! 1e308, negative values, empty and huge arrays, duplicated entries, unicode, deep nesting, cut
//! text). Every case is a valid input or an error that names the file; a scene that loads is also
//! taken through `stewart check`'s path (constraints, Jacobian, statics, one evaluation of
//! Eq. (3)). Each case runs under a deadline, so a hang fails the test instead of stalling it.
//!
//! `PROPTEST_CASES` sets the number of cases per test (default 48, seconds in CI); e.g.
//! `PROPTEST_CASES=5000 cargo test -p stewart --release --test hostile` for a longer run.

use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::Duration;

use proptest::prelude::*;
use proptest::sample::Index;
use proptest::test_runner::{Config, TestRunner};
use toml::Value;

use model_spec::Scene;
use runtime::model::Model;
use runtime::model_choice::SceneModels;
use runtime::statics::static_actuator_forces;
use stewart::state_file::StateFile;

/// Cases per test unless `PROPTEST_CASES` says otherwise.
const DEFAULT_CASES: u32 = 48;

/// Longest a single case may take before it counts as a hang.
const DEADLINE: Duration = Duration::from_secs(60);

fn config() -> Config {
    let cases = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(DEFAULT_CASES);
    Config {
        cases,
        failure_persistence: None,
        ..Config::default()
    }
}

/// Runs `case` on its own thread and waits at most [`DEADLINE`]: its panic or its hang is a
/// failure of the property (with what it was given).
fn bounded(what: &str, case: impl FnOnce() -> Result<(), String> + Send + 'static) {
    let (send, receive) = mpsc::channel();
    let worker = std::thread::spawn(move || {
        let _ = send.send(case());
    });
    match receive.recv_timeout(DEADLINE) {
        Ok(Ok(())) => {}
        Ok(Err(message)) => panic!("{message}\ninput: {what}"),
        Err(mpsc::RecvTimeoutError::Timeout) => panic!("no answer after {DEADLINE:?}: {what}"),
        Err(mpsc::RecvTimeoutError::Disconnected) => {
            let _ = worker.join();
            panic!("panicked on: {what}");
        }
    }
}

/// One change to a TOML or JSON tree.
#[derive(Clone, Debug)]
enum Mutation {
    /// Remove the value (a key of a table, an entry of an array).
    Delete,
    /// Put this in its place.
    Replace(Replacement),
    /// Repeat an entry of an array (duplicate names, for arrays of tables).
    Duplicate,
}

/// What a value is replaced by.
#[derive(Clone, Debug)]
enum Replacement {
    Float(f64),
    Integer(i64),
    Text(String),
    Bool,
    EmptyArray,
    EmptyTable,
    /// An array of this many numbers.
    HugeArray(usize),
    /// An array nested this deep.
    Nested(usize),
}

fn replacement() -> impl Strategy<Value = Replacement> {
    prop_oneof![
        prop::sample::select(vec![
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            1e308,
            -1e308,
            -1.0,
            0.0,
            -0.0,
            1e-320,
            f64::MIN_POSITIVE,
        ])
        .prop_map(Replacement::Float),
        prop::sample::select(vec![0, -1, i64::MAX, i64::MIN, 1 << 40])
            .prop_map(Replacement::Integer),
        prop::sample::select(vec![
            String::new(),
            "ground".to_string(),
            "bøb ☃ 𝄞".to_string(),
            "\u{0}\u{7f}\u{202e}".to_string(),
            "x".repeat(10_000),
            "nan".to_string(),
        ])
        .prop_map(Replacement::Text),
        Just(Replacement::Bool),
        Just(Replacement::EmptyArray),
        Just(Replacement::EmptyTable),
        prop::sample::select(vec![7usize, 1000, 100_000]).prop_map(Replacement::HugeArray),
        prop::sample::select(vec![2usize, 20, 100]).prop_map(Replacement::Nested),
    ]
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        2 => Just(Mutation::Delete),
        5 => replacement().prop_map(Mutation::Replace),
        1 => Just(Mutation::Duplicate),
    ]
}

/// A step of a path into a tree: a key of a table or an index of an array.
#[derive(Clone, Debug)]
enum Step {
    Key(String),
    At(usize),
}

/// Every path into a TOML tree (the root excluded).
fn toml_paths(value: &Value, prefix: &mut Vec<Step>, out: &mut Vec<Vec<Step>>) {
    let children: Vec<(Step, &Value)> = match value {
        Value::Table(t) => t.iter().map(|(k, v)| (Step::Key(k.clone()), v)).collect(),
        Value::Array(a) => a
            .iter()
            .enumerate()
            .map(|(i, v)| (Step::At(i), v))
            .collect(),
        _ => Vec::new(),
    };
    for (step, child) in children {
        prefix.push(step);
        out.push(prefix.clone());
        toml_paths(child, prefix, out);
        prefix.pop();
    }
}

fn toml_replacement(r: &Replacement) -> Value {
    match r {
        Replacement::Float(v) => Value::Float(*v),
        Replacement::Integer(v) => Value::Integer(*v),
        Replacement::Text(v) => Value::String(v.clone()),
        Replacement::Bool => Value::Boolean(true),
        Replacement::EmptyArray => Value::Array(Vec::new()),
        Replacement::EmptyTable => Value::Table(toml::Table::new()),
        Replacement::HugeArray(n) => Value::Array(vec![Value::Float(1.0); *n]),
        Replacement::Nested(depth) => {
            (0..*depth).fold(Value::Float(1.0), |v, _| Value::Array(vec![v]))
        }
    }
}

/// Applies `mutation` at `path` of `root`.
fn mutate_toml(root: &mut Value, path: &[Step], mutation: &Mutation) {
    let Some((last, parents)) = path.split_last() else {
        return;
    };
    let mut parent = root;
    for step in parents {
        parent = match (step, parent) {
            (Step::Key(k), Value::Table(t)) => t.get_mut(k).expect("a path of the tree"),
            (Step::At(i), Value::Array(a)) => &mut a[*i],
            _ => return,
        };
    }
    match (last, parent, mutation) {
        (Step::Key(k), Value::Table(t), Mutation::Delete) => {
            t.remove(k);
        }
        (Step::At(i), Value::Array(a), Mutation::Delete) => {
            a.remove(*i);
        }
        (Step::At(i), Value::Array(a), Mutation::Duplicate) => {
            let copy = a[*i].clone();
            a.insert(*i, copy);
        }
        (Step::Key(k), Value::Table(t), Mutation::Duplicate) => {
            // a table key cannot repeat: repeat its value under a new key instead
            let copy = t[k].clone();
            t.insert(format!("{k}_again"), copy);
        }
        (Step::Key(k), Value::Table(t), Mutation::Replace(r)) => {
            t.insert(k.clone(), toml_replacement(r));
        }
        (Step::At(i), Value::Array(a), Mutation::Replace(r)) => {
            a[*i] = toml_replacement(r);
        }
        _ => {}
    }
}

/// A change to a file's text: mutations of its tree, or a cut at a character.
#[derive(Clone, Debug)]
enum Edit {
    Tree(Vec<(Index, Mutation)>),
    Cut(Index),
    Insert(Index, String),
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        6 => prop::collection::vec((any::<Index>(), mutation()), 1..4).prop_map(Edit::Tree),
        1 => any::<Index>().prop_map(Edit::Cut),
        1 => (any::<Index>(), prop::sample::select(vec![
            "\"".to_string(), "[".to_string(), "]]".to_string(), "=".to_string(),
            "\n[[bodies]]\n".to_string(), "é".to_string(), "\u{feff}".to_string(),
        ])).prop_map(|(i, s)| Edit::Insert(i, s)),
    ]
}

/// `text` cut or grown at a character boundary chosen by `at`.
fn at_char(text: &str, at: &Index) -> usize {
    let boundaries: Vec<usize> = text
        .char_indices()
        .map(|(i, _)| i)
        .chain([text.len()])
        .collect();
    boundaries[at.index(boundaries.len())]
}

/// The TOML `text` changed by `edit` (a tree that no longer prints stays as it was).
fn edited_toml(text: &str, edit: &Edit) -> String {
    match edit {
        Edit::Cut(at) => text[..at_char(text, at)].to_string(),
        Edit::Insert(at, s) => {
            let k = at_char(text, at);
            format!("{}{s}{}", &text[..k], &text[k..])
        }
        Edit::Tree(mutations) => {
            let mut root: Value = toml::from_str(text).expect("a shipped file parses");
            for (at, mutation) in mutations {
                let mut paths = Vec::new();
                toml_paths(&root, &mut Vec::new(), &mut paths);
                if paths.is_empty() {
                    break;
                }
                mutate_toml(&mut root, &paths[at.index(paths.len())], mutation);
            }
            toml::to_string(&root).unwrap_or_else(|_| text.to_string())
        }
    }
}

fn shipped(relative: &str) -> (PathBuf, String) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join(relative);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{relative}: {e}"));
    (path, text)
}

/// The shipped scenes the scene mutations start from (small and large).
const SCENES: [&str; 4] = [
    "model-spec/scenes/pendulum.toml",
    "model-spec/scenes/conservative.toml",
    "model-spec/scenes/rigid-base.toml",
    "model-spec/scenes/fast-cabin.toml",
];

/// `stewart check`'s path on a scene that loaded: errors are fine, panics are not.
fn check_path(scene: &Scene) {
    let models = SceneModels::of(scene);
    let model = models.reference();
    let layout = model.layout();
    let q = scene.initial_coordinates();
    let mut phi = vec![0.0; layout.constraints()];
    model.constraints(&q, 0.0, &mut phi);
    let _ = model.jacobian_dense(&q, 0.0);
    let _ = static_actuator_forces(model, &q, 0.0);
    let (n, m) = (layout.coordinates(), layout.constraints());
    let qd = vec![0.0; n];
    let u = vec![0.0; layout.actuators()];
    let mut forces = vec![0.0; n];
    model.applied_forces(&q, &qd, 0.0, &u, &mut forces);
    let (mut qdd, mut lambda) = (vec![0.0; n], vec![0.0; m]);
    let _ = model.accelerations(&q, &qd, 0.0, &forces, &mut qdd, &mut lambda);
}

#[test]
fn mutated_scenes_load_or_name_the_file() {
    let scenes: Vec<(PathBuf, String)> = SCENES.iter().map(|s| shipped(s)).collect();
    let mut runner = TestRunner::new(config());
    let strategy = (any::<Index>(), edit());
    runner
        .run(&strategy, |(which, edit)| {
            let (path, text) = &scenes[which.index(scenes.len())];
            let mutated = edited_toml(text, &edit);
            let file = format!("mutated/{}", path.file_name().unwrap().to_string_lossy());
            let shown = format!("{file} after {edit:?}");
            bounded(&shown, move || {
                match Scene::from_toml_str(&mutated, Path::new(&file)) {
                    Ok(scene) => check_path(&scene),
                    Err(e) => {
                        for error in &e.errors {
                            if error.file != file {
                                return Err(format!("an error without the file: {error}"));
                            }
                        }
                    }
                }
                Ok(())
            });
            Ok(())
        })
        .unwrap_or_else(|e| panic!("{e}"));
}

#[test]
fn mutated_sweep_files_load_or_name_the_file() {
    let sweeps: Vec<(PathBuf, String)> = ["stewart/tests/sweeps/short.toml"]
        .iter()
        .map(|s| shipped(s))
        .collect();
    let mut runner = TestRunner::new(config());
    runner
        .run(&(any::<Index>(), edit()), |(which, edit)| {
            let (path, text) = &sweeps[which.index(sweeps.len())];
            let mutated = edited_toml(text, &edit);
            // in the shipped file's folder, so that its scene reference still resolves
            let file = path.with_file_name("mutated-sweep.toml");
            let shown = format!("{} after {edit:?}", file.display());
            bounded(&shown, move || {
                if let Err(e) = model_spec::sweep::Sweep::from_toml_str(&mutated, &file) {
                    let name = file.display().to_string();
                    if let Some(error) = e.errors.iter().find(|e| e.file != name) {
                        return Err(format!("an error without the file: {error}"));
                    }
                }
                Ok(())
            });
            Ok(())
        })
        .unwrap_or_else(|e| panic!("{e}"));
}

#[test]
fn mutated_load_records_load_or_name_the_file() {
    let (_, text) = shipped("model-spec/scenes/records/wind-sine.csv");
    let mut runner = TestRunner::new(config());
    let strategy = (
        any::<Index>(),
        prop::sample::select(vec![
            "", ",", "nan", "inf", "-1e308", "1e999", "\n", "t", "é", "0,0", "\"",
        ]),
        any::<bool>(),
    );
    runner
        .run(&strategy, |(at, insert, cut)| {
            let k = at_char(&text, &at);
            let mutated = if cut {
                format!("{}{insert}", &text[..k])
            } else {
                format!("{}{insert}{}", &text[..k], &text[k..])
            };
            let shown = format!("record with {insert:?} at {k} (cut: {cut})");
            bounded(&shown, move || {
                let file = Path::new("mutated/record.csv");
                if let Err(e) = model_spec::record::LoadRecord::from_csv_str(&mutated, file) {
                    if let Some(error) = e.errors.iter().find(|e| e.file != "mutated/record.csv") {
                        return Err(format!("an error without the file: {error}"));
                    }
                }
                Ok(())
            });
            Ok(())
        })
        .unwrap_or_else(|e| panic!("{e}"));
}

/// Every path into a JSON tree (the root excluded).
fn json_paths(value: &serde_json::Value, prefix: &mut Vec<Step>, out: &mut Vec<Vec<Step>>) {
    let children: Vec<(Step, &serde_json::Value)> = match value {
        serde_json::Value::Object(o) => o.iter().map(|(k, v)| (Step::Key(k.clone()), v)).collect(),
        serde_json::Value::Array(a) => a
            .iter()
            .enumerate()
            .map(|(i, v)| (Step::At(i), v))
            .collect(),
        _ => Vec::new(),
    };
    for (step, child) in children {
        prefix.push(step);
        out.push(prefix.clone());
        json_paths(child, prefix, out);
        prefix.pop();
    }
}

/// The JSON text of `replacement` (non-finite numbers as the words a hand-edited file may hold).
fn json_replacement(r: &Replacement) -> String {
    match r {
        Replacement::Float(v) if v.is_nan() => "NaN".to_string(),
        Replacement::Float(v) if v.is_infinite() => {
            format!("{}1e999", if *v < 0.0 { "-" } else { "" })
        }
        Replacement::Float(v) => format!("{v:?}"),
        Replacement::Integer(v) => v.to_string(),
        Replacement::Text(v) => serde_json::Value::String(v.clone()).to_string(),
        Replacement::Bool => "true".to_string(),
        Replacement::EmptyArray => "[]".to_string(),
        Replacement::EmptyTable => "{}".to_string(),
        Replacement::HugeArray(n) => format!("[{}1]", "1,".repeat(n - 1)),
        Replacement::Nested(depth) => format!("{}1{}", "[".repeat(*depth), "]".repeat(*depth)),
    }
}

#[test]
fn mutated_state_files_are_used_or_name_the_file() {
    let scene = Scene::from_toml_str(&shipped(SCENES[0]).1, Path::new("pendulum.toml"))
        .expect("the pendulum loads");
    let (n, k) = (scene.initial_coordinates().len(), scene.actuators.len());
    let valid = serde_json::to_value(StateFile {
        t: 0.5,
        q: Some(scene.initial_coordinates()),
        qd: Some(vec![0.0; n]),
        u: Some(vec![0.0; k]),
    })
    .expect("JSON");
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("hostile-states");
    std::fs::create_dir_all(&dir).expect("scratch folder");
    let mut runner = TestRunner::new(config());
    let strategy = (any::<Index>(), mutation(), any::<u32>());
    runner
        .run(&strategy, |(at, mutation, id)| {
            let mut paths = Vec::new();
            json_paths(&valid, &mut Vec::new(), &mut paths);
            let path = &paths[at.index(paths.len())];
            // the mutation is made on the text, so that NaN and 1e999 reach the parser
            let marker = "\"@@here@@\"";
            let mut tree = valid.clone();
            let mut target = &mut tree;
            for step in path {
                target = match (step, target) {
                    (Step::Key(key), serde_json::Value::Object(o)) => o.get_mut(key).unwrap(),
                    (Step::At(i), serde_json::Value::Array(a)) => &mut a[*i],
                    _ => unreachable!("paths come from the tree"),
                };
            }
            let text = match &mutation {
                Mutation::Replace(r) => {
                    *target = serde_json::Value::String("@@here@@".to_string());
                    tree.to_string().replace(marker, &json_replacement(r))
                }
                Mutation::Delete | Mutation::Duplicate => {
                    *target = serde_json::Value::Null;
                    tree.to_string()
                }
            };
            let file = dir.join(format!("state-{id}.json"));
            std::fs::write(&file, &text).expect("scratch file");
            let shown = format!("{mutation:?} at {path:?}");
            bounded(&shown, move || {
                let name = file.display().to_string();
                let result = StateFile::read(&file).and_then(|s| s.check(&file, n, k));
                let _ = std::fs::remove_file(&file);
                match result {
                    Err(e) if !e.to_string().starts_with(&name) => {
                        Err(format!("an error without the file: {e}"))
                    }
                    _ => Ok(()),
                }
            });
            Ok(())
        })
        .unwrap_or_else(|e| panic!("{e}"));
}
