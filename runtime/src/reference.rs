//! The run-time reference assembler: [`ReferenceModel`] implements [`Model`] for any resolved scene
//! from the textbook closed forms of Haug's primitives (Vol. 1, ch. 9 and 11; Euler parameters), with
//! dense nalgebra. It is the second, independent derivation the generated kernels are checked against,
//! so it never differentiates expressions: every Jacobian and γ below is written out by hand.
//!
//! The one identity everything rests on: for `A(p) = E(p) G(p)ᵀ` (a quadratic form in `p`, also off
//! the unit sphere) and a body-fixed vector `a′`,
//! `∂(A a′)/∂p = B(p, a′) = 2 [(e0 I + ẽ) a′, e a′ᵀ − (e0 I + ẽ) ã′]` (3×4, linear in `p`), hence
//! `d(A a′)/dt = B(p, a′) ṗ` and `d²(A a′)/dt² = B(p, a′) p̈ + B(ṗ, a′) ṗ`.
//! With `d = r_j + A_j s_j − r_i − A_i s_i` and `a_i = A_i a′_i`, `a_j = A_j a′_j`:
//!
//! | primitive | Φ | Φ_q (body i; body j) | γ |
//! |---|---|---|---|
//! | dot-1 | `a_iᵀ a_j` | `a_jᵀ [0, B_i(a′_i)]`; `a_iᵀ [0, B_j(a′_j)]` | `−a_jᵀ B(ṗ_i, a′_i) ṗ_i − a_iᵀ B(ṗ_j, a′_j) ṗ_j − 2 ȧ_iᵀ ȧ_j` |
//! | dot-2 | `a_iᵀ d` | `dᵀ [0, B_i(a′_i)] − a_iᵀ [I, B_i(s_i)]`; `a_iᵀ [I, B_j(s_j)]` | `−dᵀ B(ṗ_i, a′_i) ṗ_i − 2 ȧ_iᵀ ḋ − a_iᵀ (B(ṗ_j, s_j) ṗ_j − B(ṗ_i, s_i) ṗ_i)` |
//! | spherical | `d` | `−[I, B_i(s_i)]`; `[I, B_j(s_j)]` | `−B(ṗ_j, s_j) ṗ_j + B(ṗ_i, s_i) ṗ_i` |
//! | distance | `dᵀd − L²` | `−2 dᵀ [I, B_i(s_i)]`; `2 dᵀ [I, B_j(s_j)]` | `−2 ḋᵀḋ − 2 dᵀ (B(ṗ_j, s_j) ṗ_j − B(ṗ_i, s_i) ṗ_i)` |
//!
//! The ground has `A = I`, no coordinates and no velocity. The joints are time-independent, so
//! `Φ_t = 0` and γ has no time terms. Φ, Φ_q and γ are each a pass of their own over the joints that
//! computes its column of the table alone: the sides' kinematics go only as far as that column
//! needs (the world vectors for Φ, their Jacobians for Φ_q, their rates and quadratic-velocity
//! parts for γ).
//!
//! [`Model::accelerations`] assembles the dense KKT matrix of Eq. (3), `[[M, Φ_qᵀ], [Φ_q, 0]]` with
//! `M = blockdiag(m I₃, 4 Gᵀ J′ G)`, equilibrates it symmetrically and solves it by LU with partial
//! pivoting; a zero row or a pivot below `(n + m) ε` of the equilibrated matrix is reported as
//! [`ModelError::Singular`] (fast-cabin's smallest pivot is about 2e-3). A model made with
//! [`ReferenceSolve::Sparse`] solves instead by the generated kernels' own method, done at run time
//! from these kernels' numbers ([`SparseSolve`]): the generic twin the generated route is timed
//! against.

use model_spec::kinematics::{g_matrix, rotation};
use model_spec::{BodyRef, Joint, Primitive, Scene};
use nalgebra::{DMatrix, DVector, Matrix3, Matrix4, RowSVector, SMatrix, Vector3, Vector4};

use crate::forces::{add_point_force, apply_load, spring_tension};
use crate::model::{Layout, Model, ModelError};
use crate::sparse_solve::{SharedSolve, SparseSolve};
use crate::state::{b_matrix, body_parameters, body_position};

/// How far a [`Side`] computes the kinematics of its vectors and points: each level adds to the
/// one before it, and what a level leaves out stays zero. Each kernel asks for the least its own
/// quantity needs (Φ the values, Φ_q the Jacobians, γ the rates and quadratic terms).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) enum Level {
    /// The world vector only.
    Value,
    /// And its Jacobian.
    Jacobian,
    /// And its time derivative.
    Rate,
    /// And the quadratic-velocity part of its second derivative.
    Quadratic,
}

/// One side (body i or j) of a joint or force element at a state: ground, or a body's coordinates,
/// velocities and rotation matrix, with the [`Level`] its kinematics are computed to.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Side {
    body: Option<usize>,
    level: Level,
    r: Vector3<f64>,
    p: Vector4<f64>,
    /// `A(p)`, computed once for all the vectors and points of the side.
    rotation: Matrix3<f64>,
    rd: Vector3<f64>,
    pd: Vector4<f64>,
}

/// A world vector attached to a [`Side`] and its derivatives, as far as the side's [`Level`].
#[derive(Clone, Copy, Debug)]
pub(crate) struct Kinematics {
    /// The world vector (`A a′`, or `r + A s′` for a point).
    pub value: Vector3<f64>,
    /// Its derivative with respect to the side's 7 coordinates (zero for the ground).
    pub jacobian: SMatrix<f64, 3, 7>,
    /// Its time derivative.
    pub rate: Vector3<f64>,
    /// The quadratic-velocity part of its second derivative, `B(ṗ, a′) ṗ`.
    pub quadratic: Vector3<f64>,
}

impl Side {
    /// The side `body` at `q` with velocities `qd` (`None`: at rest), its kinematics computed to
    /// `level`.
    pub(crate) fn new(body: BodyRef, q: &[f64], qd: Option<&[f64]>, level: Level) -> Self {
        match body {
            BodyRef::Ground => Side {
                body: None,
                level,
                r: Vector3::zeros(),
                p: Vector4::new(1.0, 0.0, 0.0, 0.0),
                rotation: Matrix3::identity(),
                rd: Vector3::zeros(),
                pd: Vector4::zeros(),
            },
            BodyRef::Body(k) => {
                let p = body_parameters(q, k);
                Side {
                    body: Some(k),
                    level,
                    r: body_position(q, k),
                    p,
                    rotation: rotation(&p),
                    rd: qd.map_or(Vector3::zeros(), |v| body_position(v, k)),
                    pd: qd.map_or(Vector4::zeros(), |v| body_parameters(v, k)),
                }
            }
        }
    }

    /// The body-fixed direction `a′` in the world: `A a′`.
    pub(crate) fn vector(&self, a: &Vector3<f64>) -> Kinematics {
        let mut kin = Kinematics {
            value: self.rotation * a,
            jacobian: SMatrix::zeros(),
            rate: Vector3::zeros(),
            quadratic: Vector3::zeros(),
        };
        if self.body.is_none() || self.level == Level::Value {
            return kin;
        }
        let b = b_matrix(&self.p, a);
        kin.jacobian.fixed_view_mut::<3, 4>(0, 3).copy_from(&b);
        if self.level >= Level::Rate {
            kin.rate = b * self.pd;
        }
        if self.level >= Level::Quadratic {
            kin.quadratic = b_matrix(&self.pd, a) * self.pd;
        }
        kin
    }

    /// The body-fixed point `s′` in the world: `r + A s′`.
    pub(crate) fn point(&self, s: &Vector3<f64>) -> Kinematics {
        let mut kin = self.vector(s);
        if self.body.is_some() {
            kin.value += self.r;
            if self.level >= Level::Jacobian {
                kin.jacobian
                    .fixed_view_mut::<3, 3>(0, 0)
                    .copy_from(&Matrix3::identity());
            }
            if self.level >= Level::Rate {
                kin.rate += self.rd;
            }
        }
        kin
    }
}

/// The separation `d = P_j − P_i` of a point on each side, with the two points' kinematics.
struct Separation {
    pi: Kinematics,
    pj: Kinematics,
    d: Vector3<f64>,
    rate: Vector3<f64>,
    quadratic: Vector3<f64>,
}

impl Separation {
    fn new(side_i: &Side, s_i: &Vector3<f64>, side_j: &Side, s_j: &Vector3<f64>) -> Self {
        let (pi, pj) = (side_i.point(s_i), side_j.point(s_j));
        Separation {
            pi,
            pj,
            d: pj.value - pi.value,
            rate: pj.rate - pi.rate,
            quadratic: pj.quadratic - pi.quadratic,
        }
    }
}

/// A primitive's rows of one quantity between `side_i` and `side_j`, in row order, given to the
/// last argument.
type PrimitiveRows<T> = fn(&Primitive, &Side, &Side, &mut dyn FnMut(T));

/// One quantity of the joint rows: how far its sides' kinematics go and each primitive's formula
/// for it (a column of the table in the module documentation).
struct Quantity<T> {
    level: Level,
    rows: PrimitiveRows<T>,
}

/// Φ's joint rows.
const PHI: Quantity<f64> = Quantity {
    level: Level::Value,
    rows: primitive_values,
};

/// Φ_q's joint rows.
const PHI_Q: Quantity<JacobianRow> = Quantity {
    level: Level::Jacobian,
    rows: primitive_jacobians,
};

/// γ's joint rows.
const GAMMA: Quantity<f64> = Quantity {
    level: Level::Quadratic,
    rows: primitive_gammas,
};

/// A joint row of Φ_q: its blocks on the 7 coordinates of body i and on those of body j.
type JacobianRow = (RowSVector<f64, 7>, RowSVector<f64, 7>);

/// Φ of the rows of `prim`.
fn primitive_values(prim: &Primitive, side_i: &Side, side_j: &Side, emit: &mut dyn FnMut(f64)) {
    match prim {
        Primitive::Dot1 { a_i, a_j } => {
            emit(side_i.vector(a_i).value.dot(&side_j.vector(a_j).value));
        }
        Primitive::Dot2 { a_i, s_i, s_j } => {
            let d = Separation::new(side_i, s_i, side_j, s_j).d;
            emit(side_i.vector(a_i).value.dot(&d));
        }
        Primitive::Spherical { s_i, s_j } => {
            let d = Separation::new(side_i, s_i, side_j, s_j).d;
            for axis in 0..3 {
                emit(d[axis]);
            }
        }
        Primitive::Distance { s_i, s_j, length } => {
            let d = Separation::new(side_i, s_i, side_j, s_j).d;
            emit(d.dot(&d) - length * length);
        }
    }
}

/// Φ_q of the rows of `prim`.
fn primitive_jacobians(
    prim: &Primitive,
    side_i: &Side,
    side_j: &Side,
    emit: &mut dyn FnMut(JacobianRow),
) {
    match prim {
        Primitive::Dot1 { a_i, a_j } => {
            let (ai, aj) = (side_i.vector(a_i), side_j.vector(a_j));
            emit((
                aj.value.transpose() * ai.jacobian,
                ai.value.transpose() * aj.jacobian,
            ));
        }
        Primitive::Dot2 { a_i, s_i, s_j } => {
            let ai = side_i.vector(a_i);
            let s = Separation::new(side_i, s_i, side_j, s_j);
            emit((
                s.d.transpose() * ai.jacobian - ai.value.transpose() * s.pi.jacobian,
                ai.value.transpose() * s.pj.jacobian,
            ));
        }
        Primitive::Spherical { s_i, s_j } => {
            let s = Separation::new(side_i, s_i, side_j, s_j);
            for axis in 0..3 {
                emit((
                    -s.pi.jacobian.row(axis),
                    s.pj.jacobian.row(axis).into_owned(),
                ));
            }
        }
        Primitive::Distance { s_i, s_j, .. } => {
            let s = Separation::new(side_i, s_i, side_j, s_j);
            emit((
                -2.0 * s.d.transpose() * s.pi.jacobian,
                2.0 * s.d.transpose() * s.pj.jacobian,
            ));
        }
    }
}

/// γ of the rows of `prim`.
fn primitive_gammas(prim: &Primitive, side_i: &Side, side_j: &Side, emit: &mut dyn FnMut(f64)) {
    match prim {
        Primitive::Dot1 { a_i, a_j } => {
            let (ai, aj) = (side_i.vector(a_i), side_j.vector(a_j));
            emit(
                -aj.value.dot(&ai.quadratic)
                    - ai.value.dot(&aj.quadratic)
                    - 2.0 * ai.rate.dot(&aj.rate),
            );
        }
        Primitive::Dot2 { a_i, s_i, s_j } => {
            let ai = side_i.vector(a_i);
            let s = Separation::new(side_i, s_i, side_j, s_j);
            emit(-s.d.dot(&ai.quadratic) - 2.0 * ai.rate.dot(&s.rate) - ai.value.dot(&s.quadratic));
        }
        Primitive::Spherical { s_i, s_j } => {
            let s = Separation::new(side_i, s_i, side_j, s_j);
            for axis in 0..3 {
                emit(-s.quadratic[axis]);
            }
        }
        Primitive::Distance { s_i, s_j, .. } => {
            let s = Separation::new(side_i, s_i, side_j, s_j);
            emit(-2.0 * s.rate.dot(&s.rate) - 2.0 * s.d.dot(&s.quadratic));
        }
    }
}

/// How a [`ReferenceModel`] solves Eq. (3) in [`Model::accelerations`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ReferenceSolve {
    /// The dense KKT matrix, equilibrated, by LU with partial pivoting: a method independent of
    /// the generated kernels', to check them against.
    Dense,
    /// The generated kernels' method at run time ([`SparseSolve`]): per-body elimination and a
    /// fixed-pattern sparse factorization of the Schur complement, the generic baseline the
    /// generated kernels are timed against.
    Sparse,
}

/// The generic assembler of Eq. (3) for one scene (see the module documentation for the formulas).
#[derive(Clone, Debug)]
pub struct ReferenceModel {
    scene: Scene,
    layout: Layout,
    pattern: Vec<(usize, usize)>,
    /// The workspace of [`ReferenceSolve::Sparse`] (`None`: [`ReferenceSolve::Dense`]).
    sparse: Option<SharedSolve>,
}

impl ReferenceModel {
    /// The reference model of a resolved (validated) scene, solving by the dense KKT LU.
    pub fn new(scene: &Scene) -> Self {
        Self::with_solve(scene, ReferenceSolve::Dense)
    }

    /// The reference model of a resolved (validated) scene with the given solve.
    pub fn with_solve(scene: &Scene, solve: ReferenceSolve) -> Self {
        let layout = Layout::of_scene(scene);
        let mut pattern = Vec::new();
        let mut row = 0;
        for joint in &scene.joints {
            for _ in 0..joint.equations() {
                for body in [joint.body_i, joint.body_j] {
                    if let BodyRef::Body(k) = body {
                        pattern.extend((0..7).map(|c| (row, 7 * k + c)));
                    }
                }
                row += 1;
            }
        }
        for k in 0..scene.bodies.len() {
            pattern.extend((3..7).map(|c| (row + k, 7 * k + c)));
        }
        let sparse = (solve == ReferenceSolve::Sparse)
            .then(|| SharedSolve::new(SparseSolve::new(scene, &layout, &pattern)));
        ReferenceModel {
            scene: scene.clone(),
            layout,
            pattern,
            sparse,
        }
    }

    /// How this model solves Eq. (3).
    pub fn solve(&self) -> ReferenceSolve {
        match self.sparse {
            Some(_) => ReferenceSolve::Sparse,
            None => ReferenceSolve::Dense,
        }
    }

    /// The scene this model was built from.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// Every joint row of one `quantity` in row order (the written rows without the redundant
    /// ones), with its joint, evaluated at `q` and `qd` (`None`: at rest).
    fn for_each_joint_row<T>(
        &self,
        q: &[f64],
        qd: Option<&[f64]>,
        quantity: Quantity<T>,
        mut visit: impl FnMut(usize, &Joint, T),
    ) {
        let mut row = 0;
        for joint in &self.scene.joints {
            let side_i = Side::new(joint.body_i, q, qd, quantity.level);
            let side_j = Side::new(joint.body_j, q, qd, quantity.level);
            let mut written = 0;
            for prim in &joint.primitives {
                (quantity.rows)(prim, &side_i, &side_j, &mut |r| {
                    if joint.keeps(written) {
                        visit(row, joint, r);
                        row += 1;
                    }
                    written += 1;
                });
            }
        }
    }

    /// The dense KKT matrix of Eq. (3), `[[M, Φ_qᵀ], [Φ_q, 0]]`, `(n + m)` square.
    fn kkt_matrix(&self, q: &[f64], t: f64) -> DMatrix<f64> {
        let (n, m) = (self.layout.coordinates(), self.layout.constraints());
        let mut kkt = DMatrix::zeros(n + m, n + m);
        let mut blocks = vec![0.0; 16 * self.layout.bodies()];
        self.mass_blocks(q, &mut blocks);
        for (k, body) in self.scene.bodies.iter().enumerate() {
            for a in 0..3 {
                kkt[(7 * k + a, 7 * k + a)] = body.mass;
            }
            for a in 0..4 {
                for b in 0..4 {
                    kkt[(7 * k + 3 + a, 7 * k + 3 + b)] = blocks[16 * k + 4 * a + b];
                }
            }
        }
        let jac = self.jacobian_dense(q, t);
        kkt.view_mut((n, 0), (m, n)).copy_from(&jac);
        kkt.view_mut((0, n), (n, m)).copy_from(&jac.transpose());
        kkt
    }
}

/// Solves the square system `a x = b` by dense LU with partial pivoting after a symmetric
/// equilibration (`D a D`, with `D` from a few Ruiz sweeps so that every row and column has a largest
/// entry near 1: the masses of fast-cabin span 20 kg to 46 t). The system counts as singular when a
/// row is zero or when a pivot of the equilibrated matrix is below `dim · ε`; `row_name` names rows in
/// the error.
fn solve_equilibrated(
    a: DMatrix<f64>,
    b: DVector<f64>,
    t: f64,
    row_name: impl Fn(usize) -> String,
) -> Result<DVector<f64>, ModelError> {
    let dim = a.nrows();
    if dim == 0 {
        // nothing to solve (a scene without moving bodies); nalgebra's LU solve needs a row
        return Ok(DVector::zeros(0));
    }
    let mut a = a;
    let mut scale = DVector::from_element(dim, 1.0);
    for _ in 0..6 {
        let row_max: Vec<f64> = (0..dim).map(|i| a.row(i).amax()).collect();
        if let Some(i) = row_max.iter().position(|&r| r == 0.0 || !r.is_finite()) {
            return Err(ModelError::Singular {
                t,
                detail: format!(
                    "row `{}` of the system matrix is zero or not finite",
                    row_name(i)
                ),
            });
        }
        let s: Vec<f64> = row_max.iter().map(|r| 1.0 / r.sqrt()).collect();
        for i in 0..dim {
            scale[i] *= s[i];
            for j in 0..dim {
                a[(i, j)] *= s[i] * s[j];
            }
        }
    }
    let lu = a.lu();
    let tolerance = dim as f64 * f64::EPSILON;
    let u = lu.u();
    let (pivot_row, pivot) =
        (0..dim)
            .map(|i| (i, u[(i, i)].abs()))
            .fold(
                (0, f64::INFINITY),
                |best, c| if c.1 < best.1 { c } else { best },
            );
    if pivot <= tolerance {
        return Err(ModelError::Singular {
            t,
            detail: format!(
                "pivot {pivot:.3e} (tolerance {tolerance:.1e}) at step {pivot_row} of the \
                 equilibrated {dim}×{dim} system"
            ),
        });
    }
    let rhs = b.component_mul(&scale);
    let y = lu.solve(&rhs).ok_or_else(|| ModelError::Singular {
        t,
        detail: format!("LU of the {dim}×{dim} system failed"),
    })?;
    let x = y.component_mul(&scale);
    if x.iter().all(|v| v.is_finite()) {
        Ok(x)
    } else {
        Err(ModelError::Singular {
            t,
            detail: "the solution is not finite (non-finite state or forces?)".to_string(),
        })
    }
}

impl Model for ReferenceModel {
    fn layout(&self) -> &Layout {
        &self.layout
    }

    fn constraints(&self, q: &[f64], _t: f64, out: &mut [f64]) {
        debug_assert_eq!(out.len(), self.layout.constraints());
        self.for_each_joint_row(q, None, PHI, |row, _, value| out[row] = value);
        let first = self.layout.joint_constraints();
        for k in 0..self.layout.bodies() {
            let p = body_parameters(q, k);
            out[first + k] = p.dot(&p) - 1.0;
        }
    }

    fn jacobian_pattern(&self) -> &[(usize, usize)] {
        &self.pattern
    }

    fn jacobian_values(&self, q: &[f64], _t: f64, values: &mut [f64]) {
        debug_assert_eq!(values.len(), self.pattern.len());
        let mut next = 0;
        self.for_each_joint_row(q, None, PHI_Q, |_, joint, (jac_i, jac_j)| {
            for (body, block) in [(joint.body_i, &jac_i), (joint.body_j, &jac_j)] {
                if let BodyRef::Body(_) = body {
                    values[next..next + 7].copy_from_slice(block.as_slice());
                    next += 7;
                }
            }
        });
        for k in 0..self.layout.bodies() {
            let p = body_parameters(q, k);
            for c in 0..4 {
                values[next + c] = 2.0 * p[c];
            }
            next += 4;
        }
    }

    fn gamma(&self, q: &[f64], qd: &[f64], _t: f64, out: &mut [f64]) {
        debug_assert_eq!(out.len(), self.layout.constraints());
        self.for_each_joint_row(q, Some(qd), GAMMA, |row, _, gamma| out[row] = gamma);
        let first = self.layout.joint_constraints();
        for k in 0..self.layout.bodies() {
            let pd = body_parameters(qd, k);
            out[first + k] = -2.0 * pd.dot(&pd);
        }
    }

    fn mass_blocks(&self, q: &[f64], out: &mut [f64]) {
        debug_assert_eq!(out.len(), 16 * self.layout.bodies());
        for (k, body) in self.scene.bodies.iter().enumerate() {
            let g = g_matrix(&body_parameters(q, k));
            let block: Matrix4<f64> = 4.0 * g.transpose() * body.inertia * g;
            for a in 0..4 {
                for b in 0..4 {
                    out[16 * k + 4 * a + b] = block[(a, b)];
                }
            }
        }
    }

    fn velocity_terms(&self, q: &[f64], qd: &[f64], out: &mut [f64]) {
        debug_assert_eq!(out.len(), 4 * self.layout.bodies());
        for (k, body) in self.scene.bodies.iter().enumerate() {
            let g_dot = g_matrix(&body_parameters(qd, k));
            let terms = 8.0 * g_dot.transpose() * body.inertia * g_dot * body_parameters(q, k);
            out[4 * k..4 * k + 4].copy_from_slice(terms.as_slice());
        }
    }

    fn applied_forces(&self, q: &[f64], qd: &[f64], _t: f64, u: &[f64], out: &mut [f64]) {
        debug_assert_eq!(out.len(), self.layout.coordinates());
        debug_assert_eq!(u.len(), self.layout.actuators());
        out.fill(0.0);
        for (k, body) in self.scene.bodies.iter().enumerate() {
            let weight = body.mass * self.scene.gravity;
            for a in 0..3 {
                out[7 * k + a] += weight[a];
            }
        }
        for spring in &self.scene.springs {
            let pi = Side::new(spring.body_i, q, Some(qd), Level::Rate).point(&spring.point_i);
            let pj = Side::new(spring.body_j, q, Some(qd), Level::Rate).point(&spring.point_j);
            let d = pj.value - pi.value;
            let length = d.norm();
            if length <= 0.0 {
                continue; // coincident points: no line of action
            }
            // Eq. (11) with the sign restored: l̇ = (d/l)ᵀ (ṙ_j + Ȧ_j s_j − ṙ_i − Ȧ_i s_i).
            let rate = d.dot(&(pj.rate - pi.rate)) / length;
            let tension = spring_tension(spring, length, rate);
            let on_i = d * (tension / length);
            add_point_force(q, spring.body_i, &spring.point_i, &on_i, out);
            add_point_force(q, spring.body_j, &spring.point_j, &-on_i, out);
        }
        for (actuator, &force) in self.scene.actuators.iter().zip(u) {
            let pi = Side::new(actuator.body_i, q, None, Level::Value).point(&actuator.point_i);
            let pj = Side::new(actuator.body_j, q, None, Level::Value).point(&actuator.point_j);
            let d = pi.value - pj.value;
            let length = d.norm();
            if length <= 0.0 {
                continue;
            }
            let on_i = d * (force / length);
            add_point_force(q, actuator.body_i, &actuator.point_i, &on_i, out);
            add_point_force(q, actuator.body_j, &actuator.point_j, &-on_i, out);
        }
        for load in &self.scene.loads {
            apply_load(q, load, out);
        }
    }

    fn accelerations(
        &self,
        q: &[f64],
        qd: &[f64],
        t: f64,
        forces: &[f64],
        qdd: &mut [f64],
        lambda: &mut [f64],
    ) -> Result<(), ModelError> {
        self.layout
            .check_acceleration_arguments(q, qd, forces, qdd, lambda)?;
        if let Some(sparse) = &self.sparse {
            return sparse.lock().solve(self, q, qd, t, forces, qdd, lambda);
        }
        let (n, m) = (self.layout.coordinates(), self.layout.constraints());
        let mut rhs = DVector::zeros(n + m);
        rhs.rows_mut(0, n).copy_from_slice(forces);
        let mut terms = vec![0.0; 4 * self.layout.bodies()];
        self.velocity_terms(q, qd, &mut terms);
        for k in 0..self.layout.bodies() {
            for a in 0..4 {
                rhs[7 * k + 3 + a] += terms[4 * k + a];
            }
        }
        let mut gamma = vec![0.0; m];
        self.gamma(q, qd, t, &mut gamma);
        rhs.rows_mut(n, m).copy_from_slice(&gamma);
        let layout = &self.layout;
        let x = solve_equilibrated(self.kkt_matrix(q, t), rhs, t, |i| {
            if i < n {
                layout.coordinate_names[i].clone()
            } else {
                layout.constraint_names[i - n].clone()
            }
        })?;
        qdd.copy_from_slice(x.rows(0, n).as_slice());
        lambda.copy_from_slice(x.rows(n, m).as_slice());
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_scenes::TestJoint;
    use crate::test_scenes::{
        aligned_dot1_scene, body, chain_scene, joint, pendulum, random_state, scene, solve, Draws,
    };
    use crate::test_scenes::{local_point, ALL_JOINTS};
    use model_spec::kinematics::e_matrix;
    use model_spec::{Actuator, JointKind, Load, Spring};

    /// Largest entry of `a − b` relative to the largest of `a` (at least 1).
    fn relative_error(a: &[f64], b: &[f64]) -> f64 {
        let largest = a.iter().fold(1.0_f64, |m, x| m.max(x.abs()));
        a.iter()
            .zip(b)
            .fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()))
            / largest
    }

    fn constraints_at(model: &ReferenceModel, q: &[f64]) -> DVector<f64> {
        let mut out = DVector::zeros(model.layout().constraints());
        model.constraints(q, 0.0, out.as_mut_slice());
        out
    }

    /// Central differences of `f` along `direction` at `q`, step `h`.
    fn directional<T>(q: &[f64], direction: &[f64], h: f64, f: impl Fn(&[f64]) -> T) -> T
    where
        T: std::ops::Sub<Output = T> + std::ops::Div<f64, Output = T>,
    {
        let shifted =
            |s: f64| -> Vec<f64> { q.iter().zip(direction).map(|(x, d)| x + s * d).collect() };
        (f(&shifted(h)) - f(&shifted(-h))) / (2.0 * h)
    }

    /// Tolerance of the finite-difference checks (relative; the central-difference error with
    /// h = 1e-5 on these polynomials of degree ≤ 4 is about 1e-10).
    const FD_TOLERANCE: f64 = 1e-7;

    #[test]
    fn jacobian_matches_central_differences_of_constraints() {
        let mut rng = Draws::new(1);
        for what in ALL_JOINTS {
            let model = ReferenceModel::new(&chain_scene(what));
            for _ in 0..5 {
                let (q, _) = random_state(model.scene(), &mut rng);
                let jac = model.jacobian_dense(&q, 0.0);
                let mut fd = DMatrix::zeros(jac.nrows(), jac.ncols());
                for c in 0..q.len() {
                    let mut e = vec![0.0; q.len()];
                    e[c] = 1.0;
                    fd.set_column(c, &directional(&q, &e, 1e-5, |x| constraints_at(&model, x)));
                }
                let err = relative_error(jac.as_slice(), fd.as_slice());
                assert!(err < FD_TOLERANCE, "{what:?}: Φ_q off by {err:e}");
            }
        }
    }

    #[test]
    fn gamma_matches_central_differences_of_jacobian_times_velocity() {
        let mut rng = Draws::new(2);
        for what in ALL_JOINTS {
            let model = ReferenceModel::new(&chain_scene(what));
            for _ in 0..5 {
                let (q, qd) = random_state(model.scene(), &mut rng);
                let velocity = DVector::from_column_slice(&qd);
                let rate = |x: &[f64]| model.jacobian_dense(x, 0.0) * &velocity;
                let expected = -directional(&q, &qd, 1e-5, rate);
                let mut gamma = DVector::zeros(model.layout().constraints());
                model.gamma(&q, &qd, 0.0, gamma.as_mut_slice());
                let err = relative_error(gamma.as_slice(), expected.as_slice());
                assert!(err < FD_TOLERANCE, "{what:?}: γ off by {err:e}");
            }
        }
    }

    #[test]
    fn kinetic_energy_of_mass_blocks_matches_rigid_body_energy() {
        let mut rng = Draws::new(4);
        let bodies = vec![
            body("a", 2.5, rng.vector3(), rng.unit_parameters()),
            body("b", 0.7, rng.vector3(), rng.unit_parameters()),
        ];
        let model = ReferenceModel::new(&scene(bodies, Vec::new()));
        for _ in 0..5 {
            let mut q = Vec::new();
            let mut qd = Vec::new();
            for _ in 0..2 {
                let p = rng.unit_parameters();
                let pd = rng.vector3().push(rng.symmetric());
                let pd = pd - p * p.dot(&pd); // tangent to the unit sphere
                q.extend(rng.vector3().iter().chain(p.iter()));
                qd.extend(rng.vector3().iter().chain(pd.iter()));
            }
            let mut blocks = vec![0.0; 32];
            model.mass_blocks(&q, &mut blocks);
            let (mut from_blocks, mut rigid) = (0.0, 0.0);
            for (k, body) in model.scene().bodies.iter().enumerate() {
                let (v, p, pd) = (
                    body_position(&qd, k),
                    body_parameters(&q, k),
                    body_parameters(&qd, k),
                );
                let block = Matrix4::from_row_slice(&blocks[16 * k..16 * k + 16]);
                from_blocks += 0.5 * body.mass * v.dot(&v) + 0.5 * pd.dot(&(block * pd));
                // ω̃′ = Aᵀ Ȧ, with Ȧ by central differences (independent of G).
                let h = 1e-5;
                let a_dot = (rotation(&(p + h * pd)) - rotation(&(p - h * pd))) / (2.0 * h);
                let w = rotation(&p).transpose() * a_dot;
                let omega = Vector3::new(w[(2, 1)], w[(0, 2)], w[(1, 0)]);
                rigid += 0.5 * body.mass * v.dot(&v) + 0.5 * omega.dot(&(body.inertia * omega));
            }
            assert!(
                (from_blocks - rigid).abs() < 1e-8 * rigid,
                "{from_blocks} vs {rigid}"
            );
        }
    }

    #[test]
    fn pendulum_accelerations_match_the_closed_form() {
        for (theta, omega) in [(0.3, 0.0), (1.0, 2.0), (-2.5, -1.5)] {
            let (model, q, qd) = pendulum(theta, omega);
            let (qdd, _) = solve(&model, &q, &qd, &[]);
            let (mass, arm, inertia_x) = (3.0, 0.5, 0.2);
            let alpha = -mass * 9.81 * arm * theta.sin() / (inertia_x + mass * arm * arm);
            let rho = body_position(&q, 0);
            let (w, w_dot) = (Vector3::x() * omega, Vector3::x() * alpha);
            let expected = w_dot.cross(&rho) + w.cross(&w.cross(&rho));
            let p = body_parameters(&q, 0);
            let body_alpha = 2.0 * g_matrix(&p) * body_parameters(&qdd, 0);
            assert!((body_position(&qdd, 0) - expected).norm() < 1e-10);
            assert!((rotation(&p) * body_alpha - w_dot).norm() < 1e-10);
        }
    }

    #[test]
    fn free_body_obeys_eulers_equations() {
        // Torque-free tumbling about a non-principal axis: J′ ω̇′ = −ω′ × J′ ω′, r̈ = g.
        let mut rng = Draws::new(10);
        for _ in 0..5 {
            let (s, q, qd) = two_free_bodies(&mut rng);
            let model = ReferenceModel::new(&s);
            let (qdd, _) = solve(&model, &q, &qd, &[]);
            for (k, body) in s.bodies.iter().enumerate() {
                let g = g_matrix(&body_parameters(&q, k));
                let omega = 2.0 * g * body_parameters(&qd, k);
                let alpha = 2.0 * g * body_parameters(&qdd, k);
                let euler = body.inertia * alpha + omega.cross(&(body.inertia * omega));
                assert!(euler.norm() < 1e-10 * body.mass, "{euler}");
                assert!(body_position(&qdd, k).norm() < 1e-12);
            }
        }
    }

    #[test]
    fn slider_on_an_inclined_translational_joint_accelerates_with_gravity_along_it() {
        let mut rng = Draws::new(5);
        let bodies = vec![body("slider", 1.5, rng.vector3(), rng.unit_parameters())];
        let axis = Vector3::new(1.0, 0.5, 2.0).normalize();
        let rail = joint(
            &bodies,
            "rail",
            TestJoint::Kind(JointKind::Translational),
            BodyRef::Ground,
            BodyRef::Body(0),
            bodies[0].position + Vector3::new(0.1, 0.2, 0.0),
            axis,
        );
        let model = ReferenceModel::new(&scene(bodies, vec![rail]));
        let q = model.scene().initial_coordinates();
        let mut qd = vec![0.0; 7];
        qd[..3].copy_from_slice((0.7 * axis).as_slice());
        let (qdd, _) = solve(&model, &q, &qd, &[]);
        let expected = axis * model.scene().gravity.dot(&axis);
        assert!((body_position(&qdd, 0) - expected).norm() < 1e-10);
        assert!(body_parameters(&qdd, 0).norm() < 1e-10);
    }

    #[test]
    fn fast_cabin_is_assembled_with_independent_constraints() {
        // docs/plant.md: 98 coordinates, 80 independent constraints, 18 degrees of freedom, and the
        // initial pose satisfies every constraint.
        let model = ReferenceModel::new(&crate::test_scenes::fast_cabin());
        let q = model.scene().initial_coordinates();
        assert_eq!(
            (model.layout().coordinates(), model.layout().constraints()),
            (98, 80)
        );
        let phi = constraints_at(&model, &q);
        assert!(phi.amax() < 1e-12, "{}", phi.amax());
        let singular = model.jacobian_dense(&q, 0.0).singular_values();
        let rank = singular
            .iter()
            .filter(|&&s| s > 1e-9 * singular.max())
            .count();
        assert_eq!(rank, 80, "{singular}");
    }

    #[test]
    fn aligned_dot1_axes_are_a_singular_configuration() {
        let model = ReferenceModel::new(&aligned_dot1_scene());
        let q = model.scene().initial_coordinates();
        let (mut qdd, mut lambda) = (vec![0.0; 7], vec![0.0; 2]);
        let result = model.accelerations(&q, &[0.0; 7], 1.5, &[0.0; 7], &mut qdd, &mut lambda);
        assert!(
            matches!(result, Err(ModelError::Singular { t, .. }) if t == 1.5),
            "{result:?}"
        );
    }

    #[test]
    fn wrong_sizes_are_reported() {
        let (model, q, qd) = pendulum(0.1, 0.0);
        let (mut qdd, mut lambda) = (vec![0.0; 7], vec![0.0; 4]);
        let result = model.accelerations(&q, &qd, 0.0, &[0.0; 6], &mut qdd, &mut lambda);
        assert_eq!(
            result,
            Err(ModelError::Size {
                what: "forces",
                got: 6,
                expected: 7
            })
        );
    }

    /// Power of the generalized forces `Qᵀ q̇` of a model with one force element and no gravity.
    fn power(model: &ReferenceModel, q: &[f64], qd: &[f64], u: &[f64]) -> f64 {
        let mut forces = vec![0.0; q.len()];
        model.applied_forces(q, qd, 0.0, u, &mut forces);
        forces.iter().zip(qd).map(|(f, v)| f * v).sum()
    }

    /// Two bodies, no gravity, unit Euler parameters and velocities tangent to the unit sphere.
    fn two_free_bodies(rng: &mut Draws) -> (Scene, Vec<f64>, Vec<f64>) {
        let mut s = scene(
            vec![
                body("a", 2.0, rng.vector3(), rng.unit_parameters()),
                body(
                    "b",
                    1.0,
                    rng.vector3() + Vector3::x() * 3.0,
                    rng.unit_parameters(),
                ),
            ],
            Vec::new(),
        );
        s.gravity = Vector3::zeros();
        let q = s.initial_coordinates();
        let mut qd = rng.vec(14);
        for k in 0..2 {
            let (p, pd) = (body_parameters(&q, k), body_parameters(&qd, k));
            let tangent = pd - p * p.dot(&pd);
            qd[7 * k + 3..7 * k + 7].copy_from_slice(tangent.as_slice());
        }
        (s, q, qd)
    }

    /// Distance between the two element points along the motion `q + h q̇`.
    fn element_length(q: &[f64], bodies: [BodyRef; 2], points: [Vector3<f64>; 2]) -> f64 {
        let pi = Side::new(bodies[0], q, None, Level::Value)
            .point(&points[0])
            .value;
        let pj = Side::new(bodies[1], q, None, Level::Value)
            .point(&points[1])
            .value;
        (pj - pi).norm()
    }

    #[test]
    fn spring_power_is_minus_tension_times_lengthening_rate() {
        let mut rng = Draws::new(6);
        for (bi, bj) in [
            (BodyRef::Body(0), BodyRef::Body(1)),
            (BodyRef::Ground, BodyRef::Body(1)),
        ] {
            let (mut s, q, qd) = two_free_bodies(&mut rng);
            let points = [rng.vector3(), rng.vector3()];
            s.springs.push(Spring {
                name: "spring".to_string(),
                body_i: bi,
                point_i: points[0],
                body_j: bj,
                point_j: points[1],
                stiffness: 100.0,
                damping: 7.0,
                rest_length: 0.5,
                tension_only: false,
            });
            let model = ReferenceModel::new(&s);
            let length = element_length(&q, [bi, bj], points);
            let rate = directional(&q, &qd, 1e-6, |x| element_length(x, [bi, bj], points));
            let tension = 100.0 * (length - 0.5) + 7.0 * rate;
            let got = power(&model, &q, &qd, &[]);
            assert!(
                (got + tension * rate).abs() < 1e-7 * tension.abs().max(1.0),
                "{got}"
            );
        }
    }

    #[test]
    fn slack_cable_pulls_nothing() {
        let mut rng = Draws::new(7);
        let (mut s, q, qd) = two_free_bodies(&mut rng);
        s.springs.push(Spring {
            name: "cable".to_string(),
            body_i: BodyRef::Body(0),
            point_i: Vector3::zeros(),
            body_j: BodyRef::Body(1),
            point_j: Vector3::zeros(),
            stiffness: 100.0,
            damping: 0.0,
            rest_length: 100.0,
            tension_only: true,
        });
        let mut forces = vec![1.0; 14];
        ReferenceModel::new(&s).applied_forces(&q, &qd, 0.0, &[], &mut forces);
        assert!(forces.iter().all(|&f| f == 0.0), "{forces:?}");
    }

    #[test]
    fn actuator_power_is_force_times_lengthening_rate() {
        let mut rng = Draws::new(8);
        let (mut s, q, qd) = two_free_bodies(&mut rng);
        let points = [rng.vector3(), rng.vector3()];
        let bodies = [BodyRef::Body(0), BodyRef::Body(1)];
        s.actuators.push(Actuator {
            name: "leg".to_string(),
            body_i: bodies[0],
            point_i: points[0],
            body_j: bodies[1],
            point_j: points[1],
        });
        let model = ReferenceModel::new(&s);
        let rate = directional(&q, &qd, 1e-6, |x| element_length(x, bodies, points));
        let got = power(&model, &q, &qd, &[250.0]);
        assert!(
            (got - 250.0 * rate).abs() < 1e-7 * 250.0,
            "{got} vs {}",
            250.0 * rate
        );
    }

    #[test]
    fn constant_loads_do_the_work_of_a_force_at_a_point_and_a_torque() {
        let mut rng = Draws::new(9);
        let (mut s, q, qd) = two_free_bodies(&mut rng);
        let (point, force, torque) = (rng.vector3(), rng.vector3(), rng.vector3());
        s.loads.push(Load::Force {
            name: "push".to_string(),
            body: 1,
            point,
            force,
        });
        s.loads.push(Load::Torque {
            name: "twist".to_string(),
            body: 1,
            torque,
        });
        let model = ReferenceModel::new(&s);
        let point_velocity = directional(&q, &qd, 1e-6, |x| {
            Side::new(BodyRef::Body(1), x, None, Level::Value)
                .point(&point)
                .value
        });
        let omega = 2.0 * e_matrix(&body_parameters(&q, 1)) * body_parameters(&qd, 1);
        let expected = force.dot(&point_velocity) + torque.dot(&omega);
        let got = power(&model, &q, &qd, &[]);
        assert!((got - expected).abs() < 1e-8, "{got} vs {expected}");
    }

    #[test]
    fn gravity_pulls_every_body_down() {
        let (model, q, qd) = pendulum(0.2, 0.0);
        let mut forces = vec![0.0; 7];
        model.applied_forces(&q, &qd, 0.0, &[], &mut forces);
        assert_eq!(&forces[..3], &[0.0, 0.0, -3.0 * 9.81]);
        assert!(forces[3..].iter().all(|&f| f == 0.0));
        // The pivot is where the spec put it.
        let pivot = local_point(&model.scene().bodies, BodyRef::Body(0), &Vector3::zeros());
        assert!((pivot - Vector3::new(0.0, 0.0, 0.5)).norm() < 1e-15);
    }
}
