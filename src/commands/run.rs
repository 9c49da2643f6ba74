//! `scraper-sim run`: the real-time node (to be filled).

use crate::common::CommonArgs;
use anyhow::Result;
use clap::Args;

#[derive(Debug, Args)]
pub struct RunArgs {}

pub fn run(_common: &CommonArgs, _args: &RunArgs) -> Result<()> {
    anyhow::bail!("not yet")
}
