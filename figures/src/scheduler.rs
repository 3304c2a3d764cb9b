//! Fig. 7: the learning-rate scheduler comparison. Per curriculum × tactile mode × object,
//! the mean lift over trials at each episode ± 1 s.d., one line per LR schedule (constant,
//! linear, piecewise linear), the desired band in green and the curriculum switch as a
//! dashed line; the legend says how many episodes after the switch each schedule's mean lift
//! first entered the band.

use std::collections::BTreeMap;

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::canvas::{self, band_colour, Area, DrawResult, Glyph, LegendEntry, Marks, FONT};
use crate::palette::{
    curriculum_colour, curriculum_label, curriculum_rank, schedule_colour, schedule_label, schedule_rank, tactile_label, tactile_rank,
};
use crate::{EpisodeBand, FigureData, FigureError};

const PANEL_W: u32 = 900;
const PANEL_H: u32 = 380;

/// Episodes after `switch_after` (the last episode of the earlier phase) until the mean lift
/// first lies in the desired band (±4 mm): `Some(k)` when episode `switch_after + k` is the
/// first in the band, `None` when it never is in the data. `bands` are one group's, any order.
pub fn episodes_to_band_after_switch(bands: &[EpisodeBand], switch_after: u32) -> Option<u32> {
    let mut after: Vec<&EpisodeBand> = bands.iter().filter(|b| b.episode > switch_after).collect();
    after.sort_by_key(|b| b.episode);
    after.iter().find(|b| (b.mean_lift_mm - b.desired_lift_mm).abs() <= crate::BAND_HALF_WIDTH_MM).map(|b| b.episode - switch_after)
}

type GroupKey = ((usize, String), (usize, String), String);

pub(crate) fn render(data: &FigureData) -> Result<String, FigureError> {
    let mut groups: BTreeMap<GroupKey, BTreeMap<(usize, String), Vec<&EpisodeBand>>> = BTreeMap::new();
    for b in data.lift_bands.iter().filter(|b| b.mean_lift_mm.is_finite() && b.sd_lift_mm.is_finite()) {
        groups
            .entry((curriculum_rank(&b.curriculum), tactile_rank(&b.tactile), b.object.clone()))
            .or_default()
            .entry(schedule_rank(&b.lr_schedule))
            .or_default()
            .push(b);
    }
    if groups.is_empty() {
        return Err(FigureError::NoData);
    }
    let schedules: Vec<String> = {
        let mut s: Vec<(usize, String)> = groups.values().flat_map(|g| g.keys().cloned()).collect();
        s.sort();
        s.dedup();
        s.into_iter().map(|(_, s)| s).collect()
    };
    let episode_max = data.lift_bands.iter().map(|b| b.episode).max().unwrap_or(1).max(data.episodes_total).max(2);
    let lo = data.lift_bands.iter().map(|b| (b.mean_lift_mm - b.sd_lift_mm).min(b.desired_lift_mm - 4.0)).fold(f64::INFINITY, f64::min);
    let hi = data.lift_bands.iter().map(|b| (b.mean_lift_mm + b.sd_lift_mm).max(b.desired_lift_mm + 4.0)).fold(f64::NEG_INFINITY, f64::max);
    let y_range = canvas::padded(lo.min(0.0), hi, 10.0);
    let x_range = 1.0..episode_max as f64;

    let size = (PANEL_W + 20, canvas::TITLE_H + canvas::LEGEND_H + groups.len() as u32 * PANEL_H);
    let mut legend: Vec<LegendEntry> =
        schedules.iter().map(|s| LegendEntry { colour: schedule_colour(s), glyph: Glyph::Line, text: schedule_label(s) }).collect();
    legend.push(LegendEntry { colour: band_colour(), glyph: Glyph::Box, text: "desired lift ± 4 mm".into() });
    let title = canvas::title_text(data, "mean lift ± 1 s.d. over episodes per learning-rate schedule");

    canvas::render_svg("scheduler", data.complete, size, |root, marks| {
        let body = canvas::header(root, &title, &legend, marks)?;
        let panels = body.margin(0, 0, 10, 10).split_evenly((groups.len(), 1));
        for (area, (((_, curriculum), (_, tactile), object), by_schedule)) in panels.iter().zip(&groups) {
            let caption = format!("{} · {} · {object}", curriculum_label(curriculum), tactile_label(tactile));
            let panel = Panel { caption: &caption, curriculum, tactile, object };
            draw_panel(area, marks, &panel, by_schedule, data, x_range.clone(), y_range.clone())?;
        }
        Ok(())
    })
}

struct Panel<'a> {
    caption: &'a str,
    curriculum: &'a str,
    tactile: &'a str,
    object: &'a str,
}

fn draw_panel(
    area: &Area,
    marks: &mut Marks,
    panel: &Panel,
    by_schedule: &BTreeMap<(usize, String), Vec<&EpisodeBand>>,
    data: &FigureData,
    x_range: std::ops::Range<f64>,
    y_range: std::ops::Range<f64>,
) -> DrawResult {
    marks.open(
        area,
        &[("class", "scheduler-panel"), ("data-curriculum", panel.curriculum), ("data-tactile", panel.tactile), ("data-object", panel.object)],
    )?;
    let mut chart = ChartBuilder::on(area)
        .caption(panel.caption, TextStyle::from((FONT, 17)).color(&curriculum_colour(panel.curriculum)))
        .margin(8)
        .x_label_area_size(42)
        .y_label_area_size(56)
        .build_cartesian_2d(x_range.clone(), y_range.clone())?;
    canvas::mesh(&mut chart, "episode", "mean lift (mm)").draw()?;
    if let Some(d) = by_schedule.values().flatten().next().map(|b| b.desired_lift_mm) {
        let band = [(x_range.start, d - crate::BAND_HALF_WIDTH_MM), (x_range.end, d + crate::BAND_HALF_WIDTH_MM)];
        chart.draw_series([Rectangle::new(band, band_colour().mix(0.15).filled())])?;
    }
    for &s in &data.switch_after_episodes {
        chart.draw_series(DashedLineSeries::new(
            vec![(s as f64 + 0.5, y_range.start), (s as f64 + 0.5, y_range.end)],
            6,
            4,
            RGBColor(80, 80, 80).stroke_width(1),
        ))?;
    }
    let mut notes = Vec::new();
    for ((_, schedule), bands) in by_schedule {
        let mut bands = bands.clone();
        bands.sort_by_key(|b| b.episode);
        let colour = schedule_colour(schedule);
        marks.open(area, &[("class", "schedule-line"), ("data-schedule", schedule)])?;
        let upper = bands.iter().map(|b| (b.episode as f64, b.mean_lift_mm + b.sd_lift_mm));
        let lower = bands.iter().rev().map(|b| (b.episode as f64, b.mean_lift_mm - b.sd_lift_mm));
        chart.draw_series([Polygon::new(upper.chain(lower).collect::<Vec<_>>(), colour.mix(0.15).filled())])?;
        chart.draw_series(LineSeries::new(bands.iter().map(|b| (b.episode as f64, b.mean_lift_mm)), colour.stroke_width(2)))?;
        marks.close(area)?;
        if let Some(&switch) = data.switch_after_episodes.first() {
            let owned: Vec<EpisodeBand> = bands.iter().map(|b| (*b).clone()).collect();
            let note = match episodes_to_band_after_switch(&owned, switch) {
                Some(k) => format!("{}: in band {k} episodes after the switch", schedule_label(schedule)),
                None => format!("{}: not in band after the switch", schedule_label(schedule)),
            };
            notes.push((note, colour));
        }
    }
    let (px, py) = chart.plotting_area().get_pixel_range();
    let base = area.get_base_pixel();
    for (i, (note, colour)) in notes.iter().enumerate() {
        area.draw_text(
            note,
            &TextStyle::from((FONT, 13)).color(colour).pos(Pos::new(HPos::Right, VPos::Top)),
            (px.end - base.0 - 8, py.start - base.1 + 6 + 17 * i as i32),
        )?;
    }
    marks.close(area)?;
    Ok(())
}
