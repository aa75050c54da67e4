//! The report's views of a sweep over numbers: for two numeric axes a heat map, for one axis
//! lines ([`View::of`] chooses).
//!
//! A *numeric axis* is an axis that every case sets to a number, with at least two values, other
//! than the wind's `seed` (a seed sweep gets its distributions instead) and other than an axis
//! whose value another axis with more values determines (a zipped `lag` beside its `period`).
//! The other axes (`run`, `reference`, `servo`, an axis only some cases set) group the cases.
//!
//! - Two or more numeric axes: a heat map ([`HEATMAP_PLOT`]) over the two with the most values,
//!   one panel per combination of the remaining axes' values. A bounded cell is coloured by its
//!   X reduction factor (base over platform RMS, whole run; log scale) and labelled with it; a
//!   diverged cell is grey and labelled with its divergence time.
//! - One numeric axis: lines over it ([`LINES_PLOT`]), one per group: above, the X reduction
//!   factor of the bounded cases (log scale); below, the divergence time of the diverged ones,
//!   bounded cases drawn at the top edge.

use std::collections::BTreeMap;
use std::path::Path;

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use serde_json::Value;

use super::{CaseResult, CaseVerdict};
use crate::plot_style::{line_color, PlotError};

/// The heat map of two numeric axes.
pub const HEATMAP_PLOT: &str = "heatmap.svg";
/// The lines over one numeric axis.
pub const LINES_PLOT: &str = "lines.svg";

/// How a case ended, as a view shows it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Mark {
    /// Bounded, with its X reduction factor (whole run) when it has one.
    Bounded(Option<f64>),
    /// Diverged at this time, s.
    Diverged(f64),
    /// Failed, or no verdict kept.
    Unknown,
}

impl Mark {
    /// The mark of a result.
    pub fn of(r: &CaseResult) -> Mark {
        match (&r.error, &r.verdict) {
            (None, Some(CaseVerdict::Bounded)) => {
                Mark::Bounded(r.rms.as_ref().and_then(|rms| rms.reduction[0]))
            }
            (None, Some(CaseVerdict::Diverged { t, .. })) => Mark::Diverged(*t),
            _ => Mark::Unknown,
        }
    }

    /// The cell's label.
    fn label(self) -> String {
        match self {
            Mark::Bounded(Some(f)) => format!("{f:.3}×"),
            Mark::Bounded(None) => "bounded".to_string(),
            Mark::Diverged(t) => format!("div. {t:.1} s"),
            Mark::Unknown => "failed".to_string(),
        }
    }
}

/// A cell of a heat map: the place of its values on the horizontal and vertical axes, and its
/// mark.
pub type Cell = (usize, usize, Mark);

/// A heat map: the cases by the values of two numeric axes, in panels.
#[derive(Clone, Debug, PartialEq)]
pub struct HeatMap {
    /// The horizontal axis.
    pub x_axis: String,
    /// Its values, ascending.
    pub xs: Vec<f64>,
    /// The vertical axis.
    pub y_axis: String,
    /// Its values, ascending.
    pub ys: Vec<f64>,
    /// One panel per combination of the other axes' values (`all` without others), in case
    /// order: its name and its cells `(x index, y index, mark)`.
    pub panels: Vec<(String, Vec<Cell>)>,
}

/// Lines over one numeric axis.
#[derive(Clone, Debug, PartialEq)]
pub struct Lines {
    /// The horizontal axis.
    pub x_axis: String,
    /// One line per group of the other axes' values, in case order: its name and its points
    /// `(value, mark)`, ascending in value.
    pub lines: Vec<(String, Vec<(f64, Mark)>)>,
}

/// The view of a sweep's results.
#[derive(Clone, Debug, PartialEq)]
pub enum View {
    /// Two or more numeric axes.
    HeatMap(HeatMap),
    /// One numeric axis.
    Lines(Lines),
}

/// The number of axis `name` in `r`, when it sets one.
fn number(r: &CaseResult, name: &str) -> Option<f64> {
    r.overrides.get(name).and_then(Value::as_f64)
}

/// The distinct values of axis `name` over the results that set it.
fn distinct(results: &[CaseResult], name: &str) -> Vec<String> {
    let mut values: Vec<String> = Vec::new();
    for r in results {
        let v = axis_value(r, name);
        if v != "-" && !values.contains(&v) {
            values.push(v);
        }
    }
    values
}

/// Whether the value of axis `a` determines that of axis `b` wherever `b` is set.
fn determines(results: &[CaseResult], a: &str, b: &str) -> bool {
    let mut seen: BTreeMap<String, String> = BTreeMap::new();
    results.iter().filter(|r| axis_value(r, b) != "-").all(|r| {
        let (va, vb) = (axis_value(r, a), axis_value(r, b));
        va != "-" && seen.entry(va).or_insert_with(|| vb.clone()) == &vb
    })
}

/// The axes a view is drawn over: `axes` without those of two or more values that another axis
/// with more values (or as many, and listed earlier) determines (a zipped axis); then the numeric
/// ones (most values first) and the others.
fn view_axes(results: &[CaseResult], axes: &[String]) -> (Vec<String>, Vec<String>) {
    let count: Vec<usize> = axes.iter().map(|a| distinct(results, a).len()).collect();
    let free: Vec<&String> = axes
        .iter()
        .enumerate()
        .filter(|&(j, b)| {
            count[j] < 2
                || !axes.iter().enumerate().any(|(i, a)| {
                    i != j
                        && (count[i] > count[j] || (count[i] == count[j] && i < j))
                        && determines(results, a, b)
                })
        })
        .map(|(_, b)| b)
        .collect();
    let (mut numeric, groups): (Vec<String>, Vec<String>) =
        free.into_iter().cloned().partition(|a| {
            a != "seed"
                && a != "run"
                && results.iter().all(|r| number(r, a).is_some())
                && distinct(results, a).len() >= 2
        });
    numeric.sort_by_key(|a| std::cmp::Reverse(distinct(results, a).len()));
    (numeric, groups)
}

/// The sorted distinct numbers of axis `name`.
fn numbers(results: &[CaseResult], name: &str) -> Vec<f64> {
    let mut values: Vec<f64> = results.iter().filter_map(|r| number(r, name)).collect();
    values.sort_by(f64::total_cmp);
    values.dedup();
    values
}

/// The name of `r`'s group: `name=value` of each of `axes` it sets, or `all`.
fn group_name(r: &CaseResult, axes: &[String]) -> String {
    let parts: Vec<String> = axes
        .iter()
        .map(|a| (a, axis_value(r, a)))
        .filter(|(_, v)| v != "-")
        .map(|(a, v)| format!("{a}={v}"))
        .collect();
    if parts.is_empty() {
        "all".to_string()
    } else {
        parts.join(" ")
    }
}

/// The results grouped by `group_name` over `axes`, groups in case order.
fn groups<'a>(results: &'a [CaseResult], axes: &[String]) -> Vec<(String, Vec<&'a CaseResult>)> {
    let mut groups: Vec<(String, Vec<&CaseResult>)> = Vec::new();
    for r in results {
        let name = group_name(r, axes);
        match groups.iter_mut().find(|(n, _)| *n == name) {
            Some((_, members)) => members.push(r),
            None => groups.push((name, vec![r])),
        }
    }
    groups
}

impl View {
    /// The view of `results` over their `axes` (module documentation), `None` without a numeric
    /// axis.
    pub fn of(results: &[CaseResult], axes: &[String]) -> Option<View> {
        let (numeric, mut others) = view_axes(results, axes);
        match numeric.as_slice() {
            [] => None,
            [x] => {
                let lines = groups(results, &others)
                    .into_iter()
                    .map(|(name, members)| {
                        let mut points: Vec<(f64, Mark)> = members
                            .iter()
                            .filter_map(|r| Some((number(r, x)?, Mark::of(r))))
                            .collect();
                        points.sort_by(|a, b| a.0.total_cmp(&b.0));
                        (name, points)
                    })
                    .collect();
                Some(View::Lines(Lines {
                    x_axis: x.clone(),
                    lines,
                }))
            }
            [x, y, rest @ ..] => {
                others.extend(rest.iter().cloned());
                let (xs, ys) = (numbers(results, x), numbers(results, y));
                let place = |values: &[f64], v: f64| values.iter().position(|&u| u == v);
                let panels = groups(results, &others)
                    .into_iter()
                    .map(|(name, members)| {
                        let cells = members
                            .iter()
                            .filter_map(|r| {
                                let i = place(&xs, number(r, x)?)?;
                                let j = place(&ys, number(r, y)?)?;
                                Some((i, j, Mark::of(r)))
                            })
                            .collect();
                        (name, cells)
                    })
                    .collect();
                Some(View::HeatMap(HeatMap {
                    x_axis: x.clone(),
                    xs,
                    y_axis: y.clone(),
                    ys,
                    panels,
                }))
            }
        }
    }

    /// The file the view is drawn into.
    pub fn file(&self) -> &'static str {
        match self {
            View::HeatMap(_) => HEATMAP_PLOT,
            View::Lines(_) => LINES_PLOT,
        }
    }

    /// Draws the view into `path`.
    pub fn plot(&self, path: &Path) -> Result<(), PlotError> {
        match self {
            View::HeatMap(map) => map.plot(path),
            View::Lines(lines) => lines.plot(path),
        }
    }

    /// A sentence saying what the view shows, for `sweep.md`.
    pub fn describe(&self) -> String {
        match self {
            View::HeatMap(m) => format!(
                "Heat map over {} × {}, one panel per {}: a bounded cell is coloured by its X \
                 reduction factor (base over platform RMS, whole run; log scale, darker is \
                 larger) and labelled with it; a diverged cell is grey, labelled with its \
                 divergence time.",
                m.x_axis,
                m.y_axis,
                if m.panels.len() > 1 {
                    "combination of the other axes"
                } else {
                    "sweep"
                }
            ),
            View::Lines(l) => format!(
                "Lines over {}, one per group of the other axes: above, the X reduction factor \
                 (base over platform RMS, whole run) of the bounded cases; below, the divergence \
                 time of the diverged ones (crosses; bounded cases as dots at the top edge).",
                l.x_axis
            ),
        }
    }
}

/// A value of an axis as a tick label.
fn tick(v: f64) -> String {
    format!("{v}")
}

/// The colour of a reduction factor between `lo` and `hi` on a log scale: light yellow to dark
/// blue.
fn reduction_color(f: f64, lo: f64, hi: f64) -> RGBColor {
    let s = if hi > lo {
        ((f.ln() - lo.ln()) / (hi.ln() - lo.ln())).clamp(0.0, 1.0)
    } else {
        0.5
    };
    let stops = [
        (255.0, 247.0, 188.0),
        (65.0, 182.0, 196.0),
        (8.0, 29.0, 88.0),
    ];
    let (a, b, u) = if s < 0.5 {
        (stops[0], stops[1], s * 2.0)
    } else {
        (stops[1], stops[2], s * 2.0 - 1.0)
    };
    let mix = |p: f64, q: f64| (p + (q - p) * u).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Grey of a diverged cell.
const DIVERGED: RGBColor = RGBColor(150, 150, 150);

impl HeatMap {
    /// The smallest and largest reduction factor of the bounded cells.
    fn range(&self) -> (f64, f64) {
        let values =
            self.panels
                .iter()
                .flat_map(|(_, cells)| cells)
                .filter_map(|(_, _, m)| match m {
                    Mark::Bounded(Some(f)) if *f > 0.0 => Some(*f),
                    _ => None,
                });
        values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), f| {
            (lo.min(f), hi.max(f))
        })
    }

    fn plot(&self, path: &Path) -> Result<(), PlotError> {
        let fail = |e: &dyn std::fmt::Display| PlotError::at(path, e);
        let n = self.panels.len().max(1);
        let columns = n.min(3);
        let rows = n.div_ceil(columns);
        let cell_w = (150 - 10 * self.xs.len().min(10) as u32).max(70);
        let width = (columns as u32 * (self.xs.len() as u32 * cell_w + 110)).max(600);
        let height = 60 + rows as u32 * (self.ys.len() as u32 * 50 + 110);
        let root = SVGBackend::new(path, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(&e))?;
        let (lo, hi) = self.range();
        let (title, body) = root.split_vertically(60);
        title
            .titled(
                &format!(
                    "X reduction (base / platform RMS) over {} × {}; light {} … dark {}; grey: \
                     diverged",
                    self.x_axis,
                    self.y_axis,
                    Mark::Bounded(Some(lo)).label(),
                    Mark::Bounded(Some(hi)).label()
                ),
                ("sans-serif", 16),
            )
            .map_err(|e| fail(&e))?;
        let centred = TextStyle::from(("sans-serif", 12).into_font())
            .pos(Pos::new(HPos::Center, VPos::Center));
        for (panel, (name, cells)) in body.split_evenly((rows, columns)).iter().zip(&self.panels) {
            let (nx, ny) = (self.xs.len(), self.ys.len());
            let mut chart = ChartBuilder::on(panel)
                .caption(name, ("sans-serif", 14))
                .margin(10)
                .x_label_area_size(40)
                .y_label_area_size(60)
                .build_cartesian_2d(0.0..nx as f64, 0.0..ny as f64)
                .map_err(|e| fail(&e))?;
            let xs = &self.xs;
            let ys = &self.ys;
            chart
                .configure_mesh()
                .disable_mesh()
                .x_labels(nx * 2 + 1)
                .y_labels(ny * 2 + 1)
                .x_label_formatter(&|v| label_at(xs, *v))
                .y_label_formatter(&|v| label_at(ys, *v))
                .x_desc(self.x_axis.as_str())
                .y_desc(self.y_axis.as_str())
                .draw()
                .map_err(|e| fail(&e))?;
            for &(i, j, mark) in cells {
                let (x, y) = (i as f64, j as f64);
                let fill = match mark {
                    Mark::Bounded(Some(f)) => reduction_color(f, lo, hi),
                    Mark::Bounded(None) => RGBColor(230, 230, 230),
                    Mark::Diverged(_) => DIVERGED,
                    Mark::Unknown => WHITE,
                };
                chart
                    .draw_series([
                        Rectangle::new([(x, y), (x + 1.0, y + 1.0)], fill.filled()),
                        Rectangle::new([(x, y), (x + 1.0, y + 1.0)], WHITE.stroke_width(2)),
                    ])
                    .map_err(|e| fail(&e))?;
                let dark =
                    matches!(mark, Mark::Bounded(Some(f)) if reduction_color(f, lo, hi).1 < 150);
                let style = if dark {
                    centred.color(&WHITE)
                } else {
                    centred.color(&BLACK)
                };
                chart
                    .draw_series([Text::new(mark.label(), (x + 0.5, y + 0.5), style)])
                    .map_err(|e| fail(&e))?;
            }
        }
        root.present().map_err(|e| fail(&e))
    }
}

/// The tick label at `v` of an axis of cells: the value at a cell's centre, nothing between.
fn label_at(values: &[f64], v: f64) -> String {
    let k = v - 0.5;
    if (k - k.round()).abs() < 1e-6 && k >= 0.0 {
        values
            .get(k.round() as usize)
            .map_or(String::new(), |&u| tick(u))
    } else {
        String::new()
    }
}

impl Lines {
    fn plot(&self, path: &Path) -> Result<(), PlotError> {
        let fail = |e: &dyn std::fmt::Display| PlotError::at(path, e);
        let root = SVGBackend::new(path, (1000, 800)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(&e))?;
        let (upper, lower) = root.split_vertically(450);
        let points = || self.lines.iter().flat_map(|(_, p)| p);
        let (x_lo, x_hi) = points().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p.0), hi.max(p.0))
        });
        let pad = (x_hi - x_lo).max(1e-12) * 0.05;
        let x_range = (x_lo - pad)..(x_hi + pad);
        let reductions: Vec<f64> = points()
            .filter_map(|(_, m)| match m {
                Mark::Bounded(Some(f)) if *f > 0.0 => Some(*f),
                _ => None,
            })
            .collect();
        let r_lo = reductions.iter().cloned().fold(f64::INFINITY, f64::min);
        let r_hi = reductions.iter().cloned().fold(0.0, f64::max);
        let (r_lo, r_hi) = if reductions.is_empty() {
            (1.0, 10.0)
        } else {
            (r_lo / 1.5, r_hi * 1.5)
        };
        let mut top = ChartBuilder::on(&upper)
            .caption(
                format!(
                    "X reduction (base / platform RMS, whole run) of the bounded cases over {}",
                    self.x_axis
                ),
                ("sans-serif", 16),
            )
            .margin(12)
            .x_label_area_size(35)
            .y_label_area_size(60)
            .build_cartesian_2d(x_range.clone(), (r_lo..r_hi).log_scale())
            .map_err(|e| fail(&e))?;
        top.configure_mesh()
            .x_desc(self.x_axis.as_str())
            .y_desc("X reduction")
            .draw()
            .map_err(|e| fail(&e))?;
        let t_hi = points()
            .filter_map(|(_, m)| match m {
                Mark::Diverged(t) => Some(*t),
                _ => None,
            })
            .fold(1.0, f64::max)
            * 1.15;
        let mut bottom = ChartBuilder::on(&lower)
            .caption(
                "divergence time of the diverged cases (×); bounded cases (●) at the top edge",
                ("sans-serif", 16),
            )
            .margin(12)
            .x_label_area_size(35)
            .y_label_area_size(60)
            .build_cartesian_2d(x_range, 0.0..t_hi)
            .map_err(|e| fail(&e))?;
        bottom
            .configure_mesh()
            .x_desc(self.x_axis.as_str())
            .y_desc("diverged at (s)")
            .draw()
            .map_err(|e| fail(&e))?;
        for (k, (name, line)) in self.lines.iter().enumerate() {
            let color = line_color(k);
            let bounded: Vec<(f64, f64)> = line
                .iter()
                .filter_map(|&(x, m)| match m {
                    Mark::Bounded(Some(f)) if f > 0.0 => Some((x, f)),
                    _ => None,
                })
                .collect();
            top.draw_series(LineSeries::new(bounded.clone(), color.stroke_width(2)))
                .map_err(|e| fail(&e))?
                .label(name.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
            top.draw_series(bounded.iter().map(|&p| Circle::new(p, 4, color.filled())))
                .map_err(|e| fail(&e))?;
            let times: Vec<(f64, f64)> = line
                .iter()
                .filter_map(|&(x, m)| match m {
                    Mark::Diverged(t) => Some((x, t)),
                    Mark::Bounded(_) => Some((x, t_hi)),
                    Mark::Unknown => None,
                })
                .collect();
            bottom
                .draw_series(LineSeries::new(
                    times.clone(),
                    color.mix(0.6).stroke_width(1),
                ))
                .map_err(|e| fail(&e))?;
            bottom
                .draw_series(line.iter().filter_map(|&(x, m)| match m {
                    Mark::Diverged(t) => Some(Cross::new((x, t), 5, color.stroke_width(2))),
                    _ => None,
                }))
                .map_err(|e| fail(&e))?;
            bottom
                .draw_series(line.iter().filter_map(|&(x, m)| match m {
                    Mark::Bounded(_) => Some(Circle::new((x, t_hi), 4, color.filled())),
                    _ => None,
                }))
                .map_err(|e| fail(&e))?;
        }
        top.configure_series_labels()
            .position(SeriesLabelPosition::LowerLeft)
            .background_style(crate::plot_style::legend_background())
            .border_style(crate::plot_style::LEGEND_BORDER)
            .draw()
            .map_err(|e| fail(&e))?;
        root.present().map_err(|e| fail(&e))
    }
}

/// The axes of the results: `run` and the overrides whose values differ between cases.
pub(super) fn axes(results: &[CaseResult]) -> Vec<String> {
    let mut values: BTreeMap<String, Vec<String>> = BTreeMap::new();
    for r in results {
        let mut push = |name: &str, value: String| {
            let v = values.entry(name.to_string()).or_default();
            if !v.contains(&value) {
                v.push(value);
            }
        };
        push("run", r.run.clone());
        for (name, value) in &r.overrides {
            push(name, value.to_string());
        }
    }
    values
        .into_iter()
        .filter(|(name, v)| {
            v.len() > 1
                || results
                    .iter()
                    .any(|r| name != "run" && !r.overrides.contains_key(name))
        })
        .map(|(name, _)| name)
        .collect()
}

/// The value of axis `name` in a result, as text (`-`: the base run's).
pub(super) fn axis_value(r: &CaseResult, name: &str) -> String {
    if name == "run" {
        return r.run.clone();
    }
    match r.overrides.get(name) {
        Some(Value::String(s)) => s.clone(),
        Some(v) => v.to_string(),
        None => "-".to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::RmsTable;
    use crate::sweep::{CaseStatus, RmsResults};
    use model_spec::sweep::Sweep;

    /// The results of `sweep`'s cases: case `k` bounded with X reduction `10 + k`, or diverged at
    /// `diverged(k)`.
    fn results(sweep: &Sweep, diverged: impl Fn(usize) -> Option<f64>) -> Vec<CaseResult> {
        sweep
            .cases
            .iter()
            .map(|case| {
                let mut r = CaseResult::failed(sweep, case, String::new());
                r.status = CaseStatus::Done;
                r.error = None;
                let x = 0.2 / (10.0 + case.index as f64);
                let table = RmsTable {
                    base: [0.2; 6],
                    platform: [x, 0.02, 0.001, 0.01, 0.01, 0.01],
                };
                r.rms = Some(RmsResults {
                    rms: table,
                    rms_after: None,
                    reduction: table.reduction(),
                    reduction_after: None,
                });
                r.verdict = Some(match diverged(case.index) {
                    None => CaseVerdict::Bounded,
                    Some(t) => CaseVerdict::Diverged {
                        t,
                        reason: "leg3 left the stroke".to_string(),
                        frequency_hz: None,
                    },
                });
                r
            })
            .collect()
    }

    fn sweep(text: &str) -> Sweep {
        Sweep::from_toml_str(text, Path::new("s.toml")).expect("a sweep")
    }

    #[test]
    fn three_numeric_axes_give_a_heat_map_of_the_two_longest_in_panels_of_the_third() {
        let sweep = sweep(
            r#"
scene = "fast-cabin"
run = "wind"
[[cases]]
kp = [1e5, 2e5, 4e5]
kv = [12250, 24500]
period = [0.02, 0.05]
"#,
        );
        // cases: period slowest, then kp, then kv; case 9 (period 0.05, kp 2e5, kv 24500) diverges
        let results = results(&sweep, |k| (k == 9).then_some(57.04));
        let view = View::of(&results, &axes(&results)).expect("a view");
        let View::HeatMap(map) = &view else {
            panic!("{view:?}")
        };
        assert_eq!((map.x_axis.as_str(), map.y_axis.as_str()), ("kp", "kv"));
        assert_eq!(map.xs, [1e5, 2e5, 4e5]);
        assert_eq!(map.ys, [12250.0, 24500.0]);
        let names: Vec<&str> = map.panels.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(names, ["period=0.02", "period=0.05"]);
        let second = &map.panels[1].1;
        assert_eq!(second.len(), 6);
        assert_eq!(second[3], (1, 1, Mark::Diverged(57.04)));
        assert_eq!((second[0].0, second[0].1), (0, 0));
        assert!(matches!(second[0].2, Mark::Bounded(Some(f)) if (f - 16.0).abs() < 1e-9));

        let dir = std::env::temp_dir().join(format!("stewart-heatmap-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("a folder");
        let path = dir.join(view.file());
        view.plot(&path).expect("drawn");
        let svg = std::fs::read_to_string(&path).expect("written");
        assert!(svg.contains("div. 57.0 s"), "no divergence label");
        assert!(
            svg.contains("10.000×") && svg.contains("21.000×"),
            "no reduction labels"
        );
        let grey = format!(
            "fill=\"#{:02X}{:02X}{:02X}\"",
            DIVERGED.0, DIVERGED.1, DIVERGED.2
        );
        assert_eq!(svg.matches(&grey).count(), 1, "one grey cell");
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn one_numeric_axis_gives_lines_per_group_without_the_zipped_axis() {
        let sweep = sweep(
            r#"
scene = "fast-cabin"
run = "wind"
[[cases]]
reference = ["extrapolate", "hold"]
period = [0.01, 0.02, 0.1]
lag = [0.01, 0.02, 0.02]
zip = ["period", "lag"]
[[cases]]
period = [0.1, 0.02]
measurement_noise = 0.001
"#,
        );
        // cases: period slowest, then reference; the hold case at 0.1 s (5) diverges
        let results = results(&sweep, |k| (k == 5).then_some(20.9));
        let view = View::of(&results, &axes(&results)).expect("a view");
        let View::Lines(lines) = &view else {
            panic!("{view:?}")
        };
        assert_eq!(lines.x_axis, "period");
        let names: Vec<&str> = lines.lines.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(
            names,
            [
                "reference=extrapolate",
                "reference=hold",
                "measurement_noise=0.001"
            ]
        );
        let hold = &lines.lines[1].1;
        assert_eq!(
            hold.iter().map(|p| p.0).collect::<Vec<_>>(),
            [0.01, 0.02, 0.1]
        );
        assert_eq!(hold[2].1, Mark::Diverged(20.9));
        assert_eq!(
            lines.lines[2].1.iter().map(|p| p.0).collect::<Vec<_>>(),
            [0.02, 0.1]
        );

        let dir = std::env::temp_dir().join(format!("stewart-lines-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("a folder");
        let path = dir.join(view.file());
        view.plot(&path).expect("drawn");
        let svg = std::fs::read_to_string(&path).expect("written");
        for name in names {
            assert!(svg.contains(name), "no legend entry {name}");
        }
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn a_seed_axis_alone_gives_no_view() {
        let sweep = sweep(
            r#"
scene = "fast-cabin"
run = "wind-fast"
[[cases]]
seed = { from = 1, to = 4 }
"#,
        );
        let results = results(&sweep, |_| None);
        assert_eq!(View::of(&results, &axes(&results)), None);
    }
}
