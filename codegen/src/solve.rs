//! A solve of Eq. (3) specialised to the scene at generation time, as expressions.
//!
//! Eq. (3) per body `b` is `m r̈ = F + (Cᵀλ)_r` … with the multipliers `λ` of the joint rows `C` and
//! one `λᵖ` of the normalization row `2pᵀ`. The method:
//!
//! 1. Per body, eliminate `r̈`, `p̈` and `λᵖ` analytically. With `L = [G; pᵀ]`, `L Lᵀ = (pᵀp) I`
//!    (exact also off the unit sphere) and `4GᵀJ′G = Lᵀ diag(4J′, 0) L`, the 8×8 block
//!    `[4GᵀJ′G, 2p; 2pᵀ, 0]` has the explicit solution `p̈ = Gᵀ(4J′)⁻¹G f/(pᵀp)² + p γᵖ/(2pᵀp)`,
//!    `λᵖ = pᵀf/(2pᵀp)` for a rotational force `f` and normalization right side `γᵖ`. So
//!    `q̈ = W (Q − Cᵀλ) + q̈ᵖ` with the block-diagonal, positive semi-definite
//!    `W = diag(I/m, Gᵀ(4J′)⁻¹G/(pᵀp)²)`.
//! 2. The joint rows then give `S λ = C (W Q + q̈ᵖ) − γ` with the Schur complement `S = C W Cᵀ`.
//!    Each joint row touches at most two bodies, so `S` is sparse; entries that are structurally zero
//!    are the constant 0 of the graph.
//! 3. `S` is factored as `L D Lᵀ` in a minimum-degree order found here, at generation time, on the
//!    pattern of `S`. Fill is exactly the entries that do not fold to zero, so the emitted
//!    factorization is the sparse one, unrolled. A pivot `dₖ ≤ 10⁻¹² Sₖₖ` is reported as the
//!    singular row `k`.
//! 4. Forward and back substitution give `λ`; then `q̈` and `λᵖ` per body from the total force.
//!
//! Everything is expressions in the same graph as the kernels, so the Jacobian, γ and the velocity
//! terms the solve needs are shared (computed once) and constants fold through the factorization.

use std::collections::BTreeSet;

use model_spec::Scene;
use nalgebra::Matrix3;

use crate::emit::{Guard, Section};
use crate::expr::{Arg, Graph, Node};
use crate::mechanics::{g_matrix, transpose_times, System};

/// Relative pivot threshold of the factorization: `dₖ` must exceed this times `Sₖₖ`.
pub const PIVOT_TOLERANCE: f64 = 1e-12;

/// The solve as expressions: outputs and pivot checks of `accelerations`.
#[derive(Debug)]
pub struct Solve {
    /// `q̈`, `n` entries.
    pub qdd: Vec<Node>,
    /// `λ` then `λᵖ`, `m` entries.
    pub lambda: Vec<Node>,
    /// One check per pivot, in elimination order.
    pub guards: Vec<Guard>,
    /// The elimination order (joint rows).
    pub order: Vec<usize>,
    /// Structurally non-zero entries of `S` (lower triangle with diagonal) before and after fill.
    pub nonzeros: (usize, usize),
    /// The steps of the solve, where `accelerations` may be split.
    pub sections: Vec<Section>,
}

/// A joint row's entries on one body: row, translational part, rotational part.
type RowOnBody = (usize, [Node; 3], [Node; 4]);

/// What the solve needs of one body.
struct BodyTerms {
    inv_mass: Node,
    /// `(4J′)⁻¹`, row-major constants.
    inv_inertia: [[Node; 3]; 3],
    g: [[Node; 4]; 3],
    p: [Node; 4],
    /// `1 / (pᵀp)²`.
    w: Node,
    /// `γᵖ / (2 pᵀp)`.
    normal_rate: Node,
    /// `1 / (2 pᵀp)`.
    half_inv_pp: Node,
}

impl Solve {
    /// Builds the solve of Eq. (3) for the system of `scene`, with the applied forces given as the
    /// input `forces`.
    pub fn new(scene: &Scene, system: &mut System) -> Self {
        let nb = scene.bodies.len();
        let rows = system.joint_rows;
        let g = &mut system.graph;
        let mut sections = Vec::new();
        let mut section = |g: &Graph, doc: &str| {
            sections.push(Section {
                doc: doc.into(),
                end: g.len(),
            })
        };
        section(
            g,
            "Φ_q, γ and the velocity terms `8 Ġᵀ J′ Ġ p` at this state.",
        );
        let bodies: Vec<BodyTerms> = (0..nb)
            .map(|b| {
                let spec = &scene.bodies[b];
                let inv = (spec.inertia * 4.0)
                    .try_inverse()
                    .unwrap_or_else(Matrix3::zeros);
                let p = system.frames[b].p;
                let pp = g.dot(&p, &p);
                let pp2 = g.mul(pp, pp);
                let two = g.constant(2.0);
                let pp_2 = g.mul(pp, two);
                let half_inv_pp = g.recip(pp_2);
                let gamma_p = system.gamma[rows + b];
                BodyTerms {
                    inv_mass: g.constant(1.0 / spec.mass),
                    inv_inertia: std::array::from_fn(|i| {
                        std::array::from_fn(|j| g.constant(inv[(i, j)]))
                    }),
                    g: g_matrix(g, p),
                    p,
                    w: g.recip(pp2),
                    normal_rate: g.mul(gamma_p, half_inv_pp),
                    half_inv_pp,
                }
            })
            .collect();

        // The joint rows of C, per body: (row, translational part, G c_p).
        let mut touches: Vec<Vec<RowOnBody>> = vec![Vec::new(); nb];
        let zero = g.zero();
        let mut dense_rows: Vec<Vec<Option<[Node; 7]>>> = vec![vec![None; nb]; rows];
        for &(row, col, value) in system.jacobian.iter().filter(|e| e.0 < rows) {
            let entry = dense_rows[row][col / 7].get_or_insert([zero; 7]);
            entry[col % 7] = value;
        }
        for (row, per_body) in dense_rows.iter().enumerate() {
            for (b, entry) in per_body.iter().enumerate() {
                if let Some(c) = entry {
                    touches[b].push((row, [c[0], c[1], c[2]], [c[3], c[4], c[5], c[6]]));
                }
            }
        }

        // S = C W Cᵀ, lower triangle, summed over the bodies each pair of rows shares.
        let mut s = vec![vec![zero; rows]; rows];
        for (b, terms) in bodies.iter().enumerate() {
            g.mark();
            // per row: G c_p, and the row's image under W, (c_r/m, (4J′)⁻¹ G c_p / (pᵀp)²), so
            // that each pair of rows costs two 3-vector dot products
            let projected: Vec<([Node; 3], [Node; 3], [Node; 3])> = touches[b]
                .iter()
                .map(|(_, ct, cp)| {
                    let gc = mat_vec(g, &terms.g, cp);
                    let h = mat3_vec(g, &terms.inv_inertia, gc);
                    let h = h.map(|x| g.mul(x, terms.w));
                    let ct = ct.map(|x| g.mul(x, terms.inv_mass));
                    (gc, ct, h)
                })
                .collect();
            for (x, &(r, ct_r, _)) in touches[b].iter().enumerate() {
                for (y, &(c, _, _)) in touches[b].iter().enumerate().take(x + 1) {
                    let (_, ct_c, h_c) = projected[y];
                    let tt = g.dot(&ct_r, &ct_c);
                    let rr = g.dot(&projected[x].0, &h_c);
                    let term = g.add(tt, rr);
                    s[r][c] = g.add(s[r][c], term);
                }
            }
        }

        // Unconstrained accelerations a⁰ = W (Q + v) + q̈ᵖ, and the right side C a⁰ − γ.
        let mut a0 = Vec::with_capacity(7 * nb);
        for (b, terms) in bodies.iter().enumerate() {
            g.mark();
            let f_r: [Node; 3] = std::array::from_fn(|k| g.var(Arg::Forces, 7 * b + k));
            let f_p: [Node; 4] = std::array::from_fn(|k| {
                let f = g.var(Arg::Forces, 7 * b + 3 + k);
                g.add(f, system.velocity_terms[4 * b + k])
            });
            a0.extend(body_accelerations(g, terms, f_r, f_p));
        }
        let mut rhs: Vec<Node> = (0..rows).map(|row| g.neg(system.gamma[row])).collect();
        for (b, touched) in touches.iter().enumerate() {
            g.mark();
            for &(row, ct, cp) in touched {
                let c: Vec<Node> = ct.iter().chain(&cp).copied().collect();
                let ca = g.dot(&c, &a0[7 * b..7 * b + 7]);
                rhs[row] = g.add(ca, rhs[row]);
            }
        }

        section(
            g,
            "Per-body elimination: the Schur complement `S = C W Cᵀ` of the joint rows and the \
             right side `C a⁰ − γ`.",
        );
        let order = minimum_degree(g, &s);
        let factor = Ldlt::new(g, &s, &order);
        section(
            g,
            "`S = L D Lᵀ` in `ELIMINATION_ORDER`, each pivot checked.",
        );
        let x = factor.solve(g, &rhs);
        section(g, "`λ` by forward and back substitution.");

        // Total forces Q + v − Cᵀλ, then q̈ and λᵖ per body.
        let mut qdd = Vec::with_capacity(7 * nb);
        let mut lambda = x.clone();
        for (b, terms) in bodies.iter().enumerate() {
            g.mark();
            let mut f: [Node; 7] = std::array::from_fn(|k| g.var(Arg::Forces, 7 * b + k));
            for k in 0..4 {
                f[3 + k] = g.add(f[3 + k], system.velocity_terms[4 * b + k]);
            }
            for &(row, ct, cp) in &touches[b] {
                for (k, &c) in ct.iter().chain(&cp).enumerate() {
                    let reaction = g.mul(c, x[row]);
                    f[k] = g.sub(f[k], reaction);
                }
            }
            let f_r = [f[0], f[1], f[2]];
            let f_p = [f[3], f[4], f[5], f[6]];
            qdd.extend(body_accelerations(g, terms, f_r, f_p));
            let pf = g.dot(&terms.p, &f_p);
            lambda.push(g.mul(pf, terms.half_inv_pp));
        }
        section(
            g,
            "Per body: the total force `Q + v − Cᵀλ`, then `q̈` and `λᵖ`.",
        );
        Solve {
            qdd,
            lambda,
            guards: factor.guards,
            order,
            nonzeros: (count_nonzeros(g, &s), factor.nonzeros),
            sections,
        }
    }
}

/// `q̈` of one body under the generalized force `(f_r, f_p)` with its normalization row satisfied.
fn body_accelerations(g: &mut Graph, t: &BodyTerms, f_r: [Node; 3], f_p: [Node; 4]) -> [Node; 7] {
    let gf = mat_vec(g, &t.g, &f_p);
    let h = mat3_vec(g, &t.inv_inertia, gf);
    let h = h.map(|x| g.mul(x, t.w));
    let rot = transpose_times(g, &t.g, h);
    std::array::from_fn(|k| {
        if k < 3 {
            g.mul(f_r[k], t.inv_mass)
        } else {
            let normal = g.mul(t.p[k - 3], t.normal_rate);
            g.add(rot[k - 3], normal)
        }
    })
}

fn mat_vec(g: &mut Graph, m: &[[Node; 4]; 3], v: &[Node; 4]) -> [Node; 3] {
    std::array::from_fn(|row| g.dot(&m[row], v))
}

fn mat3_vec(g: &mut Graph, m: &[[Node; 3]; 3], v: [Node; 3]) -> [Node; 3] {
    std::array::from_fn(|row| g.dot(&m[row], &v))
}

fn count_nonzeros(g: &Graph, s: &[Vec<Node>]) -> usize {
    s.iter()
        .enumerate()
        .map(|(i, row)| row[..=i].iter().filter(|&&x| !g.is_zero(x)).count())
        .sum()
}

/// A minimum-degree elimination order of the symmetric pattern of `s` (lower triangle given).
pub fn minimum_degree(g: &Graph, s: &[Vec<Node>]) -> Vec<usize> {
    minimum_degree_of(s.len(), |i, j| !g.is_zero(s[i.max(j)][i.min(j)]))
}

/// The minimum-degree order of the pattern `nonzero(i, j)` on `n` vertices, ties broken by the
/// lowest index so that the order is deterministic.
pub fn minimum_degree_of(n: usize, nonzero: impl Fn(usize, usize) -> bool) -> Vec<usize> {
    let mut adjacency: Vec<BTreeSet<usize>> = (0..n)
        .map(|i| (0..n).filter(|&j| j != i && nonzero(i, j)).collect())
        .collect();
    let mut eliminated = vec![false; n];
    let mut order = Vec::with_capacity(n);
    for _ in 0..n {
        let Some(v) = (0..n)
            .filter(|&v| !eliminated[v])
            .min_by_key(|&v| (adjacency[v].len(), v))
        else {
            break;
        };
        eliminated[v] = true;
        order.push(v);
        let neighbours: Vec<usize> = adjacency[v].iter().copied().collect();
        for &a in &neighbours {
            adjacency[a].remove(&v);
            for &b in &neighbours {
                if a != b {
                    adjacency[a].insert(b);
                }
            }
        }
        adjacency[v].clear();
    }
    order
}

/// Per column of the factor of the pattern `nonzero(i, j)` (lower triangle, in elimination order),
/// whether a supernode starts there: a column whose pattern below the diagonal is not that of the
/// previous column without its first row. The columns of a supernode are eliminated alike, so the
/// factorization marks each supernode (see [`Graph::mark`]).
pub fn supernode_starts(n: usize, nonzero: impl Fn(usize, usize) -> bool) -> Vec<bool> {
    let mut pattern: Vec<BTreeSet<usize>> = (0..n)
        .map(|j| (j + 1..n).filter(|&i| nonzero(i, j)).collect())
        .collect();
    for k in 0..n {
        let column: Vec<usize> = pattern[k].iter().copied().collect();
        for (x, &i) in column.iter().enumerate() {
            for &j in &column[..x] {
                pattern[j].insert(i);
            }
        }
    }
    (0..n)
        .map(|j| {
            j == 0 || {
                let mut previous = pattern[j - 1].iter();
                previous.next() != Some(&j) || !previous.eq(pattern[j].iter())
            }
        })
        .collect()
}

/// `S = L D Lᵀ` in a given order, as expressions (in permuted indices).
struct Ldlt {
    order: Vec<usize>,
    /// Per column (permuted): whether a supernode starts there.
    starts: Vec<bool>,
    /// Unit lower factor, `l[i][k]` for `k < i` (permuted).
    l: Vec<Vec<Node>>,
    /// `1 / dₖ`.
    inv_d: Vec<Node>,
    guards: Vec<Guard>,
    nonzeros: usize,
}

impl Ldlt {
    fn new(g: &mut Graph, s: &[Vec<Node>], order: &[usize]) -> Self {
        let n = order.len();
        let lower = |i: usize, j: usize| if i >= j { s[i][j] } else { s[j][i] };
        let starts = supernode_starts(n, |i, j| !g.is_zero(lower(order[i], order[j])));
        let mut a: Vec<Vec<Node>> = (0..n)
            .map(|i| (0..=i).map(|j| lower(order[i], order[j])).collect())
            .collect();
        let mut l = vec![Vec::new(); n];
        let mut inv_d = Vec::with_capacity(n);
        let mut guards = Vec::with_capacity(n);
        let tolerance = g.constant(PIVOT_TOLERANCE);
        let mut nonzeros = 0;
        for k in 0..n {
            if starts[k] {
                g.mark();
            }
            let d = a[k][k];
            let bound = g.mul(s[order[k]][order[k]], tolerance);
            // a constant pivot above its bound (a row on a body's translation alone, with a
            // constant direction) cannot fail: no check to emit
            let passes = matches!((g.value(d), g.value(bound)), (Some(v), Some(b)) if v > b);
            if !passes {
                guards.push(Guard {
                    value: d,
                    bound,
                    row: order[k],
                });
            }
            let rd = g.recip(d);
            inv_d.push(rd);
            let column: Vec<Node> = (k + 1..n).map(|i| a[i][k]).collect();
            let scaled: Vec<Node> = column.iter().map(|&x| g.mul(x, rd)).collect();
            nonzeros += 1 + column.iter().filter(|&&x| !g.is_zero(x)).count();
            for (ii, i) in (k + 1..n).enumerate() {
                if g.is_zero(scaled[ii]) {
                    continue;
                }
                for (jj, j) in (k + 1..=i).enumerate() {
                    let update = g.mul(scaled[ii], column[jj]);
                    a[i][j] = g.sub(a[i][j], update);
                }
            }
            for (ii, i) in (k + 1..n).enumerate() {
                l[i].push(scaled[ii]);
            }
        }
        Ldlt {
            order: order.to_vec(),
            starts,
            l,
            inv_d,
            guards,
            nonzeros,
        }
    }

    /// `S⁻¹ b` (original indices in and out).
    fn solve(&self, g: &mut Graph, b: &[Node]) -> Vec<Node> {
        let n = self.order.len();
        let mut y: Vec<Node> = self.order.iter().map(|&i| b[i]).collect();
        for i in 0..n {
            if self.starts[i] {
                g.mark();
            }
            for k in 0..i {
                let t = g.mul(self.l[i][k], y[k]);
                y[i] = g.sub(y[i], t);
            }
        }
        for (yi, &rd) in y.iter_mut().zip(&self.inv_d) {
            *yi = g.mul(*yi, rd);
        }
        for i in (0..n).rev() {
            if i + 1 == n || self.starts[i + 1] {
                g.mark();
            }
            for k in i + 1..n {
                let t = g.mul(self.l[k][i], y[k]);
                y[i] = g.sub(y[i], t);
            }
        }
        let mut x = vec![g.zero(); n];
        for (k, &i) in self.order.iter().enumerate() {
            x[i] = y[k];
        }
        x
    }
}
