//! The first derivatives of the terms of Eq. (3) that a linearization and the Newton matrix of an
//! implicit integrator need, as expressions in the system's graph:
//!
//! - the applied forces `Q(q, q̇, u)` with respect to `q` and `q̇` (springs, cables, actuators, loads);
//! - the velocity terms `v(q, q̇) = 8 Ġᵀ J′ Ġ p` with respect to `q` and `q̇`;
//! - `γ(q, q̇)` with respect to `q` and `q̇`;
//! - the geometric stiffness `(Φ_qᵀ λ)_q` for given multipliers `λ` (the input `lambda`);
//! - `(Φ_q a)_q` for a given coordinate-sized vector `a` (the input `a`): with `a = q̈` the change of
//!   the acceleration equation's left side, with `a = q̇` the change of `Φ_q q̇`;
//! - `(M a)_q` for a given `a`: only the rotational blocks `4 Gᵀ J′ G` depend on `q` (through the
//!   Euler parameters).
//!
//! Differentiating `M q̈ + Φ_qᵀ λ = Q + v`, `Φ_q q̈ = γ` gives the change of `(q̈, λ)` for a change of
//! `(q, q̇)` as one solve with the same matrix `[M Φ_qᵀ; Φ_q 0]` whose right side these are.
//!
//! **Why sparse Jacobians, not directional derivatives.** Both users need whole matrices: the
//! Newton matrix of Radau IIA needs every column of `∂f/∂y` (2 n of them), and the linear model
//! needs the derivatives along every independent coordinate and every coordinate's rate. One call
//! of a sparse Jacobian kernel gives all columns; its entries are few because each term touches one
//! or two bodies (a spring's force depends on the coordinates of the two bodies it joins), so only
//! the structurally non-zero entries are computed and stored, with their `(row, column)` fixed at
//! generation time as for Φ_q. A directional derivative would cost about the whole kernel per
//! direction and repeat the shared subexpressions in every call.

use crate::expr::{Arg, Graph, Node};
use crate::mechanics::{vars, System};

/// The structurally non-zero entries `(row, column, value)` of a Jacobian, row-major.
pub type Entries = Vec<(usize, usize, Node)>;

/// The derivative expressions of one scene (module documentation). Rows are those of the
/// differentiated quantity (coordinates for the forces and products, 4 per body for the velocity
/// terms, constraint rows for γ and `Φ_q a`); columns are coordinates.
#[derive(Debug)]
pub struct Derivatives {
    /// `∂Q/∂q`.
    pub applied_forces_q: Entries,
    /// `∂Q/∂q̇`.
    pub applied_forces_qd: Entries,
    /// `∂v/∂q`.
    pub velocity_terms_q: Entries,
    /// `∂v/∂q̇`.
    pub velocity_terms_qd: Entries,
    /// `∂γ/∂q`.
    pub gamma_q: Entries,
    /// `∂γ/∂q̇`.
    pub gamma_qd: Entries,
    /// `∂(Φ_qᵀ λ)/∂q`.
    pub constraint_forces_q: Entries,
    /// `∂(Φ_q a)/∂q`.
    pub jacobian_product_q: Entries,
    /// `∂(M a)/∂q`.
    pub mass_product_q: Entries,
}

impl Derivatives {
    /// Builds the derivatives of `system`'s terms in its graph.
    pub fn new(system: &mut System) -> Self {
        let n = system.coordinates;
        let m = system.phi.len();
        let g = &mut system.graph;
        let lambda: Vec<Node> = (0..m).map(|r| g.var(Arg::Lambda, r)).collect();
        let a: Vec<Node> = (0..n).map(|c| g.var(Arg::Vector, c)).collect();
        let mut constraint_forces = vec![g.zero(); n];
        let mut jacobian_product = vec![g.zero(); m];
        for &(row, col, value) in &system.jacobian {
            let f = g.mul(value, lambda[row]);
            constraint_forces[col] = g.add(constraint_forces[col], f);
            let p = g.mul(value, a[col]);
            jacobian_product[row] = g.add(jacobian_product[row], p);
        }
        let mut mass_product = vec![g.zero(); n];
        for body in 0..system.frames.len() {
            for i in 0..4 {
                let block = &system.mass_blocks[16 * body + 4 * i..16 * body + 4 * i + 4];
                let rates = &a[7 * body + 3..7 * body + 7];
                mass_product[7 * body + 3 + i] = g.dot(block, rates);
            }
        }
        Derivatives {
            applied_forces_q: jacobian_of(g, &system.applied_forces, Arg::Q, n),
            applied_forces_qd: jacobian_of(g, &system.applied_forces, Arg::Qd, n),
            velocity_terms_q: jacobian_of(g, &system.velocity_terms, Arg::Q, n),
            velocity_terms_qd: jacobian_of(g, &system.velocity_terms, Arg::Qd, n),
            gamma_q: jacobian_of(g, &system.gamma, Arg::Q, n),
            gamma_qd: jacobian_of(g, &system.gamma, Arg::Qd, n),
            constraint_forces_q: jacobian_of(g, &constraint_forces, Arg::Q, n),
            jacobian_product_q: jacobian_of(g, &jacobian_product, Arg::Q, n),
            mass_product_q: jacobian_of(g, &mass_product, Arg::Q, n),
        }
    }
}

/// The structurally non-zero entries of `∂values/∂arg` (`n` columns), row-major; each row starts
/// an instance for the emitter's sharing ([`Graph::mark`]).
fn jacobian_of(g: &mut Graph, values: &[Node], arg: Arg, n: usize) -> Entries {
    let columns = vars(arg, n);
    let mut entries = Vec::new();
    for (row, &value) in values.iter().enumerate() {
        g.mark();
        for (col, &var) in columns.iter().enumerate() {
            let d = g.derivative(value, var);
            if !g.is_zero(d) {
                entries.push((row, col, d));
            }
        }
    }
    entries
}
