//! The trial runner on short trials: well-formed, deterministic metrics; the curriculum switch;
//! checkpoints that resume bit for bit; the sink's control.

use experiment::replay::{Replay, EVAL_SEED, REPLAY_COLUMNS};
use experiment::{Curriculum, EpisodeMetrics, LrSchedule, ObjectSpec, TactileMode, TrialSpec};
use ppo::Policy;
use worker::trial::{evaluate, run_trial, Checkpoint, Control, TrialError, TrialSink};

/// A C1 trial ([L | L+R]) of `episodes` short episodes.
fn short_trial(episodes: u32, seed: u64) -> TrialSpec {
    let mut spec = TrialSpec::paper("C1", TactileMode::Force3d, ObjectSpec::o1(), seed, episodes).unwrap();
    spec.steps_per_episode = 120;
    spec.checkpoint_every = 2;
    spec
}

/// Records everything; answers `Control` from a script keyed by episode.
#[derive(Default)]
struct Recorder {
    metrics: Vec<EpisodeMetrics>,
    checkpoints: Vec<Checkpoint>,
    stop_after: Option<(u32, Control)>,
    /// Some: ask for replays, and keep them with their policies.
    replays: Option<Vec<(Replay, Policy)>>,
}

impl TrialSink for Recorder {
    fn on_episode(&mut self, m: &EpisodeMetrics) -> Control {
        self.metrics.push(*m);
        match self.stop_after {
            Some((ep, c)) if ep == m.episode => c,
            _ => Control::Continue,
        }
    }
    fn on_checkpoint(&mut self, ck: &Checkpoint) -> Control {
        self.checkpoints.push(ck.clone());
        Control::Continue
    }
    fn wants_replays(&self) -> bool {
        self.replays.is_some()
    }
    fn on_replay(&mut self, replay: &Replay, policy: &Policy) -> Control {
        self.replays.as_mut().unwrap().push((replay.clone(), policy.clone()));
        Control::Continue
    }
}

fn run(spec: &TrialSpec, resume: Option<&Checkpoint>) -> Recorder {
    let mut rec = Recorder::default();
    let end = run_trial(spec, resume, &mut rec).unwrap();
    assert!(end.completed && end.episodes_done == spec.episodes);
    rec
}

#[test]
fn metrics_are_well_formed_deterministic_and_follow_the_curriculum_switch() {
    let spec = short_trial(4, 1);
    let a = run(&spec, None).metrics;
    assert_eq!(a.iter().map(|m| m.episode).collect::<Vec<_>>(), [1, 2, 3, 4]);
    for m in &a {
        assert!(m.is_finite(), "{m:?}");
        assert!((m.cumulative_reward - (m.reward_rot + m.reward_lift)).abs() < 1e-9);
        assert!(m.reward_lift <= 0.0 && (0.0..=100.0).contains(&m.lift_success_pct) && (0.0..=100.0).contains(&m.contact_pct));
        assert!(m.max_lift_mm >= m.mean_lift_mm - 1e-9 && m.entropy.is_finite() && m.value_loss >= 0.0);
    }
    // C1: lift only for episodes 1–2, then lift + rotation.
    let coeffs: Vec<(f64, f64)> = a.iter().map(|m| (m.c_r, m.c_l)).collect();
    assert_eq!(coeffs, [(0.0, 0.49), (0.0, 0.49), (0.51, 0.49), (0.51, 0.49)]);
    assert!(a[..2].iter().all(|m| m.reward_rot == 0.0));
    // The piecewise scheduler restarts at the switch: 1, ½ in phase 1; 0 at T1, then ¼ (t=3/4 T).
    let lr: Vec<f64> = a.iter().map(|m| m.lr_mult).collect();
    assert_eq!(lr, [1.0, 0.5, 0.0, 0.25]);

    let b = run(&spec, None).metrics;
    assert_eq!(a, b, "same spec must give the same metrics bit for bit");
    let c = run(&short_trial(4, 2), None).metrics;
    assert_ne!(a, c, "another seed must give another trial");
}

#[test]
fn resumed_trial_emits_the_same_metrics_as_an_uninterrupted_one() {
    let spec = short_trial(6, 3);
    let straight = run(&spec, None);
    assert_eq!(straight.checkpoints.iter().map(Checkpoint::episodes_done).collect::<Vec<_>>(), [2, 4, 6]);
    // Through bytes, as the checkpoint travels over HTTP and into SQLite.
    let ck = Checkpoint::from_bytes(&straight.checkpoints[0].to_bytes()).unwrap();
    assert_eq!(ck.episodes_done(), 2);
    // The coordinator reads the same count from the bytes, through the protocol's reader.
    let counts: Vec<Option<u32>> = straight.checkpoints.iter().map(|c| experiment::protocol::checkpoint_episodes_done(c.as_bytes())).collect();
    assert_eq!(counts, [Some(2), Some(4), Some(6)]);
    let resumed = run(&spec, Some(&ck));
    assert_eq!(resumed.metrics.first().map(|m| m.episode), Some(3));
    assert_eq!(resumed.metrics, straight.metrics[2..]);
    assert_eq!(resumed.checkpoints.last().unwrap().to_bytes(), straight.checkpoints.last().unwrap().to_bytes());
}

#[test]
fn checkpoint_and_stop_emits_a_checkpoint_then_stops_and_stop_does_not() {
    let spec = short_trial(4, 1);
    let mut rec = Recorder { stop_after: Some((1, Control::CheckpointAndStop)), ..Default::default() };
    let end = run_trial(&spec, None, &mut rec).unwrap();
    assert!(!end.completed);
    assert_eq!(end.episodes_done, 1);
    assert_eq!(rec.checkpoints.iter().map(Checkpoint::episodes_done).collect::<Vec<_>>(), [1]);

    let mut rec = Recorder { stop_after: Some((3, Control::Stop)), ..Default::default() };
    let end = run_trial(&spec, None, &mut rec).unwrap();
    assert_eq!((end.completed, end.episodes_done, rec.metrics.len()), (false, 3, 3));
    assert_eq!(rec.checkpoints.iter().map(Checkpoint::episodes_done).collect::<Vec<_>>(), [2]);
}

#[test]
fn checkpoint_of_another_trial_or_garbage_is_refused() {
    let spec = short_trial(2, 1);
    let ck = run(&spec, None).checkpoints.pop().unwrap();
    let other = short_trial(2, 9);
    assert!(matches!(run_trial(&other, Some(&ck), &mut Recorder::default()), Err(TrialError::CheckpointMismatch(_))));
    let bytes = ck.to_bytes();
    assert!(Checkpoint::from_bytes(&bytes[..bytes.len() - 10]).is_err());
    assert!(Checkpoint::from_bytes(b"not a checkpoint").is_err());
    let policy = ck.policy().unwrap();
    assert_eq!((policy.obs_dim(), policy.act_dim()), (23, 7));
}

#[test]
fn spec_whose_episodes_disagree_with_its_curriculum_is_invalid() {
    let mut spec = short_trial(4, 1);
    spec.curriculum = Curriculum::preset("C2", 6).unwrap();
    assert!(matches!(run_trial(&spec, None, &mut Recorder::default()), Err(TrialError::InvalidSpec(_))));
}

#[test]
fn piecewise_phase_scales_multiply_each_phase_of_the_schedule() {
    let mut spec = short_trial(4, 1);
    // φ = 1, η = 2: the second phase starts at 2·(1 − t/T) instead of 1·(1 − t/T).
    spec.lr_phase_scales = vec![1.0, 2.0];
    let lr: Vec<f64> = run(&spec, None).metrics.iter().map(|m| m.lr_mult).collect();
    assert_eq!(lr, [1.0, 0.5, 0.0, 0.5]);
}

/// PPO1's segments: 50-step rollouts that cross the 120-step episodes, with the authors' fixed
/// LR phase ends in samples.
fn segmented_trial(episodes: u32, seed: u64) -> TrialSpec {
    let mut spec = short_trial(episodes, seed);
    spec.ppo.rollout_steps = 50;
    spec.ppo.lr_phase_end_samples = vec![300, 600];
    spec.checkpoint_every = 1;
    spec
}

#[test]
fn segmented_rollouts_update_every_n_steps_and_differ_from_per_episode_ones() {
    let spec = segmented_trial(4, 1);
    let a = run(&spec, None).metrics;
    assert_eq!(a.len(), 4);
    // 480 steps in 50-step segments: updates after 50, 100, …, 450, each at the multiplier of the
    // sample count its segment started at. Episode 1 (steps 1–120) last saw the update of steps
    // 51–100 (1 − 50/300); episode 2 that of 151–200 (1 − 150/300); episode 3 that of 301–350,
    // which starts at the end of the first phase (0); episode 4 that of 401–450 (1 − 400/600).
    let lr: Vec<f64> = a.iter().map(|m| m.lr_mult).collect();
    let expect = [1.0 - 50.0 / 300.0, 1.0 - 150.0 / 300.0, 0.0, 1.0 - 400.0 / 600.0];
    for (got, want) in lr.iter().zip(expect) {
        assert!((got - want).abs() < 1e-12, "lr_mult {lr:?}, expected {expect:?}");
    }
    assert_eq!(a, run(&spec, None).metrics, "segmented trials are deterministic too");
    assert_ne!(a, run(&short_trial(4, 1), None).metrics);
}

#[test]
fn segmented_trial_resumes_bit_identically_from_a_checkpoint_mid_rollout() {
    let spec = segmented_trial(5, 2);
    let straight = run(&spec, None);
    // After episode 1 (120 steps) the segment of steps 101–150 holds 20 steps; after episode 2,
    // 40; after 3 (360), 10: every checkpoint falls inside a rollout.
    for k in 0..4 {
        let ck = Checkpoint::from_bytes(&straight.checkpoints[k].to_bytes()).unwrap();
        let resumed = run(&spec, Some(&ck));
        assert_eq!(resumed.metrics, straight.metrics[k + 1..], "resumed after episode {}", k + 1);
        assert_eq!(resumed.checkpoints.last().unwrap().to_bytes(), straight.checkpoints.last().unwrap().to_bytes());
    }
    // A per-episode trial refuses a segmented checkpoint and vice versa.
    let ck = straight.checkpoints[0].clone();
    let mut per_episode = spec.clone();
    per_episode.ppo.rollout_steps = 0;
    assert!(run_trial(&per_episode, Some(&ck), &mut Recorder::default()).is_err());
}

#[test]
fn trial_runs_the_world_of_its_spec() {
    let paper = run(&short_trial(2, 1), None).metrics;
    let mut heavy = short_trial(2, 1);
    heavy.world.link_mass_kg = 0.068;
    assert_ne!(paper, run(&heavy, None).metrics, "the spec's world must reach the simulator");
    let mut bad = short_trial(2, 1);
    bad.world.substeps = 0;
    match run_trial(&bad, None, &mut Recorder::default()) {
        Err(TrialError::InvalidSpec(m)) => assert!(m.contains("world.substeps"), "{m}"),
        other => panic!("expected an invalid spec, got {:?}", other.map(|e| e.episodes_done)),
    }
}

#[test]
fn replays_come_at_each_checkpoint_and_the_end_and_leave_the_metrics_unchanged() {
    // 5 episodes, checkpoints after 2 and 4: replays after 2, 4 and 5 (the end).
    let spec = short_trial(5, 2);
    let plain = run(&spec, None);
    let mut rec = Recorder { replays: Some(Vec::new()), ..Default::default() };
    let end = run_trial(&spec, None, &mut rec).unwrap();
    assert_eq!(rec.metrics, plain.metrics, "evaluation episodes must not disturb training");
    assert_eq!(rec.checkpoints.last().unwrap().to_bytes(), plain.checkpoints.last().unwrap().to_bytes());

    let replays = rec.replays.unwrap();
    assert_eq!(replays.iter().map(|(r, _)| r.episode).collect::<Vec<_>>(), [2, 4, 5]);
    for (r, policy) in &replays {
        assert!(r.validate(spec.episodes).is_empty(), "{:?}", r.validate(spec.episodes));
        assert_eq!((r.eval_seed, r.steps, r.every, r.frames.len()), (EVAL_SEED, 120, 5, 24));
        assert_eq!(r.columns, REPLAY_COLUMNS);
        // The same policy replays the same episode: the replay is a function of the policy.
        assert_eq!(evaluate(&spec, policy, r.episode), *r);
    }
    // The checkpoint's policy is the one that played its replay, named by the trial; the last
    // is the trial's.
    let named = serde_json::to_string(&spec).unwrap();
    assert_eq!(replays[0].1.trial_spec.as_deref(), Some(named.as_str()), "a replay's policy names its trial");
    assert_eq!(replays[0].1, rec.checkpoints[0].policy().unwrap().with_trial_spec(named));
    assert_eq!(replays[2].1, end.policy);
    assert_ne!(replays[0].0.frames, replays[2].0.frames, "the policy changed between checkpoints");
    // The ball starts at rest on the floor: its first frame is near z = radius.
    assert!((replays[0].0.frames[0][1] as f64 - spec.object.radius_m).abs() < 0.01);
}

/// The study's trials before the fused update (docs/reproduction.md: the first `lift` core, and every
/// trial run by commit 7ee44ea) stay reproducible: with `backprop = candle` this build gives
/// their numbers bit for bit. The figures are that build's `waddington train --profile lift
/// --curriculum C1 --tactile 3d --episodes 3 --steps-per-episode 200 --seed 5`, in the world of
/// that time: the hand held in its plane by joint rows (`planar_body_locks: false`). A change to
/// that world or the candle path breaks this test on purpose: such a change must say in the
/// README that the earlier trials no longer reproduce.
#[test]
fn candle_backprop_reproduces_trials_run_before_the_fused_update_bit_for_bit() {
    let mut spec = TrialSpec::paper("C1", TactileMode::Force3d, ObjectSpec::o1(), 5, 3).unwrap().with_profile(experiment::Profile::Lift);
    spec.world.planar_body_locks = false;
    spec.steps_per_episode = 200;
    spec.checkpoint_every = 0;
    spec.ppo.backprop = experiment::ppo_config::Backprop::Candle;
    let rewards: Vec<f64> = run(&spec, None).metrics.iter().map(|m| m.cumulative_reward).collect();
    assert_eq!(rewards, [-234.24998399708437, -287.676589591767, -293.10277343827033]);
    spec.ppo.backprop = experiment::ppo_config::Backprop::Fused;
    let fused: Vec<f64> = run(&spec, None).metrics.iter().map(|m| m.cumulative_reward).collect();
    assert_eq!(fused[0], rewards[0], "the first episode runs before any update");
    assert_ne!(fused, rewards, "the fused path rounds differently");
}

#[test]
fn lift_norm_trial_is_deterministic_and_resumes_with_its_observation_statistics() {
    // The lift-norm learner carries running observation statistics in its checkpoint; a trial
    // resumed from one must continue exactly, and the normalisation must change the trial.
    let spec = short_trial(6, 3).with_profile(experiment::Profile::LiftNorm);
    assert!(spec.ppo.obs_norm && spec.ppo.reward_scale == 0.1);
    let straight = run(&spec, None);
    assert_eq!(straight.metrics, run(&spec, None).metrics, "same spec, same metrics bit for bit");
    let ck = Checkpoint::from_bytes(&straight.checkpoints[0].to_bytes()).unwrap();
    let resumed = run(&spec, Some(&ck));
    assert_eq!(resumed.metrics, straight.metrics[2..]);
    let lift = run(&short_trial(6, 3).with_profile(experiment::Profile::Lift), None);
    assert_ne!(lift.metrics, straight.metrics);
}

#[test]
fn correlated_action_noise_changes_the_trial_and_resumes_bit_for_bit() {
    // The noise restarts at every episode, so a checkpoint (between episodes) needs no noise
    // state: a trial resumed from one continues exactly.
    let mut spec = short_trial(6, 3).with_profile(experiment::Profile::LiftBatch);
    spec.ppo.rollout_steps = 200; // segments crossing episode ends, cut mid-episode
    let independent = run(&spec, None);
    spec.ppo.action_noise_correlation = 0.95;
    let straight = run(&spec, None);
    assert_ne!(straight.metrics, independent.metrics, "correlated noise must change the trial");
    assert_eq!(straight.metrics, run(&spec, None).metrics, "same spec, same metrics bit for bit");
    let ck = Checkpoint::from_bytes(&straight.checkpoints[0].to_bytes()).unwrap();
    assert_eq!(run(&spec, Some(&ck)).metrics, straight.metrics[2..]);
}

/// C1 over 8 short episodes whose lift-only phase (at most 6 episodes) ends once the mean
/// highest lift of its last two episodes is at least `at_least` mm; checkpoints every episode.
fn adaptive_trial(at_least: f64) -> TrialSpec {
    use experiment::curriculum::{Criterion, Phase};
    let mut spec = short_trial(8, 5);
    spec.checkpoint_every = 1;
    let rule = Criterion { metric: "max_lift_mm".into(), window: 2, at_least: Some(at_least), plateau: None, min_episodes: 0 };
    spec.curriculum =
        Curriculum { id: "C1-adaptive".into(), phases: vec![Phase { until: Some(rule), ..Phase::fixed(6, 0.0, 0.49) }, Phase::fixed(2, 0.51, 0.49)] };
    spec
}

#[test]
fn adaptive_phase_switches_on_its_criterion_or_at_its_longest_and_resumes_bit_for_bit() {
    let coeffs = |r: &Recorder| r.metrics.iter().map(|m| m.c_r).collect::<Vec<_>>();
    // Met as soon as its window is full: the switch after episode 2, and the last phase takes
    // the six episodes left. The piecewise scheduler follows: the update at the switch runs at 0.
    let early_spec = adaptive_trial(-1e6);
    let early = run(&early_spec, None);
    assert_eq!(coeffs(&early), [0.0, 0.0, 0.51, 0.51, 0.51, 0.51, 0.51, 0.51]);
    assert_eq!(early.metrics[2].lr_mult, 0.0);
    assert!(early.metrics[3].lr_mult > 0.0);
    assert_eq!(early_spec.curriculum.switches_in(&early.metrics), [2]);
    // Never met: the switch at the phase's longest, 6 episodes.
    let never_spec = adaptive_trial(1e9);
    let never = run(&never_spec, None);
    assert_eq!(coeffs(&never), [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.51, 0.51]);
    assert_eq!(never_spec.curriculum.switches_in(&never.metrics), [6]);
    // Resumed inside the adaptive phase (the criterion's window half full) and after the
    // switch: the same rows, bit for bit.
    for (spec, straight) in [(&early_spec, &early), (&never_spec, &never)] {
        for k in [1, 4] {
            let ck = Checkpoint::from_bytes(&straight.checkpoints[k - 1].to_bytes()).unwrap();
            assert_eq!(ck.episodes_done() as usize, k);
            assert_eq!(run(spec, Some(&ck)).metrics, straight.metrics[k..], "resumed after {k} episodes");
        }
    }
}

#[test]
fn each_row_counts_its_updates_minibatch_steps_fewer_when_a_kl_limit_ends_the_epochs() {
    // 120-step episodes, one update each: ⌊120 / 64⌋ = 1 minibatch per epoch, 8 epochs; a
    // constant rate (the paper's scheduler is at 0 where a phase ends, and a step of size 0
    // moves nothing).
    let mut spec = short_trial(3, 1);
    spec.lr_schedule = LrSchedule::Constant;
    let plain = run(&spec, None).metrics;
    assert!(plain.iter().all(|m| m.minibatch_steps == Some(8)), "{:?}", plain.iter().map(|m| m.minibatch_steps).collect::<Vec<_>>());
    // A limit no second minibatch can meet: each update takes its first step only.
    let mut tight = spec.clone();
    tight.ppo.target_kl = Some(1e-9);
    let limited = run(&tight, None).metrics;
    assert!(limited.iter().all(|m| m.minibatch_steps == Some(1)), "{:?}", limited.iter().map(|m| m.minibatch_steps).collect::<Vec<_>>());
}

#[test]
fn a_checkpoint_of_a_build_without_minibatch_steps_resumes_with_the_column_unmeasured_until_the_next_update() {
    // 200-step rollouts across 120-step episodes: updates after steps 200 and 400. The
    // checkpoint after episode 2 (step 240) holds 40 steps of a rollout and the figures of the
    // update after step 200, which episode 3's row (steps 241–360) repeats.
    let mut spec = segmented_trial(4, 2);
    spec.ppo.rollout_steps = 200;
    let straight = run(&spec, None);
    let steps: Vec<_> = straight.metrics.iter().map(|m| m.minibatch_steps).collect();
    assert_eq!(steps, [Some(0), Some(24), Some(24), Some(24)], "none before the first update, then 8 epochs × ⌊200 / 64⌋");
    let bytes = straight.checkpoints[1].to_bytes();
    let len = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
    let mut header: serde_json::Value = serde_json::from_slice(&bytes[8..8 + len]).unwrap();
    assert_eq!(header["pending"]["last_minibatch_steps"], 24, "{header}");
    header["pending"].as_object_mut().unwrap().remove("last_minibatch_steps");
    let old_header = serde_json::to_vec(&header).unwrap();
    let mut old = (old_header.len() as u64).to_le_bytes().to_vec();
    old.extend_from_slice(&old_header);
    old.extend_from_slice(&bytes[8 + len..]);
    let resumed = run(&spec, Some(&Checkpoint::from_bytes(&old).unwrap()));
    assert_eq!(resumed.metrics.iter().map(|m| m.minibatch_steps).collect::<Vec<_>>(), [None, Some(24)]);
    // Every other column is exactly the undisturbed run's.
    let without = |m: &EpisodeMetrics| EpisodeMetrics { minibatch_steps: None, ..*m };
    assert_eq!(resumed.metrics.iter().map(without).collect::<Vec<_>>(), straight.metrics[2..].iter().map(without).collect::<Vec<_>>());
}
