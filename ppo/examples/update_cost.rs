//! `cargo run --release -p ppo --example update_cost`: µs per sample of the PPO update and of
//! acting, at the paper's settings (23 observations, 7 actions, 1,000-sample rollouts,
//! 8 epochs, minibatch 64), for the fused path and for candle's reference.
use std::time::Instant;

use experiment::PpoConfig;
use ppo::{Agent, Backprop, Rollout, StepEnd};

fn main() {
    ppo::init_single_thread();
    let mut agent = Agent::new(23, 7, PpoConfig::default(), 1).unwrap();
    let mut r = Rollout::new(23, 7);
    let t0 = Instant::now();
    for t in 0..1000 {
        let obs: Vec<f32> = (0..23).map(|i| ((t * 7 + i) as f32 * 0.37).sin()).collect();
        let a = agent.act(&obs);
        let end = if t == 999 { StepEnd::Terminal } else { StepEnd::Continue };
        r.push(&obs, &a, obs[0] - a[0], end, &[]);
    }
    println!("act_us_per_sample={:.2}", t0.elapsed().as_secs_f64() * 1e3);
    for backprop in [Backprop::Fused, Backprop::Candle] {
        agent.set_backprop(backprop);
        let n = 5;
        let t0 = Instant::now();
        for _ in 0..n {
            agent.update(&r, 1.0).unwrap();
        }
        let per = t0.elapsed().as_secs_f64() / n as f64;
        println!("{backprop:?}: update_ms={:.1} update_us_per_sample={:.1} per_minibatch_us={:.0}", per * 1e3, per * 1e3, per * 1e6 / 120.0);
    }
}
