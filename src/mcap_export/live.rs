//! `scraper-sim run --record-mcap OUT.mcap`: a [`RecordTap`] on the node's writer thread. The
//! loop hands that thread its inputs and samples (as for `--record --record-samples`); the tap
//! steps its own copy of the simulation through them, which lands on the very same outputs
//! (the model is deterministic, and each sample is checked bit for bit against the one the
//! node published), and exports every tick as `replay --mcap` would. The loop never waits for
//! it: a tap that falls behind fills the loop's channel, records are dropped and counted, and
//! the file ends, complete and readable, at the last tick it could export.

use super::export::McapExport;
use super::from_recording::{header_extra, status_template};
use super::metadata::Provenance;
use crate::dataset::manifest;
use bus::channels::SOURCE_RECORDING;
use bus::recorder::RecordTap;
use bus::wire::Alarm;
use sha2::{Digest, Sha256};
use sim_core::recording::{Header, Record};
use sim_core::{Command, FaultSpec, Inputs, Simulation};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The tap, before and after its start.
pub struct LiveMcap {
    path: PathBuf,
    scenario: String,
    faults: Vec<FaultSpec>,
    state: Option<State>,
    /// Why the export stopped early (the file keeps every tick before).
    stopped: Option<String>,
}

struct State {
    sim: Simulation,
    export: McapExport,
    pending: BTreeMap<u64, Vec<Command>>,
}

impl LiveMcap {
    pub fn new(path: &Path, scenario: String, faults: Vec<FaultSpec>) -> Self {
        Self { path: path.to_path_buf(), scenario, faults, state: None, stopped: None }
    }

    fn handle(&mut self, r: &Record, now_ns: u64) -> anyhow::Result<()> {
        let Some(s) = self.state.as_mut() else { return Ok(()) };
        match r {
            Record::Input { tick, command } => s.pending.entry(*tick).or_default().push(*command),
            Record::Sample { tick, measured } => {
                s.step_to(*tick, now_ns)?;
                let mine = &s.sim.outputs().measured;
                if let Some(c) = (0..mine.len()).find(|&c| mine[c].to_bits() != measured[c].to_bits()) {
                    anyhow::bail!("tick {tick}: channel {c} differs from the published sample");
                }
            }
            Record::Alarm { tick, alarm, fault_code, score } => {
                let a = Alarm {
                    tick: *tick,
                    score: *score,
                    alarm: *alarm,
                    fault_code: *fault_code,
                    ..Default::default()
                };
                s.export.alarm(&a, Some(now_ns))?;
            }
            Record::Dropped { tick, records } => {
                anyhow::bail!(
                    "the loop dropped {records} records before tick {tick} (the writer fell behind)"
                )
            }
            Record::End { last_tick, .. } => s.step_to(*last_tick, now_ns)?,
        }
        Ok(())
    }
}

impl State {
    /// Steps and exports every tick up to `tick`, with the inputs received for them.
    fn step_to(&mut self, tick: u64, now_ns: u64) -> anyhow::Result<()> {
        while self.sim.tick() <= tick {
            let cmds = self.pending.remove(&self.sim.tick()).unwrap_or_default();
            self.sim.step(&Inputs { commands: &cmds });
            self.export.tick(&self.sim, &cmds, Some(now_ns))?;
        }
        Ok(())
    }
}

fn unix_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX))
}

impl RecordTap for LiveMcap {
    fn start(&mut self, h: &Header) -> std::io::Result<()> {
        let sim = super::from_recording::start(h).map_err(std::io::Error::other)?;
        let mut export = McapExport::create(&self.path, status_template(h), SOURCE_RECORDING)
            .map_err(std::io::Error::other)?;
        let prov = Provenance {
            params: &h.params,
            seed: h.seed,
            scenario: self.scenario.clone(),
            faults: self.faults.clone(),
            source: "run",
            recording: None,
            extra: header_extra(h),
        };
        for (name, map) in prov.records() {
            export.metadata(name, map).map_err(std::io::Error::other)?;
        }
        export.start_from(&sim);
        self.state = Some(State { sim, export, pending: BTreeMap::new() });
        Ok(())
    }

    fn records(&mut self, records: &[Record]) {
        let now = unix_ns();
        for r in records {
            if self.stopped.is_some() {
                return;
            }
            if let Err(e) = self.handle(r, now) {
                self.stopped = Some(e.to_string());
            }
        }
    }

    fn finish(self: Box<Self>, recording: Option<&Path>) -> Result<String, String> {
        let Some(mut s) = self.state else { return Err("never started".into()) };
        let mut stopped = self.stopped;
        // The run's own recording, when it wrote one, so the export can be traced to it.
        if let Some(p) = recording {
            let named = std::fs::read(p).map_err(anyhow::Error::from).and_then(|bytes| {
                let sha = manifest::hex(&Sha256::digest(&bytes));
                let file =
                    p.file_name().map_or_else(|| p.display().to_string(), |n| n.to_string_lossy().into());
                s.export.metadata(
                    "recording",
                    BTreeMap::from([("recording".to_owned(), file), ("recording_sha256".to_owned(), sha)]),
                )
            });
            if let Err(e) = named {
                stopped.get_or_insert(format!("cannot name the recording: {e}"));
            }
        }
        let ticks_before = s.sim.tick();
        let summary = s.export.finish().map_err(|e| format!("{e:#}"))?;
        let line = format!(
            "{}: {} ticks, {} events, {} alarms, {} bytes",
            summary.path.display(),
            summary.ticks,
            summary.counts.events,
            summary.counts.alarms,
            summary.bytes
        );
        match stopped {
            None => Ok(line),
            Some(why) => Err(format!("{line}; stopped before tick {ticks_before}: {why}")),
        }
    }
}
