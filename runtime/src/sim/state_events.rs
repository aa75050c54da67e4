//! State events: the zeros of state functions, one per tension-only spring,
//! `g = (l − l0) + (c/k) l̇` (the argument of the cable's `max(0, ·)`, in m: where the force's
//! slope jumps, slack ↔ taut), then those of the run's [`Events`]. [`StateFunctions`] keeps their
//! values at the last good state and the side each is on; [`locate_root`] finds a sign change on a
//! step's dense output by the Illinois method.

use model_spec::Scene;

use crate::integrate::StepError;
use crate::state::line_length_and_rate;

use super::inputs::Events;

/// Values of the tension-only springs' state functions `(l − l0) + (c/k) l̇` (m).
fn cable_functions(scene: &Scene, q: &[f64], qd: &[f64], out: &mut [f64]) {
    for (o, s) in out
        .iter_mut()
        .zip(scene.springs.iter().filter(|s| s.tension_only))
    {
        let (l, rate) = line_length_and_rate(q, qd, (s.body_i, &s.point_i), (s.body_j, &s.point_j));
        *o = if s.stiffness > 0.0 {
            l - s.rest_length + s.damping / s.stiffness * rate
        } else {
            rate
        };
    }
}

/// Every state function at `(t, q, q̇)` into `out`: the first `cables` those of the tension-only
/// springs, then the events'.
pub(super) fn evaluate_functions<E: Events + ?Sized>(
    cables: usize,
    scene: &Scene,
    events: &E,
    (t, q, qd): (f64, &[f64], &[f64]),
    out: &mut [f64],
) {
    cable_functions(scene, q, qd, &mut out[..cables]);
    events.state_functions(t, q, qd, &mut out[cables..]);
}

/// The sign of `v`: −1, 0 or 1.
pub(super) fn sign(v: f64) -> i8 {
    if v > 0.0 {
        1
    } else if v < 0.0 {
        -1
    } else {
        0
    }
}

/// A sign change of one state function: which, when (s) and the side it moves to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Crossing {
    /// The function's index (cables first, then the events').
    pub index: usize,
    /// The root, s.
    pub t: f64,
    /// The new sign.
    pub side: i8,
}

/// The run's state functions and what the loop knows of them.
pub(super) struct StateFunctions {
    /// Tension-only springs (the first functions).
    cables: usize,
    /// Values at the last good state.
    pub g: Vec<f64>,
    /// Values at the end of the step being judged.
    pub g_new: Vec<f64>,
    /// Values at a trial point (restarts, root location).
    pub g_trial: Vec<f64>,
    /// The side each function is on; a zero start takes the side of its first non-zero value.
    pub side: Vec<i8>,
    /// The crossing a discarded step re-integrates up to, or one found at a step end.
    pub pending: Option<Crossing>,
}

impl StateFunctions {
    /// The functions of `scene`'s cables and of `events`, at `(t, q, q̇)`.
    pub fn new<E: Events + ?Sized>(
        scene: &Scene,
        events: &E,
        (t, q, qd): (f64, &[f64], &[f64]),
    ) -> Self {
        let cables = scene.springs.iter().filter(|s| s.tension_only).count();
        let count = cables + events.state_function_count();
        let mut functions = StateFunctions {
            cables,
            g: vec![0.0; count],
            g_new: vec![0.0; count],
            g_trial: vec![0.0; count],
            side: Vec::new(),
            pending: None,
        };
        let mut g0 = vec![0.0; count];
        evaluate_functions(cables, scene, events, (t, q, qd), &mut g0);
        functions.side = g0.iter().map(|&v| sign(v)).collect();
        functions.g = g0;
        functions
    }

    /// Number of cable functions (the events' own come after them).
    pub fn cables(&self) -> usize {
        self.cables
    }

    /// The name of function `index`: its spring's, or `events[i]` for the run's own.
    pub fn name(&self, scene: &Scene, index: usize) -> String {
        if index < self.cables {
            scene
                .springs
                .iter()
                .filter(|s| s.tension_only)
                .nth(index)
                .map_or_else(String::new, |s| s.name.clone())
        } else {
            format!("events[{}]", index - self.cables)
        }
    }

    /// After a restart (an event may have moved the state): the functions start from their values
    /// at `(t, q, q̇)`; one that changed sign there keeps its new side.
    pub fn restart<E: Events + ?Sized>(
        &mut self,
        scene: &Scene,
        events: &E,
        (t, q, qd): (f64, &[f64], &[f64]),
    ) {
        let trial = &mut self.g_trial;
        evaluate_functions(self.cables, scene, events, (t, q, qd), trial);
        for ((side, &before), &value) in self.side.iter_mut().zip(&self.g).zip(trial.iter()) {
            let now = sign(value);
            if now != 0 && now != sign(before) && sign(before) == *side {
                *side = now;
            }
        }
        self.g.copy_from_slice(trial);
    }
}

/// The root of a state function between `(a, g(a))` and `(b, g(b))` (opposite signs), by the
/// Illinois method, to `tolerance` (s): the end of the final bracket on the far side. `g_at`
/// evaluates the function at a time inside the bracket (on the last step's dense output).
pub(super) fn locate_root(
    tolerance: f64,
    (mut a, mut ga): (f64, f64),
    (mut b, mut gb): (f64, f64),
    mut g_at: impl FnMut(f64) -> Result<f64, StepError>,
) -> Result<f64, StepError> {
    let mut last_side = 0;
    for _ in 0..200 {
        if b - a <= tolerance {
            break;
        }
        let mut c = b - gb * (b - a) / (gb - ga);
        if !(c > a && c < b) {
            c = 0.5 * (a + b);
        }
        let gc = g_at(c)?;
        if gc == 0.0 {
            return Ok(c);
        }
        if sign(gc) == sign(ga) {
            a = c;
            ga = gc;
            if last_side == -1 {
                gb *= 0.5;
            }
            last_side = -1;
        } else {
            b = c;
            gb = gc;
            if last_side == 1 {
                ga *= 0.5;
            }
            last_side = 1;
        }
    }
    Ok(b)
}
