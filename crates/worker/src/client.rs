//! The coordinator client. SKELETON: being written.
