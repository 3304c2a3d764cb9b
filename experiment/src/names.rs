//! The rule for names users give (sweep variants, custom curricula): they appear in the CSV,
//! the figures and the dashboard, so they must print and must not read as a spreadsheet formula.

/// Names users give (variant names): printable, not empty, and not text a spreadsheet would
/// evaluate as a formula.
pub fn is_printable_id(s: &str) -> bool {
    !s.trim().is_empty() && s.chars().count() <= 64 && is_printable_text(s) && !s.starts_with(['=', '+', '-', '@'])
}

/// Whether `c` may appear in a name or a sentence a user gives (a sweep's or a worker's name,
/// a hypothesis' sentence): not a control character (C0, C1), not a line or paragraph separator
/// (U+2028, U+2029: a new line in a log viewer), not a bidirectional control (U+061C, U+200E,
/// U+200F, U+202A–U+202E, U+2066–U+2069: text that reads in another order than it is stored),
/// not a zero-width character (U+200B–U+200D, U+2060, U+FEFF: two names that look alike).
/// Names reach logs, CSV, figures and the dashboard; none of those may be forged through one.
pub fn is_printable_char(c: char) -> bool {
    !c.is_control()
        && !matches!(c, '\u{2028}' | '\u{2029}' | '\u{061C}' | '\u{200E}' | '\u{200F}' | '\u{202A}'..='\u{202E}' | '\u{2066}'..='\u{2069}')
        && !matches!(c, '\u{200B}'..='\u{200D}' | '\u{2060}' | '\u{FEFF}')
}

/// Every character of `s` is [`is_printable_char`].
pub fn is_printable_text(s: &str) -> bool {
    s.chars().all(is_printable_char)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn separators_bidi_controls_and_zero_width_characters_are_not_printable() {
        for bad in ["a\u{2028}b", "x\u{2029}", "\u{202E}evil", "a\u{2067}b", "a\u{200B}b", "\u{FEFF}w", "a\nb", "\u{85}"] {
            assert!(!is_printable_text(bad), "{bad:?}");
            assert!(!is_printable_id(bad), "{bad:?}");
        }
        for good in ["worker-1", "Ünïcødé name", "λ 0.05", "C1 [L | L+R]", "東京"] {
            assert!(is_printable_text(good), "{good:?}");
        }
    }
}
