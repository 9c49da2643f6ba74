//! The soak's own subscriber: a thread that keeps up with every sample and status, counting
//! sequence gaps and noting trips, heartbeats and the node's wake-up gaps (from the publication
//! times of its samples) for the supervisor, and taking the loop-health snapshots (the node's
//! beside the bare loop's) on its own clock, so that the supervisor's checks never delay them.

use super::bare::{BareProbe, GAP_NOTE_NS, Gap};
use super::report::HealthPoint;
use bus::client::Bus;
use bus::wire::{Sample, Status};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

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
    /// The node's wake-up gaps of more than [`GAP_NOTE_NS`] beyond its period (in realtime at
    /// speed 1, between consecutive ticks), by the publication times of its samples.
    pub node_gaps: Vec<Gap>,
    prev_wall_ns: u64,
    /// Loop-health snapshots, once [`Watcher::snapshot_every`] has started them.
    pub health: Vec<HealthPoint>,
    snapshots: Option<Snapshots>,
}

/// When the watcher snapshots loop health.
#[derive(Debug)]
struct Snapshots {
    t0: Instant,
    every: Duration,
    next: Duration,
    bare: BareProbe,
    /// The node's and the bare loop's cpus, and their steal time at the start (ms).
    cpus: [usize; 2],
    steal0_ms: Option<[f64; 2]>,
}

/// Steal time of the two cpus, ms.
fn steal(cpus: [usize; 2]) -> Option<[f64; 2]> {
    Some([super::steal::steal_ms(cpus[0])?, super::steal::steal_ms(cpus[1])?])
}

impl Seen {
    /// A snapshot now (from the first status that has measured a tick on), whether due or not.
    pub fn snapshot(&mut self) {
        let Some(p) = &self.snapshots else { return };
        let t_s = p.t0.elapsed().as_secs_f64();
        if let Some(mut h) = self.status.and_then(|s| HealthPoint::of(t_s, &s)) {
            // Before its first wake-up the bare loop has measured nothing.
            h.bare = Some(p.bare.health()).filter(|b| b.ticks > 0);
            h.steal_ms = steal(p.cpus).zip(p.steal0_ms).map(|(s, s0)| [s[0] - s0[0], s[1] - s0[1]]);
            self.health.push(h);
        }
    }

    fn snapshot_if_due(&mut self) {
        let Some(p) = &mut self.snapshots else { return };
        let now = p.t0.elapsed();
        if now < p.next {
            return;
        }
        while p.next <= now {
            p.next += p.every;
        }
        self.snapshot();
    }
}

/// Longest list of the node's gaps kept.
const NODE_GAPS_KEPT: usize = 100_000;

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
                    note_sample(&mut s, x, per_s, tick_ns);
                }
                for x in &tbuf {
                    note_status(&mut s, x);
                }
                s.snapshot_if_due();
                drop(s);
                std::thread::sleep(Duration::from_millis(1));
            }
        });
        ready_rx.recv().map_err(|_| anyhow::anyhow!("the watcher thread died"))??;
        Ok(Self { seen, stop, thread: Some(thread) })
    }

    /// Snapshots loop health now and then every `every` from `t0`, the bare loop's beside the
    /// node's, with the steal time of their cpus (`cpus`: the node's, the bare loop's).
    pub fn snapshot_every(&self, t0: Instant, every: Duration, bare: BareProbe, cpus: [usize; 2]) {
        let mut s = self.seen.lock().expect("watch lock");
        s.snapshots = Some(Snapshots { t0, every, next: Duration::ZERO, bare, cpus, steal0_ms: steal(cpus) });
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

fn note_sample(s: &mut Seen, x: &Sample, per_s: u64, tick_ns: u64) {
    let paced = s.status.is_some_and(|st| st.time_mode == bus::wire::TIME_REALTIME && st.speed == 1.0);
    if paced && s.first_tick.is_some() && x.tick == s.last_tick + 1 && s.prev_wall_ns > 0 {
        let beyond_ns = x.wall_time_ns.saturating_sub(s.prev_wall_ns).saturating_sub(tick_ns);
        if beyond_ns > GAP_NOTE_NS && s.node_gaps.len() < NODE_GAPS_KEPT {
            s.node_gaps.push(Gap { from_ns: s.prev_wall_ns, beyond_ns });
        }
    }
    s.prev_wall_ns = x.wall_time_ns;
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
