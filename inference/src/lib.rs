//! The statistics that decide a sweep's registered hypotheses ([`experiment::hypothesis`]):
//! the tests themselves ([`htest`]), the group-sequential design that spends α over looks
//! ([`sequential`]), the interval estimates RL papers report ([`aggregates`]), and the
//! evaluation of every hypothesis at a look ([`claims`]) — the one code the coordinator runs
//! and the type-I-error simulation checks. No I/O: numbers in, numbers out.

pub mod aggregates;
pub mod claims;
pub mod htest;
pub mod sequential;
