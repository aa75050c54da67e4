//! A load replayed from a record ([`model_spec::record`]): a force and a torque on a body's centre
//! of mass, world frame, interpolated linearly between the record's rows, times a scale factor. A
//! time the record does not cover (it does not repeat) is an error naming its file and the time.

use std::sync::Arc;

use model_spec::record::{LoadRecord, OutOfRange};
use model_spec::BodyRef;
use nalgebra::Vector3;

use crate::forces::{add_point_force, add_torque};

/// A record's load on one body, scaled; clones share the record.
#[derive(Clone, Debug, PartialEq)]
pub struct RecordedLoad {
    /// The body it acts on (index into the scene's bodies).
    body: usize,
    /// The record.
    record: Arc<LoadRecord>,
    /// Factor on force and torque.
    scale: f64,
}

impl RecordedLoad {
    /// The load of `record` on `body`'s centre of mass, times `scale`.
    pub fn new(body: usize, record: Arc<LoadRecord>, scale: f64) -> Self {
        RecordedLoad {
            body,
            record,
            scale,
        }
    }

    /// The force (N) and torque (N m) at `t` (s), world frame: the record's linear interpolation
    /// times the scale. Allocation-free.
    pub fn load(&self, t: f64) -> Result<([f64; 3], [f64; 3]), OutOfRange> {
        let (force, torque) = self.record.at(t)?;
        Ok((
            force.map(|f| self.scale * f),
            torque.map(|n| self.scale * n),
        ))
    }

    /// Adds the load's generalized force at `t` (s) to `out` (n entries, the layout of `q`).
    pub fn add_generalized_force(
        &self,
        q: &[f64],
        t: f64,
        out: &mut [f64],
    ) -> Result<(), OutOfRange> {
        let (force, torque) = self.load(t)?;
        let body = BodyRef::Body(self.body);
        add_point_force(q, body, &Vector3::zeros(), &Vector3::from(force), out);
        add_torque(q, body, &Vector3::from(torque), out);
        Ok(())
    }

    /// The body it acts on (index into the scene's bodies).
    pub fn body(&self) -> usize {
        self.body
    }

    /// The record.
    pub fn record(&self) -> &LoadRecord {
        &self.record
    }
}
