//! The vocabulary both sides of Waddington speak: balls, curricula, tactile modes, learning-rate
//! schedules, the world's parameters, PPO hyper-parameters, study profiles, trial specs and
//! per-episode metrics (SPEC §1–5, §8).
//!
//! **Architecture Invariant:** this crate does no I/O and knows nothing of HTTP, SQLite,
//! rapier or candle. It holds plain data with the paper's defaults as named constructors.

pub mod curriculum;
pub mod metrics;
pub mod object;
pub mod params;
pub mod protocol;
pub mod replay;
pub mod ppo_config;
pub mod profile;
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
pub use world::SimConfig;

/// Desired lift of the ball centre above its resting height is derived from this absolute
/// target height of the centre (SPEC §2: z_d = 0.060 m, i.e. 25 mm of lift for the 35 mm ball).
pub const DESIRED_CENTRE_HEIGHT_M: f64 = 0.060;
/// Half-width of the lift band counted as success (SPEC §5: ±4 mm).
pub const LIFT_BAND_HALF_WIDTH_MM: f64 = 4.0;
/// Scale of the lift penalty (SPEC §2: κ = 95 m⁻¹).
pub const LIFT_PENALTY_SCALE_PER_M: f64 = 95.0;
