//! `scraper-hmi record FILE [--duration 60s]`: records a live session from outside the node.
//!
//! The node first writes a snapshot (its params, seed and whole state at tick T); the recording
//! starts from it, then takes every input the node latched from the `events` service (a fault's
//! end, ramp and drives from its label on the `truth` service) and every sample from `samples`.
//! `scraper-sim replay FILE --verify` re-runs it bit for bit.

use crate::cli::Cli;
use anyhow::{Context, Result, anyhow, bail};
use bus::catalog::Command;
use bus::catalog::recording::{self, Header, Record};
use bus::catalog::snapshot::Snapshot;
use bus::client::Bus;
use bus::convert::{WireError, event_command};
use bus::wire::*;
use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;
use std::time::{Duration, Instant};

pub fn run(cli: &Cli, file: &Path, duration: Duration, timeout: Duration) -> Result<()> {
    let bus = Bus::open_within(&cli.instance, timeout)?;
    // Subscribe before the snapshot is taken, so nothing after it is missed.
    let events = bus.events(8192)?;
    let samples = bus.samples(8192)?;
    let truth = bus.truth(8192)?;
    let snap_path = std::path::absolute(file)?.with_extension("snapshot-tmp");
    let text = snap_path.to_str().ok_or_else(|| anyhow!("path {} is not UTF-8", snap_path.display()))?;
    let req = HmiRequest::try_snapshot(text).map_err(|e| anyhow!("snapshot path {text}: {e}"))?;
    let mut hmi = bus.hmi()?;
    let reply = hmi.request(req, timeout.max(Duration::from_secs(10)))?;
    if reply.accepted != 1 {
        bail!("record refused: the node could not write its starting snapshot: {}", reply.reason_text());
    }
    let start = reply.tick;
    let bytes = std::fs::read(&snap_path)
        .with_context(|| format!("cannot read the snapshot {}", snap_path.display()))?;
    let _ = std::fs::remove_file(&snap_path);
    let snap = Snapshot::from_bytes(&bytes).context("the node's snapshot")?;
    let time_mode = bus.status(4)?.recv_timeout(timeout)?.map_or(TIME_REALTIME, |s| s.time_mode);
    let header = Header {
        tool_version: format!("scraper-hmi {}", env!("CARGO_PKG_VERSION")),
        params: snap.params.clone(),
        seed: snap.seed,
        start_tick: start,
        tick_ns: snap.params.tick_ns(),
        time_mode: crate::status::time_mode_name(time_mode).into(),
        control_mode: snap.state.control_mode,
        snapshot: Some(bytes),
        with_samples: true,
    };
    let mut out = std::fs::File::create(file).with_context(|| format!("cannot create {}", file.display()))?;
    out.write_all(&recording::encode_start(&header))?;

    let t0 = Instant::now();
    let mut pending_faults: Vec<(u64, Command)> = Vec::new();
    // Inputs and samples waiting to be written, by tick (inputs keep their order within one).
    let mut inputs: BTreeMap<u64, Vec<Command>> = BTreeMap::new();
    let mut labels: BTreeMap<u64, Truth> = BTreeMap::new();
    let mut block: Vec<Record> = Vec::new();
    let mut next_seq: Option<u64> = None;
    let (mut n_inputs, mut n_samples, mut lost) = (0u64, 0u64, 0u64);
    let (mut ebuf, mut sbuf, mut tbuf) = (Vec::new(), Vec::new(), Vec::new());
    let mut last_sample = start;
    loop {
        ebuf.clear();
        sbuf.clear();
        tbuf.clear();
        events.drain_into(&mut ebuf)?;
        truth.drain_into(&mut tbuf)?;
        samples.drain_into(&mut sbuf)?;
        for e in &ebuf {
            if let Some(n) = next_seq
                && e.seq > n
            {
                lost += e.seq - n;
                block.push(Record::Dropped { tick: e.tick, records: e.seq - n });
            }
            next_seq = Some(e.seq + 1);
            if e.tick < start {
                continue;
            }
            // Faults are completed from the truth labels below.
            match event_command(e) {
                Ok(c @ Command::InjectFault(_)) => pending_faults.push((e.tick, c)),
                Ok(c) => inputs.entry(e.tick).or_default().push(c),
                Err(WireError::NotACommand { .. }) => {}
                Err(err) => bail!("event {} (tick {}): {err}", e.seq, e.tick),
            }
        }
        for t in &tbuf {
            labels.insert(t.tick, *t);
        }
        // A fault injected at tick k is labelled in the truth of tick k: complete it from there.
        pending_faults.retain(|(k, c)| {
            let Some(t) = labels.get(k) else { return true };
            let Command::InjectFault(mut f) = *c else { return false };
            let l = &t.faults[f.kind.index()];
            if l.kind != 0 {
                f.activation.end_ns = l.end_ns;
                f.activation.ramp_ns = l.ramp_ns;
                f.drive_mask = l.drive_mask;
                f.target = bus::convert::fault_target::of_label(l).unwrap_or_default();
            }
            inputs.entry(*k).or_default().push(Command::InjectFault(f));
            false
        });
        for s in &sbuf {
            if s.tick < start {
                continue;
            }
            // Inputs of a tick go out before its sample.
            let ready: Vec<u64> = inputs.range(..=s.tick).map(|(k, _)| *k).collect();
            if pending_faults.iter().all(|(k, _)| *k > s.tick) {
                for k in ready {
                    for command in inputs.remove(&k).unwrap_or_default() {
                        block.push(Record::Input { tick: k, command });
                        n_inputs += 1;
                    }
                }
            }
            block.push(Record::Sample { tick: s.tick, measured: s.channels() });
            n_samples += 1;
            last_sample = s.tick;
        }
        labels.retain(|k, _| *k + 100 >= last_sample);
        if !block.is_empty() {
            out.write_all(&recording::encode_block(&block))?;
            out.flush()?;
            block.clear();
        }
        if t0.elapsed() >= duration {
            break;
        }
        if sbuf.is_empty() && !bus.node_alive() {
            eprintln!(
                "warning: the node on instance `{}` is gone; the recording ends at tick {last_sample}",
                cli.instance
            );
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    out.sync_all()?;
    if cli.json {
        println!(
            "{}",
            serde_json::json!({"file": file, "start_tick": start, "last_tick": last_sample,
            "inputs": n_inputs, "samples": n_samples, "lost_events": lost})
        );
    } else {
        println!(
            "recorded ticks {start}..={last_sample}: {n_inputs} inputs, {n_samples} samples → {}",
            file.display()
        );
    }
    if lost > 0 {
        bail!("{lost} events were lost (the recorder fell behind); the file says where");
    }
    Ok(())
}
