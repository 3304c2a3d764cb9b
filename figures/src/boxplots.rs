//! Fig. 4: boxplots of the cumulative reward at each checkpoint episode, a box per curriculum
//! side by side, a panel per tactile mode (× object × LR schedule when there are several). Boxes show the quartiles and median;
//! whiskers reach the furthest trial within 1.5 × IQR; trials beyond are drawn as dots.

use plotters::prelude::*;

use crate::canvas::{self, Area, DrawResult, Glyph, LegendEntry, Marks, FONT};
use crate::palette::{curriculum_colour, curriculum_label, curriculum_rank, schedule_rank, tactile_label, tactile_rank};
use crate::{FigureData, FigureError, TrialPoint};

const PANEL_W: u32 = 960;
const PANEL_H: u32 = 340;

/// Tukey's box of one sample: whiskers at the furthest values within 1.5 × IQR.
#[derive(Debug, Clone, PartialEq)]
pub struct BoxStats {
    pub count: usize,
    pub low_whisker: f64,
    pub q1: f64,
    pub median: f64,
    pub q3: f64,
    pub high_whisker: f64,
    pub outliers: Vec<f64>,
}

impl BoxStats {
    pub fn of(values: &[f64]) -> Option<Self> {
        let [_, q1, median, q3, _] = experiment::stats::quartiles(values)?;
        let iqr = q3 - q1;
        let (lo_fence, hi_fence) = (q1 - 1.5 * iqr, q3 + 1.5 * iqr);
        let inside = values.iter().copied().filter(|v| *v >= lo_fence && *v <= hi_fence);
        let low_whisker = inside.clone().fold(f64::INFINITY, f64::min).min(q1);
        let high_whisker = inside.fold(f64::NEG_INFINITY, f64::max).max(q3);
        let outliers = values.iter().copied().filter(|v| *v < lo_fence || *v > hi_fence).collect();
        Some(BoxStats { count: values.len(), low_whisker, q1, median, q3, high_whisker, outliers })
    }
}

pub(crate) fn render(data: &FigureData) -> Result<String, FigureError> {
    let pts: Vec<&TrialPoint> = data.checkpoints.iter().filter(|p| p.cumulative_reward.is_finite()).collect();
    if pts.is_empty() {
        return Err(FigureError::NoData);
    }
    let curricula: Vec<String> = canvas::distinct(&pts, |p| curriculum_rank(&p.curriculum)).into_iter().map(|(_, c)| c).collect();
    let rows: Vec<(String, String, String)> = canvas::distinct(&pts, |p| (p.object.clone(), schedule_rank(&p.lr_schedule), tactile_rank(&p.tactile)))
        .into_iter()
        .map(|(o, (_, s), (_, t))| (o, s, t))
        .collect();
    let several_objects = canvas::distinct(&pts, |p| p.object.clone()).len() > 1;
    let several_schedules = canvas::distinct(&pts, |p| p.lr_schedule.clone()).len() > 1;
    let episodes = canvas::distinct(&pts, |p| p.episode);
    let gap = episodes.windows(2).map(|w| (w[1] - w[0]) as f64).fold(f64::INFINITY, f64::min);
    let gap = if gap.is_finite() { gap } else { episodes[0].max(1) as f64 };
    let box_w = gap * 0.8 / curricula.len() as f64;
    let x_range = (episodes[0] as f64 - gap * 0.55)..(*episodes.last().unwrap() as f64 + gap * 0.55);
    let r_lo = pts.iter().map(|p| p.cumulative_reward).fold(f64::INFINITY, f64::min);
    let r_hi = pts.iter().map(|p| p.cumulative_reward).fold(f64::NEG_INFINITY, f64::max);
    let y_range = canvas::padded(r_lo, r_hi, 1.0);

    let size = (PANEL_W + 20, canvas::TITLE_H + canvas::LEGEND_H + rows.len() as u32 * PANEL_H);
    let legend: Vec<LegendEntry> =
        curricula.iter().map(|c| LegendEntry { colour: curriculum_colour(c), glyph: Glyph::Box, text: curriculum_label(c) }).collect();
    let title = canvas::title_text(data, "cumulative reward per episode at each checkpoint");

    canvas::render_svg("reward-boxplots", data.complete, size, |root, marks| {
        let body = canvas::header(root, &title, &legend, marks)?;
        let panels = body.margin(0, 0, 10, 10).split_evenly((rows.len(), 1));
        for (area, (object, schedule, tactile)) in panels.iter().zip(&rows) {
            let caption = canvas::panel_caption(&tactile_label(tactile), object, several_objects, schedule, several_schedules);
            let in_panel: Vec<&TrialPoint> =
                pts.iter().copied().filter(|p| &p.object == object && &p.lr_schedule == schedule && &p.tactile == tactile).collect();
            let layout = Layout { curricula: &curricula, episodes: &episodes, box_w };
            draw_panel(area, marks, &caption, object, tactile, &in_panel, &layout, x_range.clone(), y_range.clone())?;
        }
        Ok(())
    })
}

struct Layout<'a> {
    curricula: &'a [String],
    episodes: &'a [u32],
    box_w: f64,
}

#[allow(clippy::too_many_arguments)]
fn draw_panel(
    area: &Area,
    marks: &mut Marks,
    caption: &str,
    object: &str,
    tactile: &str,
    pts: &[&TrialPoint],
    layout: &Layout,
    x_range: std::ops::Range<f64>,
    y_range: std::ops::Range<f64>,
) -> DrawResult {
    marks.open(area, &[("class", "boxplot-panel"), ("data-object", object), ("data-tactile", tactile)])?;
    let mut chart = ChartBuilder::on(area)
        .caption(caption, (FONT, 17))
        .margin(8)
        .x_label_area_size(42)
        .y_label_area_size(60)
        .build_cartesian_2d(x_range, y_range)?;
    canvas::mesh(&mut chart, "episode", "cumulative reward (sum over the episode)").disable_x_mesh().draw()?;
    let k = layout.curricula.len() as f64;
    for (ci, curriculum) in layout.curricula.iter().enumerate() {
        let colour = curriculum_colour(curriculum);
        marks.open(area, &[("class", "curriculum-boxes"), ("data-curriculum", curriculum)])?;
        for &episode in layout.episodes {
            let values: Vec<f64> = pts.iter().filter(|p| &p.curriculum == curriculum && p.episode == episode).map(|p| p.cumulative_reward).collect();
            let Some(b) = BoxStats::of(&values) else { continue };
            let centre = episode as f64 + (ci as f64 - (k - 1.0) / 2.0) * layout.box_w;
            let (l, r) = (centre - layout.box_w * 0.42, centre + layout.box_w * 0.42);
            chart.draw_series([Rectangle::new([(l, b.q1), (r, b.q3)], colour.mix(0.45).filled())])?;
            chart.draw_series([Rectangle::new([(l, b.q1), (r, b.q3)], colour.stroke_width(1))])?;
            chart.draw_series([PathElement::new(vec![(l, b.median), (r, b.median)], BLACK.stroke_width(2))])?;
            let (wl, wr) = (centre - layout.box_w * 0.2, centre + layout.box_w * 0.2);
            for (from, to) in [(b.q3, b.high_whisker), (b.q1, b.low_whisker)] {
                chart.draw_series([PathElement::new(vec![(centre, from), (centre, to)], colour.stroke_width(1))])?;
                chart.draw_series([PathElement::new(vec![(wl, to), (wr, to)], colour.stroke_width(1))])?;
            }
            chart.draw_series(b.outliers.iter().map(|&v| Circle::new((centre, v), 2, colour.stroke_width(1))))?;
        }
        marks.close(area)?;
    }
    marks.close(area)?;
    Ok(())
}
