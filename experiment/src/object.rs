//! Balls (specification §1, Table S2): the presets O1–O4 and user-given ones.

use serde::{Deserialize, Serialize};

use crate::world::{DESIRED_CENTRE_HEIGHT_M, LIFT_BAND_HALF_WIDTH_MM};

/// One ball. It moves only in x and z and turns only about y; a spring pulls it back to x = 0
/// and viscous damping acts on x, z and the y rotation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObjectSpec {
    /// Short name used in tables and figures ("O1", or a user's own).
    pub id: String,
    pub mass_kg: f64,
    pub radius_m: f64,
    /// Stiffness of the spring pulling the ball back toward x = 0.
    pub x_stiffness_n_per_m: f64,
    pub x_damping_ns_per_m: f64,
    pub z_damping_ns_per_m: f64,
    pub rot_damping_nms_per_rad: f64,
}

impl ObjectSpec {
    /// The study's baseline ball: 50 g, radius 35 mm.
    pub fn o1() -> Self {
        Self::preset_row("O1", 0.050, 0.035, 5.0, 0.35, 0.5, 0.005)
    }
    pub fn o2() -> Self {
        Self::preset_row("O2", 0.050, 0.030, 5.0, 0.35, 0.2, 0.005)
    }
    pub fn o3() -> Self {
        Self::preset_row("O3", 0.005, 0.035, 1.0, 0.07, 0.2, 0.001)
    }
    pub fn o4() -> Self {
        Self::preset_row("O4", 0.005, 0.030, 1.0, 0.07, 0.2, 0.001)
    }

    fn preset_row(id: &str, m: f64, r: f64, kx: f64, cx: f64, cz: f64, ct: f64) -> Self {
        ObjectSpec {
            id: id.to_string(),
            mass_kg: m,
            radius_m: r,
            x_stiffness_n_per_m: kx,
            x_damping_ns_per_m: cx,
            z_damping_ns_per_m: cz,
            rot_damping_nms_per_rad: ct,
        }
    }

    /// The preset with this id (case-insensitive), if there is one.
    pub fn preset(id: &str) -> Option<Self> {
        match id.to_ascii_uppercase().as_str() {
            "O1" => Some(Self::o1()),
            "O2" => Some(Self::o2()),
            "O3" => Some(Self::o3()),
            "O4" => Some(Self::o4()),
            _ => None,
        }
    }

    pub fn presets() -> [Self; 4] {
        [Self::o1(), Self::o2(), Self::o3(), Self::o4()]
    }

    /// Moment of inertia of a solid sphere about its centre, I = 2/5 m r² (kg·m²).
    pub fn inertia_kg_m2(&self) -> f64 {
        0.4 * self.mass_kg * self.radius_m * self.radius_m
    }

    /// Desired lift of the ball centre above its resting height, in mm (specification §2, §5):
    /// 25 mm for the 35 mm ball, 30 mm for the 30 mm ball.
    pub fn desired_lift_mm(&self) -> f64 {
        (DESIRED_CENTRE_HEIGHT_M - self.radius_m) * 1000.0
    }

    /// The lift band counted as success, in mm of lift: desired ± 4 mm.
    pub fn lift_band_mm(&self) -> (f64, f64) {
        let d = self.desired_lift_mm();
        (d - LIFT_BAND_HALF_WIDTH_MM, d + LIFT_BAND_HALF_WIDTH_MM)
    }

    /// Checks that every physical value is finite and in a range the simulator handles.
    /// Returns (field, reason) pairs for each bad field.
    pub fn validate(&self) -> Vec<(&'static str, String)> {
        let mut errors = Vec::new();
        let mut check = |field: &'static str, v: f64, lo: f64, hi: f64| {
            if !v.is_finite() || v < lo || v > hi {
                errors.push((field, format!("must be a finite number in [{lo}, {hi}], got {v}")));
            }
        };
        check("mass_kg", self.mass_kg, 1e-4, 1.0);
        check("radius_m", self.radius_m, 0.01, 0.055);
        check("x_stiffness_n_per_m", self.x_stiffness_n_per_m, 0.0, 1e3);
        check("x_damping_ns_per_m", self.x_damping_ns_per_m, 0.0, 1e2);
        check("z_damping_ns_per_m", self.z_damping_ns_per_m, 0.0, 1e2);
        check("rot_damping_nms_per_rad", self.rot_damping_nms_per_rad, 0.0, 1.0);
        // The id is a column of the CSV export and a label of the figures, as a curriculum's is.
        if self.id.chars().count() > 32 || !crate::names::is_printable_id(&self.id) {
            errors.push(("id", "must be 1 to 32 printable characters, not starting with = + - @".to_string()));
        }
        errors
    }
}

impl Default for ObjectSpec {
    fn default() -> Self {
        Self::o1()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lift_band_matches_spec_for_both_radii() {
        for (o, want) in [(ObjectSpec::o1(), (21.0, 29.0)), (ObjectSpec::o2(), (26.0, 34.0))] {
            let (lo, hi) = o.lift_band_mm();
            assert!((lo - want.0).abs() < 1e-9 && (hi - want.1).abs() < 1e-9, "{lo} {hi}");
        }
    }

    #[test]
    fn presets_validate_and_bad_values_are_named() {
        for o in ObjectSpec::presets() {
            assert!(o.validate().is_empty(), "{o:?}");
        }
        let mut o = ObjectSpec::o1();
        o.mass_kg = f64::NAN;
        o.radius_m = -1.0;
        let fields: Vec<_> = o.validate().into_iter().map(|(f, _)| f).collect();
        assert_eq!(fields, ["mass_kg", "radius_m"]);
    }
}
