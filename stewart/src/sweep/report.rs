//! `stewart sweep report DIR`: `sweep.md` and its plots from a folder's results ([`Merged`]).
//!
//! `sweep.md` names the axes (the run and the overrides whose values differ between cases),
//! lists every case (verdict, platform RMS, reduction factors, wall time) and, when the wind's
//! `seed` is an axis, gives per group of the other axes' values the distribution of each
//! reduction factor over the seeds (whole run): mean, standard deviation, the 5–95 % range and
//! where the paper's "more than 15" lies against it, drawn as box plots in `reductions.svg`; that
//! section is also written alone to `seed-distributions.md` (a fragment for a README). Over
//! numeric axes, a heat map or lines ([`super::views`]). `index.html` is `sweep.md` as one page
//! with its plots embedded.

use std::fmt::Write as _;
use std::path::Path;

use plotters::prelude::*;

use super::views::{axes, axis_value, View};
use super::{CaseResult, CaseVerdict, Merged, SweepError};
use crate::plot_style::{line_color, PlotError};
use crate::report::{report_html, AXES, PAPER_REDUCTION};

/// The report file.
pub const SWEEP_REPORT: &str = "sweep.md";
/// The box plots of the reduction factors over the seeds.
pub const REDUCTIONS_PLOT: &str = "reductions.svg";
/// The seed section of the report alone.
pub const SEED_SECTION: &str = "seed-distributions.md";
/// `sweep.md` as a page to open in a browser, its plots embedded. A sweep keeps no files per case
/// (each case's trajectory is judged in memory and dropped), so the page holds the case table and
/// the plots, with nothing per case to link to.
pub const INDEX_PAGE: &str = "index.html";

/// The distribution of one reduction factor over a group's cases.
#[derive(Clone, Debug, PartialEq)]
pub struct Distribution {
    /// Cases with a value.
    pub n: usize,
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation (0 for one value).
    pub std: f64,
    /// 5th percentile (linear between order statistics).
    pub p5: f64,
    /// Median.
    pub median: f64,
    /// 95th percentile.
    pub p95: f64,
}

impl Distribution {
    /// The distribution of `values` (`None` when empty).
    pub fn of(values: &[f64]) -> Option<Distribution> {
        if values.is_empty() {
            return None;
        }
        let mut sorted = values.to_vec();
        sorted.sort_by(f64::total_cmp);
        let n = sorted.len();
        let mean = sorted.iter().sum::<f64>() / n as f64;
        let var = if n > 1 {
            sorted.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64
        } else {
            0.0
        };
        let quantile = |q: f64| {
            let x = q * (n - 1) as f64;
            let (lo, hi) = (x.floor() as usize, x.ceil() as usize);
            sorted[lo] + (sorted[hi] - sorted[lo]) * (x - lo as f64)
        };
        Some(Distribution {
            n,
            mean,
            std: var.sqrt(),
            p5: quantile(0.05),
            median: quantile(0.5),
            p95: quantile(0.95),
        })
    }

    /// Where `value` lies against the 5–95 % range.
    fn place_of(&self, value: f64) -> &'static str {
        if value < self.p5 {
            "below the range"
        } else if value > self.p95 {
            "above the range"
        } else {
            "inside the range"
        }
    }
}

/// The verdict in words.
fn verdict_text(r: &CaseResult) -> String {
    match (&r.error, &r.verdict) {
        (Some(e), _) => format!("failed: {e}"),
        (None, Some(CaseVerdict::Bounded)) => "bounded".to_string(),
        (
            None,
            Some(CaseVerdict::Diverged {
                t, frequency_hz, ..
            }),
        ) => match frequency_hz {
            Some(f) => format!("diverged at {t:.1} s ({f:.2} Hz)"),
            None => format!("diverged at {t:.1} s"),
        },
        (None, None) => "—".to_string(),
    }
}

/// Writes `dir/sweep.md` (and, for a seed axis, `seed-distributions.md` and `reductions.svg`; over
/// numeric axes the view's plot) and `index.html` from `merged`; returns the files written.
pub fn write_report(dir: &Path, merged: &Merged) -> Result<Vec<String>, SweepError> {
    let write = |name: &str, text: &str| {
        let path = dir.join(name);
        std::fs::write(&path, text).map_err(|source| SweepError::Io { path, source })
    };
    std::fs::create_dir_all(dir).map_err(|source| SweepError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let results = &merged.results;
    let axes = axes(results);
    let mut md = format!(
        "# Sweep {}\n\n{} of {} cases (from {}). Axes: {}.\n\n",
        merged.sweep,
        results.len(),
        merged.cases,
        merged
            .files
            .iter()
            .filter_map(|f| f.file_name().map(|n| n.to_string_lossy().into_owned()))
            .collect::<Vec<_>>()
            .join(", "),
        if axes.is_empty() {
            "none".to_string()
        } else {
            axes.join(", ")
        }
    );
    let missing = merged.missing();
    if !missing.is_empty() {
        let _ = writeln!(
            md,
            "Missing cases (not run yet): {}.\n",
            missing
                .iter()
                .map(usize::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    let mut written = vec![SWEEP_REPORT.to_string()];
    if axes.iter().any(|a| a == "seed") {
        let section = seed_section(dir, results, &axes)?;
        write(SEED_SECTION, &section)?;
        md += "## Reduction factors over the wind seeds\n\n";
        md += &section;
        md += &format!("![reduction factors over the seeds]({REDUCTIONS_PLOT})\n\n");
        written.extend([SEED_SECTION.to_string(), REDUCTIONS_PLOT.to_string()]);
    }
    if let Some(view) = View::of(results, &axes) {
        let path = dir.join(view.file());
        view.plot(&path).map_err(|e| SweepError::Io {
            path: path.clone(),
            source: std::io::Error::other(e.to_string()),
        })?;
        md += &format!(
            "## Over the axes\n\n{}\n\n![the sweep over its axes]({})\n\n",
            view.describe(),
            view.file()
        );
        written.push(view.file().to_string());
    }
    md += &case_table(results, &axes);
    write(SWEEP_REPORT, &md)?;
    write(INDEX_PAGE, &report_html(dir, &md, None))?;
    written.push(INDEX_PAGE.to_string());
    Ok(written)
}

/// The table of every case.
fn case_table(results: &[CaseResult], axes: &[String]) -> String {
    let mut md = String::from("## Cases\n\nPlatform RMS over the whole run (X / Y / Z in mm) and the reduction factors base / platform (X, Y, Z).\n\n| case |");
    for a in axes {
        let _ = write!(md, " {a} |");
    }
    md += " verdict | platform RMS (mm) | reduction X / Y / Z | wall (s) |\n|---|";
    md += &"---|".repeat(axes.len() + 4);
    md.push('\n');
    for r in results {
        let _ = write!(md, "| {} |", r.index);
        for a in axes {
            let _ = write!(md, " {} |", axis_value(r, a));
        }
        let (rms, reduction) = match &r.rms {
            Some(rms) => {
                let p = rms.rms.platform;
                let factor = |v: Option<f64>| v.map_or("—".to_string(), |f| format!("{f:.1}"));
                (
                    format!("{:.2} / {:.2} / {:.3}", p[0] * 1e3, p[1] * 1e3, p[2] * 1e3),
                    format!(
                        "{} / {} / {}",
                        factor(rms.reduction[0]),
                        factor(rms.reduction[1]),
                        factor(rms.reduction[2])
                    ),
                )
            }
            None => ("—".to_string(), "—".to_string()),
        };
        let wall = r.wall_s.map_or("—".to_string(), |w| format!("{w:.2}"));
        let _ = writeln!(md, " {} | {rms} | {reduction} | {wall} |", verdict_text(r));
    }
    md
}

/// The groups of a seed sweep: the values of the other axes, with their cases' results.
fn seed_groups<'a>(
    results: &'a [CaseResult],
    axes: &[String],
) -> Vec<(String, Vec<&'a CaseResult>)> {
    let mut groups: Vec<(String, Vec<&CaseResult>)> = Vec::new();
    for r in results {
        let name: Vec<String> = axes
            .iter()
            .filter(|a| *a != "seed")
            .map(|a| format!("{a}={}", axis_value(r, a)))
            .collect();
        let name = if name.is_empty() {
            "all".to_string()
        } else {
            name.join(" ")
        };
        match groups.iter_mut().find(|(n, _)| *n == name) {
            Some((_, members)) => members.push(r),
            None => groups.push((name, vec![r])),
        }
    }
    groups
}

/// Per group and axis, the distribution of the whole-run reduction factor over the bounded cases.
type Distributions = Vec<(String, usize, [Option<Distribution>; 6])>;

fn distributions(results: &[CaseResult], axes: &[String]) -> Distributions {
    seed_groups(results, axes)
        .into_iter()
        .map(|(name, members)| {
            let bounded: Vec<&CaseResult> = members
                .iter()
                .copied()
                .filter(|r| matches!(r.verdict, Some(CaseVerdict::Bounded)))
                .collect();
            let per_axis = std::array::from_fn(|i| {
                let values: Vec<f64> = bounded
                    .iter()
                    .filter_map(|r| r.rms.as_ref()?.reduction[i])
                    .collect();
                Distribution::of(&values)
            });
            (name, members.len(), per_axis)
        })
        .collect()
}

/// The seed section: the distributions and their plot.
fn seed_section(dir: &Path, results: &[CaseResult], axes: &[String]) -> Result<String, SweepError> {
    let groups = distributions(results, axes);
    let mut md = format!(
        "Base RMS over platform RMS per axis, whole \
         run, over the bounded cases of each group: mean ± standard deviation, the 5–95 % range, \
         and where the paper's \"more than {PAPER_REDUCTION}\" lies against that range.\n\n\
         | group | bounded / cases | axis | mean ± std | 5–95 % | the paper's {PAPER_REDUCTION} |\n|---|---|---|---|---|---|\n"
    );
    for (name, cases, per_axis) in &groups {
        let n = per_axis.iter().flatten().map(|d| d.n).max().unwrap_or(0);
        for (i, d) in per_axis.iter().enumerate() {
            if let Some(d) = d {
                let _ = writeln!(
                    md,
                    "| {name} | {n} / {cases} | {} | {:.3} ± {:.3} | {:.3} – {:.3} | {} |",
                    AXES[i],
                    d.mean,
                    d.std,
                    d.p5,
                    d.p95,
                    d.place_of(PAPER_REDUCTION)
                );
            }
        }
    }
    md.push('\n');
    plot_distributions(&dir.join(REDUCTIONS_PLOT), &groups).map_err(|e| SweepError::Io {
        path: dir.join(REDUCTIONS_PLOT),
        source: std::io::Error::other(e.to_string()),
    })?;
    Ok(md)
}

/// Box plots, one panel per axis: per group the 5–95 % box, the median and the mean, on a log
/// scale, with the paper's 15 as a dashed line.
fn plot_distributions(path: &Path, groups: &Distributions) -> Result<(), PlotError> {
    let fail = |e: &dyn std::fmt::Display| PlotError::at(path, e);
    let root = SVGBackend::new(path, (1200, 700)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(&e))?;
    let panels = root.split_evenly((2, 3));
    for (i, panel) in panels.iter().enumerate() {
        let all: Vec<f64> = groups
            .iter()
            .filter_map(|g| g.2[i].as_ref())
            .flat_map(|d| [d.p5, d.p95, d.mean])
            .filter(|v| *v > 0.0)
            .chain([PAPER_REDUCTION])
            .collect();
        let lo = all.iter().cloned().fold(f64::INFINITY, f64::min) / 2.0;
        let hi = all.iter().cloned().fold(0.0, f64::max) * 2.0;
        let mut chart = ChartBuilder::on(panel)
            .caption(format!("reduction {}", AXES[i]), ("sans-serif", 16))
            .margin(10)
            .x_label_area_size(30)
            .y_label_area_size(50)
            .build_cartesian_2d(-0.5..groups.len() as f64 - 0.5, (lo..hi).log_scale())
            .map_err(|e| fail(&e))?;
        chart
            .configure_mesh()
            .x_labels(groups.len().max(1))
            .x_label_formatter(&|x| {
                let k = x.round() as usize;
                groups.get(k).map_or(String::new(), |g| g.0.clone())
            })
            .draw()
            .map_err(|e| fail(&e))?;
        chart
            .draw_series(DashedLineSeries::new(
                [
                    (-0.5, PAPER_REDUCTION),
                    (groups.len() as f64 - 0.5, PAPER_REDUCTION),
                ],
                6,
                4,
                BLACK.stroke_width(1),
            ))
            .map_err(|e| fail(&e))?;
        for (k, (_, _, per_axis)) in groups.iter().enumerate() {
            let Some(d) = &per_axis[i] else { continue };
            let color = line_color(k);
            let x = k as f64;
            chart
                .draw_series([Rectangle::new(
                    [(x - 0.25, d.p5), (x + 0.25, d.p95)],
                    color.stroke_width(2),
                )])
                .map_err(|e| fail(&e))?;
            chart
                .draw_series(LineSeries::new(
                    [(x - 0.25, d.median), (x + 0.25, d.median)],
                    color.stroke_width(2),
                ))
                .map_err(|e| fail(&e))?;
            chart
                .draw_series([Circle::new((x, d.mean), 4, color.filled())])
                .map_err(|e| fail(&e))?;
        }
    }
    root.present().map_err(|e| fail(&e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_distribution_has_its_mean_spread_and_percentiles() {
        let values: Vec<f64> = (1..=21).map(f64::from).collect();
        let d = Distribution::of(&values).expect("values");
        assert_eq!(d.n, 21);
        assert_eq!(d.mean, 11.0);
        assert_eq!(d.median, 11.0);
        assert_eq!(d.p5, 2.0);
        assert_eq!(d.p95, 20.0);
        assert!((d.std - (38.5f64).sqrt()).abs() < 1e-12);
        assert_eq!(d.place_of(15.0), "inside the range");
        assert_eq!(d.place_of(1.0), "below the range");
        assert_eq!(d.place_of(21.0), "above the range");
        assert_eq!(Distribution::of(&[]), None);
    }
}
