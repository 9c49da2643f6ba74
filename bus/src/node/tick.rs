//! The loop thread. Each tick k: latch (timeline, watchdog, HMI requests, the controller's frame
//! for k) → `Simulation::step` → reply to the HMI → publish `Event`s, `Sample`, `Truth`, `Status`
//! → notify `tick`. Everything it needs is allocated before the first tick; it logs nothing and
//! blocks on nothing but its own deadline.

use super::ports::NodePorts;
use super::{NodeOptions, StopReason, TimeMode};
use crate::convert::{self, HmiAction};
use crate::health::{HealthSender, Note, TickRecord};
use crate::rt::{self, RtGrant};
use crate::wire::*;
use iceoryx2::active_request::ActiveRequest;
use iceoryx2::prelude::*;
use sim_core::command::{Command, ControlFrame, ControlMode, Verdict};
use sim_core::outputs::MAX_COMMANDS_PER_TICK;
use sim_core::scenario::{SCENARIOS, TimedCommand};
use sim_core::switchgear::Trip;
use sim_core::{Inputs, Simulation};
use std::sync::atomic::{AtomicBool, Ordering};

type HmiActive = ActiveRequest<ipc::Service, HmiRequest, (), HmiReply, ()>;

/// Controller commands held for a future tick, at most.
const PENDING_CAPACITY: usize = 256;

/// What the loop counted.
pub struct Outcome {
    pub ticks: u64,
    pub wall_ns: u64,
    pub cpu_ns: u64,
    pub misses: u64,
    pub longest_miss_run: u64,
    pub overruns: u64,
    pub rejected_commands: u64,
    pub publish_failures: u64,
    pub events: u64,
    pub hmi_requests: u64,
    pub stop: StopReason,
}

/// A scenario an operator started: its timeline's offsets count from `base`.
#[derive(Clone, Copy)]
struct Playing {
    scenario: usize,
    base: u64,
    next: usize,
}

/// A controller command waiting for its tick, in arrival order.
#[derive(Clone, Copy)]
struct Pending {
    tick: u64,
    frame: ControlFrame,
    heartbeat: u64,
}

pub struct Loop<'a> {
    sim: &'a mut Simulation,
    ports: &'a NodePorts,
    health: &'a HealthSender,
    stop: &'a AtomicBool,
    opts: &'a NodeOptions,
    timeline: &'a [TimedCommand],
    grant: &'a RtGrant,
    // Per-tick scratch, allocated once.
    batch: Vec<Command>,
    sources: Vec<(u8, u64)>,
    replies: Vec<(HmiActive, usize)>,
    pending: Vec<Pending>,
    /// Every scenario's timeline, for operators' "play scenario" (built once).
    scenarios: Vec<Vec<TimedCommand>>,
    // State across ticks.
    next_timeline: usize,
    playing: Option<Playing>,
    event_seq: u64,
    status: Status,
    prev_trips: [Option<Trip>; DRIVES],
    numerical_fault_seen: bool,
    last_control: Option<(u64, bool)>,
    heartbeat: Option<u64>,
    heartbeat_wall_ns: u64,
    remote_since_ns: Option<u64>,
    watchdog_tripped: bool,
    rejected: u64,
    hmi_requests: u64,
    last_reject_reason: u32,
    publish_failures: u64,
    misses: u64,
    miss_run: u64,
    longest_miss_run: u64,
    overruns: u64,
}

impl<'a> Loop<'a> {
    pub fn new(
        sim: &'a mut Simulation,
        ports: &'a NodePorts,
        health: &'a HealthSender,
        stop: &'a AtomicBool,
        opts: &'a NodeOptions,
        timeline: &'a [TimedCommand],
        grant: &'a RtGrant,
    ) -> Self {
        let scenarios = SCENARIOS.iter().map(|s| s.timeline(sim.tick_ns())).collect();
        let status = Status {
            tick_ns: sim.tick_ns(),
            seed: opts.seed,
            time_mode: match opts.time {
                TimeMode::Realtime { .. } => TIME_REALTIME,
                TimeMode::Afap => TIME_AFAP,
            },
            speed: match opts.time {
                TimeMode::Realtime { speed } => speed,
                TimeMode::Afap => 0.0,
            },
            ..Default::default()
        };
        Self {
            sim,
            ports,
            health,
            stop,
            opts,
            timeline,
            grant,
            batch: Vec::with_capacity(MAX_COMMANDS_PER_TICK),
            sources: Vec::with_capacity(MAX_COMMANDS_PER_TICK),
            replies: Vec::with_capacity(MAX_COMMANDS_PER_TICK),
            pending: Vec::with_capacity(PENDING_CAPACITY),
            scenarios,
            next_timeline: 0,
            playing: None,
            event_seq: 0,
            status,
            prev_trips: [None; DRIVES],
            numerical_fault_seen: false,
            last_control: None,
            heartbeat: None,
            heartbeat_wall_ns: 0,
            remote_since_ns: None,
            watchdog_tripped: false,
            rejected: 0,
            hmi_requests: 0,
            last_reject_reason: 0,
            publish_failures: 0,
            misses: 0,
            miss_run: 0,
            longest_miss_run: 0,
            overruns: 0,
        }
    }

    /// Runs until the duration is stepped or the stop flag is set.
    pub fn run(&mut self) -> Outcome {
        let period_ns = match self.opts.time {
            TimeMode::Realtime { speed } => ((self.sim.tick_ns() as f64 / speed).round() as u64).max(1),
            TimeMode::Afap => 0,
        };
        let cpu0 = rt::process_cpu_ns();
        let t0 = rt::monotonic_ns() + period_ns;
        let mut slot: u64 = 0;
        let mut prev_wake = 0;
        let mut ticks = 0;
        let stop = loop {
            if self.opts.ticks.is_some_and(|n| ticks >= n) {
                break StopReason::Duration;
            }
            if self.stop.load(Ordering::Relaxed) {
                break StopReason::Signal;
            }
            let (wake, lateness) = if period_ns > 0 {
                let deadline = t0 + slot * period_ns;
                rt::sleep_until(deadline);
                let wake = rt::monotonic_ns();
                let late = wake.saturating_sub(deadline);
                // Skip and count: deadlines already past are not stepped (never a burst).
                let skipped = late / period_ns;
                if skipped > 0 {
                    self.misses += skipped;
                    self.miss_run += skipped;
                    self.longest_miss_run = self.longest_miss_run.max(self.miss_run);
                    slot += skipped;
                    self.health.note(Note::Missed { tick: self.sim.tick(), count: skipped });
                } else {
                    self.miss_run = 0;
                }
                (wake, late)
            } else {
                (rt::monotonic_ns(), 0)
            };
            self.tick(wake);
            let done = rt::monotonic_ns();
            let compute = done - wake;
            if period_ns > 0 && compute > period_ns {
                self.overruns += 1;
            }
            let cycle = if prev_wake == 0 { 0 } else { wake - prev_wake };
            self.health.tick(TickRecord { lateness_ns: lateness, compute_ns: compute, cycle_ns: cycle });
            prev_wake = wake;
            slot += 1;
            ticks += 1;
        };
        Outcome {
            ticks,
            wall_ns: rt::monotonic_ns().saturating_sub(t0.saturating_sub(period_ns)),
            cpu_ns: rt::process_cpu_ns() - cpu0,
            misses: self.misses,
            longest_miss_run: self.longest_miss_run,
            overruns: self.overruns,
            rejected_commands: self.rejected,
            publish_failures: self.publish_failures,
            events: self.event_seq,
            hmi_requests: self.hmi_requests,
            stop,
        }
    }

    /// One tick at wall time `wake`.
    fn tick(&mut self, wake: u64) {
        let k = self.sim.tick();
        let now_ns = self.sim.now_ns();
        self.batch.clear();
        self.sources.clear();
        self.replies.clear();

        // 1. The command-line timeline.
        while self.next_timeline < self.timeline.len() && self.timeline[self.next_timeline].tick <= k {
            let c = self.timeline[self.next_timeline].command;
            self.next_timeline += 1;
            self.push(c, SOURCE_TIMELINE, 0);
        }
        // 2. The controller's commands; the watchdog.
        self.drain_control(k, wake);
        self.watchdog(k, wake);
        // 3. Operator requests, as many as the tick takes, and the scenario an operator plays.
        self.drain_hmi(k, now_ns);
        self.play(k);
        // 4. The controller's frame for this tick (the last one received wins).
        let mut frame = None;
        self.pending.retain(|p| {
            if p.tick == k {
                frame = Some(*p);
            }
            p.tick > k
        });
        if let Some(p) = frame {
            self.push(Command::Control(p.frame), SOURCE_CONTROLLER, p.heartbeat);
        }

        // 5. Step.
        let o = self.sim.step(&Inputs { commands: &self.batch });
        let verdicts = o.verdicts;

        // 6. Replies and events of what was latched.
        for (req, i) in self.replies.drain(..) {
            let r = match verdicts[i] {
                Verdict::Accepted => convert::reply(req.payload().request_id, k, Ok(())),
                Verdict::Rejected(why) => convert::reply(
                    req.payload().request_id,
                    k,
                    Err((why.code(), convert::refusal_value(&why), &why)),
                ),
            };
            let _ = req.send_copy(r);
        }
        for i in 0..self.batch.len() {
            let (source, heartbeat) = self.sources[i];
            let c = self.batch[i];
            let v = verdicts.get(i).copied().unwrap_or(Verdict::Accepted);
            if let Command::Control(f) = c {
                let key = (convert::frame_bits(&f) | u64::from(f.operator_request) << 32, v.is_accepted());
                if self.last_control == Some(key) {
                    continue;
                }
                self.last_control = Some(key);
                if let Verdict::Rejected(r) = v {
                    self.rejected += 1;
                    self.last_reject_reason = r.code();
                }
            }
            let e = convert::command_event(&c, &v, k, source, heartbeat);
            self.publish_event(e);
        }
        let (trips, numerical_fault, mode) = {
            let o = self.sim.outputs();
            (o.trips, o.numerical_fault, o.control_mode)
        };
        for (d, trip) in trips.iter().enumerate() {
            if let (None, Some(t)) = (self.prev_trips[d], *trip) {
                let e = Event {
                    tick: t.tick,
                    kind: EVENT_TRIP,
                    source: SOURCE_PLANT,
                    accepted: 1,
                    arg0: d as u64,
                    arg1: t.kind.code().into(),
                    value: t.value,
                    ..Default::default()
                };
                self.publish_event(e);
                self.health.note(Note::Trip {
                    tick: t.tick,
                    drive: d as u8,
                    kind: t.kind.name(),
                    value: t.value,
                });
            }
        }
        self.prev_trips = trips;
        if numerical_fault && !self.numerical_fault_seen {
            self.numerical_fault_seen = true;
            self.health.note(Note::NumericalFault { tick: k });
        }
        match mode {
            ControlMode::Remote if self.remote_since_ns.is_none() => self.remote_since_ns = Some(wake),
            ControlMode::Local => self.remote_since_ns = None,
            _ => {}
        }

        // 7. Publish.
        let wall = rt::monotonic_ns();
        let o = self.sim.outputs();
        let sample = convert::sample(o, wall);
        let truth = convert::truth(o, self.sim.faults(), self.sim.tick_ns());
        let o = self.sim.outputs();
        convert::fill_status(&mut self.status, o);
        self.status.wall_time_ns = wall;
        self.status.controller_alive =
            u8::from(self.remote_since_ns.is_some() && !self.watchdog_tripped && self.heartbeat.is_some());
        self.status.controller_heartbeat = self.heartbeat.unwrap_or(0);
        self.status.rejected_commands = self.rejected;
        self.status.last_reject_reason = self.last_reject_reason;
        self.fill_health(k + 1);
        let failures = [
            self.ports.samples.send_copy(sample).is_err(),
            self.ports.truth.send_copy(truth).is_err(),
            self.ports.status.send_copy(self.status).is_err(),
            self.ports.tick.notify().is_err(),
        ];
        self.publish_failures += failures.iter().filter(|f| **f).count() as u64;
    }

    fn push(&mut self, c: Command, source: u8, heartbeat: u64) -> Option<usize> {
        if self.batch.len() >= MAX_COMMANDS_PER_TICK {
            return None;
        }
        self.batch.push(c);
        self.sources.push((source, heartbeat));
        Some(self.batch.len() - 1)
    }

    fn reject_control(&mut self, c: &ControlCommand, k: u64, reason: u32) {
        self.rejected += 1;
        self.last_reject_reason = reason;
        let e = Event {
            tick: k,
            kind: EVENT_CONTROL_REJECTED,
            source: SOURCE_CONTROLLER,
            accepted: 0,
            reason,
            arg0: c.for_tick,
            arg1: c.heartbeat,
            ..Default::default()
        };
        self.publish_event(e);
    }

    fn drain_control(&mut self, k: u64, wake: u64) {
        loop {
            let c = match self.ports.control.receive() {
                Ok(Some(s)) => *s.payload(),
                Ok(None) | Err(_) => break,
            };
            let frame = match convert::control_frame(&c) {
                Ok(f) => f,
                Err(e) => {
                    self.reject_control(&c, k, e.code());
                    continue;
                }
            };
            if self.heartbeat != Some(c.heartbeat) {
                self.heartbeat = Some(c.heartbeat);
                self.heartbeat_wall_ns = wake;
            }
            let target = if c.for_tick == FOR_NEXT_TICK { k } else { c.for_tick };
            if target < k {
                self.reject_control(&c, k, REASON_PAST_TICK);
            } else if target > k + self.opts.max_ahead_ticks {
                self.reject_control(&c, k, REASON_TOO_FAR_AHEAD);
            } else if self.pending.len() >= PENDING_CAPACITY {
                self.reject_control(&c, k, REASON_TOO_MANY);
            } else {
                self.pending.push(Pending { tick: target, frame, heartbeat: c.heartbeat });
            }
        }
    }

    /// In remote control: trips every drive when the heartbeat is missing too long, and says
    /// so when it is back.
    fn watchdog(&mut self, k: u64, wake: u64) {
        let Some(since) = self.remote_since_ns else { return };
        let last = if self.heartbeat.is_some() { self.heartbeat_wall_ns.max(since) } else { since };
        let silent = wake.saturating_sub(last);
        if !self.watchdog_tripped && silent > self.opts.watchdog_ns {
            self.watchdog_tripped = true;
            self.push(Command::WatchdogExpired, SOURCE_NODE, 0);
            self.health.note(Note::WatchdogExpired { tick: k, silent_ms: silent / 1_000_000 });
        } else if self.watchdog_tripped && silent <= self.opts.watchdog_ns {
            self.watchdog_tripped = false;
            self.push(Command::ControllerAlive, SOURCE_NODE, 0);
            self.health.note(Note::ControllerAlive { tick: k });
        }
    }

    fn drain_hmi(&mut self, k: u64, now_ns: u64) {
        while self.batch.len() < MAX_COMMANDS_PER_TICK {
            let req = match self.ports.hmi.receive() {
                Ok(Some(r)) => r,
                Ok(None) | Err(_) => break,
            };
            self.hmi_requests += 1;
            let id = req.payload().request_id;
            match convert::hmi_action(req.payload(), now_ns) {
                Ok(HmiAction::Command(c)) => {
                    if let Some(i) = self.push(c, SOURCE_HMI, 0) {
                        self.replies.push((req, i));
                    }
                }
                Ok(HmiAction::Ping) => {
                    let _ = req.send_copy(convert::reply(id, k, Ok(())));
                }
                Ok(HmiAction::PlayScenario(i)) => {
                    self.playing = Some(Playing { scenario: i, base: k, next: 0 });
                    let _ = req.send_copy(convert::reply(id, k, Ok(())));
                }
                Err(e) => {
                    let _ = req.send_copy(convert::reply(id, k, Err((e.code(), 0.0, &e))));
                }
            }
        }
    }

    /// The commands of the playing scenario due at tick `k`.
    fn play(&mut self, k: u64) {
        let Some(mut p) = self.playing else { return };
        let len = self.scenarios[p.scenario].len();
        while p.next < len && p.base + self.scenarios[p.scenario][p.next].tick <= k {
            let c = self.scenarios[p.scenario][p.next].command;
            if self.push(c, SOURCE_HMI, 0).is_none() {
                break;
            }
            p.next += 1;
        }
        let done = p.next >= len;
        self.playing = if done { None } else { Some(p) };
    }

    fn publish_event(&mut self, mut e: Event) {
        e.seq = self.event_seq;
        self.event_seq += 1;
        if self.ports.events.send_copy(e).is_err() {
            self.publish_failures += 1;
        }
    }

    fn fill_health(&mut self, ticks: u64) {
        let (lateness, compute, cycle) = self.health.shared().load();
        let h = &mut self.status.health;
        h.lateness_ns = lateness;
        h.compute_ns = compute;
        h.cycle_ns = cycle;
        h.ticks = ticks;
        h.misses = self.misses;
        h.longest_miss_run = self.longest_miss_run;
        h.overruns = self.overruns;
        h.dropped_records = self.health.shared().dropped();
        h.fifo_granted = self.grant.fifo.granted().into();
        h.mlock_granted = self.grant.mlock.granted().into();
        h.affinity_granted = self.grant.affinity.granted().into();
    }
}
