//! The [`Model`] trait: one interface to the kernels of Eq. (3), implemented by the run-time reference
//! assembler and by the build-time generated code, so that everything above it (forces, statics,
//! integrators, the controller) is generic over where the numbers come from.
//!
//! Vectors are flat slices: `q`, `q̇`, `q̈` have 7 entries per moving body (`x y z e0 e1 e2 e3`, spec
//! order); constraint vectors have the joint rows first (spec order, primitives in order), then one
//! Euler-parameter normalization row per body. The multiplier vector follows the same row order
//! (`λ` then `λᵖ`). Sign convention (Haug): `M q̈ + Φ_qᵀ λ = Q`, so the reaction is `−Φ_qᵀ λ`.

use std::ops::Range;

use nalgebra::DMatrix;

use crate::derivatives::ModelDerivatives;

/// Why a model could not produce accelerations.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    /// The system matrix of Eq. (3) is singular at this state (a singular configuration or a
    /// redundant constraint set).
    #[error("singular system matrix at t = {t} s: {detail}")]
    Singular {
        /// Time of the state, s.
        t: f64,
        /// What was found (e.g. the pivot or the constraint rows concerned).
        detail: String,
    },
    /// A state or force vector did not have the model's size.
    #[error("{what} has {got} entries, the model needs {expected}")]
    Size {
        /// Which argument.
        what: &'static str,
        /// Entries given.
        got: usize,
        /// Entries needed.
        expected: usize,
    },
}

/// Sizes and names of a model: what the scene's metadata says, the same for every implementation.
#[derive(Clone, Debug, PartialEq)]
pub struct Layout {
    /// Scene name, e.g. `fast-cabin`.
    pub scene: String,
    /// Moving bodies in coordinate order.
    pub body_names: Vec<String>,
    /// Body masses, kg.
    pub body_masses: Vec<f64>,
    /// Coordinate names (`base.x`, …), 7 per body.
    pub coordinate_names: Vec<String>,
    /// Constraint row names, joint rows then normalizations.
    pub constraint_names: Vec<String>,
    /// Joint names in row order.
    pub joint_names: Vec<String>,
    /// Rows of Φ of each joint.
    pub joint_rows: Vec<Range<usize>>,
    /// Actuator names, in the order of `u`.
    pub actuator_names: Vec<String>,
}

impl Layout {
    /// The layout of a resolved scene (the one place that defines names and row order).
    pub fn of_scene(scene: &model_spec::Scene) -> Self {
        let mut joint_rows = Vec::with_capacity(scene.joints.len());
        let mut row = 0;
        for joint in &scene.joints {
            joint_rows.push(row..row + joint.equations());
            row += joint.equations();
        }
        Layout {
            scene: scene.name.clone(),
            body_names: scene.bodies.iter().map(|b| b.name.clone()).collect(),
            body_masses: scene.bodies.iter().map(|b| b.mass).collect(),
            coordinate_names: scene.coordinate_names(),
            constraint_names: scene.constraint_names(),
            joint_names: scene.joints.iter().map(|j| j.name.clone()).collect(),
            joint_rows,
            actuator_names: scene.actuators.iter().map(|a| a.name.clone()).collect(),
        }
    }

    /// Number of moving bodies.
    pub fn bodies(&self) -> usize {
        self.body_names.len()
    }

    /// Number of generalized coordinates `n` (7 per body).
    pub fn coordinates(&self) -> usize {
        self.coordinate_names.len()
    }

    /// Number of constraint rows `m` (joint rows and normalizations).
    pub fn constraints(&self) -> usize {
        self.constraint_names.len()
    }

    /// Number of joint rows (rows of Φ before the normalizations).
    pub fn joint_constraints(&self) -> usize {
        self.constraints() - self.bodies()
    }

    /// Number of actuators (length of `u`).
    pub fn actuators(&self) -> usize {
        self.actuator_names.len()
    }

    /// The sizes [`Model::accelerations`] requires of its slices (`n` for `q`, `q̇`, the forces and
    /// `q̈`, `m` for `λ`), as one check every implementation makes.
    pub fn check_acceleration_arguments(
        &self,
        q: &[f64],
        qd: &[f64],
        forces: &[f64],
        qdd: &[f64],
        lambda: &[f64],
    ) -> Result<(), ModelError> {
        let (n, m) = (self.coordinates(), self.constraints());
        check_size("q", q.len(), n)?;
        check_size("q̇", qd.len(), n)?;
        check_size("forces", forces.len(), n)?;
        check_size("q̈", qdd.len(), n)?;
        check_size("λ", lambda.len(), m)
    }
}

/// Fails with [`ModelError::Size`] unless `got == expected`.
pub(crate) fn check_size(
    what: &'static str,
    got: usize,
    expected: usize,
) -> Result<(), ModelError> {
    if got == expected {
        Ok(())
    } else {
        Err(ModelError::Size {
            what,
            got,
            expected,
        })
    }
}

/// The kernels of Eq. (3) for one scene. All outputs are written into caller-provided slices of the
/// sizes given by [`Model::layout`]; implementations do not check sizes beyond debug assertions except
/// in [`Model::accelerations`], which reports [`ModelError::Size`].
pub trait Model {
    /// Sizes and names.
    fn layout(&self) -> &Layout;

    /// Φ(q, t): joint equations then `pᵀp − 1` per body; `out` has `m` entries.
    fn constraints(&self, q: &[f64], t: f64, out: &mut [f64]);

    /// The structurally non-zero entries of Φ_q as `(row, column)`, in the order
    /// [`Model::jacobian_values`] writes them. Fixed for the model (independent of the state).
    fn jacobian_pattern(&self) -> &[(usize, usize)];

    /// Values of Φ_q(q, t) at [`Model::jacobian_pattern`]'s entries.
    fn jacobian_values(&self, q: &[f64], t: f64, values: &mut [f64]);

    /// γ(q, q̇, t), the right-hand side of the acceleration equation `Φ_q q̈ = γ`; `m` entries
    /// (joint rows then `−2 ṗᵀṗ` per body).
    fn gamma(&self, q: &[f64], qd: &[f64], t: f64, out: &mut [f64]);

    /// The rotational mass blocks `4 Gᵀ J′ G`, 16 entries (row-major 4×4) per body; the translational
    /// blocks are `m I₃` with the masses of the layout.
    fn mass_blocks(&self, q: &[f64], out: &mut [f64]);

    /// The quadratic-velocity terms `8 Ġᵀ J′ Ġ p` of Eq. (3)'s second row, 4 entries per body.
    fn velocity_terms(&self, q: &[f64], qd: &[f64], out: &mut [f64]);

    /// Generalized applied forces `Q` (n entries): per body the world force `F` (3) and `2 Gᵀ n′` (4),
    /// from gravity, spring-dampers, the actuator forces `u` (N, one per actuator) and constant loads.
    /// It does not include the velocity terms.
    fn applied_forces(&self, q: &[f64], qd: &[f64], t: f64, u: &[f64], out: &mut [f64]);

    /// Solves Eq. (3) for `q̈` (n entries) and the multipliers `λ, λᵖ` (m entries), given the
    /// generalized applied forces `forces` (as [`Model::applied_forces`] gives them, plus anything the
    /// caller adds, such as wind). The velocity terms are added inside.
    fn accelerations(
        &self,
        q: &[f64],
        qd: &[f64],
        t: f64,
        forces: &[f64],
        qdd: &mut [f64],
        lambda: &mut [f64],
    ) -> Result<(), ModelError>;

    /// The generated first derivatives of the terms of Eq. (3), when the model is a compiled
    /// scene's generated kernels (none for the reference, whose derivatives are taken by
    /// differences).
    fn derivatives(&self) -> Option<ModelDerivatives> {
        None
    }

    /// Φ_q as a dense `m × n` matrix (for checks and for the dense routes).
    fn jacobian_dense(&self, q: &[f64], t: f64) -> DMatrix<f64> {
        let layout = self.layout();
        let pattern = self.jacobian_pattern();
        let mut values = vec![0.0; pattern.len()];
        self.jacobian_values(q, t, &mut values);
        let mut jac = DMatrix::zeros(layout.constraints(), layout.coordinates());
        for (&(r, c), v) in pattern.iter().zip(values) {
            jac[(r, c)] += v;
        }
        jac
    }
}
