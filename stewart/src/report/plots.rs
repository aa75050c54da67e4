//! SVG plots of a run, after the seed paper's figures: the wind sample (Fig. 8), base and platform
//! against time (Fig. 9; step responses for step runs, Figs. 12–13), actuator forces (Fig. 10; one
//! leg's for step runs, Fig. 14), one leg's elongation velocity (Fig. 11) and the leg lengths against
//! the stroke.
//!
//! Drawn with `plotters`' SVG backend without its `ttf` feature: text goes into the SVG as `<text>`
//! elements in the generic `sans-serif` family, laid out with a width estimate, so drawing needs no
//! fonts on the machine; the viewer renders the text with whatever sans-serif font it has.

use std::path::Path;

use plotters::prelude::*;

use crate::plot_style::{
    draw_legend, legend_line, line_color, PlotError, BOLD_GRID, LIGHT_GRID, PALETTE,
};

use super::stats::{deviations, IdealPose, AXES, AXIS_UNITS};
use super::trajectory::Trajectory;
use super::{ReportError, ReportOptions, RunReport};

/// One line of a panel.
pub(super) struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    pub color: RGBColor,
    /// Dashed: a limit or a target rather than a response.
    pub dashed: bool,
}

/// One set of axes, with time along x.
pub(super) struct Panel {
    pub title: String,
    pub y_label: String,
    pub series: Vec<Series>,
}

/// One SVG file.
pub(super) struct Figure {
    pub file: &'static str,
    pub title: String,
    /// Panels per row (panels fill the rows in order).
    pub columns: usize,
    pub panels: Vec<Panel>,
}

const BASE_COLOR: RGBColor = PALETTE[0];
const PLATFORM_COLOR: RGBColor = PALETTE[3];
const LIMIT_COLOR: RGBColor = RGBColor(0, 0, 0);
const TARGET_COLOR: RGBColor = RGBColor(110, 110, 110);

/// Above this many samples a line is thinned to the minimum and maximum of each of
/// `BUCKETS` time buckets (keeps the SVGs small, the envelope exact).
const MAX_POINTS: usize = 4000;
const BUCKETS: usize = 1500;

/// Pixels: width of a panel, height of a panel row (of the only row), height of the figure title.
const PANEL_WIDTH: u32 = 1000;
const ROW_HEIGHT: u32 = 280;
const SINGLE_ROW_HEIGHT: u32 = 420;
const TITLE_HEIGHT: u32 = 40;

/// Writes the plots of `report` into `dir`; returns their file names in the order written.
pub fn write_plots(
    dir: &Path,
    trajectory: &Trajectory,
    report: &RunReport,
    options: &ReportOptions,
) -> Result<Vec<String>, ReportError> {
    let figures = figures(trajectory, report, options)?;
    let mut files = Vec::with_capacity(figures.len());
    for figure in &figures {
        draw(&dir.join(figure.file), figure)?;
        files.push(figure.file.to_string());
    }
    Ok(files)
}

fn figures(
    trajectory: &Trajectory,
    report: &RunReport,
    options: &ReportOptions,
) -> Result<Vec<Figure>, ReportError> {
    let t = trajectory.time();
    let line = |label: String, values: &[f64], scale: f64, color: RGBColor| Series {
        label,
        points: thin(t, values, scale),
        color,
        dashed: false,
    };
    let level = |label: String, value: f64, color: RGBColor| Series {
        label,
        points: vec![(t[0], value), (t[t.len() - 1], value)],
        color,
        dashed: true,
    };
    let mut figures = Vec::new();

    if let Some(wind) = trajectory.wind() {
        let panels = ["X", "Y", "Z"]
            .iter()
            .zip(wind)
            .map(|(axis, values)| Panel {
                title: format!("wind force, {axis} component"),
                y_label: format!("F{} (kN)", axis.to_lowercase()),
                series: vec![line(format!("wind {axis}"), values, 1e-3, BASE_COLOR)],
            })
            .collect();
        figures.push(Figure {
            file: "wind.svg",
            title: "Fig. 8: wind load on the base".to_string(),
            columns: 1,
            panels,
        });
    }

    // displacements from the initial pose (the ideal one for the base; for a step run the
    // platform's target is drawn dashed)
    let base = options.base_poses(trajectory)?;
    let platform = trajectory.poses(&options.platform)?;
    let base_motion = deviations(&base, &IdealPose::of(&base[0]));
    let platform_motion = deviations(&platform, &IdealPose::of(&platform[0]));
    let target = deviations(
        &[report.ideal.platform.body_pose()],
        &IdealPose::of(&platform[0]),
    );
    let motion_panel = |axis: usize| {
        let mut series = vec![
            line(
                options.base_name().to_string(),
                &base_motion[axis],
                1.0,
                BASE_COLOR,
            ),
            line(
                options.platform.clone(),
                &platform_motion[axis],
                1.0,
                PLATFORM_COLOR,
            ),
        ];
        if report.step {
            series.push(level(
                format!("{} target", options.platform),
                target[axis][0],
                TARGET_COLOR,
            ));
        }
        Panel {
            title: format!("{} displacement", AXES[axis]),
            y_label: format!("{} ({})", AXES[axis], AXIS_UNITS[axis]),
            series,
        }
    };
    if report.step {
        figures.push(Figure {
            file: "step-response.svg",
            title: "Figs. 12–13: step response of both platforms (from the initial pose)"
                .to_string(),
            columns: 2,
            // rows: X θx, Y θy, Z θz
            panels: [0, 3, 1, 4, 2, 5].into_iter().map(motion_panel).collect(),
        });
    } else {
        figures.push(Figure {
            file: "motion.svg",
            title: "Fig. 9: base and platform (from the initial pose)".to_string(),
            columns: 1,
            panels: [0, 2, 3].into_iter().map(motion_panel).collect(),
        });
    }

    let legs = trajectory.legs();
    if legs.is_empty() {
        return Ok(figures);
    }
    let typical = match &options.typical_leg {
        Some(leg) if !legs.contains(leg) => {
            return Err(ReportError::Trajectory {
                file: trajectory.source().to_string(),
                message: format!("no leg {leg:?} (legs: {})", legs.join(", ")),
            })
        }
        Some(leg) => leg.clone(),
        None => legs[0].clone(),
    };
    let leg_lines = |signal: &str, scale: f64| -> Result<Vec<Series>, ReportError> {
        legs.iter()
            .enumerate()
            .map(|(i, leg)| {
                let values = trajectory.require(&format!("{leg}.{signal}"))?;
                Ok(line(leg.clone(), values, scale, line_color(i)))
            })
            .collect()
    };
    figures.push(Figure {
        file: "leg-forces.svg",
        title: "Fig. 10: actuator forces (positive lengthens the leg)".to_string(),
        columns: 1,
        panels: vec![Panel {
            title: "actuator force".to_string(),
            y_label: "force (kN)".to_string(),
            series: leg_lines("force", 1e-3)?,
        }],
    });
    if report.step {
        let force = trajectory.require(&format!("{typical}.force"))?;
        figures.push(Figure {
            file: "leg-force.svg",
            title: format!("Fig. 14: actuator force of {typical} in the step response"),
            columns: 1,
            panels: vec![Panel {
                title: format!("{typical} force"),
                y_label: "force (kN)".to_string(),
                series: vec![line(typical.clone(), force, 1e-3, BASE_COLOR)],
            }],
        });
    }
    let limit = options.limits.sliding_velocity;
    let rate = trajectory.require(&format!("{typical}.rate"))?;
    figures.push(Figure {
        file: "leg-rate.svg",
        title: format!("Fig. 11: elongation velocity of {typical}"),
        columns: 1,
        panels: vec![Panel {
            title: format!("{typical} length rate"),
            y_label: "rate (m/s)".to_string(),
            series: vec![
                line(typical.clone(), rate, 1.0, BASE_COLOR),
                level(format!("±{limit} m/s (paper)"), limit, LIMIT_COLOR),
                level(String::new(), -limit, LIMIT_COLOR),
            ],
        }],
    });
    let [short, long] = options.limits.stroke;
    let mut lengths = leg_lines("length", 1.0)?;
    lengths.push(level(
        format!("stroke {short}–{long} m"),
        short,
        LIMIT_COLOR,
    ));
    lengths.push(level(String::new(), long, LIMIT_COLOR));
    figures.push(Figure {
        file: "leg-lengths.svg",
        title: "Leg lengths against the stroke".to_string(),
        columns: 1,
        panels: vec![Panel {
            title: "leg length".to_string(),
            y_label: "length (m)".to_string(),
            series: lengths,
        }],
    });
    Ok(figures)
}

/// `(t, scale · v)` points; past [`MAX_POINTS`] samples only each bucket's minimum and maximum, in
/// time order.
pub(super) fn thin(t: &[f64], values: &[f64], scale: f64) -> Vec<(f64, f64)> {
    let point = |k: usize| (t[k], scale * values[k]);
    if values.len() <= MAX_POINTS {
        return (0..values.len()).map(point).collect();
    }
    let size = values.len().div_ceil(BUCKETS);
    let mut points = Vec::with_capacity(2 * BUCKETS + 1);
    for start in (0..values.len()).step_by(size) {
        let bucket = start..(start + size).min(values.len());
        let by_value = |a: &usize, b: &usize| values[*a].total_cmp(&values[*b]);
        let lo = bucket.clone().min_by(by_value).unwrap_or(start);
        let hi = bucket.clone().max_by(by_value).unwrap_or(start);
        points.push(point(lo.min(hi)));
        if lo != hi {
            points.push(point(lo.max(hi)));
        }
    }
    points.push(point(values.len() - 1));
    points
}

/// Axis range of `values` with a 5 % margin; a small band around a constant.
fn padded_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    if !lo.is_finite() || !hi.is_finite() {
        return (-1.0, 1.0);
    }
    let span = hi - lo;
    let pad = if span > 1e-9 * hi.abs().max(lo.abs()).max(1e-3) {
        0.05 * span
    } else {
        // a constant (rounding noise included): a band of ±5 % around it, at least ±0.001
        0.05 * lo.abs().max(0.02)
    };
    (lo - pad, hi + pad)
}

/// Tick labels with enough decimals for a range of `span`, trailing zeros dropped; scientific
/// notation for spans below 1e-4.
fn tick_label(value: f64, span: f64) -> String {
    let decimals = (2.0 - (span / 5.0).log10()).ceil().max(0.0) as usize;
    if decimals > 6 {
        let text = format!("{value:.2e}");
        return if value.abs() < 1e-6 * span {
            "0".to_string()
        } else {
            text
        };
    }
    let text = format!("{value:.decimals$}");
    let text = if text.contains('.') {
        text.trim_end_matches('0').trim_end_matches('.')
    } else {
        &text
    };
    if text == "-0" {
        "0".to_string()
    } else {
        text.to_string()
    }
}

pub(super) fn draw(path: &Path, figure: &Figure) -> Result<(), ReportError> {
    let fail = |e: &dyn std::fmt::Display| ReportError::from(PlotError::at(path, e));
    let rows = figure.panels.len().div_ceil(figure.columns);
    let size = (
        PANEL_WIDTH * figure.columns as u32,
        if rows == 1 {
            SINGLE_ROW_HEIGHT
        } else {
            ROW_HEIGHT * rows as u32
        } + TITLE_HEIGHT,
    );
    let root = SVGBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(&e))?;
    let root = root
        .titled(&figure.title, ("sans-serif", 22))
        .map_err(|e| fail(&e))?;
    let areas = root.split_evenly((rows, figure.columns));
    for (area, panel) in areas.iter().zip(&figure.panels) {
        let all = || panel.series.iter().flat_map(|s| s.points.iter());
        let (x0, x1) = padded_range(all().map(|p| p.0));
        let (y0, y1) = padded_range(all().map(|p| p.1));
        let mut chart = ChartBuilder::on(area)
            .caption(&panel.title, ("sans-serif", 16))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(80)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| fail(&e))?;
        let y_span = y1 - y0;
        let x_span = x1 - x0;
        chart
            .configure_mesh()
            .x_desc("t (s)")
            .y_desc(panel.y_label.as_str())
            .label_style(("sans-serif", 13))
            .axis_desc_style(("sans-serif", 15))
            .x_label_formatter(&|v| tick_label(*v, x_span))
            .y_label_formatter(&|v| tick_label(*v, y_span))
            .light_line_style(LIGHT_GRID)
            .bold_line_style(BOLD_GRID)
            .draw()
            .map_err(|e| fail(&e))?;
        for series in &panel.series {
            let style = series.color.stroke_width(if series.dashed { 1 } else { 2 });
            let drawn = if series.dashed {
                chart.draw_series(DashedLineSeries::new(
                    series.points.iter().copied(),
                    8,
                    5,
                    style,
                ))
            } else {
                chart.draw_series(LineSeries::new(series.points.iter().copied(), style))
            }
            .map_err(|e| fail(&e))?;
            if !series.label.is_empty() {
                drawn
                    .label(series.label.as_str())
                    .legend(legend_line(style));
            }
        }
        draw_legend(&mut chart, 13).map_err(|e| fail(&e))?;
    }
    root.present().map_err(|e| fail(&e))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thinning_keeps_the_envelope_and_the_ends() {
        let n = 10_001;
        let t: Vec<f64> = (0..n).map(|k| k as f64 * 0.02).collect();
        let v: Vec<f64> = t.iter().map(|t| (3.0 * t).sin() + 0.001 * t).collect();
        let points = thin(&t, &v, 2.0);
        assert!(points.len() <= 2 * BUCKETS + 1, "{}", points.len());
        let max = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let min = v.iter().copied().fold(f64::INFINITY, f64::min);
        let pmax = points.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
        let pmin = points.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
        assert_eq!((pmax, pmin), (2.0 * max, 2.0 * min));
        assert_eq!(points[0].0, 0.0);
        assert_eq!(points[points.len() - 1], (t[n - 1], 2.0 * v[n - 1]));
        assert!(points.windows(2).all(|w| w[0].0 <= w[1].0), "time order");
    }

    #[test]
    fn ranges_pad_and_never_collapse() {
        assert_eq!(padded_range([0.0, 10.0].into_iter()), (-0.5, 10.5));
        let (lo, hi) = padded_range([7.8, 7.8].into_iter());
        assert!(lo < 7.8 && hi > 7.8);
        let (lo, hi) = padded_range([0.0, 1e-16].into_iter());
        assert!(lo <= -1e-3 && hi >= 1e-3, "{lo} {hi}");
        assert_eq!(tick_label(0.25, 1.2), "0.25");
        assert_eq!(tick_label(0.8, 0.9), "0.8");
        assert_eq!(tick_label(-1e-17, 0.9), "0");
        assert_eq!(tick_label(15000.0, 4000.0), "15000");
        assert_eq!(tick_label(0.0035, 0.01), "0.0035");
        assert_eq!(tick_label(2.5e-6, 1e-5), "2.50e-6");
        assert_eq!(tick_label(1e-22, 1e-5), "0");
    }
}
