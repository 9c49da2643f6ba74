//! The bare loop the node is measured against: an absolute-deadline `clock_nanosleep` loop at
//! the node's tick with the same real-time requests, doing nothing else.

use bus::rt::{self, RtRequest};
use hdrhistogram::Histogram;

/// Lateness of a bare loop, ns.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct Baseline {
    pub ticks: u64,
    pub fifo_granted: bool,
    pub p50_ns: u64,
    pub p99_ns: u64,
    pub p99_9_ns: u64,
    pub max_ns: u64,
    /// Wake-ups later than one period.
    pub misses: u64,
}

/// Runs `ticks` periods of `period_ns` on a thread of its own.
pub fn measure(ticks: u64, period_ns: u64) -> Baseline {
    std::thread::spawn(move || {
        let grant = rt::apply(&RtRequest::FULL);
        let mut h = Histogram::<u64>::new_with_bounds(1, 10_000_000_000, 3).expect("bounds");
        let mut misses = 0;
        let mut deadline = rt::monotonic_ns() + period_ns;
        for _ in 0..ticks {
            rt::sleep_until(deadline);
            let late = rt::monotonic_ns().saturating_sub(deadline);
            h.record(late.max(1)).expect("in bounds");
            if late > period_ns {
                misses += 1;
            }
            deadline += period_ns;
        }
        rt::unlock_memory();
        Baseline {
            ticks,
            fifo_granted: grant.fifo.granted(),
            p50_ns: h.value_at_quantile(0.5),
            p99_ns: h.value_at_quantile(0.99),
            p99_9_ns: h.value_at_quantile(0.999),
            max_ns: h.max(),
            misses,
        }
    })
    .join()
    .expect("baseline thread")
}
