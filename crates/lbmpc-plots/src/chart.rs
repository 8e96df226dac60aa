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
    Ok(xml_chars(svg))
}

/// Whether XML 1.0 allows `c` in a document (its production `Char`).
fn xml_char(c: char) -> bool {
    matches!(c, '\t' | '\n' | '\r' | '\u{20}'..='\u{D7FF}' | '\u{E000}'..='\u{FFFD}' | '\u{10000}'..)
}

/// `svg` with every character XML 1.0 forbids (the C0 controls but tab,
/// newline and carriage return; U+FFFE, U+FFFF) replaced by U+FFFD. The
/// SVG backend escapes the markup characters `<>&"'` of every text and
/// attribute but passes these through, and no escape can represent them
/// (`&#1;` is not well-formed either): a title built from a label holding
/// one would make the file unreadable. Config names are refused at load
/// when they hold a control character; this covers every other string that
/// reaches a figure.
fn xml_chars(svg: String) -> String {
    if svg.chars().all(xml_char) {
        svg
    } else {
        svg.chars().map(|c| if xml_char(c) { c } else { '\u{FFFD}' }).collect()
    }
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

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A small XML 1.0 well-formedness check: legal characters, one root
    /// element, balanced and properly nested tags, quoted and unique
    /// attributes without `<`, and only the predefined or numeric character
    /// references (to legal characters) after `&`.
    pub(crate) fn well_formed(doc: &str) -> std::result::Result<(), String> {
        if let Some(c) = doc.chars().find(|c| !xml_char(*c)) {
            return Err(format!("character U+{:04X} is not allowed", u32::from(c)));
        }
        let (mut stack, mut roots, mut rest) = (Vec::<&str>::new(), 0, doc);
        while let Some(i) = rest.find('<') {
            let text = &rest[..i];
            references(text)?;
            if stack.is_empty() && !text.trim().is_empty() {
                return Err(format!("text outside the root element: {text:?}"));
            }
            rest = &rest[i..];
            let skip = |rest: &str, open: &str, close: &str| rest.starts_with(open).then(|| rest.find(close));
            if let Some(end) = skip(rest, "<?", "?>").or_else(|| skip(rest, "<!--", "-->")) {
                let end = end.ok_or("unterminated declaration or comment")?;
                rest = &rest[end + 2..];
                continue;
            }
            let closing = rest.starts_with("</");
            rest = &rest[if closing { 2 } else { 1 }..];
            let name_end = rest.find(|c: char| c.is_whitespace() || c == '/' || c == '>').ok_or("unterminated tag")?;
            let name = &rest[..name_end];
            if !name.starts_with(|c: char| c.is_alphabetic() || c == '_' || c == ':') {
                return Err(format!("bad element name {name:?}"));
            }
            rest = rest[name_end..].trim_start();
            if closing {
                rest = rest.strip_prefix('>').ok_or("bad closing tag")?;
                if stack.pop() != Some(name) {
                    return Err(format!("</{name}> closes nothing open"));
                }
                continue;
            }
            let mut seen = Vec::new();
            loop {
                rest = rest.trim_start();
                if let Some(r) = rest.strip_prefix("/>") {
                    rest = r;
                    roots += usize::from(stack.is_empty());
                    break;
                }
                if let Some(r) = rest.strip_prefix('>') {
                    rest = r;
                    roots += usize::from(stack.is_empty());
                    stack.push(name);
                    break;
                }
                let eq = rest.find('=').ok_or_else(|| format!("attribute without value in <{name}>"))?;
                let attr = rest[..eq].trim();
                if attr.is_empty() || attr.contains(|c: char| c.is_whitespace() || "<>\"'".contains(c)) {
                    return Err(format!("bad attribute name {attr:?} in <{name}>"));
                }
                if seen.contains(&attr) {
                    return Err(format!("repeated attribute {attr} in <{name}>"));
                }
                seen.push(attr);
                rest = rest[eq + 1..].trim_start();
                let quote = rest.chars().next().filter(|c| *c == '"' || *c == '\'').ok_or("unquoted attribute")?;
                let end = rest[1..].find(quote).ok_or("unterminated attribute value")? + 1;
                let value = &rest[1..end];
                if value.contains('<') {
                    return Err(format!("'<' in the value of {attr}"));
                }
                references(value)?;
                rest = &rest[end + 1..];
            }
        }
        references(rest)?;
        match (stack.last(), roots, rest.trim().is_empty()) {
            (Some(open), ..) => Err(format!("<{open}> is never closed")),
            (None, 1, true) => Ok(()),
            (None, 1, false) => Err("text after the root element".into()),
            (None, n, _) => Err(format!("{n} root elements")),
        }
    }

    /// Checks that every `&` in `text` starts a reference XML knows.
    fn references(text: &str) -> std::result::Result<(), String> {
        for (i, _) in text.match_indices('&') {
            let end = text[i..].find(';').ok_or_else(|| format!("bare '&' in {text:?}"))?;
            let name = &text[i + 1..i + end];
            let legal = |code: Option<u32>| code.and_then(char::from_u32).is_some_and(xml_char);
            let ok = match name.strip_prefix('#') {
                Some(hex) if hex.starts_with('x') => legal(u32::from_str_radix(&hex[1..], 16).ok()),
                Some(dec) => legal(dec.parse().ok()),
                None => ["lt", "gt", "amp", "quot", "apos"].contains(&name),
            };
            if !ok {
                return Err(format!("bad reference &{name}; in {text:?}"));
            }
        }
        Ok(())
    }

    #[test]
    fn the_checker_rejects_what_is_not_well_formed() {
        assert_eq!(well_formed("<a x=\"1\"><b/>t &amp; &#x41;</a>\n"), Ok(()));
        for bad in ["<a>\u{1}</a>", "<a><b></a></b>", "<a x=\"<\"/>", "<a>&</a>", "<a>&#1;</a>", "<a/><b/>", "<a x=1/>"]
        {
            assert!(well_formed(bad).is_err(), "{bad:?} passed");
        }
    }

    #[test]
    fn titles_and_captions_with_control_and_markup_characters_stay_well_formed() {
        let nasty = "n\u{1}a\u{1b}[31m <&\"'> \u{7f}\u{fffe}";
        let svg = render(Path::new("t.svg"), (300, 200), nasty, |area| {
            let mut chart = panel(area, nasty, 12, (20, 20)).build_cartesian_2d(0.0..1.0, 0.0..1.0).map_err(err)?;
            chart.configure_mesh().x_desc(nasty).draw().map_err(err)
        })
        .unwrap();
        well_formed(&svg).unwrap();
        // The markup characters are escaped, not dropped; each illegal character is U+FFFD.
        assert!(svg.contains("n\u{fffd}a\u{fffd}[31m &lt;&amp;&quot;&apos;&gt;"), "{svg}");
    }
}
