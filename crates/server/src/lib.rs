//! The coordinator. SKELETON: being written.
