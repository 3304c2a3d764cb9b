//! Lease tokens.

/// A lease token: 128 bits from the standard library's per-process random hasher keys, mixed
/// with time and a counter. It guards against stale or confused workers; the bearer token
/// guards against strangers.
pub(super) fn new_token() -> String {
    use std::collections::hash_map::RandomState;
    use std::hash::{BuildHasher, Hasher};
    use std::sync::atomic::{AtomicU64, Ordering};
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let mut parts = [0u64; 2];
    for (i, p) in parts.iter_mut().enumerate() {
        let mut h = RandomState::new().build_hasher();
        h.write_u64(n);
        h.write_usize(i);
        h.write_u128(std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_nanos()).unwrap_or(0));
        *p = h.finish();
    }
    format!("{:016x}{:016x}", parts[0], parts[1])
}

/// True when `given` is the lease's token.
pub(super) fn same_token(real: &str, given: &str) -> bool {
    real.len() == given.len() && real.bytes().zip(given.bytes()).all(|(a, b)| a == b)
}
