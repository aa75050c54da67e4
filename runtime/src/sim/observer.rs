//! What a run hands out as it goes: one [`Sample`] every output interval, to an [`Observer`].

/// One output sample.
#[derive(Clone, Copy, Debug)]
pub struct Sample<'a> {
    /// Time, s.
    pub t: f64,
    /// Coordinates.
    pub q: &'a [f64],
    /// Velocities.
    pub qd: &'a [f64],
    /// Actuator forces, N.
    pub u: &'a [f64],
    /// Max-norm of Φ.
    pub constraint_residual: f64,
    /// Total energy (kinetic + gravity + springs + conservative inputs), J.
    pub energy: f64,
}

/// Receives the output samples (e.g. the trajectory CSV).
pub trait Observer {
    /// One sample; an error stops the run.
    fn sample(&mut self, sample: &Sample<'_>) -> std::io::Result<()>;
}

/// An observer that keeps nothing.
pub struct NoOutput;

impl Observer for NoOutput {
    fn sample(&mut self, _sample: &Sample<'_>) -> std::io::Result<()> {
        Ok(())
    }
}
