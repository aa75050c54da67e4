//! Run overrides as values: one change each to a resolved [`Run`] — its end time, a controller
//! setting or a wind setting (its record included) — and the range rules of those values. A scene
//! file's `[[runs]]` set them and a sweep ([`crate::sweep`]) varies them; both apply them with
//! [`Override::set`] and check them with [`Override::check`] and [`ControllerSpec::check_lag`].

use std::fmt;
use std::sync::Arc;

use crate::record::LoadRecord;
use crate::settings::{ControllerSpec, Feedforward, IdealMode, Run, Servo};

/// One change to a run, with its new value (units as in the scene file's `[[runs]]`).
#[derive(Clone, Debug, PartialEq)]
pub enum Override {
    /// End time, s (> 0).
    TEnd(f64),
    /// Controller: sampling period `T`, s (> 0).
    Period(f64),
    /// Controller: lag from a sample to its effect, s (≥ 0, at most the period).
    Lag(f64),
    /// Controller: position gain `Kp`, N/m (> 0).
    Kp(f64),
    /// Controller: velocity gain `Kv`, N s/m (> 0).
    Kv(f64),
    /// Controller: the ideal leg lengths between updates (key `reference`).
    Ideal(IdealMode),
    /// Controller: where the PD law is evaluated.
    Servo(Servo),
    /// Controller: feedforward force.
    Feedforward(Feedforward),
    /// Controller: standard deviation of the base-pose measurement noise, m (≥ 0).
    MeasurementNoise(f64),
    /// Wind: factor on the whole wind force (≥ 0).
    WindScale(f64),
    /// Wind: seed of the random phases.
    Seed(u64),
    /// Wind: the record its force is replayed from ([`Run::wind_record`]).
    WindRecord {
        /// The file as the scene or sweep file names it (relative to that file): the value's
        /// text in case labels, so that a case's id does not depend on where the sweep is read
        /// from.
        file: String,
        /// The record read from it.
        record: Arc<LoadRecord>,
    },
}

/// A section of a run that an override changes, which the run must have switched on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Section {
    /// `controller = true`.
    Controller,
    /// `wind = true`.
    Wind,
}

impl fmt::Display for Section {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Section::Controller => "controller",
            Section::Wind => "wind",
        })
    }
}

impl Override {
    /// The names of the overrides, as keys of a run and axes of a sweep, in the order in which a
    /// sweep's grid varies them (the first slowest).
    pub const NAMES: [&'static str; 12] = [
        "t_end",
        "period",
        "lag",
        "kp",
        "kv",
        "reference",
        "servo",
        "feedforward",
        "measurement_noise",
        "wind_scale",
        "seed",
        "wind_record",
    ];

    /// The key of this override in a run (one of [`Override::NAMES`]).
    pub fn name(&self) -> &'static str {
        match self {
            Override::TEnd(_) => "t_end",
            Override::Period(_) => "period",
            Override::Lag(_) => "lag",
            Override::Kp(_) => "kp",
            Override::Kv(_) => "kv",
            Override::Ideal(_) => "reference",
            Override::Servo(_) => "servo",
            Override::Feedforward(_) => "feedforward",
            Override::MeasurementNoise(_) => "measurement_noise",
            Override::WindScale(_) => "wind_scale",
            Override::Seed(_) => "seed",
            Override::WindRecord { .. } => "wind_record",
        }
    }

    /// Checks the value's range on its own (the lag against the period is checked by
    /// [`Run::with_overrides`], which knows both).
    pub fn check(&self) -> Result<(), String> {
        let (value, positive) = match *self {
            Override::TEnd(v) | Override::Period(v) | Override::Kp(v) | Override::Kv(v) => {
                (v, true)
            }
            Override::Lag(v) | Override::MeasurementNoise(v) | Override::WindScale(v) => (v, false),
            Override::Ideal(_)
            | Override::Servo(_)
            | Override::Feedforward(_)
            | Override::Seed(_)
            | Override::WindRecord { .. } => return Ok(()),
        };
        let name = self.name();
        match (positive, value.is_finite()) {
            (true, true) if value > 0.0 => Ok(()),
            (false, true) if value >= 0.0 => Ok(()),
            (true, _) => Err(format!("{name} must be > 0, got {value}")),
            (false, _) => Err(format!("{name} must be ≥ 0, got {value}")),
        }
    }

    /// Sets the value in `run`; `Err` names the section the run lacks for it.
    pub fn set(&self, run: &mut Run) -> Result<(), Section> {
        fn controller(run: &mut Run) -> Result<&mut ControllerSpec, Section> {
            run.controller.as_mut().ok_or(Section::Controller)
        }
        match *self {
            Override::WindRecord { ref record, .. } => {
                run.wind.as_ref().ok_or(Section::Wind)?;
                run.wind_record = Some(Arc::clone(record));
            }
            Override::TEnd(v) => run.t_end = v,
            Override::Period(v) => controller(run)?.period = v,
            Override::Lag(v) => controller(run)?.lag = v,
            Override::Kp(v) => controller(run)?.kp = v,
            Override::Kv(v) => controller(run)?.kv = v,
            Override::Ideal(v) => controller(run)?.ideal = v,
            Override::Servo(v) => controller(run)?.servo = v,
            Override::Feedforward(v) => controller(run)?.feedforward = v,
            Override::MeasurementNoise(v) => controller(run)?.measurement_noise = v,
            Override::WindScale(v) => match run.wind {
                Some(_) => run.wind_scale = v,
                None => return Err(Section::Wind),
            },
            Override::Seed(v) => run.wind.as_mut().ok_or(Section::Wind)?.seed = v,
        }
        Ok(())
    }
}

/// `name=value`, the value as written in a scene file (floats in Rust's shortest form that reads
/// back to the same number): the canonical text of case ids and labels.
impl fmt::Display for Override {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let name = self.name();
        match self {
            Override::TEnd(v)
            | Override::Period(v)
            | Override::Lag(v)
            | Override::Kp(v)
            | Override::Kv(v)
            | Override::MeasurementNoise(v)
            | Override::WindScale(v) => write!(f, "{name}={v}"),
            Override::Ideal(r) => write!(f, "{name}={}", r.name()),
            Override::Servo(s) => write!(f, "{name}={}", s.name()),
            Override::Feedforward(ff) => write!(f, "{name}={}", ff.name()),
            Override::Seed(s) => write!(f, "{name}={s}"),
            Override::WindRecord { file, .. } => write!(f, "{name}={file}"),
        }
    }
}

impl Run {
    /// This run with `overrides` applied in order. Errors name the run and the override: an
    /// override the run has nothing for (a controller setting on a run without controller, a wind
    /// setting without wind), a value out of range, or a lag longer than the period.
    pub fn with_overrides(&self, overrides: &[Override]) -> Result<Run, String> {
        let what = format!("run \"{}\"", self.name);
        let mut run = self.clone();
        for o in overrides {
            o.check().map_err(|e| format!("{what}: {e}"))?;
            o.set(&mut run).map_err(|section| {
                format!(
                    "{what}: {} needs {section} = true, and the run has none",
                    o.name()
                )
            })?;
        }
        if let Some(c) = &run.controller {
            c.check_lag().map_err(|e| format!("{what}: {e}"))?;
        }
        Ok(run)
    }
}

/// The range rules of a controller's numbers, those of its overrides.
impl ControllerSpec {
    /// Every range problem of the controller's numbers, with the key it is about: each value as
    /// [`Override::check`] says, then [`ControllerSpec::check_lag`].
    pub fn problems(&self) -> Vec<(&'static str, String)> {
        [
            Override::Period(self.period),
            Override::Kp(self.kp),
            Override::Kv(self.kv),
            Override::Lag(self.lag),
            Override::MeasurementNoise(self.measurement_noise),
        ]
        .iter()
        .filter_map(|o| o.check().err().map(|e| (o.name(), e)))
        .chain(self.check_lag().err().map(|e| ("lag", e)))
        .collect()
    }

    /// The lag must not exceed the period (a sample's result takes effect before the next).
    pub fn check_lag(&self) -> Result<(), String> {
        if self.lag > self.period && self.period > 0.0 {
            Err(format!(
                "lag {} s must not exceed the period {} s",
                self.lag, self.period
            ))
        } else {
            Ok(())
        }
    }
}
