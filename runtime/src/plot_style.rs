//! The look every SVG plot shares (the run report's, work–precision, scaling, the study's): one
//! palette, one grid, one legend frame, so that a change of style is made once.

use plotters::style::{Color, RGBAColor, RGBColor, WHITE};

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
