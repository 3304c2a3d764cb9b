//! The trial runner and the coordinator client. SKELETON: being written.
