//! Episode metrics (SPEC §5), accumulated from the simulated state after every control step.

/// Episode metrics computed from the simulated state (SPEC §5).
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
}

#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct MetricsAccumulator {
    steps: u32,
    lift_sum_mm: f64,
    max_lift_mm: f64,
    in_band: u32,
    in_contact: u32,
    theta_rad: f64,
}

impl MetricsAccumulator {
    pub(crate) fn record(&mut self, lift_mm: f64, band_lo: f64, band_hi: f64, contact: bool, theta_rad: f64) {
        self.max_lift_mm = if self.steps == 0 { lift_mm } else { self.max_lift_mm.max(lift_mm) };
        self.steps += 1;
        self.lift_sum_mm += lift_mm;
        self.in_band += u32::from((band_lo..=band_hi).contains(&lift_mm));
        self.in_contact += u32::from(contact);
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
        }
    }
}
