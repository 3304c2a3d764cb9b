//! Sweep definitions, presets, expansion into trials, validation. SKELETON: being written.
