//! The look every SVG plot shares (the run report's, work–precision, scaling, the study's): one
//! palette, one grid, one legend frame, so that a change of style is made once; and the one
//! error a drawing fails with ([`PlotError`]).

use std::path::{Path, PathBuf};

use plotters::chart::{ChartContext, SeriesLabelPosition};
use plotters::coord::CoordTranslate;
use plotters::drawing::DrawingAreaErrorKind;
use plotters::element::PathElement;
use plotters::prelude::DrawingBackend;
use plotters::style::{Color, RGBAColor, RGBColor, ShapeStyle, WHITE};

/// A plot could not be drawn.
#[derive(Debug, thiserror::Error)]
#[error("{}: drawing the plot: {message}", path.display())]
pub struct PlotError {
    /// The SVG file.
    pub path: PathBuf,
    /// What the drawing backend reported.
    pub message: String,
}

impl PlotError {
    /// The failure `error` of the drawing backend on the plot `path`.
    pub fn at(path: &Path, error: impl std::fmt::Display) -> Self {
        PlotError {
            path: path.to_path_buf(),
            message: error.to_string(),
        }
    }
}

/// Line colours in order: the usual ten-colour cycle, minus grey.
pub const PALETTE: [RGBColor; 9] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// The `k`-th line's colour (the palette repeats).
pub fn line_color(k: usize) -> RGBColor {
    PALETTE[k % PALETTE.len()]
}

/// Minor grid lines.
pub const LIGHT_GRID: RGBColor = RGBColor(240, 240, 240);

/// Major grid lines.
pub const BOLD_GRID: RGBColor = RGBColor(215, 215, 215);

/// The legend's frame.
pub const LEGEND_BORDER: RGBColor = RGBColor(160, 160, 160);

/// The legend's background: white, a little see-through so that lines under it still show.
pub fn legend_background() -> RGBAColor {
    WHITE.mix(0.85)
}

/// Draws the legend of `chart`'s labelled series in the shared frame, at its upper right, in
/// `font_size` px.
pub fn draw_legend<'a, DB, CT>(
    chart: &mut ChartContext<'a, DB, CT>,
    font_size: u32,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>>
where
    DB: DrawingBackend + 'a,
    CT: CoordTranslate,
{
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .label_font(("sans-serif", font_size))
        .background_style(legend_background())
        .border_style(LEGEND_BORDER)
        .draw()
}

/// The legend's sample of a line drawn in `style`: a short stroke at the legend's anchor.
pub fn legend_line(style: ShapeStyle) -> impl Fn((i32, i32)) -> PathElement<(i32, i32)> {
    move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], style)
}
