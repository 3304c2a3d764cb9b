//! SKELETON: being written.

#[derive(clap::Args)]
pub struct SimArgs {}

#[derive(clap::Args)]
pub struct BenchSimArgs {}

pub fn run(_args: SimArgs) -> anyhow::Result<()> {
    anyhow::bail!("sim: not yet written")
}

pub fn bench(_args: BenchSimArgs) -> anyhow::Result<()> {
    anyhow::bail!("bench sim: not yet written")
}
