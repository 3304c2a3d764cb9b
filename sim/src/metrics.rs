//! Episode metrics (specification §5), accumulated from the simulated state after every control step.

/// Episode metrics computed from the simulated state (specification §5).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EpisodeStats {
    pub steps: u32,
    /// Mean over steps of the ball-centre height minus its radius (mm).
    pub mean_lift_mm: f64,
    pub max_lift_mm: f64,
    /// % of steps with the lift inside the desired band.
    pub lift_success_pct: f64,
    /// Net rotation about y / 2π (signed).
    pub rotations: f64,
    /// % of steps with any pad touching the ball.
    pub contact_pct: f64,
    /// % of steps with the lift inside the band and at least two fingers touching the ball
    /// (any of their links) at the end of the step: a held ball, where a ball batted or juggled
    /// through the band meets one finger at a time.
    pub grasp_pct: f64,
}

#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct MetricsAccumulator {
    steps: u32,
    lift_sum_mm: f64,
    max_lift_mm: f64,
    in_band: u32,
    in_contact: u32,
    in_grasp: u32,
    theta_rad: f64,
}

impl MetricsAccumulator {
    /// One control step: the lift, the band, whether a pad touches the ball, how many fingers
    /// do, the ball's angle.
    pub(crate) fn record(&mut self, lift_mm: f64, band_lo: f64, band_hi: f64, pad_contact: bool, fingers_touching: usize, theta_rad: f64) {
        self.max_lift_mm = if self.steps == 0 { lift_mm } else { self.max_lift_mm.max(lift_mm) };
        self.steps += 1;
        self.lift_sum_mm += lift_mm;
        let in_band = (band_lo..=band_hi).contains(&lift_mm);
        self.in_band += u32::from(in_band);
        self.in_contact += u32::from(pad_contact);
        self.in_grasp += u32::from(in_band && fingers_touching >= 2);
        self.theta_rad = theta_rad;
    }

    pub(crate) fn stats(&self) -> EpisodeStats {
        let n = self.steps.max(1) as f64;
        EpisodeStats {
            steps: self.steps,
            mean_lift_mm: self.lift_sum_mm / n,
            max_lift_mm: self.max_lift_mm,
            lift_success_pct: 100.0 * self.in_band as f64 / n,
            rotations: self.theta_rad / std::f64::consts::TAU,
            contact_pct: 100.0 * self.in_contact as f64 / n,
            grasp_pct: 100.0 * self.in_grasp as f64 / n,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_grasp_is_a_step_in_the_band_with_two_fingers_on_the_ball() {
        let mut m = MetricsAccumulator::default();
        m.record(25.0, 21.0, 29.0, true, 1, 0.0); // in the band, one finger: a bat, not a grasp
        m.record(25.0, 21.0, 29.0, false, 2, 0.0); // two fingers' links, no pad: a grasp
        m.record(25.0, 21.0, 29.0, true, 3, 0.0); // three fingers: a grasp
        m.record(40.0, 21.0, 29.0, true, 3, 0.0); // held above the band: no success, no grasp
        let s = m.stats();
        assert_eq!((s.lift_success_pct, s.grasp_pct, s.contact_pct), (75.0, 50.0, 75.0));
    }
}
