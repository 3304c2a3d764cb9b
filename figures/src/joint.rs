//! Fig. 3: the final joint distribution. Per trial at its latest episode, mean lift (mm)
//! against completed rotations, each point coloured by that episode's cumulative reward;
//! a panel per curriculum (columns) and object × LR schedule × tactile mode (rows), the desired lift band
//! drawn as a green box.

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::canvas::{self, band_colour, Area, DrawResult, Glyph, LegendEntry, Marks, FONT};
use crate::palette::{curriculum_colour, curriculum_label, curriculum_rank, schedule_rank, tactile_label, tactile_rank, viridis};
use crate::{FigureData, FigureError, TrialPoint};

const PANEL_W: u32 = 330;
const PANEL_H: u32 = 330;
const BAR_W: u32 = 110;

pub(crate) fn render(data: &FigureData) -> Result<String, FigureError> {
    let finals: Vec<&TrialPoint> =
        data.finals.iter().filter(|p| p.rotations.is_finite() && p.mean_lift_mm.is_finite() && p.cumulative_reward.is_finite()).collect();
    if finals.is_empty() {
        return Err(FigureError::NoData);
    }
    let curricula: Vec<String> = canvas::distinct(&finals, |p| curriculum_rank(&p.curriculum)).into_iter().map(|(_, c)| c).collect();
    let rows: Vec<(String, String, String)> =
        canvas::distinct(&finals, |p| (p.object.clone(), schedule_rank(&p.lr_schedule), tactile_rank(&p.tactile)))
            .into_iter()
            .map(|(o, (_, s), (_, t))| (o, s, t))
            .collect();
    let several_objects = canvas::distinct(&finals, |p| p.object.clone()).len() > 1;
    let several_schedules = canvas::distinct(&finals, |p| p.lr_schedule.clone()).len() > 1;

    let max_rot = finals.iter().map(|p| p.rotations.max(0.0)).fold(0.0, f64::max);
    let lift_lo = finals.iter().map(|p| p.mean_lift_mm.min(p.desired_lift_mm - 4.0)).fold(f64::INFINITY, f64::min);
    let lift_hi = finals.iter().map(|p| p.mean_lift_mm.max(p.desired_lift_mm + 4.0)).fold(f64::NEG_INFINITY, f64::max);
    let x_range = 0.0..(max_rot * 1.12).max(0.05);
    let y_range = canvas::padded(lift_lo.min(0.0), lift_hi, 10.0);
    let r_lo = finals.iter().map(|p| p.cumulative_reward).fold(f64::INFINITY, f64::min);
    let r_hi = finals.iter().map(|p| p.cumulative_reward).fold(f64::NEG_INFINITY, f64::max);
    let reward_t = |r: f64| if r_hi > r_lo { (r - r_lo) / (r_hi - r_lo) } else { 0.5 };

    let cols = curricula.len() as u32;
    let size = (cols * PANEL_W + BAR_W + 20, canvas::TITLE_H + canvas::LEGEND_H + rows.len() as u32 * PANEL_H);
    let legend = vec![
        LegendEntry { colour: viridis(0.6), glyph: Glyph::Dot, text: "one trial at its last episode (colour: cumulative reward)".into() },
        LegendEntry { colour: band_colour(), glyph: Glyph::Box, text: "desired lift ± 4 mm".into() },
    ];
    let title = canvas::title_text(data, "final mean lift vs rotations per trial");

    canvas::render_svg("joint", data.complete, size, |root, marks| {
        let body = canvas::header(root, &title, &legend, marks)?;
        let (grid, bar) = body.split_horizontally(cols * PANEL_W + 10);
        let panels = grid.margin(0, 0, 10, 0).split_evenly((rows.len(), cols as usize));
        for (r, (object, schedule, tactile)) in rows.iter().enumerate() {
            for (c, curriculum) in curricula.iter().enumerate() {
                let pts: Vec<&TrialPoint> = finals
                    .iter()
                    .copied()
                    .filter(|p| &p.object == object && &p.lr_schedule == schedule && &p.tactile == tactile && &p.curriculum == curriculum)
                    .collect();
                let what = format!("{} · {}", curriculum_label(curriculum), tactile_label(tactile));
                let caption = canvas::panel_caption(&what, object, several_objects, schedule, several_schedules);
                let desired =
                    pts.first().map(|p| p.desired_lift_mm).or_else(|| finals.iter().find(|p| &p.object == object).map(|p| p.desired_lift_mm));
                let panel = Panel { caption: &caption, curriculum, tactile, object, desired };
                draw_panel(&panels[r * cols as usize + c], marks, &panel, &pts, &reward_t, x_range.clone(), y_range.clone())?;
            }
        }
        colour_bar(&bar, marks, r_lo, r_hi)
    })
}

struct Panel<'a> {
    caption: &'a str,
    curriculum: &'a str,
    tactile: &'a str,
    object: &'a str,
    desired: Option<f64>,
}

fn draw_panel(
    area: &Area,
    marks: &mut Marks,
    panel: &Panel,
    pts: &[&TrialPoint],
    reward_t: &dyn Fn(f64) -> f64,
    x_range: std::ops::Range<f64>,
    y_range: std::ops::Range<f64>,
) -> DrawResult {
    let count = pts.len().to_string();
    marks.open(
        area,
        &[
            ("class", "joint-panel"),
            ("data-curriculum", panel.curriculum),
            ("data-tactile", panel.tactile),
            ("data-object", panel.object),
            ("data-trials", &count),
        ],
    )?;
    let mut chart = ChartBuilder::on(area)
        .caption(panel.caption, TextStyle::from((FONT, 15)).color(&curriculum_colour(panel.curriculum)))
        .margin(6)
        .x_label_area_size(40)
        .y_label_area_size(48)
        .build_cartesian_2d(x_range.clone(), y_range)?;
    // Small multiples: slightly smaller type than the other figures.
    canvas::mesh(&mut chart, "completed rotations (turns)", "mean lift (mm)").axis_desc_style((FONT, 13)).label_style((FONT, 11)).draw()?;
    if let Some(d) = panel.desired {
        let band = [(x_range.start, d - crate::BAND_HALF_WIDTH_MM), (x_range.end, d + crate::BAND_HALF_WIDTH_MM)];
        chart.draw_series([Rectangle::new(band, band_colour().mix(0.15).filled())])?;
        chart.draw_series([Rectangle::new(band, band_colour().stroke_width(2))])?;
    }
    chart.draw_series(
        pts.iter().map(|p| Circle::new((p.rotations.max(0.0), p.mean_lift_mm), 4, viridis(reward_t(p.cumulative_reward)).mix(0.85).filled())),
    )?;
    marks.close(area)?;
    Ok(())
}

/// A vertical colour bar of the cumulative reward.
fn colour_bar(area: &Area, marks: &mut Marks, lo: f64, hi: f64) -> DrawResult {
    marks.open(area, &[("class", "colour-bar")])?;
    let (_, h) = area.dim_in_pixel();
    let (top, bottom) = (40, h as i32 - 60);
    let steps = 40;
    for i in 0..steps {
        let y0 = bottom - (bottom - top) * (i + 1) / steps;
        let y1 = bottom - (bottom - top) * i / steps;
        area.draw(&Rectangle::new([(20, y0), (40, y1)], viridis(i as f64 / (steps - 1) as f64).filled()))?;
    }
    area.draw(&Rectangle::new([(20, top), (40, bottom)], BLACK.stroke_width(1)))?;
    let style = TextStyle::from((FONT, 12)).color(&BLACK).pos(Pos::new(HPos::Left, VPos::Center));
    area.draw_text(&format!("{hi:.0}"), &style, (44, top))?;
    area.draw_text(&format!("{lo:.0}"), &style, (44, bottom))?;
    area.draw_text(
        "cumulative reward",
        &TextStyle::from((FONT, 13)).color(&BLACK).pos(Pos::new(HPos::Center, VPos::Center)).transform(FontTransform::Rotate270),
        (10, (top + bottom) / 2),
    )?;
    marks.close(area)?;
    Ok(())
}
