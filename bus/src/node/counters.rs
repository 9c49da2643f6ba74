//! [`LoopCounters`]: everything the loop counts, in one place. The stages add to it; `Status`
//! (its `health`, `rejected_commands` and `last_reject_reason`), the run's outcome and the exit
//! report ([`super::NodeReport::counters`]) all read this one value, never a copy kept by hand.

use crate::health::SharedHealth;
use crate::rt::RtGrant;
use crate::wire::Status;

/// What one run of the loop counted (from its first tick; a run from a snapshot starts at 0).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LoopCounters {
    /// Ticks stepped by this run.
    pub ticks: u64,
    /// Realtime deadlines skipped (skip and count, never a burst).
    pub misses: u64,
    /// Longest run of consecutive skipped deadlines.
    pub longest_miss_run: u64,
    /// Ticks whose work took longer than one realtime period.
    pub overruns: u64,
    /// Controller commands rejected (by the node's checks or by the model).
    pub rejected_commands: u64,
    /// The reason code of the last rejection (0 = none yet).
    pub last_reject_reason: u32,
    /// Port sends that failed (events, samples, truth, status, the tick notification).
    pub publish_failures: u64,
    /// Events published (every latched command, rejection, trip …); also the next event's `seq`.
    pub events: u64,
    /// Operator requests received.
    pub hmi_requests: u64,
    /// Of those, the ones that came over publish-subscribe (`hmi_request`).
    pub hmi_routed_requests: u64,
    /// Lockstep waits that timed out.
    pub lockstep_timeouts: u64,
    /// Snapshots written on operators' requests.
    pub snapshots: u64,
}

impl LoopCounters {
    /// Counts one rejected controller command.
    #[inline]
    pub fn reject(&mut self, reason: u32) {
        self.rejected_commands += 1;
        self.last_reject_reason = reason;
    }

    /// Fills what `Status` reports of the loop: `health` (the timing percentiles from the
    /// helper, `next_tick` as `health.ticks`, the counters, the real-time grant) and the
    /// rejections. `recording_dropped`: records the recording's writer never saw.
    pub fn fill_status(
        &self,
        status: &mut Status,
        next_tick: u64,
        shared: &SharedHealth,
        recording_dropped: u64,
        grant: &RtGrant,
    ) {
        status.rejected_commands = self.rejected_commands;
        status.last_reject_reason = self.last_reject_reason;
        let (lateness, compute, cycle) = shared.load();
        let h = &mut status.health;
        h.lateness_ns = lateness;
        h.compute_ns = compute;
        h.cycle_ns = cycle;
        h.ticks = next_tick;
        h.misses = self.misses;
        h.longest_miss_run = self.longest_miss_run;
        h.overruns = self.overruns;
        h.dropped_records = shared.dropped() + recording_dropped;
        h.fifo_granted = grant.fifo.granted().into();
        h.mlock_granted = grant.mlock.granted().into();
        h.affinity_granted = grant.affinity.granted().into();
    }
}
