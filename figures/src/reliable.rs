//! Reliable aggregates (not a figure of the paper; Agarwal et al. 2021, the rliable package):
//! per curriculum, the interquartile mean of the finished trials' final lift success and
//! rotations (clipped at 0) with its 95 % percentile bootstrap interval, one panel per tactile
//! mode and metric (a row per object and LR schedule when there are several). The IQM drops the
//! best and worst quarter of the trials, so one lucky or broken seed moves it little; the
//! interval says how far it is known with this many seeds.

use plotters::prelude::*;

use crate::canvas::{self, Area, DrawResult, Glyph, LegendEntry, Marks, TactileGrid, FONT};
use crate::palette::{curriculum_colour, curriculum_colour_hex, curriculum_label};
use crate::{FigureData, FigureError, TrialPoint};

const PANEL_W: u32 = 440;
const PANEL_H: u32 = 340;
use inference::aggregates::{REPORTED_RESAMPLES as RESAMPLES, REPORTED_SEED as SEED};

/// The metrics drawn, with their axis titles.
const METRICS: [(&str, &str); 2] = [("lift_success_pct", "lift success (% of steps in band)"), ("rotations", "rotations per episode (clipped at 0)")];

fn value(p: &TrialPoint, metric: &str) -> f64 {
    match metric {
        "lift_success_pct" => p.lift_success_pct,
        _ => p.rotations.max(0.0),
    }
}

pub(crate) fn render(data: &FigureData) -> Result<String, FigureError> {
    let finished: Vec<&TrialPoint> =
        data.finals.iter().filter(|p| p.episode == data.episodes_total && p.lift_success_pct.is_finite() && p.rotations.is_finite()).collect();
    if finished.is_empty() {
        return Err(FigureError::NoData);
    }
    let layout = TactileGrid::of(&finished, |p| [&p.object, &p.lr_schedule, &p.tactile, &p.curriculum]);
    let (rows, tactiles, curricula) = (&layout.rows, &layout.tactiles, &layout.curricula);
    let cols = tactiles.len() as u32;
    let panel_rows = rows.len() * METRICS.len();
    let size = (cols * PANEL_W + 20, canvas::TITLE_H + canvas::LEGEND_H + panel_rows as u32 * PANEL_H);
    let legend: Vec<LegendEntry> =
        curricula.iter().map(|c| LegendEntry { colour: curriculum_colour(c), glyph: Glyph::Dot, text: curriculum_label(c) }).collect();
    let title = canvas::title_text(data, "interquartile mean of the finished trials, 95 % bootstrap interval");

    canvas::render_svg("reliable", data.complete, size, |root, marks| {
        let body = canvas::header(root, &title, &legend, marks)?;
        let panels = body.margin(0, 0, 10, 10).split_evenly((panel_rows, cols as usize));
        for (r, (object, schedule)) in rows.iter().enumerate() {
            for (m, (metric, axis)) in METRICS.iter().enumerate() {
                for (c, tactile) in tactiles.iter().enumerate() {
                    let pts: Vec<&TrialPoint> =
                        finished.iter().filter(|p| &p.object == object && &p.lr_schedule == schedule && &p.tactile == tactile).copied().collect();
                    let caption = layout.caption(tactile, object, schedule);
                    let area = &panels[(r * METRICS.len() + m) * cols as usize + c];
                    draw_panel(area, marks, &caption, [object, schedule, tactile, metric, axis], curricula, &pts)?;
                }
            }
        }
        Ok(())
    })
}

/// A curriculum's place on the x axis, its id, its trial count and its (IQM, lo, hi).
type Estimate<'a> = (usize, &'a String, usize, (f64, f64, f64));

fn draw_panel(
    area: &Area,
    marks: &mut Marks,
    caption: &str,
    [object, schedule, tactile, metric, axis]: [&str; 5],
    curricula: &[String],
    pts: &[&TrialPoint],
) -> DrawResult {
    marks.open(
        area,
        &[("class", "reliable-panel"), ("data-object", object), ("data-lr-schedule", schedule), ("data-tactile", tactile), ("data-metric", metric)],
    )?;
    let estimates: Vec<Estimate> = curricula
        .iter()
        .enumerate()
        .filter_map(|(i, c)| {
            // In seed order, as the summary's, so the bootstrap draws the same resamples.
            let mut by_seed: Vec<(u64, f64)> = pts.iter().filter(|p| &p.curriculum == c).map(|p| (p.seed, value(p, metric))).collect();
            by_seed.sort_by_key(|(s, _)| *s);
            let v: Vec<f64> = by_seed.into_iter().map(|(_, v)| v).collect();
            inference::aggregates::iqm_interval(&v, RESAMPLES, SEED, 0.95).map(|e| (i, c, v.len(), e))
        })
        .collect();
    let (lo, hi) = estimates.iter().fold((0.0f64, f64::NEG_INFINITY), |(lo, hi), (.., e)| (lo.min(e.1), hi.max(e.2)));
    let y = canvas::padded(lo, if hi.is_finite() { hi } else { 1.0 }, 1.0);
    let k = curricula.len().max(1) as f64;
    let labels: Vec<String> = curricula.iter().map(|c| curriculum_label(c)).collect();
    let mut chart = ChartBuilder::on(area)
        .caption(caption, (FONT, 18))
        .margin(8)
        .x_label_area_size(44)
        .y_label_area_size(54)
        .build_cartesian_2d(-0.5..k - 0.5, y)?;
    let x_label = |x: &f64| {
        let i = x.round();
        if (x - i).abs() < 1e-6 && i >= 0.0 {
            labels.get(i as usize).cloned().unwrap_or_default()
        } else {
            String::new()
        }
    };
    chart
        .configure_mesh()
        .x_desc("curriculum")
        .y_desc(axis)
        .axis_desc_style((FONT, 14))
        .label_style((FONT, 12))
        .x_labels(curricula.len() * 2 + 1)
        .x_label_formatter(&x_label)
        .y_label_formatter(&canvas::tick)
        .light_line_style(RGBColor(238, 238, 238))
        .draw()?;
    for (i, c, n, (iqm, lo, hi)) in estimates {
        let x = i as f64;
        let (n_text, iqm_text, lo_text, hi_text) = (n.to_string(), iqm.to_string(), lo.to_string(), hi.to_string());
        marks.open(
            area,
            &[
                ("class", "iqm"),
                ("data-curriculum", c),
                ("data-colour", curriculum_colour_hex(c)),
                ("data-trials", &n_text),
                ("data-iqm", &iqm_text),
                ("data-lo", &lo_text),
                ("data-hi", &hi_text),
            ],
        )?;
        let colour = curriculum_colour(c);
        chart.draw_series([PathElement::new(vec![(x, lo), (x, hi)], colour.stroke_width(3))])?;
        chart.draw_series([PathElement::new(vec![(x - 0.12, lo), (x + 0.12, lo)], colour.stroke_width(2))])?;
        chart.draw_series([PathElement::new(vec![(x - 0.12, hi), (x + 0.12, hi)], colour.stroke_width(2))])?;
        chart.draw_series([Circle::new((x, iqm), 6, colour.filled())])?;
        marks.close(area)?;
    }
    marks.close(area)?;
    Ok(())
}
