//! Group-sequential designs: the two-sided z boundaries at which a registered hypothesis is decided
//! at its looks (say after 10, 20, 30 and 40 seeds per cell), α being spent over information by a
//! Lan–DeMets spending function ([`Spending`]), and the conversions the coordinator needs around them
//! ([`nominal_p`], [`z_of_p`], [`conditional_power`]).
//!
//! [`boundaries`] is the recursive numerical integration of Armitage, McPherson and Rowe (1969), the
//! method of gsDesign and ldbounds: the sub-density of the score W(t) = Z(t)·√t on the paths still
//! running is carried from look to look on a Simpson grid by convolving it with the N(0, Δt)
//! increment, and each c_k is the root, by bisection, of that look's exit probability.
//!
//! Checked against gsDesign's sfLDOF table for four equal looks at two-sided α = 0.05 (4.333, 2.963,
//! 2.359, 2.014); against an independent computation in scipy (crossing probabilities from
//! `multivariate_normal.cdf` with corr(Z_j, Z_k) = √(t_j/t_k), roots by brentq) for both spending
//! functions at [0.25, 0.5, 0.75, 1] and [0.3, 0.55, 1], agreeing within 1e-4 in z; and against a
//! 200,000-path Monte Carlo of the correlated statistics (the tests below).

use std::f64::consts::{E, PI, SQRT_2};
use std::fmt;

use statrs::function::erf::{erfc, erfc_inv};

pub use experiment::hypothesis::Spending;

/// α spent by information fraction `t` for a symmetric two-sided test of level `alpha`.
///
/// O'Brien–Fleming type (Lan–DeMets 1983) in the gsDesign/ldbounds convention: each side spends
/// α/2 by sfLDOF, 2 − 2Φ(z_{1−α/4}/√t), so both together spend 4 − 4Φ(z_{1−α/4}/√t). This is what
/// reproduces the published boundaries (4.333, 2.963, 2.359, 2.014 for four equal looks at 0.05);
/// putting the two-sided α straight into 2 − 2Φ(z_{1−α/2}/√t) is also a spending function, but a
/// different one that spends more early (3.920, 2.774, 2.298, 2.043).
/// Pocock type: α ln(1 + (e − 1) t).
///
/// `t` is clamped to [0, 1]; spent(0) = 0 and spent(1) = `alpha` exactly. NaN if `alpha` is outside
/// (0, 1) or `t` is NaN ([`boundaries`] validates both before it gets here).
pub fn spent(spending: Spending, alpha: f64, t: f64) -> f64 {
    if !(alpha > 0.0 && alpha < 1.0) || t.is_nan() {
        return f64::NAN;
    }
    match t.clamp(0.0, 1.0) {
        0.0 => 0.0,
        1.0 => alpha,
        t => match spending {
            Spending::OBrienFleming => 4.0 * upper_tail(z_of_p(alpha / 4.0) / t.sqrt()),
            Spending::Pocock => alpha * (1.0 + (E - 1.0) * t).ln(),
        },
    }
}

/// Why a design was refused by [`boundaries`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DesignError {
    /// α must lie strictly between 0 and 1.
    AlphaOutOfRange(f64),
    /// A design needs at least one look.
    NoLooks,
    /// Every information fraction must lie in (0, 1]; `index` is the look's position.
    FractionOutOfRange { index: usize, value: f64 },
    /// Information must strictly increase from look to look; `index` is the first look that does not.
    NotIncreasing { index: usize },
}

impl fmt::Display for DesignError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DesignError::AlphaOutOfRange(alpha) => write!(f, "alpha {alpha} is not in (0, 1)"),
            DesignError::NoLooks => f.write_str("a group-sequential design needs at least one look"),
            DesignError::FractionOutOfRange { index, value } => write!(f, "information fraction {value} at look {index} is not in (0, 1]"),
            DesignError::NotIncreasing { index } => write!(f, "information at look {index} does not exceed that of the look before"),
        }
    }
}

impl std::error::Error for DesignError {}

/// The largest boundary returned: a look whose share of α is too small to need more (such as an
/// O'Brien–Fleming look at t ≈ 0, whose share underflows) gets 8, and spends the ~1e-15 that 8 does.
const MAX_BOUNDARY: f64 = 8.0;
/// Grid spacing as a fraction of the narrower of the increments' standard deviations into and out of
/// a look; at 16 the boundaries agree with a 64-per-sd grid to better than 1e-6.
const POINTS_PER_SD: f64 = 16.0;
/// Cap on a look's grid, so that a tiny increment cannot ask for millions of points; it binds only for
/// increments below ~1e-5 of the information, where accuracy then degrades.
const MAX_GRID_INTERVALS: usize = 1 << 17;
/// The N(0, Δt) kernel is summed over ±10 sd, beyond which φ < 1e-21.
const KERNEL_REACH_SD: f64 = 10.0;

/// Two-sided z boundaries c_1..c_K for looks at strictly increasing information fractions `information`
/// (each in (0, 1], the last usually 1; looks need not be equally spaced), such that under H0, with
/// Z_k the standardised statistic at look k and corr(Z_j, Z_k) = √(t_j/t_k),
/// P(|Z_j| < c_j for j < k and |Z_k| ≥ c_k) = spent(t_k) − spent(t_{k−1}).
///
/// Accurate to about 1e-5 in z. A look whose share of α is below what a boundary of 8 spends gets 8
/// (its unspent share is not carried to later looks, which keeps the design conservative).
pub fn boundaries(spending: Spending, alpha: f64, information: &[f64]) -> Result<Vec<f64>, DesignError> {
    validate(alpha, information)?;
    let mut bounds = Vec::with_capacity(information.len());
    // Mass points (w, m): m is the probability that a path is still running with W(t) near w, the
    // Simpson weight folded in. Before the first look all of it sits at W(0) = 0.
    let mut running = vec![(0.0, 1.0)];
    let mut t_prev = 0.0;
    for (k, &t) in information.iter().enumerate() {
        let sd = (t - t_prev).sqrt();
        let share = spent(spending, alpha, t) - spent(spending, alpha, t_prev);
        let exit = |c: f64| exit_probability(&running, c * t.sqrt(), sd);
        let c = if exit(MAX_BOUNDARY) >= share { MAX_BOUNDARY } else { bisect_decreasing(exit, share, 0.0, MAX_BOUNDARY) };
        bounds.push(c);
        if let Some(&t_next) = information.get(k + 1) {
            running = propagate(&running, c * t.sqrt(), sd, sd.min((t_next - t).sqrt()) / POINTS_PER_SD);
        }
        t_prev = t;
    }
    Ok(bounds)
}

fn validate(alpha: f64, information: &[f64]) -> Result<(), DesignError> {
    if !(alpha > 0.0 && alpha < 1.0) {
        return Err(DesignError::AlphaOutOfRange(alpha));
    }
    if information.is_empty() {
        return Err(DesignError::NoLooks);
    }
    for (index, &value) in information.iter().enumerate() {
        if !(value > 0.0 && value <= 1.0) {
            return Err(DesignError::FractionOutOfRange { index, value });
        }
        if index > 0 && value <= information[index - 1] {
            return Err(DesignError::NotIncreasing { index });
        }
    }
    Ok(())
}

/// P(the next score is ≥ b or ≤ −b), the next score being a running point plus N(0, sd²).
fn exit_probability(running: &[(f64, f64)], b: f64, sd: f64) -> f64 {
    running.iter().map(|&(u, m)| m * (upper_tail((b - u) / sd) + upper_tail((b + u) / sd))).sum()
}

/// The running mass after a look with boundary ±b on the score: the sub-density on (−b, b) at Simpson
/// nodes no further apart than `h_max`, each times its Simpson weight.
fn propagate(running: &[(f64, f64)], b: f64, sd: f64, h_max: f64) -> Vec<(f64, f64)> {
    let n = ((2.0 * b / h_max).ceil() as usize).div_ceil(2).clamp(1, MAX_GRID_INTERVALS / 2) * 2;
    let h = 2.0 * b / n as f64;
    let reach = KERNEL_REACH_SD * sd;
    (0..=n)
        .map(|j| {
            let w = -b + j as f64 * h;
            // `running` is sorted by w, so the kernel's support is one contiguous slice of it.
            let lo = running.partition_point(|&(u, _)| u < w - reach);
            let hi = running.partition_point(|&(u, _)| u <= w + reach);
            let density: f64 = running[lo..hi].iter().map(|&(u, m)| m * normal_pdf((w - u) / sd) / sd).sum();
            let simpson = if j == 0 || j == n { 1.0 } else { 2.0 + 2.0 * (j % 2) as f64 };
            (w, density * simpson * h / 3.0)
        })
        .collect()
}

/// The x in [lo, hi] where a decreasing `f` crosses `target`, to 1e-11.
fn bisect_decreasing(f: impl Fn(f64) -> f64, target: f64, mut lo: f64, mut hi: f64) -> f64 {
    while hi - lo > 1e-11 {
        let mid = 0.5 * (lo + hi);
        if f(mid) > target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// 1 − Φ(x), through erfc so that far tails keep their relative precision. statrs 0.19's erfc is good
/// to ~1e-10 relative (measured against scipy over [0.1, 20]), which bounds every p-value here.
fn upper_tail(x: f64) -> f64 {
    0.5 * erfc(x / SQRT_2)
}

fn normal_pdf(x: f64) -> f64 {
    (-0.5 * x * x).exp() / (2.0 * PI).sqrt()
}

/// Two-sided nominal p-value of a z boundary: 2(1 − Φ(c)).
pub fn nominal_p(c: f64) -> f64 {
    2.0 * upper_tail(c)
}

/// z of a one-sided p-value: Φ⁻¹(1 − p). `p` is clamped to [1e-300, 1 − 1e-16] so the result stays
/// finite (about ±37.05 and −8.2 at the ends); NaN gives NaN.
pub fn z_of_p(p_one_sided: f64) -> f64 {
    if p_one_sided.is_nan() {
        return f64::NAN;
    }
    // Φ⁻¹(1 − p) = √2 erfc⁻¹(2p), which never forms 1 − p and so keeps tiny p exact.
    SQRT_2 * erfc_inv(2.0 * p_one_sided.clamp(1e-300, 1.0 - 1e-16))
}

/// Conditional power under the current trend (Lan & Wittes B-value): at information fraction `t` with
/// observed standardised statistic `z` (signed in the direction of the alternative), drift θ̂ = z/√t and
/// B = z√t, the probability that the final statistic Z(1) exceeds the final boundary `c_final`:
/// 1 − Φ((c_final − B − θ̂(1 − t)) / √(1 − t)).
///
/// At t ≥ 1 the outcome is known: 1 if z ≥ c_final, else 0. NaN if t ≤ 0 (no trend yet) or any input is NaN.
pub fn conditional_power(z: f64, t: f64, c_final: f64) -> f64 {
    if t.is_nan() || t <= 0.0 || z.is_nan() || c_final.is_nan() {
        return f64::NAN;
    }
    if t >= 1.0 {
        return if z >= c_final { 1.0 } else { 0.0 };
    }
    let (b, drift) = (z * t.sqrt(), z / t.sqrt());
    upper_tail((c_final - b - drift * (1.0 - t)) / (1.0 - t).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use Spending::{OBrienFleming, Pocock};

    fn assert_close(got: &[f64], want: &[f64], tol: f64) {
        assert_eq!(got.len(), want.len());
        for (k, (g, w)) in got.iter().zip(want).enumerate() {
            assert!((g - w).abs() <= tol, "look {k}: got {g}, want {w} ± {tol} (all: {got:?})");
        }
    }

    #[test]
    fn spending_matches_scipy_at_interior_fractions() {
        // python3 -c "from scipy.stats import norm; import math; print([4*norm.sf(norm.isf(a/4)/math.sqrt(t)) for a,t in ((0.05,0.1),(0.05,0.25),(0.05,0.5),(0.01,0.9))])"
        // (norm.sf, not 1 − norm.cdf, whose cancellation is already 1e-4 relative at t = 0.1)
        let obf = [2.7225029784597813e-12, 1.473361687173898e-05, 0.0030506455159778224, 0.006175318554529955];
        // python3 -c "import math; print([a*math.log(1+(math.e-1)*t) for a,t in ((0.05,0.1),(0.05,0.25),(0.05,0.5),(0.01,0.9))])"
        let pocock = [0.007928253937021455, 0.01786870097543942, 0.031005725347913876, 0.009347016640011661];
        for (i, (alpha, t)) in [(0.05, 0.1), (0.05, 0.25), (0.05, 0.5), (0.01, 0.9)].into_iter().enumerate() {
            let (got_obf, got_pocock) = (spent(OBrienFleming, alpha, t), spent(Pocock, alpha, t));
            assert!((got_obf / obf[i] - 1.0).abs() < 1e-9, "OBF at {t}: {got_obf} vs {}", obf[i]);
            assert!((got_pocock / pocock[i] - 1.0).abs() < 1e-12, "Pocock at {t}: {got_pocock} vs {}", pocock[i]);
        }
    }

    #[test]
    fn spending_starts_at_zero_ends_at_alpha_and_never_decreases() {
        for spending in [OBrienFleming, Pocock] {
            assert_eq!((spent(spending, 0.05, 0.0), spent(spending, 0.05, -1.0)), (0.0, 0.0));
            assert_eq!((spent(spending, 0.05, 1.0), spent(spending, 0.05, 2.0)), (0.05, 0.05));
            let values: Vec<f64> = (0..=100).map(|i| spent(spending, 0.05, i as f64 / 100.0)).collect();
            assert!(values.windows(2).all(|w| w[1] >= w[0]), "{spending:?}: {values:?}");
            assert!(spent(spending, 1.5, 0.5).is_nan() && spent(spending, 0.05, f64::NAN).is_nan());
        }
    }

    #[test]
    fn obrien_fleming_four_equal_looks_match_gsdesign_table() {
        // gsDesign sfLDOF (and ldbounds), symmetric two-sided 0.05; scipy gives 4.33263, 2.96313, 2.35904, 2.01409.
        let c = boundaries(OBrienFleming, 0.05, &[0.25, 0.5, 0.75, 1.0]).unwrap();
        assert_close(&c, &[4.333, 2.963, 2.359, 2.014], 0.005);
        assert_close(&c, &[4.33263, 2.96313, 2.35904, 2.01409], 2e-4);
    }

    #[test]
    fn pocock_four_equal_looks_match_independent_scipy_integration() {
        // scipy: 1 − multivariate_normal(cov=√(t_j/t_k), abseps=1e-9).cdf(c, lower_limit=−c) for the
        // cumulative crossing probability, brentq for each c_k in turn; the same for the tests below.
        let c = boundaries(Pocock, 0.05, &[0.25, 0.5, 0.75, 1.0]).unwrap();
        assert_close(&c, &[2.36833, 2.36752, 2.35817, 2.35003], 2e-4);
    }

    #[test]
    fn unequal_looks_match_independent_scipy_integration() {
        assert_close(&boundaries(OBrienFleming, 0.05, &[0.3, 0.55, 1.0]).unwrap(), &[3.92857, 2.80788, 1.97402], 2e-4);
        assert_close(&boundaries(Pocock, 0.05, &[0.3, 0.55, 1.0]).unwrap(), &[2.31184, 2.35731, 2.24797], 2e-4);
    }

    #[test]
    fn single_look_is_the_fixed_sample_test() {
        for spending in [OBrienFleming, Pocock] {
            assert_close(&boundaries(spending, 0.05, &[1.0]).unwrap(), &[1.959964], 1e-5);
        }
    }

    #[test]
    fn look_with_negligible_share_of_alpha_is_capped_at_eight() {
        // OBF spends 4Φ(−2.24/√0.001) ≈ 0 by t = 0.001, so the first look's boundary caps and the
        // final one is the fixed-sample z.
        let c = boundaries(OBrienFleming, 0.05, &[0.001, 1.0]).unwrap();
        assert_eq!(c[0], MAX_BOUNDARY);
        assert_close(&c[1..], &[1.959964], 1e-5);
    }

    /// One N(0, 1) draw by Box–Muller (rand_distr is not a dependency).
    fn standard_normal(rng: &mut ChaCha8Rng) -> f64 {
        let (u1, u2): (f64, f64) = (1.0 - rng.random::<f64>(), rng.random());
        (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
    }

    #[test]
    fn unequal_looks_spend_alpha_as_designed_in_monte_carlo() {
        const PATHS: usize = 200_000;
        let information = [0.3, 0.55, 1.0];
        for spending in [OBrienFleming, Pocock] {
            let c = boundaries(spending, 0.05, &information).unwrap();
            let mut rng = ChaCha8Rng::seed_from_u64(20240611);
            let mut stopped_at = [0usize; 3];
            for _ in 0..PATHS {
                let (mut w, mut t_prev) = (0.0, 0.0);
                for (k, &t) in information.iter().enumerate() {
                    w += (t - t_prev).sqrt() * standard_normal(&mut rng);
                    t_prev = t;
                    if (w / t.sqrt()).abs() >= c[k] {
                        stopped_at[k] += 1;
                        break;
                    }
                }
            }
            let mut crossed = 0;
            for (k, &t) in information.iter().enumerate() {
                crossed += stopped_at[k];
                let (p_hat, p) = (crossed as f64 / PATHS as f64, spent(spending, 0.05, t));
                let se = (p * (1.0 - p) / PATHS as f64).sqrt();
                assert!((p_hat - p).abs() <= 4.0 * se, "{spending:?} look {k}: simulated {p_hat}, designed {p} (se {se})");
            }
        }
    }

    #[test]
    fn nominal_p_and_z_of_p_match_scipy_and_invert_each_other() {
        // python3 -c "from scipy.stats import norm; print(norm.isf(1e-10), norm.isf(0.025), 2*norm.sf(2.5))"
        assert!((z_of_p(1e-10) - 6.361340902404056).abs() < 1e-9);
        assert!((z_of_p(0.025) - 1.959963984540054).abs() < 1e-12);
        assert!((nominal_p(2.5) / 0.012419330651552265 - 1.0).abs() < 1e-9);
        for c in [0.5, 1.96, 4.333, 7.9] {
            assert!((z_of_p(nominal_p(c) / 2.0) - c).abs() < 1e-9, "c = {c}");
        }
        assert!(z_of_p(0.0).is_finite() && z_of_p(1.0).is_finite() && z_of_p(0.0) > 37.0);
        assert!(z_of_p(f64::NAN).is_nan());
    }

    #[test]
    fn conditional_power_rises_with_z() {
        let powers: Vec<f64> = (-30..=60).map(|i| conditional_power(i as f64 / 10.0, 0.4, 2.0)).collect();
        assert!(powers.windows(2).all(|w| w[1] > w[0] || (w[0] == 1.0 && w[1] == 1.0)), "{powers:?}");
        assert!(powers[0] < 1e-6 && powers[powers.len() - 1] > 1.0 - 1e-6);
    }

    #[test]
    fn conditional_power_is_one_half_when_trend_ends_on_the_boundary() {
        // θ̂ = z/√t = c_final: the extrapolated Z(1) sits exactly on the boundary.
        for (t, c) in [(0.25, 2.014), (0.5, 1.96), (0.9, 2.35)] {
            assert!((conditional_power(c * f64::sqrt(t), t, c) - 0.5).abs() < 1e-12, "t = {t}");
        }
        // python3 -c "from scipy.stats import norm; print(norm.sf((1.96-1.0/0.5**0.5)/0.5**0.5))"
        assert!((conditional_power(1.0, 0.5, 1.96) - 0.22009909517031645).abs() < 1e-9);
    }

    #[test]
    fn conditional_power_at_full_information_is_the_decision() {
        assert_eq!(conditional_power(2.0, 1.0, 1.96), 1.0);
        assert_eq!(conditional_power(1.96, 1.0, 1.96), 1.0);
        assert_eq!(conditional_power(1.9, 1.0, 1.96), 0.0);
        assert!(conditional_power(1.0, 0.0, 1.96).is_nan());
    }

    #[test]
    fn invalid_designs_are_refused_with_the_reason() {
        assert_eq!(boundaries(Pocock, 0.05, &[]), Err(DesignError::NoLooks));
        assert_eq!(boundaries(Pocock, 0.05, &[0.5, 0.5, 1.0]), Err(DesignError::NotIncreasing { index: 1 }));
        assert_eq!(boundaries(Pocock, 0.05, &[0.6, 0.4]), Err(DesignError::NotIncreasing { index: 1 }));
        assert_eq!(boundaries(Pocock, 0.05, &[0.0, 1.0]), Err(DesignError::FractionOutOfRange { index: 0, value: 0.0 }));
        assert_eq!(boundaries(Pocock, 0.05, &[0.5, 1.2]), Err(DesignError::FractionOutOfRange { index: 1, value: 1.2 }));
        assert!(matches!(boundaries(Pocock, 0.05, &[f64::NAN]), Err(DesignError::FractionOutOfRange { index: 0, .. })));
        for alpha in [0.0, 1.0, -0.1, f64::NAN] {
            assert!(matches!(boundaries(OBrienFleming, alpha, &[1.0]), Err(DesignError::AlphaOutOfRange(_))), "alpha {alpha}");
        }
        assert_eq!(DesignError::NotIncreasing { index: 2 }.to_string(), "information at look 2 does not exceed that of the look before");
    }

    #[test]
    fn spending_reads_both_obrien_fleming_spellings_and_pocock() {
        use serde::de::{value::StrDeserializer, Deserialize};
        let read = |s| Spending::deserialize(StrDeserializer::<serde::de::value::Error>::new(s));
        assert_eq!(read("obrien-fleming"), Ok(OBrienFleming));
        assert_eq!(read("o-brien-fleming"), Ok(OBrienFleming));
        assert_eq!(read("pocock"), Ok(Pocock));
        assert!(read("haybittle-peto").is_err());
    }
}
