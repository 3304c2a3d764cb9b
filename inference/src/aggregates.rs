//! The aggregates RL papers report with their uncertainty, as rliable computes them (Agarwal et
//! al., "Deep RL at the edge of the statistical precipice", 2021): the interquartile mean and
//! the probability of improvement, each with a percentile bootstrap interval over runs (seeds).
//!
//! Here a "task" is one cell of a sweep, so rliable's stratified bootstrap — runs resampled with
//! replacement within each task — is a plain bootstrap of the cell's runs. The point estimates
//! match rliable 1.2 to rounding; the intervals follow its method (percentile bounds, numpy's
//! linear interpolation) but draw from rand_chacha's ChaCha8 rather than numpy's generator, so
//! they agree with rliable's only up to bootstrap noise, and with themselves bit for bit.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::htest::valid_level;

/// Resamples of the intervals the coordinator reports (summary and figure), and their
/// generator's seed (ChaCha8): the same finals give the same intervals everywhere.
pub const REPORTED_RESAMPLES: usize = 1_000;
pub const REPORTED_SEED: u64 = 1;

/// Interquartile mean: the mean of the middle 50 % of values, as rliable's `metrics.aggregate_iqm`
/// (scipy.stats.trim_mean(values, 0.25) on the flattened scores): ⌊n/4⌋ values are cut from each
/// end of the sorted sample, so fewer than 4 values give their plain mean. In the values' unit.
/// None when empty or a value is not finite.
pub fn iqm(values: &[f64]) -> Option<f64> {
    if values.is_empty() || values.iter().any(|v| !v.is_finite()) {
        return None;
    }
    Some(iqm_in_place(&mut values.to_vec()))
}

/// IQM of one cell's runs with a percentile bootstrap interval, as rliable's
/// `get_interval_estimates(..., method="percentile")` for a one-task score matrix: `runs` is the
/// cell's per-seed values, and with one task its stratified bootstrap resamples the runs with
/// replacement (same count). Returns (IQM, lo, hi), the bounds the (1 − level)/2 and
/// (1 + level)/2 percentiles of `resamples` bootstrap IQMs (rliable uses level 0.95), drawn from
/// ChaCha8Rng::seed_from_u64(seed): the same inputs give the same bits. None when `runs` is
/// empty, a value is not finite, `resamples` is 0 or `level` is not inside (0, 1).
pub fn iqm_interval(runs: &[f64], resamples: usize, seed: u64, level: f64) -> Option<(f64, f64, f64)> {
    let point = iqm(runs)?;
    if resamples == 0 || !valid_level(level) {
        return None;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut resampled = Vec::with_capacity(runs.len());
    let mut estimates: Vec<f64> = (0..resamples)
        .map(|_| {
            resample_into(runs, &mut resampled, &mut rng);
            iqm_in_place(&mut resampled)
        })
        .collect();
    let (lo, hi) = percentile_interval(&mut estimates, level)?;
    Some((point, lo, hi))
}

/// Probability of improvement of cell X over cell Y, P(X > Y) + ½ P(X = Y) over all pairs of a
/// run of X and a run of Y — rliable's `metrics.probability_of_improvement` for one task, the
/// Mann–Whitney U of X over Y divided by n_x · n_y — in [0, 1], ½ for no difference. Returns
/// (estimate, lo, hi) with the percentile bootstrap interval of `resamples` estimates on X and Y
/// each resampled independently with replacement (rliable's StratifiedIndependentBootstrap),
/// bounds at the (1 − level)/2 and (1 + level)/2 percentiles, ChaCha8Rng::seed_from_u64(seed):
/// the same inputs give the same bits. None when either cell is empty, a value is not finite,
/// `resamples` is 0 or `level` is not inside (0, 1).
pub fn probability_of_improvement(x: &[f64], y: &[f64], resamples: usize, seed: u64, level: f64) -> Option<(f64, f64, f64)> {
    let finite = |v: &[f64]| !v.is_empty() && v.iter().all(|v| v.is_finite());
    if !finite(x) || !finite(y) || resamples == 0 || !valid_level(level) {
        return None;
    }
    let point = improvement(x, y);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut bx, mut by) = (Vec::with_capacity(x.len()), Vec::with_capacity(y.len()));
    let mut estimates: Vec<f64> = (0..resamples)
        .map(|_| {
            resample_into(x, &mut bx, &mut rng);
            resample_into(y, &mut by, &mut rng);
            improvement(&bx, &by)
        })
        .collect();
    let (lo, hi) = percentile_interval(&mut estimates, level)?;
    Some((point, lo, hi))
}

/// U / (n_x n_y) by counting pairs: exact, since the count of wins plus half the ties is a
/// multiple of ½ (scipy's U from summed average ranks is the same number).
fn improvement(x: &[f64], y: &[f64]) -> f64 {
    let mut doubled_u = 0u64;
    for a in x {
        for b in y {
            doubled_u += match a.total_cmp(b) {
                std::cmp::Ordering::Greater => 2,
                std::cmp::Ordering::Equal => 1,
                std::cmp::Ordering::Less => 0,
            };
        }
    }
    doubled_u as f64 / 2.0 / (x.len() * y.len()) as f64
}

/// scipy.stats.trim_mean(values, 0.25) of non-empty finite values; sorts them.
fn iqm_in_place(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    let cut = values.len() / 4;
    let middle = &values[cut..values.len() - cut];
    middle.iter().sum::<f64>() / middle.len() as f64
}

/// Overwrites `out` with `source.len()` values drawn from `source` uniformly with replacement.
pub(crate) fn resample_into(source: &[f64], out: &mut Vec<f64>, rng: &mut ChaCha8Rng) {
    out.clear();
    out.extend((0..source.len()).map(|_| source[rng.random_range(0..source.len())]));
}

/// The (1 − level)/2 and (1 + level)/2 percentiles of `samples` by linear interpolation between
/// the order statistics (numpy.percentile's default, which rliable's and claims.py's bootstraps
/// use); sorts `samples`. None when `samples` is empty.
pub(crate) fn percentile_interval(samples: &mut [f64], level: f64) -> Option<(f64, f64)> {
    if samples.is_empty() {
        return None;
    }
    samples.sort_by(f64::total_cmp);
    let at = |q: f64| {
        let position = q * (samples.len() - 1) as f64;
        let below = position.floor() as usize;
        let above = (below + 1).min(samples.len() - 1);
        samples[below] + (samples[above] - samples[below]) * (position - below as f64)
    };
    Some((at((1.0 - level) / 2.0), at((1.0 + level) / 2.0)))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Ten per-seed success rates of one cell.
    const RUNS: [f64; 10] = [0.31, 0.92, 0.47, 0.05, 0.66, 0.78, 0.12, 0.59, 0.83, 0.24];
    /// Two cells' per-seed values, with ties within and across the cells.
    const X: [f64; 10] = [0.62, 0.71, 0.55, 0.80, 0.71, 0.66, 0.59, 0.74, 0.68, 0.50];
    const Y: [f64; 12] = [0.58, 0.49, 0.71, 0.52, 0.60, 0.55, 0.63, 0.47, 0.66, 0.50, 0.54, 0.62];

    /// `n` values spread over [0, 1) by the golden-ratio sequence: a fixed, uniform-looking sample.
    fn spread(n: usize) -> Vec<f64> {
        (1..=n).map(|i| (i as f64 * 0.618_033_988_749_894_9).fract()).collect()
    }

    // v = [0.31, 0.92, 0.47, 0.05, 0.66, 0.78, 0.12, 0.59, 0.83, 0.24, 0.71, 0.38, 0.95]; rliable.metrics.aggregate_iqm(np.array(v)[:, None])
    // (= scipy.stats.trim_mean(v, 0.25)); also trim_mean([3.0, 1.0, 2.0], 0.25), trim_mean([0.4, 0.1, 0.9, 0.3], 0.25). Equal to the bit:
    // the middle values are few enough that numpy's pairwise sum adds them in the same order.
    #[test]
    fn iqm_matches_scipy_trim_mean_and_rliable_aggregate_iqm() {
        let v13 = [0.31, 0.92, 0.47, 0.05, 0.66, 0.78, 0.12, 0.59, 0.83, 0.24, 0.71, 0.38, 0.95];
        assert_eq!(iqm(&v13), Some(0.5571428571428572));
        // Fewer than 4 values: nothing is cut.
        assert_eq!(iqm(&[3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(iqm(&[0.4, 0.1, 0.9, 0.3]), Some(0.35));
        assert_eq!(iqm(&[]), None);
        assert_eq!(iqm(&[1.0, f64::NAN]), None);
    }

    // np.percentile([5, 1, 4, 2, 3], [5, 95]) = [1.2, 4.8]
    #[test]
    fn percentile_interval_interpolates_linearly_as_numpy() {
        let (lo, hi) = percentile_interval(&mut [5.0, 1.0, 4.0, 2.0, 3.0], 0.90).unwrap();
        assert!((lo - 1.2).abs() < 1e-12 && (hi - 4.8).abs() < 1e-12, "({lo}, {hi})");
        assert_eq!(percentile_interval(&mut [7.0], 0.95), Some((7.0, 7.0)));
        assert_eq!(percentile_interval(&mut [], 0.95), None);
    }

    // np.random.seed(0); rliable.library.get_interval_estimates({"x": RUNS[:, None]}, lambda s: np.array([metrics.aggregate_iqm(s)]),
    // reps=50000) → 0.5083333333333333, [0.25833333333333336, 0.7333333333333334] (rliable 1.2.0, arch 7.2.0). The generators differ, so
    // only the point is exact; with 2 000 resamples the bounds' bootstrap noise is about 0.01 here, hence within 0.05.
    #[test]
    fn iqm_interval_is_close_to_rliables_stratified_bootstrap() {
        let (point, lo, hi) = iqm_interval(&RUNS, 2000, 1, 0.95).unwrap();
        assert!((point - 0.5083333333333333).abs() < 1e-15, "{point}");
        assert!((lo - 0.25833333333333336).abs() < 0.05 && (hi - 0.7333333333333334).abs() < 0.05, "({lo}, {hi})");
        assert!(lo < point && point < hi);
    }

    #[test]
    fn iqm_interval_is_deterministic_per_seed() {
        let bits = |r: (f64, f64, f64)| (r.0.to_bits(), r.1.to_bits(), r.2.to_bits());
        let a = iqm_interval(&RUNS, 1000, 9, 0.95).unwrap();
        assert_eq!(bits(a), bits(iqm_interval(&RUNS, 1000, 9, 0.95).unwrap()));
        let other_seed = iqm_interval(&RUNS, 1000, 10, 0.95).unwrap();
        assert_eq!(a.0, other_seed.0);
        assert_ne!((a.1, a.2), (other_seed.1, other_seed.2));
    }

    #[test]
    fn iqm_interval_narrows_as_runs_grow() {
        let width = |n: usize| {
            let (_, lo, hi) = iqm_interval(&spread(n), 2000, 3, 0.95).unwrap();
            hi - lo
        };
        // The width shrinks as 1/√n: 20 times the runs, about a quarter of the width.
        let (few, many) = (width(10), width(200));
        assert!(many < 0.5 * few, "10 runs: {few}, 200 runs: {many}");
    }

    #[test]
    fn iqm_interval_is_none_for_degenerate_requests() {
        assert!(iqm_interval(&[], 100, 1, 0.95).is_none());
        assert!(iqm_interval(&RUNS, 0, 1, 0.95).is_none());
        assert!(iqm_interval(&RUNS, 100, 1, 0.0).is_none() && iqm_interval(&RUNS, 100, 1, 1.0).is_none());
        // One run: every resample is that run.
        assert_eq!(iqm_interval(&[0.4], 100, 1, 0.95), Some((0.4, 0.4, 0.4)));
    }

    // rliable.metrics.probability_of_improvement(X[:, None], Y[:, None]) = 0.7666666666666667, and (Y, X) = 0.23333333333333334:
    // the same bits, U and the count of pairs being exact.
    #[test]
    fn probability_of_improvement_matches_rliable_for_one_task() {
        assert_eq!(probability_of_improvement(&X, &Y, 10, 1, 0.95).map(|r| r.0), Some(0.7666666666666667));
        assert_eq!(probability_of_improvement(&Y, &X, 10, 1, 0.95).map(|r| r.0), Some(0.23333333333333334));
        // A cell against itself: ½ (rliable's special case, which the tie counting gives anyway).
        assert_eq!(probability_of_improvement(&X, &X, 10, 1, 0.95).map(|r| r.0), Some(0.5));
    }

    // np.random.seed(0); rliable.library.get_interval_estimates({"xy": [X[:, None], Y[:, None]]},
    // lambda a, b: np.array([metrics.probability_of_improvement(a, b)]), reps=50000) → [0.5458333333333333, 0.9416666666666667]
    // (20 000 reps gave 0.5458, 0.9458: bootstrap noise of the order of 0.005). Within 0.05, as for the IQM.
    #[test]
    fn probability_of_improvement_interval_is_close_to_rliables_independent_bootstrap() {
        let (point, lo, hi) = probability_of_improvement(&X, &Y, 2000, 1, 0.95).unwrap();
        assert!((lo - 0.5458333333333333).abs() < 0.05 && (hi - 0.9416666666666667).abs() < 0.05, "({lo}, {hi})");
        assert!(lo < point && point < hi && (0.0..=1.0).contains(&lo) && (0.0..=1.0).contains(&hi));
    }

    #[test]
    fn probability_of_improvement_is_deterministic_per_seed_and_narrows_with_runs() {
        let bits = |r: (f64, f64, f64)| (r.0.to_bits(), r.1.to_bits(), r.2.to_bits());
        let a = probability_of_improvement(&X, &Y, 1000, 5, 0.95).unwrap();
        assert_eq!(bits(a), bits(probability_of_improvement(&X, &Y, 1000, 5, 0.95).unwrap()));
        assert_ne!(bits(a), bits(probability_of_improvement(&X, &Y, 1000, 6, 0.95).unwrap()));
        let width = |n: usize| {
            let x: Vec<f64> = spread(n).iter().map(|v| v + 0.2).collect();
            let (_, lo, hi) = probability_of_improvement(&x, &spread(n), 1000, 5, 0.95).unwrap();
            hi - lo
        };
        let (few, many) = (width(10), width(160));
        assert!(many < 0.5 * few, "10 runs: {few}, 160 runs: {many}");
    }

    #[test]
    fn probability_of_improvement_is_none_for_degenerate_requests() {
        assert!(probability_of_improvement(&[], &Y, 100, 1, 0.95).is_none());
        assert!(probability_of_improvement(&X, &[], 100, 1, 0.95).is_none());
        assert!(probability_of_improvement(&X, &[f64::NAN], 100, 1, 0.95).is_none());
        assert!(probability_of_improvement(&X, &Y, 0, 1, 0.95).is_none());
        assert!(probability_of_improvement(&X, &Y, 100, 1, 1.2).is_none());
    }
}
