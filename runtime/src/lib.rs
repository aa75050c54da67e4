//! `runtime` is the library that simulates a scene described by `model-spec`, for a program to
//! embed: it writes no files, draws no plots and has no command line (the `stewart` crate does
//! that). The [`Model`] trait gives the kernels of the Newton–Euler equations with Lagrange
//! multipliers (the seed paper's Eq. 3, Haug's formulation); the [`reference`](mod@reference)
//! assembler implements it at run time from Haug's closed forms, and the generated kernels (crate
//! `generated`, through [`GeneratedModel`]) implement it for each compiled scene.
//!
//! The modules, in dependency order: [`derivatives`] (the generated first derivatives of Eq. 3's
//! terms and the derivatives of the accelerations from them), [`model`] (the trait, sizes and names), [`state`] (reading a
//! state: positions, Euler parameters, world points, line lengths, poses), [`forces`] (point
//! forces, torques, loads and potentials, energy), [`sparse_solve`] (the generated kernels' method
//! of solving Eq. 3, at run time), [`reference`](mod@reference) and
//! [`generated_model`] (the two models), [`model_choice`] (which of them a scene runs on),
//! [`linalg`], [`statics`] (static actuator forces, assembly,
//! the controller's feedforward), [`reactions`], [`integrate`] (the integrators), [`constraints`]
//! (projection, partitioning, Baumgarte), [`control`] (controller, wind, noise) and [`sim`] (the
//! hybrid loop: inputs and events, state events, set-up, the paper's experiment).

#![forbid(unsafe_code)]

pub mod constraints;
pub mod control;
pub mod derivatives;
pub mod forces;
pub mod generated_model;
pub mod integrate;
pub mod linalg;
pub mod linear;
pub mod model;
pub mod model_choice;
pub mod reactions;
pub mod reference;
pub mod sim;
pub mod sparse_solve;
pub mod state;
pub mod statics;
#[cfg(test)]
mod test_scenes;

pub use generated_model::GeneratedModel;
pub use model::{Layout, Model, ModelError};
pub use reactions::{joint_reactions, JointReaction};
pub use reference::ReferenceModel;
pub use statics::{static_actuator_forces, StaticSolution};
