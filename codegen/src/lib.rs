//! `codegen` is the build-time generator of stewart-gen: from a resolved [`model_spec::Scene`] it
//! builds the constraint equations Φ(q) of every joint symbolically, differentiates them to get
//! Φ_q and γ, adds the mass blocks, velocity terms and applied forces, derives a solve of Eq. (3)
//! specialised to the scene, and emits it all as straight-line Rust that the `generated` crate
//! compiles (its `build.rs` calls [`generate_file`] on every scene and [`registry`] once).
//!
//! The pieces, in dependency order:
//!
//! - [`expr`]: the expression graph (interned nodes, folding and safe identities at construction,
//!   memoized derivatives through one table of local partials, an interpreter for checks);
//! - [`mechanics`]: the scene as expressions. Φ from Haug's four primitives and the normalizations;
//!   Φ_q by partial derivatives, γ as minus the second time derivative of Φ along the motion with
//!   `q̈ = 0`, which is `−(Φ_q q̇)_q q̇` (forward mode: 2.8 k flops for fast-cabin
//!   where the Hessian route took 7.6 k); mass blocks `4GᵀJ′G`, velocity terms `8ĠᵀJ′Ġp`, applied
//!   forces;
//! - [`solve`]: the structured solve of Eq. (3), as expressions in the same graph (per-body
//!   elimination, then the joint-row Schur complement factored by a sparse `L D Lᵀ` in a
//!   minimum-degree order chosen at generation time);
//! - [`derivatives`]: the first derivatives of those terms that a linearization and an implicit
//!   integrator's Newton matrix need (applied forces, velocity terms and γ in `q` and `q̇`, the
//!   geometric stiffness `(Φ_qᵀλ)_q`, `(Φ_q a)_q`, `(M a)_q`), as sparse Jacobians;
//! - [`emit`]: straight-line Rust with `let`s for shared nodes, formatted with prettyplease, each
//!   output row named;
//! - [`generate`](mod@generate): one scene's file (metadata constants, kernels, `KERNELS`).
//!
//! `cargo run -p codegen -- fast-cabin` prints a scene's generated source and its operation counts.
//! Counts for the shipped scenes (adds + muls + divs + sqrts):
//!
//! | kernel | fast-cabin | rigid-base |
//! |---|---|---|
//! | constraints | 941 | 759 |
//! | jacobian | 1 935 | 1 360 |
//! | gamma | 2 419 | 1 812 |
//! | mass_blocks | 728 | 676 |
//! | velocity_terms | 616 | 572 |
//! | applied_forces | 1 640 | 906 |
//! | accelerations | 36 523 | 17 779 |
//!
//! Why this solve: the dense route (the reference) factors the 178 × 178 KKT matrix of fast-cabin,
//! about 1.9 M flops. Eliminating each body analytically leaves the 66 × 66 Schur complement
//! `S = C W Cᵀ` of the joint rows; each row touches at most two bodies, so `S` has 699 non-zeros in
//! its lower triangle and 951 after the fill of the minimum-degree order (leg rows first, then the
//! U and S rows that couple base and platform). The whole `accelerations` kernel (Jacobian, γ,
//! velocity terms, `S`, factorization, substitutions) is 36.5 k flops: 4.9 k for Φ_q, γ and the
//! velocity terms, 24.4 k for building and factoring `S` (its last 42 rows, the U and S rows, end
//! up dense), 5.7 k for the right side and the substitutions, 2 k for `q̈` and `λᵖ`. Measured in `--release` on
//! the development machine, applied forces plus accelerations take 10–14 µs against 1.2–1.8 ms
//! for the reference (about 90–130×), within 2.3× of the op-count limit at the machine's scalar
//! rate (`stewart bench fast-cabin`, `cargo bench -p stewart --bench dynamics`).
//!
//! Compile time of the generated code: the `generated` crate with the four shipped scenes takes
//! about 10 s (debug) and 24 s (release) from scratch, plus 2–5 s for the generator itself. A kernel
//! is one function; one of more than [`emit::MAX_LETS_PER_BLOCK`] `let`s is written as a sequence of
//! blocks that pass on the values later code reads, because rustc nests a scope per `let` and LLVM's
//! debug-information writer, recursing once per nested scope, overflowed rustc's stack on the
//! 15 000-`let` solve of fast-cabin in builds with debug information.
//!
//! Repeated substructures (six legs alike, identical stages of a stack): the builders mark where
//! each instance of a joint, a body or a supernode of the factorization starts ([`expr::Graph::mark`]),
//! and the emitter writes the groups between marks that have the same structure once, as a function
//! called per instance with its inputs and differing constants as data ([`Sharing`]). Unrolled code
//! was the faster for fast-cabin and for two stacked hexapods (by 2–3 %: a call gathers its inputs
//! into an array and scatters its outputs), sharing for eight (by about a quarter, with a third of
//! the build time and memory: the unrolled code no longer fits the second-level cache), so kernels
//! share above [`emit::SHARE_ABOVE_LETS`] `let`s; `STEWART_SHARE_GROUPS=always|never` overrides
//! the choice for a build, to measure both.

#![forbid(unsafe_code)]

pub mod derivatives;
pub mod emit;
pub mod expr;
pub mod generate;
pub mod mechanics;
pub mod solve;

pub use emit::Sharing;
pub use generate::{generate, generate_file, module_name, registry, Generated};
