//! `model-spec` turns a declarative TOML description of a mechanism into a validated, resolved
//! [`Scene`]: bodies with their inertia and initial pose, joints expanded into Haug's four primitive
//! constraints (dot-1, dot-2, spherical, distance), force elements and the scene's run settings.
//!
//! The resolved types in [`model`] are the contract between the spec and everything that consumes it:
//! the build-time generator (`codegen`) and the run-time reference assembler (`runtime::reference`)
//! read the same [`Scene`] and must produce the same numbers.
//!
//! Conventions (Haug, Vol. 1; the seed paper's Appendix A): every body has the coordinates
//! `x y z e0 e1 e2 e3` (centre of mass in the world frame, Euler parameters), in the order the bodies
//! are listed; the fixed `ground` has none. `A = E Gᵀ` maps body-frame vectors to the world frame.

#![forbid(unsafe_code)]

pub mod kinematics;
pub mod model;

pub use model::*;
