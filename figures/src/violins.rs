//! Fig. 5: violins of the final performance per object: lift as the distance from the desired
//! lift (mm, the green box is the ±4 mm band) and completed rotations, one violin per
//! curriculum × tactile mode over trials at their latest episode. The shape is a Gaussian
//! kernel density estimate (Silverman's bandwidth) cut one bandwidth beyond the data; the
//! white bar is the interquartile range and the black tick the median.

use plotters::prelude::*;

use crate::canvas::{self, band_colour, Area, DrawResult, Glyph, LegendEntry, Marks, FONT};
use crate::palette::{curriculum_colour, curriculum_rank, schedule_rank, tactile_label, tactile_rank};
use crate::{FigureData, FigureError, TrialPoint};

const PANEL_W: u32 = 560;
const PANEL_H: u32 = 340;
/// Fill opacity per tactile mode, in paper order, so the modes read apart in one colour.
const TACTILE_ALPHA: [f64; 4] = [0.30, 0.75, 0.50, 0.95];

/// A density estimate on a grid: (value, density) pairs, or a single value when the sample
/// has no spread.
pub fn violin_density(values: &[f64]) -> Vec<(f64, f64)> {
    let values: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    let d = experiment::stats::Describe::of(&values);
    if values.is_empty() {
        return Vec::new();
    }
    let bw = 1.06 * d.sd * (values.len() as f64).powf(-0.2);
    if bw.is_nan() || bw <= 1e-9 {
        return vec![(d.mean, 1.0)];
    }
    let lo = values.iter().copied().fold(f64::INFINITY, f64::min) - bw;
    let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max) + bw;
    let n = 60;
    let norm = 1.0 / (values.len() as f64 * bw * (2.0 * std::f64::consts::PI).sqrt());
    (0..=n)
        .map(|i| {
            let y = lo + (hi - lo) * i as f64 / n as f64;
            let dens: f64 = values.iter().map(|v| (-0.5 * ((y - v) / bw).powi(2)).exp()).sum::<f64>() * norm;
            (y, dens)
        })
        .collect()
}

#[derive(Clone, Copy)]
enum Measure {
    LiftDistance,
    Rotations,
}

impl Measure {
    fn value(self, p: &TrialPoint) -> f64 {
        match self {
            Measure::LiftDistance => p.mean_lift_mm - p.desired_lift_mm,
            Measure::Rotations => p.rotations.max(0.0),
        }
    }
    fn name(self) -> &'static str {
        match self {
            Measure::LiftDistance => "lift-distance",
            Measure::Rotations => "rotations",
        }
    }
    fn axis(self) -> &'static str {
        match self {
            Measure::LiftDistance => "lift − desired lift (mm)",
            Measure::Rotations => "completed rotations (turns)",
        }
    }
    fn caption(self) -> &'static str {
        match self {
            Measure::LiftDistance => "Lift",
            Measure::Rotations => "Rotation",
        }
    }
}

pub(crate) fn render(data: &FigureData) -> Result<String, FigureError> {
    let pts: Vec<&TrialPoint> =
        data.finals.iter().filter(|p| p.mean_lift_mm.is_finite() && p.rotations.is_finite() && p.desired_lift_mm.is_finite()).collect();
    if pts.is_empty() {
        return Err(FigureError::NoData);
    }
    let rows: Vec<(String, String)> =
        canvas::distinct(&pts, |p| (p.object.clone(), schedule_rank(&p.lr_schedule))).into_iter().map(|(o, (_, s))| (o, s)).collect();
    let several_schedules = canvas::distinct(&pts, |p| p.lr_schedule.clone()).len() > 1;
    let curricula: Vec<String> = canvas::distinct(&pts, |p| curriculum_rank(&p.curriculum)).into_iter().map(|(_, c)| c).collect();
    let tactiles: Vec<String> = canvas::distinct(&pts, |p| tactile_rank(&p.tactile)).into_iter().map(|(_, t)| t).collect();

    let size = (2 * PANEL_W + 20, canvas::TITLE_H + canvas::LEGEND_H + rows.len() as u32 * PANEL_H);
    let mut legend: Vec<LegendEntry> = tactiles
        .iter()
        .enumerate()
        .map(|(i, t)| LegendEntry {
            colour: canvas::on_white(RGBColor(60, 60, 60), TACTILE_ALPHA[i.min(3)]),
            glyph: Glyph::Box,
            text: format!("{} ({})", tactile_label(t), if i == 0 { "light" } else { "dark" }),
        })
        .collect();
    legend.push(LegendEntry { colour: band_colour(), glyph: Glyph::Box, text: "desired lift ± 4 mm".into() });
    let title = canvas::title_text(data, "final lift and rotations per object");

    canvas::render_svg("violins", data.complete, size, |root, marks| {
        let body = canvas::header(root, &title, &legend, marks)?;
        let panels = body.margin(0, 0, 10, 10).split_evenly((rows.len(), 2));
        for (r, (object, schedule)) in rows.iter().enumerate() {
            let in_row: Vec<&TrialPoint> = pts.iter().copied().filter(|p| &p.object == object && &p.lr_schedule == schedule).collect();
            for (c, measure) in [Measure::LiftDistance, Measure::Rotations].into_iter().enumerate() {
                let caption = canvas::panel_caption(&format!("{} · {object}", measure.caption()), object, false, schedule, several_schedules);
                let groups = Groups { curricula: &curricula, tactiles: &tactiles };
                let panel = Panel { caption: &caption, object, schedule, measure };
                draw_panel(root, &panels[r * 2 + c], marks, &panel, &in_row, &groups)?;
            }
        }
        Ok(())
    })
}

struct Groups<'a> {
    curricula: &'a [String],
    tactiles: &'a [String],
}

struct Panel<'a> {
    caption: &'a str,
    object: &'a str,
    schedule: &'a str,
    measure: Measure,
}

/// One violin: its slot, sample and density outline.
struct Violin {
    curriculum: usize,
    tactile: usize,
    sample: Vec<f64>,
    density: Vec<(f64, f64)>,
}

fn draw_panel(root: &Area, area: &Area, marks: &mut Marks, panel: &Panel, pts: &[&TrialPoint], groups: &Groups) -> DrawResult {
    let measure = panel.measure;
    marks.open(
        area,
        &[("class", "violin-panel"), ("data-object", panel.object), ("data-lr-schedule", panel.schedule), ("data-measure", measure.name())],
    )?;
    let mut violins = Vec::new();
    for (ci, curriculum) in groups.curricula.iter().enumerate() {
        for (ti, tactile) in groups.tactiles.iter().enumerate() {
            let sample: Vec<f64> = pts.iter().filter(|p| &p.curriculum == curriculum && &p.tactile == tactile).map(|p| measure.value(p)).collect();
            if sample.is_empty() {
                continue;
            }
            let mut density = violin_density(&sample);
            if let Measure::Rotations = measure {
                // Rotations are clipped at 0, so no density below it.
                density.retain(|&(y, _)| y >= 0.0);
            }
            violins.push(Violin { curriculum: ci, tactile: ti, sample, density });
        }
    }
    let extent = violins.iter().flat_map(|v| v.sample.iter().copied().chain(v.density.iter().map(|d| d.0)));
    let lo = extent.clone().fold(f64::INFINITY, f64::min);
    let hi = extent.fold(f64::NEG_INFINITY, f64::max);
    let y_range = match measure {
        Measure::LiftDistance => canvas::padded(lo.min(-crate::BAND_HALF_WIDTH_MM), hi.max(crate::BAND_HALF_WIDTH_MM), 1.0),
        // Rotations are clipped at 0: the axis starts there.
        Measure::Rotations => {
            let r = canvas::padded(0.0, hi.max(0.0), 0.05);
            (-0.02 * r.end)..r.end
        }
    };
    let k = groups.curricula.len();
    let mut chart = ChartBuilder::on(area)
        .caption(panel.caption, (FONT, 17))
        .margin(8)
        .x_label_area_size(46)
        .y_label_area_size(54)
        .build_cartesian_2d(-0.5..(k as f64 - 0.5), y_range)?;
    canvas::mesh(&mut chart, "curriculum", measure.axis()).x_labels(0).disable_x_mesh().draw()?;
    if let Measure::LiftDistance = measure {
        let band = [(-0.5, -crate::BAND_HALF_WIDTH_MM), (k as f64 - 0.5, crate::BAND_HALF_WIDTH_MM)];
        chart.draw_series([Rectangle::new(band, band_colour().mix(0.15).filled())])?;
        chart.draw_series([Rectangle::new(band, band_colour().stroke_width(2))])?;
    }
    let labels: Vec<_> = groups
        .curricula
        .iter()
        .enumerate()
        .map(|(ci, c)| (chart.backend_coord(&(ci as f64, chart.y_range().start)), c.clone(), curriculum_colour(c)))
        .collect();
    let slot = 0.84 / groups.tactiles.len() as f64;
    for v in &violins {
        let curriculum = &groups.curricula[v.curriculum];
        let tactile = &groups.tactiles[v.tactile];
        let colour = curriculum_colour(curriculum);
        let centre = v.curriculum as f64 - 0.42 + slot * (v.tactile as f64 + 0.5);
        let n = v.sample.len().to_string();
        marks.open(area, &[("class", "violin"), ("data-curriculum", curriculum), ("data-tactile", tactile), ("data-trials", &n)])?;
        let alpha = TACTILE_ALPHA[v.tactile.min(3)];
        if v.density.len() > 1 {
            let peak = v.density.iter().map(|d| d.1).fold(0.0, f64::max);
            let half = slot * 0.46;
            let mut outline: Vec<(f64, f64)> = v.density.iter().map(|&(y, d)| (centre + half * d / peak, y)).collect();
            outline.extend(v.density.iter().rev().map(|&(y, d)| (centre - half * d / peak, y)));
            chart.draw_series([Polygon::new(outline.clone(), colour.mix(alpha).filled())])?;
            outline.push(outline[0]);
            chart.draw_series([PathElement::new(outline, colour.stroke_width(1))])?;
        }
        if let Some([_, q1, median, q3, _]) = experiment::stats::quartiles(&v.sample) {
            let w = slot * 0.06;
            chart.draw_series([Rectangle::new([(centre - w, q1), (centre + w, q3)], WHITE.mix(0.9).filled())])?;
            chart.draw_series([PathElement::new(vec![(centre - slot * 0.2, median), (centre + slot * 0.2, median)], BLACK.stroke_width(2))])?;
        }
        marks.close(area)?;
    }
    canvas::category_labels(root, &labels)?;
    marks.close(area)?;
    Ok(())
}
