//! The node's helper thread: everything the loop thread must not do. It receives one record per
//! tick (and log notes) over a bounded channel, keeps the HDR histograms of lateness, compute and
//! cycle time, publishes their percentiles back to the loop through atomics about every 100 ms,
//! prints the log notes, and turns SIGINT/SIGTERM into the loop's stop flag.

use crate::wire::{MAX, P50, P99, P999};
use crossbeam_channel::{Receiver, Sender, TrySendError};
use hdrhistogram::Histogram;
use iceoryx2_bb_posix::signal::SignalHandler;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// One tick's timing, ns.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct TickRecord {
    pub lateness_ns: u64,
    pub compute_ns: u64,
    /// 0 for the first tick (no previous wake-up).
    pub cycle_ns: u64,
}

/// Something worth a line on stderr, formatted by the helper.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Note {
    WatchdogExpired {
        tick: u64,
        silent_ms: u64,
    },
    ControllerAlive {
        tick: u64,
    },
    Trip {
        tick: u64,
        drive: u8,
        kind: &'static str,
        value: f64,
    },
    NumericalFault {
        tick: u64,
    },
    /// Skipped deadlines in one go.
    Missed {
        tick: u64,
        count: u64,
    },
    /// Lockstep: no controller command for `tick` within the timeout (the first of a streak).
    LockstepTimeout {
        tick: u64,
        timeout_ms: u64,
    },
    /// Lockstep: a controller command released a tick again after timeouts.
    LockstepResumed {
        tick: u64,
        timeouts: u64,
    },
    /// The recording's writer fell behind: `count` records dropped before `tick`.
    RecordingDropped {
        tick: u64,
        count: u64,
    },
}

enum Msg {
    Tick(TickRecord),
    Note(Note),
    Stop,
}

/// p50, p99, p99.9 and max of one figure, ns.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Stats {
    pub p50: u64,
    pub p99: u64,
    pub p999: u64,
    pub max: u64,
    pub mean: f64,
    pub count: u64,
}

impl Stats {
    fn of(h: &Histogram<u64>) -> Self {
        if h.is_empty() {
            return Self::default();
        }
        Self {
            p50: h.value_at_quantile(0.5),
            p99: h.value_at_quantile(0.99),
            p999: h.value_at_quantile(0.999),
            max: h.max(),
            mean: h.mean(),
            count: h.len(),
        }
    }

    pub fn as_array(&self) -> [u64; 4] {
        let mut a = [0; 4];
        a[P50] = self.p50;
        a[P99] = self.p99;
        a[P999] = self.p999;
        a[MAX] = self.max;
        a
    }
}

/// The three histograms' figures.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct HealthStats {
    pub lateness: Stats,
    pub compute: Stats,
    pub cycle: Stats,
}

/// Percentiles shared with the loop thread (written by the helper, read for `Status`).
#[derive(Debug, Default)]
pub struct SharedHealth {
    lateness: [AtomicU64; 4],
    compute: [AtomicU64; 4],
    cycle: [AtomicU64; 4],
    dropped: AtomicU64,
}

impl SharedHealth {
    fn store(&self, s: &HealthStats) {
        for (dst, src) in [(&self.lateness, s.lateness), (&self.compute, s.compute), (&self.cycle, s.cycle)] {
            for (d, v) in dst.iter().zip(src.as_array()) {
                d.store(v, Ordering::Relaxed);
            }
        }
    }

    /// `(lateness, compute, cycle)` as `[p50, p99, p99.9, max]`.
    pub fn load(&self) -> ([u64; 4], [u64; 4], [u64; 4]) {
        let l = |a: &[AtomicU64; 4]| std::array::from_fn(|i| a[i].load(Ordering::Relaxed));
        (l(&self.lateness), l(&self.compute), l(&self.cycle))
    }

    /// Records lost because the channel was full.
    pub fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }
}

/// The loop thread's end of the helper: non-blocking sends only.
pub struct HealthSender {
    tx: Sender<Msg>,
    shared: Arc<SharedHealth>,
}

impl HealthSender {
    /// Sends a tick record; a full channel drops it and counts (never blocks).
    #[inline]
    pub fn tick(&self, r: TickRecord) {
        if let Err(TrySendError::Full(_)) = self.tx.try_send(Msg::Tick(r)) {
            self.shared.dropped.fetch_add(1, Ordering::Relaxed);
        }
    }

    #[inline]
    pub fn note(&self, n: Note) {
        let _ = self.tx.try_send(Msg::Note(n));
    }

    pub fn shared(&self) -> &SharedHealth {
        &self.shared
    }
}

/// The helper thread and its handles.
pub struct Helper {
    handle: Option<JoinHandle<HealthStats>>,
    tx: Sender<Msg>,
}

/// Records the channel holds: a few seconds of ticks at 1 kHz.
const CHANNEL_CAPACITY: usize = 8192;
const PUBLISH_EVERY: Duration = Duration::from_millis(100);
const POLL_EVERY: Duration = Duration::from_millis(10);

fn histogram() -> Histogram<u64> {
    // 1 ns … 60 s at 3 significant figures; values above saturate.
    Histogram::new_with_bounds(1, 60_000_000_000, 3).expect("valid histogram bounds")
}

/// Starts the helper. `stop` is set on SIGINT or SIGTERM; `quiet` drops the notes.
pub fn start(stop: Arc<AtomicBool>, quiet: bool) -> std::io::Result<(Helper, HealthSender)> {
    let (tx, rx) = crossbeam_channel::bounded(CHANNEL_CAPACITY);
    let shared = Arc::new(SharedHealth::default());
    // Install iceoryx2's handlers (they record the signal) before the loop runs.
    let _ = SignalHandler::termination_requested();
    let s2 = shared.clone();
    let handle = std::thread::Builder::new()
        .name("scraper-health".into())
        .spawn(move || helper_loop(&rx, &s2, &stop, quiet))?;
    Ok((Helper { handle: Some(handle), tx: tx.clone() }, HealthSender { tx, shared }))
}

impl Helper {
    /// Stops the helper after it has taken every record sent so far; returns the final figures.
    pub fn finish(mut self) -> HealthStats {
        let _ = self.tx.send(Msg::Stop);
        self.handle.take().and_then(|h| h.join().ok()).unwrap_or_default()
    }
}

impl Drop for Helper {
    fn drop(&mut self) {
        if let Some(h) = self.handle.take() {
            let _ = self.tx.send(Msg::Stop);
            let _ = h.join();
        }
    }
}

fn helper_loop(rx: &Receiver<Msg>, shared: &SharedHealth, stop: &AtomicBool, quiet: bool) -> HealthStats {
    let (mut lat, mut comp, mut cyc) = (histogram(), histogram(), histogram());
    let mut last_publish = Instant::now();
    let (mut missed, mut missed_since, mut last_missed_note) = (0u64, 0u64, Instant::now());
    let stats = |l: &Histogram<u64>, c: &Histogram<u64>, y: &Histogram<u64>| HealthStats {
        lateness: Stats::of(l),
        compute: Stats::of(c),
        cycle: Stats::of(y),
    };
    'outer: loop {
        // Poll instead of blocking in `recv`: a blocked receiver would make every `try_send` of
        // the loop thread a futex wake-up.
        std::thread::sleep(POLL_EVERY);
        for msg in rx.try_iter() {
            match msg {
                Msg::Tick(r) => {
                    lat.saturating_record(r.lateness_ns);
                    comp.saturating_record(r.compute_ns);
                    if r.cycle_ns > 0 {
                        cyc.saturating_record(r.cycle_ns);
                    }
                }
                Msg::Note(Note::Missed { tick, count }) => {
                    if missed == 0 {
                        missed_since = tick;
                    }
                    missed += count;
                }
                Msg::Note(n) if !quiet => eprintln!("node: {}", describe(&n)),
                Msg::Note(_) => {}
                Msg::Stop => break 'outer,
            }
        }
        // At most one line a second about missed deadlines.
        if missed > 0 && last_missed_note.elapsed() >= Duration::from_secs(1) {
            if !quiet {
                eprintln!("node: {}", describe(&Note::Missed { tick: missed_since, count: missed }));
            }
            missed = 0;
            last_missed_note = Instant::now();
        }
        if SignalHandler::termination_requested() {
            stop.store(true, Ordering::Relaxed);
        }
        if last_publish.elapsed() >= PUBLISH_EVERY {
            shared.store(&stats(&lat, &comp, &cyc));
            last_publish = Instant::now();
        }
    }
    let s = stats(&lat, &comp, &cyc);
    shared.store(&s);
    s
}

fn describe(n: &Note) -> String {
    match *n {
        Note::WatchdogExpired { tick, silent_ms } => {
            format!(
                "tick {tick}: controller heartbeat missing for {silent_ms} ms: every drive tripped to the safe state"
            )
        }
        Note::ControllerAlive { tick } => {
            format!("tick {tick}: controller heartbeat back (reset to clear the trip)")
        }
        Note::Trip { tick, drive, kind, value } => {
            format!("tick {tick}: drive {drive} tripped: {kind} ({value:.1})")
        }
        Note::NumericalFault { tick } => {
            format!(
                "tick {tick}: non-finite plant state caught; the state is frozen at its last finite value"
            )
        }
        Note::Missed { tick, count } => format!("{count} deadline(s) missed and skipped since tick {tick}"),
        Note::LockstepTimeout { tick, timeout_ms } => format!(
            "tick {tick}: lockstep: no controller command within {timeout_ms} ms; stepping on at one tick per timeout"
        ),
        Note::LockstepResumed { tick, timeouts } => {
            format!("tick {tick}: lockstep: controller command arrived again after {timeouts} timeout(s)")
        }
        Note::RecordingDropped { tick, count } => format!(
            "tick {tick}: the recording writer fell behind: {count} record(s) dropped (the file says so)"
        ),
    }
}
