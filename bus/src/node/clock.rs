//! Where the loop reads time and sleeps: the [`Clock`] trait, CLOCK_MONOTONIC in production
//! ([`Monotonic`]) and, in tests, a stepped fake ([`FakeClock`]) whose sleeps advance its time.
//! The pacer, the watchdog and the lockstep timeout all read time through the same clock, and
//! so does the expiry of operator requests (calendar time, which other hosts share).

use crate::rt;

/// A monotonic clock in ns, with absolute sleeps, and the calendar time beside it.
pub trait Clock {
    /// Now, ns.
    fn now_ns(&self) -> u64;
    /// Now in calendar time (CLOCK_REALTIME), ns since the Unix epoch: the clock of
    /// `HmiRequest::expires_unix_ns`.
    fn unix_ns(&self) -> u64;
    /// Returns once [`Clock::now_ns`] has reached `deadline_ns` (at once when it already has).
    fn sleep_until(&self, deadline_ns: u64);
}

/// CLOCK_MONOTONIC, absolute sleeps with TIMER_ABSTIME (see [`crate::rt`]).
#[derive(Debug, Clone, Copy, Default)]
pub struct Monotonic;

impl Clock for Monotonic {
    #[inline]
    fn now_ns(&self) -> u64 {
        rt::monotonic_ns()
    }

    #[inline]
    fn unix_ns(&self) -> u64 {
        rt::realtime_ns()
    }

    #[inline]
    fn sleep_until(&self, deadline_ns: u64) {
        rt::sleep_until(deadline_ns);
    }
}

/// A stepped clock for tests: time moves only when told to, or when a sleep reaches its
/// deadline (at once).
#[cfg(test)]
#[derive(Debug, Default)]
pub struct FakeClock {
    now_ns: std::cell::Cell<u64>,
}

#[cfg(test)]
impl FakeClock {
    /// A clock that reads `now_ns`.
    pub fn at(now_ns: u64) -> Self {
        Self { now_ns: std::cell::Cell::new(now_ns) }
    }

    /// Moves the time forward by `ns` (a jump, or the cost of work).
    pub fn advance(&self, ns: u64) {
        self.now_ns.set(self.now_ns.get() + ns);
    }
}

#[cfg(test)]
impl Clock for FakeClock {
    fn now_ns(&self) -> u64 {
        self.now_ns.get()
    }

    /// The fake's calendar is its monotonic time: an expiry is judged on the same steps.
    fn unix_ns(&self) -> u64 {
        self.now_ns.get()
    }

    fn sleep_until(&self, deadline_ns: u64) {
        if deadline_ns > self.now_ns.get() {
            self.now_ns.set(deadline_ns);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fake_sleeps_by_advancing_and_never_goes_back() {
        let c = FakeClock::at(1_000);
        c.sleep_until(5_000);
        assert_eq!(c.now_ns(), 5_000);
        c.sleep_until(2_000);
        assert_eq!(c.now_ns(), 5_000);
        c.advance(10);
        assert_eq!(c.now_ns(), 5_010);
    }

    #[test]
    fn monotonic_reaches_its_deadline() {
        let c = Monotonic;
        let t0 = c.now_ns();
        c.sleep_until(t0 + 1_000_000);
        assert!(c.now_ns() >= t0 + 1_000_000);
    }
}
