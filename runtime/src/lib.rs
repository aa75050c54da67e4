//! `runtime` simulates a scene described by `model-spec`: the [`Model`] trait gives the kernels of the
//! Newton–Euler equations with Lagrange multipliers (the seed paper's Eq. 3, Haug's formulation), the
//! [`reference`](mod@reference) assembler implements it generically at run time, and the generated kernels (crate
//! `generated`) implement it for each compiled scene. Above the trait sit forces, statics and the
//! `stewart` command-line tool.

#![forbid(unsafe_code)]

pub mod bench;
pub mod cli;
pub mod constraints;
pub mod control;
pub mod evidence;
pub mod forces;
pub mod generated_model;
pub mod integrate;
pub mod linalg;
pub mod model;
pub mod output;
pub mod plot_style;
pub mod reactions;
pub mod reference;
pub mod report;
pub mod sim;
pub mod state;
pub mod statics;
pub mod study;
#[cfg(test)]
mod test_scenes;

pub use generated_model::GeneratedModel;
pub use model::{Layout, Model, ModelError};
pub use reactions::{joint_reactions, JointReaction};
pub use reference::ReferenceModel;
pub use statics::{static_actuator_forces, StaticSolution};
