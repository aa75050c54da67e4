//! `codegen` is the build-time generator of stewart-gen: from a resolved [`model_spec::Scene`] it
//! builds the constraint equations Φ(q, t) of every joint symbolically, differentiates them to get
//! Φ_q and γ, adds the mass blocks, velocity terms and applied forces, derives a solve of Eq. (3)
//! specialised to the scene, and emits it all as straight-line Rust (crate `generated` compiles it).

#![forbid(unsafe_code)]

pub mod emit;
pub mod expr;
pub mod generate;
pub mod mechanics;
pub mod solve;

pub use generate::{generate, generate_file, module_name, registry, Generated};
