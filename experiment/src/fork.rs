//! Forked prefixes: trials of one sweep whose first phases are the same computation (C3, C4 and
//! C5 share their first halves) run those phases once. The first such trial is the branches'
//! *fork parent*; each branch starts from the parent's checkpoint at the shared phase boundary,
//! with the parent's rows up to there as its own.
//!
//! Two trials compute the same first `m` phases when everything their episodes 1..k read is
//! equal ([`TrialSpec::prefix_key`]): seed, ball, tactile mode, world, learner, those phases'
//! lengths and coefficients, and the learning-rate multiplier at every sample count up to the
//! boundary. Labels (curriculum id, variant, profile) and what only shapes the rest (the later
//! phases, the checkpoint and replay cadence) do not take part.

use std::collections::HashMap;

use serde::Serialize;

use crate::{LrSchedule, ObjectSpec, Phase, PpoConfig, SimConfig, TactileMode, TrialSpec};

/// Where a branch starts: the parent's index in the sweep's queue and the boundary (episodes
/// done) from which the branch runs on its own.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Fork {
    pub parent: usize,
    pub episode: u32,
}

/// What the learning-rate multiplier depends on up to a boundary.
#[derive(Serialize)]
enum LrPrefix {
    Constant,
    /// 1 − t/T: the trial's total sample count T.
    Linear {
        total_samples: u64,
    },
    /// Per-phase restarts: the phase ends and scales that samples up to the boundary fall in.
    Piecewise {
        ends: Vec<u64>,
        scales: Vec<f64>,
    },
}

#[derive(Serialize)]
struct PrefixKey<'a> {
    seed: u64,
    tactile: TactileMode,
    object: &'a ObjectSpec,
    world: SimConfig,
    ppo: &'a PpoConfig,
    phases: &'a [Phase],
    lr: LrPrefix,
}

impl TrialSpec {
    /// A text equal for two trials exactly when their first `phases` phases are the same
    /// computation (module docs). `phases` is 1 to the number of phases (all of them: the trial
    /// whole, as a start for another that goes on).
    pub fn prefix_key(&self, phases: usize) -> String {
        let shared = &self.curriculum.phases[..phases.min(self.curriculum.phases.len())];
        let boundary_samples = shared.iter().map(|p| p.episodes as u64).sum::<u64>() * self.steps_per_episode as u64;
        let ends = self.phase_end_samples();
        let lr = match self.lr_schedule {
            LrSchedule::Constant => LrPrefix::Constant,
            LrSchedule::Linear => LrPrefix::Linear { total_samples: ends.last().copied().unwrap_or(0) },
            LrSchedule::Piecewise => {
                // A sample count t ≤ the boundary uses the first end ≥ t: every end below the
                // boundary and the first at or past it.
                let used = ends.iter().position(|&e| e >= boundary_samples).map_or(ends.len(), |i| i + 1);
                let scales = self.lr_scales();
                LrPrefix::Piecewise { ends: ends[..used].to_vec(), scales: (0..used).map(|k| scales.get(k).copied().unwrap_or(1.0)).collect() }
            }
        };
        let key =
            PrefixKey { seed: self.seed, tactile: self.tactile, object: &self.object, world: self.sim_config(), ppo: &self.ppo, phases: shared, lr };
        serde_json::to_string(&key).expect("a trial spec serialises")
    }
}

impl TrialSpec {
    /// How many of the trial's phases end exactly after `episode` episodes, if a phase ends
    /// there (the last phase's end included): the `phases` argument of [`TrialSpec::prefix_key`]
    /// for the state after `episode` episodes.
    pub fn phases_through(&self, episode: u32) -> Option<usize> {
        // An adaptive phase's end is the trial's own, so no boundary from it on is shared.
        let mut end = 0;
        for (i, p) in self.curriculum.phases.iter().enumerate() {
            if p.until.is_some() {
                return None;
            }
            end += p.episodes;
            if end == episode {
                return Some(i + 1);
            }
        }
        None
    }
}

/// For each trial in queue order, the earlier trial it forks from and where, if any: the
/// deepest boundary at which some earlier trial computes the same prefix, and of those the
/// first in the queue (so a parent always precedes its branches, and C3 is the parent of C4
/// and C5).
pub fn plan_forks(trials: &[TrialSpec]) -> Vec<Option<Fork>> {
    let mut first_with: HashMap<String, usize> = HashMap::new();
    let mut out = Vec::with_capacity(trials.len());
    for (i, spec) in trials.iter().enumerate() {
        // Episodes done at the end of each phase but the last: where a branch may start.
        let boundaries = spec.curriculum.fixed_switch_episodes();
        let keys: Vec<String> = (1..=boundaries.len()).map(|m| spec.prefix_key(m)).collect();
        let fork = keys.iter().zip(&boundaries).rev().find_map(|(key, &episode)| first_with.get(key).map(|&parent| Fork { parent, episode }));
        out.push(fork);
        for key in keys {
            first_with.entry(key).or_insert(i);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sweep::SweepRequest;

    /// Every trial's episodes, less the prefix each branch takes from its parent.
    fn episodes_simulated(trials: &[TrialSpec], forks: &[Option<Fork>]) -> u64 {
        trials.iter().zip(forks).map(|(t, f)| (t.episodes - f.map_or(0, |f| f.episode)) as u64).sum()
    }

    fn trials(json: &str) -> Vec<TrialSpec> {
        serde_json::from_str::<SweepRequest>(json).unwrap().resolve().unwrap().expand()
    }

    #[test]
    fn c4_and_c5_fork_from_c3_at_the_switch_and_c1_c2_stand_alone() {
        let t = trials(
            r#"{"name": "f", "curricula": ["C1", "C2", "C3", "C4", "C5"], "tactile": ["none"], "objects": ["O1"], "seeds": 1, "episodes": 10, "steps_per_episode": 20}"#,
        );
        let forks = plan_forks(&t);
        let at5 = Some(Fork { parent: 2, episode: 5 });
        assert_eq!(forks, vec![None, None, None, at5, at5]);
        assert_eq!(episodes_simulated(&t, &forks), 40, "5 trials of 10 episodes, two first halves shared");
    }

    #[test]
    fn what_differs_before_the_boundary_prevents_a_fork_and_what_differs_after_does_not() {
        let base = r#""name": "f", "curricula": ["C3", "C4"], "objects": ["O1"], "episodes": 10, "steps_per_episode": 20"#;
        // Different seeds and tactile modes never share.
        let t = trials(&format!(r#"{{{base}, "tactile": ["none", "3d"], "seeds": 2}}"#));
        let forks = plan_forks(&t);
        assert_eq!(forks.iter().filter(|f| f.is_some()).count(), 4, "C4 forks from C3 in each of the 4 seed × tactile groups");
        for (i, f) in forks.iter().enumerate() {
            if let Some(f) = f {
                assert_eq!((t[f.parent].seed, t[f.parent].tactile), (t[i].seed, t[i].tactile));
            }
        }
        // A linear schedule runs over the whole trial, so its first half depends on the second's length; the
        // piecewise one restarts at the switch, so C3 and C4 share under it.
        let linear = trials(&format!(r#"{{{base}, "tactile": ["none"], "seeds": 1, "lr_schedule": "linear"}}"#));
        assert_eq!(plan_forks(&linear), vec![None, Some(Fork { parent: 0, episode: 5 })]);
        let mut other_len = linear.clone();
        other_len[1].curriculum.phases[1].episodes = 7;
        other_len[1].episodes = 12;
        assert_eq!(plan_forks(&other_len), vec![None, None], "linear: another total changes the first half's rates");
        let mut piecewise = trials(&format!(r#"{{{base}, "tactile": ["none"], "seeds": 1, "lr_schedule": "piecewise"}}"#));
        piecewise[1].curriculum.phases[1].episodes = 7;
        piecewise[1].episodes = 12;
        assert_eq!(plan_forks(&piecewise), vec![None, Some(Fork { parent: 0, episode: 5 })]);
        piecewise[1].lr_phase_scales = vec![0.5, 1.0];
        assert_eq!(plan_forks(&piecewise), vec![None, None], "another first-phase scale");
        let mut learner = linear.clone();
        learner[1].ppo.ent_coef = 0.01;
        assert_eq!(plan_forks(&learner), vec![None, None]);
        let mut cadence = linear;
        cadence[1].checkpoint_every = 1;
        cadence[1].replay_every = Some(0);
        cadence[1].variant = "other label".into();
        assert_eq!(plan_forks(&cadence), vec![None, Some(Fork { parent: 0, episode: 5 })]);
    }

    #[test]
    fn the_papers_study_simulates_four_fifths_of_its_episodes() {
        for req in [SweepRequest::paper(), SweepRequest::paper_lift_norm()] {
            let def = req.resolve().unwrap();
            let t = def.expand();
            let forks = def.forks(&t);
            assert_eq!(forks.iter().filter(|f| f.is_some()).count(), 960, "C4 and C5 of every seed × ball × tactile group");
            assert_eq!(episodes_simulated(&t, &forks) * 5, t.len() as u64 * 2000 * 4);
        }
    }

    #[test]
    fn a_branch_forks_at_the_deepest_shared_boundary() {
        let base = trials(
            r#"{"name": "f", "curricula": ["C3"], "tactile": ["none"], "objects": ["O1"], "seeds": 1, "episodes": 9, "steps_per_episode": 20, "lr_schedule": "constant"}"#,
        );
        let three = |last: f64| {
            let mut s = base[0].clone();
            s.curriculum.id = format!("three-{last}");
            s.curriculum.phases = vec![Phase::fixed(3, 0.5, 0.5), Phase::fixed(3, 0.0, 0.5), Phase::fixed(3, last, 0.5)];
            s
        };
        let mut other_middle = three(0.5);
        other_middle.curriculum.phases[1].c_l = 0.0;
        let t = vec![three(0.5), three(0.0), other_middle];
        assert_eq!(plan_forks(&t), vec![None, Some(Fork { parent: 0, episode: 6 }), Some(Fork { parent: 0, episode: 3 })]);
    }
}
