//! The store's lease and ingestion rules, with explicit clocks (no sleeping).

use experiment::protocol::CheckpointIgnored;
use experiment::sweep::SweepRequest;
use experiment::EpisodeMetrics;
use server::model::{SweepState, TrialState};
use server::store::{LeasePolicy, Store, StoreError, SweepId};
use server::summary;

const TTL: f64 = 10.0;

fn rt() -> tokio::runtime::Runtime {
    tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().unwrap()
}

async fn store(dir: &tempfile::TempDir) -> Store {
    Store::open(&dir.path().join("s.db"), LeasePolicy { ttl_s: TTL, max_attempts: 3 }).await.unwrap()
}

/// A sweep of `seeds` × C1 × 3d × O1 with `episodes` episodes.
async fn sweep(store: &Store, seeds: u64, episodes: u32) -> SweepId {
    let req: SweepRequest = serde_json::from_value(serde_json::json!({
        "name": "t", "curricula": ["C1"], "tactile": ["3d"], "objects": ["O1"], "seeds": seeds, "episodes": episodes
    }))
    .unwrap();
    store.create_sweep(&req.resolve().unwrap(), 1000.0).await.unwrap()
}

fn metrics(episode: u32, lift: f64) -> EpisodeMetrics {
    EpisodeMetrics {
        episode,
        mean_lift_mm: lift,
        lift_success_pct: (lift * 2.0).min(100.0),
        rotations: lift - 5.0,
        cumulative_reward: -lift,
        grasp_pct: Some(lift.min(100.0)),
        ..Default::default()
    }
}

fn not_current(r: Result<impl std::fmt::Debug, StoreError>) -> String {
    match r {
        Err(StoreError::LeaseNotCurrent { state, .. }) => state.to_string(),
        other => panic!("expected lease_not_current, got {other:?}"),
    }
}

#[test]
fn expired_lease_is_requeued_with_attempt_incremented() {
    let dir = tempfile::tempdir().unwrap();
    rt().block_on(async {
        let s = store(&dir).await;
        let sw = sweep(&s, 1, 4).await;
        let (g, _) = s.claim("a", 0, 1000.0).await.unwrap();
        let g = g.unwrap();
        assert_eq!(g.trial.attempt, 1);
        // Nothing else queued while the lease lives.
        assert!(s.claim("b", 0, 1000.0 + TTL - 1.0).await.unwrap().0.is_none());
        let changes = s.expire_stale(1000.0 + TTL + 1.0).await.unwrap();
        assert_eq!(changes.len(), 1);
        assert_eq!((changes[0].state, changes[0].attempts), (TrialState::Queued, 1));
        let (g2, _) = s.claim("b", 0, 1000.0 + TTL + 2.0).await.unwrap();
        let g2 = g2.unwrap();
        assert_eq!(g2.trial.id, g.trial.id);
        assert_eq!(g2.trial.attempt, 2);
        assert_ne!(g2.lease.id, g.lease.id);
        let trials = s.trials_of(sw).await.unwrap();
        assert_eq!((trials[0].attempts, trials[0].worker.as_deref()), (1, Some("b")));
    });
}

#[test]
fn claim_itself_requeues_expired_leases() {
    let dir = tempfile::tempdir().unwrap();
    rt().block_on(async {
        let s = store(&dir).await;
        sweep(&s, 1, 4).await;
        let g = s.claim("a", 0, 1000.0).await.unwrap().0.unwrap();
        let (g2, changes) = s.claim("b", 0, 1000.0 + TTL + 1.0).await.unwrap();
        assert_eq!(changes.len(), 1);
        assert_eq!(g2.unwrap().trial.id, g.trial.id);
    });
}

#[test]
fn trial_is_failed_after_max_attempts_with_the_reason() {
    let dir = tempfile::tempdir().unwrap();
    rt().block_on(async {
        let s = store(&dir).await;
        let sw = sweep(&s, 1, 4).await;
        let mut now = 1000.0;
        for attempt in 1..=3 {
            let g = s.claim("flaky", 0, now).await.unwrap().0.unwrap();
            assert_eq!(g.trial.attempt, attempt);
            now += TTL + 1.0;
            s.expire_stale(now).await.unwrap();
        }
        assert!(s.claim("flaky", 0, now).await.unwrap().0.is_none(), "a failed trial is not handed out again");
        let trials = s.trials_of(sw).await.unwrap();
        assert_eq!((trials[0].state, trials[0].attempts), (TrialState::Failed, 3));
        let reason = trials[0].fail_reason.clone().unwrap();
        assert!(reason.contains("lease expired") && reason.contains("flaky") && reason.contains("3 attempts"), "{reason}");
        // With no trial done, the sweep itself failed.
        assert_eq!(s.sweep_status(sw).await.unwrap().state, SweepState::Failed);
    });
}

#[test]
fn worker_reported_failure_counts_an_attempt_and_release_does_not() {
    let dir = tempfile::tempdir().unwrap();
    rt().block_on(async {
        let s = store(&dir).await;
        sweep(&s, 1, 4).await;
        let g = s.claim("a", 0, 1000.0).await.unwrap().0.unwrap();
        let end = s.release(g.lease.id, &g.lease.token, 1001.0).await.unwrap();
        assert_eq!((end.reply.trial_state, end.reply.attempts), (TrialState::Queued, 0));
        let g = s.claim("a", 0, 1002.0).await.unwrap().0.unwrap();
        assert_eq!(g.trial.attempt, 1);
        let end = s.fail(g.lease.id, &g.lease.token, "NaN in policy", 1003.0).await.unwrap();
        assert_eq!((end.reply.trial_state, end.reply.attempts), (TrialState::Queued, 1));
        let g = s.claim("a", 0, 1004.0).await.unwrap().0.unwrap();
        assert_eq!(g.trial.attempt, 2);
    });
}

#[test]
fn stale_lease_gets_not_current_on_every_call_after_re_lease() {
    let dir = tempfile::tempdir().unwrap();
    rt().block_on(async {
        let s = store(&dir).await;
        sweep(&s, 1, 4).await;
        let old = s.claim("a", 0, 1000.0).await.unwrap().0.unwrap();
        // An expired lease is refused even before the reaper runs.
        assert_eq!(not_current(s.heartbeat(old.lease.id, &old.lease.token, 1000.0 + TTL + 0.5).await), "expired");
        s.expire_stale(1000.0 + TTL + 1.0).await.unwrap();
        let new = s.claim("b", 0, 1000.0 + TTL + 2.0).await.unwrap().0.unwrap();
        let t = 1000.0 + TTL + 3.0;
        let (id, tok) = (old.lease.id, old.lease.token.as_str());
        assert_eq!(not_current(s.heartbeat(id, tok, t).await), "expired");
        assert_eq!(not_current(s.ingest(id, tok, &[metrics(1, 1.0)], t).await), "expired");
        assert_eq!(not_current(s.put_checkpoint(id, tok, 1, b"ck", t).await), "expired");
        assert_eq!(not_current(s.complete(id, tok, t).await), "expired");
        assert_eq!(not_current(s.release(id, tok, t).await), "expired");
        // The stale worker's refused batch stored nothing.
        assert_eq!(s.trial(new.trial.id).await.unwrap().0.episodes_stored, 0);
        // A wrong token on the live lease is refused too, and the real one works.
        assert_eq!(not_current(s.heartbeat(new.lease.id, "0000", t).await), "wrong_token");
        s.heartbeat(new.lease.id, &new.lease.token, t).await.unwrap();
    });
}

#[test]
fn heartbeat_keeps_a_lease_alive_past_its_first_ttl() {
    let dir = tempfile::tempdir().unwrap();
    rt().block_on(async {
        let s = store(&dir).await;
        sweep(&s, 1, 4).await;
        let g = s.claim("a", 0, 1000.0).await.unwrap().0.unwrap();
        let exp = s.heartbeat(g.lease.id, &g.lease.token, 1000.0 + TTL * 0.8).await.unwrap();
        assert!((exp - (1000.0 + TTL * 1.8)).abs() < 1e-6);
        assert!(s.expire_stale(1000.0 + TTL * 1.5).await.unwrap().is_empty());
        s.heartbeat(g.lease.id, &g.lease.token, 1000.0 + TTL * 1.5).await.unwrap();
    });
}

#[test]
fn resent_batches_are_stored_once_and_not_double_counted() {
    let dir = tempfile::tempdir().unwrap();
    rt().block_on(async {
        let s = store(&dir).await;
        let sw = sweep(&s, 1, 8).await;
        let g = s.claim("a", 0, 1000.0).await.unwrap().0.unwrap();
        let (id, tok) = (g.lease.id, g.lease.token.as_str());
        let first: Vec<_> = (1..=4).map(|e| metrics(e, e as f64)).collect();
        let r = s.ingest(id, tok, &first, 1001.0).await.unwrap();
        assert_eq!((r.reply.inserted, r.reply.duplicates, r.reply.episodes_stored), (4, 0, 4));
        // The same batch again (a retry after a lost answer), then an overlapping one with
        // different values: the first-stored values stay.
        let r = s.ingest(id, tok, &first, 1002.0).await.unwrap();
        assert_eq!((r.reply.inserted, r.reply.duplicates, r.reply.episodes_stored), (0, 4, 4));
        let overlap: Vec<_> = (3..=8).map(|e| metrics(e, 100.0 + e as f64)).collect();
        let r = s.ingest(id, tok, &overlap, 1003.0).await.unwrap();
        assert_eq!((r.reply.inserted, r.reply.duplicates, r.reply.episodes_stored), (4, 2, 8));
        let eps = s.trial_episodes(g.trial.id).await.unwrap();
        assert_eq!(eps.len(), 8);
        assert_eq!(eps[2].mean_lift_mm, 3.0);
        assert_eq!(eps[7].mean_lift_mm, 108.0);
        // Summary: one trial counted once at each checkpoint, however often it was sent.
        s.ingest(id, tok, &overlap, 1004.0).await.unwrap();
        let data = summary::load(&s, sw, Some(2)).await.unwrap();
        let sum = summary::summarise(&data);
        assert_eq!(sum.checkpoints, [2, 4, 6, 8]);
        let pts = &sum.groups[0].points;
        assert!(pts.iter().all(|p| p.mean_lift_mm.count == 1), "{pts:?}");
        assert_eq!(pts[1].mean_lift_mm.mean, 4.0);
        assert_eq!(pts[3].mean_lift_mm.mean, 108.0);
        assert_eq!(s.sweep_status(sw).await.unwrap().episodes_done, 8);
    });
}

#[test]
fn a_bad_row_refuses_the_whole_batch() {
    let dir = tempfile::tempdir().unwrap();
    rt().block_on(async {
        let s = store(&dir).await;
        let sw = sweep(&s, 1, 4).await;
        let g = s.claim("a", 0, 1000.0).await.unwrap().0.unwrap();
        let bad = EpisodeMetrics { episode: 2, mean_lift_mm: f64::NAN, rotations: f64::INFINITY, ..Default::default() };
        let batch = [metrics(1, 1.0), bad, metrics(5, 1.0)];
        match s.ingest(g.lease.id, &g.lease.token, &batch, 1001.0).await {
            Err(StoreError::Invalid(fields)) => {
                let names: Vec<_> = fields.iter().map(|f| f.field.as_str()).collect();
                assert_eq!(names, ["episodes[1].mean_lift_mm", "episodes[1].rotations", "episodes[2].episode"]);
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(s.sweep_status(sw).await.unwrap().episodes_done, 0);
    });
}

#[test]
fn complete_needs_every_episode_and_finishes_the_sweep() {
    let dir = tempfile::tempdir().unwrap();
    rt().block_on(async {
        let s = store(&dir).await;
        let sw = sweep(&s, 2, 3).await;
        for w in ["a", "b"] {
            let g = s.claim(w, 0, 1000.0).await.unwrap().0.unwrap();
            s.ingest(g.lease.id, &g.lease.token, &[metrics(1, 1.0), metrics(3, 3.0)], 1001.0).await.unwrap();
            // Refused, and the attempt ends and counts: the trial is queued again.
            let refused = s.complete(g.lease.id, &g.lease.token, 1002.0).await;
            assert!(
                matches!(&refused, Err(StoreError::IncompleteTrial { stored: 2, total: 3, change }) if change.state == TrialState::Queued && change.attempts == 1),
                "{refused:?}"
            );
            assert_eq!(not_current(s.heartbeat(g.lease.id, &g.lease.token, 1002.5).await), "failed");
            assert_eq!(s.sweep_status(sw).await.unwrap().state, SweepState::Running);
            let g = s.claim(w, 0, 1002.6).await.unwrap().0.unwrap();
            assert_eq!((g.trial.attempt, g.episodes_stored), (2, 1));
            s.ingest(g.lease.id, &g.lease.token, &[metrics(2, 2.0)], 1003.0).await.unwrap();
            let end = s.complete(g.lease.id, &g.lease.token, 1004.0).await.unwrap();
            assert_eq!(end.reply.trial_state, TrialState::Done);
            // A completed lease is no longer current.
            assert_eq!(not_current(s.heartbeat(g.lease.id, &g.lease.token, 1005.0).await), "completed");
        }
        let st = s.sweep_status(sw).await.unwrap();
        assert_eq!((st.state, st.trials.done, st.episodes_done, st.episodes_total), (SweepState::Done, 2, 6, 6));
    });
}

#[test]
fn re_leased_trial_resumes_from_its_checkpoint() {
    let dir = tempfile::tempdir().unwrap();
    rt().block_on(async {
        let s = store(&dir).await;
        sweep(&s, 1, 10).await;
        let g = s.claim("a", 0, 1000.0).await.unwrap().0.unwrap();
        assert!(g.checkpoint.is_none());
        let batch: Vec<_> = (1..=6).map(|e| metrics(e, 1.0)).collect();
        s.ingest(g.lease.id, &g.lease.token, &batch, 1001.0).await.unwrap();
        assert!(s.put_checkpoint(g.lease.id, &g.lease.token, 5, b"weights-after-5", 1002.0).await.unwrap().stored);
        // An older checkpoint arriving late does not replace the newer one, and says so.
        let late = s.put_checkpoint(g.lease.id, &g.lease.token, 3, b"weights-after-3", 1002.5).await.unwrap();
        assert_eq!((late.stored, late.ignored), (false, Some(CheckpointIgnored::Older)));
        // One past the stored rows (1..=6) is not kept either.
        let ahead = s.put_checkpoint(g.lease.id, &g.lease.token, 8, b"weights-after-8", 1002.6).await.unwrap();
        assert_eq!((ahead.stored, ahead.ignored), (false, Some(CheckpointIgnored::AheadOfEpisodes)));
        s.release(g.lease.id, &g.lease.token, 1003.0).await.unwrap();
        let g2 = s.claim("b", 1, 1004.0).await.unwrap().0.unwrap();
        let ck = g2.checkpoint.unwrap();
        assert_eq!((ck.episode, ck.bytes, g2.episodes_stored), (5, 15, 6));
        let (episode, bytes) = s.get_checkpoint(g2.lease.id, &g2.lease.token, 1005.0).await.unwrap();
        assert_eq!((episode, bytes.as_slice()), (5, &b"weights-after-5"[..]));
    });
}

#[test]
fn cancelled_sweep_stops_its_leases_and_hands_out_nothing() {
    let dir = tempfile::tempdir().unwrap();
    rt().block_on(async {
        let s = store(&dir).await;
        let sw = sweep(&s, 3, 4).await;
        let g = s.claim("a", 0, 1000.0).await.unwrap().0.unwrap();
        s.cancel_sweep(sw, 1001.0).await.unwrap();
        assert_eq!(not_current(s.heartbeat(g.lease.id, &g.lease.token, 1002.0).await), "cancelled");
        assert!(s.claim("a", 0, 1002.0).await.unwrap().0.is_none());
        let st = s.sweep_status(sw).await.unwrap();
        assert_eq!((st.state, st.trials.cancelled), (SweepState::Cancelled, 3));
        assert!(matches!(s.cancel_sweep(sw, 1003.0).await, Err(StoreError::Conflict(_))));
    });
}

#[test]
fn concurrent_claims_never_hand_out_a_trial_twice() {
    let dir = tempfile::tempdir().unwrap();
    rt().block_on(async {
        let s = store(&dir).await;
        sweep(&s, 20, 4).await;
        let mut tasks = Vec::new();
        for w in 0..8 {
            let s = s.clone();
            tasks.push(tokio::spawn(async move {
                let mut got = Vec::new();
                while let Some(g) = s.claim(&format!("w{w}"), 0, 1000.0).await.unwrap().0 {
                    got.push(g.trial.id.0);
                }
                got
            }));
        }
        let mut all = Vec::new();
        for t in tasks {
            all.extend(t.await.unwrap());
        }
        all.sort();
        assert_eq!(all, (1..=20).collect::<Vec<i64>>());
    });
}

#[test]
fn summary_describes_each_group_over_trials_and_clips_negative_rotations_and_grasps_where_measured() {
    let dir = tempfile::tempdir().unwrap();
    rt().block_on(async {
        let s = store(&dir).await;
        let req: SweepRequest = serde_json::from_value(serde_json::json!({
            "name": "two", "curricula": ["C1", "C5"], "tactile": ["3d"], "objects": ["O1"], "seeds": 3, "episodes": 4
        }))
        .unwrap();
        let sw = s.create_sweep(&req.resolve().unwrap(), 1000.0).await.unwrap();
        while let Some(g) = s.claim("a", 0, 1000.0).await.unwrap().0 {
            let (row, _) = s.trial(g.trial.id).await.unwrap();
            // C5 lifts 10 mm more than C1; seeds spread by 1 mm; rotations are negative for C1.
            let base = if row.factors.curriculum == "C5" { 10.0 } else { 0.0 } + row.factors.seed as f64;
            let batch: Vec<_> = (1..=4)
                .map(|e| EpisodeMetrics {
                    episode: e,
                    mean_lift_mm: base + e as f64,
                    rotations: if row.factors.curriculum == "C1" { -1.0 } else { 2.0 },
                    // Seed 1's rows did not measure the grasp; seeds 2 and 3 grasp 20 % and 30 %.
                    grasp_pct: (row.factors.seed > 1).then_some(10.0 * row.factors.seed as f64),
                    ..Default::default()
                })
                .collect();
            s.ingest(g.lease.id, &g.lease.token, &batch, 1001.0).await.unwrap();
            s.complete(g.lease.id, &g.lease.token, 1002.0).await.unwrap();
        }
        let sum = summary::summarise(&summary::load(&s, sw, None).await.unwrap());
        assert!(sum.rotations_clipped_at_zero);
        assert_eq!(sum.checkpoints, [1, 2, 3, 4]);
        let c1 = sum.groups.iter().find(|g| g.curriculum == "C1").unwrap();
        let last = c1.points.last().unwrap();
        // Seeds 1, 2, 3 → lifts 5, 6, 7 at episode 4: mean 6, sd 1, ci 4.303/sqrt(3).
        assert_eq!((last.episode, last.mean_lift_mm.count), (4, 3));
        assert!((last.mean_lift_mm.mean - 6.0).abs() < 1e-12 && (last.mean_lift_mm.sd - 1.0).abs() < 1e-12);
        // t(0.975, 2) = 4.302653 (published tables: 4.303).
        assert!((last.mean_lift_mm.ci95 - 4.302_653 / 3f64.sqrt()).abs() < 1e-5);
        assert_eq!(last.rotations.mean, 0.0);
        // The grasp over the trials that measured it.
        assert_eq!((last.grasp_pct.count, last.grasp_pct.mean), (2, 25.0));
        assert_eq!(sum.finals.len(), 6);
        // Paired by seed, C1 − C5 is exactly −10 mm; ANOVA finds curriculum matters.
        let paired = sum.paired.iter().find(|p| p.metric == "mean_lift_mm").unwrap();
        assert_eq!((paired.a.as_str(), paired.b.as_str(), paired.difference.count), ("C1", "C5", 3));
        assert!((paired.difference.mean + 10.0).abs() < 1e-12 && paired.difference.sd.abs() < 1e-12);
        let anova = sum.anova.iter().find(|a| a.metric == "mean_lift_mm").unwrap();
        assert!(anova.f.unwrap() > 100.0 && anova.p.unwrap() < 1e-3, "{anova:?}");
    });
}

#[test]
fn summary_has_the_interquartile_mean_and_probability_of_improvement_per_curriculum() {
    let dir = tempfile::tempdir().unwrap();
    rt().block_on(async {
        let s = store(&dir).await;
        let req: SweepRequest = serde_json::from_value(serde_json::json!({
            "name": "iqm", "curricula": ["C1", "C5"], "tactile": ["none"], "objects": ["O1"], "seeds": 4, "episodes": 2
        }))
        .unwrap();
        let sw = s.create_sweep(&req.resolve().unwrap(), 1000.0).await.unwrap();
        while let Some(g) = s.claim("a", 0, 1000.0).await.unwrap().0 {
            let (row, _) = s.trial(g.trial.id).await.unwrap();
            let f = &row.factors;
            let lift = 10.0 * f.seed as f64 + if f.curriculum == "C5" { 40.0 } else { 0.0 };
            let batch: Vec<_> =
                (1..=2).map(|e| EpisodeMetrics { episode: e, lift_success_pct: lift, rotations: -1.0, ..Default::default() }).collect();
            s.ingest(g.lease.id, &g.lease.token, &batch, 1001.0).await.unwrap();
            s.complete(g.lease.id, &g.lease.token, 1002.0).await.unwrap();
        }
        let sum = summary::summarise(&summary::load(&s, sw, None).await.unwrap());
        // C1 ends at 10, 20, 30, 40: its interquartile mean is the mean of 20 and 30 (rliable's
        // IQM, scipy.stats.trim_mean(x, 0.25)); C5 at 50 … 80.
        let iqm = |c: &str| sum.reliable.iter().find(|r| r.metric == "lift_success_pct" && r.curriculum == c).unwrap().clone();
        assert_eq!((iqm("C1").iqm, iqm("C1").n), (Some(25.0), 4));
        assert_eq!(iqm("C5").iqm, Some(65.0));
        let [lo, hi] = iqm("C1").interval.unwrap();
        assert!((10.0..=25.0).contains(&lo) && (25.0..=40.0).contains(&hi), "[{lo}, {hi}]");
        // Every C5 trial ends above every C1 trial; rotations, clipped at 0, all tie.
        let poi = |m: &str| sum.improvement.iter().find(|p| p.metric == m).unwrap().clone();
        assert_eq!((poi("lift_success_pct").a.as_str(), poi("lift_success_pct").b.as_str()), ("C1", "C5"));
        assert_eq!(poi("lift_success_pct").probability, Some(0.0));
        assert_eq!(poi("rotations").probability, Some(0.5));
    });
}

#[test]
fn summary_has_the_two_way_anova_of_curriculum_and_touch_matching_statsmodels() {
    let dir = tempfile::tempdir().unwrap();
    rt().block_on(async {
        let s = store(&dir).await;
        let req: SweepRequest = serde_json::from_value(serde_json::json!({
            "name": "2x2x3", "curricula": ["C1", "C5"], "tactile": ["none", "3d"], "objects": ["O1"], "seeds": 3, "episodes": 2
        }))
        .unwrap();
        let sw = s.create_sweep(&req.resolve().unwrap(), 1000.0).await.unwrap();
        // Final mean lift per (curriculum, tactile), seeds 1–3.
        let lift = |c: &str, t: &str, seed: i64| -> f64 {
            let v: [f64; 3] = match (c, t) {
                ("C1", "none") => [1.0, 2.0, 4.0],
                ("C1", _) => [2.0, 2.0, 5.0],
                ("C5", "none") => [10.0, 12.0, 11.0],
                _ => [8.0, 13.0, 12.0],
            };
            v[seed as usize - 1]
        };
        while let Some(g) = s.claim("a", 0, 1000.0).await.unwrap().0 {
            let (row, _) = s.trial(g.trial.id).await.unwrap();
            let f = &row.factors;
            let batch: Vec<_> =
                (1..=2).map(|e| EpisodeMetrics { episode: e, mean_lift_mm: lift(&f.curriculum, &f.tactile, f.seed), ..Default::default() }).collect();
            s.ingest(g.lease.id, &g.lease.token, &batch, 1001.0).await.unwrap();
            s.complete(g.lease.id, &g.lease.token, 1002.0).await.unwrap();
        }
        let sum = summary::summarise(&summary::load(&s, sw, None).await.unwrap());
        let effect = |name: &str| {
            sum.anova2.iter().find(|a| a.metric == "mean_lift_mm" && a.effect == name).unwrap_or_else(|| panic!("{name}: {:?}", sum.anova2))
        };
        // Reference: statsmodels `anova_lm(ols("y ~ C(c) * C(t)"), typ=2)` on the same 12 values:
        // curriculum SS 208.333 F(1, 8) = 62.5 p = 4.75547e-5; tactile and interaction SS 0.3333
        // F = 0.1 p = 0.759923; residual SS 26.667; partial η² 0.886525 and 0.0123457.
        let (c, t, i) = (effect("curriculum"), effect("tactile"), effect("interaction"));
        assert_eq!((c.df, c.df_error, c.seeds), (1.0, 8.0, 3));
        assert!((c.f - 62.5).abs() < 1e-9 && (c.p - 4.75547e-5).abs() < 1e-9 && (c.partial_eta_sq - 0.886_524_8).abs() < 1e-6, "{c:?}");
        assert!((t.f - 0.1).abs() < 1e-9 && (t.p - 0.759_922_97).abs() < 1e-6 && (t.partial_eta_sq - 0.012_345_68).abs() < 1e-6, "{t:?}");
        assert!((i.f - 0.1).abs() < 1e-9 && (i.p - 0.759_922_97).abs() < 1e-6, "{i:?}");
        // No-tactile minus 3D force, paired by seed, per curriculum: C1 (−1, 0, −1), C5 (2, −1, −1).
        let tp = sum.tactile_paired.iter().find(|p| p.metric == "mean_lift_mm" && p.curriculum == "C1").unwrap();
        assert_eq!((tp.a.as_str(), tp.b.as_str(), tp.difference.count), ("none", "3d", 3));
        assert!((tp.difference.mean + 2.0 / 3.0).abs() < 1e-12, "{tp:?}");
        // Pairwise curriculum comparisons carry Holm-corrected p values (one pair: unchanged).
        let pw = sum.paired.iter().find(|p| p.metric == "mean_lift_mm" && p.tactile == "none").unwrap();
        assert_eq!(pw.p_holm, pw.p);
        assert!(pw.p.unwrap() < 0.05, "{pw:?}");
        // No row measured the grasp (as in sweeps recorded before it was): no grasp tests at all.
        let metrics = sum.anova.iter().map(|a| a.metric).chain(sum.paired.iter().map(|p| p.metric));
        let metrics = metrics.chain(sum.anova2.iter().map(|a| a.metric)).chain(sum.tactile_paired.iter().map(|p| p.metric));
        assert!(metrics.clone().all(|m| m != "grasp_pct") && metrics.count() > 0);
        assert!(sum.finals.iter().all(|f| f.grasp_pct.is_none()));
    });
}

#[test]
fn summary_tests_the_grasp_over_the_trials_that_measured_it_and_lists_each_finals_grasp() {
    let dir = tempfile::tempdir().unwrap();
    rt().block_on(async {
        let s = store(&dir).await;
        let req: SweepRequest = serde_json::from_value(serde_json::json!({
            "name": "grasp", "curricula": ["C1", "C5"], "tactile": ["none", "3d"], "objects": ["O1"], "seeds": 3, "episodes": 2
        }))
        .unwrap();
        let sw = s.create_sweep(&req.resolve().unwrap(), 1000.0).await.unwrap();
        // Seed 1's rows come from a worker older than the measure; seeds 2 and 3 grasp these (%).
        let grasp = |c: &str, t: &str, seed: i64| -> Option<f64> {
            let v: [f64; 2] = match (c, t) {
                ("C1", "none") => [10.0, 14.0],
                ("C1", _) => [20.0, 22.0],
                ("C5", "none") => [60.0, 66.0],
                _ => [70.0, 75.0],
            };
            (seed > 1).then(|| v[seed as usize - 2])
        };
        while let Some(g) = s.claim("a", 0, 1000.0).await.unwrap().0 {
            let (row, _) = s.trial(g.trial.id).await.unwrap();
            let f = &row.factors;
            let lift = if f.curriculum == "C5" { 10.0 } else { 0.0 } + f.seed as f64;
            let batch: Vec<_> = (1..=2)
                .map(|e| EpisodeMetrics { episode: e, mean_lift_mm: lift, grasp_pct: grasp(&f.curriculum, &f.tactile, f.seed), ..Default::default() })
                .collect();
            s.ingest(g.lease.id, &g.lease.token, &batch, 1001.0).await.unwrap();
            s.complete(g.lease.id, &g.lease.token, 1002.0).await.unwrap();
        }
        let sum = summary::summarise(&summary::load(&s, sw, None).await.unwrap());
        // Each final carries its trial's last grasp, None where it was not measured.
        assert_eq!(sum.finals.len(), 12);
        for p in &sum.finals {
            assert_eq!(p.grasp_pct, grasp(&p.curriculum, &p.tactile, p.seed as i64), "{p:?}");
        }
        let json = serde_json::to_value(&sum.finals).unwrap();
        assert!(json.as_array().unwrap().iter().all(|f| f.get("grasp_pct").is_some()), "an unmeasured grasp is null, not absent");

        // Curricula compared per tactile mode: the grasp last, after the four metrics, in every cell.
        let none: Vec<_> = sum.anova.iter().filter(|a| a.tactile == "none").collect();
        assert_eq!(
            none.iter().map(|a| a.metric).collect::<Vec<_>>(),
            ["lift_success_pct", "mean_lift_mm", "rotations", "cumulative_reward", "grasp_pct"]
        );
        let lift = none.iter().find(|a| a.metric == "mean_lift_mm").unwrap();
        assert_eq!((lift.groups, lift.n), (2, 6), "the other metrics keep every trial");
        // C1 (10, 14) vs C5 (60, 66): SS between 2601, SS within 26, F(1, 2) = 2601 / 13.
        let g = none.iter().find(|a| a.metric == "grasp_pct").unwrap();
        assert_eq!((g.groups, g.n), (2, 4));
        assert!((g.f.unwrap() - 2601.0 / 13.0).abs() < 1e-9, "{g:?}");
        let pair = sum.paired.iter().find(|p| p.metric == "grasp_pct" && p.tactile == "none").unwrap();
        assert_eq!((pair.a.as_str(), pair.b.as_str(), pair.difference.count), ("C1", "C5", 2));
        assert!((pair.difference.mean + 51.0).abs() < 1e-12, "{pair:?}");
        assert_eq!(sum.paired.iter().find(|p| p.metric == "mean_lift_mm" && p.tactile == "none").unwrap().difference.count, 3);

        // Two-way: over the two seeds measured in every cell; the other metrics over all three.
        let two = |metric: &str| sum.anova2.iter().find(|a| a.metric == metric && a.effect == "curriculum").unwrap();
        assert_eq!((two("grasp_pct").seeds, two("grasp_pct").df_error), (2, 4.0));
        assert_eq!(two("mean_lift_mm").seeds, 3);
        assert_eq!(sum.anova2.last().unwrap().metric, "grasp_pct");
        // No-tactile minus 3D force for C1: (10 − 20, 14 − 22).
        let tp = sum.tactile_paired.iter().find(|p| p.metric == "grasp_pct" && p.curriculum == "C1").unwrap();
        assert_eq!(tp.difference.count, 2);
        assert!((tp.difference.mean + 9.0).abs() < 1e-12, "{tp:?}");
    });
}

#[test]
fn summary_of_a_sweep_with_cells_still_empty_skips_them_in_the_two_way_design() {
    let dir = tempfile::tempdir().unwrap();
    rt().block_on(async {
        let s = store(&dir).await;
        let req: SweepRequest = serde_json::from_value(serde_json::json!({
            "name": "partial", "curricula": ["C1", "C2", "C3"], "tactile": ["none", "3d"], "objects": ["O1"], "seeds": 2, "episodes": 2
        }))
        .unwrap();
        let sw = s.create_sweep(&req.resolve().unwrap(), 1000.0).await.unwrap();
        // Finish every trial but C3 with 3D force: C3 has only one mode so far.
        while let Some(g) = s.claim("a", 0, 1000.0).await.unwrap().0 {
            let (row, _) = s.trial(g.trial.id).await.unwrap();
            let f = &row.factors;
            if f.curriculum == "C3" && f.tactile == "3d" {
                continue;
            }
            let lift = if f.curriculum == "C1" { 10.0 } else { 1.0 } + f.seed as f64 + if f.tactile == "3d" { 0.5 } else { 0.0 };
            let batch: Vec<_> = (1..=2).map(|e| EpisodeMetrics { episode: e, mean_lift_mm: lift, ..Default::default() }).collect();
            s.ingest(g.lease.id, &g.lease.token, &batch, 1001.0).await.unwrap();
            s.complete(g.lease.id, &g.lease.token, 1002.0).await.unwrap();
        }
        let sum = summary::summarise(&summary::load(&s, sw, None).await.unwrap());
        let c = sum.anova2.iter().find(|a| a.metric == "mean_lift_mm" && a.effect == "curriculum").expect("C1 and C2 are complete");
        assert_eq!((c.df, c.seeds), (1.0, 2), "C3 is left out until it has every mode: {c:?}");
        assert!(sum.tactile_paired.iter().all(|p| p.curriculum != "C3"));
    });
}

#[test]
fn summary_at_an_interval_off_the_point_grid_reads_the_episode_rows_and_agrees() {
    let dir = tempfile::tempdir().unwrap();
    rt().block_on(async {
        let s = store(&dir).await;
        // 80 episodes: trial_points keeps every 2nd episode, so every=3 must use the episode rows.
        let sw = sweep(&s, 2, 80).await;
        while let Some(g) = s.claim("a", 0, 1000.0).await.unwrap().0 {
            let batch: Vec<_> = (1..=80).map(|e| metrics(e, e as f64 + g.trial.id.0 as f64)).collect();
            s.ingest(g.lease.id, &g.lease.token, &batch, 1001.0).await.unwrap();
        }
        let off_grid = summary::summarise(&summary::load(&s, sw, Some(3)).await.unwrap());
        let on_grid = summary::summarise(&summary::load(&s, sw, Some(6)).await.unwrap());
        assert_eq!(off_grid.checkpoints.len(), 27);
        assert_eq!(*off_grid.checkpoints.last().unwrap(), 80);
        let at = |sum: &summary::Summary, e: u32| sum.groups[0].points.iter().find(|p| p.episode == e).unwrap().mean_lift_mm;
        let grasp = |sum: &summary::Summary, e: u32| sum.groups[0].points.iter().find(|p| p.episode == e).unwrap().grasp_pct;
        for e in [6, 12, 78, 80] {
            assert_eq!(at(&off_grid, e), at(&on_grid, e), "episode {e}");
            assert_eq!(grasp(&off_grid, e), grasp(&on_grid, e), "episode {e}");
        }
        // Trials 1 and 2 lift e+1 and e+2 mm: mean e+1.5.
        assert_eq!(at(&off_grid, 9).mean, 10.5);
        assert_eq!(at(&off_grid, 9).count, 2);
    });
}

#[test]
fn restart_gives_active_leases_a_fresh_ttl_instead_of_failing_their_attempts() {
    let dir = tempfile::tempdir().unwrap();
    rt().block_on(async {
        let s = store(&dir).await;
        sweep(&s, 1, 4).await;
        s.claim("a", 0, 1000.0).await.unwrap().0.unwrap();
        // The coordinator comes back long after the lease would have expired.
        let back = 1000.0 + 5.0 * TTL;
        assert_eq!(s.extend_active_leases(back).await.unwrap(), 1);
        assert!(s.expire_stale(back + TTL - 1.0).await.unwrap().is_empty(), "the live worker keeps its lease");
        // A worker that really died still loses it one TTL later, with the attempt counted.
        let changes = s.expire_stale(back + TTL + 1.0).await.unwrap();
        assert_eq!((changes.len(), changes[0].attempts), (1, 1));
    });
}

#[test]
fn batches_with_out_of_range_or_repeated_rows_are_refused_whole() {
    let dir = tempfile::tempdir().unwrap();
    rt().block_on(async {
        let s = store(&dir).await;
        let sw = sweep(&s, 1, 4).await;
        let g = s.claim("a", 0, 1000.0).await.unwrap().0.unwrap();
        let bad_pct = EpisodeMetrics { lift_success_pct: 150.0, ..metrics(1, 1.0) };
        let huge = EpisodeMetrics { cumulative_reward: 1e200, ..metrics(2, 1.0) };
        for batch in [vec![bad_pct], vec![huge], vec![metrics(1, 1.0), metrics(1, 2.0)]] {
            match s.ingest(g.lease.id, &g.lease.token, &batch, 1001.0).await {
                Err(StoreError::Invalid(fields)) => assert!(fields[0].field.starts_with("episodes["), "{fields:?}"),
                other => panic!("expected invalid, got {other:?}"),
            }
        }
        assert_eq!(s.trials_of(sw).await.unwrap()[0].episodes_stored, 0, "nothing stored");
    });
}

#[test]
fn figures_of_an_ended_sweep_take_only_full_length_trials_as_final_points() {
    let dir = tempfile::tempdir().unwrap();
    rt().block_on(async {
        let s = store(&dir).await;
        let sw = sweep(&s, 2, 4).await;
        let mut t = 1000.0;
        // Trial A fails after two episodes, three times over; trial B finishes.
        let mut full = None;
        while let Some(g) = s.claim("a", 0, t).await.unwrap().0 {
            t += 1.0;
            if full.is_none() && g.trial.attempt == 1 && g.trial.id != s.trials_of(sw).await.unwrap()[0].id {
                let batch: Vec<_> = (1..=4).map(|e| metrics(e, e as f64)).collect();
                s.ingest(g.lease.id, &g.lease.token, &batch, t).await.unwrap();
                s.complete(g.lease.id, &g.lease.token, t).await.unwrap();
                full = Some(g.trial.id);
            } else {
                s.ingest(g.lease.id, &g.lease.token, &[metrics(1, 1.0), metrics(2, 2.0)], t).await.unwrap();
                s.fail(g.lease.id, &g.lease.token, "boom", t).await.unwrap();
            }
        }
        let data = summary::figure_data(&s, sw, None).await.unwrap();
        assert!(data.complete, "the sweep has ended");
        let finals: Vec<i64> = data.finals.iter().map(|p| p.trial_id).collect();
        assert_eq!(finals, vec![full.unwrap().0], "the failed trial is not drawn as an end point");
    });
}

/// Issue 13's livelock: a checkpoint stored ahead of the rows used to be offered on the next
/// claim, the worker resumed past the gap, `complete` was refused without an attempt, the
/// worker released, and the trial was leased again, forever. Now the checkpoint is never
/// offered past the contiguous run of stored episodes, and a refused completion counts an
/// attempt, so the loop ends (failed after `max_attempts`) even against a worker that keeps
/// skipping episodes.
#[test]
fn checkpoint_ahead_of_the_rows_cannot_livelock_a_trial() {
    let dir = tempfile::tempdir().unwrap();
    rt().block_on(async {
        let s = store(&dir).await;
        let sw = sweep(&s, 1, 10).await;
        let g = s.claim("a", 0, 1000.0).await.unwrap().0.unwrap();
        let rows: Vec<_> = (1..=4).map(|e| metrics(e, 1.0)).collect();
        s.ingest(g.lease.id, &g.lease.token, &rows, 1001.0).await.unwrap();
        // A checkpoint after episode 8 while only 1..=4 are stored: not kept as a resume point.
        let _ = s.put_checkpoint(g.lease.id, &g.lease.token, 8, b"weights-after-8", 1002.0).await;
        s.release(g.lease.id, &g.lease.token, 1003.0).await.unwrap();

        let mut now = 1010.0;
        for round in 1..=10 {
            let Some(g) = s.claim("b", 0, now).await.unwrap().0 else {
                let t = &s.trials_of(sw).await.unwrap()[0];
                assert_eq!(t.state, TrialState::Failed, "nothing to lease after {round} rounds, yet not failed");
                return;
            };
            if let Some(ck) = &g.checkpoint {
                assert!(ck.episode <= g.episodes_stored, "round {round}: offered checkpoint {} past stored {}", ck.episode, g.episodes_stored);
            }
            // A worker that resumes past the gap anyway: it sends 9..=10 and tries to complete.
            let rest: Vec<_> = (9..=10).map(|e| metrics(e, 1.0)).collect();
            s.ingest(g.lease.id, &g.lease.token, &rest, now + 1.0).await.unwrap();
            assert!(matches!(s.complete(g.lease.id, &g.lease.token, now + 2.0).await, Err(StoreError::IncompleteTrial { .. })));
            // What the worker did after a refused completion: release (ignored if already ended).
            let _ = s.release(g.lease.id, &g.lease.token, now + 3.0).await;
            now += 10.0;
        }
        panic!("the trial was leased 10 times without ending: livelock");
    });
}

/// A lease that did not resume from the stored checkpoint (the worker found it unusable, e.g.
/// another trial's, and started over) replaces it with its own, though they are older.
#[test]
fn a_later_lease_replaces_a_checkpoint_it_did_not_resume_from() {
    let dir = tempfile::tempdir().unwrap();
    rt().block_on(async {
        let s = store(&dir).await;
        sweep(&s, 1, 10).await;
        let g = s.claim("a", 0, 1000.0).await.unwrap().0.unwrap();
        let rows: Vec<_> = (1..=8).map(|e| metrics(e, 1.0)).collect();
        s.ingest(g.lease.id, &g.lease.token, &rows, 1001.0).await.unwrap();
        assert!(s.put_checkpoint(g.lease.id, &g.lease.token, 8, b"unusable", 1002.0).await.unwrap().stored);
        s.release(g.lease.id, &g.lease.token, 1003.0).await.unwrap();
        let g2 = s.claim("b", 0, 1004.0).await.unwrap().0.unwrap();
        assert_eq!(g2.checkpoint.unwrap().episode, 8);
        let r = s.put_checkpoint(g2.lease.id, &g2.lease.token, 2, b"fresh-after-2", 1005.0).await.unwrap();
        assert!(r.stored, "{r:?}");
        let (episode, bytes) = s.get_checkpoint(g2.lease.id, &g2.lease.token, 1006.0).await.unwrap();
        assert_eq!((episode, bytes.as_slice()), (2, &b"fresh-after-2"[..]));
    });
}

#[test]
fn a_group_commit_refuses_a_bad_batch_alone_and_stores_the_others_once() {
    use server::store::IngestJob;
    let dir = tempfile::tempdir().unwrap();
    rt().block_on(async {
        let s = store(&dir).await;
        let sw = sweep(&s, 3, 4).await;
        let mut grants = Vec::new();
        for w in ["a", "b", "c"] {
            grants.push(s.claim(w, 0, 1000.0).await.unwrap().0.unwrap());
        }
        let job = |g: &experiment::protocol::LeaseGrant, token: &str, batch: Vec<EpisodeMetrics>| IngestJob {
            lease_id: g.lease.id,
            token: token.to_string(),
            batch,
            now: 1001.0,
        };
        let jobs = vec![
            job(&grants[0], &grants[0].lease.token, vec![metrics(1, 3.0), metrics(2, 4.0)]),
            // Episode 9 of 4: refused, and with it the batch's valid first row.
            job(&grants[1], &grants[1].lease.token, vec![metrics(1, 5.0), metrics(9, 6.0)]),
            job(&grants[2], "wrong-token", vec![metrics(1, 7.0)]),
            // The same rows again, later in the same group: stored once.
            job(&grants[0], &grants[0].lease.token, vec![metrics(2, 4.0), metrics(3, 5.0)]),
        ];
        let results = s.ingest_group(&jobs).await;
        assert_eq!(results.len(), 4);
        let first = results[0].as_ref().unwrap();
        assert_eq!((first.reply.inserted, first.reply.duplicates), (2, 0));
        assert!(matches!(&results[1], Err(StoreError::Invalid(f)) if f[0].field == "episodes[1].episode"), "{:?}", results[1]);
        assert!(matches!(results[2], Err(StoreError::LeaseNotCurrent { .. })), "{:?}", results[2]);
        let last = results[3].as_ref().unwrap();
        assert_eq!((last.reply.inserted, last.reply.duplicates, last.reply.episodes_stored), (1, 1, 3));
        let trials = s.trials_of(sw).await.unwrap();
        let done: Vec<i64> = grants.iter().map(|g| trials.iter().find(|t| t.id == g.trial.id).unwrap().episodes_stored).collect();
        assert_eq!(done, [3, 0, 0], "only the first lease's rows are stored");
    });
}

/// A sweep of C3, C4 and C5 × 3d × O1 × one seed with `episodes` episodes (forks on unless `fork` is false).
async fn c345(store: &Store, episodes: u32, fork: bool) -> SweepId {
    let req: SweepRequest = serde_json::from_value(serde_json::json!({
        "name": "c345", "curricula": ["C3", "C4", "C5"], "tactile": ["3d"], "objects": ["O1"], "seeds": 1, "episodes": episodes,
        "fork": fork
    }))
    .unwrap();
    store.create_sweep(&req.resolve().unwrap(), 1000.0).await.unwrap()
}

/// Claims on `worker`'s slots 1–3 until a lease that `want` accepts comes back.
async fn claim_until(
    s: &Store,
    worker: &str,
    now: f64,
    want: impl Fn(&experiment::protocol::LeaseGrant) -> bool,
) -> Option<experiment::protocol::LeaseGrant> {
    for slot in 1..4 {
        let next = s.claim(worker, slot, now).await.unwrap().0?;
        if want(&next) {
            return Some(next);
        }
    }
    None
}

#[test]
fn branches_wait_for_the_parents_checkpoint_at_the_boundary_then_start_from_a_copy() {
    let dir = tempfile::tempdir().unwrap();
    rt().block_on(async {
        let s = store(&dir).await;
        let sw = c345(&s, 10, true).await;
        let st = s.sweep_status(sw).await.unwrap();
        assert_eq!((st.episodes_total, st.episodes_simulated), (30, 20), "C4's and C5's first halves are C3's");
        let parent = s.claim("a", 0, 1000.0).await.unwrap().0.unwrap();
        assert_eq!(parent.checkpoint_at, vec![5], "the parent is asked for its checkpoint at the switch");
        assert!(s.claim("b", 0, 1000.0).await.unwrap().0.is_none(), "the branches wait");
        let rows: Vec<_> = (1..=6).map(|e| metrics(e, e as f64)).collect();
        s.ingest(parent.lease.id, &parent.lease.token, &rows, 1001.0).await.unwrap();
        assert!(s.put_checkpoint(parent.lease.id, &parent.lease.token, 4, b"after-4", 1001.5).await.unwrap().stored);
        assert!(s.claim("b", 0, 1001.6).await.unwrap().0.is_none(), "a checkpoint before the boundary forks nothing");
        assert!(s.put_checkpoint(parent.lease.id, &parent.lease.token, 5, b"after-5", 1002.0).await.unwrap().stored);

        let trials = s.trials_of(sw).await.unwrap();
        for branch in &trials[1..] {
            assert_eq!((branch.fork_parent, branch.fork_episode, branch.fork_state.as_deref()), (Some(trials[0].id), Some(5), Some("forked")));
            assert_eq!((branch.episodes_stored, branch.last_episode), (5, 5), "the parent's rows up to the boundary, not its sixth");
            assert_eq!(branch.latest.map(|m| m.mean_lift_mm), Some(5.0));
            assert_eq!(s.trial_episodes(branch.id).await.unwrap(), s.trial_episodes(trials[0].id).await.unwrap()[..5].to_vec());
        }
        let g = s.claim("b", 0, 1003.0).await.unwrap().0.unwrap();
        assert_eq!(g.trial.id, trials[1].id);
        let ck = g.checkpoint.clone().unwrap();
        assert_eq!((ck.episode, g.episodes_stored), (5, 5));
        let from = ck.forked_from.expect("the checkpoint names the parent");
        assert_eq!((from.trial_id, from.curriculum.as_str()), (trials[0].id, "C3"));
        assert!(g.checkpoint_at.is_empty());
        let (episode, bytes) = s.get_checkpoint(g.lease.id, &g.lease.token, 1003.5).await.unwrap();
        assert_eq!((episode, bytes.as_slice()), (5, &b"after-5"[..]));
        // Its own checkpoint replaces the copy and no longer names the parent.
        let own: Vec<_> = (6..=8).map(|e| metrics(e, 0.5)).collect();
        s.ingest(g.lease.id, &g.lease.token, &own, 1004.0).await.unwrap();
        assert!(s.put_checkpoint(g.lease.id, &g.lease.token, 8, b"c4-after-8", 1004.5).await.unwrap().stored);
        s.release(g.lease.id, &g.lease.token, 1005.0).await.unwrap();
        let again = claim_until(&s, "c", 1006.0, |g| g.trial.id == trials[1].id).await.expect("C4 is leased again");
        let ck = again.checkpoint.unwrap();
        assert_eq!((ck.episode, ck.forked_from), (8, None));
    });
}

/// The commits of the builds that stored trial `id`'s rows, in order.
async fn commits(s: &Store, id: server::store::TrialId) -> Vec<String> {
    s.builds_of(id).await.unwrap().into_iter().map(|b| b.commit.unwrap_or_default()).collect()
}

/// A forking sweep whose parent stores episodes 1..=`first` under build `a`, is released and
/// resumed by build `b`, which stores up to 8 and then the checkpoint at the boundary (5).
async fn parent_of_two_builds(s: &Store, first: u32) -> Vec<server::store::TrialRow> {
    let sw = c345(s, 10, true).await;
    let rows = |r: std::ops::RangeInclusive<u32>| r.map(|e| metrics(e, e as f64)).collect::<Vec<_>>();
    let protocol = experiment::protocol::PROTOCOL_VERSION;
    let a = s.claim_as("a", 0, protocol, Some("0.1.0+a"), 1000.0).await.unwrap().0.unwrap();
    s.ingest(a.lease.id, &a.lease.token, &rows(1..=first), 1001.0).await.unwrap();
    s.release(a.lease.id, &a.lease.token, 1002.0).await.unwrap();
    let b = s.claim_as("b", 0, protocol, Some("0.1.0+b"), 1003.0).await.unwrap().0.unwrap();
    assert_eq!(b.trial.id, a.trial.id, "the parent is resumed; its branches wait");
    s.ingest(b.lease.id, &b.lease.token, &rows(first + 1..=8), 1004.0).await.unwrap();
    assert!(s.put_checkpoint(b.lease.id, &b.lease.token, 5, b"after-5", 1005.0).await.unwrap().stored);
    let trials = s.trials_of(sw).await.unwrap();
    assert!(trials[1..].iter().all(|t| t.fork_state.as_deref() == Some("forked")), "{trials:?}");
    trials
}

/// A branch's first rows are its parent's, and so are their builds: the parent's builds that
/// began storing at or before the boundary, then the branch's own.
#[test]
fn a_branch_lists_the_builds_of_its_parents_rows_up_to_the_boundary_then_its_own() {
    rt().block_on(async {
        let dir = tempfile::tempdir().unwrap();
        let s = store(&dir).await;
        let trials = parent_of_two_builds(&s, 3).await;
        assert_eq!(commits(&s, trials[0].id).await, ["a", "b"]);
        assert_eq!(commits(&s, trials[1].id).await, ["a", "b"], "b stored episodes 4 and 5 of the prefix");
        let own = s.claim_as("c", 0, experiment::protocol::PROTOCOL_VERSION, Some("0.1.0+c"), 1006.0).await.unwrap().0.unwrap();
        assert_eq!(own.trial.id, trials[1].id);
        s.ingest(own.lease.id, &own.lease.token, &[metrics(6, 6.0)], 1007.0).await.unwrap();
        assert_eq!(commits(&s, trials[1].id).await, ["a", "b", "c"]);

        let dir = tempfile::tempdir().unwrap();
        let s = store(&dir).await;
        let trials = parent_of_two_builds(&s, 6).await;
        assert_eq!(commits(&s, trials[0].id).await, ["a", "b"]);
        assert_eq!(commits(&s, trials[1].id).await, ["a"], "b began past the boundary");
    });
}

#[test]
fn branches_whose_parent_passes_or_ends_without_the_boundarys_checkpoint_run_whole() {
    let dir = tempfile::tempdir().unwrap();
    rt().block_on(async {
        let s = store(&dir).await;
        let sw = c345(&s, 10, true).await;
        let parent = s.claim("a", 0, 1000.0).await.unwrap().0.unwrap();
        let rows: Vec<_> = (1..=10).map(|e| metrics(e, 1.0)).collect();
        s.ingest(parent.lease.id, &parent.lease.token, &rows, 1001.0).await.unwrap();
        // A worker that ignores checkpoint_at uploads one past the boundary only.
        assert!(s.put_checkpoint(parent.lease.id, &parent.lease.token, 7, b"after-7", 1002.0).await.unwrap().stored);
        let trials = s.trials_of(sw).await.unwrap();
        assert!(trials[1..].iter().all(|t| t.fork_state.as_deref() == Some("fallback") && t.episodes_stored == 0), "{trials:?}");
        assert_eq!(s.sweep_status(sw).await.unwrap().episodes_simulated, 30);
        let g = s.claim("b", 0, 1003.0).await.unwrap().0.unwrap();
        assert_eq!((g.trial.id, g.episodes_stored), (trials[1].id, 0));
        assert!(g.checkpoint.is_none(), "it starts from its first episode");

        // Completing without a checkpoint at the boundary releases the waiting ones too.
        let sw2 = c345(&s, 10, true).await;
        let parent2 = claim_until(&s, "a", 1004.0, |g| g.trial.sweep_id == sw2).await.expect("the second sweep's C3");
        s.ingest(parent2.lease.id, &parent2.lease.token, &rows, 1005.0).await.unwrap();
        s.complete(parent2.lease.id, &parent2.lease.token, 1006.0).await.unwrap();
        let t2 = s.trials_of(sw2).await.unwrap();
        assert!(t2[1..].iter().all(|t| t.fork_state.as_deref() == Some("fallback")), "{t2:?}");

        // With "fork": false nothing waits.
        let sw3 = c345(&s, 10, false).await;
        assert!(s.trials_of(sw3).await.unwrap().iter().all(|t| t.fork_parent.is_none()));
        assert_eq!(s.sweep_status(sw3).await.unwrap().episodes_simulated, 30);
    });
}
