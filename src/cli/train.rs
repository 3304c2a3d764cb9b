//! SKELETON: being written.

#[derive(clap::Args)]
pub struct TrainArgs {}

#[derive(clap::Args)]
pub struct BenchPendulumArgs {}

#[derive(clap::Args)]
pub struct BenchTrialArgs {}

pub fn run(_args: TrainArgs) -> anyhow::Result<()> {
    anyhow::bail!("train: not yet written")
}

pub fn bench_pendulum(_args: BenchPendulumArgs) -> anyhow::Result<()> {
    anyhow::bail!("bench ppo-pendulum: not yet written")
}

pub fn bench_trial(_args: BenchTrialArgs) -> anyhow::Result<()> {
    anyhow::bail!("bench trial: not yet written")
}
