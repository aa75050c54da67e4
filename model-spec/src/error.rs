//! Spec errors: each names the file and, when the source location is known, the line and column;
//! otherwise the message names the body, joint or element and the offending number.

use std::fmt;
use std::ops::Range;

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

/// Collects errors for one file.
pub(crate) struct Collector<'a> {
    file: String,
    source: &'a str,
    errors: Vec<SpecError>,
}

impl<'a> Collector<'a> {
    pub(crate) fn new(file: String, source: &'a str) -> Self {
        Collector {
            file,
            source,
            errors: Vec::new(),
        }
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
