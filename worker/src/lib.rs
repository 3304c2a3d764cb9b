//! The worker side: the trial runner (one curriculum over one ball, one tactile mode, one seed,
//! on `sim` + `ppo`) and the client that leases trials from a coordinator.

pub mod client;
pub mod trial;

/// The git commit this build was compiled from (`build.rs`): `git rev-parse HEAD`, with
/// `-dirty` when a tracked source file differed from it, or "unknown" when built without git.
pub const COMMIT: &str = env!("WADDINGTON_COMMIT");

/// This build as its worker names it in `X-Waddington-Build` and `waddington --version`
/// prints it: the version, then the commit as semver build metadata (`0.1.0+<commit>`).
pub const BUILD: &str = concat!(env!("CARGO_PKG_VERSION"), "+", env!("WADDINGTON_COMMIT"));
