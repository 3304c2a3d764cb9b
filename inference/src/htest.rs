//! Hypothesis tests on per-trial values: the paired t-test and its interval, the paired TOST
//! equivalence test, the Wilcoxon signed-rank test, the one-way ANOVA with η², a bootstrap
//! interval of the difference of two partial η² in a two-way design, and the seeds per cell a
//! test needs for 80 % power.
//!
//! Every function reproduces a named scipy/statsmodels routine (its tests hold it to values
//! computed by that routine, scipy 1.17.1 and statsmodels 0.15.0); where scipy's defaults make
//! a choice (the Wilcoxon test's exact, permutation or normal p), the choice is scipy's, read from
//! its source. Degenerate input — too few values, no variance, a value that is not finite — gives
//! `None`, never a panic or a NaN. The distributions are statrs's; the noncentral F, which
//! statrs lacks, is summed here as a Poisson mixture of regularised incomplete beta functions.

use experiment::stats::{one_way_anova, two_way_anova, Describe};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use statrs::distribution::{ContinuousCDF, FisherSnedecor, Normal, StudentsT};
use statrs::function::{beta::checked_beta_reg, gamma::checked_gamma_ur, gamma::ln_gamma};

use crate::aggregates::{percentile_interval, resample_into};

/// The alternative hypothesis of a test, about the mean (t-tests) or the location (Wilcoxon) of
/// the paired differences.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Alternative {
    /// H1: the differences are centred away from 0, in either direction.
    TwoSided,
    /// H1: the differences are centred above 0.
    Greater,
    /// H1: the differences are centred below 0.
    Less,
}

impl Alternative {
    /// The p value of a statistic whose null distribution has the given lower and upper tails
    /// (`cdf(x)` = P(X ≤ x), `sf(x)` = P(X ≥ x)): two-sided is twice the smaller tail, clamped to 1.
    fn p(self, cdf: f64, sf: f64) -> f64 {
        let p = match self {
            Alternative::TwoSided => 2.0 * cdf.min(sf),
            Alternative::Greater => sf,
            Alternative::Less => cdf,
        };
        p.clamp(0.0, 1.0)
    }
}

/// A one-sample t-test of paired differences against 0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TTest {
    /// Number of differences.
    pub n: usize,
    /// Mean difference, in the values' unit.
    pub mean: f64,
    /// Sample standard deviation of the differences (n − 1 denominator), in the values' unit.
    pub sd: f64,
    /// t = mean / (sd / √n).
    pub t: f64,
    /// Degrees of freedom, n − 1.
    pub df: f64,
    /// p value under the requested alternative.
    pub p: f64,
}

/// One-sample t-test of paired differences against 0 (scipy.stats.ttest_1samp / ttest_rel).
/// None when n < 2, when every difference is the same (sd == 0: t undefined), or when a
/// difference is not finite.
pub fn paired_t(diffs: &[f64], alternative: Alternative) -> Option<TTest> {
    let d = describe_finite(diffs)?;
    if all_equal(diffs) {
        return None;
    }
    let df = (d.count - 1) as f64;
    let t = d.mean / (d.sd / (d.count as f64).sqrt());
    let dist = StudentsT::new(0.0, 1.0, df).ok()?;
    // sf(|t|) rather than 1 − cdf(|t|) for the two-sided tail: no cancellation at small p.
    let p = alternative.p(dist.cdf(t), dist.sf(t));
    Some(TTest { n: diffs.len(), mean: d.mean, sd: d.sd, t, df, p })
}

/// Two-sided t interval of the mean of `values` at `level` (e.g. 0.95, 0.90): (lo, hi), in the
/// values' unit (scipy.stats.t.interval(level, n − 1, mean, sem)). A sample without spread gives
/// (mean, mean). None when n < 2, `level` is not inside (0, 1), or a value is not finite.
pub fn mean_interval(values: &[f64], level: f64) -> Option<(f64, f64)> {
    let d = describe_finite(values)?;
    let half = t_quantile((1.0 + level) / 2.0, (d.count - 1) as f64, level)? * se(&d, values);
    Some((d.mean - half, d.mean + half))
}

/// A paired two one-sided tests (TOST) equivalence test.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tost {
    /// Number of differences.
    pub n: usize,
    /// Mean difference, in the values' unit.
    pub mean: f64,
    /// The 90 % t interval of the mean difference: equivalence at α 0.05 exactly when it lies
    /// inside (−margin, +margin).
    pub interval_90: (f64, f64),
    /// p value of non-equivalence: the larger of the two one-sided p values.
    pub p: f64,
}

/// Paired two one-sided tests of |mean difference| < margin (margin > 0, in the values' unit):
/// p = max of the two one-sided t p-values (H0: mean ≤ −margin, H0: mean ≥ +margin), as
/// statsmodels.stats.weightstats.ttost_paired(x1, x2, −margin, margin); the 90 % interval its
/// dual. When every difference is the same (sd == 0): p = 0 if |mean| < margin else 1, and the
/// interval is (mean, mean). None when n < 2, margin is not a positive finite number, or a
/// difference is not finite.
pub fn tost_paired(diffs: &[f64], margin: f64) -> Option<Tost> {
    if !(margin > 0.0 && margin.is_finite()) {
        return None;
    }
    let d = describe_finite(diffs)?;
    let interval_90 = mean_interval(diffs, 0.90)?;
    let p = if all_equal(diffs) {
        if d.mean.abs() < margin {
            0.0
        } else {
            1.0
        }
    } else {
        let se = d.sd / (d.count as f64).sqrt();
        let dist = StudentsT::new(0.0, 1.0, (d.count - 1) as f64).ok()?;
        let above_lower = dist.sf((d.mean + margin) / se);
        let below_upper = dist.cdf((d.mean - margin) / se);
        above_lower.max(below_upper)
    };
    Some(Tost { n: diffs.len(), mean: d.mean, interval_90, p })
}

/// A Wilcoxon signed-rank test.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Wilcoxon {
    /// Number of differences that are not zero (the ones ranked).
    pub n_nonzero: usize,
    /// Two-sided: min(R+, R−); one-sided: R+ (scipy's statistic). R± are sums of the average
    /// ranks of |d| over the positive (negative) differences.
    pub statistic: f64,
    /// p value under the requested alternative.
    pub p: f64,
    /// Median of all the differences, zeros included, in the values' unit.
    pub median: f64,
}

/// Largest sample (zeros included) scipy's method "auto" gives an exact p; above it, the normal
/// approximation.
const WILCOXON_EXACT_MAX_N: usize = 50;
/// Largest sample (zeros included) whose 2ⁿ sign flips scipy's "auto" enumerates when there are
/// ties or zeros: 2¹³ ≤ its 9 999 permutation resamples < 2¹⁴.
const WILCOXON_PERMUTATION_MAX_N: usize = 13;

/// Wilcoxon signed-rank test of the differences, as scipy.stats.wilcoxon (1.17) with its
/// defaults: zero_method "wilcox" (zeros dropped before ranking), correction False, method
/// "auto". With n the number of differences *including zeros*, "auto" means:
/// - n ≤ 50, no zeros and no ties among |d|: the exact null distribution of R+;
/// - n ≤ 13 with zeros or ties: the exact sign-flip permutation distribution of the observed
///   ranks (scipy enumerates all 2ⁿ flips; here the same counts come from a convolution);
/// - otherwise: the normal approximation, mean m(m+1)/4 and variance
///   (m(m+1)(2m+1) − Σ(t³ − t)/2)/24 over the m nonzero differences and their tie groups t,
///   with no continuity correction.
///
/// So a single zero in 14–50 differences switches scipy (and this) from exact to normal.
/// The exact p values are tail counts over 2^m; two-sided is twice the smaller tail, capped at 1.
/// None when diffs is empty, every difference is zero, or a difference is not finite.
pub fn wilcoxon_signed_rank(diffs: &[f64], alternative: Alternative) -> Option<Wilcoxon> {
    if diffs.iter().any(|d| !d.is_finite()) {
        return None;
    }
    let mut nonzero: Vec<f64> = diffs.iter().copied().filter(|&d| d != 0.0).collect();
    let m = nonzero.len();
    if m == 0 {
        return None;
    }
    // Average ranks of |d|, doubled so that ties' half ranks stay integers.
    nonzero.sort_by(|a, b| a.abs().total_cmp(&b.abs()));
    let mut doubled_rank = vec![0u64; m];
    let mut tie_sizes = Vec::new();
    let mut start = 0;
    while start < m {
        let mut end = start + 1;
        while end < m && nonzero[end].abs() == nonzero[start].abs() {
            end += 1;
        }
        // Ranks start + 1 ..= end share their mean, (start + 1 + end) / 2.
        doubled_rank[start..end].fill((start + 1 + end) as u64);
        tie_sizes.push((end - start) as f64);
        start = end;
    }
    let has_ties = tie_sizes.len() < m;
    let doubled_r_plus: u64 = nonzero.iter().zip(&doubled_rank).filter(|(d, _)| **d > 0.0).map(|(_, r)| r).sum();
    let r_plus = doubled_r_plus as f64 / 2.0;
    let r_minus = (m * (m + 1)) as f64 / 2.0 - r_plus;

    let n = diffs.len();
    let has_zeros = m < n;
    let exact = n <= WILCOXON_EXACT_MAX_N && !has_ties && !has_zeros;
    let permutation = !exact && n <= WILCOXON_PERMUTATION_MAX_N;
    let p = if exact || permutation {
        // Without ties or zeros the permutation distribution is the classical exact one.
        let (at_most, at_least) = signed_rank_tails(&doubled_rank, doubled_r_plus);
        alternative.p(at_most, at_least)
    } else {
        let mf = m as f64;
        let mean = mf * (mf + 1.0) / 4.0;
        let tie_term: f64 = tie_sizes.iter().map(|t| t * t * t - t).sum();
        let sd = ((mf * (mf + 1.0) * (2.0 * mf + 1.0) - tie_term / 2.0) / 24.0).sqrt();
        let (cdf, sf) = normal_tails((r_plus - mean) / sd);
        alternative.p(cdf, sf)
    };
    let statistic = if alternative == Alternative::TwoSided { r_plus.min(r_minus) } else { r_plus };
    Some(Wilcoxon { n_nonzero: m, statistic, p, median: median(diffs) })
}

/// (P(R+ ≤ observed), P(R+ ≥ observed)) when each difference's sign is + or − with probability
/// ½, its rank fixed: the counts of the 2^m sign patterns by their (doubled) rank sum, built one
/// rank at a time, over 2^m. m ≤ 50 here, so the counts fit u64 and f64 exactly.
fn signed_rank_tails(doubled_ranks: &[u64], observed: u64) -> (f64, f64) {
    let total: usize = doubled_ranks.iter().map(|&r| r as usize).sum();
    let mut counts = vec![0u64; total + 1];
    counts[0] = 1;
    let mut reach = 0;
    for &r in doubled_ranks {
        let r = r as usize;
        for s in (0..=reach).rev() {
            counts[s + r] += counts[s];
        }
        reach += r;
    }
    let observed = observed as usize;
    let at_most: u64 = counts[..=observed].iter().sum();
    let at_least: u64 = counts[observed..].iter().sum();
    let patterns = 2f64.powi(doubled_ranks.len() as i32);
    (at_most as f64 / patterns, at_least as f64 / patterns)
}

/// A one-way ANOVA.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OneWay {
    /// F = (SS_between / df_between) / (SS_within / df_within).
    pub f: f64,
    /// P(F(df_between, df_within) > f).
    pub p: f64,
    /// η² = SS_between / SS_total: the share of the variance the groups explain, in [0, 1].
    pub eta_sq: f64,
    /// Number of non-empty groups − 1.
    pub df_between: f64,
    /// Number of values − number of non-empty groups.
    pub df_within: f64,
}

/// One-way ANOVA (scipy.stats.f_oneway) with η² = SS_between / SS_total; empty groups are
/// ignored. None if fewer than 2 non-empty groups, no residual degrees of freedom, no variance
/// within any group (every group constant: F infinite or undefined), or a value that is not finite.
pub fn one_way(groups: &[Vec<f64>]) -> Option<OneWay> {
    if groups.iter().flatten().any(|v| !v.is_finite()) || groups.iter().all(|g| all_equal(g)) {
        return None;
    }
    let (f, p) = one_way_anova(groups)?;
    let non_empty = groups.iter().filter(|g| !g.is_empty()).count();
    let n: usize = groups.iter().map(Vec::len).sum();
    let (df_between, df_within) = ((non_empty - 1) as f64, (n - non_empty) as f64);
    // SS_between / SS_within = F · df_between / df_within, hence η² from F alone.
    let eta_sq = f * df_between / (f * df_between + df_within);
    f.is_finite().then_some(OneWay { f, p, eta_sq, df_between, df_within })
}

/// Percentile bootstrap interval of (partial η² of factor A) − (partial η² of factor B) in a
/// two-way ANOVA with interaction ([`experiment::stats::two_way_anova`]: `cells[a][b]` holds the
/// values at level a of A and b of B, the same number in every cell), resampling values with
/// replacement independently within each cell (cells keep their size), `resamples` times, with
/// the generator rand_chacha::ChaCha8Rng::seed_from_u64(seed). Returns (point estimate on the
/// data, lo, hi), the bounds the (1 − level)/2 and (1 + level)/2 percentiles of the resampled
/// differences, linearly interpolated (numpy's default, as docs/results/claims.py). Deterministic:
/// the same inputs give the same bits. A resample whose ANOVA is None (every resampled cell
/// constant) is skipped, so the percentiles are over the resamples that have one. None when the
/// data's ANOVA is None, `resamples` is 0, `level` is not inside (0, 1), a value is not finite,
/// or no resample has an ANOVA.
pub fn partial_eta_difference(cells: &[Vec<Vec<f64>>], resamples: usize, seed: u64, level: f64) -> Option<(f64, f64, f64)> {
    if cells.iter().flatten().flatten().any(|v| !v.is_finite()) || !valid_level(level) {
        return None;
    }
    let difference = |cells: &[Vec<Vec<f64>>]| two_way_anova(cells).map(|t| t.a.partial_eta_sq - t.b.partial_eta_sq);
    let point = difference(cells)?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut resampled = cells.to_vec();
    let mut differences = Vec::with_capacity(resamples);
    for _ in 0..resamples {
        for (row, resampled_row) in cells.iter().zip(&mut resampled) {
            for (cell, resampled_cell) in row.iter().zip(resampled_row) {
                resample_into(cell, resampled_cell, &mut rng);
            }
        }
        differences.extend(difference(&resampled));
    }
    let (lo, hi) = percentile_interval(&mut differences, level)?;
    Some((point, lo, hi))
}

/// Seeds per cell for 80 % power of a two-sided paired t-test at α 0.05 with standardised effect
/// d = mean / sd of the differences: ⌈((z_0.975 + z_0.8) / |d|)² + 2⌉, the "+ 2" the usual
/// allowance for estimating sd (docs/results/claims.py's n_for_power). None when d == 0 or not
/// finite.
pub fn seeds_for_80pct_power(d: f64) -> Option<u64> {
    seeds_for_power(d, 0.05, 0.8)
}

/// Seeds per cell for `power` of a two-sided paired t-test at `alpha_two_sided` with standardised
/// effect d: ⌈((z_(1 − α/2) + z_power) / |d|)² + 2⌉. None when d == 0 or not finite, `alpha_two_sided`
/// or `power` is not inside (0, 1), or the count does not fit u64.
pub fn seeds_for_power(d: f64, alpha_two_sided: f64, power: f64) -> Option<u64> {
    if d == 0.0 || !d.is_finite() || !valid_level(alpha_two_sided) || !valid_level(power) {
        return None;
    }
    let normal = Normal::standard();
    let z = normal.inverse_cdf(1.0 - alpha_two_sided / 2.0) + normal.inverse_cdf(power);
    let n = ((z / d.abs()).powi(2) + 2.0).ceil();
    (n < u64::MAX as f64).then_some(n as u64)
}

/// Largest group size [`seeds_for_80pct_power_anova`] tries (as claims.py's search).
const ANOVA_POWER_MAX_N: u64 = 10_000;

/// Seeds per group for 80 % power of a one-way ANOVA over k groups at α 0.05, from η² (Cohen's
/// f² = η² / (1 − η²)): the smallest n ≥ 2 per group whose noncentral-F power, λ = f² k n,
/// reaches 0.8 — docs/results/claims.py's n_for_power_anova, with the same exact noncentral F
/// (statrs lacks it; it is summed here, see `noncentral_f_sf`), not a normal approximation.
/// η² ≥ 1 gives 2 (as claims.py). None when η² ≤ 0 or is NaN, k < 2, or no n up to 10 000
/// reaches the power (claims.py's ∞).
pub fn seeds_for_80pct_power_anova(eta_sq: f64, k: usize) -> Option<u64> {
    if eta_sq.is_nan() || eta_sq <= 0.0 || k < 2 {
        return None;
    }
    if eta_sq >= 1.0 {
        return Some(2);
    }
    let f_sq = eta_sq / (1.0 - eta_sq);
    let kf = k as f64;
    (2..=ANOVA_POWER_MAX_N).find(|&n| {
        let (df1, df2) = (kf - 1.0, kf * (n as f64 - 1.0));
        let critical = FisherSnedecor::new(df1, df2).map_or(f64::NAN, |f| f.inverse_cdf(0.95));
        noncentral_f_sf(critical, df1, df2, f_sq * kf * n as f64) >= 0.8
    })
}

/// P(F' > x) for the noncentral F with (df1, df2) degrees of freedom and noncentrality λ: the
/// Poisson(λ/2) mixture Σ_j w_j · I_{1−y}(df2/2, df1/2 + j), y = df1·x / (df1·x + df2), of
/// central tails. Summed outward from the Poisson mode, where the weights are largest, until the
/// terms (or, upward, a geometric bound on the weights left) fall below 1e-16 of the sum — the
/// way Boost (hence scipy's ncf) sums it. NaN for invalid parameters.
fn noncentral_f_sf(x: f64, df1: f64, df2: f64, lambda: f64) -> f64 {
    if !(df1 > 0.0 && df2 > 0.0 && lambda >= 0.0) || x.is_nan() {
        return f64::NAN;
    }
    if x <= 0.0 {
        return 1.0;
    }
    if x.is_infinite() {
        return 0.0;
    }
    let half = lambda / 2.0;
    // 1 − y without the cancellation of subtracting from 1.
    let y_complement = df2 / (df1 * x + df2);
    let weight = |j: f64| if j == 0.0 { (-half).exp() } else { (-half + j * half.ln() - ln_gamma(j + 1.0)).exp() };
    let term = |j: f64| weight(j) * checked_beta_reg(df2 / 2.0, df1 / 2.0 + j, y_complement).unwrap_or(f64::NAN);
    const TOLERANCE: f64 = 1e-16;
    const MAX_TERMS: u32 = 100_000;
    let mode = half.floor();
    let mut sum = 0.0;
    // Upward from the mode: the terms are at most the weights, which fall geometrically.
    let mut j = mode;
    for _ in 0..MAX_TERMS {
        let w = weight(j);
        sum += term(j);
        // Beyond the mode each weight is at most `ratio` times the one before.
        let ratio = half / (j + 1.0);
        if ratio < 1.0 && w * ratio / (1.0 - ratio) <= TOLERANCE * sum {
            break;
        }
        j += 1.0;
    }
    // Downward: both the weights and the tails I_{1−y}(df2/2, df1/2 + j) shrink as j does.
    let mut j = mode - 1.0;
    while j >= 0.0 {
        let t = term(j);
        sum += t;
        if t <= TOLERANCE * sum {
            break;
        }
        j -= 1.0;
    }
    sum.clamp(0.0, 1.0)
}

/// (P(Z ≤ z), P(Z ≥ z)) for a standard normal Z, from the regularised upper incomplete gamma
/// function, P(|Z| ≥ |z|) = Q(½, z²/2): statrs 0.19's `Normal::cdf`/`sf` go through its `erfc`,
/// which is off by up to ~1e-10 relative (0.158655253945 for 0.158655253931 at z = 1), while
/// `gamma_ur` agrees with scipy's `norm.sf` to ~1e-15.
fn normal_tails(z: f64) -> (f64, f64) {
    let outer = 0.5 * checked_gamma_ur(0.5, z * z / 2.0).unwrap_or(f64::NAN);
    if z >= 0.0 {
        (1.0 - outer, outer)
    } else {
        (outer, 1.0 - outer)
    }
}

/// The sample's summary when it has at least two values, all finite.
fn describe_finite(values: &[f64]) -> Option<Describe> {
    (values.len() >= 2 && values.iter().all(|v| v.is_finite())).then(|| Describe::of(values))
}

/// Standard error of the mean; exactly 0 for a constant sample, whose floating-point sd may not be.
fn se(d: &Describe, values: &[f64]) -> f64 {
    if all_equal(values) {
        0.0
    } else {
        d.sd / (d.count as f64).sqrt()
    }
}

/// The `q` quantile of Student's t on `df` degrees of freedom, for an interval at `level`.
fn t_quantile(q: f64, df: f64, level: f64) -> Option<f64> {
    if !valid_level(level) {
        return None;
    }
    StudentsT::new(0.0, 1.0, df).ok().map(|t| t.inverse_cdf(q))
}

/// Whether a probability-like parameter (a level, α, a power) lies strictly inside (0, 1).
pub(crate) fn valid_level(level: f64) -> bool {
    level > 0.0 && level < 1.0
}

/// Whether every value equals the first: the exact test for "no variance", which a computed sd
/// of identical decimals (0.1, 0.1, 0.1) may miss by a rounding error.
fn all_equal(values: &[f64]) -> bool {
    values.windows(2).all(|w| w[0] == w[1])
}

/// Median (mean of the two middle values for an even count); `values` non-empty and finite.
pub(crate) fn median(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let mid = v.len() / 2;
    if v.len().is_multiple_of(2) {
        (v[mid - 1] + v[mid]) / 2.0
    } else {
        v[mid]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Ten paired differences with decimals, no ties among |d|, no zeros.
    const D10: [f64; 10] = [0.83, -0.21, 1.47, 0.36, 2.05, -0.64, 0.92, 1.18, 0.07, 0.55];

    /// |a − b| ≤ tol · |b| (relative), or ≤ tol when b is 0.
    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol * b.abs().max(f64::MIN_POSITIVE) || (b == 0.0 && a.abs() <= tol)
    }

    // for alt in ["two-sided", "greater", "less"]: r = scipy.stats.ttest_1samp(D10, 0.0, alternative=alt); print(r.statistic, r.pvalue)
    #[test]
    fn paired_t_matches_scipy_ttest_1samp_for_each_alternative() {
        let want =
            [(Alternative::TwoSided, 0.029676557685497075), (Alternative::Greater, 0.014838278842748538), (Alternative::Less, 0.9851617211572514)];
        for (alternative, p) in want {
            let r = paired_t(&D10, alternative).unwrap();
            assert!(close(r.t, 2.5804119986306775, 1e-12) && r.df == 9.0 && r.n == 10, "{r:?}");
            assert!(close(r.mean, 0.658, 1e-12) && close(r.sd, 0.8063746027746658, 1e-12), "{r:?}");
            assert!(close(r.p, p, 1e-12), "{alternative:?}: {} vs {p}", r.p);
        }
    }

    #[test]
    fn paired_t_is_none_for_fewer_than_two_or_identical_differences() {
        assert!(paired_t(&[], Alternative::TwoSided).is_none());
        assert!(paired_t(&[1.0], Alternative::TwoSided).is_none());
        // Identical decimals whose computed sd is a rounding error, not 0.
        assert!(paired_t(&[0.1, 0.1, 0.1], Alternative::Greater).is_none());
        assert!(paired_t(&[1.0, f64::NAN, 2.0], Alternative::TwoSided).is_none());
    }

    // scipy.stats.t.interval(level, 9, loc=D10.mean(), scale=scipy.stats.sem(D10)) for level in (0.95, 0.90, 0.5)
    #[test]
    fn mean_interval_matches_scipy_t_interval_at_several_levels() {
        let want = [
            (0.95, 0.08115435910579138, 1.2348456408942088),
            (0.90, 0.19055979652556232, 1.1254402034744375),
            (0.50, 0.4788072304702716, 0.8371927695297284),
        ];
        for (level, lo, hi) in want {
            let (l, h) = mean_interval(&D10, level).unwrap();
            assert!(close(l, lo, 1e-12) && close(h, hi, 1e-12), "{level}: ({l}, {h})");
        }
    }

    #[test]
    fn mean_interval_is_a_point_without_spread_and_none_when_undefined() {
        assert_eq!(mean_interval(&[0.1, 0.1, 0.1], 0.95), Some((Describe::of(&[0.1, 0.1, 0.1]).mean, Describe::of(&[0.1, 0.1, 0.1]).mean)));
        assert!(mean_interval(&[1.0], 0.95).is_none());
        assert!(mean_interval(&D10, 1.0).is_none() && mean_interval(&D10, 0.0).is_none() && mean_interval(&D10, f64::NAN).is_none());
    }

    // statsmodels.stats.weightstats.ttost_paired(D10, np.zeros(10), -m, m)[0] for m in (1.0, 1.5, 0.5)
    #[test]
    fn tost_paired_matches_statsmodels_ttost_paired() {
        let want = [(1.0, 0.10636076450616232), (1.5, 0.0046003589111642375), (0.5, 0.7245625913775628)];
        for (margin, p) in want {
            let r = tost_paired(&D10, margin).unwrap();
            assert!(close(r.p, p, 1e-12), "margin {margin}: {} vs {p}", r.p);
            assert_eq!(r.interval_90, mean_interval(&D10, 0.90).unwrap());
            // Duality: equivalent at α 0.05 exactly when the 90 % interval lies inside the margins.
            let inside = -margin < r.interval_90.0 && r.interval_90.1 < margin;
            assert_eq!(r.p < 0.05, inside, "margin {margin}: {r:?}");
        }
    }

    #[test]
    fn tost_without_spread_is_decided_by_the_mean_alone() {
        let r = tost_paired(&[0.2, 0.2, 0.2], 0.5).unwrap();
        assert_eq!(r.p, 0.0);
        assert_eq!(r.interval_90.0, r.interval_90.1);
        assert_eq!(tost_paired(&[0.7, 0.7], 0.5).unwrap().p, 1.0);
        assert!(tost_paired(&D10, 0.0).is_none() && tost_paired(&D10, -1.0).is_none() && tost_paired(&[1.0], 1.0).is_none());
    }

    /// scipy.stats.wilcoxon(d, alternative=alt) → (statistic, pvalue) for the three alternatives.
    fn assert_wilcoxon(d: &[f64], want: [(Alternative, f64, f64); 3], tol: f64) {
        for (alternative, statistic, p) in want {
            let r = wilcoxon_signed_rank(d, alternative).unwrap();
            assert_eq!(r.statistic, statistic, "{alternative:?}: {r:?}");
            assert!(close(r.p, p, tol), "{alternative:?}: {} vs {p}", r.p);
        }
    }

    // [scipy.stats.wilcoxon(D10, alternative=alt) for alt in ("two-sided", "greater", "less")]; np.median(D10)
    #[test]
    fn wilcoxon_without_ties_or_zeros_uses_the_exact_distribution_as_scipy() {
        let want = [(Alternative::TwoSided, 7.0, 0.037109375), (Alternative::Greater, 48.0, 0.0185546875), (Alternative::Less, 48.0, 0.986328125)];
        assert_wilcoxon(&D10, want, 1e-12);
        let r = wilcoxon_signed_rank(&D10, Alternative::TwoSided).unwrap();
        assert_eq!((r.n_nonzero, r.median), (10, 0.69));
    }

    // tz = [0.5, -0.5, 1.25, 0.0, 2.0, 1.25, -0.75, 0.5, 3.0, 1.0]; scipy.stats.wilcoxon(tz, alternative=alt) (method "auto" →
    // PermutationMethod(): all 2¹⁰ sign flips, since 2¹⁰ ≤ 9 999); np.median(tz)
    #[test]
    fn wilcoxon_with_ties_and_a_zero_in_at_most_13_enumerates_sign_flips_as_scipy() {
        let tz = [0.5, -0.5, 1.25, 0.0, 2.0, 1.25, -0.75, 0.5, 3.0, 1.0];
        let want = [(Alternative::TwoSided, 6.0, 0.05078125), (Alternative::Greater, 39.0, 0.025390625), (Alternative::Less, 39.0, 0.982421875)];
        assert_wilcoxon(&tz, want, 1e-12);
        let r = wilcoxon_signed_rank(&tz, Alternative::Less).unwrap();
        assert_eq!((r.n_nonzero, r.median), (9, 0.75));
    }

    // t20 = [((i*7) % 11 - 3) * 0.5 for i in range(20)] (two zeros, ties); scipy.stats.wilcoxon(t20, alternative=alt)
    #[test]
    fn wilcoxon_with_ties_above_13_uses_the_tie_corrected_normal_approximation() {
        let t20: Vec<f64> = (0..20).map(|i| ((i * 7 % 11) as f64 - 3.0) * 0.5).collect();
        let want = [
            (Alternative::TwoSided, 34.0, 0.024445369306417008),
            (Alternative::Greater, 137.0, 0.012222684653208504),
            (Alternative::Less, 137.0, 0.9877773153467915),
        ];
        assert_wilcoxon(&t20, want, 1e-12);
        assert_eq!(wilcoxon_signed_rank(&t20, Alternative::TwoSided).unwrap().median, 1.0);
    }

    // z20 = [0.0] + [i*0.37 - 2.1 for i in range(1, 20)] (one zero, no ties); scipy.stats.wilcoxon(z20, alternative=alt)
    #[test]
    fn wilcoxon_with_a_single_zero_above_13_is_normal_not_exact_as_scipy() {
        let z20: Vec<f64> = (0..20).map(|i| if i == 0 { 0.0 } else { i as f64 * 0.37 - 2.1 }).collect();
        let want = [
            (Alternative::TwoSided, 30.0, 0.008903385115881386),
            (Alternative::Greater, 160.0, 0.004451692557940693),
            (Alternative::Less, 160.0, 0.9955483074420594),
        ];
        assert_wilcoxon(&z20, want, 1e-12);
    }

    // n60 = [((i*37) % 23 - 9) * 0.25 for i in range(60)] (two zeros, 45 tied |d|); scipy.stats.wilcoxon(n60, alternative=alt); np.median(n60)
    #[test]
    fn wilcoxon_of_60_with_ties_and_zeros_matches_scipys_normal_approximation() {
        let n60: Vec<f64> = (0..60).map(|i| ((i * 37 % 23) as f64 - 9.0) * 0.25).collect();
        let want = [
            (Alternative::TwoSided, 595.0, 0.04353205576279501),
            (Alternative::Greater, 1116.0, 0.021766027881397504),
            (Alternative::Less, 1116.0, 0.9782339721186025),
        ];
        assert_wilcoxon(&n60, want, 1e-12);
        let r = wilcoxon_signed_rank(&n60, Alternative::TwoSided).unwrap();
        assert_eq!((r.n_nonzero, r.median), (58, 0.5));
    }

    // u(n) = [i*0.37 - 7.3 for i in range(n)] (no ties, no zeros); scipy.stats.wilcoxon(u(50) or u(51), alternative=alt)
    #[test]
    fn wilcoxon_is_exact_up_to_50_differences_and_normal_above() {
        let u = |n: usize| -> Vec<f64> { (0..n).map(|i| i as f64 * 0.37 - 7.3).collect() };
        let exact = [
            (Alternative::TwoSided, 420.0, 0.03539143616493412),
            (Alternative::Greater, 855.0, 0.01769571808246706),
            (Alternative::Less, 855.0, 0.9827345940147927),
        ];
        assert_wilcoxon(&u(50), exact, 1e-12);
        let normal = [
            (Alternative::TwoSided, 420.0, 0.022741330882136368),
            (Alternative::Greater, 906.0, 0.011370665441068184),
            (Alternative::Less, 906.0, 0.9886293345589319),
        ];
        assert_wilcoxon(&u(51), normal, 1e-12);
    }

    #[test]
    fn wilcoxon_is_none_for_empty_all_zero_or_non_finite_differences() {
        assert!(wilcoxon_signed_rank(&[], Alternative::TwoSided).is_none());
        assert!(wilcoxon_signed_rank(&[0.0, 0.0, -0.0], Alternative::Greater).is_none());
        assert!(wilcoxon_signed_rank(&[1.0, f64::INFINITY], Alternative::Less).is_none());
        // One nonzero difference is a test (scipy: p = 1 two-sided, ½ one-sided).
        assert_eq!(wilcoxon_signed_rank(&[0.0, 2.0], Alternative::TwoSided).map(|r| r.p), Some(1.0));
        assert_eq!(wilcoxon_signed_rank(&[0.0, 2.0], Alternative::Greater).map(|r| r.p), Some(0.5));
    }

    // g = [[2.31, 3.05, 2.88, 1.97, 2.64], [3.42, 2.95, 3.81, 3.17], [2.12, 2.48, 1.86, 2.73, 2.25, 2.01]]; scipy.stats.f_oneway(*g);
    // η² = Σ n_i (mean_i − grand)² / Σ (x − grand)² in numpy
    #[test]
    fn one_way_matches_scipy_f_oneway_and_eta_squared() {
        let g = vec![vec![2.31, 3.05, 2.88, 1.97, 2.64], vec![3.42, 2.95, 3.81, 3.17], vec![2.12, 2.48, 1.86, 2.73, 2.25, 2.01]];
        let r = one_way(&g).unwrap();
        assert!(close(r.f, 10.457231463488577, 1e-12) && close(r.p, 0.002348371700996577, 1e-12), "{r:?}");
        assert!(close(r.eta_sq, 0.6354186295968804, 1e-12) && r.df_between == 2.0 && r.df_within == 12.0, "{r:?}");
        // An empty group is no group.
        let mut with_empty = g.clone();
        with_empty.push(vec![]);
        assert_eq!(one_way(&with_empty), Some(r));
    }

    #[test]
    fn one_way_is_none_without_two_groups_or_within_variance() {
        assert!(one_way(&[vec![1.0, 2.0, 3.0]]).is_none());
        assert!(one_way(&[vec![1.0, 2.0], vec![]]).is_none());
        assert!(one_way(&[vec![0.1, 0.1], vec![0.3, 0.3]]).is_none());
        assert!(one_way(&[vec![1.0], vec![2.0]]).is_none());
        assert!(one_way(&[vec![1.0, f64::NAN], vec![2.0, 3.0]]).is_none());
    }

    /// 2 × 3 cells of 4 values, A clearly stronger than B.
    fn two_by_three() -> Vec<Vec<Vec<f64>>> {
        vec![
            vec![vec![0.61, 0.72, 0.55, 0.68], vec![0.74, 0.81, 0.69, 0.77], vec![0.58, 0.66, 0.71, 0.63]],
            vec![vec![0.42, 0.51, 0.47, 0.39], vec![0.56, 0.49, 0.62, 0.53], vec![0.45, 0.38, 0.52, 0.44]],
        ]
    }

    // Point: statsmodels anova_lm(ols("y ~ C(a) * C(b)"), typ=2), partial η² = SS / (SS + SS_resid): 0.7934483197016577 − 0.4971456083637099.
    // Interval: claims.py's bootstrap (np.random.default_rng(1), 20 000 resamples, indices within each cell, np.percentile) → [2.5, 97.5] %
    // = 0.08052634, 0.47995962; [5, 95] % = 0.10406958, 0.43862037. Different generators: the bounds agree to bootstrap noise,
    // about 0.01 with 2 000 resamples here, so within 0.03.
    #[test]
    fn partial_eta_difference_matches_statsmodels_and_a_numpy_bootstrap() {
        let cells = two_by_three();
        let (point, lo, hi) = partial_eta_difference(&cells, 2000, 7, 0.95).unwrap();
        assert!(close(point, 0.29630271133794783, 1e-12), "{point}");
        assert!((lo - 0.08052634).abs() < 0.03 && (hi - 0.47995962).abs() < 0.03, "({lo}, {hi})");
        let (_, lo90, hi90) = partial_eta_difference(&cells, 2000, 7, 0.90).unwrap();
        assert!((lo90 - 0.10406958).abs() < 0.03 && (hi90 - 0.43862037).abs() < 0.03, "({lo90}, {hi90})");
        assert!(lo < lo90 && lo90 < point && point < hi90 && hi90 < hi);
    }

    #[test]
    fn partial_eta_difference_is_deterministic_per_seed() {
        let cells = two_by_three();
        let a = partial_eta_difference(&cells, 500, 42, 0.95).unwrap();
        let b = partial_eta_difference(&cells, 500, 42, 0.95).unwrap();
        assert_eq!((a.0.to_bits(), a.1.to_bits(), a.2.to_bits()), (b.0.to_bits(), b.1.to_bits(), b.2.to_bits()));
        let c = partial_eta_difference(&cells, 500, 43, 0.95).unwrap();
        assert_eq!(a.0, c.0);
        assert_ne!((a.1, a.2), (c.1, c.2));
    }

    #[test]
    fn partial_eta_difference_skips_resamples_without_an_anova_and_refuses_degenerate_input() {
        // One varying value in each 2-value cell: a resample draws it twice or not at all about half the time, and
        // only a resample whose every cell is constant has no ANOVA; the rest still give an interval.
        let cells = vec![vec![vec![1.0, 1.5], vec![2.0, 2.0]], vec![vec![3.0, 3.0], vec![4.0, 4.25]]];
        let (point, lo, hi) = partial_eta_difference(&cells, 400, 1, 0.95).unwrap();
        assert!(lo <= point && point <= hi && lo.is_finite() && hi.is_finite());
        let constant = vec![vec![vec![1.0, 1.0], vec![2.0, 2.0]], vec![vec![3.0, 3.0], vec![4.0, 4.0]]];
        assert!(partial_eta_difference(&constant, 100, 1, 0.95).is_none());
        assert!(partial_eta_difference(&two_by_three(), 0, 1, 0.95).is_none());
        assert!(partial_eta_difference(&two_by_three(), 100, 1, 1.5).is_none());
    }

    // import claims (docs/results/claims.py); [claims.n_for_power(d) for d in (0.3, 0.5, -0.5, 0.8, 1.0, 1.2, 2.0, 0.1234)]
    #[test]
    fn seeds_for_power_matches_claims_py_n_for_power() {
        let want = [(0.3, 90), (0.5, 34), (-0.5, 34), (0.8, 15), (1.0, 10), (1.2, 8), (2.0, 4), (0.1234, 518)];
        for (d, n) in want {
            assert_eq!(seeds_for_80pct_power(d), Some(n), "d = {d}");
            assert_eq!(seeds_for_power(d, 0.05, 0.8), Some(n), "d = {d}");
        }
        assert!(seeds_for_80pct_power(0.0).is_none() && seeds_for_80pct_power(f64::INFINITY).is_none() && seeds_for_80pct_power(f64::NAN).is_none());
        assert!(seeds_for_power(0.5, 0.0, 0.8).is_none() && seeds_for_power(0.5, 0.05, 1.0).is_none());
        // A stricter test needs more seeds: ((z_0.995 + z_0.9) / 0.5)² + 2 = 61.5 → 62.
        assert_eq!(seeds_for_power(0.5, 0.01, 0.9), Some(62));
    }

    // [claims.n_for_power_anova(eta2, k) for (eta2, k) in ((0.01, 5), (0.06, 5), (0.14, 5), (0.3, 5), (0.06, 3), (0.2, 2), (0.5, 4),
    // (0.0001, 5), (0.99, 5))] → 238, 39, 16, 7, 52, 17, 4, inf, 2
    #[test]
    fn seeds_for_80pct_power_anova_matches_claims_py_n_for_power_anova() {
        let want = [(0.01, 5, 238), (0.06, 5, 39), (0.14, 5, 16), (0.3, 5, 7), (0.06, 3, 52), (0.2, 2, 17), (0.5, 4, 4), (0.99, 5, 2)];
        for (eta_sq, k, n) in want {
            assert_eq!(seeds_for_80pct_power_anova(eta_sq, k), Some(n), "η² {eta_sq}, k {k}");
        }
        assert_eq!(seeds_for_80pct_power_anova(0.0001, 5), None, "claims.py: inf (more than 10 000)");
        assert_eq!(seeds_for_80pct_power_anova(1.0, 5), Some(2));
        assert!(seeds_for_80pct_power_anova(0.0, 5).is_none() && seeds_for_80pct_power_anova(f64::NAN, 5).is_none());
        assert!(seeds_for_80pct_power_anova(0.2, 1).is_none());
    }

    // scipy.stats.ncf.sf(x, df1, df2, nc) for the rows below. (scipy gives −0.81 for nc = 0 exactly, a bug; the central F is checked
    // against scipy.stats.f.sf(2.0, 1, 10) = 0.18766987086960307 instead.)
    #[test]
    fn noncentral_f_tail_matches_scipy_ncf() {
        let want = [
            (2.5, 4.0, 20.0, 3.0, 0.26127898982538283),
            (1.2, 2.0, 9.0, 0.5, 0.42269764034832713),
            (3.1, 4.0, 45.0, 40.0, 0.9982779858949962),
            (0.3, 4.0, 20.0, 1.0, 0.9152544474356646),
            (40.0, 3.0, 30.0, 400.0, 0.9999997913340791),
            (150.0, 3.0, 30.0, 400.0, 0.37331358880310384),
            (1.5, 4.0, 5.0, 1e-3, 0.3293392724033142),
            (2.0, 1.0, 10.0, 0.0, 0.18766987086960307),
        ];
        for (x, df1, df2, lambda, sf) in want {
            let got = noncentral_f_sf(x, df1, df2, lambda);
            assert!(close(got, sf, 1e-12), "ncf.sf({x}, {df1}, {df2}, {lambda}) = {sf}, got {got}");
        }
        assert_eq!(noncentral_f_sf(0.0, 2.0, 5.0, 1.0), 1.0);
        assert!(noncentral_f_sf(1.0, 0.0, 5.0, 1.0).is_nan());
    }
}
