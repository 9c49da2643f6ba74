//! The loop thread. Each tick k: latch (timeline, watchdog, operator requests held while the
//! loop was idle, new operator requests, the controller's frame for k) → `Simulation::step` →
//! reply to the HMI → publish `Event`s, `Sample`, `Truth`, `Status` → notify `tick` → hand the
//! tick's inputs (and sample) to the recording → take a requested snapshot. Everything it needs
//! is allocated before the first tick (a snapshot's state clone is the one operator-triggered
//! exception); it logs nothing and blocks on nothing but its own pacing.
//!
//! Pacing ([`super::TimeMode`], switched at run time by `HMI_SET_TIME_MODE`): `realtime` sleeps to
//! absolute deadlines that restart from "now" on every mode change (no burst after a pause),
//! `afap` does not sleep, `paused` idles (serving the HMI and draining the controller every
//! millisecond) until `HMI_STEP` asks for N ticks, `lockstep` polls the `control` subscriber
//! until the command for the tick arrives or the lockstep timeout expires, serving the HMI
//! meanwhile (see the module docs of [`super`] for the protocol).

use super::ports::NodePorts;
use super::{NodeOptions, StopReason, TimeMode};
use crate::convert::{self, HmiAction, TimeRequest};
use crate::health::{HealthSender, Note, TickRecord};
use crate::recorder::{RecordSender, SnapshotJob, SnapshotSender};
use crate::rt::{self, RtGrant};
use crate::wire::*;
use iceoryx2::active_request::ActiveRequest;
use iceoryx2::prelude::*;
use sim_core::command::{Command, ControlFrame, ControlMode, Verdict};
use sim_core::outputs::MAX_COMMANDS_PER_TICK;
use sim_core::recording::Record;
use sim_core::scenario::{SCENARIOS, TimedCommand};
use sim_core::snapshot::Snapshot;
use sim_core::switchgear::Trip;
use sim_core::{Inputs, Simulation};
use std::sync::atomic::{AtomicBool, Ordering};

type HmiActive = ActiveRequest<ipc::Service, HmiRequest, (), HmiReply, ()>;

/// Controller commands held for a future tick, at most.
const PENDING_CAPACITY: usize = 256;
/// Controller commands taken from the `control` service in one tick.
const MAX_CONTROL_PER_TICK: usize = 256;
/// Rejected controller commands published as events in one tick (all are counted).
const MAX_REJECT_EVENTS_PER_TICK: u32 = 8;
/// Operator commands received while idle, held for the next tick, at most.
const DEFERRED_CAPACITY: usize = MAX_COMMANDS_PER_TICK;
/// How long the paused loop sleeps between two looks at the HMI and the controller.
const IDLE_NAP_NS: u64 = 1_000_000;
/// While idle (paused, or waiting in lockstep), `Status` is republished this often.
const IDLE_STATUS_EVERY_NS: u64 = 100_000_000;
/// Lockstep polling: short naps first (a controller answers within microseconds), longer ones
/// once the wait drags on.
const LOCKSTEP_FAST_POLLS: u32 = 200;
const LOCKSTEP_FAST_NAP_NS: u64 = 20_000;
const LOCKSTEP_SLOW_NAP_NS: u64 = 200_000;
const LOCKSTEP_SLOW_AFTER_NS: u64 = 50_000_000;
const LOCKSTEP_IDLE_NAP_NS: u64 = 1_000_000;
/// After the loop, how long it waits for a snapshot still being written before it gives up.
const SNAPSHOT_FINISH_WAIT: std::time::Duration = std::time::Duration::from_secs(30);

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
    pub lockstep_timeouts: u64,
    pub stop: StopReason,
}

/// A scenario an operator started: its timeline's offsets count from `base`.
#[derive(Clone, Copy)]
struct Playing {
    scenario: usize,
    base: u64,
    next: usize,
}

/// A controller command waiting for its tick (the last one received for a tick wins).
#[derive(Clone, Copy)]
struct Pending {
    tick: u64,
    frame: ControlFrame,
    heartbeat: u64,
}

/// The pace of the loop when it is not paused.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Running {
    Realtime { speed: f64 },
    Afap,
    Lockstep,
}

/// The time mode: a running pace, and a pause over it (`resume` returns to the pace).
struct Clock {
    running: Running,
    paused: bool,
    /// Ticks still to step while paused, the one in progress included.
    steps: u64,
    /// The deadline clock restarts from now before the next tick (set on every change).
    reanchor: bool,
}

impl Clock {
    fn new(mode: TimeMode) -> Self {
        let (running, paused) = match mode {
            TimeMode::Realtime { speed } => (Running::Realtime { speed }, false),
            TimeMode::Afap => (Running::Afap, false),
            TimeMode::Lockstep => (Running::Lockstep, false),
            TimeMode::Paused { speed } => (Running::Realtime { speed }, true),
        };
        Self { running, paused, steps: 0, reanchor: true }
    }

    fn idle(&self) -> bool {
        self.paused && self.steps == 0
    }

    fn code(&self) -> u8 {
        if self.paused {
            return TIME_PAUSED;
        }
        match self.running {
            Running::Realtime { .. } => TIME_REALTIME,
            Running::Afap => TIME_AFAP,
            Running::Lockstep => TIME_LOCKSTEP,
        }
    }

    fn speed(&self) -> f64 {
        match (self.paused, self.running) {
            (false, Running::Realtime { speed }) => speed,
            _ => 0.0,
        }
    }

    /// The realtime period, ns (0 = no deadlines).
    fn period_ns(&self, tick_ns: u64) -> u64 {
        match (self.paused, self.running) {
            (false, Running::Realtime { speed }) => ((tick_ns as f64 / speed).round() as u64).max(1),
            _ => 0,
        }
    }
}

/// An operator's snapshot request on its way.
enum SnapshotState {
    Idle,
    /// To be taken at the end of the tick in progress.
    Requested(HmiActive),
    /// Handed to the writer; the reply waits for the outcome.
    Writing(HmiActive),
}

/// What the loop borrows from the node.
pub struct Env<'a> {
    pub ports: &'a NodePorts,
    pub health: &'a HealthSender,
    pub stop: &'a AtomicBool,
    pub opts: &'a NodeOptions,
    /// Sorted by tick; entries before the start tick are skipped.
    pub timeline: &'a [TimedCommand],
    pub grant: &'a RtGrant,
    pub recorder: &'a mut RecordSender,
    pub snapshots: &'a SnapshotSender,
}

pub struct Loop<'a> {
    sim: &'a mut Simulation,
    ports: &'a NodePorts,
    health: &'a HealthSender,
    stop: &'a AtomicBool,
    opts: &'a NodeOptions,
    timeline: &'a [TimedCommand],
    grant: &'a RtGrant,
    recorder: &'a mut RecordSender,
    snapshot_writer: &'a SnapshotSender,
    // Per-tick scratch, allocated once.
    batch: Vec<Command>,
    sources: Vec<(u8, u64)>,
    replies: Vec<(HmiActive, usize)>,
    pending: Vec<Pending>,
    deferred: Vec<(HmiActive, Command)>,
    /// Every scenario's timeline, for operators' "play scenario" (built once).
    scenarios: Vec<Vec<TimedCommand>>,
    // State across ticks.
    start_tick: u64,
    clock: Clock,
    snapshot: SnapshotState,
    snapshots: u64,
    next_timeline: usize,
    playing: Option<Playing>,
    event_seq: u64,
    status: Status,
    status_published: bool,
    status_wall_ns: u64,
    prev_trips: [Option<Trip>; DRIVES],
    numerical_fault_seen: bool,
    last_control: Option<(u64, bool)>,
    heartbeat: Option<u64>,
    heartbeat_wall_ns: u64,
    remote_since_ns: Option<u64>,
    watchdog_tripped: bool,
    lockstep_timeouts: u64,
    timeout_streak: u64,
    rejected: u64,
    hmi_requests: u64,
    last_reject_reason: u32,
    /// The tick whose rejections are being published, and how many so far.
    reject_events_tick: u64,
    reject_events: u32,
    publish_failures: u64,
    misses: u64,
    miss_run: u64,
    longest_miss_run: u64,
    overruns: u64,
}

impl<'a> Loop<'a> {
    pub fn new(sim: &'a mut Simulation, env: Env<'a>) -> Self {
        let scenarios = SCENARIOS.iter().map(|s| s.timeline(sim.tick_ns())).collect();
        let clock = Clock::new(env.opts.time);
        let mut status = Status {
            tick_ns: sim.tick_ns(),
            seed: sim.seed(),
            time_mode: clock.code(),
            speed: clock.speed(),
            ..Default::default()
        };
        convert::fill_status(&mut status, sim.outputs());
        let start = sim.tick();
        let next_timeline = env.timeline.iter().take_while(|c| c.tick < start).count();
        Self {
            sim,
            ports: env.ports,
            health: env.health,
            stop: env.stop,
            opts: env.opts,
            timeline: env.timeline,
            grant: env.grant,
            recorder: env.recorder,
            snapshot_writer: env.snapshots,
            batch: Vec::with_capacity(MAX_COMMANDS_PER_TICK),
            sources: Vec::with_capacity(MAX_COMMANDS_PER_TICK),
            replies: Vec::with_capacity(MAX_COMMANDS_PER_TICK),
            pending: Vec::with_capacity(PENDING_CAPACITY),
            deferred: Vec::with_capacity(DEFERRED_CAPACITY),
            scenarios,
            start_tick: start,
            clock,
            snapshot: SnapshotState::Idle,
            snapshots: 0,
            next_timeline,
            playing: None,
            event_seq: 0,
            status,
            status_published: false,
            status_wall_ns: 0,
            prev_trips: [None; DRIVES],
            numerical_fault_seen: false,
            last_control: None,
            heartbeat: None,
            heartbeat_wall_ns: 0,
            remote_since_ns: None,
            watchdog_tripped: false,
            lockstep_timeouts: 0,
            timeout_streak: 0,
            rejected: 0,
            hmi_requests: 0,
            last_reject_reason: 0,
            reject_events_tick: 0,
            reject_events: 0,
            publish_failures: 0,
            misses: 0,
            miss_run: 0,
            longest_miss_run: 0,
            overruns: 0,
        }
    }

    /// Runs until the duration is stepped or the stop flag is set.
    pub fn run(&mut self) -> Outcome {
        let cpu0 = rt::process_cpu_ns();
        let start_ns = rt::monotonic_ns();
        let tick_ns = self.sim.tick_ns();
        let (mut t0, mut period_ns, mut slot) = (0, 0, 0);
        let mut prev_wake = 0;
        let mut ticks = 0;
        let stop = loop {
            if self.opts.ticks.is_some_and(|n| ticks >= n) {
                break StopReason::Duration;
            }
            if self.stop.load(Ordering::Relaxed) {
                break StopReason::Signal;
            }
            self.poll_snapshot();
            if self.clock.idle() {
                self.idle();
                prev_wake = 0;
                continue;
            }
            if self.clock.reanchor {
                // A new pace starts from now: the deadlines missed while paused, waiting or at
                // another speed are not counted, let alone stepped.
                self.clock.reanchor = false;
                period_ns = self.clock.period_ns(tick_ns);
                t0 = rt::monotonic_ns() + period_ns;
                slot = 0;
            }
            let mut expired = false;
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
            } else if !self.clock.paused && self.clock.running == Running::Lockstep {
                match self.await_controller() {
                    Some(e) => expired = e,
                    None => {
                        prev_wake = 0;
                        continue;
                    }
                }
                (rt::monotonic_ns(), 0)
            } else {
                (rt::monotonic_ns(), 0)
            };
            self.tick(wake, expired);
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
            if self.clock.paused && self.clock.steps > 0 {
                self.clock.steps -= 1;
                if self.clock.steps == 0 {
                    // The deadline clock restarts when the pause ends.
                    self.clock.reanchor = true;
                }
            }
        };
        Outcome {
            ticks,
            wall_ns: rt::monotonic_ns().saturating_sub(start_ns),
            cpu_ns: rt::process_cpu_ns() - cpu0,
            misses: self.misses,
            longest_miss_run: self.longest_miss_run,
            overruns: self.overruns,
            rejected_commands: self.rejected,
            publish_failures: self.publish_failures,
            events: self.event_seq,
            hmi_requests: self.hmi_requests,
            lockstep_timeouts: self.lockstep_timeouts,
            stop,
        }
    }

    /// After the loop: a snapshot asked for is taken and its reply waited for; operator
    /// commands held for a tick that never came get no reply (the client sees the node gone).
    pub fn finish(&mut self) -> u64 {
        self.take_snapshot();
        if matches!(self.snapshot, SnapshotState::Writing(_))
            && let Some(done) = self.snapshot_writer.wait(SNAPSHOT_FINISH_WAIT)
        {
            self.snapshot_done(done);
        }
        self.deferred.clear();
        self.snapshots
    }

    /// One look at the HMI and the controller while paused, then a nap.
    fn idle(&mut self) {
        let now = rt::monotonic_ns();
        let k = self.sim.tick();
        self.drain_control(k, now);
        self.serve_idle(k);
        self.idle_status(now);
        if self.clock.idle() {
            rt::sleep_until(now + IDLE_NAP_NS);
        }
    }

    /// Lockstep: waits until the controller's command for the next tick k has arrived
    /// (`Some(false)`) or the lockstep timeout expired (`Some(true)`), serving the HMI
    /// meanwhile; `None` when the wait was cut short (stop flag, or the time mode changed).
    fn await_controller(&mut self) -> Option<bool> {
        let k = self.sim.tick();
        let since = rt::monotonic_ns();
        let mut polls = 0u32;
        loop {
            let now = rt::monotonic_ns();
            self.drain_control(k, now);
            if self.pending.iter().any(|p| p.tick == k) {
                if self.timeout_streak > 0 {
                    self.health.note(Note::LockstepResumed { tick: k, timeouts: self.timeout_streak });
                    self.timeout_streak = 0;
                }
                return Some(false);
            }
            if self.stop.load(Ordering::Relaxed) {
                return None;
            }
            let waited = now.saturating_sub(since);
            if waited >= self.opts.lockstep_timeout_ns {
                self.lockstep_timeouts += 1;
                self.timeout_streak += 1;
                if self.timeout_streak == 1 {
                    let timeout_ms = self.opts.lockstep_timeout_ns / 1_000_000;
                    self.health.note(Note::LockstepTimeout { tick: k, timeout_ms });
                }
                return Some(true);
            }
            self.serve_idle(k);
            if self.clock.paused || self.clock.running != Running::Lockstep {
                return None;
            }
            self.poll_snapshot();
            self.idle_status(now);
            polls = polls.saturating_add(1);
            let nap = if polls < LOCKSTEP_FAST_POLLS {
                LOCKSTEP_FAST_NAP_NS
            } else if waited < LOCKSTEP_SLOW_AFTER_NS {
                LOCKSTEP_SLOW_NAP_NS
            } else {
                LOCKSTEP_IDLE_NAP_NS
            };
            rt::sleep_until(now + nap);
        }
    }

    /// Republishes `Status` while idle: at once the first time, then every 100 ms.
    fn idle_status(&mut self, now: u64) {
        if self.status_published && now.saturating_sub(self.status_wall_ns) < IDLE_STATUS_EVERY_NS {
            return;
        }
        self.publish_idle_status(now);
    }

    fn publish_idle_status(&mut self, now: u64) {
        self.status.time_mode = self.clock.code();
        self.status.speed = self.clock.speed();
        self.status.wall_time_ns = now;
        self.status.rejected_commands = self.rejected;
        self.status.last_reject_reason = self.last_reject_reason;
        self.fill_health(self.sim.tick());
        if self.ports.status.send_copy(self.status).is_err() {
            self.publish_failures += 1;
        }
        self.status_published = true;
        self.status_wall_ns = now;
    }

    /// One tick at wall time `wake`; `expired`: the lockstep wait for it timed out.
    fn tick(&mut self, wake: u64, expired: bool) {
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
        self.watchdog(k, wake, expired);
        // 3. Operator requests: those held while idle first, then as many new ones as the tick
        //    takes; the scenario an operator plays.
        let mut deferred = std::mem::take(&mut self.deferred);
        for (req, c) in deferred.drain(..) {
            // Held while idle: its client may have given up since.
            if let Err(e) = convert::check_expiry(req.payload(), rt::realtime_ns()) {
                reply_refused(&req, k, e.code(), &e);
                continue;
            }
            match self.push(c, SOURCE_HMI, 0) {
                Some(i) => self.replies.push((req, i)),
                None => reply_refused(&req, k, REASON_TOO_MANY, &"too many commands in one tick"),
            }
        }
        self.deferred = deferred;
        self.drain_hmi(k, now_ns);
        self.play(k);
        // 4. The controller's frame for this tick.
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
            } else {
                // Any other command may change what the model's latched frame is (a reset
                // clears it), so the next frame must be published even if it repeats.
                self.last_control = None;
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
                // A trip clears the model's frame of that drive: publish the next frame again.
                self.last_control = None;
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
        self.status.time_mode = self.clock.code();
        self.status.speed = self.clock.speed();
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
        self.status_published = true;
        self.status_wall_ns = wall;

        // 8. The recording: every latched input in apply order, then the sample.
        if self.recorder.enabled() {
            for i in 0..self.batch.len() {
                let r = Record::Input { tick: k, command: self.batch[i] };
                if let Some(n) = self.recorder.send(k, r) {
                    self.recording_dropped(k, n);
                }
            }
            if self.recorder.samples() {
                let r = Record::Sample { tick: k, measured: sample.channels() };
                if let Some(n) = self.recorder.send(k, r) {
                    self.recording_dropped(k, n);
                }
            }
        }

        // 9. A snapshot asked for during this tick: the state at boundary k + 1.
        self.take_snapshot();
        self.poll_snapshot();
    }

    fn recording_dropped(&mut self, k: u64, n: u64) {
        let e = Event {
            tick: k,
            kind: EVENT_RECORDING_DROPPED,
            source: SOURCE_NODE,
            accepted: 1,
            arg0: n,
            arg1: self.recorder.dropped(),
            ..Default::default()
        };
        self.publish_event(e);
        self.health.note(Note::RecordingDropped { tick: k, count: n });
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
        // Every rejection is counted; only the first few of a tick become events.
        if self.reject_events_tick != k {
            self.reject_events_tick = k;
            self.reject_events = 0;
        }
        self.reject_events += 1;
        if self.reject_events > MAX_REJECT_EVENTS_PER_TICK {
            return;
        }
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

    /// Takes the controller's commands; `k` is the next tick to step, `wake` wall time now.
    fn drain_control(&mut self, k: u64, wake: u64) {
        // A flooding controller must not cost the loop its period: take at most this many per
        // tick; what is left waits for the next tick (or is dropped by the safe overflow).
        for _ in 0..MAX_CONTROL_PER_TICK {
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
            // A heartbeat must change from command to command: a repeated one is a stale
            // controller, rejected and counted (and it does not feed the watchdog).
            if self.heartbeat == Some(c.heartbeat) {
                self.reject_control(&c, k, REASON_STALE_HEARTBEAT);
                continue;
            }
            let target = if c.for_tick == FOR_NEXT_TICK { k } else { c.for_tick };
            let p = Pending { tick: target, frame, heartbeat: c.heartbeat };
            if target < k {
                self.reject_control(&c, k, REASON_PAST_TICK);
                continue;
            } else if target > k + self.opts.max_ahead_ticks {
                self.reject_control(&c, k, REASON_TOO_FAR_AHEAD);
                continue;
            }
            // Only a command that is taken feeds the watchdog.
            self.heartbeat = Some(c.heartbeat);
            self.heartbeat_wall_ns = wake;
            if let Some(old) = self.pending.iter_mut().find(|q| q.tick == target) {
                // The last one received for a tick wins.
                *old = p;
            } else if self.pending.len() >= PENDING_CAPACITY {
                self.reject_control(&c, k, REASON_TOO_MANY);
            } else {
                self.pending.push(p);
            }
        }
    }

    /// In remote control: trips every drive when the controller is missing and says so when
    /// it is back. `realtime`: its heartbeat unchanged for longer than the watchdog time (wall
    /// time). `lockstep`: the wait for tick k timed out (`expired`); back when a command
    /// released a tick again. Suspended while paused (and stepping) and in `afap`.
    fn watchdog(&mut self, k: u64, wake: u64, expired: bool) {
        let Some(since) = self.remote_since_ns else { return };
        let (missing, back, silent) = match (self.clock.paused, self.clock.running) {
            (false, Running::Realtime { .. }) => {
                let last = if self.heartbeat.is_some() { self.heartbeat_wall_ns.max(since) } else { since };
                let silent = wake.saturating_sub(last);
                (silent > self.opts.watchdog_ns, silent <= self.opts.watchdog_ns, silent)
            }
            (false, Running::Lockstep) => (expired, !expired, self.opts.lockstep_timeout_ns),
            _ => return,
        };
        if !self.watchdog_tripped && missing {
            self.watchdog_tripped = true;
            self.push(Command::WatchdogExpired, SOURCE_NODE, 0);
            self.health.note(Note::WatchdogExpired { tick: k, silent_ms: silent / 1_000_000 });
        } else if self.watchdog_tripped && back {
            self.watchdog_tripped = false;
            self.push(Command::ControllerAlive, SOURCE_NODE, 0);
            self.health.note(Note::ControllerAlive { tick: k });
        }
    }

    /// After a change of pace the controller gets a fresh watchdog period (it may have stopped
    /// sending while nothing was stepped); a tripped watchdog stays tripped.
    fn grace(&mut self) {
        if self.watchdog_tripped {
            return;
        }
        let now = rt::monotonic_ns();
        self.heartbeat_wall_ns = now;
        if self.remote_since_ns.is_some() {
            self.remote_since_ns = Some(now);
        }
    }

    /// Whether a model command contradicts the pace (remote control with `afap`).
    fn conflicts(&self, c: &Command) -> bool {
        matches!(c, Command::SetControlMode(ControlMode::Remote)) && self.clock.running == Running::Afap
    }

    /// Operator requests during tick `k` (before its step): model commands are latched at k.
    fn drain_hmi(&mut self, k: u64, now_ns: u64) {
        while self.batch.len() < MAX_COMMANDS_PER_TICK {
            let req = match self.ports.hmi.receive() {
                Ok(Some(r)) => r,
                Ok(None) | Err(_) => break,
            };
            self.hmi_requests += 1;
            match convert::received_action(req.payload(), now_ns, rt::realtime_ns()) {
                Ok(HmiAction::Command(c)) if self.conflicts(&c) => {
                    reply_refused(&req, k, REASON_CONFLICT, &CONFLICT);
                }
                Ok(HmiAction::Command(c)) => {
                    if let Some(i) = self.push(c, SOURCE_HMI, 0) {
                        self.replies.push((req, i));
                    }
                }
                Ok(a) => self.node_request(req, a, k + 1),
                Err(e) => reply_refused(&req, k, e.code(), &e),
            }
        }
    }

    /// Operator requests while the loop is idle before tick `k` (paused, or waiting in
    /// lockstep): model commands are held for tick k, answered once it is stepped; the node's
    /// own requests (time, step, snapshot, ping, play) are answered at once.
    fn serve_idle(&mut self, k: u64) {
        loop {
            let req = match self.ports.hmi.receive() {
                Ok(Some(r)) => r,
                Ok(None) | Err(_) => break,
            };
            self.hmi_requests += 1;
            match convert::received_action(req.payload(), self.sim.now_ns(), rt::realtime_ns()) {
                Ok(HmiAction::Command(c)) if self.conflicts(&c) => {
                    reply_refused(&req, k, REASON_CONFLICT, &CONFLICT);
                }
                Ok(HmiAction::Command(c)) => {
                    if self.deferred.len() < DEFERRED_CAPACITY {
                        self.deferred.push((req, c));
                    } else {
                        reply_refused(
                            &req,
                            k,
                            REASON_TOO_MANY,
                            &"too many commands waiting for the next tick",
                        );
                    }
                }
                Ok(a) => self.node_request(req, a, k),
                Err(e) => reply_refused(&req, k, e.code(), &e),
            }
        }
    }

    /// The node's own requests. `next`: the first tick a change of time mode governs.
    fn node_request(&mut self, req: HmiActive, action: HmiAction, next: u64) {
        let id = req.payload().request_id;
        let k = self.sim.tick();
        match action {
            HmiAction::Command(_) => {}
            HmiAction::Ping => {
                let _ = req.send_copy(convert::reply(id, k, Ok(())));
            }
            HmiAction::PlayScenario(i) => {
                self.playing = Some(Playing { scenario: i, base: k, next: 0 });
                let _ = req.send_copy(convert::reply(id, k, Ok(())));
            }
            HmiAction::SetTime(t) => match self.set_time(t) {
                Ok(()) => {
                    let _ = req.send_copy(convert::reply(id, next, Ok(())));
                    let e = Event {
                        tick: next,
                        kind: EVENT_TIME_MODE,
                        source: SOURCE_HMI,
                        accepted: 1,
                        arg0: self.clock.code().into(),
                        value: self.clock.speed(),
                        ..Default::default()
                    };
                    self.publish_event(e);
                    if next == k {
                        // Idle: say so at once, not only with the next tick.
                        self.publish_idle_status(rt::monotonic_ns());
                    }
                }
                Err((code, why)) => reply_refused(&req, k, code, &why),
            },
            HmiAction::Step(n) => {
                if self.clock.paused {
                    let first = k + self.clock.steps;
                    self.clock.steps += n;
                    let _ = req.send_copy(convert::reply(id, first, Ok(())));
                } else {
                    reply_refused(
                        &req,
                        k,
                        REASON_NOT_PAUSED,
                        &"stepping works only while paused (time pause)",
                    );
                }
            }
            HmiAction::Snapshot => {
                if matches!(self.snapshot, SnapshotState::Idle) {
                    self.snapshot = SnapshotState::Requested(req);
                    if next == k {
                        // Idle: the tick boundary is now.
                        self.take_snapshot();
                    }
                } else {
                    reply_refused(&req, k, REASON_BUSY, &"a snapshot is still being written");
                }
            }
        }
    }

    fn set_time(&mut self, t: TimeRequest) -> Result<(), (u32, &'static str)> {
        // Before the first tick the command line's control mode is not latched yet.
        let remote = self.sim.outputs().control_mode == ControlMode::Remote
            || (self.sim.tick() == self.start_tick && self.opts.control == ControlMode::Remote);
        let c = &mut self.clock;
        match t {
            TimeRequest::Realtime { speed } => {
                c.running = Running::Realtime { speed };
                c.paused = false;
            }
            TimeRequest::Afap | TimeRequest::Resume
                if remote && (t == TimeRequest::Afap || (c.paused && c.running == Running::Afap)) =>
            {
                return Err((REASON_CONFLICT, CONFLICT));
            }
            TimeRequest::Afap => {
                c.running = Running::Afap;
                c.paused = false;
            }
            TimeRequest::Lockstep => {
                c.running = Running::Lockstep;
                c.paused = false;
            }
            TimeRequest::Pause => c.paused = true,
            TimeRequest::Resume => c.paused = false,
        }
        c.steps = 0;
        c.reanchor = true;
        self.grace();
        Ok(())
    }

    /// Takes the snapshot asked for (at the current tick boundary) and hands it to the writer.
    fn take_snapshot(&mut self) {
        if !matches!(self.snapshot, SnapshotState::Requested(_)) {
            return;
        }
        let SnapshotState::Requested(req) = std::mem::replace(&mut self.snapshot, SnapshotState::Idle) else {
            return;
        };
        let tick = self.sim.tick();
        // The one allocation of the loop thread: a clone of the state, asked for by an operator.
        let job = SnapshotJob { path: req.payload().text, snapshot: Snapshot::of(self.sim), tick };
        if self.snapshot_writer.submit(job) {
            self.snapshot = SnapshotState::Writing(req);
        } else {
            reply_refused(&req, tick, REASON_BUSY, &"a snapshot is still being written");
        }
    }

    /// Replies to the snapshot request once the writer is done with it.
    fn poll_snapshot(&mut self) {
        if !matches!(self.snapshot, SnapshotState::Writing(_)) {
            return;
        }
        if let Some(done) = self.snapshot_writer.poll() {
            self.snapshot_done(done);
        }
    }

    fn snapshot_done(&mut self, done: crate::recorder::SnapshotDone) {
        let SnapshotState::Writing(req) = std::mem::replace(&mut self.snapshot, SnapshotState::Idle) else {
            return;
        };
        let mut e = Event { tick: done.tick, kind: EVENT_SNAPSHOT, source: SOURCE_HMI, ..Default::default() };
        match done.result {
            Ok(bytes) => {
                self.snapshots += 1;
                let _ = req.send_copy(convert::reply(req.payload().request_id, done.tick, Ok(())));
                e.accepted = 1;
                e.arg0 = bytes;
            }
            Err(text) => {
                let end = text.iter().position(|b| *b == 0).unwrap_or(text.len());
                let why = std::str::from_utf8(&text[..end]).unwrap_or("the snapshot could not be written");
                reply_refused(&req, done.tick, REASON_IO, &why);
                e.reason = REASON_IO;
            }
        }
        self.publish_event(e);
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
        h.dropped_records = self.health.shared().dropped() + self.recorder.dropped();
        h.fifo_granted = self.grant.fifo.granted().into();
        h.mlock_granted = self.grant.mlock.granted().into();
        h.affinity_granted = self.grant.affinity.granted().into();
    }
}

const CONFLICT: &str = "remote control with afap is refused (nothing paces the controller): use lockstep";

fn reply_refused(req: &HmiActive, tick: u64, code: u32, why: &dyn core::fmt::Display) {
    let _ = req.send_copy(convert::reply(req.payload().request_id, tick, Err((code, 0.0, why))));
}
