//! One MCAP file being written: the channels registered with their schemas, then per tick the
//! events of its commands and trips, its sample, truth and status.

use anyhow::{Context, Result};
use bus::channels::{self, ALARMS, EVENTS, SAMPLES, STATUS, TRUTH};
use bus::convert;
use bus::wire::{Alarm, DRIVES, Event, SOURCE_CONTROLLER, SOURCE_NODE, Status};
use mcap::records::{MessageHeader, Metadata};
use sim_core::switchgear::Trip;
use sim_core::{Command, Simulation, Verdict};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// Messages written per channel, in `bus::channels::ALL` order.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Counts {
    pub samples: u64,
    pub truth: u64,
    pub status: u64,
    pub events: u64,
    pub alarms: u64,
}

/// What an export wrote.
#[derive(Debug, Clone)]
pub struct ExportSummary {
    pub path: PathBuf,
    pub ticks: u64,
    pub counts: Counts,
    pub bytes: u64,
}

pub struct McapExport {
    writer: mcap::Writer<BufWriter<File>>,
    path: PathBuf,
    /// Channel ids and next sequence numbers, by `CHANNELS` index.
    ids: [u16; 5],
    seq: [u32; 5],
    counts: Counts,
    tick_ns: u64,
    /// The status fields the model does not know (tick period, seed, time mode).
    status: Status,
    prev_trips: [Option<Trip>; DRIVES],
    ticks: u64,
    /// Where the commands of the run came from, when the source does not say (a recording
    /// keeps the commands, not their senders).
    command_source: u8,
    /// Keep the sample, truth and status of every Nth tick (as `batch --every`); events are
    /// all kept.
    every: u64,
}

/// Index of a topic in `bus::channels::ALL`.
fn index(topic: &str) -> usize {
    channels::ALL.iter().position(|c| c.topic == topic).expect("a known topic")
}

impl McapExport {
    /// Creates `path` and registers every channel. `status` carries `tick_ns`, `seed` and
    /// `time_mode`; `command_source` is the `SOURCE_*` of commands other than controller
    /// frames and the node's own.
    pub fn create(path: &Path, status: Status, command_source: u8) -> Result<Self> {
        let file = File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
        let mut writer = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            // One thread: the node's writer and the batch workers must not spawn more.
            .compression_threads(0)
            .profile("")
            .library(concat!("scraper-sim ", env!("CARGO_PKG_VERSION")))
            .create(BufWriter::with_capacity(1 << 20, file))
            .with_context(|| format!("cannot write {}", path.display()))?;
        let mut ids = [0; 5];
        for (i, c) in channels::ALL.iter().enumerate() {
            let schema = channels::schema(c.topic).expect("every channel has a schema");
            let schema_id = writer.add_schema(c.schema_name, channels::SCHEMA_ENCODING, &schema)?;
            ids[i] = writer.add_channel(schema_id, c.topic, channels::MESSAGE_ENCODING, &BTreeMap::new())?;
        }
        Ok(Self {
            writer,
            path: path.to_path_buf(),
            ids,
            seq: [0; 5],
            counts: Counts::default(),
            tick_ns: status.tick_ns,
            status,
            prev_trips: [None; DRIVES],
            ticks: 0,
            command_source,
            every: 1,
        })
    }

    /// Sets what the first tick's trips are compared with (an export that starts from a
    /// snapshot must not report the trips already latched in it).
    pub fn start_from(&mut self, sim: &Simulation) {
        self.prev_trips = sim.outputs().trips;
    }

    /// Keeps the outputs of every `every`th tick only (the ticks whose index + 1 it divides,
    /// the rows `batch --every` keeps).
    pub fn keep_every(&mut self, every: u64) {
        self.every = every.max(1);
    }

    /// One metadata record (`name` → string map).
    pub fn metadata(&mut self, name: &str, map: BTreeMap<String, String>) -> Result<()> {
        self.writer.write_metadata(&Metadata { name: name.into(), metadata: map })?;
        Ok(())
    }

    fn write(&mut self, topic: &str, log_time: u64, publish_time: u64, v: &serde_json::Value) -> Result<()> {
        let i = index(topic);
        let header = MessageHeader { channel_id: self.ids[i], sequence: self.seq[i], log_time, publish_time };
        self.seq[i] = self.seq[i].wrapping_add(1);
        self.writer.write_to_known_channel(&header, &channels::to_bytes(v))?;
        Ok(())
    }

    fn event(&mut self, e: Event, publish_ns: Option<u64>) -> Result<()> {
        let e = Event { seq: self.counts.events, ..e };
        let t = channels::log_time_ns(e.tick, self.tick_ns);
        self.write(EVENTS, t, publish_ns.unwrap_or(t), &channels::event_json(&e))?;
        self.counts.events += 1;
        Ok(())
    }

    /// The tick `sim` just stepped with `commands` (in apply order): their events, the trips
    /// that latched, then its sample, truth and status. `publish_ns`: wall time (ns since the
    /// Unix epoch) where known, else the log time is used.
    pub fn tick(&mut self, sim: &Simulation, commands: &[Command], publish_ns: Option<u64>) -> Result<()> {
        let o = sim.outputs();
        let k = o.tick;
        for (i, c) in commands.iter().enumerate() {
            let v = o.verdicts().get(i).copied().unwrap_or(Verdict::Accepted);
            let source = match c {
                Command::Control(_) => SOURCE_CONTROLLER,
                Command::WatchdogExpired | Command::ControllerAlive => SOURCE_NODE,
                _ => self.command_source,
            };
            self.event(convert::command_event(c, &v, k, source, 0), publish_ns)?;
        }
        for (d, trip) in o.trips.iter().enumerate() {
            if let (None, Some(t)) = (self.prev_trips[d], *trip) {
                let e = convert::trip_event(d, &t);
                self.event(e, publish_ns)?;
            }
        }
        self.prev_trips = o.trips;
        self.ticks += 1;
        if !(k + 1).is_multiple_of(self.every) {
            return Ok(());
        }
        let t = channels::log_time_ns(k, self.tick_ns);
        let p = publish_ns.unwrap_or(t);
        self.write(SAMPLES, t, p, &channels::sample_json(&convert::sample(o, 0)))?;
        self.write(TRUTH, t, p, &channels::truth_json(&convert::truth(o, sim.faults(), sim.tick_ns())))?;
        let mut status = self.status;
        convert::fill_status(&mut status, o);
        self.write(STATUS, t, p, &channels::status_json(&status))?;
        self.counts.samples += 1;
        self.counts.truth += 1;
        self.counts.status += 1;
        Ok(())
    }

    /// A detector's verdict on a tick.
    pub fn alarm(&mut self, a: &Alarm, publish_ns: Option<u64>) -> Result<()> {
        let t = channels::log_time_ns(a.tick, self.tick_ns);
        self.write(ALARMS, t, publish_ns.unwrap_or(t), &channels::alarm_json(a))?;
        self.counts.alarms += 1;
        Ok(())
    }

    /// Writes the summary section and closes the file.
    pub fn finish(mut self) -> Result<ExportSummary> {
        let path = self.path.clone();
        let what = || format!("cannot write {}", path.display());
        self.writer.finish().with_context(what)?;
        let (ticks, counts) = (self.ticks, self.counts);
        self.writer.into_inner().flush().with_context(what)?;
        let bytes = std::fs::metadata(&path).map_or(0, |m| m.len());
        Ok(ExportSummary { path, ticks, counts, bytes })
    }
}
