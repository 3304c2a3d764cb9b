//! `train` (one trial, locally), `bench ppo-pendulum` (the proof that PPO learns) and
//! `bench trial` (end-to-end samples per second at the paper's PPO settings).

use std::io::Write;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{bail, Context};
use experiment::{params, Curriculum, EpisodeMetrics, LrSchedule, ObjectSpec, Profile, TactileMode, TrialSpec};
use indicatif::{ProgressBar, ProgressStyle};
use worker::trial::{run_trial, Checkpoint, Control, TrialSink, TrialTimes};

#[derive(clap::Args)]
pub struct TrainArgs {
    /// Curriculum preset C1–C5 (two halves, switching at the middle episode), C1a/C5a, or a
    /// curriculum as JSON (`{"id": …, "phases": [{"episodes": …, "c_r": …, "c_l": …}, …]}`,
    /// as a sweep writes it; its phases' episodes must add up to `--episodes`).
    #[arg(long, default_value = "C3")]
    pub curriculum: String,
    /// Tactile mode: none, 3d, normal or binary.
    #[arg(long, default_value = "3d")]
    pub tactile: String,
    /// Ball preset O1–O4, or a ball as JSON (every field of a sweep's custom object).
    #[arg(long, default_value = "O1")]
    pub object: String,
    /// Study profile: the world and learner (docs/profiles.md).
    #[arg(long, default_value = "paper", value_parser = super::profile_parser())]
    pub profile: Profile,
    /// Override one world parameter (any `SimConfig` field), e.g. `--world link_mass_kg=0.068`;
    /// repeat for more. VALUE is JSON (numbers, true/false, [a, b]) or a bare string.
    #[arg(long = "world", value_name = "KEY=VALUE")]
    pub world: Vec<String>,
    /// Override one PPO setting (any `PpoConfig` field), e.g. `--ppo rollout_steps=256`.
    #[arg(long = "ppo", value_name = "KEY=VALUE")]
    pub ppo: Vec<String>,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    #[arg(long, default_value_t = 2000)]
    pub episodes: u32,
    /// Control steps per episode (= PPO rollout length).
    #[arg(long, default_value_t = 1000)]
    pub steps_per_episode: u32,
    /// constant, linear or piecewise (the paper's curriculum-based scheduler).
    #[arg(long, default_value = "piecewise")]
    pub lr_schedule: String,
    /// Scale of the piecewise scheduler in each curriculum phase, as a JSON list (the paper's
    /// φ, η; 1 where missing).
    #[arg(long, value_name = "JSON")]
    pub lr_phase_scales: Option<String>,
    /// Adam step size before the schedule's multiplier (the profile's by default; a shortcut
    /// for `--ppo learning_rate=…`).
    #[arg(long)]
    pub learning_rate: Option<f64>,
    /// Entropy-bonus coefficient (the profile's by default; `--ppo ent_coef=…`).
    #[arg(long)]
    pub ent_coef: Option<f64>,
    /// CSV file with one row per episode (columns `EpisodeMetrics::COLUMNS`).
    #[arg(long, default_value = "metrics.csv")]
    pub out: PathBuf,
    /// Write the final policy here (safetensors), for `sim --controller policy`.
    #[arg(long)]
    pub save_policy: Option<PathBuf>,
    /// Write the latest checkpoint here every `--checkpoint-every` episodes.
    #[arg(long)]
    pub checkpoint: Option<PathBuf>,
    #[arg(long, default_value_t = 10)]
    pub checkpoint_every: u32,
    /// Resume from a checkpoint file written by `--checkpoint`; rows are appended to `--out`.
    #[arg(long)]
    pub resume: Option<PathBuf>,
    /// Stop after this episode, writing a checkpoint first (with `--checkpoint`).
    #[arg(long)]
    pub stop_after: Option<u32>,
}

/// A preset by its id, or the JSON a sweep would carry for one (`{…}`).
fn preset_or_json<T: serde::de::DeserializeOwned>(text: &str, preset: impl Fn(&str) -> Option<T>, flag: &str, what: &str) -> anyhow::Result<T> {
    if text.trim_start().starts_with('{') {
        serde_json::from_str(text).with_context(|| format!("{flag}: not a {what}: {text}"))
    } else {
        preset(text).with_context(|| format!("unknown {what} {text:?}"))
    }
}

/// Builds the trial a `train` invocation describes.
fn trial_spec(a: &TrainArgs) -> anyhow::Result<TrialSpec> {
    let tactile = TactileMode::parse(&a.tactile).with_context(|| format!("unknown tactile mode {:?}", a.tactile))?;
    let object = preset_or_json(&a.object, ObjectSpec::preset, "--object", "ball")?;
    let lr_schedule = LrSchedule::parse(&a.lr_schedule).with_context(|| format!("unknown LR schedule {:?}", a.lr_schedule))?;
    if a.episodes < 2 {
        bail!("--episodes must be at least 2 (one per curriculum half)");
    }
    let profile = a.profile;
    let curriculum = preset_or_json(&a.curriculum, |id| Curriculum::preset(id, a.episodes), "--curriculum", "curriculum")?;
    let mut spec = TrialSpec::of(curriculum, tactile, object, a.seed, a.episodes).with_profile(profile);
    if let Some(scales) = &a.lr_phase_scales {
        spec.lr_phase_scales = serde_json::from_str(scales).with_context(|| format!("--lr-phase-scales: not a JSON list of numbers: {scales}"))?;
    }
    spec.world = params::apply_assignments(&spec.world, &a.world, "world").map_err(anyhow::Error::msg)?;
    spec.ppo = params::apply_assignments(&spec.ppo, &a.ppo, "ppo").map_err(anyhow::Error::msg)?;
    spec.steps_per_episode = a.steps_per_episode;
    spec.lr_schedule = lr_schedule;
    spec.checkpoint_every = if a.checkpoint.is_some() { a.checkpoint_every } else { 0 };
    if let Some(lr) = a.learning_rate {
        spec.ppo.learning_rate = lr;
    }
    if let Some(c) = a.ent_coef {
        spec.ppo.ent_coef = c;
    }
    let mut errors = spec.validate();
    let never = experiment::trial::rollout_longer_than_trial(spec.ppo.rollout_steps, spec.episodes, spec.steps_per_episode);
    errors.extend(never.map(|why| format!("ppo.rollout_steps {why}")));
    if !errors.is_empty() {
        bail!("invalid trial: {}", errors.join("; "));
    }
    Ok(spec)
}

/// Writes rows to the CSV, draws the progress bar, saves checkpoints.
struct CliSink {
    csv: std::io::BufWriter<std::fs::File>,
    bar: ProgressBar,
    checkpoint: Option<PathBuf>,
    stop_after: Option<u32>,
    error: Option<anyhow::Error>,
}

impl TrialSink for CliSink {
    fn on_episode(&mut self, m: &EpisodeMetrics) -> Control {
        let row: Vec<String> = m.values().iter().enumerate().map(|(i, v)| if i == 0 { m.episode.to_string() } else { v.to_string() }).collect();
        if let Err(e) = writeln!(self.csv, "{}", row.join(",")).and_then(|_| self.csv.flush()) {
            self.error = Some(e.into());
            return Control::Stop;
        }
        self.bar.set_position(m.episode as u64);
        self.bar.set_message(format!(
            "reward {:8.1}  lift {:5.1} mm  in band {:5.1}%  rotations {:6.2}  lr×{:.3}",
            m.cumulative_reward, m.mean_lift_mm, m.lift_success_pct, m.rotations, m.lr_mult
        ));
        if self.stop_after == Some(m.episode) {
            return Control::CheckpointAndStop;
        }
        Control::Continue
    }

    fn on_checkpoint(&mut self, ck: &Checkpoint) -> Control {
        if let Some(path) = &self.checkpoint {
            // Write-then-rename, so an interrupted write never leaves a torn checkpoint.
            let tmp = path.with_extension("tmp");
            if let Err(e) = std::fs::write(&tmp, ck.as_bytes()).and_then(|_| std::fs::rename(&tmp, path)) {
                self.error = Some(e.into());
                return Control::Stop;
            }
        }
        Control::Continue
    }
}

pub fn run(args: TrainArgs) -> anyhow::Result<()> {
    super::init_tracing();
    ppo::init_single_thread();
    let spec = trial_spec(&args)?;
    let resume = match &args.resume {
        Some(p) => Some(Checkpoint::from_bytes(&std::fs::read(p).with_context(|| format!("reading {}", p.display()))?)?),
        None => None,
    };
    let csv = if let Some(ck) = &resume {
        keep_rows_up_to(&args.out, ck.episodes_done())?;
        std::fs::OpenOptions::new().append(true).open(&args.out)
    } else {
        std::fs::File::create(&args.out).and_then(|mut f| writeln!(f, "{}", EpisodeMetrics::COLUMNS.join(",")).map(|_| f))
    }
    .with_context(|| format!("opening {}", args.out.display()))?;
    let bar = ProgressBar::new(spec.episodes as u64);
    bar.set_style(
        ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {pos}/{len} episodes, ETA {eta}  {msg}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar.set_position(resume.as_ref().map_or(0, |c| c.episodes_done() as u64));
    bar.reset_eta();
    tracing::info!(
        curriculum = %spec.curriculum.label(), tactile = spec.tactile.as_str(), object = %spec.object.id, profile = spec.profile.as_str(),
        seed = spec.seed, episodes = spec.episodes, steps_per_episode = spec.steps_per_episode, "training"
    );
    let mut sink = CliSink { csv: std::io::BufWriter::new(csv), bar, checkpoint: args.checkpoint.clone(), stop_after: args.stop_after, error: None };
    let end = run_trial(&spec, resume.as_ref(), &mut sink)?;
    sink.bar.finish();
    if let Some(e) = sink.error {
        return Err(e);
    }
    if let Some(p) = &args.save_policy {
        end.policy.save(p).with_context(|| format!("writing {}", p.display()))?;
        println!("policy={}", p.display());
    }
    let t = &end.times;
    println!(
        "episodes={} physics_s={:.1} policy_s={:.1} update_s={:.1} other_s={:.1} metrics={}",
        end.episodes_done,
        t.physics.as_secs_f64(),
        t.policy.as_secs_f64(),
        t.update.as_secs_f64(),
        t.other.as_secs_f64(),
        args.out.display()
    );
    Ok(())
}

/// Drops the rows a crashed run wrote after its last checkpoint, so the resumed run's rows
/// follow on without duplicates.
fn keep_rows_up_to(path: &std::path::Path, episodes_done: u32) -> anyhow::Result<()> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {} to resume it", path.display()))?;
    let mut kept = String::new();
    for (i, line) in text.lines().enumerate() {
        let episode = line.split(',').next().and_then(|e| e.parse::<u32>().ok());
        if i == 0 || episode.is_some_and(|e| e <= episodes_done) {
            kept.push_str(line);
            kept.push('\n');
        }
    }
    std::fs::write(path, kept).with_context(|| format!("rewriting {}", path.display()))
}

#[derive(clap::Args)]
pub struct BenchPendulumArgs {
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Environment steps of training.
    #[arg(long, default_value_t = 200_000)]
    pub steps: u64,
}

/// Trains PPO on Pendulum-v1 with [`ppo::pendulum::PendulumConfig::tuned`] and prints the
/// mean return of 10 deterministic evaluation episodes last (`mean_return=<value>`).
pub fn bench_pendulum(args: BenchPendulumArgs) -> anyhow::Result<()> {
    ppo::init_single_thread();
    let cfg = ppo::pendulum::PendulumConfig::tuned();
    let t0 = Instant::now();
    let mut updates = 0u32;
    let report = ppo::pendulum::train(&cfg, args.seed, args.steps, &mut |steps, recent| {
        updates += 1;
        if updates.is_multiple_of(10) {
            println!("steps={steps} train_return_last10={recent:.1}");
        }
    })?;
    println!("untrained_mean_return={:.1} steps={} seconds={:.1}", report.initial_mean_return, report.steps, t0.elapsed().as_secs_f64());
    println!("mean_return={:.1}", report.mean_return);
    Ok(())
}

#[derive(clap::Args)]
pub struct BenchTrialArgs {
    #[arg(long, default_value_t = 5)]
    pub episodes: u32,
    #[arg(long, default_value_t = 1000)]
    pub steps_per_episode: u32,
    /// Study profile whose world and learner to time.
    #[arg(long, default_value = "paper", value_parser = super::profile_parser())]
    pub profile: Profile,
    /// Trials run at once, one thread each (seeds 1..=slots), as a worker's slots run them.
    /// With more than one, the single-slot rate is measured first and the per-slot rate is
    /// compared with it.
    #[arg(long, default_value_t = 1)]
    pub slots: u32,
    /// Override one world parameter (any `SimConfig` field), e.g. `--world planar_body_locks=false`;
    /// repeatable.
    #[arg(long = "world", value_name = "KEY=VALUE")]
    pub world: Vec<String>,
    /// Times the single-slot trial is run; with more than one, each run's line is printed and
    /// `samples_per_s` is their median (on a shared or virtual machine, runs differ by 10–30 %).
    #[arg(long, default_value_t = 1)]
    pub repeat: u32,
}

struct Discard;
impl TrialSink for Discard {
    fn on_episode(&mut self, _: &EpisodeMetrics) -> Control {
        Control::Continue
    }
    fn on_checkpoint(&mut self, _: &Checkpoint) -> Control {
        Control::Continue
    }
}

/// The benchmark's trial: C3, 3D force, O1, in a profile's world and learner (the paper's by
/// default: 1,000-step rollouts, 8 epochs, minibatch 64), no checkpoints.
fn bench_spec(args: &BenchTrialArgs, seed: u64) -> anyhow::Result<TrialSpec> {
    let profile = args.profile;
    let mut spec =
        TrialSpec::paper("C3", TactileMode::Force3d, ObjectSpec::o1(), seed, args.episodes.max(2)).expect("C3 is a preset").with_profile(profile);
    spec.steps_per_episode = args.steps_per_episode;
    spec.checkpoint_every = 0;
    spec.world = experiment::params::apply_assignments(&spec.world, &args.world, "world").map_err(anyhow::Error::msg)?;
    let errors = spec.world.validate();
    if !errors.is_empty() {
        anyhow::bail!("invalid world: {}", errors.iter().map(|(f, m)| format!("world.{f}: {m}")).collect::<Vec<_>>().join("; "));
    }
    Ok(spec)
}

/// Runs `slots` bench trials at once; returns each one's stage times and the wall time of all.
fn bench_slots(args: &BenchTrialArgs, slots: u32) -> anyhow::Result<(Vec<TrialTimes>, f64)> {
    let specs = (1..=slots as u64).map(|seed| bench_spec(args, seed)).collect::<anyhow::Result<Vec<_>>>()?;
    let t0 = Instant::now();
    let ends = std::thread::scope(|scope| {
        let handles: Vec<_> = specs.iter().map(|spec| scope.spawn(move || run_trial(spec, None, &mut Discard))).collect();
        handles.into_iter().map(|h| h.join().expect("a bench trial panicked")).collect::<Result<Vec<_>, _>>()
    })?;
    Ok((ends.into_iter().map(|e| e.times).collect(), t0.elapsed().as_secs_f64()))
}

/// A fixed short trial (C3, 3D force, O1) in a profile's world and learner. Prints µs per
/// sample by stage (physics, policy, update, other), then `samples_per_s=` (one slot's rate;
/// with `--slots N`, the rate per slot of N trials at once, and its ratio to one slot's).
pub fn bench_trial(args: BenchTrialArgs) -> anyhow::Result<()> {
    ppo::init_single_thread();
    let samples = args.episodes.max(2) as f64 * args.steps_per_episode as f64;
    let us = |d: std::time::Duration| 1e6 * d.as_secs_f64() / samples;
    let mut rates = Vec::new();
    for _ in 0..args.repeat.max(1) {
        let (times, wall) = bench_slots(&args, 1)?;
        let t = &times[0];
        println!("profile={} episodes={} samples={samples} wall_s={wall:.2} (one thread)", args.profile.as_str(), args.episodes.max(2));
        println!(
            "us_per_sample: physics={:.1} policy={:.1} update={:.1} other={:.1} total={:.1}",
            us(t.physics),
            us(t.policy),
            us(t.update),
            us(t.other),
            us(t.total())
        );
        rates.push(samples / wall);
    }
    rates.sort_by(f64::total_cmp);
    let one_slot = rates[rates.len() / 2];
    if rates.len() > 1 {
        println!("runs={} samples_per_s_min={:.0} median={one_slot:.0} max={:.0}", rates.len(), rates[0], rates[rates.len() - 1]);
    }
    if args.slots <= 1 {
        println!("samples_per_s={one_slot:.0}");
        return Ok(());
    }
    let (_, wall_n) = bench_slots(&args, args.slots)?;
    let per_slot = samples / wall_n;
    println!(
        "slots={} wall_s={wall_n:.2} samples_per_s_all_slots={:.0} per_slot_vs_one_slot={:.2}",
        args.slots,
        per_slot * args.slots as f64,
        per_slot / one_slot
    );
    println!("samples_per_s={per_slot:.0}");
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;
    use experiment::command::{train_args, train_command, PROGRAM};

    #[derive(Parser)]
    struct Line {
        #[command(flatten)]
        train: TrainArgs,
    }

    /// What `train` builds from the trial's own command line.
    fn rebuilt(spec: &TrialSpec) -> TrialSpec {
        let words = shlex::split(&train_command(spec)).expect("a shell reads the line back");
        assert_eq!(words[..2], [PROGRAM, "train"]);
        assert_eq!(words[2..], train_args(spec), "quoting changes no argument");
        let line = Line::try_parse_from(std::iter::once("train".to_string()).chain(words[2..].iter().cloned())).expect("train accepts its own line");
        trial_spec(&line.train).expect("a valid trial")
    }

    /// The spec a local run takes: no checkpoints, replays or variant (none changes a row).
    fn as_run_locally(spec: &TrialSpec) -> TrialSpec {
        TrialSpec { checkpoint_every: 0, replay_every: None, variant: String::new(), ..spec.clone() }
    }

    #[test]
    fn every_kind_of_trial_is_rebuilt_exactly_from_its_train_command() {
        let preset = |c: &str, p: Profile| TrialSpec::paper(c, TactileMode::Force3d, ObjectSpec::o2(), 11, 400).unwrap().with_profile(p);
        let mut overridden = preset("C5", Profile::LiftBatch);
        overridden.ppo.target_kl = Some(0.01);
        overridden.ppo.target_kl_updates = Some(75);
        overridden.ppo.log_std_range = Some([-2.0, 0.5]);
        overridden.ppo.learning_rate = 0.1 + 0.2;
        overridden.world.planar_body_locks = false;
        overridden.lr_schedule = LrSchedule::Piecewise;
        overridden.lr_phase_scales = vec![0.5, 1.25];
        overridden.checkpoint_every = 50;
        overridden.variant = "kl".into();
        let mut custom = preset("C1", Profile::LiftNorm);
        custom.curriculum = Curriculum { id: "lift only, 'then' both".into(), phases: custom.curriculum.phases.clone() };
        custom.curriculum.phases[0].episodes = 150;
        custom.curriculum.phases[1].episodes = 250;
        custom.object = ObjectSpec { id: "my ball".into(), mass_kg: 0.07, ..ObjectSpec::o3() };
        custom.steps_per_episode = 300;
        let adaptive = preset("C1a", Profile::Lift);
        for spec in [preset("C3", Profile::Paper), preset("C2", Profile::Authors), overridden, custom, adaptive] {
            assert!(spec.validate().is_empty(), "{:?}", spec.validate());
            assert_eq!(rebuilt(&spec), as_run_locally(&spec), "{}", train_command(&spec));
        }
    }
}
