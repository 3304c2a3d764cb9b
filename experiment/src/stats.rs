//! Small descriptive statistics over trials: mean, sample standard deviation, 95% confidence
//! interval of the mean by Student's t.

use serde::{Deserialize, Serialize};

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

/// The 0.975 quantile of Student's t with `df` degrees of freedom.
pub fn t_975(df: u64) -> f64 {
    const TABLE: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160, 2.145, 2.131,
        2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042,
    ];
    match df {
        0 => f64::NAN,
        1..=30 => TABLE[df as usize - 1],
        // Cornish–Fisher expansion about the normal quantile; within 1e-3 of exact for df > 30.
        _ => {
            let z: f64 = 1.959_964;
            let d = df as f64;
            z + (z.powi(3) + z) / (4.0 * d) + (5.0 * z.powi(5) + 16.0 * z.powi(3) + 3.0 * z) / (96.0 * d * d)
        }
    }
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
        assert!((a.ci95 - 3.182 * 7f64.sqrt() / 2.0).abs() < 1e-9);
    }

    #[test]
    fn t_quantile_is_continuous_past_the_table() {
        assert!((t_975(31) - 2.040).abs() < 2e-3);
        assert!((t_975(60) - 2.000).abs() < 2e-3);
        assert!((t_975(1000) - 1.962).abs() < 2e-3);
    }

    #[test]
    fn quartiles_of_five() {
        assert_eq!(quartiles(&[5.0, 1.0, 3.0, 2.0, 4.0]), Some([1.0, 2.0, 3.0, 4.0, 5.0]));
    }
}
