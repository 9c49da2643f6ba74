//! The run matrix of a batch (scenario × fault × seed) from the text of `--scenarios`,
//! `--faults`, `--seeds` and `--duration`, in a fixed order: the CLI and the Python wheel plan
//! from the same text, so they name and order the runs alike and fail with the same messages.

use crate::run::RunSpec;
use anyhow::{Result, bail};
use sim_core::scenario::SCENARIOS;
use sim_core::{Params, Scenario, grammar};

/// What a batch asks for, as typed on the command line.
#[derive(Debug, Clone, Copy)]
pub struct MatrixText<'a> {
    /// `all` or a list, e.g. `S1,S4`.
    pub scenarios: &'a str,
    /// `all` (U0–U6) or a list, e.g. `U0,U3`; `U2@12.5s` sets an onset, `U2+U6` combines faults.
    pub faults: &'a str,
    /// `1..3` (inclusive) or `1,5,9`; `None` = the default (1, or the snapshot's seed).
    pub seeds: Option<&'a str>,
    /// Sim time per run (`40`, `40s`, `2m`).
    pub duration: &'a str,
}

/// The runs of the matrix, in a fixed order (scenario, fault, seed). `snapshot_seed` is the seed
/// a snapshot carries when the runs continue one (every run must use it).
pub fn plan(params: &Params, text: &MatrixText<'_>, snapshot_seed: Option<u64>) -> Result<Vec<RunSpec>> {
    let scenarios: Vec<Scenario> = if text.scenarios == "all" {
        SCENARIOS.to_vec()
    } else {
        text.scenarios
            .split(',')
            .map(|s| s.trim().parse())
            .collect::<Result<_, sim_core::Error>>()
            .map_err(anyhow::Error::msg)?
    };
    let fault_items: Vec<&str> = if text.faults == "all" {
        vec!["U0", "U1", "U2", "U3", "U4", "U5", "U6"]
    } else {
        text.faults.split(',').collect()
    };
    let faults: Vec<_> = fault_items
        .iter()
        .map(|f| sim_core::fault::parse_fault_arg(f.trim()))
        .collect::<Result<_, sim_core::Error>>()
        .map_err(|e| anyhow::anyhow!("--faults: {e}"))?;
    let seeds = match (text.seeds, snapshot_seed) {
        (None, None) => vec![1],
        (None, Some(s)) => vec![s],
        (Some(text), _) => grammar::parse_seeds(text).map_err(|e| anyhow::anyhow!("--seeds: {e}"))?,
    };
    if let Some(s) = snapshot_seed
        && let Some(other) = seeds.iter().find(|&&seed| seed != s)
    {
        bail!("--seeds: seed {other}: the snapshot carries seed {s} (its noise streams continue)");
    }
    let duration_ns =
        grammar::parse_duration_ns(text.duration).map_err(|e| anyhow::anyhow!("--duration: {e}"))?;
    let ticks = duration_ns / params.tick_ns();
    if ticks == 0 {
        bail!("--duration {} is shorter than one tick", text.duration);
    }
    let mut specs = Vec::new();
    for s in &scenarios {
        for f in &faults {
            for &seed in &seeds {
                specs.push(RunSpec { scenario: *s, faults: f.clone(), seed, ticks });
            }
        }
    }
    // Files are named by scenario, fault ids and seed: two runs that differ only in an onset or
    // a repeated seed would write one file (and the manifest would list it twice).
    let mut names = std::collections::HashSet::new();
    if let Some(twice) = specs.iter().map(RunSpec::stem).find(|n| !names.insert(n.clone())) {
        bail!("two runs of the matrix would both write {twice}: list each fault combination and seed once");
    }
    Ok(specs)
}
