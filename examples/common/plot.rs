//! The plotters set-up the examples' figures share: an SVG canvas on white, a chart with caption,
//! axis descriptions and mesh, line series with a legend entry, and the legend box.

use std::error::Error;
use std::ops::Range;
use std::path::Path;

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

/// An SVG drawing area.
pub type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;

/// A chart with f64 axes on an SVG drawing area.
pub type Chart<'a, 'b> =
    ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// What drawing can fail with.
pub type PlotResult<T = ()> = Result<T, Box<dyn Error>>;

/// An SVG file of `size` pixels at `path`, filled white. Call `present()` on it when done.
pub fn canvas(path: &Path, size: (u32, u32)) -> PlotResult<Area<'_>> {
    let root = SVGBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE)?;
    Ok(root)
}

/// The sizes around a chart: caption font, margin, label areas (pixels).
#[derive(Clone, Copy, Debug)]
pub struct Layout {
    /// Caption font size.
    pub font: u32,
    /// Margin on every side.
    pub margin: u32,
    /// Height of the x label area.
    pub x_labels: u32,
    /// Width of the y label area.
    pub y_labels: u32,
}

impl Layout {
    /// A layout with the given caption font size, margin and label areas.
    pub const fn new(font: u32, margin: u32, x_labels: u32, y_labels: u32) -> Self {
        Self {
            font,
            margin,
            x_labels,
            y_labels,
        }
    }
}

/// A chart on `area`: `caption` on top, `x` and `y` the axis ranges, `x_desc` and `y_desc` their
/// descriptions, the mesh drawn.
pub fn chart<'a, 'b>(
    area: &'a Area<'b>,
    layout: Layout,
    caption: impl AsRef<str>,
    (x, x_desc): (Range<f64>, &str),
    (y, y_desc): (Range<f64>, &str),
) -> PlotResult<Chart<'a, 'b>> {
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", layout.font))
        .margin(layout.margin)
        .x_label_area_size(layout.x_labels)
        .y_label_area_size(layout.y_labels)
        .build_cartesian_2d(x, y)?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .draw()?;
    Ok(chart)
}

/// A line through `points` in `style`, with a legend entry `label` (a short line in its colour).
pub fn line(
    chart: &mut Chart<'_, '_>,
    points: impl IntoIterator<Item = (f64, f64)>,
    style: impl Into<ShapeStyle>,
    label: impl Into<String>,
) -> PlotResult {
    let style = style.into();
    let key = ShapeStyle {
        color: style.color,
        filled: false,
        stroke_width: 1,
    };
    chart
        .draw_series(LineSeries::new(points, style))?
        .label(label)
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], key));
    Ok(())
}

/// A straight segment from `a` to `b` in `style`, without a legend entry (thresholds, markers).
pub fn segment(
    chart: &mut Chart<'_, '_>,
    a: (f64, f64),
    b: (f64, f64),
    style: impl Into<ShapeStyle>,
) -> PlotResult {
    chart.draw_series(std::iter::once(PathElement::new(vec![a, b], style)))?;
    Ok(())
}

/// The legend box at `position`, on white at opacity `opacity`, with a black border.
pub fn legend<'a, 'b: 'a>(
    chart: &mut Chart<'a, 'b>,
    position: SeriesLabelPosition,
    opacity: f64,
) -> PlotResult {
    chart
        .configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(opacity))
        .border_style(BLACK)
        .draw()?;
    Ok(())
}
