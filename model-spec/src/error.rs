//! Spec errors: each names the file and, when the source location is known, the line and column;
//! otherwise the message names the body, joint or element and the offending number.

use std::fmt;
use std::ops::Range;

use toml::de::{DeTable, DeValue};
use toml::Spanned;

/// A 1-based line and column (in characters) of a spec file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Location {
    /// Line, starting at 1.
    pub line: usize,
    /// Column in characters, starting at 1.
    pub column: usize,
}

impl Location {
    /// The location of the byte `offset` of `source` (clamped to its end).
    pub fn of_offset(source: &str, offset: usize) -> Location {
        let mut offset = offset.min(source.len());
        while !source.is_char_boundary(offset) {
            offset -= 1;
        }
        let before = &source[..offset];
        let line_start = before.rfind('\n').map_or(0, |i| i + 1);
        Location {
            line: before.matches('\n').count() + 1,
            column: before[line_start..].chars().count() + 1,
        }
    }
}

/// One problem in a spec file.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{file}{}: {message}", LocationSuffix(.location))]
pub struct SpecError {
    /// The file as given (or the scene name asked for).
    pub file: String,
    /// Where in the file, when known.
    pub location: Option<Location>,
    /// What is wrong, naming the element and the offending value.
    pub message: String,
}

/// Renders `:line:col` or nothing.
struct LocationSuffix<'a>(&'a Option<Location>);

impl fmt::Display for LocationSuffix<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.0 {
            Some(l) => write!(f, ":{}:{}", l.line, l.column),
            None => Ok(()),
        }
    }
}

/// Every problem found in a spec file, in the order found; `Display` prints one per line.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{}", Lines(.errors))]
pub struct SpecErrors {
    /// The errors (never empty when returned as an `Err`).
    pub errors: Vec<SpecError>,
}

/// Renders errors one per line.
struct Lines<'a>(&'a [SpecError]);

impl fmt::Display for Lines<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (k, e) in self.0.iter().enumerate() {
            if k > 0 {
                writeln!(f)?;
            }
            write!(f, "{e}")?;
        }
        Ok(())
    }
}

impl SpecErrors {
    /// A single error without a location.
    pub fn single(file: impl Into<String>, message: impl Into<String>) -> SpecErrors {
        SpecErrors {
            errors: vec![SpecError {
                file: file.into(),
                location: None,
                message: message.into(),
            }],
        }
    }
}

/// Where a value sits in a TOML file: keys of tables and indices of arrays, e.g. `bodies[2].mass`.
/// Checks that run on resolved values name the value by its path; the [`Collector`] finds its
/// place in the file.
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct KeyPath(Vec<Step>);

/// One step of a [`KeyPath`].
#[derive(Clone, Debug, PartialEq)]
enum Step {
    Key(&'static str),
    At(usize),
}

impl KeyPath {
    /// The path of the value at `key` of this table.
    pub(crate) fn key(&self, key: &'static str) -> KeyPath {
        let mut steps = self.0.clone();
        steps.push(Step::Key(key));
        KeyPath(steps)
    }

    /// The path of entry `index` of this array.
    pub(crate) fn at(&self, index: usize) -> KeyPath {
        let mut steps = self.0.clone();
        steps.push(Step::At(index));
        KeyPath(steps)
    }
}

/// The path of the top-level `key` of a file.
pub(crate) fn key(key: &'static str) -> KeyPath {
    KeyPath::default().key(key)
}

/// Collects errors for one file.
pub(crate) struct Collector<'a> {
    file: String,
    source: &'a str,
    /// The file's values with their places (`None` when it does not parse).
    tree: Option<Spanned<DeTable<'a>>>,
    errors: Vec<SpecError>,
}

impl<'a> Collector<'a> {
    pub(crate) fn new(file: String, source: &'a str) -> Self {
        Collector {
            file,
            source,
            tree: DeTable::parse(source).ok(),
            errors: Vec::new(),
        }
    }

    /// An error about the value at `path`: at that value, or, when the file does not give it
    /// (a default), at the nearest enclosing table or array it does give.
    pub(crate) fn at_value(&mut self, path: &KeyPath, message: impl Into<String>) {
        let location = self
            .span_of(path)
            .map(|span| Location::of_offset(self.source, span.start));
        self.push(location, message.into());
    }

    /// The span of the deepest value along `path` that the file gives.
    fn span_of(&self, path: &KeyPath) -> Option<Range<usize>> {
        let mut steps = path.0.iter();
        let Some(Step::Key(first)) = steps.next() else {
            return None;
        };
        let (_, mut node) = self
            .tree
            .as_ref()?
            .get_ref()
            .iter()
            .find(|(k, _)| k.get_ref().as_ref() == *first)?;
        for step in steps {
            let next = match (step, node.get_ref()) {
                (Step::Key(k), value @ DeValue::Table(_)) => value.get(*k),
                (Step::At(i), value @ DeValue::Array(_)) => value.get(*i),
                _ => None,
            };
            match next {
                Some(next) => node = next,
                None => break,
            }
        }
        Some(node.span())
    }

    /// An error at the start of the byte range `span`.
    pub(crate) fn at(&mut self, span: Range<usize>, message: impl Into<String>) {
        let location = Some(Location::of_offset(self.source, span.start));
        self.push(location, message.into());
    }

    /// An error without a location (the message names the element).
    pub(crate) fn error(&mut self, message: impl Into<String>) {
        self.push(None, message.into());
    }

    fn push(&mut self, location: Option<Location>, message: String) {
        self.errors.push(SpecError {
            file: self.file.clone(),
            location,
            message,
        });
    }

    pub(crate) fn is_empty(&self) -> bool {
        self.errors.is_empty()
    }

    /// `Ok(value)` when nothing was reported, else all the errors.
    pub(crate) fn finish<T>(self, value: T) -> Result<T, SpecErrors> {
        if self.errors.is_empty() {
            Ok(value)
        } else {
            Err(SpecErrors {
                errors: self.errors,
            })
        }
    }
}
