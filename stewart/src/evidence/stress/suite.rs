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

/// What each integrator is expected to do on a case (written next to its result).
pub fn expectation(case: &str, method: Method) -> &'static str {
    match (case, method) {
        ("stiff-cables", Method::Rk4) => {
            "fails: h = 0.01 s is far beyond the stability limit of ~200 Hz modes (h ω ≲ 2.8)"
        }
        ("stiff-cables", Method::Dopri5 | Method::Adams) => {
            "completes only with steps held to ~1 ms by stability (or runs out of budget)"
        }
        ("stiff-cables", Method::Radau5) => {
            "completes with steps set by the slow motion (L-stable)"
        }
        ("stiff-servo", Method::Rk4) => {
            "fails: h = 0.005 s (the period) is beyond the stability limit of the servo's damping \
             (~3 000 /s: h ≲ 1 ms)"
        }
        ("stiff-servo", Method::Dopri5 | Method::Adams) => {
            "completes with steps held below ~1 ms by stability, not accuracy"
        }
        ("stiff-servo", Method::Radau5) => {
            "completes with steps up to the controller's 5 ms period (L-stable)"
        }
        ("light-legs", _) => {
            "completes like fast-cabin: a light part's own freedom is its spin about the leg (no \
             stiffness on it), so the scaling shows in the conditioning of the solve, not in the steps"
        }
        ("near-singular", _) => "completes; large leg forces, constraint Jacobian itself regular",
        ("storm" | "long", Method::Adams) => {
            "completes; restarted at every controller event (two per period), it runs on its starter \
             (DOPRI5) nearly all the time"
        }
        ("long", _) => {
            "completes; ‖Φ‖ and |pᵀp − 1| stay at round-off over the hour (the constraints are \
             enforced at every step, so nothing drifts)"
        }
        ("storm", _) => {
            "completes through the cables' slack/taut events; legs leave their stroke (reported)"
        }
        ("conservative", Method::Rk4) => "completes; energy drift of order h⁴",
        ("conservative", Method::Radau5) => {
            "completes; the largest energy drift of the four (L-stable: it damps what it does not \
             resolve)"
        }
        ("conservative", _) => {
            "completes; energy drift above the tolerance (a local error control does not bound \
             the global drift) but far below 1e-4"
        }
        _ => "completes",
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
                "cable stiffness ×10⁶: base modes in the 100 Hz range, started at rest in equilibrium",
            ),
            case(
                "stiff-servo",
                "fast-cabin",
                "stiff-servo",
                false,
                "wind, PD gains ×100 at T = 0.005 s (at 0.02 s these gains make the sampled loop \
                 diverge within 0.6 s)",
            ),
            case(
                "light-legs",
                "stress/light-legs",
                "held",
                true,
                "lower legs of 0.02 kg, inertias ×10⁻³: mass matrix over ~10⁹",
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
                    "wind-fast for one simulated hour (`wind` itself diverges at 57 s): drift of \
                     ‖Φ‖ and |pᵀp − 1|",
                )
            },
            StressCase {
                time: CaseTime::Seconds(20.0),
                ..case(
                    "storm",
                    "fast-cabin",
                    "storm",
                    false,
                    "wind-fast with twenty times the wind: slack cables, stroke limits reached \
                     (ten times leaves every cable taut for 200 s)",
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
