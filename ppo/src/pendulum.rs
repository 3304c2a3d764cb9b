//! Pendulum swing-up, a pure-Rust port of gymnasium's Pendulum-v1, and the PPO run that proves
//! the learner learns.
//!
//! Dynamics (Pendulum-v1): g = 10, m = 1, l = 1, dt = 0.05 s, torque clipped to ±2, speed to ±8,
//!   θ̇ ← clip(θ̇ + (3g/(2l)·sin θ + 3/(m l²)·u)·dt, ±8),  θ ← θ + θ̇·dt,
//! reward −(θ² + 0.1·θ̇² + 0.001·u²) with θ normalised to [−π, π); observation (cos θ, sin θ, θ̇);
//! episodes of 200 steps, cut by the time limit (never terminal); reset θ ~ U(−π, π),
//! θ̇ ~ U(−1, 1). The agent's action a ∈ [−1, 1] is the torque divided by 2.

use experiment::ppo_config::InitScheme;
use experiment::{LrSchedule, PpoConfig};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::{Agent, Policy, PpoError, Rollout, StepEnd};

pub const MAX_TORQUE: f64 = 2.0;
pub const MAX_SPEED: f64 = 8.0;
pub const DT: f64 = 0.05;
pub const GRAVITY: f64 = 10.0;
pub const EPISODE_STEPS: u32 = 200;
pub const OBS_DIM: usize = 3;
pub const ACT_DIM: usize = 1;

/// The pendulum's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pendulum {
    pub theta: f64,
    pub theta_dot: f64,
    pub t: u32,
}

impl Pendulum {
    pub fn reset(seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        Pendulum { theta: rng.random_range(-std::f64::consts::PI..std::f64::consts::PI), theta_dot: rng.random_range(-1.0..1.0), t: 0 }
    }

    pub fn obs(&self) -> [f32; 3] {
        [self.theta.cos() as f32, self.theta.sin() as f32, self.theta_dot as f32]
    }

    /// One step with action `a` (torque / 2); returns the reward and whether the 200-step time
    /// limit was reached.
    pub fn step(&mut self, a: f32) -> (f64, bool) {
        let u = (a as f64 * MAX_TORQUE).clamp(-MAX_TORQUE, MAX_TORQUE);
        let th = angle_normalize(self.theta);
        let cost = th * th + 0.1 * self.theta_dot * self.theta_dot + 0.001 * u * u;
        let (m, l) = (1.0, 1.0);
        let new_dot = (self.theta_dot + (3.0 * GRAVITY / (2.0 * l) * self.theta.sin() + 3.0 / (m * l * l) * u) * DT).clamp(-MAX_SPEED, MAX_SPEED);
        self.theta += new_dot * DT;
        self.theta_dot = new_dot;
        self.t += 1;
        (-cost, self.t >= EPISODE_STEPS)
    }
}

fn angle_normalize(x: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    (x + PI).rem_euclid(TAU) - PI
}

/// Hyper-parameters of the Pendulum proof.
#[derive(Debug, Clone, PartialEq)]
pub struct PendulumConfig {
    pub ppo: PpoConfig,
    /// Steps per rollout (several episodes; the last may run on into the next rollout).
    pub rollout_steps: usize,
    /// Rewards are multiplied by this before learning (returns stay O(10) for the value net).
    pub reward_scale: f64,
    pub lr_schedule: LrSchedule,
    /// Deterministic (mean-action) evaluation episodes at the end.
    pub eval_episodes: u32,
}

impl PendulumConfig {
    /// The settings `bench ppo-pendulum` uses, chosen for Pendulum rather than the paper:
    /// γ 0.95, λ 0.95, 2,048-step rollouts, 10 epochs of minibatches of 64, clip 0.2, no
    /// entropy bonus, value coefficient 0.5, Adam 1e-3 annealed linearly to 0, orthogonal init,
    /// gradient-norm clip 0.5, rewards scaled by 0.1, initial log-std 0.
    pub fn tuned() -> Self {
        PendulumConfig {
            ppo: PpoConfig {
                gamma: 0.95,
                lambda: 0.95,
                epochs: 10,
                minibatch: 64,
                clip: 0.2,
                ent_coef: 0.0,
                vf_coef: 0.5,
                learning_rate: 1e-3,
                init: InitScheme::Orthogonal,
                max_grad_norm: Some(0.5),
                ..PpoConfig::default()
            },
            rollout_steps: 2048,
            reward_scale: 0.1,
            lr_schedule: LrSchedule::Linear,
            eval_episodes: 10,
        }
    }
}

/// The outcome of a Pendulum run.
#[derive(Debug, Clone, PartialEq)]
pub struct PendulumReport {
    /// Mean deterministic return of the untrained policy on the evaluation episodes.
    pub initial_mean_return: f64,
    /// Mean deterministic return of the trained policy on the same episodes.
    pub mean_return: f64,
    pub steps: u64,
    /// Undiscounted return of each completed training episode (sampled actions).
    pub train_returns: Vec<f64>,
}

/// Return of each of `episodes` deterministic (mean-action) episodes; episode i starts from a
/// fixed seed, the same for every training seed, so runs are compared on the same starts.
pub fn evaluate(policy: &Policy, episodes: u32) -> Vec<f64> {
    (0..episodes)
        .map(|i| {
            let mut env = Pendulum::reset(0xE7A1_0000 + i as u64);
            let mut ret = 0.0;
            loop {
                let a = policy.act_mean(&env.obs());
                let (r, done) = env.step(a[0]);
                ret += r;
                if done {
                    break ret;
                }
            }
        })
        .collect()
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

/// Trains for `total_steps` environment steps from `seed`; `on_update(steps, recent)` is
/// called after every update with the mean of the last ten training returns.
pub fn train(cfg: &PendulumConfig, seed: u64, total_steps: u64, on_update: &mut dyn FnMut(u64, f64)) -> Result<PendulumReport, PpoError> {
    let mut agent = Agent::new(OBS_DIM, ACT_DIM, cfg.ppo.clone(), seed)?;
    let initial_mean_return = mean(&evaluate(&agent.policy(), cfg.eval_episodes));
    let mut episode = 0u64;
    let episode_seed = |e: u64| seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ e;
    let mut env = Pendulum::reset(episode_seed(episode));
    let mut ep_return = 0.0;
    let mut train_returns = Vec::new();
    let mut rollout = Rollout::new(OBS_DIM, ACT_DIM);
    let mut steps = 0u64;
    while steps < total_steps {
        rollout.clear();
        let lr_mult = cfg.lr_schedule.multiplier(steps, &[total_steps], &[1.0]);
        let n = (cfg.rollout_steps as u64).min(total_steps - steps) as usize;
        for _ in 0..n {
            let obs = env.obs();
            let action = agent.act(&obs);
            let (r, done) = env.step(action[0].clamp(-1.0, 1.0));
            ep_return += r;
            let end = if done { StepEnd::Truncated } else { StepEnd::Continue };
            rollout.push(&obs, &action, (r * cfg.reward_scale) as f32, end, &env.obs());
            if done {
                train_returns.push(ep_return);
                ep_return = 0.0;
                episode += 1;
                env = Pendulum::reset(episode_seed(episode));
            }
        }
        rollout.last_obs = Some(env.obs().to_vec());
        steps += n as u64;
        agent.update(&rollout, lr_mult)?;
        let recent = &train_returns[train_returns.len().saturating_sub(10)..];
        on_update(steps, mean(recent));
    }
    let mean_return = mean(&evaluate(&agent.policy(), cfg.eval_episodes));
    Ok(PendulumReport { initial_mean_return, mean_return, steps, train_returns })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pendulum_matches_gymnasium_dynamics_for_one_step() {
        // θ = 1, θ̇ = 0.5, u = 2: θ̇' = 0.5 + (15·sin 1 + 3·2)·0.05, θ' = 1 + θ̇'·0.05.
        let mut p = Pendulum { theta: 1.0, theta_dot: 0.5, t: 0 };
        let (r, done) = p.step(1.0);
        let want_dot = 0.5 + (15.0 * 1f64.sin() + 6.0) * 0.05;
        assert!((p.theta_dot - want_dot).abs() < 1e-12);
        assert!((p.theta - (1.0 + want_dot * 0.05)).abs() < 1e-12);
        assert!((r + (1.0 + 0.1 * 0.25 + 0.004)).abs() < 1e-12);
        assert!(!done);
    }

    #[test]
    fn speed_is_clipped_and_episode_ends_after_200_steps() {
        let mut p = Pendulum { theta: 0.0, theta_dot: 7.99, t: 0 };
        let mut done = false;
        for _ in 0..200 {
            (_, done) = p.step(1.0);
            assert!(p.theta_dot.abs() <= MAX_SPEED);
        }
        assert!(done && p.t == 200);
    }
}
