//! The study's figures (specification §6, docs/specification.md) as SVG strings, drawn with
//! plotters from plain data.
//!
//! **Architecture Invariant:** no I/O, no SQL, no HTTP. The server gathers a [`FigureData`]
//! from its aggregates and asks for a figure by name; the dashboard shows the same SVGs.
//!
//! Every figure uses [`curriculum_colour`] for a curriculum, the paper's labels
//! ("C1 [L | L+R]"), axes with units and a legend; a running sweep's figures say "data so far
//! (running)" in their title. The SVG root carries `class="wadd-figure"` and
//! `data-figure`/`data-complete`, and the drawn things a reader looks for are `<g>` groups
//! with classes and data attributes (e.g. one `g.curriculum-path[data-curriculum]` per
//! curriculum per Waddington panel), so the dashboard and its tests can find them.

use thiserror::Error;

mod boxplots;
mod canvas;
mod hold;
mod joint;
pub mod palette;
mod reliable;
mod scheduler;
mod violins;
mod waddington;

pub use boxplots::BoxStats;
pub use palette::{curriculum_colour, curriculum_colour_hex, curriculum_label, tactile_label, BAND_HEX, CURRICULUM_COLOURS, EXTRA_COLOURS};
pub use scheduler::episodes_to_band_after_switch;
pub use violins::violin_density;
pub use waddington::{waddington_paths, Path, PathPoint};

/// Half-width of the desired lift band (mm).
pub(crate) const BAND_HALF_WIDTH_MM: f64 = experiment::LIFT_BAND_HALF_WIDTH_MM;

/// One trial's metrics at one episode (a checkpoint episode, or its last episode). The
/// coordinator's summary lists its final points in this same shape (hence `Serialize`).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct TrialPoint {
    pub trial_id: i64,
    /// The sweep variant ("" when the sweep lists none). Figures draw one variant at a time.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub variant: String,
    /// Curriculum id (C1–C5 or a user's own).
    pub curriculum: String,
    /// "none", "3d", "normal" or "binary".
    pub tactile: String,
    /// Object id (O1–O4 or a user's own).
    pub object: String,
    pub seed: u64,
    /// "constant", "linear" or "piecewise".
    pub lr_schedule: String,
    /// 1-based episode.
    pub episode: u32,
    pub cumulative_reward: f64,
    pub mean_lift_mm: f64,
    pub lift_success_pct: f64,
    pub rotations: f64,
    /// Steps in the band with at least two fingers on the ball (%): a hold, not a ball batted
    /// or juggled through the band. None (null) where the trial's rows did not measure it
    /// (rows of a worker older than the measure).
    pub grasp_pct: Option<f64>,
    /// The object's desired lift (mm), so lift distance from desired can be drawn.
    pub desired_lift_mm: f64,
}

/// Mean and standard deviation of the mean lift over trials at one episode, for one group
/// (used by the scheduler comparison, specification §6).
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeBand {
    pub curriculum: String,
    pub tactile: String,
    pub object: String,
    pub lr_schedule: String,
    pub episode: u32,
    pub count: u64,
    pub mean_lift_mm: f64,
    pub sd_lift_mm: f64,
    pub desired_lift_mm: f64,
}

/// One trial of an adaptive curriculum and the switches it made (episodes done at each; the
/// coordinator replays the worker's rule over the trial's rows).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct TrialSwitches {
    pub trial_id: i64,
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub variant: String,
    pub curriculum: String,
    pub tactile: String,
    pub object: String,
    pub seed: u64,
    pub lr_schedule: String,
    pub switch_episodes: Vec<u32>,
}

/// Everything the figures of one sweep are drawn from.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FigureData {
    pub sweep_name: String,
    /// False while the sweep is still running: figures then say "data so far".
    pub complete: bool,
    /// Episodes per trial.
    pub episodes_total: u32,
    /// 1-based episodes after which the curriculum switches (e.g. [1000] → first episode of the
    /// new phase is 1001).
    pub switch_after_episodes: Vec<u32>,
    /// Trials of adaptive curricula, each with its own switches (marked on its cell's path).
    pub trial_switches: Vec<TrialSwitches>,
    /// Per trial, the metrics at each checkpoint episode reached (e.g. 250, 500, …), including
    /// the trial's last episode.
    pub checkpoints: Vec<TrialPoint>,
    /// Per trial, the metrics at the latest episode it has reached.
    pub finals: Vec<TrialPoint>,
    /// Per-episode mean lift bands, per group (may be empty when the sweep has one schedule).
    pub lift_bands: Vec<EpisodeBand>,
}

/// The figures of specification §6, and the hold-vs-juggle plane.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Figure {
    /// Fig. 2: mean (rotations, lift success %) paths per curriculum, a panel per tactile mode.
    Waddington,
    /// Fig. 3: final mean lift vs rotations per trial, coloured by cumulative reward.
    Joint,
    /// Fig. 4: boxplots of cumulative reward at each checkpoint episode.
    RewardBoxplots,
    /// Fig. 5: violins of final lift distance from desired and final rotations, per object.
    Violins,
    /// Fig. 7: mean lift ± 1 s.d. per LR schedule.
    Scheduler,
    /// Not in the paper: the hold-vs-juggle plane, final lift success vs grasp per trial, a
    /// panel per tactile mode.
    Hold,
    /// Not in the paper: the interquartile mean of final lift success and rotations per
    /// curriculum with 95 % bootstrap intervals (rliable's aggregate), a panel per tactile mode.
    Reliable,
}

impl Figure {
    pub const ALL: [Figure; 7] =
        [Figure::Waddington, Figure::Joint, Figure::RewardBoxplots, Figure::Violins, Figure::Scheduler, Figure::Hold, Figure::Reliable];

    /// The file stem used in URLs: `waddington`, `joint`, `reward-boxplots`, `violins`,
    /// `scheduler`, `hold`, `reliable`.
    pub fn name(self) -> &'static str {
        match self {
            Figure::Waddington => "waddington",
            Figure::Joint => "joint",
            Figure::RewardBoxplots => "reward-boxplots",
            Figure::Violins => "violins",
            Figure::Scheduler => "scheduler",
            Figure::Hold => "hold",
            Figure::Reliable => "reliable",
        }
    }

    pub fn parse(name: &str) -> Option<Self> {
        Self::named(name.strip_suffix(".svg").unwrap_or(name))
    }

    /// The figure called `name` exactly (no `.svg`).
    pub fn named(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|f| f.name() == name)
    }
}

#[derive(Debug, Error)]
pub enum FigureError {
    #[error("no data to draw yet")]
    NoData,
    #[error("drawing failed: {0}")]
    Draw(String),
}

/// Draws one figure as an SVG document. [`FigureError::NoData`] when the data holds nothing
/// the figure is drawn from (no checkpoints, no finals, no lift bands for the scheduler, or no
/// final with a measured grasp for the hold figure).
pub fn render(figure: Figure, data: &FigureData) -> Result<String, FigureError> {
    match figure {
        Figure::Waddington => waddington::render(data),
        Figure::Joint => joint::render(data),
        Figure::RewardBoxplots => boxplots::render(data),
        Figure::Violins => violins::render(data),
        Figure::Scheduler => scheduler::render(data),
        Figure::Hold => hold::render(data),
        Figure::Reliable => reliable::render(data),
    }
}
