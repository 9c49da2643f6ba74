//! How stages publish `Event`s: through an [`EventSink`] (the `events` publisher in the node,
//! a `Vec` in tests), numbered by [`emit`] from [`LoopCounters::events`]; and the
//! [`EventLimiter`] that decides, per tick, whether a rejection is published or only counted.

use super::counters::LoopCounters;
use crate::wire::Event;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::prelude::ipc;

/// Where events go.
pub trait EventSink {
    /// Sends one event; `false` when the send failed.
    fn send_event(&mut self, e: Event) -> bool;
}

impl EventSink for &Publisher<ipc::Service, Event, ()> {
    #[inline]
    fn send_event(&mut self, e: Event) -> bool {
        self.send_copy(e).is_ok()
    }
}

#[cfg(test)]
impl EventSink for Vec<Event> {
    fn send_event(&mut self, e: Event) -> bool {
        self.push(e);
        true
    }
}

/// Publishes `e` with the next sequence number; counts it, and a failed send.
#[inline]
pub fn emit(sink: &mut impl EventSink, counters: &mut LoopCounters, mut e: Event) {
    e.seq = counters.events;
    counters.events += 1;
    if !sink.send_event(e) {
        counters.publish_failures += 1;
    }
}

/// At most `per_tick` events of one kind per tick; the rest are only counted (by the caller).
#[derive(Debug)]
pub struct EventLimiter {
    per_tick: u32,
    /// The tick being counted, and how many were seen in it so far.
    tick: u64,
    seen: u32,
}

impl EventLimiter {
    pub fn new(per_tick: u32) -> Self {
        Self { per_tick, tick: 0, seen: 0 }
    }

    /// One more at tick `k`: whether it is published.
    #[inline]
    pub fn allow(&mut self, k: u64) -> bool {
        if self.tick != k {
            self.tick = k;
            self.seen = 0;
        }
        self.seen += 1;
        self.seen <= self.per_tick
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_limiter_allows_so_many_per_tick_and_starts_again_on_the_next() {
        let mut l = EventLimiter::new(8);
        assert_eq!((0..20).filter(|_| l.allow(5)).count(), 8);
        assert!(l.allow(6));
        assert_eq!((0..20).filter(|_| l.allow(6)).count(), 7);
    }

    #[test]
    fn emit_numbers_and_counts() {
        let mut out = Vec::new();
        let mut c = LoopCounters::default();
        emit(&mut out, &mut c, Event::default());
        emit(&mut out, &mut c, Event::default());
        assert_eq!(out.iter().map(|e| e.seq).collect::<Vec<_>>(), [0, 1]);
        assert_eq!((c.events, c.publish_failures), (2, 0));
    }
}
