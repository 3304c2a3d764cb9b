//! Statistics over trials: mean, sample standard deviation, 95% confidence interval of the mean
//! by Student's t; one-way and two-way ANOVA; paired t-tests with Holm's correction. The
//! distributions (Student's t, Fisher's F) are statrs's.

use serde::{Deserialize, Serialize};
use statrs::distribution::{ContinuousCDF, FisherSnedecor, StudentsT};

/// Summary of a sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct Describe {
    pub count: u64,
    pub mean: f64,
    /// Sample standard deviation (n − 1); 0 for fewer than two values.
    pub sd: f64,
    /// Half-width of the 95% confidence interval of the mean; 0 for fewer than two values.
    pub ci95: f64,
}

impl Describe {
    /// From count, sum and sum of squares (what incremental aggregation keeps).
    pub fn from_sums(count: u64, sum: f64, sum_sq: f64) -> Self {
        if count == 0 {
            return Describe::default();
        }
        let n = count as f64;
        let mean = sum / n;
        if count < 2 {
            return Describe { count, mean, sd: 0.0, ci95: 0.0 };
        }
        let var = ((sum_sq - sum * sum / n) / (n - 1.0)).max(0.0);
        let sd = var.sqrt();
        Describe { count, mean, sd, ci95: t_975(count - 1) * sd / n.sqrt() }
    }

    pub fn of(values: &[f64]) -> Self {
        if values.is_empty() {
            return Describe::default();
        }
        // Two passes for accuracy when the whole sample is at hand.
        let n = values.len() as f64;
        let mean = values.iter().sum::<f64>() / n;
        if values.len() < 2 {
            return Describe { count: 1, mean, sd: 0.0, ci95: 0.0 };
        }
        let var = values.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (n - 1.0);
        let sd = var.sqrt();
        let count = values.len() as u64;
        Describe { count, mean, sd, ci95: t_975(count - 1) * sd / n.sqrt() }
    }
}

/// The 0.975 quantile of Student's t with `df` degrees of freedom (NaN for df = 0).
pub fn t_975(df: u64) -> f64 {
    match StudentsT::new(0.0, 1.0, df as f64) {
        Ok(t) if df > 0 => t.inverse_cdf(0.975),
        _ => f64::NAN,
    }
}

/// P(F > f) for Fisher's F with (df1, df2) degrees of freedom.
pub fn f_sf(f: f64, df1: f64, df2: f64) -> f64 {
    if f.is_infinite() {
        return 0.0;
    }
    FisherSnedecor::new(df1, df2).map_or(f64::NAN, |d| d.sf(f)).clamp(0.0, 1.0)
}

/// One-way ANOVA: (F, p). None with fewer than two non-empty groups, no residual degrees of
/// freedom, or no variance at all.
pub fn one_way_anova(groups: &[Vec<f64>]) -> Option<(f64, f64)> {
    let groups: Vec<&Vec<f64>> = groups.iter().filter(|g| !g.is_empty()).collect();
    let k = groups.len();
    let n: usize = groups.iter().map(|g| g.len()).sum();
    if k < 2 || n <= k {
        return None;
    }
    let grand = groups.iter().flat_map(|g| g.iter()).sum::<f64>() / n as f64;
    let (mut ss_between, mut ss_within) = (0.0, 0.0);
    for g in &groups {
        let m = g.iter().sum::<f64>() / g.len() as f64;
        ss_between += g.len() as f64 * (m - grand) * (m - grand);
        ss_within += g.iter().map(|x| (x - m) * (x - m)).sum::<f64>();
    }
    let (df1, df2) = ((k - 1) as f64, (n - k) as f64);
    if ss_within <= 0.0 {
        return if ss_between > 0.0 { Some((f64::INFINITY, 0.0)) } else { None };
    }
    let f = (ss_between / df1) / (ss_within / df2);
    Some((f, f_sf(f, df1, df2)))
}

/// One effect of a two-way ANOVA.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Effect {
    pub df: f64,
    pub ss: f64,
    pub f: f64,
    pub p: f64,
    /// SS_effect / (SS_effect + SS_error).
    pub partial_eta_sq: f64,
}

/// A two-way ANOVA with interaction: rows factor A, columns factor B.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TwoWay {
    pub a: Effect,
    pub b: Effect,
    pub interaction: Effect,
    pub df_error: f64,
    pub ss_error: f64,
}

/// Two-way ANOVA with interaction for a balanced design: `cells[i][j]` holds the n observations
/// at level i of A and level j of B (the same n ≥ 2 in every cell; at least 2 levels of each).
/// None when the design is not balanced or has no residual variance.
pub fn two_way_anova(cells: &[Vec<Vec<f64>>]) -> Option<TwoWay> {
    let a = cells.len();
    let b = cells.first()?.len();
    let n = cells.first()?.first()?.len();
    if a < 2 || b < 2 || n < 2 || cells.iter().any(|row| row.len() != b || row.iter().any(|c| c.len() != n)) {
        return None;
    }
    let mean = |xs: &[f64]| xs.iter().sum::<f64>() / xs.len() as f64;
    let cell_mean: Vec<Vec<f64>> = cells.iter().map(|row| row.iter().map(|c| mean(c)).collect()).collect();
    let grand = cell_mean.iter().flatten().sum::<f64>() / (a * b) as f64;
    let row_mean: Vec<f64> = cell_mean.iter().map(|r| mean(r)).collect();
    let col_mean: Vec<f64> = (0..b).map(|j| cell_mean.iter().map(|r| r[j]).sum::<f64>() / a as f64).collect();
    let nf = n as f64;
    let ss_a = nf * b as f64 * row_mean.iter().map(|m| (m - grand).powi(2)).sum::<f64>();
    let ss_b = nf * a as f64 * col_mean.iter().map(|m| (m - grand).powi(2)).sum::<f64>();
    let mut ss_ab = 0.0;
    let mut ss_e = 0.0;
    for i in 0..a {
        for j in 0..b {
            ss_ab += nf * (cell_mean[i][j] - row_mean[i] - col_mean[j] + grand).powi(2);
            ss_e += cells[i][j].iter().map(|x| (x - cell_mean[i][j]).powi(2)).sum::<f64>();
        }
    }
    let df_e = (a * b * (n - 1)) as f64;
    if ss_e <= 0.0 {
        return None;
    }
    let effect = |ss: f64, df: f64| {
        let f = (ss / df) / (ss_e / df_e);
        Effect { df, ss, f, p: f_sf(f, df, df_e), partial_eta_sq: ss / (ss + ss_e) }
    };
    Some(TwoWay {
        a: effect(ss_a, (a - 1) as f64),
        b: effect(ss_b, (b - 1) as f64),
        interaction: effect(ss_ab, ((a - 1) * (b - 1)) as f64),
        df_error: df_e,
        ss_error: ss_e,
    })
}

/// Two-sided p of a paired t-test on the differences (None for fewer than two, or no variance).
pub fn paired_t_p(diffs: &[f64]) -> Option<f64> {
    let d = Describe::of(diffs);
    if d.count < 2 || d.sd <= 0.0 {
        return None;
    }
    let t = d.mean / (d.sd / (d.count as f64).sqrt());
    let dist = StudentsT::new(0.0, 1.0, (d.count - 1) as f64).ok()?;
    Some((2.0 * dist.sf(t.abs())).clamp(0.0, 1.0))
}

/// Holm's step-down adjustment of a family of p values (same order as given; None stays None
/// and does not count toward the family's size).
pub fn holm(p: &[Option<f64>]) -> Vec<Option<f64>> {
    let mut order: Vec<usize> = (0..p.len()).filter(|&i| p[i].is_some()).collect();
    order.sort_by(|&i, &j| p[i].unwrap().total_cmp(&p[j].unwrap()));
    let m = order.len();
    let mut out = vec![None; p.len()];
    let mut running = 0.0f64;
    for (rank, &i) in order.iter().enumerate() {
        running = running.max(((m - rank) as f64 * p[i].unwrap()).min(1.0));
        out[i] = Some(running);
    }
    out
}

/// Median and quartiles by linear interpolation (for boxplots). `values` need not be sorted.
pub fn quartiles(values: &[f64]) -> Option<[f64; 5]> {
    if values.is_empty() {
        return None;
    }
    let mut v = values.to_vec();
    v.sort_by(|a, b| a.total_cmp(b));
    let q = |p: f64| {
        let pos = p * (v.len() - 1) as f64;
        let lo = pos.floor() as usize;
        let hi = pos.ceil() as usize;
        v[lo] + (v[hi] - v[lo]) * (pos - lo as f64)
    };
    Some([v[0], q(0.25), q(0.5), q(0.75), v[v.len() - 1]])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sums_and_direct_agree() {
        let xs = [1.0, 2.0, 4.0, 7.0];
        let a = Describe::of(&xs);
        let b = Describe::from_sums(4, xs.iter().sum(), xs.iter().map(|x| x * x).sum());
        assert!((a.mean - 3.5).abs() < 1e-12 && (a.sd - b.sd).abs() < 1e-12);
        // sd = sqrt(((1-3.5)^2+(2-3.5)^2+(4-3.5)^2+(7-3.5)^2)/3) = sqrt(7)
        assert!((a.sd - 7f64.sqrt()).abs() < 1e-12);
        // t(0.975, 3) = 3.182446 (published tables give 3.182).
        assert!((a.ci95 - 3.182_446 * 7f64.sqrt() / 2.0).abs() < 1e-5);
    }

    #[test]
    fn t_quantile_matches_published_values() {
        // scipy.stats.t.ppf(0.975, df) for df = 1, 30, 60, 1000.
        assert!((t_975(1) - 12.706_205).abs() < 1e-5);
        assert!((t_975(30) - 2.042_272).abs() < 1e-5);
        assert!((t_975(60) - 2.000_298).abs() < 1e-5);
        assert!((t_975(1000) - 1.962_339).abs() < 1e-5);
        assert!(t_975(0).is_nan());
    }

    #[test]
    fn one_way_anova_matches_a_hand_computed_example() {
        // Groups {1,2,3} and {4,5,6}: SS_between = 13.5 (df 1), SS_within = 4 (df 4), F = 13.5,
        // p = P(F(1,4) > 13.5) = 0.02131 (the t-test with t = 3.674 on 4 df).
        let (f, p) = one_way_anova(&[vec![1.0, 2.0, 3.0], vec![4.0, 5.0, 6.0]]).unwrap();
        assert!((f - 13.5).abs() < 1e-12);
        assert!((p - 0.021312).abs() < 1e-5, "{p}");
        assert!(one_way_anova(&[vec![1.0, 2.0]]).is_none());
    }

    /// A 3 × 2 design with 3 observations per cell. Reference: statsmodels 0.14
    /// `anova_lm(ols("y ~ C(a) * C(b)"), typ=2)` (Type II = Type I = Type III when balanced),
    /// computed independently of this code; also checked by hand for the sums of squares.
    #[test]
    fn two_way_anova_matches_an_independent_reference() {
        let cells = vec![
            vec![vec![4.0, 5.0, 6.0], vec![6.0, 7.0, 8.0]],
            vec![vec![5.0, 6.0, 7.0], vec![9.0, 10.0, 11.0]],
            vec![vec![2.0, 3.0, 7.0], vec![4.0, 4.0, 7.0]],
        ];
        let r = two_way_anova(&cells).unwrap();
        let close = |a: f64, b: f64, tol: f64| (a - b).abs() < tol;
        // Cell means 5, 7 | 6, 10 | 4, 5; row means 6, 8, 4.5; grand 6.1667; SS_A = 6·6.1667 = 37;
        // SS_error = 2+2 + 2+2 + 14+6 = 28 (df 12).
        assert!(close(r.ss_error, 28.0, 1e-9) && r.df_error == 12.0, "{r:?}");
        assert!(close(r.a.ss, 37.0, 1e-9) && r.a.df == 2.0, "{r:?}");
        assert!(close(r.b.ss, 24.5, 1e-9) && r.b.df == 1.0, "{r:?}");
        assert!(close(r.interaction.ss, 7.0, 1e-9) && r.interaction.df == 2.0, "{r:?}");
        assert!(close(r.a.f, 7.928571429, 1e-6) && close(r.b.f, 10.5, 1e-9) && close(r.interaction.f, 1.5, 1e-9));
        assert!(close(r.a.p, REF_P_A, 1e-6) && close(r.b.p, REF_P_B, 1e-6) && close(r.interaction.p, REF_P_AB, 1e-6), "{r:?}");
        assert!(close(r.a.partial_eta_sq, 37.0 / 65.0, 1e-12));
        // Unbalanced designs are refused rather than answered wrongly.
        let mut unbalanced = cells.clone();
        unbalanced[0][0].pop();
        assert!(two_way_anova(&unbalanced).is_none());
    }
    // scipy 1.x `f.sf(F, df, 12)` of the F values above, as statsmodels prints them.
    const REF_P_A: f64 = 0.006_389_517;
    const REF_P_B: f64 = 0.007_081_772;
    const REF_P_AB: f64 = 0.262_144;

    #[test]
    fn holm_adjusts_step_down_and_keeps_order() {
        // p = 0.01, 0.04, 0.03 (m = 3): sorted 0.01·3 = 0.03, 0.03·2 = 0.06, max(0.06, 0.04·1) = 0.06.
        let adj = holm(&[Some(0.01), Some(0.04), None, Some(0.03)]);
        let want = [Some(0.03), Some(0.06), None, Some(0.06)];
        for (a, w) in adj.iter().zip(want) {
            assert_eq!(a.map(|x| (x * 1e9).round()), w.map(|x: f64| (x * 1e9).round()));
        }
    }

    #[test]
    fn paired_t_matches_a_hand_computed_example() {
        // d = 1, 2, 3, 4: mean 2.5, sd 1.291, t = 3.873 on 3 df, two-sided p = 0.03047.
        let p = paired_t_p(&[1.0, 2.0, 3.0, 4.0]).unwrap();
        assert!((p - 0.030466).abs() < 1e-5, "{p}");
        assert!(paired_t_p(&[1.0]).is_none() && paired_t_p(&[2.0, 2.0]).is_none());
    }

    #[test]
    fn quartiles_of_five() {
        assert_eq!(quartiles(&[5.0, 1.0, 3.0, 2.0, 4.0]), Some([1.0, 2.0, 3.0, 4.0, 5.0]));
    }
}
