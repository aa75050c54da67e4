//! The hybrid simulation loop: a run is a sequence of smooth segments between events.
//!
//! - Known-time events come from [`Events::next_time_event`] (the controller's samples and lags);
//!   the integrator stops exactly on each, [`Events::apply_time_event`] may change the state and the
//!   inputs, and the integrator restarts (a multistep method from its starter).
//! - State events are zeros of state functions: one per tension-only spring,
//!   `g = (l − l0) + (c/k) l̇` (the argument of the cable's `max(0, ·)`, in m: where the force's slope
//!   jumps, slack ↔ taut), and any the [`Events`] add. After every accepted step the loop compares their
//!   signs; a change is located on the step's dense output by the Illinois method to
//!   [`SimulationSettings::event_tolerance`], the step is discarded, the integrator re-integrates from
//!   the step's start to the root (so no step straddles the kink), and restarts there.
//! - Output samples every [`SimulationSettings::output_interval`] from the dense output of the final
//!   (not discarded) steps, handed to an [`Observer`] together with diagnostics; a sample at a step
//!   end is that step's state. With projection a sample inside a step is projected only when it is
//!   off the manifold by more than [`SAMPLE_TOLERANCE`] times the absolute tolerance, and then to
//!   within that; step ends are projected to the Newton tolerance.
//!
//! Diagnostics (max ‖Φ‖, ‖Φ_q q̇‖, |pᵀp − 1|, energy) are evaluated at every accepted step end and
//! every output sample: with projection, the largest ‖Φ‖ is within [`SAMPLE_TOLERANCE`] · atol.
//!
//! ```
//! use runtime::sim::{prepare_run, simulate, NoOutput, SimulationSettings, SAMPLE_TOLERANCE};
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let scene = model_spec::Scene::load(&model_spec::find_scene("pendulum")?)?;
//! let model = runtime::ReferenceModel::new(&scene);
//! let mut run = prepare_run(&model, &scene, &scene.settings.runs[0])?;
//! let settings = SimulationSettings { t_end: 1.0, ..SimulationSettings::default() };
//! let done = simulate(&model, &scene, &mut run.inputs, &run.start, &settings, &mut NoOutput)?;
//! assert_eq!(done.state.t, 1.0);
//! // projected (the default): the samples within SAMPLE_TOLERANCE · atol of the manifold
//! let atol = settings.step.atol;
//! assert!(done.diagnostics.max_constraint_residual <= SAMPLE_TOLERANCE * atol);
//! # Ok(())
//! # }
//! ```
//!
//! A controller plugs in by implementing [`Events`] (and so [`Inputs`]): its samples and lags are
//! time events, its forces come from [`Inputs::actuator_forces`], the wind from [`Inputs::add_forces`].
//!
//! The parts, in dependency order: [`SimulationSettings`] (settings.rs), [`Sample`] and
//! [`Observer`] (observer.rs), [`Inputs`], [`Events`] and [`ConstantInputs`] (inputs.rs),
//! [`Diagnostics`] and the monitor that measures them (diagnostics.rs), the state functions and
//! root location (state_events.rs), [`MechanismOde`] (ode.rs), [`State`] and [`prepare_run`]
//! (setup.rs), [`RunState`] and [`SimulationFailure`] (outcome.rs), and the loop (simulation.rs).

mod diagnostics;
mod experiment;
mod inputs;
mod observer;
mod ode;
mod outcome;
mod settings;
mod setup;
mod simulation;
mod state_events;
#[cfg(test)]
mod tests;

pub use diagnostics::{Diagnostics, EnergyDrift, StateEvent, StrokeReport};
pub use experiment::{
    prepare_experiment, prepare_experiment_sharing, Experiment, ExperimentError, ExperimentInputs,
};
pub use inputs::{ConstantInputs, Events, InputError, Inputs, StrokeSide};
pub use observer::{NoOutput, Observer, Sample};
pub use ode::MechanismOde;
pub use outcome::{BudgetExceeded, FailureKind, RunState, SimulationError, SimulationFailure};
pub use settings::{Budget, NewtonMatrix, SimulationSettings};
pub use setup::{prepare_run, PreparedRun, State};
pub use simulation::{simulate, REDUNDANT_ROWS_HOLD, SAMPLE_TOLERANCE};
