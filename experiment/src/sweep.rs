//! Sweeps: what a user asks for ([`SweepRequest`], as posted to the coordinator), the presets
//! (`paper`, `quick`), field-level validation into a resolved [`SweepDef`], and its expansion
//! into one [`TrialSpec`] per seed × object × tactile × curriculum × LR schedule.

use serde::{Deserialize, Serialize};

use crate::hypothesis::{self, Correction, Design, Hypothesis, Registration, SequentialRequest};
pub use crate::names::is_printable_id;
use crate::params::{self, Overrides};
use crate::{Curriculum, LrSchedule, ObjectSpec, PpoConfig, Profile, SimConfig, TactileMode, TrialSpec};

/// Most trials one sweep may expand into (the paper's study is 2,400).
pub const MAX_TRIALS: u64 = 10_000;
/// Most episodes one trial may have.
pub const MAX_EPISODES: u32 = 100_000;
/// Most control steps per episode.
pub const MAX_STEPS_PER_EPISODE: u32 = 100_000;
/// Most episode rows one sweep may produce (the paper's study is 4.8 million).
pub const MAX_EPISODE_ROWS: u64 = 100_000_000;
/// Largest seed accepted (seeds are stored as SQLite integers and fed to the RNG).
pub const MAX_SEED: u64 = 1 << 40;

/// A curriculum as named in a request: a preset id, or a custom phase list.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum CurriculumRef {
    Preset(String),
    Custom(Curriculum),
}

/// A string is a preset id; an object is read as a [`Curriculum`] whose error, if any, names the
/// field inside it (`phases[0]: unknown field ...`), which an untagged enum would not.
impl<'de> Deserialize<'de> for CurriculumRef {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        match serde_json::Value::deserialize(d)? {
            serde_json::Value::String(id) => Ok(CurriculumRef::Preset(id)),
            v @ serde_json::Value::Object(_) => serde_path_to_error::deserialize(v).map(CurriculumRef::Custom).map_err(|e| {
                let at = e.path().to_string();
                let inner = e.into_inner();
                D::Error::custom(if at == "." { inner.to_string() } else { format!("{at}: {inner}") })
            }),
            _ => Err(D::Error::custom("must be a preset id (C1 to C5, C1a, C5a) or a custom curriculum {\"id\", \"phases\"}")),
        }
    }
}

/// A ball as named in a request: a preset id, or a full spec.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum ObjectRef {
    Preset(String),
    Custom(ObjectSpec),
}

/// Seeds: a count n (seeds 1..=n) or an explicit list.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Seeds {
    Count(u64),
    List(Vec<u64>),
}

/// One value or a list of them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum OneOrMany<T> {
    One(T),
    Many(Vec<T>),
}

impl<T: Clone> OneOrMany<T> {
    fn to_vec(&self) -> Vec<T> {
        match self {
            OneOrMany::One(v) => vec![v.clone()],
            OneOrMany::Many(v) => v.clone(),
        }
    }
}

/// One study variant of a sweep: a profile and world/PPO overrides, crossed with every other
/// factor like a curriculum is. Its name is a column of the CSV and a grouping of the summary.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VariantRequest {
    pub name: Option<String>,
    /// Replaces the sweep's profile for this variant.
    pub profile: Option<String>,
    /// Laid over the sweep's `world` overrides, key by key.
    pub world: Option<Overrides>,
    /// Laid over the sweep's `ppo` overrides, key by key.
    pub ppo: Option<Overrides>,
}

/// A resolved variant: the world and learner its trials run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Variant {
    /// "" when the sweep lists no variants.
    pub name: String,
    pub profile: Profile,
    pub world: SimConfig,
    pub ppo: PpoConfig,
}

/// A sweep as posted by a user (`POST /api/sweeps`). Every field is optional here; validation
/// says which ones are missing.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepRequest {
    pub name: Option<String>,
    /// "paper" or "quick": the preset's values, overridden by the other fields present.
    pub preset: Option<String>,
    pub curricula: Option<Vec<CurriculumRef>>,
    pub tactile: Option<Vec<String>>,
    pub objects: Option<Vec<ObjectRef>>,
    pub seeds: Option<Seeds>,
    pub episodes: Option<u32>,
    pub steps_per_episode: Option<u32>,
    pub lr_schedule: Option<OneOrMany<String>>,
    /// The study profile (`paper`, `authors`, `lift`): the world and learner every trial starts
    /// from. Distinct from `preset`, which chooses the factors.
    pub profile: Option<String>,
    /// World fields (any of `SimConfig`'s) laid over the profile's.
    pub world: Option<Overrides>,
    /// PPO fields (any of `PpoConfig`'s) laid over the profile's.
    pub ppo: Option<Overrides>,
    /// Variants crossed with the other factors; none means one unnamed variant.
    pub variants: Option<Vec<VariantRequest>>,
    /// The worker checkpoints after every this many episodes.
    pub checkpoint_every: Option<u32>,
    /// The worker records an evaluation replay after every this many episodes, and always at
    /// the trial's end (0: at the end only). Default: five per trial.
    pub replay_every: Option<u32>,
    /// Per-phase scales of the piecewise LR scheduler (the paper's φ, η, …; default all 1).
    pub lr_phase_scales: Option<Vec<f64>>,
    /// Trials whose first phases are the same computation run them once, the others starting
    /// from its checkpoint at the boundary (`experiment::fork`). Default true; false runs every
    /// trial from its first episode.
    pub fork: Option<bool>,
    /// Start every trial from the trial of another sweep that computed the same first
    /// `episode` episodes, with that trial's checkpoint there and its rows up to there
    /// ([`StartFrom`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub start_from: Option<StartFrom>,
    /// Tags to find the sweep by (`GET /api/sweeps?tag=`); not part of what runs.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tags: Option<Vec<String>>,
    /// A free-text note on the sweep; not part of what runs.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
    /// Registered hypotheses (`experiment::hypothesis`): fixed at creation, decided by the
    /// coordinator at each look.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hypotheses: Option<Vec<Hypothesis>>,
    /// The family-wise error rate of the hypotheses (default 0.05).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub alpha: Option<f64>,
    /// `holm` (default) or `none`, across the hypotheses.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub correction: Option<Correction>,
    /// Looks and α spending; without it the hypotheses are decided once, when every trial is done.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sequential: Option<SequentialRequest>,
}

/// A sweep's tags and note: how a researcher finds and remembers it, changeable after it is
/// created (`PATCH /api/sweeps/{id}`), never part of its definition or of any trial.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Labels {
    /// Absent: unchanged (in a PATCH), none (at creation).
    pub tags: Option<Vec<String>>,
    pub note: Option<String>,
}

/// At most this many tags per sweep.
pub const MAX_TAGS: usize = 16;
/// A tag's longest length, in characters.
pub const MAX_TAG_CHARS: usize = 32;
/// A note's longest length, in characters.
pub const MAX_NOTE_CHARS: usize = 2000;

impl Labels {
    /// One [`FieldError`] per bad tag (`tags[i]`) or note: a tag is 1 to 32 letters, digits or
    /// `-_.:/`, each once, at most 16; a note at most 2,000 characters, no control characters
    /// other than newline and tab.
    pub fn validate(&self) -> Vec<FieldError> {
        let mut errors = Vec::new();
        let mut err = |field: String, message: String| errors.push(FieldError { field, message });
        let tags = self.tags.as_deref().unwrap_or_default();
        if tags.len() > MAX_TAGS {
            // One error for the list, not one per entry: a long list must not make a longer answer.
            err("tags".into(), format!("at most {MAX_TAGS} tags, got {}", tags.len()));
        }
        let checked = if tags.len() > MAX_TAGS { &[][..] } else { tags };
        for (i, tag) in checked.iter().enumerate() {
            let chars = tag.chars().count();
            if chars == 0 || chars > MAX_TAG_CHARS || !tag.chars().all(|c| c.is_ascii_alphanumeric() || "-_.:/".contains(c)) {
                err(format!("tags[{i}]"), format!("must be 1 to {MAX_TAG_CHARS} letters, digits or -_.:/, got {tag:?}"));
            } else if tags[..i].contains(tag) {
                err(format!("tags[{i}]"), format!("{tag:?} is listed twice"));
            }
        }
        if let Some(note) = &self.note {
            if note.chars().count() > MAX_NOTE_CHARS {
                err("note".into(), format!("at most {MAX_NOTE_CHARS} characters, got {}", note.chars().count()));
            } else if note.chars().any(|c| !crate::names::is_printable_char(c) && c != '\n' && c != '\t') {
                err("note".into(), "no control, line-separator, bidirectional or zero-width characters other than newline and tab".into());
            }
        }
        errors
    }
}

/// Replays a trial records by default (`replay_every` = episodes / this, rounded up), the last
/// at its end: enough to watch the policy change, ≈ 65 kB each at 1,000 steps.
pub const DEFAULT_REPLAYS_PER_TRIAL: u32 = 5;

/// The presets' names.
pub const PRESETS: [&str; 7] = ["paper", "paper-claims", "paper-lift", "paper-lift-kl", "paper-lift-norm", "paper-lift-wide", "quick"];

impl SweepRequest {
    /// The full study of specification §3–4: C1–C5 × none/3d × O1–O4 × 60 seeds × 2,000 episodes.
    pub fn paper() -> Self {
        SweepRequest {
            name: Some("paper".to_string()),
            preset: None,
            curricula: Some(crate::curriculum::PRESET_IDS.iter().map(|c| CurriculumRef::Preset(c.to_string())).collect()),
            tactile: Some(vec!["none".to_string(), "3d".to_string()]),
            objects: Some(["O1", "O2", "O3", "O4"].iter().map(|o| ObjectRef::Preset(o.to_string())).collect()),
            seeds: Some(Seeds::Count(60)),
            episodes: Some(2000),
            steps_per_episode: Some(1000),
            lr_schedule: Some(OneOrMany::One("piecewise".to_string())),
            profile: None,
            world: None,
            ppo: None,
            variants: None,
            checkpoint_every: Some(10),
            replay_every: None,
            lr_phase_scales: None,
            fork: None,
            start_from: None,
            tags: None,
            note: None,
            hypotheses: None,
            alpha: None,
            correction: None,
            sequential: None,
        }
    }

    /// The paper's full study in the `lift` profile (docs/reproduction.md): the paper's factors,
    /// the world and learner under which lift is learnt here, at a constant step size (the
    /// setting whose curricula were measured; the scheduler comparison is its own sweep).
    pub fn paper_lift() -> Self {
        SweepRequest {
            name: Some("paper (lift profile)".to_string()),
            profile: Some("lift".to_string()),
            lr_schedule: Some(OneOrMany::One("constant".to_string())),
            checkpoint_every: Some(50),
            replay_every: None,
            ..Self::paper()
        }
    }

    /// The paper's full study in the `lift-norm` profile: `paper-lift` with observation and
    /// reward normalisation, the learner that learns the hold most reliably of those screened.
    pub fn paper_lift_norm() -> Self {
        SweepRequest { name: Some("paper (lift-norm profile)".to_string()), profile: Some("lift-norm".to_string()), ..Self::paper_lift() }
    }

    /// The paper's full study in the `lift-kl` profile: `paper-lift` with the learner that was
    /// the default before `lift-wide` (docs/reproduction.md §1.11–1.13).
    pub fn paper_lift_kl() -> Self {
        SweepRequest { name: Some("paper (lift-kl profile)".to_string()), profile: Some("lift-kl".to_string()), ..Self::paper_lift() }
    }

    /// The paper's full study in the `lift-wide` profile: `paper-lift` with the default learner,
    /// the one that holds the ball most often (docs/reproduction.md §1.16).
    pub fn paper_lift_wide() -> Self {
        SweepRequest { name: Some("paper (lift-wide profile)".to_string()), profile: Some("lift-wide".to_string()), ..Self::paper_lift() }
    }

    /// A small sweep that shows both skills within minutes on a laptop. Tune it here: this is
    /// the one place its values live.
    ///
    /// C1 ([L | L+R]) and C2 ([R | L+R]) × No-tactile × O1 × seed 1 × 2,000 episodes of 1,000
    /// steps in the `lift-wide` profile at a constant step size: 4 M samples, a few minutes on 2
    /// cores. Its C1 trial is the documented command's (docs/reproduction.md §6): the learner
    /// finds the hold within the paper's 1,000-episode lift-only half on most seeds (first at
    /// 85 % between episodes 300 and 900 in its screens, so a shorter half would often cut it
    /// off), then, rewarded for both, turns the ball; C2 rolls the ball along the floor.
    /// So the Waddington figure shows one path leaving the rotation axis and one along it.
    pub fn quick() -> Self {
        SweepRequest {
            name: Some("quick".to_string()),
            preset: None,
            curricula: Some(["C1", "C2"].iter().map(|c| CurriculumRef::Preset(c.to_string())).collect()),
            tactile: Some(vec!["none".to_string()]),
            objects: Some(vec![ObjectRef::Preset("O1".to_string())]),
            seeds: Some(Seeds::Count(1)),
            episodes: Some(2000),
            steps_per_episode: Some(1000),
            lr_schedule: Some(OneOrMany::One("constant".to_string())),
            profile: Some("lift-wide".to_string()),
            world: None,
            ppo: None,
            variants: None,
            checkpoint_every: Some(50),
            replay_every: None,
            lr_phase_scales: None,
            fork: None,
            start_from: None,
            tags: None,
            note: None,
            hypotheses: None,
            alpha: None,
            correction: None,
            sequential: None,
        }
    }

    pub fn preset_named(name: &str) -> Option<Self> {
        match name.to_ascii_lowercase().as_str() {
            "paper" => Some(Self::paper()),
            "paper-claims" => Some(crate::paper_claims::request()),
            "paper-lift" => Some(Self::paper_lift()),
            "paper-lift-norm" => Some(Self::paper_lift_norm()),
            "paper-lift-kl" => Some(Self::paper_lift_kl()),
            "paper-lift-wide" => Some(Self::paper_lift_wide()),
            "quick" => Some(Self::quick()),
            _ => None,
        }
    }

    /// `self` laid over `base`: each field present here wins (PPO overrides merge field by field).
    fn over(self, base: SweepRequest) -> SweepRequest {
        SweepRequest {
            name: self.name.or(base.name),
            preset: self.preset,
            curricula: self.curricula.or(base.curricula),
            tactile: self.tactile.or(base.tactile),
            objects: self.objects.or(base.objects),
            seeds: self.seeds.or(base.seeds),
            episodes: self.episodes.or(base.episodes),
            steps_per_episode: self.steps_per_episode.or(base.steps_per_episode),
            lr_schedule: self.lr_schedule.or(base.lr_schedule),
            profile: self.profile.or(base.profile),
            world: merged(base.world, self.world),
            ppo: merged(base.ppo, self.ppo),
            variants: self.variants.or(base.variants),
            checkpoint_every: self.checkpoint_every.or(base.checkpoint_every),
            replay_every: self.replay_every.or(base.replay_every),
            lr_phase_scales: self.lr_phase_scales.or(base.lr_phase_scales),
            fork: self.fork.or(base.fork),
            start_from: self.start_from.or(base.start_from),
            tags: self.tags.or(base.tags),
            note: self.note.or(base.note),
            hypotheses: self.hypotheses.or(base.hypotheses),
            alpha: self.alpha.or(base.alpha),
            correction: self.correction.or(base.correction),
            sequential: self.sequential.or(base.sequential),
        }
    }

    /// The request's tags and note.
    pub fn labels(&self) -> Labels {
        Labels { tags: self.tags.clone(), note: self.note.clone() }
    }

    /// Applies the preset, defaults and every check; on failure, one [`FieldError`] per bad
    /// field, named by its JSON path.
    pub fn resolve(self) -> Result<SweepDef, Vec<FieldError>> {
        let mut errors = self.labels().validate();
        let mut err = |field: &str, message: String| errors.push(FieldError { field: field.to_string(), message });

        let req = self.with_preset(&mut err);
        let name = resolve_name(req.name.as_deref(), &mut err);
        let (episodes, steps_per_episode, checkpoint_every) = resolve_lengths(&req, &mut err);
        let replay_every = req.replay_every.unwrap_or(episodes.div_ceil(DEFAULT_REPLAYS_PER_TRIAL));
        if replay_every > MAX_EPISODES {
            err("replay_every", format!("must be 0 to {MAX_EPISODES}, got {replay_every}"));
        }
        let lr_phase_scales = resolve_lr_phase_scales(req.lr_phase_scales.clone().unwrap_or_default(), &mut err);
        let curricula = resolve_curricula(req.curricula.as_deref(), episodes, &mut err);
        let tactile = resolve_tactile(req.tactile.as_deref(), &mut err);
        let objects = resolve_objects(req.objects.as_deref(), &mut err);
        let seeds = resolve_seeds(req.seeds.as_ref(), &mut err);
        let lr_schedules = resolve_lr_schedules(req.lr_schedule.as_ref(), &mut err);
        let variants = resolve_variants(&req, &mut err);
        if let Some(from) = req.start_from {
            resolve_start_from(from, &curricula, &mut err);
        }
        for (i, v) in variants.iter().enumerate() {
            if let Some(why) = crate::trial::rollout_longer_than_trial(v.ppo.rollout_steps, episodes, steps_per_episode) {
                let field = if req.variants.is_some() { format!("variants[{i}].ppo.rollout_steps") } else { "ppo.rollout_steps".to_string() };
                err(&field, format!("(profile {}) {why}", v.profile.as_str()));
            }
        }

        let variant_names: Vec<String> = variants.iter().map(|v| v.name.clone()).collect();
        let levels = hypothesis::Levels::new(&curricula, &tactile, &objects, &lr_schedules, &variant_names);
        let hypotheses = hypothesis::resolve_hypotheses(req.hypotheses.as_deref().unwrap_or_default(), &levels, &curricula, episodes, &mut err);
        let design = hypothesis::resolve_design(hypotheses.len(), req.alpha, req.correction, req.sequential.as_ref(), seeds.len(), &mut err);
        // A sequential sweep may grow to its last look's seeds in every cell.
        let seeds_at_most = design.as_ref().map_or(seeds.len() as u64, |d| (d.max_seeds() as u64).max(seeds.len() as u64));
        let trials =
            variants.len() as u64 * curricula.len() as u64 * tactile.len() as u64 * objects.len() as u64 * seeds_at_most * lr_schedules.len() as u64;
        if trials > MAX_TRIALS {
            err("trials", format!("the sweep expands into {trials} trials; at most {MAX_TRIALS} are allowed"));
        } else if trials * episodes as u64 > MAX_EPISODE_ROWS {
            err("episodes", format!("the sweep would record {} episodes; at most {MAX_EPISODE_ROWS} are allowed", trials * episodes as u64));
        }

        if !errors.is_empty() {
            return Err(errors);
        }
        Ok(SweepDef {
            name,
            curricula,
            tactile,
            objects,
            seeds,
            episodes,
            steps_per_episode,
            lr_schedules,
            variants,
            checkpoint_every,
            replay_every: Some(replay_every),
            lr_phase_scales,
            fork: req.fork.unwrap_or(true),
            start_from: req.start_from,
            hypotheses,
            design,
            registration: None,
            seed_blocks: Vec::new(),
        })
    }

    /// The request laid over its preset, if it names one (an unknown preset is an error, and
    /// the request stands alone).
    fn with_preset(self, err: &mut impl FnMut(&str, String)) -> SweepRequest {
        match self.preset.as_deref() {
            None => self,
            Some(p) => match SweepRequest::preset_named(p) {
                Some(base) => self.over(base),
                None => {
                    err("preset", format!("unknown preset {p:?}; expected one of {PRESETS:?}"));
                    self
                }
            },
        }
    }
}

// `SweepRequest::resolve`'s checks, one per field or factor, in the order its errors are listed.
// Each reports through `err` and returns what it could resolve.

fn resolve_name(name: Option<&str>, err: &mut impl FnMut(&str, String)) -> String {
    match name {
        None => err("name", "is required".to_string()),
        Some(n) if n.trim().is_empty() || n.chars().count() > 100 || !crate::names::is_printable_text(n) => {
            err("name", "must be 1 to 100 printable characters (no control, line-separator, bidirectional or zero-width characters)".to_string())
        }
        Some(_) => {}
    }
    name.unwrap_or_default().to_string()
}

/// Episodes, steps per episode and the checkpoint interval, with their defaults.
fn resolve_lengths(req: &SweepRequest, err: &mut impl FnMut(&str, String)) -> (u32, u32, u32) {
    let episodes = req.episodes.unwrap_or(2000);
    if !(1..=MAX_EPISODES).contains(&episodes) {
        err("episodes", format!("must be 1 to {MAX_EPISODES}, got {episodes}"));
    }
    let steps_per_episode = req.steps_per_episode.unwrap_or(1000);
    if !(1..=MAX_STEPS_PER_EPISODE).contains(&steps_per_episode) {
        err("steps_per_episode", format!("must be 1 to {MAX_STEPS_PER_EPISODE}, got {steps_per_episode}"));
    }
    let checkpoint_every = req.checkpoint_every.unwrap_or(10);
    if checkpoint_every > MAX_EPISODES {
        err("checkpoint_every", format!("must be 0 to {MAX_EPISODES}, got {checkpoint_every}"));
    }
    (episodes, steps_per_episode, checkpoint_every)
}

fn resolve_lr_phase_scales(scales: Vec<f64>, err: &mut impl FnMut(&str, String)) -> Vec<f64> {
    if scales.len() > 16 {
        err("lr_phase_scales", format!("at most 16 scales, got {}", scales.len()));
        return scales;
    }
    for (i, v) in scales.iter().enumerate() {
        if !v.is_finite() || !(0.0..=10.0).contains(v) {
            err(&format!("lr_phase_scales[{i}]"), format!("must be a finite number in [0, 10], got {v}"));
        }
    }
    scales
}

fn resolve_curricula(list: Option<&[CurriculumRef]>, episodes: u32, err: &mut impl FnMut(&str, String)) -> Vec<Curriculum> {
    let mut curricula = Vec::new();
    match list {
        None => err("curricula", "is required".to_string()),
        Some(list) if list.is_empty() || list.len() > 32 => err("curricula", "must list 1 to 32 curricula".to_string()),
        Some(list) => {
            for (i, c) in list.iter().enumerate() {
                let Some(resolved) = resolve_curriculum(i, c, episodes, err) else { continue };
                if curricula.iter().any(|k: &Curriculum| k.id == resolved.id) {
                    err(&format!("curricula[{i}]"), format!("curriculum id {:?} appears twice", resolved.id));
                    continue;
                }
                curricula.push(resolved);
            }
        }
    }
    curricula
}

/// `curricula[i]`: a preset spread over `episodes`, or a custom curriculum that sums to them.
fn resolve_curriculum(i: usize, c: &CurriculumRef, episodes: u32, err: &mut impl FnMut(&str, String)) -> Option<Curriculum> {
    match c {
        CurriculumRef::Preset(id) => match Curriculum::preset(id, episodes.max(1)) {
            // A preset has two halves, so it needs at least 2 episodes.
            Some(_) if episodes < 2 => {
                err(&format!("curricula[{i}]"), format!("preset {id} switches at the half and needs episodes of at least 2, got {episodes}"));
                None
            }
            Some(c) => Some(c),
            None => {
                err(
                    &format!("curricula[{i}]"),
                    format!("unknown curriculum {id:?}; presets are C1 to C5, C1a and C5a, or give {{\"id\", \"phases\"}}"),
                );
                None
            }
        },
        CurriculumRef::Custom(c) => {
            let problems = c.validate();
            for (f, m) in &problems {
                err(&format!("curricula[{i}].{f}"), m.clone());
            }
            if !problems.is_empty() {
                return None;
            }
            let total: u64 = c.phases.iter().map(|p| p.episodes as u64).sum();
            if total != episodes as u64 {
                err(&format!("curricula[{i}].phases"), format!("phase lengths sum to {total}, but episodes is {episodes}"));
                return None;
            }
            // A custom schedule under a preset's name would be reported as that preset (a
            // definition as stored spells its presets out, and is accepted again).
            if Curriculum::preset(&c.id, episodes).is_some_and(|preset| preset != *c) {
                err(
                    &format!("curricula[{i}].id"),
                    format!("{:?} names a preset curriculum and these phases differ from it; give it its own id", c.id),
                );
                return None;
            }
            Some(c.clone())
        }
    }
}

fn resolve_tactile(list: Option<&[String]>, err: &mut impl FnMut(&str, String)) -> Vec<TactileMode> {
    let mut tactile = Vec::new();
    match list {
        None => err("tactile", "is required".to_string()),
        Some(list) if list.is_empty() || list.len() > TactileMode::ALL.len() => {
            err("tactile", format!("must list 1 to {} tactile modes, got {}", TactileMode::ALL.len(), list.len()))
        }
        Some(list) => {
            for (i, t) in list.iter().enumerate() {
                match TactileMode::parse(t) {
                    Some(m) if tactile.contains(&m) => err(&format!("tactile[{i}]"), format!("{t:?} appears twice")),
                    Some(m) => tactile.push(m),
                    None => err(&format!("tactile[{i}]"), format!("unknown tactile mode {t:?}; expected none, 3d, normal or binary")),
                }
            }
        }
    }
    tactile
}

fn resolve_objects(list: Option<&[ObjectRef]>, err: &mut impl FnMut(&str, String)) -> Vec<ObjectSpec> {
    let mut objects = Vec::new();
    match list {
        None => err("objects", "is required".to_string()),
        Some(list) if list.is_empty() || list.len() > 32 => err("objects", "must list 1 to 32 objects".to_string()),
        Some(list) => {
            for (i, o) in list.iter().enumerate() {
                let Some(resolved) = resolve_object(i, o, err) else { continue };
                if objects.iter().any(|k: &ObjectSpec| k.id == resolved.id) {
                    err(&format!("objects[{i}]"), format!("object id {:?} appears twice", resolved.id));
                    continue;
                }
                objects.push(resolved);
            }
        }
    }
    objects
}

/// `objects[i]`: a preset, or a custom ball that passes its checks.
fn resolve_object(i: usize, o: &ObjectRef, err: &mut impl FnMut(&str, String)) -> Option<ObjectSpec> {
    match o {
        ObjectRef::Preset(id) => {
            let preset = ObjectSpec::preset(id);
            if preset.is_none() {
                err(&format!("objects[{i}]"), format!("unknown object {id:?}; presets are O1 to O4, or give a full spec"));
            }
            preset
        }
        ObjectRef::Custom(o) => {
            let problems = o.validate();
            for (f, m) in &problems {
                err(&format!("objects[{i}].{f}"), m.clone());
            }
            // A custom ball under a preset's name would be reported as that preset.
            if ObjectSpec::preset(&o.id).is_some_and(|preset| preset != *o) {
                err(&format!("objects[{i}].id"), format!("{:?} names a preset ball and this one differs from it; give it its own id", o.id));
                return None;
            }
            problems.is_empty().then(|| o.clone())
        }
    }
}

fn resolve_seeds(given: Option<&Seeds>, err: &mut impl FnMut(&str, String)) -> Vec<u64> {
    let mut seeds = Vec::new();
    match given {
        None => err("seeds", "is required".to_string()),
        Some(Seeds::Count(n)) if *n == 0 || *n > MAX_TRIALS => err("seeds", format!("a count must be 1 to {MAX_TRIALS}, got {n}")),
        Some(Seeds::Count(n)) => seeds.extend(1..=*n),
        Some(Seeds::List(list)) if list.is_empty() || list.len() as u64 > MAX_TRIALS => {
            err("seeds", format!("a list must hold 1 to {MAX_TRIALS} seeds"))
        }
        Some(Seeds::List(list)) => {
            for (i, &s) in list.iter().enumerate() {
                if s == 0 {
                    err(&format!("seeds[{i}]"), "seeds start at 1 (a count n gives seeds 1 to n), got 0".to_string());
                } else if s > MAX_SEED {
                    err(&format!("seeds[{i}]"), format!("must be at most {MAX_SEED}, got {s}"));
                } else if seeds.contains(&s) {
                    err(&format!("seeds[{i}]"), format!("seed {s} appears twice"));
                } else {
                    seeds.push(s);
                }
            }
        }
    }
    seeds
}

/// One schedule or a list of them (default `piecewise`); a list's entries are named by index.
fn resolve_lr_schedules(given: Option<&OneOrMany<String>>, err: &mut impl FnMut(&str, String)) -> Vec<LrSchedule> {
    let mut lr_schedules = Vec::new();
    let names = given.map(|l| l.to_vec()).unwrap_or_else(|| vec!["piecewise".to_string()]);
    if names.is_empty() || names.len() > LrSchedule::ALL.len() {
        err("lr_schedule", format!("must name 1 to {} schedules, got {}", LrSchedule::ALL.len(), names.len()));
        return lr_schedules;
    }
    for (i, s) in names.iter().enumerate() {
        let field = if matches!(given, Some(OneOrMany::Many(_))) { format!("lr_schedule[{i}]") } else { "lr_schedule".to_string() };
        match LrSchedule::parse(s) {
            Some(l) if lr_schedules.contains(&l) => err(&field, format!("{s:?} appears twice")),
            Some(l) => lr_schedules.push(l),
            None => err(&field, format!("unknown schedule {s:?}; expected constant, linear or piecewise")),
        }
    }
    lr_schedules
}

/// The sweep's variants (one unnamed when it lists none), each its profile's world and learner
/// with the sweep's overrides and then its own laid over.
fn resolve_variants(req: &SweepRequest, err: &mut impl FnMut(&str, String)) -> Vec<Variant> {
    let sweep_profile = match req.profile.as_deref() {
        None => Profile::Paper,
        Some(p) => Profile::parse(p).unwrap_or_else(|| {
            err("profile", format!("unknown profile {p:?}; expected one of {:?}", Profile::ALL.map(Profile::as_str)));
            Profile::Paper
        }),
    };
    let empty = Overrides::new();
    let (sweep_world, sweep_ppo) = (req.world.as_ref().unwrap_or(&empty), req.ppo.as_ref().unwrap_or(&empty));
    let mut variants = Vec::new();
    let given: Vec<(String, VariantRequest)> = match &req.variants {
        None => vec![(String::new(), VariantRequest::default())],
        Some(list) if list.is_empty() || list.len() > 32 => {
            err("variants", "must list 1 to 32 variants".to_string());
            Vec::new()
        }
        Some(list) => list.iter().enumerate().map(|(i, v)| (format!("variants[{i}]."), v.clone())).collect(),
    };
    for (path, v) in &given {
        let name = v.name.clone().unwrap_or_default();
        if !path.is_empty() {
            if !is_printable_id(&name) {
                err(&format!("{path}name"), "is required: 1 to 64 printable characters, not starting with = + - @".to_string());
            } else if variants.iter().any(|k: &Variant| k.name == name) {
                err(&format!("{path}name"), format!("variant {name:?} appears twice"));
            }
        }
        let profile = match v.profile.as_deref() {
            None => sweep_profile,
            Some(p) => Profile::parse(p).unwrap_or_else(|| {
                err(&format!("{path}profile"), format!("unknown profile {p:?}; expected one of {:?}", Profile::ALL.map(Profile::as_str)));
                sweep_profile
            }),
        };
        let world_over = params::merge(sweep_world, v.world.as_ref().unwrap_or(&empty));
        let ppo_over = params::merge(sweep_ppo, v.ppo.as_ref().unwrap_or(&empty));
        // A key given in the variant is named under it; one from the sweep, at the top.
        let field = |section: &str, key: &str, own: &Option<Overrides>| {
            if own.as_ref().is_some_and(|o| o.contains_key(key)) {
                format!("{path}{section}.{key}")
            } else {
                format!("{section}.{key}")
            }
        };
        if world_over.contains_key("steps_per_episode") {
            err(&field("world", "steps_per_episode", &v.world), "is the trial's: set steps_per_episode at the top of the sweep".to_string());
        }
        let world = resolve_section(&profile.world(), &world_over, SimConfig::validate, "world", path, &v.world, err);
        let ppo = resolve_section(&profile.ppo(), &ppo_over, PpoConfig::validate, "ppo", path, &v.ppo, err);
        variants.push(Variant { name, profile, world, ppo });
    }
    variants
}

/// A profile's config with its overrides laid over and validated; every bad key or value is
/// reported under `section` — prefixed by the variant's `path` when the variant's own
/// overrides (`own`) hold the key. On failure the profile's config stands in (the request is
/// refused anyway).
fn resolve_section<T: Serialize + serde::de::DeserializeOwned + Clone>(
    base: &T,
    overrides: &Overrides,
    validate: fn(&T) -> Vec<(&'static str, String)>,
    section: &str,
    path: &str,
    own: &Option<Overrides>,
    err: &mut impl FnMut(&str, String),
) -> T {
    let field = |key: &str| {
        let mine = own.as_ref().is_some_and(|o| o.contains_key(key.split('[').next().unwrap_or(key)));
        if mine {
            format!("{path}{section}.{key}")
        } else {
            format!("{section}.{key}")
        }
    };
    match params::apply(base, overrides) {
        Ok(c) => {
            for (f, m) in validate(&c) {
                err(&field(f), m);
            }
            c
        }
        Err(list) => {
            for (k, m) in list {
                err(&field(&k), m);
            }
            base.clone()
        }
    }
}

/// Later maps win, key by key (a preset's overrides under the request's).
fn merged(base: Option<Overrides>, over: Option<Overrides>) -> Option<Overrides> {
    match (base, over) {
        (Some(b), Some(o)) => Some(params::merge(&b, &o)),
        (b, o) => o.or(b),
    }
}

/// One bad field of a request.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct FieldError {
    /// JSON path of the field, e.g. `curricula[1].phases[0].c_r`.
    pub field: String,
    pub message: String,
}

/// A validated sweep with presets and defaults applied.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepDef {
    pub name: String,
    pub curricula: Vec<Curriculum>,
    pub tactile: Vec<TactileMode>,
    pub objects: Vec<ObjectSpec>,
    pub seeds: Vec<u64>,
    pub episodes: u32,
    pub steps_per_episode: u32,
    pub lr_schedules: Vec<LrSchedule>,
    /// One or more; a sweep without variants has one named "".
    pub variants: Vec<Variant>,
    pub checkpoint_every: u32,
    /// Episodes between evaluation replays (0: at the end only); None only in definitions
    /// stored before the field existed, whose trials replay at every checkpoint.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub replay_every: Option<u32>,
    /// Per-phase scales of the piecewise scheduler; empty means 1 for every phase.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub lr_phase_scales: Vec<f64>,
    /// Whether shared prefixes run once (`experiment::fork`); false in definitions stored
    /// before forks existed, which ran every trial whole.
    #[serde(default)]
    pub fork: bool,
    /// Where the trials start, when not from their first episode ([`StartFrom`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start_from: Option<StartFrom>,
    /// Registered hypotheses, in the order posted, their defaults filled in.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub hypotheses: Vec<Hypothesis>,
    /// How they are decided; present exactly when there are hypotheses.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub design: Option<Design>,
    /// Set by the coordinator when it stores the sweep.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub registration: Option<Registration>,
    /// Seeds added to some cells only (a sequential look extends the cells an open hypothesis
    /// still needs), after the full product of `seeds`, in the order added.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub seed_blocks: Vec<SeedBlock>,
}

/// Seeds run in some cells only: each listed cell (every factor fixed) gets every seed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SeedBlock {
    pub seeds: Vec<u64>,
    pub cells: Vec<hypothesis::Cells>,
}

/// A bifurcation from stored states: every trial of the sweep starts from the trial of sweep
/// `sweep` that computed the same first `episode` episodes (everything its episodes up to
/// there read is equal: seed, ball, tactile mode, world, learner, the phases so far and the
/// learning-rate multiplier, as for forked prefixes) and holds its checkpoint after exactly
/// `episode` episodes — a finished trial holds its last. `episode` must be a phase boundary of
/// every curriculum of the sweep. The trial's rows up to `episode` are that trial's, copied.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StartFrom {
    pub sweep: i64,
    pub episode: u32,
}

/// `start_from` names a sweep id and a phase boundary (episodes done) of every curriculum.
fn resolve_start_from(from: StartFrom, curricula: &[Curriculum], err: &mut impl FnMut(&str, String)) {
    if from.sweep < 1 {
        err("start_from.sweep", format!("must be a sweep id (1 or more), got {}", from.sweep));
    }
    for c in curricula {
        let boundaries = c.fixed_switch_episodes();
        if !boundaries.contains(&from.episode) {
            let ends = if boundaries.is_empty() && c.is_adaptive() {
                "its first phase ends on a criterion, so no boundary is shared".to_string()
            } else if boundaries.is_empty() {
                "it has one phase, so no boundary".to_string()
            } else {
                format!("its phases switch after episode {}", boundaries.iter().map(u32::to_string).collect::<Vec<_>>().join(", "))
            };
            err(
                "start_from.episode",
                format!("must be a phase boundary of every curriculum; curriculum {} does not switch after episode {} ({ends})", c.id, from.episode),
            );
        }
    }
}

/// Samples per second one core simulates and learns from in a real trial, for cost estimates:
/// the `lift-norm` trials of docs/benchmarks.md's "study's cost" ran at 7,900–9,600 per slot
/// (commit 9448924, 2-core VM), so ≈ 150 core-hours for the paper's 4.8 × 10⁹ samples.
pub const ESTIMATED_SAMPLES_PER_CORE_S: f64 = 8_900.0;

impl SweepDef {
    pub fn trial_count(&self) -> u64 {
        let full = self.variants.len() * self.curricula.len() * self.tactile.len() * self.objects.len() * self.seeds.len() * self.lr_schedules.len();
        (full + self.seed_blocks.iter().map(|b| b.seeds.len() * b.cells.len()).sum::<usize>()) as u64
    }

    /// Every seed of the sweep in the order added: the full product's, then each block's.
    pub fn all_seeds(&self) -> Vec<u64> {
        let mut out = self.seeds.clone();
        out.extend(self.seed_blocks.iter().flat_map(|b| b.seeds.iter().copied()));
        out
    }

    /// 1-based episodes after which a curriculum switches phase, common to all curricula of the
    /// sweep (the presets'; custom curricula add theirs; an adaptive phase's end is each trial's
    /// own, in its `switch_episodes`).
    pub fn switch_after_episodes(&self) -> Vec<u32> {
        let mut out: Vec<u32> = self.curricula.iter().flat_map(|c| c.fixed_switch_episodes()).collect();
        out.sort_unstable();
        out.dedup();
        out
    }

    /// For each of `trials` (this sweep's, expanded), the earlier trial it forks from
    /// (`experiment::fork`); none when the sweep has `fork` off or starts from another's states.
    pub fn forks(&self, trials: &[TrialSpec]) -> Vec<Option<crate::fork::Fork>> {
        // Trials that start from another sweep's states share those, not each other's.
        if self.fork && self.start_from.is_none() {
            crate::fork::plan_forks(trials)
        } else {
            vec![None; trials.len()]
        }
    }

    /// One trial per combination. Seeds vary slowest, so the queue hands out one trial of
    /// every cell before the second seed of any: partial results already compare curricula.
    pub fn expand(&self) -> Vec<TrialSpec> {
        let mut out = Vec::with_capacity(self.trial_count() as usize);
        let blocks = self.seed_blocks.iter().flat_map(|b| b.seeds.iter().map(move |&s| (s, Some(&b.cells))));
        for (seed, only) in self.seeds.iter().map(|&s| (s, None)).chain(blocks) {
            for variant in &self.variants {
                for object in &self.objects {
                    for &tactile in &self.tactile {
                        for curriculum in &self.curricula {
                            for &lr_schedule in &self.lr_schedules {
                                let spec = TrialSpec {
                                    curriculum: curriculum.clone(),
                                    tactile,
                                    object: object.clone(),
                                    seed,
                                    episodes: self.episodes,
                                    steps_per_episode: self.steps_per_episode,
                                    ppo: variant.ppo.clone(),
                                    lr_schedule,
                                    checkpoint_every: self.checkpoint_every,
                                    replay_every: self.replay_every,
                                    lr_phase_scales: self.lr_phase_scales.clone(),
                                    profile: variant.profile,
                                    variant: variant.name.clone(),
                                    world: variant.world.clone(),
                                };
                                if only.is_none_or(|cells: &Vec<hypothesis::Cells>| cells.iter().any(|c| c.matches(&spec))) {
                                    out.push(spec);
                                }
                            }
                        }
                    }
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tiny() -> SweepRequest {
        serde_json::from_str(
            r#"{"name": "tiny", "curricula": ["C1", "C3"], "tactile": ["none", "3d"], "objects": ["O1"], "seeds": 2, "episodes": 6, "steps_per_episode": 50, "lr_schedule": "piecewise"}"#,
        )
        .unwrap()
    }

    #[test]
    fn start_from_needs_a_sweep_id_and_a_boundary_of_every_curriculum_and_turns_forks_off() {
        // C3 and C4 over 6 episodes switch after episode 3 and share their first halves.
        let c3_c4 = || SweepRequest { curricula: serde_json::from_str(r#"["C3", "C4"]"#).unwrap(), ..tiny() };
        let forked = c3_c4().resolve().unwrap();
        assert!(forked.forks(&forked.expand()).iter().any(Option::is_some));
        let at = |sweep: i64, episode: u32| SweepRequest { start_from: Some(StartFrom { sweep, episode }), ..c3_c4() };
        let def = at(4, 3).resolve().unwrap();
        assert_eq!(def.start_from, Some(StartFrom { sweep: 4, episode: 3 }));
        assert!(def.forks(&def.expand()).iter().all(Option::is_none), "trials that start from another sweep do not fork among themselves");
        let fields = |r: SweepRequest| r.resolve().unwrap_err().into_iter().map(|e| e.field).collect::<Vec<_>>();
        assert_eq!(fields(at(0, 3)), ["start_from.sweep"]);
        assert_eq!(fields(at(4, 2)), ["start_from.episode", "start_from.episode"], "one entry per curriculum it is not a boundary of");
        assert_eq!(fields(at(4, 6)), ["start_from.episode", "start_from.episode"], "a trial's end is not a boundary to start from");
        let unknown: Result<SweepRequest, _> = serde_json::from_str(r#"{"start_from": {"sweep": 1, "episode": 3, "trial": 2}}"#);
        assert!(unknown.unwrap_err().to_string().contains("unknown field"));
    }

    #[test]
    fn seed_zero_is_refused_by_name_as_counts_start_at_one() {
        let req: SweepRequest =
            serde_json::from_str(r#"{"name": "z", "curricula": ["C1"], "tactile": ["3d"], "objects": ["O1"], "seeds": [3, 0], "episodes": 2}"#)
                .unwrap();
        let errors = req.resolve().unwrap_err();
        assert_eq!(errors.len(), 1, "{errors:?}");
        assert_eq!(errors[0].field, "seeds[1]");
        assert!(errors[0].message.contains("start at 1"), "{errors:?}");
    }

    #[test]
    fn tiny_sweep_expands_into_every_combination_with_seeds_slowest() {
        let def = tiny().resolve().unwrap();
        let trials = def.expand();
        assert_eq!(trials.len(), 8);
        assert!(trials[..4].iter().all(|t| t.seed == 1) && trials[4..].iter().all(|t| t.seed == 2));
        assert_eq!(trials[0].curriculum.phases[0].episodes + trials[0].curriculum.phases[1].episodes, 6);
        assert_eq!(trials[0].steps_per_episode, 50);
    }

    #[test]
    fn replays_default_to_five_per_trial_and_the_end_always_has_one() {
        let def = tiny().resolve().unwrap();
        assert_eq!(def.replay_every, Some(2));
        let due: Vec<u32> = (1..=6).filter(|&k| def.expand()[0].replay_due(k)).collect();
        assert_eq!(due, [2, 4, 6]);
        let paper = SweepRequest { preset: Some("paper".into()), ..Default::default() }.resolve().unwrap();
        assert_eq!(paper.replay_every, Some(400));
        let end_only = SweepRequest { replay_every: Some(0), ..tiny() }.resolve().unwrap().expand();
        assert_eq!((1..=6).filter(|&k| end_only[0].replay_due(k)).collect::<Vec<_>>(), [6]);
        let errors = SweepRequest { replay_every: Some(MAX_EPISODES + 1), ..tiny() }.resolve().unwrap_err();
        assert_eq!(errors[0].field, "replay_every");
        // A spec stored before the field existed replays at every checkpoint, as it did.
        let mut old = end_only[0].clone();
        (old.replay_every, old.checkpoint_every) = (None, 3);
        assert_eq!((1..=6).filter(|&k| old.replay_due(k)).collect::<Vec<_>>(), [3, 6]);
    }

    #[test]
    fn paper_preset_is_the_full_study_and_fields_override_it() {
        let def = SweepRequest { preset: Some("paper".into()), ..Default::default() }.resolve().unwrap();
        assert_eq!(def.trial_count(), 2400);
        assert_eq!(def.episodes, 2000);
        let req: SweepRequest = serde_json::from_str(r#"{"preset": "quick", "seeds": 2, "ppo": {"epochs": 4}}"#).unwrap();
        let def = req.resolve().unwrap();
        assert_eq!(def.trial_count(), 4);
        assert_eq!(def.variants[0].ppo.learning_rate, 3e-4, "the preset's profile survives a partial PPO override");
        assert_eq!(def.variants[0].ppo.ent_coef, 0.0);
        assert_eq!(def.variants[0].ppo.epochs, 4);
        assert_eq!(def.variants[0].world.link_mass_kg, 0.068);
    }

    #[test]
    fn paper_lift_preset_is_the_paper_study_in_the_lift_profile_and_a_profile_can_be_overridden() {
        let def = SweepRequest { preset: Some("paper-lift".into()), ..Default::default() }.resolve().unwrap();
        assert_eq!(def.trial_count(), 2400);
        assert_eq!(def.variants[0].profile, Profile::Lift);
        assert_eq!(def.lr_schedules, [LrSchedule::Constant]);
        let req: SweepRequest = serde_json::from_str(r#"{"preset": "paper-lift", "profile": "paper", "seeds": 1}"#).unwrap();
        let def = req.resolve().unwrap();
        assert_eq!((def.variants[0].profile, def.variants[0].world.link_mass_kg), (Profile::Paper, 0.034));
        let norm = SweepRequest { preset: Some("paper-lift-norm".into()), ..Default::default() }.resolve().unwrap();
        assert_eq!((norm.trial_count(), norm.variants[0].profile), (2400, Profile::LiftNorm));
        assert!(norm.variants[0].ppo.obs_norm && norm.variants[0].ppo.reward_scale == 0.1);
        let kl = SweepRequest { preset: Some("paper-lift-kl".into()), ..Default::default() }.resolve().unwrap();
        assert_eq!((kl.trial_count(), kl.variants[0].profile, kl.lr_schedules.clone()), (2400, Profile::LiftKl, vec![LrSchedule::Constant]));
        let wide = SweepRequest { preset: Some("paper-lift-wide".into()), ..Default::default() }.resolve().unwrap();
        assert_eq!((wide.trial_count(), wide.variants[0].profile, wide.lr_schedules.clone()), (2400, Profile::LiftWide, vec![LrSchedule::Constant]));
        let quick = SweepRequest { preset: Some("quick".into()), ..Default::default() }.resolve().unwrap();
        assert_eq!(
            (quick.trial_count(), quick.episodes, quick.variants[0].profile),
            (2, 2000, Profile::LiftWide),
            "quick's C1 is the documented command's trial"
        );
    }

    #[test]
    fn a_sweep_whose_rollouts_are_longer_than_its_trials_is_refused_by_name() {
        // quick's lift-wide learns from 4,000-step rollouts: 12 episodes of 60 steps never fill one.
        let resolve = |json: &str| serde_json::from_str::<SweepRequest>(json).unwrap().resolve();
        let errors = resolve(r#"{"preset": "quick", "episodes": 12, "steps_per_episode": 60}"#).unwrap_err();
        assert_eq!(errors.iter().map(|e| e.field.as_str()).collect::<Vec<_>>(), ["ppo.rollout_steps"]);
        assert!(errors[0].message.contains("lift-wide") && errors[0].message.contains("720"), "{}", errors[0].message);
        assert!(resolve(r#"{"preset": "quick", "episodes": 12, "steps_per_episode": 60, "ppo": {"rollout_steps": 0}}"#).is_ok());
        assert!(resolve(r#"{"preset": "quick", "episodes": 4, "steps_per_episode": 1000}"#).is_ok(), "exactly one update is enough");
        let errors =
            resolve(r#"{"preset": "quick", "name": "v", "episodes": 4, "steps_per_episode": 50, "profile": "lift", "variants": [{"name": "a"}, {"name": "b", "profile": "lift-kl"}]}"#)
                .unwrap_err();
        assert_eq!(errors.iter().map(|e| e.field.as_str()).collect::<Vec<_>>(), ["variants[1].ppo.rollout_steps"]);
    }

    #[test]
    fn variants_each_start_from_their_profile_and_take_the_sweeps_overrides_then_their_own() {
        let req: SweepRequest = serde_json::from_str(
            r#"{"name": "v", "curricula": ["C1", "C2"], "tactile": ["none"], "objects": ["O1"], "seeds": 2, "episodes": 4,
                "profile": "lift", "world": {"friction": 0.8}, "ppo": {"epochs": 3},
                "variants": [{"name": "a"}, {"name": "b", "profile": "authors", "world": {"friction": 0.5}, "ppo": {"lambda": 0.9}}]}"#,
        )
        .unwrap();
        let def = req.resolve().unwrap();
        let trials = def.expand();
        assert_eq!(trials.len(), 8);
        let (a, b) = (&def.variants[0], &def.variants[1]);
        assert_eq!((a.world.friction, a.ppo.epochs, a.ppo.learning_rate), (0.8, 3, 3e-4));
        assert_eq!((b.world.friction, b.world.control_dt_s, b.ppo.epochs, b.ppo.lambda, b.ppo.rollout_steps), (0.5, 0.05, 3, 0.9, 256));
        assert_eq!(trials.iter().filter(|t| t.variant == "b" && t.profile == Profile::Authors).count(), 4);
        // Seeds vary slowest, then variants.
        assert_eq!(trials.iter().map(|t| (t.seed, t.variant.as_str())).collect::<Vec<_>>()[..4], [(1, "a"), (1, "a"), (1, "b"), (1, "b")]);
    }

    #[test]
    fn lr_phase_scales_reach_every_trial_and_bad_ones_are_named() {
        let ok: SweepRequest = serde_json::from_str(r#"{"preset": "quick", "lr_phase_scales": [1.0, 0.5]}"#).unwrap();
        assert!(ok.resolve().unwrap().expand().iter().all(|t| t.lr_scales() == [1.0, 0.5]));
        let bad: SweepRequest = serde_json::from_str(r#"{"preset": "quick", "lr_phase_scales": [1.0, -2.0]}"#).unwrap();
        assert_eq!(bad.resolve().unwrap_err()[0].field, "lr_phase_scales[1]");
    }

    #[test]
    fn preset_curricula_need_two_episodes() {
        let req: SweepRequest =
            serde_json::from_str(r#"{"name": "one", "curricula": ["C1"], "tactile": ["3d"], "objects": ["O1"], "seeds": 1, "episodes": 1}"#).unwrap();
        let errors = req.resolve().unwrap_err();
        assert_eq!(errors[0].field, "curricula[0]", "{errors:?}");
    }

    #[test]
    fn custom_curriculum_must_sum_to_episodes() {
        let req: SweepRequest = serde_json::from_str(
            r#"{"name": "c", "curricula": [{"id": "mine", "phases": [{"episodes": 3, "c_r": 0.51, "c_l": 0.0}, {"episodes": 3, "c_r": 0.0, "c_l": 0.49}]}],
                "tactile": ["3d"], "objects": ["O1"], "seeds": [5, 9], "episodes": 6}"#,
        )
        .unwrap();
        let def = req.clone().resolve().unwrap();
        assert_eq!(def.seeds, [5, 9]);
        let bad = SweepRequest { episodes: Some(7), ..req }.resolve().unwrap_err();
        assert_eq!(bad[0].field, "curricula[0].phases");
    }

    #[test]
    fn every_bad_field_is_named() {
        let req: SweepRequest = serde_json::from_str(
            r#"{"name": "", "curricula": ["C9"], "tactile": ["smell"], "objects": ["O7"], "seeds": 0, "episodes": 0,
                "lr_schedule": ["cosine"], "ppo": {"gamma": 2.0}}"#,
        )
        .unwrap();
        let fields: Vec<_> = req.resolve().unwrap_err().into_iter().map(|e| e.field).collect();
        assert_eq!(fields, ["name", "episodes", "curricula[0]", "tactile[0]", "objects[0]", "seeds", "lr_schedule[0]", "ppo.gamma"]);
    }

    #[test]
    fn labels_name_each_bad_tag_and_the_note_and_stay_out_of_the_definition() {
        let bad =
            SweepRequest { tags: Some(vec!["ok".into(), "".into(), "has space".into(), "ok".into()]), note: Some("a\u{7}bell".into()), ..tiny() };
        let fields: Vec<String> = bad.resolve().unwrap_err().into_iter().map(|e| e.field).collect();
        assert_eq!(fields, ["tags[1]", "tags[2]", "tags[3]", "note"]);
        let many = Labels { tags: Some((0..17).map(|i| format!("t{i}")).collect()), note: Some("x".repeat(2001)) };
        let fields: Vec<String> = many.validate().into_iter().map(|e| e.field).collect();
        assert_eq!(fields, ["tags", "note"]);
        let good = SweepRequest { tags: Some(vec!["screen".into(), "kl:0.01".into()]), note: Some("line one\nline two".into()), ..tiny() };
        assert_eq!(good.clone().resolve().unwrap(), tiny().resolve().unwrap(), "labels are not part of what runs");
    }

    #[test]
    fn oversized_sweep_is_refused() {
        let req = SweepRequest { preset: Some("paper".into()), seeds: Some(Seeds::Count(500)), ..Default::default() };
        let errs = req.resolve().unwrap_err();
        assert_eq!(errs[0].field, "trials");
    }
}
