//! SKELETON: being written.

#[derive(clap::Args)]
pub struct ServeArgs {}

#[derive(clap::Args)]
pub struct BenchIngestArgs {}

pub fn run(_args: ServeArgs) -> anyhow::Result<()> {
    anyhow::bail!("serve: not yet written")
}

pub fn bench_ingest(_args: BenchIngestArgs) -> anyhow::Result<()> {
    anyhow::bail!("bench ingest: not yet written")
}
