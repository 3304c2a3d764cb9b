//! The hold-vs-juggle plane (not a figure of the paper). Per trial at its latest episode, lift
//! success (% of steps in the band) against grasp (% of steps in the band with at least two
//! fingers on the ball), one dot coloured by curriculum; one panel per tactile mode (a row per
//! object and per LR schedule when there are several). A held ball sits top right; one batted or
//! juggled through the band sits high on the left, with lift success but little grasp.
//!
//! Light guides mark the screens' thresholds (docs/reproduction.md): a grasp at 50 % and the
//! hold at 85 % lift success. The screens read them over the mean of episodes 901–1,000; here a
//! dot is one episode, so they are guides, not verdicts. Trials whose rows did not measure the
//! grasp (a worker older than the measure) are left out, and the figure says how many.

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::canvas::{self, Area, DrawResult, Glyph, LegendEntry, Marks, TactileGrid, FONT};
use crate::palette::{curriculum_colour, curriculum_colour_hex, curriculum_label, curriculum_rank};
use crate::{FigureData, FigureError, TrialPoint};

const PANEL_W: u32 = 440;
const PANEL_H: u32 = 440;
/// The strip under the panels that says how many trials were left out.
const NOTE_H: u32 = 26;
/// Mean grasp that counts as a grasp in the screens (%).
const GRASP_PCT: f64 = 50.0;
/// Mean lift success that counts as a hold in the screens (%).
const HOLD_PCT: f64 = 85.0;
/// Both axes are percentages; a little room past 0 and 100 keeps dots there whole.
const AXIS: std::ops::Range<f64> = -3.0..103.0;

/// The guides' light grey.
const GUIDE: RGBColor = RGBColor(150, 150, 150);

pub(crate) fn render(data: &FigureData) -> Result<String, FigureError> {
    let drawable = data.finals.iter().filter(|p| p.lift_success_pct.is_finite());
    let (measured, unmeasured): (Vec<&TrialPoint>, Vec<&TrialPoint>) = drawable.partition(|p| p.grasp_pct.is_some_and(f64::is_finite));
    if measured.is_empty() {
        return Err(FigureError::NoData);
    }
    let layout = TactileGrid::of(&measured, |p| [&p.object, &p.lr_schedule, &p.tactile, &p.curriculum]);
    let (rows, tactiles, curricula) = (&layout.rows, &layout.tactiles, &layout.curricula);

    let cols = tactiles.len() as u32;
    let note_h = if unmeasured.is_empty() { 0 } else { NOTE_H };
    let size = (cols * PANEL_W + 20, canvas::TITLE_H + canvas::LEGEND_H + rows.len() as u32 * PANEL_H + note_h);
    let mut legend: Vec<LegendEntry> =
        curricula.iter().map(|c| LegendEntry { colour: curriculum_colour(c), glyph: Glyph::Dot, text: curriculum_label(c) }).collect();
    legend.push(LegendEntry { colour: GUIDE, glyph: Glyph::Line, text: "guides: grasp 50 %, hold 85 %".into() });
    let title = canvas::title_text(data, "hold vs juggle: final lift success vs grasp per trial");

    canvas::render_svg("hold", data.complete, size, |root, marks| {
        let body = canvas::header(root, &title, &legend, marks)?;
        let (_, body_h) = body.dim_in_pixel();
        let (grid, note) = body.split_vertically(body_h - note_h);
        let panels = grid.margin(0, 0, 10, 10).split_evenly((rows.len(), cols as usize));
        for (r, (object, schedule)) in rows.iter().enumerate() {
            for (c, tactile) in tactiles.iter().enumerate() {
                let in_cell = |p: &&&TrialPoint| &p.object == object && &p.lr_schedule == schedule && &p.tactile == tactile;
                let mut pts: Vec<&TrialPoint> = measured.iter().filter(in_cell).copied().collect();
                pts.sort_by_key(|p| (curriculum_rank(&p.curriculum), p.trial_id));
                let left_out = unmeasured.iter().filter(in_cell).count();
                let caption = layout.caption(tactile, object, schedule);
                let panel = Panel { caption: &caption, object, schedule, tactile, left_out };
                draw_panel(&panels[r * cols as usize + c], marks, &panel, &pts)?;
            }
        }
        if !unmeasured.is_empty() {
            left_out_note(&note, marks, unmeasured.len())?;
        }
        Ok(())
    })
}

struct Panel<'a> {
    caption: &'a str,
    object: &'a str,
    schedule: &'a str,
    tactile: &'a str,
    /// Trials of this panel without a measured grasp.
    left_out: usize,
}

fn draw_panel(area: &Area, marks: &mut Marks, panel: &Panel, pts: &[&TrialPoint]) -> DrawResult {
    let Panel { object, schedule, tactile, .. } = *panel;
    let (count, left_out) = (pts.len().to_string(), panel.left_out.to_string());
    marks.open(
        area,
        &[
            ("class", "hold-panel"),
            ("data-object", object),
            ("data-lr-schedule", schedule),
            ("data-tactile", tactile),
            ("data-trials", &count),
            ("data-left-out", &left_out),
        ],
    )?;
    let mut chart = ChartBuilder::on(area)
        .caption(panel.caption, (FONT, 18))
        .margin(8)
        .x_label_area_size(44)
        .y_label_area_size(54)
        .build_cartesian_2d(AXIS, AXIS)?;
    canvas::mesh(&mut chart, "grasp (% of steps in band, ≥ 2 fingers on the ball)", "lift success (% of steps in band)").draw()?;

    let guide = ShapeStyle { color: GUIDE.to_rgba(), filled: false, stroke_width: 1 };
    let label = TextStyle::from((FONT, 11)).color(&GUIDE);
    marks.open(area, &[("class", "guide"), ("data-guide", "grasp"), ("data-at", "50")])?;
    chart.draw_series(DashedLineSeries::new([(GRASP_PCT, AXIS.start), (GRASP_PCT, AXIS.end)], 6, 4, guide))?;
    chart.draw_series([EmptyElement::at((GRASP_PCT, AXIS.end)) + Text::new("grasp 50 %", (4, 3), label.pos(Pos::new(HPos::Left, VPos::Top)))])?;
    marks.close(area)?;
    marks.open(area, &[("class", "guide"), ("data-guide", "hold"), ("data-at", "85")])?;
    chart.draw_series(DashedLineSeries::new([(AXIS.start, HOLD_PCT), (AXIS.end, HOLD_PCT)], 6, 4, guide))?;
    chart.draw_series([EmptyElement::at((AXIS.end, HOLD_PCT)) + Text::new("hold 85 %", (-4, -3), label.pos(Pos::new(HPos::Right, VPos::Bottom)))])?;
    marks.close(area)?;

    for p in pts {
        let grasp = p.grasp_pct.unwrap_or(f64::NAN);
        let (trial, seed, grasp_text, lift_text) = (p.trial_id.to_string(), p.seed.to_string(), grasp.to_string(), p.lift_success_pct.to_string());
        marks.open(
            area,
            &[
                ("class", "trial-dot"),
                ("data-trial", &trial),
                ("data-curriculum", &p.curriculum),
                ("data-tactile", &p.tactile),
                ("data-object", &p.object),
                ("data-lr-schedule", &p.lr_schedule),
                ("data-seed", &seed),
                ("data-colour", curriculum_colour_hex(&p.curriculum)),
                ("data-grasp-pct", &grasp_text),
                ("data-lift-success-pct", &lift_text),
            ],
        )?;
        chart.draw_series([Circle::new((grasp, p.lift_success_pct), 5, curriculum_colour(&p.curriculum).mix(0.75).filled())])?;
        marks.close(area)?;
    }
    marks.close(area)?;
    Ok(())
}

/// The line under the panels that says how many trials had no measured grasp.
fn left_out_note(area: &Area, marks: &mut Marks, n: usize) -> DrawResult {
    let count = n.to_string();
    marks.open(area, &[("class", "left-out"), ("data-trials", &count)])?;
    let (w, h) = area.dim_in_pixel();
    let trials = if n == 1 { "1 trial".to_string() } else { format!("{n} trials") };
    let text = format!("{trials} left out: no grasp measured (rows of a worker older than the measure)");
    area.draw_text(
        &text,
        &TextStyle::from((FONT, 13)).color(&RGBColor(90, 90, 90)).pos(Pos::new(HPos::Center, VPos::Center)),
        (w as i32 / 2, h as i32 / 2),
    )?;
    marks.close(area)?;
    Ok(())
}
