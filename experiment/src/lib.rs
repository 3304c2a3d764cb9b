//! The vocabulary both sides of Waddington speak: balls, curricula, tactile modes, learning-rate
//! schedules, the world's parameters, PPO hyper-parameters, study profiles, trial specs and
//! per-episode metrics (specification §1–5, §8; "specification" in these docs is docs/specification.md).
//!
//! **Architecture Invariant:** this crate does no I/O and knows nothing of HTTP, SQLite,
//! rapier or candle. It holds plain data with the paper's defaults as named constructors.

pub mod command;
pub mod curriculum;
pub mod fork;
pub mod hypothesis;
pub mod metrics;
pub mod names;
pub mod object;
pub mod paper_claims;
pub mod params;
pub mod ppo_config;
pub mod profile;
pub mod protocol;
pub mod replay;
pub mod schedule;
pub mod stats;
pub mod sweep;
pub mod trial;
pub mod world;

pub use curriculum::{Curriculum, Phase};
pub use metrics::EpisodeMetrics;
pub use object::ObjectSpec;
pub use ppo_config::PpoConfig;
pub use profile::Profile;
pub use schedule::LrSchedule;
pub use trial::{TactileMode, TrialSpec};
// The lift task's targets (specification §2, §5): the world's defaults, which the balls' bands use too.
pub use world::{SimConfig, DESIRED_CENTRE_HEIGHT_M, LIFT_BAND_HALF_WIDTH_MM, LIFT_PENALTY_SCALE_PER_M};
