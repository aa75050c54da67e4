//! [`MechanismOde`]: the equations of motion of a [`Model`] with a run's [`Inputs`] as the
//! [`OdeSystem`] the integrators step, its constraints kept as [`ConstraintHandling`] says
//! (see [`crate::constraints`]).

use crate::constraints::{
    Baumgarte, ConstraintHandling, Partitioning, Projector, Residuals, Tolerances,
};
use crate::integrate::{forward_differences, OdeSystem, StepError};
use crate::Model;

use super::inputs::{InputError, Inputs};
use super::settings::NewtonMatrix;

mod jacobian;

/// The right-hand side's workspaces: actuator forces, applied forces, accelerations, multipliers;
/// and why the inputs failed, when they did (the integrator only hears of [`StepError::Inputs`]).
struct Evaluation {
    u: Vec<f64>,
    forces: Vec<f64>,
    qdd: Vec<f64>,
    lambda: Vec<f64>,
    input_error: Option<InputError>,
}

impl Evaluation {
    /// `q̈` at `(t, q, q̇)` into `self.qdd`: the inputs' actuator forces, the model's applied forces
    /// plus the inputs' own, the solve of Eq. (3), and the Baumgarte correction when there is one.
    fn accelerations<M: Model + ?Sized, I: Inputs + ?Sized>(
        &mut self,
        model: &M,
        inputs: &mut I,
        baumgarte: Option<&mut Baumgarte>,
        (t, q, qd): (f64, &[f64], &[f64]),
    ) -> Result<(), StepError> {
        if let Err(error) = inputs.actuator_forces(t, q, qd, &mut self.u) {
            self.input_error = Some(error);
            return Err(StepError::Inputs { t });
        }
        model.applied_forces(q, qd, t, &self.u, &mut self.forces);
        if let Err(error) = inputs.add_forces(t, q, qd, &mut self.forces) {
            self.input_error = Some(error);
            return Err(StepError::Inputs { t });
        }
        model.accelerations(q, qd, t, &self.forces, &mut self.qdd, &mut self.lambda)?;
        if let Some(baumgarte) = baumgarte {
            baumgarte.correct(model, t, q, qd, &mut self.qdd)?;
        }
        Ok(())
    }
}

/// The equations of motion of a [`Model`] as an [`OdeSystem`] (see the module documentation).
pub struct MechanismOde<'a, M: Model + ?Sized, I: Inputs + ?Sized> {
    model: &'a M,
    inputs: &'a mut I,
    handling: ConstraintHandling,
    n: usize,
    /// The partition, when partitioning.
    partitioning: Option<Partitioning>,
    /// The stabilization, for Baumgarte's handling.
    baumgarte: Option<Baumgarte>,
    /// The projection after every accepted step (for projection) and of the states the loop
    /// projects: the initial one, after events, output samples. Made when first needed.
    projector: Option<Projector>,
    evaluation: Evaluation,
    newton_matrix: NewtonMatrix,
}

impl<'a, M: Model + ?Sized, I: Inputs + ?Sized> MechanismOde<'a, M, I> {
    /// The ODE of `model` with the run's `inputs`, handled as `handling`; for partitioning the first
    /// partition is made at `q0`.
    pub fn new(
        model: &'a M,
        inputs: &'a mut I,
        handling: ConstraintHandling,
        q0: &[f64],
        t0: f64,
    ) -> Result<Self, StepError> {
        let layout = model.layout();
        let (n, m) = (layout.coordinates(), layout.constraints());
        let partitioning = match handling {
            ConstraintHandling::Partitioning => Some(Partitioning::new(model, q0, t0)?),
            _ => None,
        };
        let baumgarte = match handling {
            ConstraintHandling::Baumgarte { alpha, beta } => {
                Some(Baumgarte::new(model, alpha, beta))
            }
            _ => None,
        };
        Ok(MechanismOde {
            model,
            inputs,
            handling,
            n,
            partitioning,
            baumgarte,
            projector: None,
            evaluation: Evaluation {
                u: vec![0.0; layout.actuators()],
                forces: vec![0.0; n],
                qdd: vec![0.0; n],
                lambda: vec![0.0; m],
                input_error: None,
            },
            newton_matrix: NewtonMatrix::default(),
        })
    }

    /// The ODE with its Jacobian (an implicit method's Newton matrix) from `source`.
    pub fn with_newton_matrix(mut self, source: NewtonMatrix) -> Self {
        self.newton_matrix = source;
        self
    }

    /// The ODE with `projector` (one that already projected the initial state: its analysis and
    /// factorization serve on).
    pub fn with_projector(mut self, projector: Projector) -> Self {
        self.projector = Some(projector);
        self
    }

    fn projector(&mut self) -> &mut Projector {
        let model = self.model;
        self.projector.get_or_insert_with(|| Projector::new(model))
    }

    /// Projects the full state `(q, q̇)` at `t` onto the constraints to `tolerances` (see
    /// [`Projector::project_within`]), with the projector of the step ends.
    pub fn project_state(
        &mut self,
        t: f64,
        q: &mut [f64],
        qd: &mut [f64],
        tolerances: Tolerances,
    ) -> Result<(), StepError> {
        let model = self.model;
        self.projector().project_within(model, t, q, qd, tolerances)
    }

    /// Φ and Φ_q q̇ at `(t, q, q̇)` when the last projection left that state (see
    /// [`Projector::residuals_at`]).
    pub fn residuals_at(&self, t: f64, q: &[f64], qd: &[f64]) -> Option<Residuals<'_>> {
        self.projector.as_ref()?.residuals_at(t, q, qd)
    }

    /// The run's inputs.
    pub fn inputs(&self) -> &I {
        self.inputs
    }

    /// The run's inputs (for events that change them).
    pub fn inputs_mut(&mut self) -> &mut I {
        self.inputs
    }

    /// Why the inputs failed, after a [`StepError::Inputs`] (taken: the next failure has its own).
    pub fn take_input_error(&mut self) -> Option<InputError> {
        self.evaluation.input_error.take()
    }

    /// Newton iterations on the constraints so far (dependent coordinates or projections).
    pub fn newton_iterations(&self) -> usize {
        self.partitioning
            .as_ref()
            .map_or(0, Partitioning::newton_iterations)
            + self
                .projector
                .as_ref()
                .map_or(0, Projector::newton_iterations)
    }

    /// Length of the ODE state: `2 (n − m)` when partitioned, else `2 n`.
    pub fn state_len(&self) -> usize {
        self.partitioning
            .as_ref()
            .map_or(2 * self.n, Partitioning::state_len)
    }

    /// The ODE state of the full `(q, q̇)`.
    pub fn state_of(&self, q: &[f64], qd: &[f64], y: &mut [f64]) {
        match &self.partitioning {
            Some(p) => p.state_of(q, qd, y),
            None => {
                y[..self.n].copy_from_slice(q);
                y[self.n..].copy_from_slice(qd);
            }
        }
    }

    /// The full `(q, q̇)` of the ODE state `y` at `t` (for partitioning: solves for the dependent
    /// coordinates and velocities).
    pub fn full_state(
        &mut self,
        t: f64,
        y: &[f64],
        q: &mut [f64],
        qd: &mut [f64],
    ) -> Result<(), StepError> {
        match &mut self.partitioning {
            Some(p) => {
                p.reconstruct(self.model, t, y)?;
                let (pq, pqd) = p.coordinates();
                q.copy_from_slice(pq);
                qd.copy_from_slice(pqd);
            }
            None => {
                q.copy_from_slice(&y[..self.n]);
                qd.copy_from_slice(&y[self.n..]);
            }
        }
        Ok(())
    }

    /// Whether the partition's conditioning has degraded (never without partitioning).
    pub fn needs_repartition(&self) -> bool {
        self.partitioning
            .as_ref()
            .is_some_and(Partitioning::needs_repartition)
    }

    /// Whether the partition has degraded at the last full state (refactoring Φ_u there; see
    /// [`Partitioning::degraded`]); never without partitioning.
    pub fn partition_degraded(&mut self, t: f64) -> Result<bool, StepError> {
        match &mut self.partitioning {
            Some(p) => p.degraded(self.model, t),
            None => Ok(false),
        }
    }

    /// Chooses the dependent coordinates anew at `q` (nothing without partitioning).
    pub fn repartition(&mut self, q: &[f64], t: f64) -> Result<(), StepError> {
        match &mut self.partitioning {
            Some(p) => p.repartition(self.model, q, t),
            None => Ok(()),
        }
    }
}

impl<M: Model + ?Sized, I: Inputs + ?Sized> OdeSystem for MechanismOde<'_, M, I> {
    fn dim(&self) -> usize {
        self.state_len()
    }

    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), StepError> {
        match &mut self.partitioning {
            Some(p) => {
                p.reconstruct(self.model, t, y)?;
                let (q, qd) = p.coordinates();
                self.evaluation
                    .accelerations(self.model, self.inputs, None, (t, q, qd))?;
                p.derivative(&self.evaluation.qdd, dy);
            }
            None => {
                let n = self.n;
                self.evaluation.accelerations(
                    self.model,
                    self.inputs,
                    self.baumgarte.as_mut(),
                    (t, &y[..n], &y[n..]),
                )?;
                dy[..n].copy_from_slice(&y[n..]);
                dy[n..].copy_from_slice(&self.evaluation.qdd);
            }
        }
        Ok(())
    }

    /// `y` is `(q, q̇)` (or `(v, v̇)` under partitioning) and `f` starts with its second half.
    fn second_order(&self) -> bool {
        true
    }

    /// From the generated derivatives when asked ([`NewtonMatrix::Generated`]), the model has
    /// them and the constraints are projected, partitioned or not handled (see the `jacobian` module);
    /// else forward differences.
    fn jacobian(
        &mut self,
        t: f64,
        y: &[f64],
        f0: &[f64],
        jac: &mut [f64],
        work: &mut [f64],
    ) -> Result<usize, StepError> {
        let derivatives = match self.newton_matrix {
            NewtonMatrix::Generated => self.model.derivatives(),
            NewtonMatrix::Differences => None,
        };
        match (derivatives, self.handling) {
            (Some(_), ConstraintHandling::Baumgarte { .. }) | (None, _) => {
                forward_differences(self, t, y, f0, jac, work)
            }
            (Some(derivatives), _) => {
                self.generated_jacobian(&derivatives, t, y, jac)?;
                Ok(1)
            }
        }
    }

    fn project(&mut self, t: f64, y: &mut [f64]) -> Result<bool, StepError> {
        if self.handling == ConstraintHandling::Projection {
            let (q, qd) = y.split_at_mut(self.n);
            self.project_state(t, q, qd, Tolerances::NEWTON)?;
            Ok(true)
        } else {
            Ok(false)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::constraints::Projector;
    use crate::integrate::{Adams, Integrator, Method, StepSettings};
    use crate::sim::ConstantInputs;
    use crate::test_scenes::pendulum;

    /// Runs the pendulum (tilted 0.4 rad, spinning at 2 rad/s, with a sideways kick so that it moves
    /// in 3-D) to `t_end`; returns the final `q` and the largest |Φ| and |pᵀp − 1| seen at the steps.
    fn run(
        integrator: &mut dyn Integrator,
        handling: ConstraintHandling,
        t_end: f64,
    ) -> (Vec<f64>, f64, f64) {
        let (model, q0, mut qd0) = pendulum(0.4, 2.0);
        qd0[0] += 0.3; // a kick along x, not consistent with the joint: made consistent below
        let mut inputs = ConstantInputs::new(vec![]);
        let mut ode = MechanismOde::new(&model, &mut inputs, handling, &q0, 0.0).unwrap();
        // consistent initial velocities: project q̇0 onto Φ_q q̇ = 0
        let mut y_full = [q0.clone(), qd0.clone()].concat();
        {
            let (q, qd) = y_full.split_at_mut(7);
            Projector::new(&model).project(&model, 0.0, q, qd).unwrap();
        }
        let (qs, qds) = y_full.split_at(7);
        let mut y = vec![0.0; ode.state_len()];
        ode.state_of(qs, qds, &mut y);
        integrator.start(&mut ode, 0.0, &y).unwrap();
        let (mut q, mut qd) = (vec![0.0; 7], vec![0.0; 7]);
        let mut phi = vec![0.0; 4];
        let (mut max_phi, mut max_norm) = (0.0f64, 0.0f64);
        while integrator.t() < t_end {
            integrator.step(&mut ode, t_end).unwrap();
            ode.full_state(integrator.t(), integrator.y(), &mut q, &mut qd)
                .unwrap();
            model.constraints(&q, integrator.t(), &mut phi);
            max_phi = max_phi.max(phi[..3].iter().fold(0.0, |a, v| a.max(v.abs())));
            max_norm = max_norm.max(phi[3].abs());
        }
        (q, max_phi, max_norm)
    }

    fn tight_reference(t_end: f64) -> Vec<f64> {
        let settings = StepSettings {
            rtol: 1e-13,
            atol: 1e-13,
            ..StepSettings::default()
        };
        let mut reference = Method::Dopri5.build(6, settings);
        run(reference.as_mut(), ConstraintHandling::Partitioning, t_end).0
    }

    #[test]
    fn partitioned_pendulum_converges_at_each_methods_order() {
        let t_end = 3.0;
        let reference = tight_reference(t_end);
        let steps = [0.04, 0.02, 0.01];
        type Make = Box<dyn Fn(StepSettings) -> Box<dyn Integrator>>;
        let methods: Vec<(&str, f64, Make)> = vec![
            ("rk4", 4.0, Box::new(|s| Method::Rk4.build(6, s))),
            ("dopri5", 5.0, Box::new(|s| Method::Dopri5.build(6, s))),
            ("radau5", 5.0, Box::new(|s| Method::Radau5.build(6, s))),
            (
                "adams k=3",
                4.0,
                Box::new(|s| Box::new(Adams::with_orders(6, s, 3, 3))),
            ),
        ];
        for (name, theory, make) in methods {
            let errors: Vec<f64> = steps
                .iter()
                .map(|&h| {
                    let settings = StepSettings {
                        fixed_step: Some(h),
                        rtol: 1e-13,
                        atol: 1e-13,
                        max_step: f64::INFINITY,
                        ..StepSettings::default()
                    };
                    let mut integ = make(settings);
                    let q = run(integ.as_mut(), ConstraintHandling::Partitioning, t_end).0;
                    q.iter()
                        .zip(&reference)
                        .map(|(a, b)| (a - b).abs())
                        .fold(0.0, f64::max)
                })
                .collect();
            let order = (errors[0] / errors[2]).log2() / 2.0;
            eprintln!("{name}: errors {errors:?}, measured order {order:.2}");
            assert!(
                (order - theory).abs() <= 0.3,
                "{name}: order {order:.2}, theory {theory}"
            );
        }
    }

    #[test]
    fn partitioning_and_projection_hold_the_constraints_and_none_drifts() {
        let settings = StepSettings {
            rtol: 1e-7,
            atol: 1e-7,
            ..StepSettings::default()
        };
        let t_end = 60.0;
        for handling in [
            ConstraintHandling::Partitioning,
            ConstraintHandling::Projection,
        ] {
            let mut integ = Method::Dopri5.build(
                if handling == ConstraintHandling::Projection {
                    14
                } else {
                    6
                },
                settings,
            );
            let (_, phi, norm) = run(integ.as_mut(), handling, t_end);
            eprintln!(
                "{}: max |Φ| {phi:.1e}, max |pᵀp − 1| {norm:.1e}",
                handling.name()
            );
            assert!(phi <= 1e-10, "{}: |Φ| {phi}", handling.name());
            assert!(norm <= 1e-12, "{}: |pᵀp − 1| {norm}", handling.name());
        }
        let mut drift = Vec::new();
        for t_end in [10.0, 60.0] {
            let mut integ = Method::Dopri5.build(14, settings);
            let (_, phi, norm) = run(integ.as_mut(), ConstraintHandling::None, t_end);
            eprintln!("none to {t_end} s: max |Φ| {phi:.1e}, max |pᵀp − 1| {norm:.1e}");
            drift.push(phi.max(norm));
        }
        assert!(drift[0] > 1e-9, "no handling drifts: {drift:?}");
        assert!(drift[1] > 2.0 * drift[0], "and the drift grows: {drift:?}");
        let mut integ = Method::Dopri5.build(14, settings);
        let baumgarte = ConstraintHandling::Baumgarte {
            alpha: 10.0,
            beta: 10.0,
        };
        let (_, phi, norm) = run(integ.as_mut(), baumgarte, t_end);
        eprintln!("baumgarte: max |Φ| {phi:.1e}, max |pᵀp − 1| {norm:.1e}");
        assert!(phi.max(norm) < drift[1], "Baumgarte bounds the drift");
    }
}
