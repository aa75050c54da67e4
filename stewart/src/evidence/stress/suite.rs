//! The suite as Rust literals: its cases ([`StressCase::suite`]), what each integrator is expected
//! to do on each ([`expectation`]) and the options it runs with ([`StressOptions`]).

use model_spec::Scene;
use serde::Serialize;

use super::super::{prepare_case, EvidenceError};
use runtime::integrate::Method;
use runtime::sim::Experiment;
use runtime::Model;

/// How long a case simulates.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CaseTime {
    /// The suite's window, [`StressOptions::t_end`].
    Window,
    /// The whole run, to the `t_end` its scene file gives.
    WholeRun,
    /// This many seconds.
    Seconds(f64),
}

/// One case of the suite.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StressCase {
    /// Case name.
    pub name: &'static str,
    /// Scene name or path (`stress/stiff-cables`, `conservative`).
    pub scene: String,
    /// The scene's run (its wind and controller included).
    pub run: &'static str,
    /// Give the base the kick of [`crate::evidence::kick_base`] at the start.
    pub kick: bool,
    /// How long it simulates.
    pub time: CaseTime,
    /// Wall-time budget per run, s, for a case that needs more than the suite's
    /// ([`StressOptions::max_wall_s`]); its evaluation budget then grows with its simulated time.
    pub max_wall_s: Option<f64>,
    /// Whether the case is judged against a tight solution (`false` when one would cost more
    /// than the case itself).
    #[serde(rename = "reference")]
    pub tight_solution: bool,
    /// What the case stresses.
    pub purpose: &'static str,
}

/// What an integrator is expected to do on a case, written beside its result and checked against
/// it ([`super::StressResult::as_expected`]): a prediction from what the method is and what the
/// case changes, not a finding.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Expectation {
    /// Whether the run should reach its end time.
    pub completes: bool,
    /// The property of the method and the case the prediction rests on.
    pub because: &'static str,
}

/// What `method` is expected to do on the case `case`.
pub fn expectation(case: &str, method: Method) -> Expectation {
    let completes = |because| Expectation {
        completes: true,
        because,
    };
    let fails = |because| Expectation {
        completes: false,
        because,
    };
    let explicit = matches!(method, Method::Rk4 | Method::Dopri5 | Method::Adams);
    match (case, method) {
        ("stiff-cables" | "stiff-servo", Method::Rk4) => {
            fails("its fixed step is beyond an explicit method's stability limit on the stiff modes")
        }
        ("stiff-cables" | "stiff-servo", _) if explicit => completes(
            "its error control holds the step within the stability limit, at the cost of many steps",
        ),
        ("stiff-cables" | "stiff-servo", _) => {
            completes("L-stable: its step follows the slow motion, not the stiff modes")
        }
        ("light-legs", _) => completes(
            "a light part's own freedom is its spin about the leg, on which nothing acts",
        ),
        ("near-singular", _) => completes("the constraint Jacobian stays regular near the singularity"),
        ("long", _) => completes("the constraints are enforced at every step, so nothing drifts"),
        ("storm", _) => completes("the cables' slack/taut events are located and restarted from"),
        ("conservative", _) => completes("no stiffness beyond fast-cabin's"),
        _ => completes("nothing in the case is beyond the method"),
    }
}

impl StressCase {
    /// The suite: stiff-cables, stiff-servo, light-legs, near-singular, long, storm, conservative.
    pub fn suite() -> Vec<StressCase> {
        let case = |name, scene: &str, run, kick, purpose| StressCase {
            name,
            scene: scene.to_string(),
            run,
            kick,
            time: CaseTime::Window,
            max_wall_s: None,
            tight_solution: true,
            purpose,
        };
        vec![
            // no kick: any initial velocity, once projected onto the constraints, moves the base
            // and sets the fast cable modes ringing, which every accurate method must resolve.
            // From the static equilibrium the stiff modes are present but not excited: an explicit
            // method's step is held by stability, an L-stable method's is not.
            case(
                "stiff-cables",
                "stress/stiff-cables",
                "held",
                false,
                "cable stiffness ×10⁶ (rest lengths keeping the initial tensions), started at rest in \
                 equilibrium",
            ),
            case(
                "stiff-servo",
                "fast-cabin",
                "stiff-servo",
                false,
                "wind, PD gains ×100 at T = 0.005 s",
            ),
            case(
                "light-legs",
                "stress/light-legs",
                "held",
                true,
                "lower legs of 0.02 kg, inertias ×10⁻³",
            ),
            case(
                "near-singular",
                "stress/near-singular",
                "held",
                true,
                "platform pairs at a 44.5° half-angle, 0.5° from the architecture singularity",
            ),
            StressCase {
                time: CaseTime::WholeRun,
                max_wall_s: Some(300.0),
                tight_solution: false,
                ..case(
                    "long",
                    "fast-cabin",
                    "long",
                    false,
                    "wind-fast for one simulated hour: drift of ‖Φ‖ and |pᵀp − 1|",
                )
            },
            StressCase {
                time: CaseTime::Seconds(20.0),
                ..case(
                    "storm",
                    "fast-cabin",
                    "storm",
                    false,
                    "wind-fast with twenty times the wind, to slacken cables",
                )
            },
            case(
                "conservative",
                "conservative",
                "kick",
                false,
                "no damping, no wind, legs locked, a kick: energy drift",
            ),
        ]
    }

    /// The case's scene.
    pub fn load(&self) -> Result<Scene, EvidenceError> {
        let path = model_spec::find_scene(&self.scene)
            .map_err(|e| EvidenceError::Options(e.to_string()))?;
        Scene::load(&path).map_err(|e| EvidenceError::Options(e.to_string()))
    }

    /// Simulated time of the case on its scene, s.
    pub fn t_end(&self, scene: &Scene, options: &StressOptions) -> Result<f64, EvidenceError> {
        Ok(match self.time {
            CaseTime::Window => options.t_end,
            CaseTime::WholeRun => scene.run(self.run)?.t_end,
            CaseTime::Seconds(t) => t,
        })
    }

    /// The case's budget per run when it simulates `t_end` (s): (evaluations, wall time in s).
    pub fn budget(&self, options: &StressOptions, t_end: f64) -> (usize, f64) {
        match self.max_wall_s {
            Some(wall) => {
                let ratio = (t_end / options.t_end).max(1.0);
                ((options.max_evaluations as f64 * ratio) as usize, wall)
            }
            None => (options.max_evaluations, options.max_wall_s),
        }
    }

    /// The case's run for `model`, prepared afresh (its controller keeps state).
    pub fn prepare<'m>(
        &self,
        model: &'m dyn Model,
        scene: &Scene,
        options: &StressOptions,
    ) -> Result<Experiment<'m>, EvidenceError> {
        let t_end = self.t_end(scene, options)?;
        prepare_case(model, scene, self.run, Some(t_end), self.kick)
    }
}

/// How the suite runs.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StressOptions {
    /// Simulated time per run, s. Default 2 s.
    pub t_end: f64,
    /// Tolerance of the adaptive methods (rtol = atol). Default 1e-8.
    pub tol: f64,
    /// RK4's step, s. Default 0.01 s.
    pub rk4_step: f64,
    /// Budget of right-hand-side evaluations per run. Default 200 000.
    pub max_evaluations: usize,
    /// Budget of wall time per run, s. Default 20 s.
    pub max_wall_s: f64,
    /// Tolerance of the tight solution (Radau IIA). Default 1e-10.
    #[serde(rename = "reference_tol")]
    pub tight_tol: f64,
    /// Only these cases (all when empty).
    pub cases: Vec<String>,
}

impl Default for StressOptions {
    fn default() -> Self {
        StressOptions {
            t_end: 2.0,
            tol: 1e-8,
            rk4_step: 0.01,
            max_evaluations: 200_000,
            max_wall_s: 20.0,
            tight_tol: 1e-10,
            cases: Vec::new(),
        }
    }
}
