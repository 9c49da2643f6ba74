//! The same-window baseline: the bare `clock_nanosleep` loop of [`super::baseline`], run for the
//! whole soak on a thread of its own, on another core than the node's loop and at its priority,
//! so that "the machine missed it too" is a measurement of the same minutes.
//!
//! It paces like the node (absolute deadlines; deadlines already past are skipped and counted as
//! misses, never a burst), keeps cumulative lateness percentiles the supervisor snapshots beside
//! the node's, and notes every wake-up gap longer than [`GAP_NOTE_NS`] beyond its period for the
//! stall report ([`super::stalls`]).

use super::baseline::Baseline;
use bus::rt::{self, RtRequest};
use bus::wire::{MAX, P50, P99, P999};
use hdrhistogram::Histogram;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

/// Wake-up gaps beyond one period noted for the stall report, ns (a tenth of a named stall).
pub const GAP_NOTE_NS: u64 = 1_000_000;
/// Longest list of noted gaps (preallocated; later gaps are counted, not kept).
const GAPS_KEPT: usize = 100_000;
/// Wake-ups buffered on the loop thread while the supervisor holds the books.
const PENDING: usize = 1024;

/// A wake-up gap of the bare loop: from the previous wake-up (CLOCK_MONOTONIC, ns) for
/// `beyond_ns` longer than one period.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Gap {
    pub from_ns: u64,
    pub beyond_ns: u64,
}

/// The bare loop's cumulative figures at one health snapshot.
#[derive(Debug, Clone, Copy, Default, serde::Serialize)]
pub struct BareHealth {
    pub ticks: u64,
    /// [p50, p99, p99.9, max], ns (as in `LoopHealth::lateness_ns`).
    pub lateness_ns: [u64; 4],
    pub misses: u64,
}

/// Reads the running loop's cumulative figures (for the watcher's health snapshots).
#[derive(Clone)]
pub struct BareProbe(Arc<Mutex<Books>>);

impl std::fmt::Debug for BareProbe {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("BareProbe")
    }
}

impl BareProbe {
    /// The cumulative figures so far.
    pub fn health(&self) -> BareHealth {
        let b = self.0.lock().expect("bare books");
        BareHealth { ticks: b.ticks, lateness_ns: quantiles(&b.hist), misses: b.misses }
    }
}

/// Where and how the loop ran, and everything it measured.
#[derive(Debug, Clone, serde::Serialize)]
pub struct BareEnd {
    pub summary: Baseline,
    pub cpu: Option<usize>,
    pub fifo_priority: Option<i32>,
    pub longest_miss_run: u64,
    pub gaps: Vec<Gap>,
    /// Gaps noted but not kept (past [`GAPS_KEPT`]).
    pub gaps_dropped: u64,
}

struct Books {
    hist: Histogram<u64>,
    ticks: u64,
    misses: u64,
    longest_miss_run: u64,
    gaps: Vec<Gap>,
    gaps_dropped: u64,
}

/// One wake-up, as the loop thread saw it.
#[derive(Clone, Copy, Default)]
struct Wake {
    prev_wake_ns: u64,
    wake_ns: u64,
    lateness_ns: u64,
    skipped: u64,
}

/// The running loop; [`BareLoop::stop`] ends it and hands over its figures.
pub struct BareLoop {
    books: Arc<Mutex<Books>>,
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<bool>>,
    cpu: Option<usize>,
    fifo_priority: Option<i32>,
}

/// The CPU for the bare loop: the first this process may run on other than `node_cpu` (the
/// node pins its loop to the last by default, [`super::steal::node_cpu`]); `None` when there
/// is no other.
pub fn other_cpu(node_cpu: Option<usize>) -> Option<usize> {
    let mut cpus = Vec::new();
    // SAFETY: a zeroed cpu_set_t is a valid empty set; the size matches the buffer.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        if libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set) == 0 {
            cpus = (0..libc::CPU_SETSIZE as usize).filter(|c| libc::CPU_ISSET(*c, &set)).collect();
        }
    }
    let node = node_cpu.or(cpus.last().copied());
    cpus.into_iter().find(|c| Some(*c) != node)
}

impl BareLoop {
    /// Starts the loop at `period_ns` on `cpu`, with SCHED_FIFO at `fifo_priority` when given.
    pub fn start(period_ns: u64, cpu: Option<usize>, fifo_priority: Option<i32>) -> Self {
        let books = Arc::new(Mutex::new(Books {
            hist: Histogram::new_with_bounds(1, 60_000_000_000, 3).expect("bounds"),
            ticks: 0,
            misses: 0,
            longest_miss_run: 0,
            gaps: Vec::with_capacity(GAPS_KEPT),
            gaps_dropped: 0,
        }));
        let stop = Arc::new(AtomicBool::new(false));
        let (b2, s2) = (books.clone(), stop.clone());
        let thread = std::thread::Builder::new()
            .name("soak-bare-loop".into())
            .spawn(move || {
                // Memory stays unlocked: mlockall would bind the whole supervisor; the loop's
                // books are allocated before its first deadline.
                let grant = rt::apply(&RtRequest { fifo_priority, lock_memory: false, cpu });
                run(period_ns, &b2, &s2);
                grant.fifo.granted()
            })
            .expect("spawn the bare loop");
        Self { books, stop, thread: Some(thread), cpu, fifo_priority }
    }

    /// A handle that reads the loop's cumulative figures from another thread.
    pub fn probe(&self) -> BareProbe {
        BareProbe(self.books.clone())
    }

    /// Ends the loop; its figures over the whole window.
    pub fn stop(mut self) -> BareEnd {
        self.stop.store(true, Ordering::Relaxed);
        let fifo_granted = self.thread.take().is_some_and(|t| t.join().expect("bare loop"));
        let mut b = self.books.lock().expect("bare books");
        let q = quantiles(&b.hist);
        BareEnd {
            summary: Baseline {
                ticks: b.ticks,
                fifo_granted,
                p50_ns: q[P50],
                p99_ns: q[P99],
                p99_9_ns: q[P999],
                max_ns: q[MAX],
                misses: b.misses,
            },
            cpu: self.cpu,
            fifo_priority: self.fifo_priority,
            longest_miss_run: b.longest_miss_run,
            gaps: std::mem::take(&mut b.gaps),
            gaps_dropped: b.gaps_dropped,
        }
    }
}

impl Drop for BareLoop {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn quantiles(h: &Histogram<u64>) -> [u64; 4] {
    if h.is_empty() {
        return [0; 4];
    }
    [h.value_at_quantile(0.5), h.value_at_quantile(0.99), h.value_at_quantile(0.999), h.max()]
}

/// The loop: sleep to the deadline, note the wake-up, hand the notes over when the books are
/// free (never waiting for them while the buffer has room).
fn run(period_ns: u64, books: &Mutex<Books>, stop: &AtomicBool) {
    let mut pending = [Wake::default(); PENDING];
    let mut n = 0;
    let mut miss_run = 0u64;
    let mut prev_wake_ns = 0u64;
    let t0 = rt::monotonic_ns() + period_ns;
    let mut slot = 0u64;
    while !stop.load(Ordering::Relaxed) {
        let deadline = t0 + slot * period_ns;
        rt::sleep_until(deadline);
        let wake_ns = rt::monotonic_ns();
        let lateness_ns = wake_ns.saturating_sub(deadline);
        let skipped = lateness_ns / period_ns;
        slot += skipped + 1;
        pending[n] = Wake { prev_wake_ns, wake_ns, lateness_ns, skipped };
        n += 1;
        prev_wake_ns = wake_ns;
        let guard = if n == PENDING { books.lock().ok() } else { books.try_lock().ok() };
        if let Some(mut b) = guard {
            for w in &pending[..n] {
                note(&mut b, w, period_ns, &mut miss_run);
            }
            n = 0;
        }
    }
}

fn note(b: &mut Books, w: &Wake, period_ns: u64, miss_run: &mut u64) {
    b.ticks += 1;
    b.hist.saturating_record(w.lateness_ns.max(1));
    if w.skipped > 0 {
        b.misses += w.skipped;
        *miss_run += w.skipped;
        b.longest_miss_run = b.longest_miss_run.max(*miss_run);
    } else {
        *miss_run = 0;
    }
    if w.prev_wake_ns > 0 {
        let beyond_ns = (w.wake_ns - w.prev_wake_ns).saturating_sub(period_ns);
        if beyond_ns > GAP_NOTE_NS {
            if b.gaps.len() < GAPS_KEPT {
                b.gaps.push(Gap { from_ns: w.prev_wake_ns, beyond_ns });
            } else {
                b.gaps_dropped += 1;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_loop_runs_counts_and_stops() {
        let l = BareLoop::start(1_000_000, other_cpu(None), None);
        std::thread::sleep(std::time::Duration::from_millis(200));
        let h = l.probe().health();
        let end = l.stop();
        assert!(h.ticks > 0 && end.summary.ticks >= h.ticks, "{h:?} {end:?}");
        assert!(end.summary.p50_ns <= end.summary.max_ns);
        assert!(!end.summary.fifo_granted);
    }

    #[test]
    fn a_late_wake_up_is_skipped_counted_and_noted_as_a_gap() {
        let mut b = Books {
            hist: Histogram::new_with_bounds(1, 60_000_000_000, 3).unwrap(),
            ticks: 0,
            misses: 0,
            longest_miss_run: 0,
            gaps: vec![],
            gaps_dropped: 0,
        };
        let mut run = 0;
        let p = 1_000_000;
        note(
            &mut b,
            &Wake { prev_wake_ns: 0, wake_ns: 10 * p, lateness_ns: 10_000, skipped: 0 },
            p,
            &mut run,
        );
        note(
            &mut b,
            &Wake { prev_wake_ns: 10 * p, wake_ns: 11 * p, lateness_ns: 10_000, skipped: 0 },
            p,
            &mut run,
        );
        // 15 ms after the previous wake-up: 14 ms beyond the period, 14 deadlines skipped.
        note(
            &mut b,
            &Wake { prev_wake_ns: 11 * p, wake_ns: 26 * p, lateness_ns: 14 * p + 10_000, skipped: 14 },
            p,
            &mut run,
        );
        assert_eq!((b.ticks, b.misses, b.longest_miss_run), (3, 14, 14));
        assert_eq!(b.gaps, vec![Gap { from_ns: 11 * p, beyond_ns: 14 * p }]);
        // Three significant figures: within 0.1 %.
        let max = quantiles(&b.hist)[MAX] as f64;
        assert!((max / (14 * p + 10_000) as f64 - 1.0).abs() < 1e-3, "{max}");
    }
}
