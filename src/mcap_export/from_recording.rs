//! `scraper-sim replay REC --mcap OUT.mcap [--partial]`: re-runs a recording (the node's or
//! the HMI's: one format) from its inputs and exports every tick. A damaged recording is
//! refused unless `--partial`, which exports its intact prefix and says so in the metadata.

use super::export::{ExportSummary, McapExport};
use super::metadata::Provenance;
use crate::dataset::manifest;
use anyhow::{Context, Result, bail};
use bus::channels::SOURCE_RECORDING;
use bus::wire::{Alarm, CONTROL_REMOTE, Status, TIME_AFAP, TIME_LOCKSTEP, TIME_PAUSED, TIME_REALTIME};
use sha2::{Digest, Sha256};
use sim_core::recording::{self, Header, Record, Recording};
use sim_core::snapshot::Snapshot;
use sim_core::{Command, Inputs, Simulation};
use std::collections::BTreeMap;
use std::path::Path;

/// The simulation a recording starts from: its snapshot, or its params and seed.
pub fn start(h: &Header) -> Result<Simulation> {
    let sim = match &h.snapshot {
        Some(s) => Snapshot::from_bytes(s).and_then(Snapshot::restore).context("embedded snapshot")?,
        None => Simulation::new(h.params.clone(), h.seed),
    };
    if sim.tick() != h.start_tick {
        bail!("header says start tick {}, its snapshot is at {}", h.start_tick, sim.tick());
    }
    Ok(sim)
}

/// The status fields a recording's header knows.
pub fn status_template(h: &Header) -> Status {
    Status {
        tick_ns: h.tick_ns,
        seed: h.seed,
        time_mode: match h.time_mode.as_str() {
            "afap" => TIME_AFAP,
            "lockstep" => TIME_LOCKSTEP,
            "paused" => TIME_PAUSED,
            _ => TIME_REALTIME,
        },
        control_mode: u8::from(h.control_mode == sim_core::ControlMode::Remote) * CONTROL_REMOTE,
        ..Default::default()
    }
}

/// The header's facts as metadata.
pub fn header_extra(h: &Header) -> BTreeMap<String, String> {
    BTreeMap::from([
        ("recorded_by".to_owned(), h.tool_version.clone()),
        ("start_tick".to_owned(), h.start_tick.to_string()),
        ("time_mode".to_owned(), h.time_mode.clone()),
        ("control_mode".to_owned(), format!("{:?}", h.control_mode).to_lowercase()),
        ("from_snapshot".to_owned(), h.snapshot.is_some().to_string()),
    ])
}

/// The faults a recording's inputs inject, in order.
pub fn injected(records: &[Record]) -> Vec<sim_core::FaultSpec> {
    records
        .iter()
        .filter_map(|r| match r {
            Record::Input { command: Command::InjectFault(f), .. } => Some(*f),
            _ => None,
        })
        .collect()
}

/// Exports the recording at `file` into `out`.
pub fn export(file: &Path, out: &Path, partial: bool) -> Result<ExportSummary> {
    let name = file.display().to_string();
    let bytes = std::fs::read(file).with_context(|| format!("cannot read {name}"))?;
    let rec = recording::decode(&bytes).with_context(|| name.clone())?;
    if let Some(d) = &rec.damage {
        if !partial {
            bail!("{name}: {d} (--partial exports the intact prefix)");
        }
        eprintln!(
            "warning: {name}: {d}; exporting the intact prefix (to tick {})",
            rec.last_tick().map_or("none".into(), |t| t.to_string())
        );
    }
    let sha = manifest::hex(&Sha256::digest(&bytes));
    let file_name = file.file_name().map_or(name.clone(), |n| n.to_string_lossy().into_owned());
    write(&rec, (file_name, sha), out).with_context(|| name.clone())
}

fn write(rec: &Recording, source: (String, String), out: &Path) -> Result<ExportSummary> {
    let h = &rec.header;
    let mut sim = start(h)?;
    let mut inputs: BTreeMap<u64, Vec<Command>> = BTreeMap::new();
    let mut alarms: BTreeMap<u64, Vec<Alarm>> = BTreeMap::new();
    for r in &rec.records {
        match r {
            Record::Input { tick, command } => inputs.entry(*tick).or_default().push(*command),
            Record::Alarm { tick, alarm, fault_code, score } => {
                let a = Alarm {
                    tick: *tick,
                    score: *score,
                    alarm: *alarm,
                    fault_code: *fault_code,
                    ..Default::default()
                };
                alarms.entry(*tick).or_default().push(a);
            }
            Record::Sample { .. } | Record::Dropped { .. } | Record::End { .. } => {}
        }
    }
    let mut extra = header_extra(h);
    extra.insert("complete".into(), rec.is_complete().to_string());
    if let Some(d) = &rec.damage {
        extra.insert("damage".into(), d.to_string());
    }
    let dropped: u64 =
        rec.records.iter().map(|r| if let Record::Dropped { records, .. } = r { *records } else { 0 }).sum();
    extra.insert("dropped_records".into(), dropped.to_string());
    let prov = Provenance {
        params: &h.params,
        seed: h.seed,
        scenario: "not kept in recordings (its commands are on /scraper/events)".into(),
        faults: injected(&rec.records),
        source: "recording",
        recording: Some(source),
        extra,
    };
    let mut x = McapExport::create(out, status_template(h), SOURCE_RECORDING)?;
    for (name, map) in prov.records() {
        x.metadata(name, map)?;
    }
    x.start_from(&sim);
    let empty = Vec::new();
    let last = rec.last_tick();
    if let Some(last) = last {
        for k in h.start_tick..=last {
            let cmds = inputs.get(&k).unwrap_or(&empty);
            sim.step(&Inputs { commands: cmds });
            x.tick(&sim, cmds, None)?;
            for a in alarms.get(&k).unwrap_or(&Vec::new()) {
                x.alarm(a, None)?;
            }
        }
    }
    x.finish()
}
