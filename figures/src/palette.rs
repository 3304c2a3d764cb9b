//! Colours and display names shared by every figure and by the dashboard, which reads them
//! from the coordinator's `GET /api/vocabulary` (server/src/vocabulary.rs) instead of keeping
//! copies.

use plotters::style::RGBColor;

/// The paper's curricula in order, with their colours (matplotlib's "tab10" order, the
/// default of the seaborn plots the paper's figures were made with).
pub const CURRICULUM_COLOURS: [(&str, &str); 5] = [("C1", "#1f77b4"), ("C2", "#ff7f0e"), ("C3", "#2ca02c"), ("C4", "#d62728"), ("C5", "#9467bd")];

/// Colours for a user's own curricula, chosen by a stable hash of the id.
pub const EXTRA_COLOURS: [&str; 5] = ["#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"];

/// Fill of the desired lift band (the paper's green box).
pub const BAND_HEX: &str = "#3cb371";

/// Colours of the learning-rate schedules in the scheduler comparison.
pub const SCHEDULE_COLOURS: [(&str, &str); 3] = [("constant", "#7f7f7f"), ("linear", "#17becf"), ("piecewise", "#000000")];

/// The hex colour (`#rrggbb`) of a curriculum, the same in every figure and on the dashboard.
pub fn curriculum_colour_hex(id: &str) -> &'static str {
    let upper = id.to_ascii_uppercase();
    if let Some((_, hex)) = CURRICULUM_COLOURS.iter().find(|(c, _)| *c == upper) {
        return hex;
    }
    // FNV-1a: stable across runs and builds, unlike std's hasher.
    let hash = id.bytes().fold(0xcbf2_9ce4_8422_2325_u64, |h, b| (h ^ b as u64).wrapping_mul(0x0100_0000_01b3));
    EXTRA_COLOURS[(hash % EXTRA_COLOURS.len() as u64) as usize]
}

/// The colour of a curriculum for plotters.
pub fn curriculum_colour(id: &str) -> RGBColor {
    hex_colour(curriculum_colour_hex(id))
}

/// The colour of a learning-rate schedule.
pub fn schedule_colour(schedule: &str) -> RGBColor {
    let hex = SCHEDULE_COLOURS.iter().find(|(s, _)| *s == schedule).map(|(_, h)| *h).unwrap_or("#bcbd22");
    hex_colour(hex)
}

/// The paper's name for a curriculum, e.g. "C1 [L | L+R]"; a user's own curriculum keeps its id.
pub fn curriculum_label(id: &str) -> String {
    match experiment::Curriculum::preset(id, 2) {
        Some(c) => format!("{} {}", c.id, c.label()),
        None => id.to_string(),
    }
}

/// The paper's name for a tactile mode.
pub fn tactile_label(mode: &str) -> String {
    match mode {
        "none" => "No-tactile".to_string(),
        "3d" => "3D-force".to_string(),
        "normal" => "Normal-force".to_string(),
        "binary" => "Binary-touch".to_string(),
        other => other.to_string(),
    }
}

/// The name of a learning-rate schedule as the paper writes it.
pub fn schedule_label(schedule: &str) -> String {
    match schedule {
        "constant" => "constant".to_string(),
        "linear" => "linear".to_string(),
        "piecewise" => "piecewise linear (curriculum-based)".to_string(),
        other => other.to_string(),
    }
}

pub(crate) fn hex_colour(hex: &str) -> RGBColor {
    let byte = |i: usize| u8::from_str_radix(hex.get(i..i + 2).unwrap_or("00"), 16).unwrap_or(0);
    RGBColor(byte(1), byte(3), byte(5))
}

/// A perceptually ordered colour map (viridis, 9 stops) for values in [0, 1].
pub(crate) fn viridis(t: f64) -> RGBColor {
    const STOPS: [(u8, u8, u8); 9] =
        [(68, 1, 84), (71, 44, 122), (59, 81, 139), (44, 113, 142), (33, 144, 141), (39, 173, 129), (92, 200, 99), (170, 220, 50), (253, 231, 37)];
    let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.0 };
    let pos = t * (STOPS.len() - 1) as f64;
    let i = (pos.floor() as usize).min(STOPS.len() - 2);
    let f = pos - i as f64;
    let mix = |a: u8, b: u8| (a as f64 + (b as f64 - a as f64) * f).round() as u8;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Orders tactile modes as the paper does (none before 3d), then the variants.
pub(crate) fn tactile_rank(mode: &str) -> (usize, String) {
    let rank = ["none", "3d", "normal", "binary"].iter().position(|m| *m == mode).unwrap_or(4);
    (rank, mode.to_string())
}

/// Orders curricula C1…C5 first, then a user's own by id.
pub(crate) fn curriculum_rank(id: &str) -> (usize, String) {
    let rank = CURRICULUM_COLOURS.iter().position(|(c, _)| c.eq_ignore_ascii_case(id)).unwrap_or(5);
    (rank, id.to_string())
}

/// Orders schedules constant, linear, piecewise.
pub(crate) fn schedule_rank(schedule: &str) -> (usize, String) {
    let rank = SCHEDULE_COLOURS.iter().position(|(s, _)| *s == schedule).unwrap_or(3);
    (rank, schedule.to_string())
}
