//! The rule for names users give (sweep variants, custom curricula): they appear in the CSV,
//! the figures and the dashboard, so they must print and must not read as a spreadsheet formula.

/// Names users give (variant names): printable, not empty, and not text a spreadsheet would
/// evaluate as a formula.
pub fn is_printable_id(s: &str) -> bool {
    !s.trim().is_empty() && s.chars().count() <= 64 && !s.chars().any(char::is_control) && !s.starts_with(['=', '+', '-', '@'])
}
