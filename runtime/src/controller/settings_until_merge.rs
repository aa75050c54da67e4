//! TEMPORARY: the `[controller]` settings as model-spec's parser is about to define them
//! (`model_spec::settings::{Controller, Reference, Servo}`), same names and fields, so that this branch
//! compiles before that lands. Deleted at the merge; nothing else may grow here.

/// The sampled platform controller (`[controller]`; SCENE.md, Controller).
#[derive(Clone, Debug, PartialEq)]
pub struct Controller {
    /// Sampling period `T`, s.
    pub period: f64,
    /// Lag from a sample to the moment its result takes effect, s.
    pub lag: f64,
    /// Proportional gain `Kp`, N/m.
    pub kp: f64,
    /// Velocity gain `Kv`, N s/m.
    pub kv: f64,
    /// Standard deviation of the base-pose measurement noise, m (default 0: exact).
    pub measurement_noise: f64,
    /// Reference between updates (default `extrapolate`).
    pub reference: Reference,
    /// Where the PD law is evaluated (default `continuous`).
    pub servo: Servo,
}

/// The controller's reference between updates.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Reference {
    /// Follow the prediction polynomial of Eq. (16) between updates.
    #[default]
    Extrapolate,
    /// Hold `l̄`, `l̄̇` constant until the next update.
    Hold,
}

/// Where the PD part of the law is evaluated.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Servo {
    /// With the actual leg length and rate at every instant.
    #[default]
    Continuous,
    /// Only at the updates, then held (Eq. (23) read literally).
    Sampled,
}
