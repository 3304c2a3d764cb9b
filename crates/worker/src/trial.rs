//! The trial runner. SKELETON: being written.
