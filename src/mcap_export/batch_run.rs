//! `scraper-sim batch --format mcap`: one run of the matrix as an MCAP file, stepped exactly as
//! its CSV would be (the same `dataset::run` timeline), so the two hold the same values.

use super::export::McapExport;
use super::metadata::Provenance;
use crate::dataset::manifest::{self, FaultEntry, RunEntry};
use crate::dataset::run::{self, RunSpec};
use anyhow::{Context, Result};
use bus::wire::{SOURCE_TIMELINE, Status, TIME_AFAP};
use sha2::{Digest, Sha256};
use sim_core::snapshot::Snapshot;
use sim_core::{Params, Simulation};
use std::collections::BTreeMap;
use std::path::Path;

/// Writes `<stem>.mcap` into `out` and returns its manifest entry (`rows`: ticks whose outputs
/// were kept).
pub fn write_run(
    params: &Params,
    snapshot: Option<&Snapshot>,
    spec: &RunSpec,
    out: &Path,
    every: u64,
) -> Result<RunEntry> {
    let name = format!("{}.mcap", spec.stem());
    let path = out.join(&name);
    let sim = match snapshot {
        Some(s) => s.clone().restore().context("the snapshot")?,
        None => Simulation::new(params.clone(), spec.seed),
    };
    let status =
        Status { tick_ns: sim.tick_ns(), seed: spec.seed, time_mode: TIME_AFAP, ..Default::default() };
    let mut x = McapExport::create(&path, status, SOURCE_TIMELINE)?;
    x.keep_every(every);
    let prov = Provenance {
        params: sim.params(),
        seed: spec.seed,
        scenario: spec.scenario.id.to_string(),
        faults: spec.faults.clone(),
        source: "batch",
        recording: None,
        extra: BTreeMap::from([
            ("start_tick".to_owned(), sim.tick().to_string()),
            ("ticks".to_owned(), spec.ticks.to_string()),
            ("every".to_owned(), every.to_string()),
            ("from_snapshot".to_owned(), snapshot.is_some().to_string()),
        ]),
    };
    for (n, map) in prov.records() {
        x.metadata(n, map)?;
    }
    x.start_from(&sim);
    run::simulate_with(sim, spec, |sim, cmds| x.tick(sim, cmds, None).map_err(std::io::Error::other))
        .with_context(|| format!("cannot write {}", path.display()))?;
    let s = x.finish()?;
    let bytes = std::fs::read(&path).with_context(|| format!("cannot read back {}", path.display()))?;
    Ok(RunEntry {
        file: name,
        scenario: spec.scenario.id.to_string(),
        fault: spec.fault_label(),
        faults: spec.faults.iter().map(FaultEntry::of).collect(),
        seed: spec.seed,
        rows: s.counts.samples,
        sha256: manifest::hex(&Sha256::digest(&bytes)),
    })
}
