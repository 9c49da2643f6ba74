//! Controller intake: takes the controller's `ControlCommand`s (at most 256 a tick), checks
//! them (valid frame, a fresh heartbeat, a tick neither past nor too far ahead), holds them for
//! their tick (the last one for a tick wins) and latches the frame for the tick being stepped;
//! rejections are all counted, at most 8 a tick become events. It holds the [`Watchdog`],
//! which the accepted heartbeats feed. The commands come from any source (the `control`
//! subscriber in the node, a closure in tests).

use super::batch::Batch;
use super::counters::LoopCounters;
use super::events::{EventLimiter, EventSink, emit};
use super::pacer::WatchdogPace;
use super::watchdog::{Watchdog, WatchdogEdge};
use crate::convert;
use crate::wire::*;
use sim_core::command::{Command, ControlFrame};

/// Controller commands held for a future tick, at most.
pub const PENDING_CAPACITY: usize = 256;
/// Controller commands taken in one tick (a flooding controller must not cost the loop its
/// period; the rest wait, or are dropped by the service's safe overflow).
pub const MAX_CONTROL_PER_TICK: usize = 256;
/// Rejected controller commands published as events in one tick (all are counted).
pub const MAX_REJECT_EVENTS_PER_TICK: u32 = 8;

/// A controller command waiting for its tick.
#[derive(Debug, Clone, Copy)]
struct Pending {
    tick: u64,
    frame: ControlFrame,
    heartbeat: u64,
}

/// The controller's side of the loop.
#[derive(Debug)]
pub struct ControllerIntake {
    pending: Vec<Pending>,
    max_ahead_ticks: u64,
    rejections: EventLimiter,
    pub watchdog: Watchdog,
}

impl ControllerIntake {
    pub fn new(max_ahead_ticks: u64, watchdog: Watchdog) -> Self {
        Self {
            pending: Vec::with_capacity(PENDING_CAPACITY),
            max_ahead_ticks,
            rejections: EventLimiter::new(MAX_REJECT_EVENTS_PER_TICK),
            watchdog,
        }
    }

    /// Takes up to [`MAX_CONTROL_PER_TICK`] commands from `source`; `k` is the next tick to
    /// step, `wake_ns` the clock's time now.
    pub fn take(
        &mut self,
        k: u64,
        wake_ns: u64,
        mut source: impl FnMut() -> Option<ControlCommand>,
        events: &mut impl EventSink,
        counters: &mut LoopCounters,
    ) {
        for _ in 0..MAX_CONTROL_PER_TICK {
            let Some(c) = source() else { break };
            if let Err(reason) = self.accept(&c, k, wake_ns) {
                counters.reject(reason);
                if self.rejections.allow(k) {
                    emit(events, counters, rejection_event(&c, k, reason));
                }
            }
        }
    }

    fn accept(&mut self, c: &ControlCommand, k: u64, wake_ns: u64) -> Result<(), u32> {
        let frame = convert::control_frame(c).map_err(|e| e.code())?;
        // A heartbeat must change from command to command: a repeated one is a stale
        // controller, rejected and counted (and it does not feed the watchdog).
        if self.watchdog.heartbeat() == Some(c.heartbeat) {
            return Err(REASON_STALE_HEARTBEAT);
        }
        let target = if c.for_tick == FOR_NEXT_TICK { k } else { c.for_tick };
        if target < k {
            return Err(REASON_PAST_TICK);
        } else if target > k + self.max_ahead_ticks {
            return Err(REASON_TOO_FAR_AHEAD);
        }
        // Only a command that is taken feeds the watchdog.
        self.watchdog.feed(c.heartbeat, wake_ns);
        let p = Pending { tick: target, frame, heartbeat: c.heartbeat };
        if let Some(old) = self.pending.iter_mut().find(|q| q.tick == target) {
            // The last one received for a tick wins.
            *old = p;
        } else if self.pending.len() >= PENDING_CAPACITY {
            return Err(REASON_TOO_MANY);
        } else {
            self.pending.push(p);
        }
        Ok(())
    }

    /// Whether a command for tick `k` waits (it releases k in lockstep).
    #[inline]
    pub fn has_frame_for(&self, k: u64) -> bool {
        self.pending.iter().any(|p| p.tick == k)
    }

    /// The watchdog's check before tick `k`; its command is latched in `batch`.
    pub fn watch(
        &mut self,
        pace: WatchdogPace,
        k: u64,
        wake_ns: u64,
        expired: bool,
        batch: &mut Batch,
    ) -> Option<WatchdogEdge> {
        let edge = self.watchdog.check(pace, k, wake_ns, expired)?;
        batch.push(edge.command, SOURCE_NODE, 0);
        Some(edge)
    }

    /// Latches the frame for tick `k` (if one came) and drops those for ticks up to k.
    pub fn latch(&mut self, k: u64, batch: &mut Batch) {
        let mut frame = None;
        self.pending.retain(|p| {
            if p.tick == k {
                frame = Some(*p);
            }
            p.tick > k
        });
        if let Some(p) = frame {
            batch.push(Command::Control(p.frame), SOURCE_CONTROLLER, p.heartbeat);
        }
    }
}

fn rejection_event(c: &ControlCommand, k: u64, reason: u32) -> Event {
    Event {
        tick: k,
        kind: EVENT_CONTROL_REJECTED,
        source: SOURCE_CONTROLLER,
        accepted: 0,
        reason,
        arg0: c.for_tick,
        arg1: c.heartbeat,
        ..Default::default()
    }
}

#[cfg(test)]
#[path = "controller_intake_tests.rs"]
mod tests;
