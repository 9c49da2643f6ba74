//! What every command shares: `--config FILE`, `--set section.key=value`, and error reporting.

use anyhow::Result;
use clap::Args;
use sim_core::Params;
use std::path::PathBuf;

#[derive(Debug, Clone, Args)]
pub struct CommonArgs {
    /// Parameter set (TOML).
    #[arg(long, global = true, default_value = "configs/joy-bls.toml", value_name = "FILE")]
    pub config: PathBuf,
    /// Override one parameter, e.g. `--set chain.nodes_per_tendon=30` (repeatable).
    #[arg(long = "set", global = true, value_name = "SECTION.KEY=VALUE")]
    pub overrides: Vec<String>,
}

impl CommonArgs {
    /// Loads and validates the parameter set with its overrides.
    pub fn params(&self) -> Result<Params> {
        Ok(sim_core::params::load_params(&self.config, &self.overrides)?)
    }
}

/// The error and its causes on one line.
pub fn one_line(e: &anyhow::Error) -> String {
    let mut s = e.to_string();
    for cause in e.chain().skip(1) {
        let c = cause.to_string();
        if !s.contains(&c) {
            s.push_str(": ");
            s.push_str(&c);
        }
    }
    s.replace('\n', " ")
}

/// Marks an error as "no simulator on that instance" (exit 3).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
#[allow(dead_code)]
pub struct NoSimulator(pub String);

/// Marks a verification that ran and found a difference (exit 1): the input was readable, the
/// answer is "no".
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct Mismatch(pub String);

/// Marks a run the user interrupted (Ctrl-C) that still finished its work for the part that ran
/// (exit 130, as a shell reports SIGINT).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct Interrupted(pub String);

/// 3 for no simulator, 1 for a verified mismatch, 130 for an interrupted run, 2 for everything
/// else (bad or damaged input, refused, unwritable output).
pub fn exit_code(e: &anyhow::Error) -> u8 {
    if e.downcast_ref::<NoSimulator>().is_some() {
        3
    } else if e.downcast_ref::<Interrupted>().is_some() {
        130
    } else if e.downcast_ref::<Mismatch>().is_some() {
        1
    } else {
        2
    }
}
