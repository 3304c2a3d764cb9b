//! SKELETON: being written.

#[derive(clap::Args)]
pub struct WorkArgs {}

pub fn run(_args: WorkArgs) -> anyhow::Result<()> {
    anyhow::bail!("work: not yet written")
}
