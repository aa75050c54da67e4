//! `model-spec` turns a declarative TOML description of a mechanism into a validated, resolved
//! [`Scene`]: bodies with their inertia and initial pose, joints expanded into Haug's four primitive
//! constraints (dot-1, dot-2, spherical, distance), force elements and the scene's run settings.
//!
//! The resolved types at the crate root ([`Scene`], [`Body`], [`Joint`], [`Primitive`], …) and in
//! [`settings`] are the contract between the spec and everything that consumes it: the build-time
//! generator (`codegen`) and the run-time reference assembler (`runtime::reference`) read the same
//! [`Scene`] and must produce the same numbers. The file format is described in [`raw`]; the
//! shipped scenes are in [`scenes_dir`], and `docs/plant.md` describes the plant of `fast-cabin`.
//!
//! A sweep ([`sweep`]) is many runs of one scene: a base run with some of its settings varied
//! ([`overrides`]), read from a TOML file of its own and validated like a scene. A load record
//! ([`record`]) is a force on a body as a CSV time series, e.g. a measured wind to replay.
//!
//! Conventions (Haug, Vol. 1; the seed paper's Appendix A): every body has the coordinates
//! `x y z e0 e1 e2 e3` (centre of mass in the world frame, Euler parameters), in the order the bodies
//! are listed; the fixed `ground` has none. `A = E Gᵀ` maps body-frame vectors to the world frame.
//!
//! Modules, each using only those before it: `error` (located messages) and [`kinematics`] (Euler
//! parameter matrices) stand alone; `mechanism` (bodies, joints, primitives, force elements, the
//! hexapod record) ← [`settings`] (runs, wind, controller) ← `scene` (the two together: counts,
//! names, run lookup); then `joints` (joint types → primitives), `residuals` (Φ at a state) and
//! [`validate`] (plausibility, initial pose, rank), the file format [`raw`], the `hexapod` expansion,
//! and `resolve` (file → [`Scene`]: [`Scene::from_toml_str`], [`Scene::load`]); `shipped` finds the
//! shipped scene files; [`fingerprint`](mod@fingerprint) hashes what the kernel generator reads of
//! a scene. [`overrides`] (run overrides as values) uses [`settings`]; [`sweep`] (sweep file → cases)
//! uses it, `scene`, `resolve`, `shipped` and `fingerprint`; [`record`] (load records) only `error`.

#![forbid(unsafe_code)]

pub mod error;
pub mod fingerprint;
mod hexapod;
mod joints;
pub mod kinematics;
mod mechanism;
pub mod overrides;
pub mod raw;
pub mod record;
mod residuals;
mod resolve;
mod scene;
pub mod settings;
mod shipped;
pub mod sweep;
pub mod validate;

pub use error::{Location, SpecError, SpecErrors};
pub use fingerprint::fingerprint;
pub use mechanism::*;
pub use residuals::{constraint_residuals, redundant_residuals};
pub use resolve::GROUND;
pub use scene::{Scene, UnknownRun};
pub use settings::Settings;
pub use shipped::{find_scene, scene_names, scenes_dir};
