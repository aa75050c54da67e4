//! The linear model of a mechanism at an operating point, from the generated derivatives of a
//! compiled scene or by central differences of the full nonlinear evaluation:
//!
//! ```text
//! ẋ = A x + B u + E w,     y = C x + D u,     x = (z, ż)
//! ```
//!
//! with `z` the independent coordinates of [`super::coordinates`], `u` the actuator forces' change
//! (N), `w` a force (N, world X Y Z) at the centre of mass of the wind's body (the base when the
//! run has no wind), and `y` the base's and platform's poses (X Y Z in m, θx θy θz the rotation
//! vector in rad, each as a change from the operating point), the leg lengths (m) and their rates
//! (m/s). A state `x` is mapped onto the mechanism by the chart (`q(z)` keeps every constraint,
//! `q̇ = [Φ_q; S]⁻¹ [0; ż]`), and `z̈ = S q̈` with `q̈` from the model's own accelerations: so the
//! constraint forces' geometric stiffness (the terms from `(Φ_qᵀλ)_q`) and the curvature of the
//! constraints (`γ`) are in `A`, as are the cables' and legs' stiffness and damping.
//!
//! Two routes to `A`, `B` and `E` ([`Derivation`]): on a model with generated derivatives
//! ([`Model::derivatives`]), `∂q̈/∂q` and `∂q̈/∂q̇` come from them by one solve with
//! `[M Φ_qᵀ; Φ_q 0]` ([`crate::derivatives`]), and `A = [0 I; S q̈_q T, S q̈_q̇ T]` with the tangent
//! `T = ∂q/∂z = ∂q̇/∂ż` (the operating point is at rest, so `∂q̇/∂z = 0`); `B` and `E` are the
//! same solve's response to the generalized forces of a unit actuator force (the applied forces are
//! affine in `u`) and of a unit force at the wind body's centre. The run's own loads are not the
//! scene's, so the generator does not know them: their (small) derivative in `q` is taken by
//! central differences of their generalized forces. On the reference model, and as the check of the
//! first route, everything is central differences of the full evaluation: steps 1e-6 m or rad in
//! `z`, 1e-6 m/s or rad/s in `ż` (truncation ~1e-12 relative, round-off ~1e-9 relative), 1 N in
//! `u` and `w` (the accelerations are affine in them). `C` (kinematics only) is always by
//! differences.

use model_spec::{BodyRef, Scene};
use nalgebra::{DMatrix, DVector, Vector3};

use super::coordinates::Coordinates;
use super::trim::OperatingPoint;
use super::LinearError;
use crate::forces::add_point_force;
use crate::model::Model;
use crate::state::{leg_length_and_rate, rotation_vector, Pose};

/// Central-difference step in `z` and `ż` (m, rad; m/s, rad/s).
const STEP_STATE: f64 = 1e-6;
/// Central-difference step in `u` and `w`, N.
const STEP_FORCE: f64 = 1.0;

/// Where `A`, `B` and `E` come from (module documentation).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Derivation {
    /// The scene's generated derivatives.
    Generated,
    /// Central differences of the full nonlinear evaluation.
    Differences,
}

impl Derivation {
    /// `generated derivatives` or `central differences`.
    pub fn name(self) -> &'static str {
        match self {
            Derivation::Generated => "generated derivatives",
            Derivation::Differences => "central differences",
        }
    }
}

/// `ẋ = A x + B u + E w`, `y = C x + D u` with the names of rows and columns (module
/// documentation).
#[derive(Clone, Debug)]
pub struct LinearModel {
    /// Where `A`, `B` and `E` come from.
    pub derivation: Derivation,
    /// The independent coordinates `z` (the first half of `x`).
    pub coordinates: Coordinates,
    /// The operating point.
    pub point: OperatingPoint,
    /// The body `w` acts on.
    pub wind_body: usize,
    /// `∂ẋ/∂x` (`2 dof × 2 dof`).
    pub a: DMatrix<f64>,
    /// `∂ẋ/∂u` (`2 dof × actuators`).
    pub b: DMatrix<f64>,
    /// `∂ẋ/∂w` (`2 dof × 3`).
    pub e: DMatrix<f64>,
    /// `∂y/∂x`.
    pub c: DMatrix<f64>,
    /// `∂y/∂u` (zero: no output feeds through).
    pub d: DMatrix<f64>,
    /// Names of `x`: `z` names, then `d/dt` of each.
    pub states: Vec<String>,
    /// Names of `u` (the actuators').
    pub inputs: Vec<String>,
    /// Names of `w`: `wind.x`, `wind.y`, `wind.z`.
    pub disturbances: Vec<String>,
    /// Names of `y`: `base.X` … `platform.θz`, `leg1.length` …, `leg1.rate` ….
    pub outputs: Vec<String>,
}

/// The mechanism's state and forces at a linear state `x`, inputs `u` and `w` (changes from the
/// operating point).
struct Evaluation<'a, M: Model + ?Sized> {
    model: &'a M,
    coordinates: &'a Coordinates,
    point: &'a OperatingPoint,
    wind_body: usize,
}

impl<M: Model + ?Sized> Evaluation<'_, M> {
    /// `(q, q̇)` of `x`.
    fn state(&self, x: &[f64]) -> Result<(Vec<f64>, Vec<f64>), LinearError> {
        let n = self.point.q.len();
        let dof = self.coordinates.dof();
        let (mut q, mut qd) = (vec![0.0; n], vec![0.0; n]);
        self.coordinates.position(self.model, &x[..dof], &mut q)?;
        self.coordinates
            .velocity(self.model, &q, &x[dof..], &mut qd)?;
        Ok((q, qd))
    }

    /// `ẋ` at `x`, `u`, `w`.
    fn rate(&self, x: &[f64], u: &[f64], w: &Vector3<f64>) -> Result<DVector<f64>, LinearError> {
        let (q, qd) = self.state(x)?;
        let (n, m) = (q.len(), self.model.layout().constraints());
        let forces_u: Vec<f64> = self.point.u.iter().zip(u).map(|(a, b)| a + b).collect();
        let mut forces = vec![0.0; n];
        self.model
            .applied_forces(&q, &qd, 0.0, &forces_u, &mut forces);
        for (f, l) in forces.iter_mut().zip(self.point.load_forces(&q)) {
            *f += l;
        }
        add_point_force(
            &q,
            BodyRef::Body(self.wind_body),
            &Vector3::zeros(),
            w,
            &mut forces,
        );
        let (mut qdd, mut lambda) = (vec![0.0; n], vec![0.0; m]);
        self.model
            .accelerations(&q, &qd, 0.0, &forces, &mut qdd, &mut lambda)?;
        let dof = self.coordinates.dof();
        let mut out = DVector::zeros(2 * dof);
        out.rows_mut(0, dof).copy_from_slice(&x[dof..]);
        out.rows_mut(dof, dof)
            .copy_from_slice(&self.coordinates.of_velocity(&qdd));
        Ok(out)
    }
}

/// The state matrix `A` and the input matrices `B` (actuator forces) and `E` (wind force).
type StateAndInputMatrices = (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>);

impl<M: Model + ?Sized> Evaluation<'_, M> {
    /// `A`, `B` and `E` from the model's generated derivatives (module documentation).
    fn generated_matrices(&self) -> Result<StateAndInputMatrices, LinearError> {
        let derivatives = self.model.derivatives().ok_or_else(|| {
            LinearError::NotApplicable("the model has no generated derivatives".into())
        })?;
        let dof = self.coordinates.dof();
        let (q, qd) = self.state(&vec![0.0; 2 * dof])?;
        let (n, m) = (q.len(), self.model.layout().constraints());
        let u = &self.point.u;
        let mut applied = vec![0.0; n];
        self.model.applied_forces(&q, &qd, 0.0, u, &mut applied);
        let mut forces = applied.clone();
        for (f, l) in forces.iter_mut().zip(self.point.load_forces(&q)) {
            *f += l;
        }
        let (mut qdd, mut lambda) = (vec![0.0; n], vec![0.0; m]);
        self.model
            .accelerations(&q, &qd, 0.0, &forces, &mut qdd, &mut lambda)?;
        let loads_q = central(n, STEP_STATE, |dq| {
            let shifted: Vec<f64> = q.iter().zip(dq).map(|(a, b)| a + b).collect();
            Ok(DVector::from_vec(self.point.load_forces(&shifted)))
        })?;
        let extra = [loads_q, DMatrix::zeros(n, n)];
        let response = derivatives
            .accelerations((&q, &qd, u), &extra, &qdd, &lambda)
            .map_err(|e| LinearError::Singular(e.to_string()))?;
        let t = self.coordinates.tangent(self.model)?;
        let s = self.coordinates.selection();
        let mut a = DMatrix::zeros(2 * dof, 2 * dof);
        a.view_mut((0, dof), (dof, dof)).fill_with_identity();
        a.view_mut((dof, 0), (dof, dof))
            .copy_from(&(s * &response.qdd_q * &t));
        a.view_mut((dof, dof), (dof, dof))
            .copy_from(&(s * &response.qdd_qd * &t));
        // the applied forces are affine in u: each column is Q(u + e_k) − Q(u)
        let mut unit_forces = DMatrix::zeros(n, u.len() + 3);
        for k in 0..u.len() {
            let mut shifted = u.clone();
            shifted[k] += 1.0;
            let mut column = vec![0.0; n];
            self.model
                .applied_forces(&q, &qd, 0.0, &shifted, &mut column);
            for (i, (c, a0)) in column.iter().zip(&applied).enumerate() {
                unit_forces[(i, k)] = c - a0;
            }
        }
        for axis in 0..3 {
            let mut column = vec![0.0; n];
            let force = Vector3::ith(axis, 1.0);
            add_point_force(
                &q,
                BodyRef::Body(self.wind_body),
                &Vector3::zeros(),
                &force,
                &mut column,
            );
            unit_forces
                .column_mut(u.len() + axis)
                .copy_from_slice(&column);
        }
        let qdd_f = s * response
            .force_response(&unit_forces)
            .map_err(|e| LinearError::Singular(e.to_string()))?;
        let input_matrix = |start: usize, k: usize| {
            let mut out = DMatrix::zeros(2 * dof, k);
            out.view_mut((dof, 0), (dof, k))
                .copy_from(&qdd_f.columns(start, k));
            out
        };
        Ok((a, input_matrix(0, u.len()), input_matrix(u.len(), 3)))
    }
}

/// The outputs `y` of a state (absolute values; the model takes their changes).
fn outputs(scene: &Scene, q: &[f64], qd: &[f64]) -> DVector<f64> {
    let mut y = Vec::new();
    if let Some(hexapod) = &scene.hexapod {
        for body in [hexapod.base, BodyRef::Body(hexapod.platform)] {
            let pose = Pose::of_body(q, body);
            y.extend(pose.position.iter());
            y.extend(rotation_vector(&pose.orientation).iter());
        }
        let legs: Vec<(f64, f64)> = (0..hexapod.legs.len())
            .map(|i| leg_length_and_rate(hexapod, i, q, qd))
            .collect();
        y.extend(legs.iter().map(|l| l.0));
        y.extend(legs.iter().map(|l| l.1));
    }
    DVector::from_vec(y)
}

/// Names of [`outputs`].
fn output_names(scene: &Scene) -> Vec<String> {
    let Some(hexapod) = &scene.hexapod else {
        return Vec::new();
    };
    let mut names: Vec<String> = ["base", "platform"]
        .iter()
        .flat_map(|b| ["X", "Y", "Z", "θx", "θy", "θz"].map(|a| format!("{b}.{a}")))
        .collect();
    let legs = hexapod.legs.len();
    names.extend((1..=legs).map(|i| format!("leg{i}.length")));
    names.extend((1..=legs).map(|i| format!("leg{i}.rate")));
    names
}

/// Column `j` of a central difference of `f` in its `j`-th argument, step `h`.
fn central<F>(dim: usize, h: f64, mut f: F) -> Result<DMatrix<f64>, LinearError>
where
    F: FnMut(&[f64]) -> Result<DVector<f64>, LinearError>,
{
    let mut columns = Vec::with_capacity(dim);
    for j in 0..dim {
        let mut arg = vec![0.0; dim];
        arg[j] = h;
        let plus = f(&arg)?;
        arg[j] = -h;
        let minus = f(&arg)?;
        columns.push((plus - minus) / (2.0 * h));
    }
    Ok(DMatrix::from_columns(&columns))
}

/// The linear model of `model` (built from `scene`) at `point`, with `w` on `wind_body`, from the
/// generated derivatives when `model` has them, else by differences (module documentation).
pub fn linearize<M: Model + ?Sized>(
    model: &M,
    scene: &Scene,
    point: &OperatingPoint,
    wind_body: usize,
) -> Result<LinearModel, LinearError> {
    let derivation = match model.derivatives() {
        Some(_) => Derivation::Generated,
        None => Derivation::Differences,
    };
    linearize_by(model, scene, point, wind_body, derivation)
}

/// [`linearize`] by the route `derivation` (generated derivatives need a model that has them).
pub fn linearize_by<M: Model + ?Sized>(
    model: &M,
    scene: &Scene,
    point: &OperatingPoint,
    wind_body: usize,
    derivation: Derivation,
) -> Result<LinearModel, LinearError> {
    let coordinates = Coordinates::choose(model, &point.q, 0.0)?;
    let dof = coordinates.dof();
    let actuators = point.u.len();
    let eval = Evaluation {
        model,
        coordinates: &coordinates,
        point,
        wind_body,
    };
    let (zero_u, zero_w) = (vec![0.0; actuators], Vector3::zeros());
    let zero_x = vec![0.0; 2 * dof];
    let (a, b, e) = match derivation {
        Derivation::Generated => eval.generated_matrices()?,
        Derivation::Differences => (
            central(2 * dof, STEP_STATE, |x| eval.rate(x, &zero_u, &zero_w))?,
            central(actuators, STEP_FORCE, |u| eval.rate(&zero_x, u, &zero_w))?,
            central(3, STEP_FORCE, |w| {
                eval.rate(&zero_x, &zero_u, &Vector3::from_column_slice(w))
            })?,
        ),
    };
    let c = central(2 * dof, STEP_STATE, |x| {
        let (q, qd) = eval.state(x)?;
        Ok(outputs(scene, &q, &qd))
    })?;
    let outputs = output_names(scene);
    let d = DMatrix::zeros(outputs.len(), actuators);
    let mut states = coordinates.names().to_vec();
    states.extend(coordinates.names().iter().map(|s| format!("d/dt {s}")));
    Ok(LinearModel {
        derivation,
        a,
        b,
        e,
        c,
        d,
        states,
        inputs: model.layout().actuator_names.clone(),
        disturbances: ["wind.x", "wind.y", "wind.z"].map(String::from).to_vec(),
        outputs,
        coordinates,
        point: point.clone(),
        wind_body,
    })
}

impl LinearModel {
    /// The mass matrix in the independent coordinates, `Tᵀ M T` with `T = ∂q/∂z` (kg, kg m, kg m²):
    /// the weights of a mode's kinetic energy.
    pub fn mass_matrix<M: Model + ?Sized>(&self, model: &M) -> Result<DMatrix<f64>, LinearError> {
        let q = &self.point.q;
        let layout = model.layout();
        let n = q.len();
        let mut blocks = vec![0.0; 16 * layout.bodies()];
        model.mass_blocks(q, &mut blocks);
        let mut mass = DMatrix::zeros(n, n);
        for (k, m) in layout.body_masses.iter().enumerate() {
            for i in 0..3 {
                mass[(7 * k + i, 7 * k + i)] = *m;
            }
            for i in 0..4 {
                for j in 0..4 {
                    mass[(7 * k + 3 + i, 7 * k + 3 + j)] = blocks[16 * k + 4 * i + j];
                }
            }
        }
        let t = self.coordinates.tangent(model)?;
        Ok(t.transpose() * mass * t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linear::trim::pose_trim;
    use crate::reference::ReferenceModel;
    use crate::test_scenes::fast_cabin;

    #[test]
    fn the_linear_model_predicts_the_nonlinear_rates_near_the_trim() {
        let scene = fast_cabin();
        let model = ReferenceModel::new(&scene);
        let run = scene.run("wind").unwrap().clone();
        let point = pose_trim(&model, &scene, &run).unwrap();
        let linear = linearize(&model, &scene, &point, 0).unwrap();
        let dof = linear.coordinates.dof();
        assert_eq!(linear.a.shape(), (2 * dof, 2 * dof));
        assert_eq!(linear.b.shape(), (2 * dof, 6));
        assert_eq!(linear.c.shape(), (24, 2 * dof));
        assert_eq!(linear.states.len(), 36);
        // at rest at the trim nothing moves
        let eval = Evaluation {
            model: &model,
            coordinates: &linear.coordinates,
            point: &point,
            wind_body: 0,
        };
        let rest = eval
            .rate(&vec![0.0; 2 * dof], &[0.0; 6], &Vector3::zeros())
            .unwrap();
        assert!(rest.amax() < 1e-9, "{}", rest.amax());
        // a small state: the linear prediction's error is second order
        let x: Vec<f64> = (0..2 * dof)
            .map(|k| 1e-4 * ((k as f64) * 1.3).sin())
            .collect();
        let u = [3.0, -2.0, 1.0, 0.5, -1.5, 2.0];
        let w = Vector3::new(100.0, -50.0, 20.0);
        let exact = eval.rate(&x, &u, &w).unwrap();
        let predicted = &linear.a * DVector::from_column_slice(&x)
            + &linear.b * DVector::from_column_slice(&u)
            + &linear.e * w;
        let error = (&exact - &predicted).amax() / exact.amax();
        assert!(error < 1e-3, "relative error {error:e}");
        // the wind along X pushes the base along X
        let base_x = linear.states.iter().position(|s| s == "base.x").unwrap();
        // (the base drags part of the legs and the platform along: between its own mass and all)
        let share = linear.e[(dof + base_x, 0)] * 46_300.0;
        assert!(share > 0.85 && share < 1.0 + 1e-6, "{share}");
        // the mass matrix is symmetric positive definite and weighs the base with its mass
        let mass = linear.mass_matrix(&model).unwrap();
        assert!((&mass - mass.transpose()).amax() < 1e-6 * mass.amax());
        assert!(mass[(base_x, base_x)] > 46_300.0);
    }
}
