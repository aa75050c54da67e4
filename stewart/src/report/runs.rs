//! The overview of several runs of one `stewart run` (what `--summary FILE` writes, and the
//! README embeds): per run its outcome and cost, the RMS table of the runs with wind beside the
//! paper's Table 1, and the divergence analysis of the runs that diverged.

use std::fmt::Write as _;

use runtime::sim::{Diagnostics, FailureKind, SimulationSettings};

use super::markdown::{factor, sig};
use super::stats::{Verdict, AXES, AXIS_UNITS};
use super::GrowthCheck;
use super::{RunReport, PAPER_TABLE_1};
use crate::conditions::Conditions;
use crate::output::{failure_tag, Outcome};

/// One run of the overview.
#[derive(Clone, Debug)]
pub struct RunLine {
    /// Run name.
    pub run: String,
    /// The model it ran on (`generated`, `reference` or `reference-sparse`).
    pub model: String,
    /// The controller's period, s, when it has one.
    pub period: Option<f64>,
    /// How the simulation ended.
    pub outcome: Outcome,
    /// Its diagnostics.
    pub diagnostics: Diagnostics,
    /// Its report, when one could be made.
    pub report: Option<RunReport>,
    /// The divergence analysis ([`super::Growth::describe`]), when it diverged.
    pub growth: Option<String>,
    /// The growth of the platform's motion per period over the run's second half, when it stayed
    /// bounded under a controller.
    pub envelope: Option<GrowthCheck>,
}

/// What a failed outcome says in a table cell: its kind, and for a leg leaving its stroke which
/// leg and which side.
fn failure_cell(kind: &FailureKind) -> String {
    match kind {
        FailureKind::LeftStroke { leg, side, .. } => {
            let side = serde_json::to_value(side).ok();
            let side = side.as_ref().and_then(|v| v.as_str()).unwrap_or("");
            format!("leg {leg} left its stroke ({side})")
        }
        kind => failure_tag(kind),
    }
}

/// The overview of `lines`, the runs of `scene` simulated with `settings`, measured under
/// `conditions`.
pub fn runs_summary(
    scene: &str,
    settings: &SimulationSettings,
    lines: &[RunLine],
    conditions: &Conditions,
) -> String {
    let s = &settings.step;
    let mut out = format!(
        "Runs of `{scene}` with {}, {} constraint handling, rtol = {:e}, atol = {:e}, a sample \
         every {} s. {}\n\n\
         | run | model | T (s) | verdict | t reached (s) | wall (s) | steps (rejected) | evaluations | max ‖Φ‖ |\n\
         |---|---|---|---|---|---|---|---|---|\n",
        settings.method.name(),
        settings.handling.name(),
        s.rtol,
        s.atol,
        settings.output_interval,
        conditions.sentence()
    );
    for line in lines {
        let d = &line.diagnostics;
        let verdict = match (&line.report, &line.outcome) {
            (Some(r), _) => match &r.verdict {
                Verdict::Bounded => match &line.envelope {
                    Some(g) => format!(
                        "bounded; growth {:.5} per period over {:.0}–{:.0} s",
                        g.per_period, g.span[0], g.span[1]
                    ),
                    None => "bounded".to_string(),
                },
                Verdict::Diverged { t, .. } => match &line.outcome {
                    Outcome::Failed { failure, .. } => {
                        format!("diverged at {t:.2} s: {}", failure_cell(failure))
                    }
                    _ => format!("diverged at {t:.2} s"),
                },
            },
            (None, Outcome::Failed { failure, t, .. }) => {
                format!("failed at {t:.3} s: {}", failure_cell(failure))
            }
            (None, _) => "no report".to_string(),
        };
        let _ = writeln!(
            out,
            "| {} | {} | {} | {verdict} | {:.2} | {:.2} | {} ({}) | {} | {:.1e} |",
            line.run,
            line.model,
            line.period.map_or("–".to_string(), |p| p.to_string()),
            d.t_final,
            d.wall_time_s,
            d.integrator.accepted,
            d.integrator.rejected,
            d.integrator.rhs_evaluations,
            d.max_constraint_residual
        );
    }
    let with_wind: Vec<(&RunLine, &RunReport)> = lines
        .iter()
        .filter_map(|l| l.report.as_ref().map(|r| (l, r)))
        .filter(|(_, r)| r.wind.is_some())
        .collect();
    if !with_wind.is_empty() {
        let header: Vec<String> = AXES
            .iter()
            .zip(AXIS_UNITS)
            .map(|(a, u)| format!("{a} ({u})"))
            .collect();
        let _ = write!(
            out,
            "\nRMS deviation from the ideal pose over the whole run of each run with wind (up to \
             where it stopped), beside the paper's Table 1; reduction = base RMS / platform \
             RMS:\n\n| RMS | {} |\n|---|{}\n",
            header.join(" | "),
            "---:|".repeat(6)
        );
        let row = |out: &mut String, label: &str, cells: Vec<String>| {
            let _ = writeln!(out, "| {label} | {} |", cells.join(" | "));
        };
        let values = |v: &[f64; 6]| v.iter().map(|&x| sig(x, 3)).collect();
        let factors = |r: &[Option<f64>; 6]| r.iter().map(|&x| factor(x)).collect();
        row(&mut out, "paper, base", values(&PAPER_TABLE_1.base));
        row(&mut out, "paper, platform", values(&PAPER_TABLE_1.platform));
        row(
            &mut out,
            "paper, reduction",
            factors(&PAPER_TABLE_1.reduction()),
        );
        for (line, report) in with_wind {
            let run = &line.run;
            row(
                &mut out,
                &format!("`{run}`, base"),
                values(&report.rms.base),
            );
            row(
                &mut out,
                &format!("`{run}`, platform"),
                values(&report.rms.platform),
            );
            row(
                &mut out,
                &format!("`{run}`, reduction"),
                factors(&report.reduction),
            );
        }
    }
    let diverged: Vec<&RunLine> = lines.iter().filter(|l| l.growth.is_some()).collect();
    if !diverged.is_empty() {
        out.push('\n');
        for line in diverged {
            let _ = writeln!(
                out,
                "- `{}`: {}",
                line.run,
                line.growth.as_deref().unwrap_or("")
            );
        }
    }
    out
}
