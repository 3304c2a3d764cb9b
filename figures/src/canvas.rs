//! What every figure shares: an SVG canvas with a title strip and a legend strip, grouping
//! marks that become `<g>` elements (so a browser or a test can find "one path per
//! curriculum"), arrowheads, and category labels.
//!
//! plotters cannot put attributes on what it draws, so a group is opened and closed by
//! drawing a placeholder `<text>` whose content is a token; [`Canvas::finish`] replaces each
//! placeholder element with the `<g …>` or `</g>` it stands for.

use std::error::Error;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::palette::{curriculum_rank, hex_colour, schedule_rank, tactile_label, tactile_rank};
use crate::{FigureData, FigureError};

pub(crate) type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;
pub(crate) type DrawResult = Result<(), Box<dyn Error>>;

pub(crate) const FONT: &str = "sans-serif";
pub(crate) const TITLE_H: u32 = 34;
pub(crate) const LEGEND_H: u32 = 28;

/// One legend entry: a colour, how it is drawn, and its text.
pub(crate) struct LegendEntry {
    pub colour: RGBColor,
    pub glyph: Glyph,
    pub text: String,
}

#[derive(Clone, Copy)]
pub(crate) enum Glyph {
    Line,
    Box,
    Dot,
    Diamond,
}

/// Opening tags of the groups drawn so far, indexed by the token's number.
#[derive(Default)]
pub(crate) struct Marks {
    tags: Vec<String>,
}

const TOKEN_OPEN: &str = "@@wadd-open-";
const TOKEN_CLOSE: &str = "@@wadd-close@@";

impl Marks {
    /// Starts a `<g>` with these attributes (values are escaped here).
    pub fn open(&mut self, area: &Area, attrs: &[(&str, &str)]) -> DrawResult {
        let mut tag = String::from("<g");
        for (k, v) in attrs {
            tag.push_str(&format!(" {k}=\"{}\"", escape_attr(v)));
        }
        tag.push('>');
        let token = format!("{TOKEN_OPEN}{}@@", self.tags.len());
        self.tags.push(tag);
        area.draw_text(&token, &TextStyle::from((FONT, 1)).color(&BLACK), (0, 0))?;
        Ok(())
    }

    pub fn close(&mut self, area: &Area) -> DrawResult {
        area.draw_text(TOKEN_CLOSE, &TextStyle::from((FONT, 1)).color(&BLACK), (0, 0))?;
        Ok(())
    }

    /// Replaces each placeholder `<text>` element (three lines as plotters writes them) with
    /// its group tag.
    fn apply(&self, svg: &str) -> String {
        let lines: Vec<&str> = svg.lines().collect();
        let mut out = String::with_capacity(svg.len());
        let mut i = 0;
        while i < lines.len() {
            if lines[i].starts_with("<text") && i + 2 < lines.len() && lines[i + 2] == "</text>" {
                let content = lines[i + 1];
                if content == TOKEN_CLOSE {
                    out.push_str("</g>\n");
                    i += 3;
                    continue;
                }
                if let Some(n) = content.strip_prefix(TOKEN_OPEN).and_then(|r| r.strip_suffix("@@")) {
                    if let Some(tag) = n.parse::<usize>().ok().and_then(|n| self.tags.get(n)) {
                        out.push_str(tag);
                        out.push('\n');
                        i += 3;
                        continue;
                    }
                }
            }
            out.push_str(lines[i]);
            out.push('\n');
            i += 1;
        }
        out
    }
}

pub(crate) fn escape_attr(v: &str) -> String {
    v.replace('&', "&amp;").replace('"', "&quot;").replace('<', "&lt;").replace('>', "&gt;")
}

/// Draws a figure of `size` pixels: `draw` gets the whole root area (title and legend strips
/// included) and the marks; the SVG root gets a class and data attributes naming the figure.
pub(crate) fn render_svg(
    figure_name: &str,
    complete: bool,
    size: (u32, u32),
    draw: impl FnOnce(&Area, &mut Marks) -> DrawResult,
) -> Result<String, FigureError> {
    let mut buf = String::new();
    let mut marks = Marks::default();
    {
        let root = SVGBackend::with_string(&mut buf, size).into_drawing_area();
        root.fill(&WHITE).map_err(draw_error)?;
        draw(&root, &mut marks).map_err(|e| FigureError::Draw(e.to_string()))?;
        root.present().map_err(draw_error)?;
    }
    let svg = marks.apply(&buf);
    let root_attrs = format!("<svg class=\"wadd-figure\" data-figure=\"{figure_name}\" data-complete=\"{complete}\" font-family=\"{FONT}\" ");
    Ok(svg.replacen("<svg ", &root_attrs, 1))
}

fn draw_error(e: impl std::fmt::Display) -> FigureError {
    FigureError::Draw(e.to_string())
}

/// The figure's title line: sweep name, figure name, and "data so far" while running.
pub(crate) fn title_text(data: &FigureData, what: &str) -> String {
    let mut t = format!("{} — {what}", data.sweep_name);
    if !data.complete {
        t.push_str(" — data so far (running)");
    }
    t
}

/// Splits off and draws the title strip and the legend strip; returns the rest.
pub(crate) fn header<'a>(root: &Area<'a>, title: &str, legend: &[LegendEntry], marks: &mut Marks) -> Result<Area<'a>, Box<dyn Error>> {
    let (top, rest) = root.split_vertically(TITLE_H);
    marks.open(&top, &[("class", "figure-title")])?;
    let (w, _) = top.dim_in_pixel();
    // Narrow figures (one panel) get a smaller title rather than one cut off at both sides:
    // an average glyph is about 0.44 of the font size wide in the SVG.
    let chars = title.chars().count().max(1) as f64;
    let size = ((w as f64 - 16.0) / (0.44 * chars)).clamp(9.0, 20.0);
    top.draw_text(
        title,
        &TextStyle::from((FONT, size).into_font()).color(&BLACK).pos(Pos::new(HPos::Center, VPos::Center)),
        (w as i32 / 2, TITLE_H as i32 / 2 + 2),
    )?;
    marks.close(&top)?;
    if legend.is_empty() {
        return Ok(rest);
    }
    let (strip, rest) = rest.split_vertically(LEGEND_H);
    draw_legend(&strip, legend, marks)?;
    Ok(rest)
}

/// A horizontal legend, centred in its strip.
pub(crate) fn draw_legend(strip: &Area, entries: &[LegendEntry], marks: &mut Marks) -> DrawResult {
    marks.open(strip, &[("class", "figure-legend")])?;
    let (w, h) = strip.dim_in_pixel();
    // The SVG has no font metrics: estimate ~0.56 em per character, and shrink the text
    // when the entries would not fit on one line.
    let chars: usize = entries.iter().map(|e| e.text.chars().count()).sum();
    let room = w as f64 - entries.len() as f64 * 52.0 - 12.0;
    let size = (room / (chars.max(1) as f64 * 0.56 / 1.24)).clamp(9.0, 15.0);
    let char_px = size / 1.24 * 0.56;
    let style = TextStyle::from((FONT, size)).color(&BLACK).pos(Pos::new(HPos::Left, VPos::Center));
    let widths: Vec<i32> = entries.iter().map(|e| 34 + (e.text.chars().count() as f64 * char_px) as i32 + 18).collect();
    let total: i32 = widths.iter().sum();
    let mut x = ((w as i32 - total) / 2).max(6);
    let y = h as i32 / 2;
    for (e, width) in entries.iter().zip(widths) {
        match e.glyph {
            Glyph::Line => {
                strip.draw(&PathElement::new(vec![(x, y), (x + 26, y)], e.colour.stroke_width(3)))?;
                strip.draw(&Circle::new((x + 13, y), 4, e.colour.filled()))?;
            }
            Glyph::Box => {
                strip.draw(&Rectangle::new([(x + 3, y - 7), (x + 23, y + 7)], e.colour.mix(0.35).filled()))?;
                strip.draw(&Rectangle::new([(x + 3, y - 7), (x + 23, y + 7)], e.colour.stroke_width(1)))?;
            }
            Glyph::Dot => strip.draw(&Circle::new((x + 13, y), 5, e.colour.filled()))?,
            Glyph::Diamond => strip.draw(&Polygon::new(diamond((x + 13, y), 6), e.colour.filled()))?,
        }
        strip.draw_text(&e.text, &style, (x + 32, y))?;
        x += width;
    }
    marks.close(strip)?;
    Ok(())
}

/// Vertices of a diamond marker around `c`.
pub(crate) fn diamond(c: (i32, i32), r: i32) -> Vec<(i32, i32)> {
    vec![(c.0, c.1 - r), (c.0 + r, c.1), (c.0, c.1 + r), (c.0 - r, c.1)]
}

/// A filled arrowhead at pixel `tip`, pointing along `from → tip`.
pub(crate) fn arrowhead(from: (i32, i32), tip: (i32, i32), size: f64) -> Option<Vec<(i32, i32)>> {
    let (dx, dy) = ((tip.0 - from.0) as f64, (tip.1 - from.1) as f64);
    let len = (dx * dx + dy * dy).sqrt();
    if len < 1.0 {
        return None;
    }
    let (ux, uy) = (dx / len, dy / len);
    let base = (tip.0 as f64 - ux * size, tip.1 as f64 - uy * size);
    let half = size * 0.55;
    let p = |x: f64, y: f64| (x.round() as i32, y.round() as i32);
    Some(vec![p(tip.0 as f64, tip.1 as f64), p(base.0 - uy * half, base.1 + ux * half), p(base.0 + uy * half, base.1 - ux * half)])
}

/// Text of category labels under a plot, at absolute pixel x positions, drawn on the root.
pub(crate) fn category_labels(root: &Area, labels: &[((i32, i32), String, RGBColor)]) -> DrawResult {
    for ((x, y), text, colour) in labels {
        root.draw_text(text, &TextStyle::from((FONT, 14)).color(colour).pos(Pos::new(HPos::Center, VPos::Top)), (*x, *y + 6))?;
    }
    Ok(())
}

/// The green "desired band" colour.
pub(crate) fn band_colour() -> RGBColor {
    hex_colour(crate::palette::BAND_HEX)
}

/// A range that contains `lo..hi` with some margin and is never empty.
pub(crate) fn padded(lo: f64, hi: f64, min_span: f64) -> std::ops::Range<f64> {
    let (mut lo, mut hi) = if lo.is_finite() && hi.is_finite() && lo <= hi { (lo, hi) } else { (0.0, 1.0) };
    if hi - lo < min_span {
        let mid = (hi + lo) / 2.0;
        lo = mid - min_span / 2.0;
        hi = mid + min_span / 2.0;
    }
    let pad = (hi - lo) * 0.06;
    (lo - pad)..(hi + pad)
}

/// Sorted distinct values of a key, in the given rank order.
pub(crate) fn distinct<T, K: Ord + Clone>(items: &[T], key: impl Fn(&T) -> K) -> Vec<K> {
    let mut keys: Vec<K> = items.iter().map(key).collect();
    keys.sort();
    keys.dedup();
    keys
}

/// The opaque colour `colour` at opacity `alpha` shows over white.
pub(crate) fn on_white(colour: RGBColor, alpha: f64) -> RGBColor {
    let m = |c: u8| (255.0 - alpha * (255.0 - c as f64)).round() as u8;
    RGBColor(m(colour.0), m(colour.1), m(colour.2))
}

/// Axis tick text: whole numbers without a decimal point, others with up to four decimals and
/// no trailing zeros (0.005, 0.015, 2.5).
/// The house style of every panel's axes: labelled axes, shared tick formatting, a light
/// grid. Callers add what differs (e.g. `.disable_x_mesh()`) and call `.draw()`.
pub(crate) fn mesh<'a, 'b, DB: DrawingBackend>(
    chart: &'b mut ChartContext<'a, DB, Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>>,
    x_desc: &str,
    y_desc: &str,
) -> plotters::chart::MeshStyle<'a, 'b, plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64, DB> {
    let mut style = chart.configure_mesh();
    style
        .x_desc(x_desc)
        .y_desc(y_desc)
        .axis_desc_style((FONT, 14))
        .label_style((FONT, 12))
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .light_line_style(RGBColor(238, 238, 238));
    style
}

pub(crate) fn tick(v: &f64) -> String {
    if (v - v.round()).abs() < 1e-9 {
        return format!("{:.0}", v);
    }
    let text = format!("{:.4}", v);
    let text = text.trim_end_matches('0').trim_end_matches('.');
    if text == "-0" {
        "0".to_string()
    } else {
        text.to_string()
    }
}

/// A panel's title: what it shows, then the object and the LR schedule when the figure has
/// several of them.
pub(crate) fn panel_caption(what: &str, object: &str, several_objects: bool, schedule: &str, several_schedules: bool) -> String {
    let mut c = what.to_string();
    if several_objects {
        c.push_str(&format!(" · {object}"));
    }
    if several_schedules {
        c.push_str(&format!(" · {schedule} LR"));
    }
    c
}

/// The panels of a figure drawn per tactile mode: a row per (object, LR schedule), a column per
/// tactile mode, and the curricula present for the legend, each in the palette's order.
pub(crate) struct TactileGrid {
    pub rows: Vec<(String, String)>,
    pub tactiles: Vec<String>,
    pub curricula: Vec<String>,
    several_objects: bool,
    several_schedules: bool,
}

impl TactileGrid {
    /// The grid of `items`, given each one's (object, LR schedule, tactile mode, curriculum).
    pub fn of<T>(items: &[T], factors: impl Fn(&T) -> [&str; 4]) -> Self {
        let rows = distinct(items, |p| {
            let [o, s, ..] = factors(p);
            (o.to_string(), schedule_rank(s))
        });
        TactileGrid {
            rows: rows.into_iter().map(|(o, (_, s))| (o, s)).collect(),
            tactiles: distinct(items, |p| tactile_rank(factors(p)[2])).into_iter().map(|(_, t)| t).collect(),
            curricula: distinct(items, |p| curriculum_rank(factors(p)[3])).into_iter().map(|(_, c)| c).collect(),
            several_objects: distinct(items, |p| factors(p)[0].to_string()).len() > 1,
            several_schedules: distinct(items, |p| factors(p)[1].to_string()).len() > 1,
        }
    }

    /// The caption of the panel of `tactile` in the row of (`object`, `schedule`).
    pub fn caption(&self, tactile: &str, object: &str, schedule: &str) -> String {
        panel_caption(&tactile_label(tactile), object, self.several_objects, schedule, self.several_schedules)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_keep_small_steps_apart() {
        let ticks: Vec<String> = [0.0, 0.005, 0.01, 0.015, 2.5, 100.0, -0.00001].iter().map(tick).collect();
        assert_eq!(ticks, ["0", "0.005", "0.01", "0.015", "2.5", "100", "0"]);
    }

    #[test]
    fn group_placeholders_become_g_elements() {
        let mut marks = Marks::default();
        marks.tags.push("<g class=\"a\">".into());
        let svg =
            "<svg>\n<text x=\"0\">\n@@wadd-open-0@@\n</text>\n<circle/>\n<text x=\"0\">\n@@wadd-close@@\n</text>\n<text>\nkept\n</text>\n</svg>\n";
        assert_eq!(marks.apply(svg), "<svg>\n<g class=\"a\">\n<circle/>\n</g>\n<text>\nkept\n</text>\n</svg>\n");
    }
}
