//! [`SparseSolve`]: the generated kernels' method of solving Eq. (3), done at run time from any
//! model's numbers: the generic twin of the generated `accelerations`, so that timing the two
//! against each other measures what code generation itself buys.
//!
//! The method (`codegen::solve` derives the same steps as expressions at generation time):
//! 1. Per body, `r̈`, `p̈` and the normalization multiplier `λᵖ` are eliminated analytically:
//!    `q̈ = W (Q − Cᵀλ) + q̈ᵖ` with the block-diagonal `W = diag(I/m, Gᵀ(4J′)⁻¹G/(pᵀp)²)` and
//!    `p̈ᵖ = p γᵖ/(2pᵀp)`, where `C` are the joint rows of Φ_q and `Q` includes the velocity terms.
//! 2. The joint rows give `S λ = C a⁰ − γ` with the unconstrained accelerations `a⁰ = W Q + q̈ᵖ`
//!    and the Schur complement `S = C W Cᵀ`, summed over the bodies each pair of rows shares.
//! 3. `S` is factored by a [`SparseLu`] on its diagonal ([`Pivoting::Diagonal`]: `S` is symmetric
//!    positive definite) in the minimum-degree order and fill analysed at the first state and kept;
//!    then `q̈` and `λᵖ` per body from the total force `Q − Cᵀλ`.
//!
//! Everything that depends only on the scene (which rows touch which body, the pattern of `S` and
//! where each product goes, the inverse masses and inertias) is tabled once by [`SparseSolve::new`];
//! a solve allocates nothing.

use std::collections::BTreeMap;
use std::ops::Range;
use std::sync::{Mutex, MutexGuard, PoisonError};

use model_spec::kinematics::g_matrix;
use model_spec::Scene;
use nalgebra::{Matrix3, Matrix3x4, Vector3, Vector4};

use crate::linalg::{Pivoting, SingularMatrix, SparseLu};
use crate::model::{Layout, Model, ModelError};
use crate::state::body_parameters;

/// What the solve keeps of one body.
#[derive(Clone, Debug)]
struct Body {
    inv_mass: f64,
    /// `(4J′)⁻¹`.
    inv_inertia: Matrix3<f64>,
    /// Its joint-row entries in [`SparseSolve::touches`].
    touches: Range<usize>,
    /// Its pairs of joint rows in [`SparseSolve::pairs`].
    pairs: Range<usize>,
}

/// A pair `(x, y)` of joint-row entries on one body (indices into [`SparseSolve::touches`]) and
/// the entries of `S`'s pattern their product adds to: `(r_x, r_y)` and `(r_y, r_x)` (the same
/// entry on the diagonal).
#[derive(Clone, Copy, Debug)]
struct Pair {
    x: usize,
    y: usize,
    lower: usize,
    upper: usize,
}

/// Per body at the state being solved: `G(p)`, `p`, `1/(pᵀp)²`, `1/(2pᵀp)` and `γᵖ/(2pᵀp)`.
#[derive(Clone, Copy, Debug)]
struct Frame {
    g: Matrix3x4<f64>,
    p: Vector4<f64>,
    w: f64,
    half_inv_pp: f64,
    normal_rate: f64,
}

impl Frame {
    /// `q̈` of `body` under the generalized force `(f_r, f_p)` with its normalization row satisfied.
    fn accelerations(&self, body: &Body, f_r: Vector3<f64>, f_p: Vector4<f64>) -> [f64; 7] {
        let h = body.inv_inertia * (self.g * f_p) * self.w;
        let rot = self.g.transpose() * h + self.p * self.normal_rate;
        let lin = f_r * body.inv_mass;
        [lin[0], lin[1], lin[2], rot[0], rot[1], rot[2], rot[3]]
    }
}

/// The run-time sparse solve of Eq. (3) for one model's layout (see the module documentation).
#[derive(Clone, Debug)]
pub struct SparseSolve {
    /// Joint rows (the rows of `S`).
    rows: usize,
    bodies: Vec<Body>,
    /// Joint-row entries `(row, body)`, grouped by body.
    touches: Vec<(usize, usize)>,
    /// Per entry of the model's Φ_q pattern: `(touch, coordinate of the body)`, or `None` for a
    /// normalization row (the solve uses `p` itself).
    scatter: Vec<Option<(usize, usize)>>,
    pairs: Vec<Pair>,
    /// The structurally non-zero entries of `S` (both triangles).
    s_pattern: Vec<(usize, usize)>,
    /// The factorization of `S`, once analysed.
    lu: Option<SparseLu>,
    /// Per entry of `s_pattern`, its slot in `lu`.
    slots: Vec<usize>,
    // Workspace of one solve.
    jacobian: Vec<f64>,
    gamma: Vec<f64>,
    terms: Vec<f64>,
    /// Per touch: the row's 7 entries on the body.
    entries: Vec<[f64; 7]>,
    /// Per touch: `G c_p`, `c_r / m` and `(4J′)⁻¹ G c_p / (pᵀp)²`, so that a pair costs two
    /// 3-vector dot products.
    projected: Vec<[Vector3<f64>; 3]>,
    frames: Vec<Frame>,
    s_values: Vec<f64>,
    rhs: Vec<f64>,
}

impl SparseSolve {
    /// The tables of the solve for a model of `scene` with the given `layout` and Φ_q `pattern`
    /// (any order of entries; repeated entries are summed).
    pub fn new(scene: &Scene, layout: &Layout, pattern: &[(usize, usize)]) -> Self {
        let rows = layout.joint_constraints();
        let nb = layout.bodies();
        let mut touch_of = BTreeMap::new();
        for &(row, col) in pattern.iter().filter(|e| e.0 < rows) {
            touch_of.insert((col / 7, row), 0);
        }
        let mut touches = Vec::with_capacity(touch_of.len());
        for (&(body, row), index) in touch_of.iter_mut() {
            *index = touches.len();
            touches.push((row, body));
        }
        let scatter = pattern
            .iter()
            .map(|&(row, col)| (row < rows).then(|| (touch_of[&(col / 7, row)], col % 7)))
            .collect();
        let mut s_index = BTreeMap::new();
        let mut s_pattern = Vec::new();
        let mut index = |r: usize, c: usize| {
            *s_index.entry((r, c)).or_insert_with(|| {
                s_pattern.push((r, c));
                s_pattern.len() - 1
            })
        };
        let mut pairs = Vec::new();
        let bodies = scene
            .bodies
            .iter()
            .enumerate()
            .map(|(b, spec)| {
                let start = touches.partition_point(|t| t.1 < b);
                let end = touches.partition_point(|t| t.1 <= b);
                let first_pair = pairs.len();
                for x in start..end {
                    for y in start..=x {
                        let (rx, ry) = (touches[x].0, touches[y].0);
                        let (lower, upper) = (index(rx, ry), index(ry, rx));
                        pairs.push(Pair { x, y, lower, upper });
                    }
                }
                Body {
                    inv_mass: 1.0 / spec.mass,
                    // a validated scene's inertia is positive definite
                    inv_inertia: (spec.inertia * 4.0)
                        .try_inverse()
                        .unwrap_or_else(Matrix3::zeros),
                    touches: start..end,
                    pairs: first_pair..pairs.len(),
                }
            })
            .collect::<Vec<_>>();
        debug_assert_eq!(bodies.len(), nb);
        SparseSolve {
            rows,
            bodies,
            scatter,
            pairs,
            lu: None,
            slots: Vec::new(),
            jacobian: vec![0.0; pattern.len()],
            gamma: vec![0.0; layout.constraints()],
            terms: vec![0.0; 4 * nb],
            entries: vec![[0.0; 7]; touches.len()],
            projected: vec![[Vector3::zeros(); 3]; touches.len()],
            frames: Vec::with_capacity(nb),
            s_values: vec![0.0; s_pattern.len()],
            rhs: vec![0.0; rows],
            touches,
            s_pattern,
        }
    }

    /// Entries of `S`'s pattern and, once analysed, of its factors.
    pub fn schur_entries(&self) -> (usize, Option<usize>) {
        (
            self.s_pattern.len(),
            self.lu.as_ref().map(SparseLu::stored_entries),
        )
    }

    /// Solves Eq. (3) for `q̈` and `λ, λᵖ` with `model`'s Φ_q, γ and velocity terms at `(q, q̇)`
    /// and the generalized applied forces `forces` (the sizes checked by the caller). A pivot of `S`
    /// the analysed order cannot take, or a result that is not finite, is
    /// [`ModelError::Singular`].
    #[allow(clippy::too_many_arguments)]
    pub fn solve(
        &mut self,
        model: &dyn Model,
        q: &[f64],
        qd: &[f64],
        t: f64,
        forces: &[f64],
        qdd: &mut [f64],
        lambda: &mut [f64],
    ) -> Result<(), ModelError> {
        model.jacobian_values(q, t, &mut self.jacobian);
        model.gamma(q, qd, t, &mut self.gamma);
        model.velocity_terms(q, qd, &mut self.terms);
        self.assemble(q, forces);
        self.factor(model.layout(), t)?;
        let lu = self.lu.as_mut().expect("factored");
        lu.solve(&mut self.rhs);
        lambda[..self.rows].copy_from_slice(&self.rhs);
        for (b, (body, frame)) in self.bodies.iter().zip(&self.frames).enumerate() {
            let mut f: [f64; 7] = std::array::from_fn(|k| forces[7 * b + k]);
            for k in 0..4 {
                f[3 + k] += self.terms[4 * b + k];
            }
            for x in body.touches.clone() {
                let reaction = self.rhs[self.touches[x].0];
                for (fk, c) in f.iter_mut().zip(&self.entries[x]) {
                    *fk -= c * reaction;
                }
            }
            let f_r = Vector3::new(f[0], f[1], f[2]);
            let f_p = Vector4::new(f[3], f[4], f[5], f[6]);
            qdd[7 * b..7 * b + 7].copy_from_slice(&frame.accelerations(body, f_r, f_p));
            lambda[self.rows + b] = frame.p.dot(&f_p) * frame.half_inv_pp;
        }
        if qdd.iter().chain(lambda.iter()).all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(ModelError::Singular {
                t,
                detail: "the solution is not finite (non-finite state or forces?)".to_string(),
            })
        }
    }

    /// The per-body elimination: the frames, `S = C W Cᵀ` in `s_values` and `C a⁰ − γ` in `rhs`.
    fn assemble(&mut self, q: &[f64], forces: &[f64]) {
        for e in &mut self.entries {
            *e = [0.0; 7];
        }
        for (value, to) in self.jacobian.iter().zip(&self.scatter) {
            if let Some((touch, coordinate)) = *to {
                self.entries[touch][coordinate] += value;
            }
        }
        self.s_values.fill(0.0);
        for (r, g) in self.rhs.iter_mut().zip(&self.gamma) {
            *r = -g;
        }
        self.frames.clear();
        for (b, body) in self.bodies.iter().enumerate() {
            let p = body_parameters(q, b);
            let pp = p.dot(&p);
            let half_inv_pp = 1.0 / (2.0 * pp);
            let frame = Frame {
                g: g_matrix(&p),
                p,
                w: 1.0 / (pp * pp),
                half_inv_pp,
                normal_rate: self.gamma[self.rows + b] * half_inv_pp,
            };
            for x in body.touches.clone() {
                let c = &self.entries[x];
                let gc = frame.g * Vector4::new(c[3], c[4], c[5], c[6]);
                let h = body.inv_inertia * gc * frame.w;
                let ct = Vector3::new(c[0], c[1], c[2]) * body.inv_mass;
                self.projected[x] = [gc, ct, h];
            }
            for pair in &self.pairs[body.pairs.clone()] {
                let (cx, px, py) = (
                    &self.entries[pair.x],
                    &self.projected[pair.x],
                    &self.projected[pair.y],
                );
                let translational = cx[0] * py[1][0] + cx[1] * py[1][1] + cx[2] * py[1][2];
                let value = translational + px[0].dot(&py[2]);
                self.s_values[pair.lower] += value;
                if pair.upper != pair.lower {
                    self.s_values[pair.upper] += value;
                }
            }
            let f_r = Vector3::new(forces[7 * b], forces[7 * b + 1], forces[7 * b + 2]);
            let f_p = Vector4::from_fn(|k, _| forces[7 * b + 3 + k] + self.terms[4 * b + k]);
            let a0 = frame.accelerations(body, f_r, f_p);
            for x in body.touches.clone() {
                let ca: f64 = self.entries[x].iter().zip(&a0).map(|(c, a)| c * a).sum();
                self.rhs[self.touches[x].0] += ca;
            }
            self.frames.push(frame);
        }
    }

    /// Factors `S` from `s_values`; the first time, analyses its order and fill at these values.
    fn factor(&mut self, layout: &Layout, t: f64) -> Result<(), ModelError> {
        let rows = self.rows;
        let singular =
            |lu: Option<&SparseLu>, SingularMatrix { column: step }| ModelError::Singular {
                t,
                detail: match lu.map(|lu| lu.pivot_row(step)) {
                    Some(row) => format!(
                        "pivot of constraint row {row} ({}) at step {step} of the sparse Schur \
                         complement's factorization",
                        layout.constraint_names[row]
                    ),
                    None => format!(
                        "no admissible pivot at step {step} of the {rows}×{rows} sparse Schur \
                         complement"
                    ),
                },
            };
        if self.lu.is_none() {
            let lu = SparseLu::analyse(rows, &self.s_pattern, &self.s_values, Pivoting::Diagonal)
                .map_err(|e| singular(None, e))?;
            self.slots = self
                .s_pattern
                .iter()
                .map(|&(r, c)| lu.slot(r, c).expect("the pattern was analysed"))
                .collect();
            self.lu = Some(lu);
        }
        let lu = self.lu.as_mut().expect("analysed");
        let values = lu.values_mut();
        values.fill(0.0);
        for (&slot, &v) in self.slots.iter().zip(&self.s_values) {
            values[slot] = v;
        }
        lu.factor().map_err(|e| singular(self.lu.as_ref(), e))
    }
}

/// A [`SparseSolve`] behind a lock, for a [`Model`] (whose kernels take `&self`) that keeps one:
/// clones get a workspace of their own.
#[derive(Debug)]
pub(crate) struct SharedSolve(Mutex<SparseSolve>);

impl SharedSolve {
    pub(crate) fn new(solve: SparseSolve) -> Self {
        SharedSolve(Mutex::new(solve))
    }

    /// The workspace (a panic elsewhere while it was held leaves nothing a solve relies on).
    pub(crate) fn lock(&self) -> MutexGuard<'_, SparseSolve> {
        self.0.lock().unwrap_or_else(PoisonError::into_inner)
    }
}

impl Clone for SharedSolve {
    fn clone(&self) -> Self {
        SharedSolve::new(self.lock().clone())
    }
}

#[cfg(test)]
mod tests {
    use crate::reference::{ReferenceModel, ReferenceSolve};
    use crate::test_scenes::{aligned_dot1_scene, chain_scene, random_state, Draws, ALL_JOINTS};
    use crate::{Model, ModelError};

    /// `max |a − b| / max |a|`.
    fn relative_error(a: &[f64], b: &[f64]) -> f64 {
        let largest = a.iter().fold(1e-300_f64, |m, x| m.max(x.abs()));
        a.iter()
            .zip(b)
            .fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()))
            / largest
    }

    /// q̈ and λ of `model` at `(q, q̇)` under `forces`.
    fn solve(
        model: &dyn Model,
        q: &[f64],
        qd: &[f64],
        forces: &[f64],
    ) -> Result<(Vec<f64>, Vec<f64>), ModelError> {
        let layout = model.layout();
        let mut qdd = vec![0.0; layout.coordinates()];
        let mut lambda = vec![0.0; layout.constraints()];
        model.accelerations(q, qd, 0.0, forces, &mut qdd, &mut lambda)?;
        Ok((qdd, lambda))
    }

    /// Off the constraint manifold, with random forces, the sparse solve gives the dense one's q̈
    /// and λ on chains of every joint kind, its analysed order kept from the first state on
    /// (states the dense solve finds singular are left out: 15 of the 50). To 1e-7: these
    /// states are off the manifold by up to 0.1 and some nearly singular (the planar chain's worst
    /// differ by 4e-8); the compiled scenes' 1 000 states in `tests/generated_vs_reference.rs` hold
    /// the sparse solve to 1e-9.
    #[test]
    fn agrees_with_the_dense_solve_on_every_joint_kind() {
        let mut rng = Draws::new(11);
        let mut compared = 0;
        for what in ALL_JOINTS {
            let s = chain_scene(what);
            let dense = ReferenceModel::new(&s);
            let sparse = ReferenceModel::with_solve(&s, ReferenceSolve::Sparse);
            assert_eq!(sparse.solve(), ReferenceSolve::Sparse);
            for _ in 0..5 {
                let (q, qd) = random_state(&s, &mut rng);
                let mut forces = vec![0.0; q.len()];
                dense.applied_forces(&q, &qd, 0.0, &[], &mut forces);
                for (f, r) in forces.iter_mut().zip(rng.vec(q.len())) {
                    *f += 10.0 * r;
                }
                let Ok((qdd_d, lambda_d)) = solve(&dense, &q, &qd, &forces) else {
                    continue;
                };
                let (qdd_s, lambda_s) = solve(&sparse, &q, &qd, &forces).expect("regular");
                compared += 1;
                let (e_qdd, e_lambda) = (
                    relative_error(&qdd_d, &qdd_s),
                    relative_error(&lambda_d, &lambda_s),
                );
                assert!(
                    e_qdd < 1e-7 && e_lambda < 1e-7,
                    "{what:?}: q̈ {e_qdd:e}, λ {e_lambda:e}"
                );
            }
        }
        assert!(compared >= 30, "{compared} of 50 states compared");
    }

    /// The dot-1 row between aligned axes is parallel to the normalization row, so the body's
    /// elimination leaves it nothing: a zero Schur complement, reported as singular at its time.
    #[test]
    fn a_singular_configuration_is_an_error() {
        let model = ReferenceModel::with_solve(&aligned_dot1_scene(), ReferenceSolve::Sparse);
        let q = model.scene().initial_coordinates();
        let (mut qdd, mut lambda) = (vec![0.0; 7], vec![0.0; 2]);
        let result = model.accelerations(&q, &[0.0; 7], 2.5, &[0.0; 7], &mut qdd, &mut lambda);
        assert!(
            matches!(&result, Err(ModelError::Singular { t, detail })
                if *t == 2.5 && detail.contains("sparse Schur complement")),
            "{result:?}"
        );
    }
}
