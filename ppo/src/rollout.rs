//! What one rollout collects for the update.

/// How a step relates to the end of an episode.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StepEnd {
    /// The episode goes on.
    Continue,
    /// The episode ended and nothing follows: the step bootstraps from 0. The hand's 1,000-step
    /// episodes end this way, as in OpenAI Baselines' PPO1 that the paper used.
    Terminal,
    /// The episode was cut by a time limit: the step bootstraps from V(next observation).
    Truncated,
}

/// Observations, unclipped sampled actions and rewards of consecutive steps (row-major).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Rollout {
    pub obs_dim: usize,
    pub act_dim: usize,
    pub obs: Vec<f32>,
    pub actions: Vec<f32>,
    pub rewards: Vec<f32>,
    pub ends: Vec<StepEnd>,
    /// The next observation of each `Truncated` step, in order.
    pub truncated_next_obs: Vec<f32>,
    /// The observation after the last step, when that step does not end an episode.
    pub last_obs: Option<Vec<f32>>,
}

impl Rollout {
    pub fn new(obs_dim: usize, act_dim: usize) -> Self {
        Rollout { obs_dim, act_dim, ..Default::default() }
    }

    pub fn len(&self) -> usize {
        self.rewards.len()
    }

    pub fn is_empty(&self) -> bool {
        self.rewards.is_empty()
    }

    /// Records one step; `next_obs` is read only for a truncation.
    pub fn push(&mut self, obs: &[f32], action: &[f32], reward: f32, end: StepEnd, next_obs: &[f32]) {
        debug_assert_eq!(obs.len(), self.obs_dim);
        debug_assert_eq!(action.len(), self.act_dim);
        self.obs.extend_from_slice(obs);
        self.actions.extend_from_slice(action);
        self.rewards.push(reward);
        self.ends.push(end);
        if end == StepEnd::Truncated {
            self.truncated_next_obs.extend_from_slice(next_obs);
        }
    }

    pub fn clear(&mut self) {
        let (o, a) = (self.obs_dim, self.act_dim);
        *self = Rollout::new(o, a);
    }
}
