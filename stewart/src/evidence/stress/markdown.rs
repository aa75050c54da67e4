//! The table of the suite's results, one row per case and integrator, and one line per case.

use super::runner::{CaseReport, StressReport};
use super::suite::Expectation;

/// `text` as the content of a markdown table cell (its `|` escaped).
fn table_cell(text: &str) -> String {
    text.replace('|', "\\|")
}

impl StressReport {
    /// The markdown report: the options and conditions, the table (one row per case and
    /// integrator, each result beside what was expected of it), then one line per case: what it
    /// changes, why each method was expected to do what it did, and the failures' messages.
    pub fn markdown(&self) -> String {
        let o = &self.options;
        let mut out = format!(
            "Each run to t = {} s unless its case sets a time: RK4 at h = {} s, the adaptive \
             methods at rtol = atol = {:e}, partitioning (the paper's constraint handling); budget \
             {} evaluations and {} s of wall time per run unless the case sets more; error against \
             Radau IIA at {:e} (max over the samples of the base and platform position error). {}\n\n",
            o.t_end,
            o.rk4_step,
            o.tol,
            o.max_evaluations,
            o.max_wall_s,
            o.tight_tol,
            self.conditions.sentence()
        );
        out.push_str(
            "| case | method | expected | outcome | as expected | t reached (s) | wall (s) | steps | smallest step (s) | max ‖Φ‖ | max \\|pᵀp−1\\| | energy drift | cable events | left stroke | error vs ref (m) |\n\
             |---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
        );
        for c in &self.cases {
            for r in &c.results {
                let outcome = match &r.failure_kind {
                    None => "completed".to_string(),
                    Some(kind) => format!("failed: {}", table_cell(kind)),
                };
                let opt = |v: Option<f64>| v.map_or("–".to_string(), |v| format!("{v:.1e}"));
                out.push_str(&format!(
                    "| {} | {} | {} | {} | {} | {:.3} | {:.2} | {} | {} | {:.1e} | {:.1e} | {} | {} | {} | {} |\n",
                    c.case.name,
                    r.method,
                    if r.expected.completes { "completes" } else { "fails" },
                    outcome,
                    if r.as_expected { "yes" } else { "**no**" },
                    r.t_reached,
                    r.wall_s,
                    r.steps,
                    opt(r.min_step),
                    r.max_constraint_residual,
                    r.max_norm_error,
                    opt(r.energy_drift),
                    r.state_events,
                    r.stroke_excursion
                        .map_or("–", |left| if left { "yes" } else { "no" }),
                    opt(r.error.filter(|e| e.samples > 0).map(|e| e.position)),
                ));
            }
        }
        out.push('\n');
        for c in &self.cases {
            let (evaluations, wall) = c.case.budget(o, c.t_end);
            if let Some(note) = &c.model_note {
                out.push_str(&format!("- {}: {note}\n", c.case.name));
            }
            out.push_str(&format!(
                "- {} ({}, run `{}`, {} model, to t = {} s, budget {} evaluations and {} s): {}",
                c.case.name,
                c.case.scene,
                c.case.run,
                c.model.name(),
                c.t_end,
                evaluations,
                wall,
                c.case.purpose
            ));
            if let Some(k) = c.leg_jacobian_condition {
                out.push_str(&format!(
                    "; condition number of the 6×6 leg Jacobian at the start {k:.1}"
                ));
            }
            match (&c.tight_failure, c.case.tight_solution) {
                (Some(f), _) => out.push_str(&format!("; the reference run failed: {f}")),
                (None, false) => {
                    out.push_str("; no reference solution (it would cost more than the case)")
                }
                (None, true) => {}
            }
            out.push_str(&format!(". Expected: {}", expectations(c)));
            for r in &c.results {
                if let Some(f) = &r.failure {
                    out.push_str(&format!("; {} stopped: {f}", r.method));
                }
            }
            out.push_str(".\n");
        }
        out
    }
}

/// The expectations of a case's methods, those with the same one named together: "rk4 fails
/// (…); dopri5, adams complete (…)".
fn expectations(case: &CaseReport) -> String {
    let mut groups: Vec<(Vec<&str>, &Expectation)> = Vec::new();
    for r in &case.results {
        match groups.iter_mut().find(|(_, e)| **e == r.expected) {
            Some((methods, _)) => methods.push(r.method),
            None => groups.push((vec![r.method], &r.expected)),
        }
    }
    groups
        .iter()
        .map(|(methods, e)| {
            let verb = match (e.completes, methods.len()) {
                (true, 1) => "completes",
                (true, _) => "complete",
                (false, 1) => "fails",
                (false, _) => "fail",
            };
            format!("{} {verb} ({})", methods.join(", "), e.because)
        })
        .collect::<Vec<_>>()
        .join("; ")
}
