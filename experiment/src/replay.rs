//! Replays: one evaluation episode of a trial's policy after a checkpoint, as the worker
//! uploads it (`PUT /api/leases/{id}/replays/{episode}`) and the dashboard animates it.
//!
//! The episode runs the policy's mean action in a fresh world built from the trial's spec,
//! reset with [`EVAL_SEED`], so `waddington sim --controller policy --trial-spec SPEC --seed
//! EVAL_SEED` reproduces it. Frames are kept every [`REPLAY_EVERY_STEPS`]-th control step (and
//! the last), as f32 in [`REPLAY_COLUMNS`] order: a 1,000-step episode is 200 frames × 19
//! values, about 63 kB of JSON (measured: 320 bytes a frame, 0.4 kB of the rest).

use serde::{Deserialize, Serialize};

use crate::sweep::FieldError;

/// Reset seed of every evaluation episode (any fixed value: the same world each time, so the
/// checkpoints' replays differ only by the policy).
pub const EVAL_SEED: u64 = 0x5EED;

/// A frame is kept every this many control steps (50 ms at the specification's 10 ms), and the last.
pub const REPLAY_EVERY_STEPS: u32 = 5;

/// What each frame holds, by the names of `sim`'s trace columns (SI units: m, rad, N):
/// the ball's x, z and unwrapped θ, the palm's height, the six hinge angles, and each pad's
/// force in its own frame (t1 along the distal link toward the tip, t2 along the hinge axis,
/// n inward, positive when pressing).
pub const REPLAY_COLUMNS: [&str; 19] = [
    "ball_x",
    "ball_z",
    "ball_theta",
    "palm_z",
    "q1_index",
    "q2_index",
    "q1_middle",
    "q2_middle",
    "q1_thumb",
    "q2_thumb",
    "pad_index_t1",
    "pad_index_t2",
    "pad_index_n",
    "pad_middle_t1",
    "pad_middle_t2",
    "pad_middle_n",
    "pad_thumb_t1",
    "pad_thumb_t2",
    "pad_thumb_n",
];

/// What the dashboard needs to draw the hand and ball in the x–z plane (m), from the trial's
/// world and ball.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReplayGeometry {
    pub palm_radius_m: f64,
    pub palm_thickness_m: f64,
    pub link_length_m: f64,
    pub link_radius_m: f64,
    /// The pad is the distal link from this distance from its hinge to the tip.
    pub pad_start_m: f64,
    /// Each finger's base hinge in the palm frame, (x, z): index, middle, thumb.
    pub finger_bases_m: [[f64; 2]; 3],
    /// +1 when a positive hinge angle swings the finger toward the palm's centre (per finger).
    pub closing_sign: [f64; 3],
    pub ball_radius_m: f64,
    /// The band of ball-centre heights counted as lift success, [low, high].
    pub lift_band_z_m: [f64; 2],
}

/// One evaluation episode, downsampled. `F` is how its frames are held: as values (the worker,
/// the readers) or, for an upload the coordinator stores as received, as [`CheckedFrames`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Replay<F = Vec<Vec<f32>>> {
    /// Training episodes done when the policy was taken (1-based, as the checkpoint's).
    pub episode: u32,
    pub eval_seed: u64,
    /// Control steps of the evaluation episode.
    pub steps: u32,
    /// Control step (s).
    pub control_dt_s: f64,
    /// Frame k is after control step `every`·(k+1), except that the last is after `steps`.
    pub every: u32,
    pub lift_success_pct: f64,
    pub rotations: f64,
    pub mean_lift_mm: f64,
    pub geometry: ReplayGeometry,
    /// Equal to [`REPLAY_COLUMNS`].
    pub columns: Vec<String>,
    pub frames: F,
}

/// What [`Replay::validate`] needs of the frames.
pub trait Frames {
    fn count(&self) -> usize;
    /// The first frame that does not hold [`REPLAY_COLUMNS`]`.len()` finite values.
    fn first_bad(&self) -> Option<usize>;
}

impl Frames for Vec<Vec<f32>> {
    fn count(&self) -> usize {
        self.len()
    }
    fn first_bad(&self) -> Option<usize> {
        self.iter().position(|f| f.len() != REPLAY_COLUMNS.len() || f.iter().any(|v| !v.is_finite()))
    }
}

/// A replay's frames checked as they are parsed and counted, never held: a frame that is not
/// [`REPLAY_COLUMNS`]`.len()` finite numbers ends the parse there, so an upload of the wrong
/// shape costs its text and nothing more, whatever its size.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CheckedFrames(pub usize);

impl Frames for CheckedFrames {
    fn count(&self) -> usize {
        self.0
    }
    fn first_bad(&self) -> Option<usize> {
        None
    }
}

impl<'de> Deserialize<'de> for CheckedFrames {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::{Error, SeqAccess, Visitor};
        struct Frame;
        impl<'de> Deserialize<'de> for Frame {
            fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                d.deserialize_seq(Frame)
            }
        }
        impl<'de> Visitor<'de> for Frame {
            type Value = Frame;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                write!(f, "an array of {} finite numbers", REPLAY_COLUMNS.len())
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Frame, A::Error> {
                let mut n = 0;
                while let Some(v) = seq.next_element::<f32>()? {
                    n += 1;
                    if n > REPLAY_COLUMNS.len() || !v.is_finite() {
                        return Err(A::Error::invalid_value(serde::de::Unexpected::Float(v as f64), &self));
                    }
                }
                if n != REPLAY_COLUMNS.len() {
                    return Err(A::Error::invalid_length(n, &self));
                }
                Ok(Frame)
            }
        }
        struct All;
        impl<'de> Visitor<'de> for All {
            type Value = CheckedFrames;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("an array of frames")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<CheckedFrames, A::Error> {
                let mut n = 0;
                while seq.next_element::<Frame>()?.is_some() {
                    n += 1;
                }
                Ok(CheckedFrames(n))
            }
        }
        d.deserialize_seq(All)
    }
}

/// Frames of an episode of `steps` control steps: every `every`-th step and the last.
pub fn frame_steps(steps: u32, every: u32) -> impl Iterator<Item = u32> {
    let every = every.max(1);
    (1..=steps).filter(move |s| s % every == 0 || *s == steps)
}

impl<F: Frames> Replay<F> {
    /// Checks the replay against the trial it claims to belong to (`episodes` training
    /// episodes); one entry per bad field, named by JSON path.
    pub fn validate(&self, episodes: u32) -> Vec<FieldError> {
        let mut errors = Vec::new();
        let mut bad = |field: &str, message: String| errors.push(FieldError { field: field.to_string(), message });
        if self.episode == 0 || self.episode > episodes {
            bad("episode", format!("must be 1 to {episodes}, got {}", self.episode));
        }
        if self.steps == 0 || self.steps > 100_000 {
            bad("steps", format!("must be 1 to 100000, got {}", self.steps));
        }
        if self.every == 0 || self.every > 1000 {
            bad("every", format!("must be 1 to 1000, got {}", self.every));
        }
        if !(self.control_dt_s > 0.0 && self.control_dt_s < 10.0) {
            bad("control_dt_s", format!("must be in (0, 10) s, got {}", self.control_dt_s));
        }
        if !(0.0..=100.0).contains(&self.lift_success_pct) {
            bad("lift_success_pct", format!("must be in [0, 100], got {}", self.lift_success_pct));
        }
        for (name, v) in [("rotations", self.rotations), ("mean_lift_mm", self.mean_lift_mm)] {
            if !v.is_finite() || v.abs() > 1e9 {
                bad(name, format!("must be finite and at most 1e9 in size, got {v}"));
            }
        }
        let g = &self.geometry;
        let lengths = [g.palm_radius_m, g.palm_thickness_m, g.link_length_m, g.link_radius_m, g.pad_start_m, g.ball_radius_m];
        let coords = g.finger_bases_m.iter().flatten().chain(&g.closing_sign).chain(&g.lift_band_z_m);
        if lengths.iter().any(|v| !(v.is_finite() && (0.0..=1.0).contains(v))) || coords.into_iter().any(|v| !(v.is_finite() && v.abs() <= 1.0)) {
            bad("geometry", "every length must be in [0, 1] m and every coordinate finite and within ±1".to_string());
        }
        if self.columns.iter().map(String::as_str).ne(REPLAY_COLUMNS) {
            bad("columns", format!("must be {REPLAY_COLUMNS:?}"));
        }
        let want = if self.every > 0 { frame_steps(self.steps, self.every).count() } else { 0 };
        if self.frames.count() != want {
            bad("frames", format!("{} steps every {} make {want} frames, got {}", self.steps, self.every, self.frames.count()));
        }
        if let Some(i) = self.frames.first_bad() {
            bad(&format!("frames[{i}]"), format!("must hold {} finite values", REPLAY_COLUMNS.len()));
        }
        errors
    }
}

/// One replay as `GET /api/trials/{id}/replays` lists it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReplayListing {
    pub episode: u32,
    pub lift_success_pct: f64,
    pub rotations: f64,
    pub mean_lift_mm: f64,
    pub frames: u32,
    /// Whether the policy that played it can be downloaded (the trial's final one).
    pub has_policy: bool,
}
