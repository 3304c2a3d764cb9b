//! Fig. 2: the Waddington trajectories. Per object × tactile mode × curriculum, the mean over
//! trials of (completed rotations, lift success %) at each checkpoint episode, drawn as an
//! arrowed path in the direction of increasing episodes; one panel per tactile mode (a row per
//! object and per LR schedule when there are several). Negative rotations are clipped to 0 before averaging.

use std::collections::BTreeMap;

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::canvas::{self, arrowhead, diamond, Area, DrawResult, Glyph, LegendEntry, Marks, TactileGrid, FONT};
use crate::palette::{curriculum_colour, curriculum_colour_hex, curriculum_label, curriculum_rank, schedule_rank, tactile_rank};
use crate::{FigureData, FigureError, TrialPoint};

const PANEL_W: u32 = 480;
const PANEL_H: u32 = 420;

/// The mean of one group of trials at one checkpoint episode: one vertex of a path.
#[derive(Debug, Clone, PartialEq)]
pub struct PathPoint {
    pub episode: u32,
    /// Trials averaged.
    pub count: usize,
    /// Mean completed rotations, each trial's negatives clipped to 0.
    pub rotations: f64,
    pub lift_success_pct: f64,
}

/// One curriculum's path in one panel.
#[derive(Debug, Clone, PartialEq)]
pub struct Path {
    pub object: String,
    pub lr_schedule: String,
    pub tactile: String,
    pub curriculum: String,
    /// In increasing episode order.
    pub points: Vec<PathPoint>,
}

/// The paths of Fig. 2, ordered by object, LR schedule, tactile mode (paper order) and
/// curriculum.
pub fn waddington_paths(checkpoints: &[TrialPoint]) -> Vec<Path> {
    type Key = (String, (usize, String), (usize, String), (usize, String));
    let mut groups: BTreeMap<Key, BTreeMap<u32, (usize, f64, f64)>> = BTreeMap::new();
    for p in checkpoints {
        if !(p.rotations.is_finite() && p.lift_success_pct.is_finite()) {
            continue;
        }
        let key = (p.object.clone(), schedule_rank(&p.lr_schedule), tactile_rank(&p.tactile), curriculum_rank(&p.curriculum));
        let acc = groups.entry(key).or_default().entry(p.episode).or_insert((0, 0.0, 0.0));
        acc.0 += 1;
        acc.1 += p.rotations.max(0.0);
        acc.2 += p.lift_success_pct;
    }
    groups
        .into_iter()
        .map(|((object, (_, lr_schedule), (_, tactile), (_, curriculum)), by_episode)| Path {
            object,
            lr_schedule,
            tactile,
            curriculum,
            points: by_episode
                .into_iter()
                .map(|(episode, (n, rot, lift))| PathPoint { episode, count: n, rotations: rot / n as f64, lift_success_pct: lift / n as f64 })
                .collect(),
        })
        .collect()
}

pub(crate) fn render(data: &FigureData) -> Result<String, FigureError> {
    let paths = waddington_paths(&data.checkpoints);
    if paths.is_empty() {
        return Err(FigureError::NoData);
    }
    let layout = TactileGrid::of(&paths, |p| [&p.object, &p.lr_schedule, &p.tactile, &p.curriculum]);
    let (rows, tactiles, curricula) = (&layout.rows, &layout.tactiles, &layout.curricula);

    let all = paths.iter().flat_map(|p| &p.points);
    let max_rot = all.clone().map(|p| p.rotations).fold(0.0, f64::max);
    let max_lift = all.map(|p| p.lift_success_pct).fold(0.0, f64::max);
    // Small early-learning values keep a readable scale instead of a fixed minimum of turns.
    let x_range = 0.0..(max_rot * 1.12).max(0.05);
    let y_range = 0.0..if max_lift > 60.0 { 100.0 } else { (max_lift * 1.2).max(5.0) };

    let cols = tactiles.len() as u32;
    let row_count = rows.len() as u32;
    let size = (cols * PANEL_W + 20, canvas::TITLE_H + canvas::LEGEND_H + row_count * PANEL_H);
    let mut legend: Vec<LegendEntry> =
        curricula.iter().map(|c| LegendEntry { colour: curriculum_colour(c), glyph: Glyph::Line, text: curriculum_label(c) }).collect();
    if !data.switch_after_episodes.is_empty() || data.trial_switches.iter().any(|t| !t.switch_episodes.is_empty()) {
        legend.push(LegendEntry { colour: RGBColor(60, 60, 60), glyph: Glyph::Diamond, text: "curriculum switch".into() });
    }
    let title = canvas::title_text(data, "Waddington trajectories: lift success vs rotations over learning");

    canvas::render_svg("waddington", data.complete, size, |root, marks| {
        let body = canvas::header(root, &title, &legend, marks)?;
        let panels = body.margin(0, 0, 10, 10).split_evenly((rows.len(), cols as usize));
        for (r, (object, schedule)) in rows.iter().enumerate() {
            for (c, tactile) in tactiles.iter().enumerate() {
                let area = &panels[r * cols as usize + c];
                let in_panel: Vec<&Path> =
                    paths.iter().filter(|p| &p.object == object && &p.lr_schedule == schedule && &p.tactile == tactile).collect();
                let caption = layout.caption(tactile, object, schedule);
                let panel = Panel { caption: &caption, object, schedule, tactile };
                draw_panel(root, area, marks, &panel, &in_panel, data, x_range.clone(), y_range.clone())?;
            }
        }
        Ok(())
    })
}

struct Panel<'a> {
    caption: &'a str,
    object: &'a str,
    schedule: &'a str,
    tactile: &'a str,
}

#[allow(clippy::too_many_arguments)]
fn draw_panel(
    root: &Area,
    area: &Area,
    marks: &mut Marks,
    panel: &Panel,
    paths: &[&Path],
    data: &FigureData,
    x_range: std::ops::Range<f64>,
    y_range: std::ops::Range<f64>,
) -> DrawResult {
    let Panel { object, schedule, tactile, .. } = *panel;
    let count = paths.len().to_string();
    marks.open(
        area,
        &[("class", "waddington-panel"), ("data-object", object), ("data-lr-schedule", schedule), ("data-tactile", tactile), ("data-paths", &count)],
    )?;
    let mut chart = ChartBuilder::on(area)
        .caption(panel.caption, (FONT, 18))
        .margin(8)
        .x_label_area_size(44)
        .y_label_area_size(54)
        .build_cartesian_2d(x_range, y_range)?;
    canvas::mesh(&mut chart, "completed rotations per episode (turns)", "lift success (% of steps in band)").draw()?;

    let mut labels = Vec::new();
    for path in paths {
        let colour = curriculum_colour(&path.curriculum);
        let episodes: Vec<String> = path.points.iter().map(|p| p.episode.to_string()).collect();
        let id = format!("path-{object}-{schedule}-{tactile}-{}", path.curriculum);
        // The sweep's shared switches, and each trial's own where its curriculum is adaptive.
        let mut switches = data.switch_after_episodes.clone();
        switches.extend(
            data.trial_switches
                .iter()
                .filter(|t| {
                    t.curriculum == path.curriculum && t.tactile == path.tactile && t.object == path.object && t.lr_schedule == path.lr_schedule
                })
                .flat_map(|t| t.switch_episodes.iter().copied()),
        );
        let switch_marked = switch_checkpoints(&path.points, &switches);
        let mut marked: Vec<u32> = switch_marked.clone();
        marked.sort_unstable();
        marked.dedup();
        let marked: Vec<String> = marked.iter().map(u32::to_string).collect();
        marks.open(
            area,
            &[
                ("class", "curriculum-path"),
                ("id", &id),
                ("data-curriculum", &path.curriculum),
                ("data-object", object),
                ("data-lr-schedule", schedule),
                ("data-tactile", tactile),
                ("data-colour", curriculum_colour_hex(&path.curriculum)),
                ("data-episodes", &episodes.join(",")),
                ("data-switch-marks", &marked.join(",")),
            ],
        )?;
        let xy: Vec<(f64, f64)> = path.points.iter().map(|p| (p.rotations, p.lift_success_pct)).collect();
        chart.draw_series(LineSeries::new(xy.clone(), colour.stroke_width(2)))?;
        // Arrowheads a little past the middle of each segment, pointing to the later episode.
        for w in xy.windows(2) {
            let a = chart.backend_coord(&w[0]);
            let b = chart.backend_coord(&w[1]);
            let tip = (a.0 + ((b.0 - a.0) as f64 * 0.62) as i32, a.1 + ((b.1 - a.1) as f64 * 0.62) as i32);
            if let Some(head) = arrowhead(a, tip, 10.0) {
                root.draw(&Polygon::new(head, colour.filled()))?;
            }
        }
        for (p, &(x, y)) in path.points.iter().zip(&xy) {
            let at = chart.backend_coord(&(x, y));
            if switch_marked.contains(&p.episode) {
                root.draw(&Polygon::new(diamond(at, 7), colour.filled()))?;
                root.draw(&PathElement::new(
                    {
                        let mut d = diamond(at, 7);
                        d.push(d[0]);
                        d
                    },
                    BLACK.stroke_width(1),
                ))?;
            } else {
                root.draw(&Circle::new(at, 4, colour.filled()))?;
            }
            // Ends and the switch are labelled first, so they win where labels would overlap.
            let last = path.points.last().map(|q| q.episode) == Some(p.episode);
            let first = path.points.first().map(|q| q.episode) == Some(p.episode);
            let rank = if last {
                0
            } else if first {
                1
            } else if switch_marked.contains(&p.episode) {
                2
            } else {
                3
            };
            labels.push((rank, at, p.episode, colour));
        }
        marks.close(area)?;
    }
    draw_episode_labels(root, area, marks, labels)?;
    marks.close(area)?;
    Ok(())
}

/// Episode numbers beside the markers, skipping any that would overlap one already placed
/// (the naive SVG font is estimated at ~6 px per digit, 11 px high).
fn draw_episode_labels(root: &Area, area: &Area, marks: &mut Marks, mut labels: Vec<(u8, (i32, i32), u32, RGBColor)>) -> DrawResult {
    labels.sort_by_key(|l| l.0);
    marks.open(area, &[("class", "episode-labels")])?;
    let mut placed: Vec<(i32, i32, i32, i32)> = Vec::new();
    for (_, at, episode, colour) in labels {
        let text = episode.to_string();
        let (x0, y1) = (at.0 + 5, at.1 - 4);
        let rect = (x0, y1 - 11, x0 + 6 * text.len() as i32, y1);
        if placed.iter().any(|r| rect.0 < r.2 && r.0 < rect.2 && rect.1 < r.3 && r.1 < rect.3) {
            continue;
        }
        placed.push(rect);
        root.draw_text(&text, &TextStyle::from((FONT, 11)).color(&colour.mix(0.9)).pos(Pos::new(HPos::Left, VPos::Bottom)), (x0, y1))?;
    }
    marks.close(area)?;
    Ok(())
}

/// The checkpoint episodes to mark as the curriculum switch: for each switch, the last
/// checkpoint at or before it (when a later checkpoint exists, so the switch was passed).
fn switch_checkpoints(points: &[PathPoint], switches: &[u32]) -> Vec<u32> {
    switches
        .iter()
        .filter_map(|&s| {
            let before = points.iter().filter(|p| p.episode <= s).map(|p| p.episode).max()?;
            points.iter().any(|p| p.episode > s).then_some(before)
        })
        .collect()
}
