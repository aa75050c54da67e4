//! The linear model of a mechanism at an operating point, by central differences of the full
//! nonlinear evaluation:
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
//! Steps: 1e-6 m or rad in `z`, 1e-6 m/s or rad/s in `ż` (truncation ~1e-12 relative, round-off
//! ~1e-9 relative), 1 N in `u` and `w` (the accelerations are affine in them).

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

/// `ẋ = A x + B u + E w`, `y = C x + D u` with the names of rows and columns (module
/// documentation).
#[derive(Clone, Debug)]
pub struct LinearModel {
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

/// The linear model of `model` (built from `scene`) at `point`, with `w` on `wind_body` (module
/// documentation).
pub fn linearize<M: Model + ?Sized>(
    model: &M,
    scene: &Scene,
    point: &OperatingPoint,
    wind_body: usize,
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
    let a = central(2 * dof, STEP_STATE, |x| eval.rate(x, &zero_u, &zero_w))?;
    let b = central(actuators, STEP_FORCE, |u| eval.rate(&zero_x, u, &zero_w))?;
    let e = central(3, STEP_FORCE, |w| {
        eval.rate(&zero_x, &zero_u, &Vector3::from_column_slice(w))
    })?;
    let c = central(2 * dof, STEP_STATE, |x| {
        let (q, qd) = eval.state(x)?;
        Ok(outputs(scene, &q, &qd))
    })?;
    let outputs = output_names(scene);
    let d = DMatrix::zeros(outputs.len(), actuators);
    let mut states = coordinates.names().to_vec();
    states.extend(coordinates.names().iter().map(|s| format!("d/dt {s}")));
    Ok(LinearModel {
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
