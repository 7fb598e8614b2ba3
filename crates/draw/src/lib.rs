//! The look every figure of the fleet shares (SVG through plotters): the
//! canvas and chart layout, fonts, the series colours, legends. The
//! figures themselves belong to the commands that draw them (a run's to
//! `fleet plot`, the suite's to `fleet suite`, the soak's to `fleet soak`).

use anyhow::Result;
use plotters::coord::ranged1d::AsRangedCoord;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// Figure width in pixels.
pub const WIDTH: u32 = 900;
/// Space around a chart, pixels.
pub const MARGIN: u32 = 15;
/// Room for the last x tick label, which is centred on the axis' end.
pub const RIGHT_MARGIN: u32 = 35;
/// Height of the x axis' labels and description, pixels.
pub const X_LABEL_AREA: u32 = 50;
/// Width of the y axis' labels and description, pixels.
pub const Y_LABEL_AREA: u32 = 70;
/// Font sizes of a figure's title and of its axis labels, pixels.
pub const TITLE_FONT: u32 = 22;
pub const LABEL_FONT: u32 = 16;

/// Distinct colours on white. Grey is left out (it is the obstacles'
/// colour) and so are pale tints that vanish on white.
const PALETTE: [RGBColor; 20] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
    RGBColor(0, 0, 117),
    RGBColor(128, 0, 0),
    RGBColor(70, 153, 144),
    RGBColor(240, 50, 230),
    RGBColor(0, 100, 0),
    RGBColor(184, 134, 11),
    RGBColor(75, 0, 130),
    RGBColor(106, 90, 205),
    RGBColor(210, 105, 30),
    RGBColor(0, 0, 0),
    RGBColor(154, 205, 50),
];

/// The `i`th series' colour (robot `i`'s, the same in every figure). Past the fixed palette,
/// hues step by the golden angle so neighbours stay apart for any count.
pub fn colour(i: usize) -> RGBColor {
    if let Some(c) = PALETTE.get(i) {
        return *c;
    }
    let hue = ((i - PALETTE.len()) as f64 * 0.381_966).fract();
    let lightness = if i.is_multiple_of(2) { 0.35 } else { 0.5 };
    let (r, g, b) = HSLColor(hue, 0.8, lightness).rgb();
    RGBColor(r, g, b)
}

/// A figure's title.
pub fn title_style() -> TextStyle<'static> {
    ("sans-serif", TITLE_FONT).into_font().into()
}

/// A chart drawn into an SVG file.
pub type SvgChart<'a, 'b, X, Y> = ChartContext<'a, SVGBackend<'b>, Cartesian2d<X, Y>>;

/// The standard chart layout on an area that already has its title.
pub fn chart_on<'a, 'b, X: AsRangedCoord, Y: AsRangedCoord>(
    area: &'a DrawingArea<SVGBackend<'b>, Shift>,
    x: X,
    y: Y,
) -> Result<SvgChart<'a, 'b, X::CoordDescType, Y::CoordDescType>> {
    Ok(ChartBuilder::on(area)
        .margin(MARGIN)
        .margin_right(RIGHT_MARGIN)
        .x_label_area_size(X_LABEL_AREA)
        .y_label_area_size(Y_LABEL_AREA)
        .build_cartesian_2d(x, y)?)
}

/// The legend of `chart`'s labelled series, at `position`, over a pale
/// background so the lines beneath still show.
pub fn draw_legend<'a, 'b: 'a, CT: CoordTranslate>(
    chart: &mut ChartContext<'a, SVGBackend<'b>, CT>,
    position: SeriesLabelPosition,
) -> Result<()> {
    chart
        .configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.5))
        .label_font(("sans-serif", 14))
        .draw()?;
    Ok(())
}

/// A legend swatch: a short line in `style`.
pub fn swatch(style: ShapeStyle) -> impl Fn((i32, i32)) -> PathElement<(i32, i32)> {
    move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style)
}

/// A canvas with its title drawn; returns the root and the area below it.
pub fn titled_canvas<'p>(
    path: &'p Path,
    title: &str,
) -> Result<(
    DrawingArea<SVGBackend<'p>, Shift>,
    DrawingArea<SVGBackend<'p>, Shift>,
)> {
    let root = SVGBackend::new(path, (WIDTH, 560)).into_drawing_area();
    root.fill(&WHITE)?;
    let area = root.titled(title, title_style())?;
    Ok((root, area))
}
