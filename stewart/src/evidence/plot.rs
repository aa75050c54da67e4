//! Log–log line plots (work–precision diagrams, cost against size) as SVG, drawn like the run
//! report's plots: plotters' SVG backend, text as `<text>` (no fonts needed where drawn).

use std::path::Path;

use plotters::prelude::*;

use super::EvidenceError;
use crate::plot_style::{draw_legend, legend_line, line_color, PlotError, BOLD_GRID, LIGHT_GRID};

/// One set of log–log axes.
pub struct LogPanel {
    /// Panel title.
    pub title: String,
    /// x axis description.
    pub x_label: String,
    /// y axis description.
    pub y_label: String,
    /// Labelled lines of `(x, y)` points; non-positive values are left out.
    pub lines: Vec<(String, Vec<(f64, f64)>)>,
}

/// The decade range `[10^⌊log min⌋, 10^⌈log max⌉]` of the positive values.
fn decades(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| *v > 0.0 && v.is_finite())
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if !lo.is_finite() {
        return (0.1, 10.0);
    }
    let lo = 10f64.powf(lo.log10().floor());
    let mut hi = 10f64.powf(hi.log10().ceil());
    if hi <= lo {
        hi = lo * 10.0;
    }
    (lo, hi)
}

/// Writes `panels` side by side into the SVG `path`, under `title`.
pub fn log_log(path: &Path, title: &str, panels: &[LogPanel]) -> Result<(), EvidenceError> {
    let fail = |e: &dyn std::fmt::Display| EvidenceError::from(PlotError::at(path, e));
    let width = 720 * panels.len().max(1) as u32;
    let root = SVGBackend::new(path, (width, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(&e))?;
    let root = root
        .titled(title, ("sans-serif", 20))
        .map_err(|e| fail(&e))?;
    let areas = root.split_evenly((1, panels.len().max(1)));
    for (area, panel) in areas.iter().zip(panels) {
        let points = || {
            panel
                .lines
                .iter()
                .flat_map(|(_, p)| p.iter())
                .filter(|(x, y)| *x > 0.0 && *y > 0.0)
        };
        let (x0, x1) = decades(points().map(|p| p.0));
        let (y0, y1) = decades(points().map(|p| p.1));
        let mut chart = ChartBuilder::on(area)
            .caption(&panel.title, ("sans-serif", 16))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
            .map_err(|e| fail(&e))?;
        chart
            .configure_mesh()
            .x_desc(panel.x_label.as_str())
            .y_desc(panel.y_label.as_str())
            .label_style(("sans-serif", 12))
            .axis_desc_style(("sans-serif", 14))
            .x_label_formatter(&|v| format!("{v:.0e}"))
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .light_line_style(LIGHT_GRID)
            .bold_line_style(BOLD_GRID)
            .draw()
            .map_err(|e| fail(&e))?;
        for (k, (label, pts)) in panel.lines.iter().enumerate() {
            // in the order given (a tolerance ladder), not sorted by x: timing noise would zigzag
            let pts: Vec<(f64, f64)> = pts
                .iter()
                .copied()
                .filter(|(x, y)| *x > 0.0 && *y > 0.0)
                .collect();
            let color = line_color(k);
            let style = color.stroke_width(2);
            chart
                .draw_series(LineSeries::new(pts.iter().copied(), style))
                .map_err(|e| fail(&e))?
                .label(label.as_str())
                .legend(legend_line(style));
            chart
                .draw_series(pts.iter().map(|&p| Circle::new(p, 3, color.filled())))
                .map_err(|e| fail(&e))?;
        }
        draw_legend(&mut chart, 12).map_err(|e| fail(&e))?;
    }
    root.present().map_err(|e| fail(&e))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decade_ranges_enclose_the_values() {
        assert_eq!(decades([0.02, 3.0].into_iter()), (0.01, 10.0));
        assert_eq!(decades([0.0, -1.0].into_iter()), (0.1, 10.0));
        let (lo, hi) = decades([1.0].into_iter());
        assert!(lo <= 1.0 && hi > 1.0);
    }
}
