//! What acts on the mechanism besides its own force elements, each a state machine or a signal
//! that knows nothing of the integrator: the platform [`controller`] (prediction and PD law, sampled
//! with a lag), the [`wind`] on the base (synthesised, or a [`recorded`] load replayed), and the
//! seeded [`noise`] both draw from. `crate::sim::experiment` wires them into a run.

pub mod controller;
pub mod noise;
pub mod recorded;
pub mod wind;
