//! `scraper-sim replay FILE [--verify] [--out DIR]`: re-runs a recording offline from its
//! inputs alone; `--verify` compares every recorded sample bit for bit; `--out` writes the
//! replay as a batch dataset, with what a detector published during the run (the recording's
//! `Alarm` records) as `alarms.csv` beside it, in the form `scraper-sim score --alarms` reads.
//!
//! `--mcap OUT.mcap` exports the replay as MCAP instead (src/mcap_export/from_recording.rs):
//! a damaged recording exits 2 unless `--partial`, which exports its intact prefix.
//!
//! `--verify` exits 0 only when every byte of the file was read and every recorded sample (and
//! the end record's state checksum) matches; 1 when a sample or the checksum differs; 2 when the
//! file is damaged or truncated, after verifying and reporting its intact prefix.

use crate::common::{CommonArgs, Mismatch};
use crate::dataset::manifest::{self, Manifest, RunEntry};
use crate::dataset::row::{self, HEADER};
use anyhow::{Context, Result, bail};
use clap::Args;
use sha2::{Digest, Sha256};
use sim_core::recording::{self, Record};
use sim_core::snapshot::Snapshot;
use sim_core::transducers::{CHANNEL_NAMES, CHANNELS, channel_specs};
use sim_core::{Command, Inputs, Simulation};
use std::collections::BTreeMap;
use std::io::{BufWriter, Write};
use std::path::PathBuf;

#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// The recording (`scraper-sim run --record FILE` or `scraper-hmi record FILE`).
    pub file: PathBuf,
    /// Compare every recorded sample bit for bit: exit 0 when all match and the file is whole,
    /// 1 at the first difference, 2 when the file is damaged (after verifying its intact prefix).
    #[arg(long)]
    pub verify: bool,
    /// Write the replay as a batch dataset (CSV + manifest.json) into this directory.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Keep every Nth tick in `--out`.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..))]
    pub every: u64,
    /// Export the replay as MCAP (samples, truth, status, events, alarms) into this file.
    #[arg(long, value_name = "OUT.mcap", conflicts_with_all = ["verify", "out"])]
    pub mcap: Option<PathBuf>,
    /// With `--mcap`: export the intact prefix of a truncated or corrupted recording (without
    /// it, a damaged recording is refused).
    #[arg(long, requires = "mcap")]
    pub partial: bool,
    /// Print the result as JSON.
    #[arg(long)]
    pub json: bool,
}

/// The first sample that differs.
struct Difference {
    tick: u64,
    channel: usize,
    recorded: f64,
    replayed: f64,
}

pub fn run(_common: &CommonArgs, args: &ReplayArgs) -> Result<()> {
    if let Some(out) = &args.mcap {
        return export_mcap(args, out);
    }
    let bytes = std::fs::read(&args.file).with_context(|| format!("cannot read {}", args.file.display()))?;
    let rec = recording::decode(&bytes).with_context(|| args.file.display().to_string())?;
    if let Some(d) = &rec.damage {
        eprintln!(
            "warning: {}: {d}; replaying the intact prefix (to tick {})",
            args.file.display(),
            rec.last_tick().map_or("none".into(), |t| t.to_string())
        );
    }
    let h = &rec.header;
    let mut sim = match &h.snapshot {
        Some(s) => {
            Snapshot::from_bytes(s).context("embedded snapshot")?.restore().context("embedded snapshot")?
        }
        None => Simulation::new(h.params.clone(), h.seed),
    };
    if sim.tick() != h.start_tick {
        bail!(
            "{}: header says start tick {}, its snapshot is at {}",
            args.file.display(),
            h.start_tick,
            sim.tick()
        );
    }
    let mut inputs: BTreeMap<u64, Vec<Command>> = BTreeMap::new();
    let mut samples: BTreeMap<u64, [f64; CHANNELS]> = BTreeMap::new();
    let mut alarms: BTreeMap<u64, (u8, u8)> = BTreeMap::new();
    let mut dropped = 0;
    let mut end = None;
    for r in &rec.records {
        match r {
            Record::Input { tick, command } => inputs.entry(*tick).or_default().push(*command),
            Record::Sample { tick, measured } => {
                samples.insert(*tick, *measured);
            }
            Record::Dropped { records, .. } => dropped += records,
            Record::End { last_tick, state_checksum } => end = Some((*last_tick, *state_checksum)),
            Record::Alarm { tick, alarm, fault_code, .. } => {
                alarms.insert(*tick, (*alarm, *fault_code));
            }
        }
    }
    if args.verify && !h.with_samples {
        bail!(
            "{}: recorded without samples (--record-samples): nothing to verify against",
            args.file.display()
        );
    }
    if args.verify && dropped > 0 {
        bail!(
            "{}: the writer dropped {dropped} records during the run: it cannot be verified",
            args.file.display()
        );
    }
    let last = rec.last_tick().unwrap_or(h.start_tick);
    let mut writer = match &args.out {
        Some(dir) => Some(DatasetWriter::create(dir, &args.file, h.seed)?),
        None => None,
    };
    let specs = channel_specs(&h.params);
    let empty = Vec::new();
    let mut verified = 0u64;
    let mut first_difference = None;
    for k in h.start_tick..=last {
        let cmds = inputs.get(&k).unwrap_or(&empty);
        let o = sim.step(&Inputs { commands: cmds });
        if let Some(w) = &mut writer
            && (o.tick + 1) % args.every == 0
        {
            w.rows += 1;
            row::write_row(&mut w.out, o, &specs)?;
        }
        if let Some(m) = samples.get(&k) {
            verified += 1;
            if first_difference.is_none()
                && let Some(c) = (0..CHANNELS).find(|&c| m[c].to_bits() != o.measured[c].to_bits())
            {
                first_difference =
                    Some(Difference { tick: k, channel: c, recorded: m[c], replayed: o.measured[c] });
                if args.verify && writer.is_none() {
                    break;
                }
            }
        }
    }
    if let Some(w) = writer {
        if !alarms.is_empty() {
            super::replay_alarms::write(&w.dir, &w.name, &alarms, h.start_tick..=last, args.every)?;
        }
        w.finish(&h.params)?;
    }
    // A clean recording ends with the node's state checksum: the replay must land on it too.
    let checksum_matches = end.map(|(last, sum)| sim.tick() == last + 1 && sim.state().checksum() == sum);
    if !args.json && end.is_none() && rec.damage.is_none() {
        eprintln!(
            "note: {}: no end record (the run did not stop cleanly, or was recorded by scraper-hmi)",
            args.file.display()
        );
    }
    let ticks = sim.tick() - h.start_tick;
    if args.json {
        let diff = first_difference.as_ref().map(|d| {
            serde_json::json!({"tick": d.tick, "channel": CHANNEL_NAMES[d.channel], "recorded": d.recorded, "replayed": d.replayed})
        });
        println!(
            "{}",
            serde_json::json!({"ticks": ticks, "samples_compared": verified, "identical": first_difference.is_none(),
                "first_difference": diff, "damage": rec.damage.as_ref().map(|d| d.to_string()),
                "end_checksum_matches": checksum_matches, "alarms": alarms.len()})
        );
    } else {
        println!("replayed {ticks} ticks; {verified} recorded samples compared");
        if !alarms.is_empty() {
            let raised = alarms.values().filter(|(a, _)| *a != 0).count();
            println!("{} detector verdicts recorded ({raised} alarms)", alarms.len());
        }
    }
    if let (true, Some(d)) = (args.verify, first_difference) {
        return Err(Mismatch(format!(
            "replay differs at tick {}, channel {}: recorded {:e} (0x{:016x}), replayed {:e} (0x{:016x})",
            d.tick,
            CHANNEL_NAMES[d.channel],
            d.recorded,
            d.recorded.to_bits(),
            d.replayed,
            d.replayed.to_bits()
        ))
        .into());
    }
    if args.verify && checksum_matches == Some(false) {
        return Err(Mismatch("replay ends with another state checksum than the recorded run".into()).into());
    }
    if let (true, Some(d)) = (args.verify, &rec.damage) {
        bail!(
            "{}: {d}: only the intact prefix ({verified} samples, to tick {}) was verified, and it matches",
            args.file.display(),
            rec.last_tick().map_or("none".into(), |t| t.to_string())
        );
    }
    if args.verify && !args.json {
        println!(
            "bit-identical: every recorded sample matches{}",
            if checksum_matches == Some(true) { ", and the final state checksum" } else { "" }
        );
    }
    Ok(())
}

/// The replay as a batch dataset: one CSV and a manifest.
struct DatasetWriter {
    dir: PathBuf,
    name: String,
    seed: u64,
    out: BufWriter<std::fs::File>,
    rows: u64,
}

impl DatasetWriter {
    fn create(dir: &std::path::Path, recording: &std::path::Path, seed: u64) -> Result<Self> {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        let stem = recording.file_stem().map_or("replay".into(), |s| s.to_string_lossy().into_owned());
        let name = format!("{stem}_seed{seed}.csv");
        let path = dir.join(&name);
        let file =
            std::fs::File::create(&path).with_context(|| format!("cannot create {}", path.display()))?;
        let mut out = BufWriter::with_capacity(1 << 20, file);
        writeln!(out, "{HEADER}")?;
        Ok(Self { dir: dir.to_path_buf(), name, seed, out, rows: 0 })
    }

    fn finish(mut self, params: &sim_core::Params) -> Result<()> {
        self.out.flush()?;
        drop(self.out);
        let path = self.dir.join(&self.name);
        let sha = manifest::hex(&Sha256::digest(std::fs::read(&path)?));
        let m = Manifest {
            tool: "scraper-sim",
            tool_version: env!("CARGO_PKG_VERSION"),
            params_sha256: manifest::params_hash(params),
            noise: params.transducers.noise_enabled,
            duration_s: self.rows as f64 * params.tick_ns() as f64 * 1e-9,
            every: 1,
            columns: HEADER.split(',').collect(),
            params: params.clone(),
            runs: vec![RunEntry {
                file: self.name,
                scenario: "replay".into(),
                fault: "see the fault column".into(),
                faults: vec![],
                seed: self.seed,
                rows: self.rows,
                sha256: sha,
            }],
        };
        let mpath = self.dir.join("manifest.json");
        std::fs::write(&mpath, serde_json::to_string_pretty(&m)? + "\n")
            .with_context(|| format!("cannot write {}", mpath.display()))?;
        Ok(())
    }
}

/// `--mcap`: the export, and one line (or JSON) saying what it wrote.
fn export_mcap(args: &ReplayArgs, out: &std::path::Path) -> Result<()> {
    let started = std::time::Instant::now();
    let s = crate::mcap_export::from_recording::export(&args.file, out, args.partial)?;
    let secs = started.elapsed().as_secs_f64();
    let c = &s.counts;
    if args.json {
        println!(
            "{}",
            serde_json::json!({"mcap": s.path, "ticks": s.ticks, "samples": c.samples, "truth": c.truth,
                "status": c.status, "events": c.events, "alarms": c.alarms, "bytes": s.bytes, "wall_s": secs})
        );
    } else {
        println!(
            "exported {} ticks, {} events, {} alarms → {} ({} bytes) in {secs:.2} s",
            s.ticks,
            c.events,
            c.alarms,
            s.path.display(),
            s.bytes
        );
    }
    Ok(())
}
