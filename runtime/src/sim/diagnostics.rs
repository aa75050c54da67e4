//! What a run measures as it goes ([`Diagnostics`]) and the [`Monitor`] that measures it at every
//! accepted step end and output sample: constraint residuals, energy, leg lengths.

use model_spec::{BodyRef, Scene};

use crate::constraints::{jacobian_times, max_abs, Residuals};
use crate::forces::scene_energy;
use crate::integrate::Stats;
use crate::state::world_point;
use crate::Model;

use super::inputs::Inputs;

/// A located state event.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct StateEvent {
    /// Root time, s.
    pub t: f64,
    /// Which function (a spring's name, or `events[i]` for the run's own).
    pub name: String,
    /// `true` when the function became positive (a cable went taut).
    pub rising: bool,
}

/// Energy bookkeeping of a conservative run.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct EnergyDrift {
    /// Total energy at the start, J.
    pub initial: f64,
    /// Largest `|E(t) − E(0)|` at step ends, J.
    pub max_drift: f64,
    /// `max_drift` relative to the largest kinetic energy seen (J/J; NaN when always at rest).
    pub relative_drift: f64,
}

/// The hexapod's leg lengths over a run (docs/plant.md: a report flags any excursion from the stroke).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct StrokeReport {
    /// The stroke limits, m.
    pub limits: [f64; 2],
    /// Shortest leg length seen, m.
    pub min_length: f64,
    /// Longest leg length seen, m.
    pub max_length: f64,
    /// Whether some leg left the stroke.
    pub excursion: bool,
}

impl StrokeReport {
    fn record(&mut self, length: f64) {
        self.min_length = self.min_length.min(length);
        self.max_length = self.max_length.max(length);
        self.excursion |= length < self.limits[0] || length > self.limits[1];
    }
}

/// What a run did.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct Diagnostics {
    /// Integrator counters (summed over restarts).
    pub integrator: Stats,
    /// Newton iterations on the constraints (partitioning's dependent coordinates, projections).
    pub constraint_newton_iterations: usize,
    /// Restarts of the integrator (events, re-partitions).
    pub restarts: usize,
    /// Re-partitions of the coordinates.
    pub repartitions: usize,
    /// Known-time events applied.
    pub time_events: usize,
    /// State events located.
    pub state_events: Vec<StateEvent>,
    /// Largest max-norm of the joint rows of Φ at step ends and output samples.
    pub max_constraint_residual: f64,
    /// Largest max-norm of `Φ_q q̇` at step ends and output samples.
    pub max_velocity_residual: f64,
    /// Largest `|pᵀp − 1|` at step ends and output samples.
    pub max_norm_error: f64,
    /// Whether the run is conservative (no damping, no torques, inputs with a potential).
    pub conservative: bool,
    /// Energy drift when conservative.
    pub energy: Option<EnergyDrift>,
    /// Leg lengths against the stroke limits, for a scene with a hexapod.
    pub stroke: Option<StrokeReport>,
    /// Time reached, s.
    pub t_final: f64,
    /// Wall-clock time, s.
    pub wall_time_s: f64,
}

impl Diagnostics {
    /// Nothing measured yet, at the start time `t0` (s) of a run on `scene`.
    pub fn start(scene: &Scene, t0: f64) -> Self {
        Diagnostics {
            stroke: scene.hexapod.as_ref().map(|h| StrokeReport {
                limits: h.stroke,
                min_length: f64::INFINITY,
                max_length: 0.0,
                excursion: false,
            }),
            t_final: t0,
            ..Diagnostics::default()
        }
    }
}

/// The workspaces of the measurements at a state.
pub struct Monitor {
    phi: Vec<f64>,
    jac_values: Vec<f64>,
    rows: Vec<f64>,
    mass_blocks: Vec<f64>,
    /// Largest kinetic energy seen, J (the scale of the relative energy drift).
    max_kinetic: f64,
}

impl Monitor {
    /// Workspaces for `model`.
    pub fn new<M: Model + ?Sized>(model: &M) -> Self {
        let layout = model.layout();
        let m = layout.constraints();
        Monitor {
            phi: vec![0.0; m],
            jac_values: vec![0.0; model.jacobian_pattern().len()],
            rows: vec![0.0; m],
            mass_blocks: vec![0.0; 16 * layout.bodies()],
            max_kinetic: 0.0,
        }
    }

    /// Measures the state `(t, q, q̇)` into `diagnostics` (residuals, leg lengths, energy drift),
    /// with its Φ and Φ_q q̇ from `known` when given (a projection that ended there computed them);
    /// returns (‖Φ‖∞, total energy in J, the inputs' potential included when they have one).
    pub fn check<M: Model + ?Sized, I: Inputs + ?Sized>(
        &mut self,
        model: &M,
        scene: &Scene,
        inputs: &I,
        diagnostics: &mut Diagnostics,
        (t, q, qd): (f64, &[f64], &[f64]),
        known: Option<Residuals<'_>>,
    ) -> (f64, f64) {
        let joints = model.layout().joint_constraints();
        let Residuals { phi, velocity } = match known {
            Some(known) => known,
            None => {
                model.constraints(q, t, &mut self.phi);
                model.jacobian_values(q, t, &mut self.jac_values);
                jacobian_times(model, &self.jac_values, qd, &mut self.rows);
                Residuals {
                    phi: &self.phi,
                    velocity: &self.rows,
                }
            }
        };
        let d = diagnostics;
        let joint_residual = max_abs(&phi[..joints]);
        d.max_constraint_residual = d.max_constraint_residual.max(joint_residual);
        d.max_norm_error = d.max_norm_error.max(max_abs(&phi[joints..]));
        d.max_velocity_residual = d.max_velocity_residual.max(max_abs(velocity));
        let phi_norm = max_abs(phi);
        let (kinetic, mut energy) = scene_energy(model, scene, q, qd, &mut self.mass_blocks);
        if let Some(p) = inputs.potential(scene, q) {
            energy += p;
        }
        self.max_kinetic = self.max_kinetic.max(kinetic);
        if let (Some(h), Some(stroke)) = (&scene.hexapod, &mut d.stroke) {
            for (a, b) in h.base_points.iter().zip(&h.platform_points) {
                let length =
                    world_point(q, h.base, a) - world_point(q, BodyRef::Body(h.platform), b);
                stroke.record(length.norm());
            }
        }
        if let Some(e) = &mut d.energy {
            e.max_drift = e.max_drift.max((energy - e.initial).abs());
            e.relative_drift = e.max_drift / self.max_kinetic;
        }
        (phi_norm, energy)
    }
}
