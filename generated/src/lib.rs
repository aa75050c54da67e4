//! `generated` holds the kernels of Eq. (3) that `codegen` emits at build time, one module per scene
//! (every `*.toml` of `model-spec/scenes/` and the files listed in `STEWART_SCENES`): Φ, Φ_q, γ,
//! mass blocks, velocity terms, applied forces and a structured solve for `q̈` and `λ`, unrolled and
//! specialised to the scene, and the first derivatives of those terms as sparse Jacobians
//! ([`Derivatives`]). [`SCENES`] lists them as [`Kernels`] tables; `runtime::generated_model`
//! wraps one into a `runtime::Model`. This crate has no dependencies so that it compiles fast.
//!
//! Conventions are those of `runtime::model`: `q`, `q̇` with 7 entries per moving body, constraint
//! rows joint rows first then one normalization per body, `M q̈ + Φ_qᵀ λ = Q`.

#![forbid(unsafe_code)]

/// A pivot of the factorization in `accelerations` was not positive (relative to its diagonal): the
/// constraint set is singular or redundant at this state.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Singular {
    /// The constraint row whose pivot failed.
    pub row: usize,
}

/// Floating-point operations of one kernel, as the generator counted them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct OpCount {
    /// Kernel name (`constraints`, `jacobian`, `gamma`, `mass_blocks`, `velocity_terms`,
    /// `applied_forces`, `accelerations`).
    pub kernel: &'static str,
    /// Additions and subtractions.
    pub adds: usize,
    /// Multiplications.
    pub muls: usize,
    /// Divisions and reciprocals.
    pub divs: usize,
    /// Square roots.
    pub sqrts: usize,
}

impl OpCount {
    /// Adds, muls, divs and sqrts together.
    pub fn flops(&self) -> usize {
        self.adds + self.muls + self.divs + self.sqrts
    }
}

/// `applied_forces(q, qd, u, out)`.
pub type AppliedForcesFn = fn(&[f64], &[f64], &[f64], &mut [f64]);

/// `accelerations(q, qd, forces, qdd, lambda)`.
pub type AccelerationsFn =
    fn(&[f64], &[f64], &[f64], &mut [f64], &mut [f64]) -> Result<(), Singular>;

/// Where the values of a sparse Jacobian kernel go: entry `k` is at `(rows[k], cols[k])`.
#[derive(Clone, Copy, Debug)]
pub struct Pattern {
    /// Row of each value.
    pub rows: &'static [usize],
    /// Column (a coordinate) of each value.
    pub cols: &'static [usize],
}

/// `f(q, qd, u, dq, dqd)`: the derivatives of the applied forces.
pub type AppliedForcesDerivativesFn = fn(&[f64], &[f64], &[f64], &mut [f64], &mut [f64]);

/// `f(q, qd, dq, dqd)`: the derivatives of a term of `q` and `q̇`.
pub type StateDerivativesFn = fn(&[f64], &[f64], &mut [f64], &mut [f64]);

/// `f(q, x, dq)`: the derivative in `q` of a product with a given vector `x`.
pub type ProductDerivativeFn = fn(&[f64], &[f64], &mut [f64]);

/// The first derivatives of the terms of Eq. (3), as sparse Jacobians (only the structurally
/// non-zero entries, at the pattern beside each): what a linearization and an implicit
/// integrator's Newton matrix need (`codegen::derivatives` says why and how).
#[derive(Debug)]
pub struct Derivatives {
    /// `applied_forces(q, qd, u, dq, dqd)`: `∂Q/∂q` and `∂Q/∂q̇` (rows: coordinates).
    pub applied_forces: AppliedForcesDerivativesFn,
    /// Where `applied_forces` writes `∂Q/∂q`.
    pub applied_forces_q: Pattern,
    /// Where `applied_forces` writes `∂Q/∂q̇`.
    pub applied_forces_qd: Pattern,
    /// `velocity_terms(q, qd, dq, dqd)`: `∂v/∂q` and `∂v/∂q̇` (rows: 4 per body).
    pub velocity_terms: StateDerivativesFn,
    /// Where `velocity_terms` writes `∂v/∂q`.
    pub velocity_terms_q: Pattern,
    /// Where `velocity_terms` writes `∂v/∂q̇`.
    pub velocity_terms_qd: Pattern,
    /// `gamma(q, qd, dq, dqd)`: `∂γ/∂q` and `∂γ/∂q̇` (rows: constraint rows).
    pub gamma: StateDerivativesFn,
    /// Where `gamma` writes `∂γ/∂q`.
    pub gamma_q: Pattern,
    /// Where `gamma` writes `∂γ/∂q̇`.
    pub gamma_qd: Pattern,
    /// `constraint_forces(q, lambda, dq)`: the geometric stiffness `∂(Φ_qᵀλ)/∂q` (rows:
    /// coordinates).
    pub constraint_forces: ProductDerivativeFn,
    /// Where `constraint_forces` writes.
    pub constraint_forces_q: Pattern,
    /// `jacobian_product(q, a, dq)`: `∂(Φ_q a)/∂q` (rows: constraint rows).
    pub jacobian_product: ProductDerivativeFn,
    /// Where `jacobian_product` writes.
    pub jacobian_product_q: Pattern,
    /// `mass_product(q, a, dq)`: `∂(M a)/∂q` (rows: coordinates; only rotational rows).
    pub mass_product: ProductDerivativeFn,
    /// Where `mass_product` writes.
    pub mass_product_q: Pattern,
}

/// The kernels and metadata of one generated scene. Slices passed to the functions must have at
/// least the sizes given here (`n` = `coordinates`, `m` = `constraint_rows`); they panic on shorter
/// ones. No kernel takes the time: nothing a scene describes depends on it explicitly.
#[derive(Debug)]
pub struct Kernels {
    /// Scene name, e.g. `fast-cabin`.
    pub name: &'static str,
    /// `model_spec::fingerprint` of the resolved scene the kernels were generated from: a scene
    /// whose fingerprint differs (an edited file without a rebuild) needs other kernels.
    pub fingerprint: u64,
    /// Number of coordinates `n` (7 per moving body).
    pub coordinates: usize,
    /// Number of constraint rows `m` (joint rows, then one normalization per body).
    pub constraint_rows: usize,
    /// Number of joint rows.
    pub joint_rows: usize,
    /// Moving bodies in coordinate order.
    pub body_names: &'static [&'static str],
    /// Body masses, kg.
    pub body_masses: &'static [f64],
    /// Coordinate names (`base.x`, …).
    pub coordinate_names: &'static [&'static str],
    /// Constraint row names (`U1.sph.x`, …, `base.norm`).
    pub constraint_names: &'static [&'static str],
    /// Joint names in row order.
    pub joint_names: &'static [&'static str],
    /// Rows `(start, end)` of each joint.
    pub joint_row_ranges: &'static [(usize, usize)],
    /// Actuator names, in the order of `u`.
    pub actuator_names: &'static [&'static str],
    /// Row of each structurally non-zero Φ_q entry that `jacobian` writes.
    pub jacobian_rows: &'static [usize],
    /// Column of each of those entries.
    pub jacobian_cols: &'static [usize],
    /// Operation counts per kernel.
    pub op_counts: &'static [OpCount],
    /// Relative pivot threshold of `accelerations`: a pivot of the joint-row Schur complement `S`
    /// must be above this times its diagonal entry `Sₖₖ`.
    pub pivot_tolerance: f64,
    /// `constraints(q, out)`: Φ(q), `m` entries.
    pub constraints: fn(&[f64], &mut [f64]),
    /// `jacobian(q, values)`: Φ_q at the entries of `jacobian_rows`/`jacobian_cols`.
    pub jacobian: fn(&[f64], &mut [f64]),
    /// `gamma(q, qd, out)`: γ, `m` entries.
    pub gamma: fn(&[f64], &[f64], &mut [f64]),
    /// `mass_blocks(q, out)`: `4 Gᵀ J′ G`, 16 per body (row-major).
    pub mass_blocks: fn(&[f64], &mut [f64]),
    /// `velocity_terms(q, qd, out)`: `8 Ġᵀ J′ Ġ p`, 4 per body.
    pub velocity_terms: fn(&[f64], &[f64], &mut [f64]),
    /// `applied_forces(q, qd, u, out)`: generalized applied forces, `n` entries; `u` in N.
    pub applied_forces: AppliedForcesFn,
    /// `accelerations(q, qd, forces, qdd, lambda)`: `q̈` (`n`) and `λ, λᵖ` (`m`) of Eq. (3).
    pub accelerations: AccelerationsFn,
    /// The first derivatives of the terms above.
    pub derivatives: &'static Derivatives,
}

include!(concat!(env!("OUT_DIR"), "/scenes.rs"));

/// The generated scene called `name`, if it was compiled in.
pub fn find(name: &str) -> Option<&'static Kernels> {
    SCENES.iter().copied().find(|k| k.name == name)
}
