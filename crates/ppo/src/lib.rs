//! PPO in candle (SPEC §4). SKELETON: being written.
