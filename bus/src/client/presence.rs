//! A node's presence seen from a host without it. There the node's process is not in the
//! local iceoryx2 node list: only its published services arrive, through a link tunnel. The
//! node publishes `Status` with every tick, and every [`IDLE_STATUS_PERIOD_NS`] while idle, so
//! "alive" is: a status newer than the one before has arrived within [`PRESENCE_PERIODS`] ×
//! that period (at least [`MIN_WINDOW`], at most [`MAX_WINDOW`]). A first status alone proves
//! nothing (it may be the one kept as history), and a hung node or a cut link look the same:
//! unreachable. Every wait here is bounded.

use super::{Bus, Subscription};
use crate::error::BusError;
use crate::rt::monotonic_ns;
use crate::wire::{IDLE_STATUS_PERIOD_NS, Status, TIME_AFAP, TIME_REALTIME};
use std::time::Duration;

/// Status periods without a new status after which the node counts as unreachable.
pub const PRESENCE_PERIODS: u32 = 5;
/// The shortest window: covers a link's jitter at 1 kHz.
pub const MIN_WINDOW: Duration = Duration::from_millis(500);
/// The longest window (a realtime node slower than one tick in 2 s is called unreachable).
pub const MAX_WINDOW: Duration = Duration::from_secs(10);
/// The window before any status has told its period: longer than the idle period's 5 ×.
pub const FIRST_WINDOW: Duration = Duration::from_secs(1);

/// What the statuses seen so far say.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Seen {
    /// A new status arrived within the window.
    Alive,
    /// None within the window.
    Unreachable,
    /// Watching began less than a window ago, and no new status has arrived yet.
    Unknown,
}

/// The wall time between two statuses of a node in the state `s` describes, ns.
pub fn status_period_ns(s: &Status) -> u64 {
    match s.time_mode {
        TIME_REALTIME if s.speed > 0.0 => (s.tick_ns as f64 / s.speed) as u64,
        TIME_AFAP => s.tick_ns.min(IDLE_STATUS_PERIOD_NS),
        // Paused or lockstep: ticks, and at least the idle status.
        _ => IDLE_STATUS_PERIOD_NS,
    }
}

/// How long without a new status the node in the state `s` describes counts as unreachable.
pub fn window(s: &Status) -> Duration {
    let ns = status_period_ns(s).saturating_mul(u64::from(PRESENCE_PERIODS));
    Duration::from_nanos(ns).clamp(MIN_WINDOW, MAX_WINDOW)
}

/// Watches one instance's `status`.
pub struct Presence {
    status: Subscription<Status>,
    evidence: Evidence,
    /// How long without a new status the node counts as unreachable, from its latest status.
    window: Duration,
    /// How long watching may go on without two distinct statuses (the first may be the history).
    first_window: Duration,
}

impl Presence {
    /// Starts watching, with `first_window` (at least [`FIRST_WINDOW`]) for the first two
    /// statuses to arrive in; [`BusError::NoNode`] when the instance has no `status` service here.
    pub fn watch(bus: &Bus, first_window: Duration) -> Result<Self, BusError> {
        let status = bus.status(4)?;
        let first_window = first_window.max(FIRST_WINDOW);
        Ok(Self { status, evidence: Evidence::new(monotonic_ns()), window: first_window, first_window })
    }

    /// Takes what arrived (never waits) and says what it shows now.
    pub fn poll(&mut self) -> Seen {
        while let Ok(Some(s)) = self.status.try_recv() {
            self.evidence.seen(s.wall_time_ns, monotonic_ns());
            self.window = window(&s);
        }
        self.evidence.judge(monotonic_ns(), self.window, self.first_window)
    }

    /// Polls until the verdict is [`Seen::Alive`] or [`Seen::Unreachable`] (at most one window).
    pub fn wait(&mut self) -> bool {
        loop {
            match self.poll() {
                Seen::Alive => return true,
                Seen::Unreachable => return false,
                Seen::Unknown => std::thread::sleep(Duration::from_micros(500)),
            }
        }
    }
}

/// What the stamps seen say. A status taken late (it waited in the subscriber's buffer, or it
/// is the history) must not count as new: each carries the node's CLOCK_MONOTONIC stamp, and
/// the smallest difference seen between this host's monotonic clock at arrival and that stamp
/// is the clocks' offset plus the quickest delivery. The newest stamp plus that offset is when
/// the node last published, in this host's time, however late it was taken.
#[derive(Debug, Clone, Copy)]
struct Evidence {
    /// The newest stamp seen (a smaller one means another clock: the watch starts over).
    newest: Option<u64>,
    /// Distinct stamps seen, up to 2 (a single one may be the history).
    distinct: u8,
    /// Smallest (arrival here − stamp), ns.
    offset_ns: i128,
    /// When watching began (this host's clock), ns.
    since_ns: u64,
}

impl Evidence {
    fn new(since_ns: u64) -> Self {
        Self { newest: None, distinct: 0, offset_ns: 0, since_ns }
    }

    /// A status stamped `stamp_ns` (the node's clock) arrived at `now_ns` (this host's).
    fn seen(&mut self, stamp_ns: u64, now_ns: u64) {
        let offset = i128::from(now_ns) - i128::from(stamp_ns);
        match self.newest {
            Some(t) if stamp_ns == t => {}
            Some(t) if stamp_ns > t => {
                self.newest = Some(stamp_ns);
                self.distinct = 2;
                self.offset_ns = self.offset_ns.min(offset);
            }
            _ => {
                self.newest = Some(stamp_ns);
                self.distinct = 1;
                self.offset_ns = offset;
            }
        }
    }

    /// The verdict at `now_ns` for a node that publishes at least once a `window`, watched for
    /// up to `first_window` until two distinct statuses have arrived. (The first status tells
    /// the window, but not that the node is still there: the wait for the second is the first
    /// window's, or a history status and a link stalled for a moment would read unreachable.)
    fn judge(&self, now_ns: u64, window: Duration, first_window: Duration) -> Seen {
        let ns = |d: Duration| i128::try_from(d.as_nanos()).unwrap_or(i128::MAX);
        let window_ns = ns(window);
        match self.newest {
            Some(t) if self.distinct >= 2 => {
                let age = i128::from(now_ns) - (i128::from(t) + self.offset_ns);
                if age <= window_ns { Seen::Alive } else { Seen::Unreachable }
            }
            _ if i128::from(now_ns.saturating_sub(self.since_ns)) <= ns(first_window) => Seen::Unknown,
            _ => Seen::Unreachable,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::{TIME_LOCKSTEP, TIME_PAUSED};

    fn status(time_mode: u8, speed: f64) -> Status {
        Status { time_mode, speed, tick_ns: 1_000_000, ..Default::default() }
    }

    #[test]
    fn the_window_follows_the_status_period() {
        assert_eq!(window(&status(TIME_REALTIME, 1.0)), MIN_WINDOW, "1 ms ticks");
        assert_eq!(window(&status(TIME_AFAP, 0.0)), MIN_WINDOW);
        assert_eq!(window(&status(TIME_PAUSED, 0.0)), MIN_WINDOW, "5 × the 100 ms idle status");
        assert_eq!(window(&status(TIME_LOCKSTEP, 0.0)), MIN_WINDOW);
        assert_eq!(window(&status(TIME_REALTIME, 0.005)), Duration::from_secs(1), "0.2 s a tick");
        assert_eq!(window(&status(TIME_REALTIME, 1e-6)), MAX_WINDOW, "1000 s a tick: capped");
        assert_eq!(window(&status(TIME_REALTIME, 0.0)), MIN_WINDOW, "no speed: the idle period");
    }

    const MS: u64 = 1_000_000;
    const HALF_S: Duration = Duration::from_millis(500);

    /// Evidence from (stamp ms, arrival ms) pairs, watching from 0.
    fn after(seen: &[(u64, u64)]) -> Evidence {
        let mut e = Evidence::new(0);
        for &(stamp, at) in seen {
            e.seen(stamp * MS, at * MS);
        }
        e
    }

    #[test]
    fn alive_only_within_the_window_of_a_new_status() {
        // Node clock = local + 1000 ms; statuses every 100 ms, delivered in 1 ms.
        let live: Vec<(u64, u64)> = (0..5).map(|i| (1000 + 100 * i, 1 + 100 * i)).collect();
        assert_eq!(after(&[]).judge(10 * MS, HALF_S, HALF_S), Seen::Unknown);
        assert_eq!(after(&[]).judge(501 * MS, HALF_S, HALF_S), Seen::Unreachable);
        assert_eq!(after(&live[..1]).judge(10 * MS, HALF_S, HALF_S), Seen::Unknown, "one may be the history");
        assert_eq!(after(&live[..1]).judge(501 * MS, HALF_S, HALF_S), Seen::Unreachable);
        assert_eq!(after(&live).judge(800 * MS, HALF_S, HALF_S), Seen::Alive);
        assert_eq!(after(&live).judge(902 * MS, HALF_S, HALF_S), Seen::Unreachable);
    }

    #[test]
    fn the_second_status_is_waited_for_the_first_window_whatever_the_first_says() {
        // A history status 1 s old says "1 ms ticks" (a 500 ms window); the link then stalls.
        let history = [(1000, 2)];
        let patience = Duration::from_secs(10);
        assert_eq!(after(&history).judge(600 * MS, HALF_S, patience), Seen::Unknown);
        assert_eq!(after(&history).judge(10_001 * MS, HALF_S, patience), Seen::Unreachable);
        // The second arrives at 3 s: alive, and judged by the status's window from then on.
        let seen = [(1000, 2), (4000, 3000)];
        assert_eq!(after(&seen).judge(3100 * MS, HALF_S, patience), Seen::Alive);
        assert_eq!(after(&seen).judge(3600 * MS, HALF_S, patience), Seen::Unreachable);
    }

    #[test]
    fn statuses_taken_late_do_not_count_as_new() {
        // Live until 200 ms, then the node froze; its last statuses are taken only at 2000 ms.
        let mut seen: Vec<(u64, u64)> = (0..3).map(|i| (1000 + 100 * i, 1 + 100 * i)).collect();
        seen.extend([(1300, 2000), (1400, 2000)]);
        assert_eq!(after(&seen).judge(2000 * MS, HALF_S, HALF_S), Seen::Unreachable);
        // A history status from long ago, then live ones: the offset comes from the live ones.
        let seen = [(10, 0), (1000, 1), (1100, 101)];
        assert_eq!(after(&seen).judge(500 * MS, HALF_S, HALF_S), Seen::Alive);
        assert_eq!(after(&seen).judge(700 * MS, HALF_S, HALF_S), Seen::Unreachable);
        // Another clock (the node restarted on a host whose clock is behind): starts over.
        let seen = [(1000, 1), (1100, 101), (50, 300)];
        assert_eq!(after(&seen).judge(310 * MS, HALF_S, HALF_S), Seen::Unknown);
    }
}
