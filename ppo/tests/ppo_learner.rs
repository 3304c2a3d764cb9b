//! Behaviour of the learner: forwards agree, runs are reproducible, state round-trips exactly,
//! policy files replay, and PPO learns Pendulum.

use candle_core::{Device, Tensor};
use experiment::ppo_config::InitScheme;
use experiment::PpoConfig;
use ppo::nets::{Mlp, MlpVars};
use ppo::pendulum::{self, PendulumConfig};
use ppo::{Agent, Policy, Rollout, StepEnd};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const OBS: usize = 5;
const ACT: usize = 2;

/// A toy task: reward for matching the first two observation values.
fn toy_rollout(agent: &mut Agent, steps: usize, seed: u64) -> Rollout {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut r = Rollout::new(OBS, ACT);
    for t in 0..steps {
        let obs: Vec<f32> = (0..OBS).map(|_| rng.random::<f32>() * 2.0 - 1.0).collect();
        let a = agent.act(&obs);
        let reward = -((a[0].clamp(-1.0, 1.0) - obs[0]).powi(2) + (a[1].clamp(-1.0, 1.0) - obs[1]).powi(2));
        let end = if t + 1 == steps { StepEnd::Terminal } else { StepEnd::Continue };
        r.push(&obs, &a, reward, end, &[]);
    }
    r
}

fn fast_config() -> PpoConfig {
    PpoConfig { epochs: 2, minibatch: 32, learning_rate: 1e-3, ..PpoConfig::default() }
}

#[test]
fn hand_written_forward_matches_candle_to_1e_6() {
    for scheme in [InitScheme::Normc, InitScheme::Orthogonal] {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mlp = Mlp::init(23, 64, 7, scheme, 1.0, &mut rng);
        let vars = MlpVars::new(&mlp, &Device::Cpu).unwrap();
        let xs: Vec<f32> = (0..8 * 23).map(|_| rng.random::<f32>() * 4.0 - 2.0).collect();
        let batch: Vec<Vec<f32>> = vars.forward(&Tensor::from_slice(&xs, (8, 23), &Device::Cpu).unwrap()).unwrap().to_vec2().unwrap();
        for (row, x) in batch.iter().zip(xs.chunks(23)) {
            let hand = mlp.forward(x);
            for (a, b) in row.iter().zip(&hand) {
                assert!((a - b).abs() < 1e-6, "{scheme:?}: candle {a} vs hand {b}");
            }
        }
    }
}

#[test]
fn same_seed_and_config_give_bit_identical_training() {
    let run = |seed, cfg: PpoConfig| {
        let mut agent = Agent::new(OBS, ACT, cfg, seed).unwrap();
        let mut stats = Vec::new();
        for k in 0..3 {
            let r = toy_rollout(&mut agent, 200, k);
            stats.push(agent.update(&r, 1.0).unwrap());
        }
        (agent.state_bytes(), stats)
    };
    let (a, sa) = run(7, fast_config());
    let (b, sb) = run(7, fast_config());
    let (c, _) = run(8, fast_config());
    assert_eq!(sa, sb);
    assert!(a == b, "same seed must give the same state bytes");
    assert!(a != c, "another seed must give another run");
    // The CleanRL-style options change the run, and keep it reproducible.
    let extras = PpoConfig { minibatch_adv_norm: true, max_grad_norm: Some(0.5), init: InitScheme::Orthogonal, ..fast_config() };
    let (d, sd) = run(7, extras.clone());
    assert!(d == run(7, extras).0 && d != a);
    assert!(sd.iter().all(|s| s.policy_loss.is_finite() && s.approx_kl >= 0.0 && (0.0..=1.0).contains(&s.clip_frac)));
}

#[test]
fn restored_state_continues_exactly_like_an_uninterrupted_learner() {
    let cfg = PpoConfig { obs_norm: true, max_grad_norm: Some(0.5), clip_value: true, ..fast_config() };
    let mut straight = Agent::new(OBS, ACT, cfg.clone(), 11).unwrap();
    let mut first = Agent::new(OBS, ACT, cfg.clone(), 11).unwrap();
    for k in 0..2 {
        let r = toy_rollout(&mut straight, 150, k);
        straight.update(&r, 0.9).unwrap();
        let r = toy_rollout(&mut first, 150, k);
        first.update(&r, 0.9).unwrap();
    }
    let mut resumed = Agent::from_state_bytes(&first.state_bytes(), cfg).unwrap();
    drop(first);
    for k in 2..4 {
        let ra = toy_rollout(&mut straight, 150, k);
        let rb = toy_rollout(&mut resumed, 150, k);
        assert_eq!(ra, rb, "sampled actions differ after resume");
        assert_eq!(straight.update(&ra, 0.5).unwrap(), resumed.update(&rb, 0.5).unwrap());
    }
    assert!(straight.state_bytes() == resumed.state_bytes());
}

#[test]
fn state_from_another_config_or_corrupt_bytes_is_refused() {
    let agent = Agent::new(OBS, ACT, fast_config(), 1).unwrap();
    let bytes = agent.state_bytes();
    assert!(Agent::from_state_bytes(&bytes, PpoConfig { hidden: 32, ..fast_config() }).is_err());
    assert!(Agent::from_state_bytes(&bytes, PpoConfig { obs_norm: true, ..fast_config() }).is_err());
    assert!(Agent::from_state_bytes(&bytes[..bytes.len() / 2], fast_config()).is_err());
    assert!(Policy::from_bytes(&bytes).is_err(), "a training state is not a policy file");
}

#[test]
fn saved_policy_replays_the_learners_mean_action() {
    let mut agent = Agent::new(OBS, ACT, PpoConfig { obs_norm: true, ..fast_config() }, 5).unwrap();
    let r = toy_rollout(&mut agent, 100, 0);
    agent.update(&r, 1.0).unwrap();
    let path = std::env::temp_dir().join(format!("waddington-policy-{}.safetensors", std::process::id()));
    agent.policy().save(&path).unwrap();
    let loaded = Policy::load(&path).unwrap();
    std::fs::remove_file(&path).unwrap();
    let obs = [0.3, -0.2, 0.9, 0.0, -1.0];
    let want: Vec<f32> = agent.mean_action(&obs).iter().map(|v| v.clamp(-1.0, 1.0)).collect();
    assert_eq!(loaded.act_mean(&obs), want);
    assert_eq!(loaded.act_mean(&obs), loaded.act_mean(&obs));
    assert_eq!((loaded.obs_dim(), loaded.act_dim()), (OBS, ACT));
}

#[test]
fn zero_lr_multiplier_leaves_the_parameters_unchanged() {
    let mut agent = Agent::new(OBS, ACT, fast_config(), 2).unwrap();
    let before = agent.policy();
    let r = toy_rollout(&mut agent, 100, 0);
    agent.update(&r, 0.0).unwrap();
    assert_eq!(agent.policy(), before);
    agent.update(&r, 1.0).unwrap();
    assert_ne!(agent.policy(), before);
}

#[test]
fn short_pendulum_run_clearly_beats_the_untrained_policy() {
    // 40k steps of the tuned settings (the 200k-step bench reaches about −150).
    let cfg = PendulumConfig { eval_episodes: 10, ..PendulumConfig::tuned() };
    let report = pendulum::train(&cfg, 1, 40_960, &mut |_, _| {}).unwrap();
    assert!(report.initial_mean_return < -900.0, "untrained: {}", report.initial_mean_return);
    assert!(report.mean_return > report.initial_mean_return + 400.0, "untrained {} → trained {}", report.initial_mean_return, report.mean_return);
}

#[test]
fn fast_tanh_and_its_gradient_match_candles_tanh() {
    for i in -2000..=2000 {
        let x = i as f32 * 0.01;
        let err = (ppo::nets::fast_tanh(x) as f64 - (x as f64).tanh()).abs();
        assert!(err < 1e-6, "tanh({x}) off by {err}");
    }
    let xs: Vec<f32> = (0..64).map(|i| (i as f32 - 32.0) * 0.15).collect();
    let grad = |fast: bool| -> Vec<f32> {
        let v = candle_core::Var::from_tensor(&Tensor::from_slice(&xs, 64, &Device::Cpu).unwrap()).unwrap();
        let y = if fast { ppo::nets::tanh_tensor(v.as_tensor()).unwrap() } else { v.as_tensor().tanh().unwrap() };
        let g = (y * 3.0).unwrap().sum_all().unwrap().backward().unwrap();
        g.get(v.as_tensor()).unwrap().to_vec1().unwrap()
    };
    for (a, b) in grad(true).iter().zip(grad(false)) {
        assert!((a - b).abs() < 2e-6, "{a} vs {b}");
    }
}

#[test]
fn log_std_range_holds_sigma_where_the_entropy_bonus_would_push_it_out() {
    // A large entropy bonus drives log σ up at every step; the range stops it at its top.
    let cfg = |range| PpoConfig { ent_coef: 5.0, learning_rate: 1e-2, log_std_range: range, ..fast_config() };
    let mut free = Agent::new(OBS, ACT, cfg(None), 4).unwrap();
    let mut held = Agent::new(OBS, ACT, cfg(Some([-1.0, 0.25])), 4).unwrap();
    for i in 0..5 {
        let r = toy_rollout(&mut free, 128, i);
        free.update(&r, 1.0).unwrap();
        let r = toy_rollout(&mut held, 128, i);
        held.update(&r, 1.0).unwrap();
    }
    assert!(free.policy().log_std().iter().all(|&x| x > 0.25), "unbounded: {:?}", free.policy().log_std());
    assert!(held.policy().log_std().iter().all(|&x| (-1.0..=0.25).contains(&x)), "held: {:?}", held.policy().log_std());
    assert!(held.policy().log_std().contains(&0.25));
}

#[test]
fn reward_scale_is_the_same_update_as_rewards_multiplied_by_it() {
    // A power of two scales exactly in f32, so the two learners must agree bit for bit; and a
    // scale is not a no-op: the value targets (and so the value net) change.
    let run = |scale: f64, multiply: f32| {
        let mut agent = Agent::new(OBS, ACT, PpoConfig { reward_scale: scale, ..fast_config() }, 9).unwrap();
        let mut stats = Vec::new();
        for k in 0..3 {
            let mut r = toy_rollout(&mut agent, 200, k);
            r.rewards.iter_mut().for_each(|x| *x *= multiply);
            stats.push(agent.update(&r, 1.0).unwrap());
        }
        (agent.state_bytes(), stats)
    };
    let (scaled, s_scaled) = run(0.25, 1.0);
    let (multiplied, s_multiplied) = run(1.0, 0.25);
    assert!(scaled == multiplied, "reward_scale 0.25 must equal rewards × 0.25");
    assert_eq!(s_scaled, s_multiplied);
    assert!(run(1.0, 1.0).0 != scaled, "a reward scale must change the learner");
    assert!(PpoConfig { reward_scale: 0.0, ..fast_config() }.validate().iter().any(|(f, _)| *f == "reward_scale"));
}
