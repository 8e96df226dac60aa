//! The drawing pieces every figure shares (run, comparison, C sweep, tube,
//! sweep and region figures): one SVG with a title, a panel's chart with
//! its caption, the faint mesh, the legend box and the legend glyphs. A
//! figure function then only says what it draws.

use std::path::Path;

use plotters::chart::MeshStyle;
use plotters::coord::Shift;
use plotters::coord::ranged1d::ValueFormatter;
use plotters::prelude::*;

use lbmpc_sim::{Result, SimError};

/// A drawing step's result; the error is the plotting library's message.
pub(crate) type Res = std::result::Result<(), String>;

/// A plotting error as text (plotters' errors are generic over the backend).
pub(crate) fn err<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

/// Renders one SVG of `size` with a title; `path` only names the file in errors.
pub(crate) fn render(
    path: &Path,
    size: (u32, u32),
    title: &str,
    draw: impl FnOnce(&DrawingArea<SVGBackend<'_>, Shift>) -> Res,
) -> Result<String> {
    let mut svg = String::new();
    let outcome = (|| -> Res {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let body = root.titled(title, ("sans-serif", 24)).map_err(err)?;
        draw(&body)?;
        root.present().map_err(err)
    })();
    outcome.map_err(|message| SimError::Render { path: path.to_owned(), message })?;
    svg.push('\n');
    Ok(svg)
}

/// A panel's chart, to be given its axes (`build_cartesian_2d`): `caption`
/// in `caption_size` pt over it, a 12 px margin, and `label_areas` = (x, y)
/// pixels for the tick labels.
pub(crate) fn panel<'a, 'b, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    caption: &str,
    caption_size: i32,
    label_areas: (u32, u32),
) -> ChartBuilder<'a, 'b, DB> {
    let mut builder = ChartBuilder::on(area);
    builder
        .caption(caption, ("sans-serif", caption_size))
        .margin(12)
        .x_label_area_size(label_areas.0)
        .y_label_area_size(label_areas.1);
    builder
}

/// The mesh of a panel, faint (bold lines 15 %, light lines 4 % black), to
/// be given its descriptions and drawn.
pub(crate) fn mesh<'a, 'b, DB, X, Y>(
    chart: &'b mut ChartContext<'a, DB, Cartesian2d<X, Y>>,
) -> MeshStyle<'a, 'b, X, Y, DB>
where
    DB: DrawingBackend,
    X: Ranged + ValueFormatter<X::ValueType>,
    Y: Ranged + ValueFormatter<Y::ValueType>,
{
    let mut mesh = chart.configure_mesh();
    mesh.bold_line_style(BLACK.mix(0.15)).light_line_style(BLACK.mix(0.04));
    mesh
}

/// An integer tick label (the time axis).
fn integer_label(v: &f64) -> String {
    format!("{v:.0}")
}

/// A power-of-ten tick label (log axes of errors and norms).
fn exponent_label(v: &f64) -> String {
    format!("{v:.0e}")
}

/// Draws the [`mesh`] of a panel over time: t on the x axis with integer
/// labels, `y_desc` on the y axis, with `1e-3`-style labels if `y_exponents`.
pub(crate) fn time_mesh<DB, X, Y>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<X, Y>>,
    y_desc: &str,
    y_exponents: bool,
) -> Res
where
    DB: DrawingBackend,
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let mut mesh = mesh(chart);
    mesh.x_desc("t").y_desc(y_desc).x_label_formatter(&integer_label);
    if y_exponents {
        mesh.y_label_formatter(&exponent_label);
    }
    mesh.draw().map_err(err)
}

/// A pixel position on the backend (plotters' `Pixel`).
type Pixel = (i32, i32);

/// Draws the legend of the labelled series at `position`: a black border
/// around an 85 % white background.
pub(crate) fn legend<'a, DB, CT>(chart: &mut ChartContext<'a, DB, CT>, position: SeriesLabelPosition) -> Res
where
    DB: DrawingBackend + 'a,
    CT: CoordTranslate,
{
    chart
        .configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(err)
}

/// A legend glyph for a line: 20 px of `style`.
pub(crate) fn line_glyph(style: ShapeStyle) -> impl Fn(Pixel) -> PathElement<Pixel> {
    move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style)
}

/// A legend glyph for a band: a 20 × 10 px box of `style`.
pub(crate) fn box_glyph(style: ShapeStyle) -> impl Fn(Pixel) -> Rectangle<Pixel> {
    move |(x, y)| Rectangle::new([(x, y - 5), (x + 20, y + 5)], style)
}

/// Draws the line through `points` in `style`, labelled in the legend.
pub(crate) fn labelled_line<'a, DB, CT>(
    chart: &mut ChartContext<'a, DB, CT>,
    points: Vec<(f64, f64)>,
    style: ShapeStyle,
    label: impl Into<String>,
) -> Res
where
    DB: DrawingBackend + 'a,
    CT: CoordTranslate<From = (f64, f64)>,
{
    chart.draw_series(LineSeries::new(points, style)).map_err(err)?.label(label).legend(line_glyph(style));
    Ok(())
}

/// Draws the shaded region inside the closed outline `outline` in `style`.
pub(crate) fn band<'a, DB, CT>(chart: &mut ChartContext<'a, DB, CT>, outline: Vec<(f64, f64)>, style: ShapeStyle) -> Res
where
    DB: DrawingBackend + 'a,
    CT: CoordTranslate<From = (f64, f64)>,
{
    chart.draw_series(std::iter::once(Polygon::new(outline, style))).map_err(err)?;
    Ok(())
}

/// [`band`], labelled in the legend with a [`box_glyph`].
pub(crate) fn labelled_band<'a, DB, CT>(
    chart: &mut ChartContext<'a, DB, CT>,
    outline: Vec<(f64, f64)>,
    style: ShapeStyle,
    label: impl Into<String>,
) -> Res
where
    DB: DrawingBackend + 'a,
    CT: CoordTranslate<From = (f64, f64)>,
{
    chart
        .draw_series(std::iter::once(Polygon::new(outline, style)))
        .map_err(err)?
        .label(label)
        .legend(box_glyph(style));
    Ok(())
}
