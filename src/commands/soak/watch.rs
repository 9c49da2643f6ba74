//! The soak's own subscriber: a thread that keeps up with every sample and status, counting
//! sequence gaps and noting trips, heartbeats and loop health for the supervisor.

use bus::client::Bus;
use bus::wire::{Sample, Status};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// A trip the plant latched, as seen in the status stream.
#[derive(Debug, Clone, serde::Serialize)]
pub struct SeenTrip {
    pub tick: u64,
    pub drive: usize,
    pub kind: &'static str,
    pub value: f64,
}

/// What the watcher has seen so far.
#[derive(Debug, Default)]
pub struct Seen {
    pub samples: u64,
    pub first_tick: Option<u64>,
    pub last_tick: u64,
    /// Ticks missing between consecutive samples.
    pub gaps: u64,
    /// Per second of sim time: samples received.
    pub per_second: Vec<u64>,
    pub status: Option<Status>,
    pub statuses: u64,
    /// Tick of the latest status whose controller heartbeat changed.
    pub heartbeat_tick: Option<u64>,
    last_heartbeat: u64,
    last_trip_codes: [u8; 3],
    pub trips: Vec<SeenTrip>,
    pub error: Option<String>,
}

pub struct Watcher {
    pub seen: Arc<Mutex<Seen>>,
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Watcher {
    pub fn start(instance: &str, tick_ns: u64) -> anyhow::Result<Self> {
        let seen = Arc::new(Mutex::new(Seen::default()));
        let stop = Arc::new(AtomicBool::new(false));
        let (s2, stop2) = (seen.clone(), stop.clone());
        let per_s = (1_000_000_000 / tick_ns).max(1);
        let (ready_tx, ready_rx) = std::sync::mpsc::channel();
        let instance = instance.to_string();
        // iceoryx2 ports are not Send: the thread opens its own.
        let thread = std::thread::spawn(move || {
            let opened = Bus::open(&instance).and_then(|b| Ok((b.samples(8192)?, b.status(8192)?, b)));
            let (samples, status, _bus) = match opened {
                Ok(x) => {
                    let _ = ready_tx.send(Ok(()));
                    x
                }
                Err(e) => {
                    let _ = ready_tx.send(Err(e));
                    return;
                }
            };
            let (mut sbuf, mut tbuf): (Vec<Sample>, Vec<Status>) =
                (Vec::with_capacity(8192), Vec::with_capacity(8192));
            while !stop2.load(Ordering::Relaxed) {
                sbuf.clear();
                tbuf.clear();
                let r = samples.drain_into(&mut sbuf).and_then(|_| status.drain_into(&mut tbuf));
                let mut s = s2.lock().expect("watch lock");
                if let Err(e) = r {
                    s.error = Some(e.to_string());
                }
                for x in &sbuf {
                    note_sample(&mut s, x, per_s);
                }
                for x in &tbuf {
                    note_status(&mut s, x);
                }
                drop(s);
                std::thread::sleep(Duration::from_millis(1));
            }
        });
        ready_rx.recv().map_err(|_| anyhow::anyhow!("the watcher thread died"))??;
        Ok(Self { seen, stop, thread: Some(thread) })
    }

    pub fn stop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for Watcher {
    fn drop(&mut self) {
        self.stop();
    }
}

fn note_sample(s: &mut Seen, x: &Sample, per_s: u64) {
    match s.first_tick {
        None => s.first_tick = Some(x.tick),
        Some(_) if x.tick > s.last_tick + 1 => s.gaps += x.tick - s.last_tick - 1,
        Some(_) => {}
    }
    s.last_tick = x.tick;
    s.samples += 1;
    let sec = (x.tick / per_s) as usize;
    if s.per_second.len() <= sec {
        s.per_second.resize(sec + 1, 0);
    }
    s.per_second[sec] += 1;
}

fn note_status(s: &mut Seen, x: &Status) {
    s.statuses += 1;
    if x.controller_heartbeat != s.last_heartbeat {
        s.last_heartbeat = x.controller_heartbeat;
        s.heartbeat_tick = Some(x.tick);
    }
    for (d, ds) in x.drives.iter().enumerate() {
        if ds.trip_code != 0 && s.last_trip_codes[d] == 0 {
            let kind =
                sim_core::switchgear::TripKind::from_code(ds.trip_code).map_or("unknown", |k| k.name());
            s.trips.push(SeenTrip { tick: ds.trip_tick, drive: d, kind, value: ds.trip_value });
        }
        s.last_trip_codes[d] = ds.trip_code;
    }
    s.status = Some(*x);
}
