//! The lockstep wait for one tick, as a state machine on the loop's clock: released by the
//! controller's command, or timed out after `--lockstep-timeout`; the naps between two looks
//! (short first, a controller answers within microseconds, longer once the wait drags on); and
//! the notes of a streak of timeouts (the first, and the release that ends it).

use super::counters::LoopCounters;
use crate::health::Note;

/// Polls with the short nap before the longer ones.
const FAST_POLLS: u32 = 200;
const FAST_NAP_NS: u64 = 20_000;
const SLOW_NAP_NS: u64 = 200_000;
/// After this long a wait naps [`IDLE_NAP_NS`].
const SLOW_AFTER_NS: u64 = 50_000_000;
/// The longest nap of an idle loop (paused, or a lockstep wait that drags on) between two
/// looks at the HMI and the controller.
pub(super) const IDLE_NAP_NS: u64 = 1_000_000;

/// One wait at a time, and the streak of timeouts across waits.
#[derive(Debug)]
pub struct LockstepWait {
    timeout_ns: u64,
    since_ns: u64,
    polls: u32,
    /// Consecutive waits that timed out.
    streak: u64,
}

impl LockstepWait {
    pub fn new(timeout_ns: u64) -> Self {
        Self { timeout_ns, since_ns: 0, polls: 0, streak: 0 }
    }

    /// A wait for a tick starts at `now_ns`.
    pub fn begin(&mut self, now_ns: u64) {
        self.since_ns = now_ns;
        self.polls = 0;
    }

    /// The controller's command for tick `k` arrived: the note when it ends a streak.
    pub fn released(&mut self, k: u64) -> Option<Note> {
        if self.streak == 0 {
            return None;
        }
        let timeouts = std::mem::take(&mut self.streak);
        Some(Note::LockstepResumed { tick: k, timeouts })
    }

    /// Whether the wait for tick `k` has timed out at `now_ns` (counted); `Some(note)` the
    /// first of a streak.
    pub fn expired(&mut self, now_ns: u64, k: u64, counters: &mut LoopCounters) -> Option<Option<Note>> {
        if now_ns.saturating_sub(self.since_ns) < self.timeout_ns {
            return None;
        }
        counters.lockstep_timeouts += 1;
        self.streak += 1;
        let first = self.streak == 1;
        Some(first.then_some(Note::LockstepTimeout { tick: k, timeout_ms: self.timeout_ns / 1_000_000 }))
    }

    /// How long to nap after a look at `now_ns`.
    pub fn nap_ns(&mut self, now_ns: u64) -> u64 {
        self.polls = self.polls.saturating_add(1);
        if self.polls < FAST_POLLS {
            FAST_NAP_NS
        } else if now_ns.saturating_sub(self.since_ns) < SLOW_AFTER_NS {
            SLOW_NAP_NS
        } else {
            IDLE_NAP_NS
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::node::clock::{Clock, FakeClock};

    const MS: u64 = 1_000_000;

    /// Waits as the loop does (look, nap on the clock) until the timeout; returns the time the
    /// wait took and its result.
    fn wait(w: &mut LockstepWait, clock: &FakeClock, k: u64, c: &mut LoopCounters) -> (u64, Option<Note>) {
        let start = clock.now_ns();
        w.begin(start);
        loop {
            let now = clock.now_ns();
            if let Some(note) = w.expired(now, k, c) {
                return (now - start, note);
            }
            clock.sleep_until(now + w.nap_ns(now));
        }
    }

    #[test]
    fn times_out_at_the_timeout_and_not_before() {
        let mut w = LockstepWait::new(1000 * MS);
        let mut c = LoopCounters::default();
        w.begin(0);
        assert_eq!(w.expired(1000 * MS - 1, 0, &mut c), None);
        assert_eq!(c.lockstep_timeouts, 0);
        assert_eq!(
            w.expired(1000 * MS, 0, &mut c),
            Some(Some(Note::LockstepTimeout { tick: 0, timeout_ms: 1000 }))
        );
        assert_eq!(c.lockstep_timeouts, 1);
    }

    #[test]
    fn a_wait_on_the_clock_ends_within_one_nap_of_the_timeout() {
        let clock = FakeClock::at(3 * MS);
        let mut w = LockstepWait::new(250 * MS);
        let mut c = LoopCounters::default();
        let (took, note) = wait(&mut w, &clock, 4, &mut c);
        assert!((250 * MS..250 * MS + IDLE_NAP_NS).contains(&took), "{took}");
        assert_eq!(note, Some(Note::LockstepTimeout { tick: 4, timeout_ms: 250 }));
    }

    #[test]
    fn a_streak_is_noted_once_and_its_end_says_how_long_it_was() {
        let clock = FakeClock::at(0);
        let mut w = LockstepWait::new(10 * MS);
        let mut c = LoopCounters::default();
        assert_eq!(w.released(0), None, "no streak, no note");
        assert!(wait(&mut w, &clock, 0, &mut c).1.is_some());
        assert_eq!(wait(&mut w, &clock, 1, &mut c).1, None);
        assert_eq!(wait(&mut w, &clock, 2, &mut c).1, None);
        assert_eq!(c.lockstep_timeouts, 3);
        assert_eq!(w.released(3), Some(Note::LockstepResumed { tick: 3, timeouts: 3 }));
        assert_eq!(w.released(4), None);
    }

    #[test]
    fn naps_grow_as_the_wait_drags_on() {
        let mut w = LockstepWait::new(1000 * MS);
        w.begin(0);
        assert_eq!(w.nap_ns(0), FAST_NAP_NS);
        for _ in 0..FAST_POLLS {
            w.nap_ns(0);
        }
        assert_eq!(w.nap_ns(SLOW_AFTER_NS - 1), SLOW_NAP_NS);
        assert_eq!(w.nap_ns(SLOW_AFTER_NS), IDLE_NAP_NS);
    }
}
