//! The preset `paper-claims`: the O1 core (C1–C5 × No-tactile/3D-force, `lift-wide`, constant
//! step size, 2,000 episodes) with the paper's claims as registered hypotheses, decided
//! sequentially at 10, 20, 30 and 40 seeds per cell.
//!
//! The claims and their tests are those of docs/results/claims-plan.md, whose ten-seed pilot
//! (docs/results/core-o1-wide/) set the margins and the design; the study runs on fresh seeds
//! from 1001. Left out, with their reasons: (c), the scheduler claim, needs C5 to relearn the
//! lift after its switch, which it rarely does here; (e) is descriptive (no test); (h) is a
//! study of the other balls.

use crate::hypothesis::{Cells, Expect, Factor, Hypothesis, SequentialRequest, Spending, Test};
use crate::sweep::{Seeds, SweepRequest};
use crate::TactileMode;

/// The first seed of the study; the pilot used 1–10.
pub const FIRST_SEED: u64 = 1001;

/// Margins of equivalence (claim (b)), stated before the pilot's data.
pub const LIFT_MARGIN_PCT: f64 = 10.0;
pub const ROTATION_MARGIN_TURNS: f64 = 1.0;

const LIFT: &str = "lift_success_pct";
const ROT: &str = "rotations";

fn cell(curriculum: &str, tactile: TactileMode) -> Cells {
    Cells { curriculum: Some(curriculum.to_string()), tactile: Some(tactile), ..Cells::default() }
}

fn base(id: String, says: String, test: Test, metric: &str, expect: Expect) -> Hypothesis {
    Hypothesis {
        id,
        says,
        test,
        metric: metric.to_string(),
        episodes: None,
        baseline_episodes: None,
        // A ball turned backwards counts as not turned, as in the figures and the pilot.
        clip_below: (metric == ROT).then_some(0.0),
        compare: None,
        across: None,
        factors: None,
        within: Cells::default(),
        paired_by: None,
        expect,
        margin: None,
    }
}

fn paired(id: String, says: String, test: Test, metric: &str, a: Cells, b: Cells, expect: Expect) -> Hypothesis {
    Hypothesis { compare: Some([a, b]), ..base(id, says, test, metric, expect) }
}

fn short(metric: &str) -> &'static str {
    if metric == LIFT {
        "lift"
    } else {
        "rot"
    }
}

fn words(metric: &str) -> &'static str {
    if metric == LIFT {
        "lift success"
    } else {
        "rotations"
    }
}

/// The registered hypotheses: (a) ×4, (a′) ×2, (b) ×10, (d) ×6, (f) ×2, (g) ×2.
pub fn hypotheses() -> Vec<Hypothesis> {
    use TactileMode::{Force3d, None as NoTouch};
    let mut out = Vec::new();
    for metric in [LIFT, ROT] {
        for mode in [NoTouch, Force3d] {
            out.push(Hypothesis {
                across: Some(Factor::Curriculum),
                within: Cells { tactile: Some(mode), ..Cells::default() },
                ..base(
                    format!("a-{}-{}", short(metric), mode.as_str()),
                    format!("(a) The curricula reach different final {} ({}).", words(metric), mode.as_str()),
                    Test::Anova,
                    metric,
                    Expect::Differ,
                )
            });
        }
    }
    for metric in [LIFT, ROT] {
        out.push(Hypothesis {
            factors: Some([Factor::Curriculum, Factor::Tactile]),
            ..base(
                format!("a2-{}", short(metric)),
                format!("(a′) The curriculum explains more of the final {} than touch does (partial η²).", words(metric)),
                Test::TwoWayAnova,
                metric,
                Expect::Greater,
            )
        });
    }
    for c in ["C1", "C2", "C3", "C4", "C5"] {
        for (metric, margin) in [(LIFT, LIFT_MARGIN_PCT), (ROT, ROTATION_MARGIN_TURNS)] {
            out.push(Hypothesis {
                margin: Some(margin),
                ..paired(
                    format!("b-{c}-{}", short(metric)),
                    format!("(b) In {c}, No-tactile and 3D-force reach equivalent final {} (within ±{margin}).", words(metric)),
                    Test::Tost,
                    metric,
                    cell(c, NoTouch),
                    cell(c, Force3d),
                    Expect::Equivalent,
                )
            });
        }
    }
    for mode in [NoTouch, Force3d] {
        for c in ["C3", "C4", "C5"] {
            out.push(paired(
                format!("d-{}-{c}", mode.as_str()),
                format!("(d) {c} turns the ball more at the end than C2 ({}).", mode.as_str()),
                Test::PairedT,
                ROT,
                cell(c, mode),
                cell("C2", mode),
                Expect::Greater,
            ));
        }
    }
    out.push(paired(
        "f-C1".into(),
        "(f) In C1, 3D-force lifts more at the end than No-tactile.".into(),
        Test::PairedT,
        LIFT,
        cell("C1", Force3d),
        cell("C1", NoTouch),
        Expect::Greater,
    ));
    out.push(paired(
        "f-C3".into(),
        "(f) In C3, No-tactile lifts more at the end than 3D-force.".into(),
        Test::PairedT,
        LIFT,
        cell("C3", NoTouch),
        cell("C3", Force3d),
        Expect::Greater,
    ));
    for (c, metric) in [("C4", ROT), ("C5", LIFT)] {
        out.push(Hypothesis {
            baseline_episodes: Some([1001, 1100]),
            episodes: Some([1901, 2000]),
            ..paired(
                format!("g-{c}"),
                format!("(g) After {c}'s switch, 3D-force makes up ground on No-tactile in {}: the No-tactile − 3D gap shrinks.", words(metric)),
                Test::GapChange,
                metric,
                cell(c, NoTouch),
                cell(c, Force3d),
                Expect::Less,
            )
        });
    }
    out
}

/// The preset: `paper-lift-wide` cut to O1, seeds 1001–1010, with [`hypotheses`] and looks at
/// 10, 20, 30, 40 seeds, O'Brien–Fleming-type spending, Holm, futility below 10 % conditional power.
pub fn request() -> SweepRequest {
    SweepRequest {
        name: Some("paper claims (O1 core, lift-wide, sequential)".to_string()),
        objects: Some(vec![crate::sweep::ObjectRef::Preset("O1".to_string())]),
        seeds: Some(Seeds::List((FIRST_SEED..FIRST_SEED + 10).collect())),
        hypotheses: Some(hypotheses()),
        alpha: Some(0.05),
        correction: Some(crate::hypothesis::Correction::Holm),
        sequential: Some(SequentialRequest { looks: vec![10, 20, 30, 40], spending: Some(Spending::OBrienFleming), futility_below: Some(0.1) }),
        ..SweepRequest::paper_lift_wide()
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_preset_resolves_into_the_o1_core_with_26_hypotheses() {
        let def = super::request().resolve().unwrap();
        assert_eq!(def.trial_count(), 100);
        assert_eq!(def.hypotheses.len(), 26);
        assert_eq!(def.design.unwrap().max_seeds(), 40);
    }
}
