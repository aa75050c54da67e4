//! `report.md` (settings, the RMS table beside the paper's Table 1, reduction factors, leg extremes
//! against the paper's limits, the verdict, the plots) and the compact console table.

use std::fmt::Write as _;

use serde::Deserialize;
use serde_json::Value;

use crate::output::Outcome;

use super::stats::{Extremes, RmsTable, Verdict, AXES, AXIS_UNITS};
use super::{RunReport, PAPER_REDUCTION, PAPER_TABLE_1};

/// `value` to `digits` significant digits (scientific below 1e-4 and from 1e6).
pub(super) fn sig(value: f64, digits: usize) -> String {
    if value == 0.0 {
        return "0".to_string();
    }
    let magnitude = value.abs().log10().floor();
    if !(-4.0..6.0).contains(&magnitude) {
        return format!("{value:.prec$e}", prec = digits.saturating_sub(1));
    }
    let decimals = (digits as f64 - 1.0 - magnitude).max(0.0) as usize;
    format!("{value:.decimals$}")
}

/// A time in s: up to 4 decimals, trailing zeros dropped.
pub(super) fn seconds(t: f64) -> String {
    let text = format!("{t:.4}");
    text.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// A reduction factor to 3 significant digits, `–` where there is none.
pub(super) fn factor(value: Option<f64>) -> String {
    value.map_or_else(|| "–".to_string(), |v| sig(v, 3))
}

/// Caption of each plot file (the paper's figure it reproduces).
fn caption(file: &str) -> &'static str {
    match file {
        "wind.svg" => "Fig. 8: the wind load on the base",
        "motion.svg" => "Fig. 9: base and platform X, Z and θx",
        "step-response.svg" => "Figs. 12–13: step response of both platforms",
        "leg-forces.svg" => "Fig. 10: actuator forces",
        "leg-force.svg" => "Fig. 14: a leg's force in the step response",
        "leg-rate.svg" => "Fig. 11: a leg's elongation velocity",
        "leg-lengths.svg" => "leg lengths against the stroke",
        _ => "plot",
    }
}

/// The RMS table of one window in Table 1's layout, this run's rows beside the paper's.
fn rms_table(out: &mut String, table: &RmsTable, reduction: &[Option<f64>; 6]) {
    let header: Vec<String> = AXES
        .iter()
        .zip(AXIS_UNITS)
        .map(|(a, u)| format!("{a} ({u})"))
        .collect();
    let _ = writeln!(out, "| RMS | {} |", header.join(" | "));
    let _ = writeln!(out, "|---|{}", "---:|".repeat(6));
    let row = |out: &mut String, label: &str, cells: Vec<String>| {
        let _ = writeln!(out, "| {label} | {} |", cells.join(" | "));
    };
    let values = |v: &[f64; 6]| v.iter().map(|&x| sig(x, 3)).collect();
    let factors = |r: &[Option<f64>; 6]| r.iter().map(|&x| factor(x)).collect();
    row(out, "base, this run", values(&table.base));
    row(out, "base, paper", values(&PAPER_TABLE_1.base));
    row(out, "platform, this run", values(&table.platform));
    row(out, "platform, paper", values(&PAPER_TABLE_1.platform));
    row(out, "**reduction, this run**", factors(reduction));
    row(out, "reduction, paper", factors(&PAPER_TABLE_1.reduction()));
    out.push('\n');
}

/// `key = value` lines of a JSON object, nested keys joined with dots; arrays of objects as a count.
fn flatten(prefix: &str, value: &Value, out: &mut Vec<(String, String)>) {
    match value {
        Value::Object(map) => {
            for (key, v) in map {
                let key = if prefix.is_empty() {
                    key.clone()
                } else {
                    format!("{prefix}.{key}")
                };
                flatten(&key, v, out);
            }
        }
        Value::Array(items) if items.iter().any(|v| v.is_object() || v.is_array()) => {
            out.push((prefix.to_string(), format!("{} entries", items.len())));
        }
        Value::String(s) => out.push((prefix.to_string(), s.clone())),
        Value::Number(n) => {
            out.push((prefix.to_string(), n.to_string()));
        }
        other => out.push((prefix.to_string(), other.to_string())),
    }
}

pub(super) fn key_value_table(out: &mut String, title: &str, value: Option<&Value>) {
    let Some(value) = value else {
        return;
    };
    let mut rows = Vec::new();
    flatten("", value, &mut rows);
    let _ = writeln!(out, "| {title} | value |\n|---|---|");
    for (key, text) in rows {
        let _ = writeln!(out, "| `{key}` | {} |", text.replace('|', "\\|"));
    }
    out.push('\n');
}

fn legs_section(out: &mut String, e: &Extremes) {
    let [short, long] = e.stroke;
    let _ = writeln!(out, "## Legs against the paper's limits (Section 5.1)\n");
    let _ = writeln!(out, "| quantity | this run | paper |\n|---|---|---|");
    let _ = writeln!(
        out,
        "| shortest leg (m) | {} ({}, t = {} s) | {short} |",
        sig(e.min_length.value, 5),
        e.min_length.leg,
        seconds(e.min_length.t)
    );
    let _ = writeln!(
        out,
        "| longest leg (m) | {} ({}, t = {} s) | {long} |",
        sig(e.max_length.value, 5),
        e.max_length.leg,
        seconds(e.max_length.t)
    );
    let _ = writeln!(
        out,
        "| largest stroke used, max − min length (m) | {} ({}) | {} (maximum elongation) |",
        sig(e.max_stroke_used, 3),
        e.max_stroke_used_leg,
        e.elongation_limit
    );
    let _ = writeln!(
        out,
        "| largest \\|sliding velocity\\| (m/s) | {} ({}, t = {} s) | {} (required) |",
        sig(e.max_abs_rate.value.abs(), 3),
        e.max_abs_rate.leg,
        seconds(e.max_abs_rate.t),
        e.sliding_velocity_limit
    );
    let _ = writeln!(
        out,
        "| largest \\|actuator force\\| (kN) | {} ({}, t = {} s) | – |\n",
        sig(e.max_abs_force.value.abs() * 1e-3, 4),
        e.max_abs_force.leg,
        seconds(e.max_abs_force.t)
    );
    if e.excursions.is_empty() {
        let _ = writeln!(
            out,
            "At every output sample every leg was inside the stroke {short}–{long} m.\n"
        );
    } else {
        let _ = writeln!(out, "**Stroke excursions** (outside {short}–{long} m):\n");
        for x in &e.excursions {
            let _ = writeln!(
                out,
                "- {} {} {} m first at t = {} s (length {} m), farthest {} m at t = {} s",
                x.leg,
                x.side,
                x.limit,
                seconds(x.first.t),
                sig(x.first.value, 5),
                sig(x.worst.value, 5),
                seconds(x.worst.t)
            );
        }
        out.push('\n');
    }
    let _ = writeln!(
        out,
        "| leg | min length (m) | max length (m) | stroke used (m) | max \\|rate\\| (m/s) | max \\|force\\| (kN) |"
    );
    let _ = writeln!(out, "|---|---:|---:|---:|---:|---:|");
    for l in &e.legs {
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {} | {} |",
            l.leg,
            sig(l.min_length.value, 5),
            sig(l.max_length.value, 5),
            sig(l.stroke_used, 3),
            sig(l.max_abs_rate.value.abs(), 3),
            sig(l.max_abs_force.value.abs() * 1e-3, 4)
        );
    }
    out.push('\n');
}

fn verdict_line(verdict: &Verdict) -> String {
    match verdict {
        Verdict::Bounded => {
            "**bounded**: no run failure reported and every leg stayed inside its stroke"
                .to_string()
        }
        Verdict::Diverged { t, reason } => {
            format!("**diverged** at t = {} s: {reason}", seconds(*t))
        }
    }
}

/// The text of `report.md` for `report`; `summary` (the run's `summary.json`) adds the settings and
/// diagnostics tables.
pub fn report_markdown(report: &RunReport, summary: Option<&Value>) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "# Run report: {}\n", report.run);
    let field = |key: &str| {
        summary
            .and_then(|s| s.get(key))
            .and_then(Value::as_str)
            .unwrap_or("–")
    };
    let [t0, t1] = report.t_range;
    let _ = writeln!(
        out,
        "Scene `{}`, run `{}`, model `{}`, runtime {}; outcome: {}. {} samples, t = {} … {} s{}.\n",
        field("scene"),
        report.run,
        field("model"),
        field("crate_version"),
        summary
            .and_then(|s| s.get("outcome"))
            .and_then(|o| Outcome::deserialize(o).ok())
            .as_ref()
            .map_or("–", Outcome::describe),
        report.samples,
        seconds(t0),
        seconds(t1),
        if report.step {
            "; a step run (the platform's ideal pose is the step target)"
        } else {
            ""
        }
    );
    let _ = writeln!(out, "Verdict: {}.\n", verdict_line(&report.verdict));

    let _ = writeln!(out, "## RMS deviation from the ideal pose (Table 1)\n");
    let _ = writeln!(
        out,
        "`sqrt(mean((x(t) − x_ideal)²))` over the output samples; x_ideal is the initial pose \
         (the base; the platform {}); rotations: the rotation vector of `A(t) A_idealᵀ`. \
         Reduction = base RMS / platform RMS. The paper's numbers come from a different geometry \
         (its Fig. 7 is lost): compare orders of magnitude and the reduction factor.\n",
        if report.step {
            "its step target"
        } else {
            "too"
        }
    );
    let _ = writeln!(out, "Whole run, t = {} … {} s:\n", seconds(t0), seconds(t1));
    rms_table(&mut out, &report.rms, &report.reduction);
    match (&report.rms_after, &report.reduction_after) {
        (Some(table), Some(reduction)) => {
            let _ = writeln!(
                out,
                "After the start-up, t ≥ {} s:\n",
                seconds(report.after)
            );
            rms_table(&mut out, table, reduction);
        }
        _ => {
            let _ = writeln!(
                out,
                "No samples at t ≥ {} s: no after-start-up table.\n",
                seconds(report.after)
            );
        }
    }
    let window = report.reduction_after.as_ref().unwrap_or(&report.reduction);
    // θz is left out: the paper's own factor there is 0.67
    let smallest = window[..5].iter().flatten().copied().reduce(f64::min);
    let _ = writeln!(
        out,
        "Smallest reduction over X, Y, Z, θx, θy ({}): {}; the paper: \"reduced more than {} times\" \
         (θz left out, as the paper's own θz factor is 0.67).\n",
        if report.reduction_after.is_some() {
            format!("t ≥ {} s", seconds(report.after))
        } else {
            "whole run".to_string()
        },
        factor(smallest),
        PAPER_REDUCTION
    );

    if let Some(e) = &report.extremes {
        legs_section(&mut out, e);
    }
    if let Some(w) = &report.wind {
        let _ = writeln!(out, "## Wind on the base (trajectory.csv)\n");
        let _ = writeln!(out, "| component | mean (N) | σ (N) |\n|---|---:|---:|");
        for (i, axis) in ["X", "Y", "Z"].iter().enumerate() {
            let _ = writeln!(
                out,
                "| {axis} | {} | {} |",
                sig(w.mean[i], 5),
                sig(w.std[i], 4)
            );
        }
        out.push('\n');
    }
    if !report.plots.is_empty() {
        let _ = writeln!(out, "## Plots\n");
        for file in &report.plots {
            let _ = writeln!(out, "![{}]({file})\n", caption(file));
        }
    }
    if let Some(summary) = summary {
        let _ = writeln!(out, "## Settings and diagnostics (summary.json)\n");
        key_value_table(&mut out, "setting", summary.get("settings"));
        key_value_table(&mut out, "diagnostic", summary.get("diagnostics"));
    }
    out
}

/// A compact plain-text table of the RMS deviations and reduction factors (whole run, after the
/// start-up, the paper's), one line of leg extremes and the verdict, for the console.
pub fn console_table(report: &RunReport) -> String {
    let mut out = String::new();
    let header: Vec<String> = AXES
        .iter()
        .zip(AXIS_UNITS)
        .map(|(a, u)| format!("{:>10}", format!("{a} ({u})")))
        .collect();
    let mut block = |title: String, table: &RmsTable, reduction: &[Option<f64>; 6]| {
        let _ = writeln!(out, "{title:<22}{}", header.concat());
        let mut row = |label: &str, cells: Vec<String>| {
            let cells: Vec<String> = cells.iter().map(|c| format!("{c:>10}")).collect();
            let _ = writeln!(out, "  {label:<20}{}", cells.concat());
        };
        row("base", table.base.iter().map(|&v| sig(v, 3)).collect());
        row(
            "platform",
            table.platform.iter().map(|&v| sig(v, 3)).collect(),
        );
        row("reduction", reduction.iter().map(|&v| factor(v)).collect());
    };
    block("RMS, whole run".to_string(), &report.rms, &report.reduction);
    if let (Some(table), Some(reduction)) = (&report.rms_after, &report.reduction_after) {
        block(
            format!("RMS, t ≥ {} s", seconds(report.after)),
            table,
            reduction,
        );
    }
    block(
        "RMS, paper's Table 1".to_string(),
        &PAPER_TABLE_1,
        &PAPER_TABLE_1.reduction(),
    );
    if let Some(e) = &report.extremes {
        let _ = writeln!(
            out,
            "legs: {}–{} m (stroke {}–{} m), largest stroke used {} m (paper {} m), \
             max |rate| {} m/s (paper {} m/s), max |force| {} kN",
            sig(e.min_length.value, 5),
            sig(e.max_length.value, 5),
            e.stroke[0],
            e.stroke[1],
            sig(e.max_stroke_used, 3),
            e.elongation_limit,
            sig(e.max_abs_rate.value.abs(), 3),
            e.sliding_velocity_limit,
            sig(e.max_abs_force.value.abs() * 1e-3, 4)
        );
    }
    let plain = match &report.verdict {
        Verdict::Bounded => "bounded".to_string(),
        Verdict::Diverged { t, reason } => format!("diverged at t = {} s: {reason}", seconds(*t)),
    };
    let _ = writeln!(out, "verdict: {plain}");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn significant_digits() {
        assert_eq!(sig(0.094, 3), "0.0940");
        assert_eq!(sig(1.68, 3), "1.68");
        assert_eq!(sig(79.714, 3), "79.7");
        assert_eq!(sig(8882.68, 3), "8883");
        assert_eq!(sig(-0.0035, 2), "-0.0035");
        assert_eq!(sig(2.5e-7, 3), "2.50e-7");
        assert_eq!(sig(0.0, 3), "0");
        assert_eq!(seconds(50.000000001), "50");
        assert_eq!(seconds(12.34), "12.34");
    }
}
