//! Learning-rate multipliers (specification §4). The multiplier scales both Adam's step size and PPO's
//! clip range, as in OpenAI Baselines' PPO1 (`lrmult`).

use serde::{Deserialize, Serialize};

/// How the learning-rate multiplier evolves over a trial.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum LrSchedule {
    /// Always 1.
    Constant,
    /// 1 − t/T over the whole trial.
    Linear,
    /// The paper's curriculum-based scheduler: within phase k, `scale_k · (1 − t/T_k)` with T_k
    /// the sample count at the end of phase k, so the rate restarts when the reward changes.
    #[default]
    Piecewise,
}

impl LrSchedule {
    pub const ALL: [LrSchedule; 3] = [LrSchedule::Constant, LrSchedule::Linear, LrSchedule::Piecewise];

    pub fn as_str(self) -> &'static str {
        match self {
            LrSchedule::Constant => "constant",
            LrSchedule::Linear => "linear",
            LrSchedule::Piecewise => "piecewise",
        }
    }

    pub fn parse(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|v| v.as_str().eq_ignore_ascii_case(s))
    }

    /// The multiplier after `samples_done` samples, given the cumulative sample count at the end
    /// of each phase (`phase_ends`, increasing; the last is the trial's total T) and the
    /// per-phase scales (φ, η, …; all 1 in the paper). Never negative.
    pub fn multiplier(self, samples_done: u64, phase_ends: &[u64], scales: &[f64]) -> f64 {
        let total = phase_ends.last().copied().unwrap_or(1).max(1) as f64;
        let t = samples_done as f64;
        let m = match self {
            LrSchedule::Constant => 1.0,
            LrSchedule::Linear => 1.0 - t / total,
            LrSchedule::Piecewise => {
                let k = phase_ends.iter().position(|&end| samples_done <= end).unwrap_or(phase_ends.len().saturating_sub(1));
                let end = phase_ends.get(k).copied().unwrap_or(1).max(1) as f64;
                let scale = scales.get(k).copied().unwrap_or(1.0);
                scale * (1.0 - t / end)
            }
        };
        m.max(0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn piecewise_restarts_at_the_switch_as_in_the_paper() {
        let ends = [1_000_000, 2_000_000];
        let s = [1.0, 1.0];
        let m = |t| LrSchedule::Piecewise.multiplier(t, &ends, &s);
        assert_eq!(m(0), 1.0);
        assert!((m(500_000) - 0.5).abs() < 1e-12);
        assert_eq!(m(1_000_000), 0.0);
        // Just past the switch the multiplier jumps back to η(1 − t/T) ≈ 0.5.
        assert!((m(1_000_001) - 0.4999995).abs() < 1e-9);
        assert!((m(1_500_000) - 0.25).abs() < 1e-12);
        assert_eq!(m(2_000_000), 0.0);
    }

    #[test]
    fn linear_and_constant() {
        let ends = [100, 200];
        assert_eq!(LrSchedule::Constant.multiplier(150, &ends, &[]), 1.0);
        assert!((LrSchedule::Linear.multiplier(150, &ends, &[]) - 0.25).abs() < 1e-12);
        assert_eq!(LrSchedule::parse("PIECEWISE"), Some(LrSchedule::Piecewise));
    }
}
