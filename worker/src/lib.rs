//! The worker side: the trial runner (one curriculum over one ball, one tactile mode, one seed,
//! on `sim` + `ppo`) and the client that leases trials from a coordinator.

pub mod client;
pub mod trial;
