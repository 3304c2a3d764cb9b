//! Generalised advantage estimation, GAE(γ, λ).

/// For each step t: `rewards[t]`, `values[t]` = V(s_t), `next_values[t]` = the value the step
/// bootstraps from (V(s_{t+1}); V of the final observation for a time-limit truncation; 0 for
/// a true terminal), `episode_end[t]` = the step ends an episode (cuts the λ trace).
/// Returns (advantages, returns = advantages + values).
///   δ_t = r_t + γ·next_value_t − V(s_t),   A_t = δ_t + γλ·(1 − end_t)·A_{t+1}
pub fn gae(rewards: &[f32], values: &[f32], next_values: &[f32], episode_end: &[bool], gamma: f64, lambda: f64) -> (Vec<f32>, Vec<f32>) {
    let n = rewards.len();
    let mut adv = vec![0f32; n];
    let mut running = 0f64;
    for t in (0..n).rev() {
        let delta = rewards[t] as f64 + gamma * next_values[t] as f64 - values[t] as f64;
        let carry = if episode_end[t] { 0.0 } else { running };
        running = delta + gamma * lambda * carry;
        adv[t] = running as f32;
    }
    let ret = adv.iter().zip(values).map(|(a, v)| a + v).collect();
    (adv, ret)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lambda_one_gives_discounted_return_minus_value_and_ends_cut_the_trace() {
        // Two episodes: [1, 1] terminal, then [2] truncated with bootstrap 10.
        let r = [1.0, 1.0, 2.0];
        let v = [0.5, 0.25, 1.0];
        let nv = [0.25, 0.0, 10.0];
        let end = [false, true, true];
        let (a, ret) = gae(&r, &v, &nv, &end, 0.9, 1.0);
        assert!((ret[0] - (1.0 + 0.9 * 1.0)).abs() < 1e-6, "{ret:?}");
        assert!((ret[1] - 1.0).abs() < 1e-6);
        assert!((ret[2] - (2.0 + 0.9 * 10.0)).abs() < 1e-6);
        assert!((a[0] - (1.9 - 0.5)).abs() < 1e-6);
    }

    #[test]
    fn lambda_zero_gives_one_step_td_error() {
        let (a, _) = gae(&[1.0, 2.0], &[3.0, 4.0], &[4.0, 5.0], &[false, false], 0.5, 0.0);
        assert_eq!(a, vec![1.0 + 0.5 * 4.0 - 3.0, 2.0 + 0.5 * 5.0 - 4.0]);
    }
}
