//! The lead of a controller in realtime: how many ticks ahead of the sample it answers its
//! command is meant for. On one host the answer to sample k reaches the node within tick k + 1,
//! so the lead is 1. Across hosts (`scraper-sim tunnel`) the round trip takes a few ticks and a
//! command for k + 1 arrives when the node is past it: the node rejects it as past
//! (`REASON_PAST_TICK`, an `EVENT_CONTROL_REJECTED` event naming the tick it was for, the
//! heartbeat and the node's tick at arrival). [`Lead`] learns from those events: the lead grows
//! by how late the command was, plus one tick of margin (at most doubling, or + 4, at a time),
//! up to [`MAX_LEAD_TICKS`], and never
//! shrinks, so a command is then held by the node until its tick (the node takes commands up to
//! its `max_ahead_ticks`, 1000 by default, ahead).

use crate::wire::{EVENT_CONTROL_REJECTED, Event, REASON_PAST_TICK, SOURCE_CONTROLLER};

/// The largest lead, in ticks (100 ms at 1 kHz; a round trip longer than that is a link to fix,
/// not to hide). It stays below the node's default `max_ahead_ticks` (1000).
pub const MAX_LEAD_TICKS: u64 = 100;

/// The lead, and which rejections it has already answered.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Lead {
    ticks: u64,
    /// The heartbeat of the last command sent before the lead last grew: rejections of commands
    /// up to it were sent with a smaller lead and say nothing new.
    settled_heartbeat: u64,
}

impl Default for Lead {
    fn default() -> Self {
        Self { ticks: 1, settled_heartbeat: 0 }
    }
}

impl Lead {
    /// The lead in ticks: sample k is answered with the command for k + `ticks()`.
    #[inline]
    pub fn ticks(&self) -> u64 {
        self.ticks
    }

    /// Learns from event `e`; `sent_heartbeat` is the heartbeat of the last command sent so far.
    /// Returns the new lead when it grew.
    pub fn on_event(&mut self, e: &Event, sent_heartbeat: u64) -> Option<u64> {
        let ours = e.kind == EVENT_CONTROL_REJECTED
            && e.source == SOURCE_CONTROLLER
            && e.reason == REASON_PAST_TICK
            && e.arg1 > self.settled_heartbeat
            && e.arg1 <= sent_heartbeat;
        if !ours || self.ticks >= MAX_LEAD_TICKS {
            return None;
        }
        // The node was at tick `e.tick` when the command for `e.arg0` arrived. One stall (an
        // answer to a sample that waited in a queue) must not set the lead for good: it at
        // most doubles (or grows by 4) per rejection.
        let late = e.tick.saturating_sub(e.arg0);
        let step = (late + 1).min(self.ticks.max(4));
        self.ticks = (self.ticks + step).min(MAX_LEAD_TICKS);
        self.settled_heartbeat = sent_heartbeat;
        Some(self.ticks)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn past(node_tick: u64, for_tick: u64, heartbeat: u64) -> Event {
        Event {
            tick: node_tick,
            kind: EVENT_CONTROL_REJECTED,
            source: SOURCE_CONTROLLER,
            reason: REASON_PAST_TICK,
            arg0: for_tick,
            arg1: heartbeat,
            ..Default::default()
        }
    }

    #[test]
    fn starts_at_one_tick() {
        assert_eq!(Lead::default().ticks(), 1);
    }

    #[test]
    fn grows_by_the_lateness_plus_a_tick_once_per_lead() {
        let mut l = Lead::default();
        // Command 5 was for tick 11 and came at tick 13: 2 ticks late.
        assert_eq!(l.on_event(&past(13, 11, 5), 7), Some(4));
        // Commands 6 and 7 were sent with the old lead: nothing new.
        assert_eq!(l.on_event(&past(14, 12, 6), 7), None);
        assert_eq!(l.on_event(&past(15, 13, 7), 7), None);
        // Command 9, sent with lead 4, still 1 tick late.
        assert_eq!(l.on_event(&past(21, 20, 9), 10), Some(6));
        assert_eq!(l.ticks(), 6);
        // A stall of 50 ticks: the lead doubles, no more.
        assert_eq!(l.on_event(&past(80, 30, 11), 12), Some(12));
    }

    #[test]
    fn ignores_other_events_and_other_controllers_heartbeats() {
        let mut l = Lead::default();
        let mut e = past(13, 11, 5);
        e.reason = crate::wire::REASON_STALE_HEARTBEAT;
        assert_eq!(l.on_event(&e, 7), None);
        let mut e = past(13, 11, 5);
        e.kind = crate::wire::EVENT_START;
        assert_eq!(l.on_event(&e, 7), None);
        // A heartbeat this controller has not sent yet.
        assert_eq!(l.on_event(&past(13, 11, 50), 7), None);
        assert_eq!(l.ticks(), 1);
    }

    #[test]
    fn is_capped() {
        let mut l = Lead::default();
        let mut hb = 5;
        while l.ticks() < MAX_LEAD_TICKS {
            assert!(l.on_event(&past(10_000, 11, hb), hb + 2).is_some());
            hb += 3;
        }
        assert_eq!(l.on_event(&past(10_000, 11, hb), hb + 2), None);
        assert_eq!(l.ticks(), MAX_LEAD_TICKS);
    }
}
