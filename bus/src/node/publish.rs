//! Publish stage: after the step, the events of what was latched (a controller frame only when
//! it or its verdict changed), the trip and numerical-fault edges, then `Sample`, `Truth`,
//! `Status` and the `tick` notification; while idle, `Status` again every 100 ms.

use super::batch::Batch;
use super::counters::LoopCounters;
use super::events::{EventSink, emit};
use super::ports::NodePorts;
use crate::convert;
use crate::health::{HealthSender, Note, SharedHealth};
use crate::rt::RtGrant;
use crate::wire::*;
use sim_core::Simulation;
use sim_core::command::{Command, Verdict};
use sim_core::switchgear::Trip;

/// While idle (paused, or waiting in lockstep), `Status` is republished this often.
const IDLE_STATUS_EVERY_NS: u64 = IDLE_STATUS_PERIOD_NS;

/// What `Status` says of the loop besides the plant and the counters.
pub struct LoopView<'x> {
    pub health: &'x SharedHealth,
    pub recording_dropped: u64,
    pub grant: &'x RtGrant,
    /// The `TIME_*` code and the realtime speed (0 when not realtime).
    pub time_mode: u8,
    pub speed: f64,
}

/// The publisher's state across ticks.
pub struct Publish {
    status: Status,
    status_published: bool,
    status_wall_ns: u64,
    prev_trips: [Option<Trip>; DRIVES],
    numerical_fault_seen: bool,
    /// The last controller frame published (its bits and whether it was accepted).
    last_control: Option<(u64, bool)>,
}

impl Publish {
    pub fn new(sim: &Simulation, time_mode: u8, speed: f64) -> Self {
        let mut status =
            Status { tick_ns: sim.tick_ns(), seed: sim.seed(), time_mode, speed, ..Default::default() };
        convert::fill_status(&mut status, sim.outputs());
        Self {
            status,
            status_published: false,
            status_wall_ns: 0,
            prev_trips: [None; DRIVES],
            numerical_fault_seen: false,
            last_control: None,
        }
    }

    /// One event per latched command of tick `k` with its verdict; a controller frame only
    /// when it (or its verdict) changed. A rejected frame is counted.
    pub fn latched(
        &mut self,
        k: u64,
        batch: &Batch,
        verdicts: &[Verdict],
        events: &mut impl EventSink,
        counters: &mut LoopCounters,
    ) {
        for (i, c) in batch.commands().iter().enumerate() {
            let (source, heartbeat) = batch.source(i);
            let v = verdicts.get(i).copied().unwrap_or(Verdict::Accepted);
            if let Command::Control(f) = c {
                let key = (convert::frame_bits(f) | u64::from(f.operator_request) << 32, v.is_accepted());
                if self.last_control == Some(key) {
                    continue;
                }
                self.last_control = Some(key);
                if let Verdict::Rejected(r) = v {
                    counters.reject(r.code());
                }
            } else {
                // Any other command may change what the model's latched frame is (a reset
                // clears it), so the next frame must be published even if it repeats.
                self.last_control = None;
            }
            emit(events, counters, convert::command_event(c, &v, k, source, heartbeat));
        }
    }

    /// The trips and the numerical fault that appeared in tick `k`.
    pub fn edges(
        &mut self,
        k: u64,
        sim: &Simulation,
        events: &mut impl EventSink,
        counters: &mut LoopCounters,
        health: &HealthSender,
    ) {
        let o = sim.outputs();
        for (d, trip) in o.trips.iter().enumerate() {
            if let (None, Some(t)) = (self.prev_trips[d], *trip) {
                // A trip clears the model's frame of that drive: publish the next frame again.
                self.last_control = None;
                let e = convert::trip_event(d, &t);
                emit(events, counters, e);
                health.note(Note::Trip { tick: t.tick, drive: d as u8, kind: t.kind.name(), value: t.value });
            }
        }
        self.prev_trips = o.trips;
        if o.numerical_fault && !self.numerical_fault_seen {
            self.numerical_fault_seen = true;
            health.note(Note::NumericalFault { tick: k });
        }
    }

    /// `Sample`, `Truth`, `Status` of tick `k` at the clock's `wall_ns`, and the `tick`
    /// notification; `controller`: whether it is alive, and its last heartbeat. Returns the
    /// sample (for the recording).
    #[allow(clippy::too_many_arguments)]
    pub fn outputs(
        &mut self,
        ports: &NodePorts,
        sim: &Simulation,
        k: u64,
        wall_ns: u64,
        controller: (bool, Option<u64>),
        view: &LoopView,
        counters: &mut LoopCounters,
    ) -> Sample {
        let o = sim.outputs();
        let sample = convert::sample(o, wall_ns);
        let truth = convert::truth(o, sim.faults(), sim.tick_ns());
        convert::fill_status(&mut self.status, o);
        self.status.controller_alive = u8::from(controller.0);
        self.status.controller_heartbeat = controller.1.unwrap_or(0);
        self.fill(k + 1, wall_ns, view, counters);
        let failures = [
            ports.samples.send_copy(sample).is_err(),
            ports.truth.send_copy(truth).is_err(),
            ports.status.send_copy(self.status).is_err(),
            ports.tick.notify().is_err(),
        ];
        counters.publish_failures += failures.iter().filter(|f| **f).count() as u64;
        self.status_published = true;
        self.status_wall_ns = wall_ns;
        sample
    }

    /// While idle before tick `next_tick`: `Status` at once the first time, then every 100 ms.
    pub fn idle_status(
        &mut self,
        ports: &NodePorts,
        next_tick: u64,
        now_ns: u64,
        view: &LoopView,
        counters: &mut LoopCounters,
    ) {
        if self.status_published && now_ns.saturating_sub(self.status_wall_ns) < IDLE_STATUS_EVERY_NS {
            return;
        }
        self.status_now(ports, next_tick, now_ns, view, counters);
    }

    /// `Status` now (e.g. after a change of time mode while idle).
    pub fn status_now(
        &mut self,
        ports: &NodePorts,
        next_tick: u64,
        now_ns: u64,
        view: &LoopView,
        counters: &mut LoopCounters,
    ) {
        self.fill(next_tick, now_ns, view, counters);
        if ports.status.send_copy(self.status).is_err() {
            counters.publish_failures += 1;
        }
        self.status_published = true;
        self.status_wall_ns = now_ns;
    }

    fn fill(&mut self, next_tick: u64, wall_ns: u64, view: &LoopView, counters: &LoopCounters) {
        self.status.wall_time_ns = wall_ns;
        self.status.time_mode = view.time_mode;
        self.status.speed = view.speed;
        counters.fill_status(&mut self.status, next_tick, view.health, view.recording_dropped, view.grant);
    }
}
