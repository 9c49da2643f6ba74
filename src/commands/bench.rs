//! `scraper-sim bench`: measured figures (to be filled).

use crate::common::CommonArgs;
use anyhow::Result;
use clap::Args;

#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

pub fn run(_common: &CommonArgs, _args: &BenchArgs) -> Result<()> {
    anyhow::bail!("not yet")
}
