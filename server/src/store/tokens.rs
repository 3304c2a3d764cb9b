//! Lease tokens and secret comparison.

/// A lease token: 128 bits from the operating system's RNG, as hex. It guards against stale
/// or confused workers and against a stranger guessing a lease; the bearer token guards the
/// routes themselves.
pub(super) fn new_token() -> String {
    let mut bytes = [0u8; 16];
    getrandom::fill(&mut bytes).expect("the operating system's random number generator");
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// True when `given` is the lease's token, in time independent of where they differ.
pub(super) fn same_token(real: &str, given: &str) -> bool {
    same_secret(real, given)
}

/// Compares two secrets without stopping at the first differing byte (only the length, which
/// is not secret, can end it early).
pub fn same_secret(real: &str, given: &str) -> bool {
    let (a, b) = (real.as_bytes(), given.as_bytes());
    a.len() == b.len() && std::hint::black_box(a.iter().zip(b).fold(0u8, |acc, (x, y)| acc | (x ^ y))) == 0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokens_are_128_bit_hex_and_distinct() {
        let a = new_token();
        let b = new_token();
        assert_eq!(a.len(), 32);
        assert!(a.bytes().all(|c| c.is_ascii_hexdigit()));
        assert_ne!(a, b);
    }

    #[test]
    fn secrets_compare_equal_only_when_identical() {
        assert!(same_secret("abc", "abc"));
        assert!(!same_secret("abc", "abd"));
        assert!(!same_secret("abc", "ab"));
        assert!(!same_secret("", "a"));
    }
}
