//! The loop thread: runs the stages of each tick in order, paced by the [`Pacer`] on a
//! [`Clock`]. Tick k: timeline → controller intake and watchdog → operator intake (held
//! requests first) → scenario playback → the controller's frame for k → `Simulation::step` →
//! replies → publish (events, edges, `Sample`, `Truth`, `Status`, `tick`) → recording →
//! snapshot. While idle it serves the HMI and the controller (see [`idle`]). Everything is
//! allocated before the first tick (a snapshot's state clone is the one operator-triggered
//! exception); it logs nothing and blocks on nothing but its own pacing.

#[path = "idle.rs"]
mod idle;

use super::batch::Batch;
use super::clock::Clock;
use super::controller_intake::ControllerIntake;
use super::counters::LoopCounters;
use super::lockstep::LockstepWait;
use super::operator_intake::{OperatorIntake, When};
use super::pacer::{Pace, Pacer};
use super::ports::NodePorts;
use super::publish::{LoopView, Publish};
use super::recording::Recording;
use super::snapshot::Snapshots;
use super::timeline::Timeline;
use super::watchdog::Watchdog;
use super::{NodeOptions, StopReason};
use crate::health::{HealthSender, Note};
use crate::recorder::{RecordSender, SnapshotSender};
use crate::rt::{self, RtGrant};
use sim_core::scenario::TimedCommand;
use sim_core::{Inputs, Simulation};
use std::sync::atomic::{AtomicBool, Ordering};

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
    /// The alarms subscription, when recording (see [`super::alarm_intake`]).
    pub alarms: Option<&'a mut super::alarm_intake::AlarmIntake>,
    pub snapshots: &'a SnapshotSender,
}

/// How the loop ended.
pub struct RunEnd {
    pub stop: StopReason,
    /// Wall time of the loop, ns.
    pub wall_ns: u64,
    /// Process CPU time during the loop, ns.
    pub cpu_ns: u64,
}

/// The loop and its stages.
pub struct Loop<'a, C: Clock> {
    clock: C,
    sim: &'a mut Simulation,
    ports: &'a NodePorts,
    health: &'a HealthSender,
    stop: &'a AtomicBool,
    opts: &'a NodeOptions,
    grant: &'a RtGrant,
    start_tick: u64,
    counters: LoopCounters,
    pacer: Pacer,
    batch: Batch,
    timeline: Timeline<'a>,
    control: ControllerIntake,
    lockstep: LockstepWait,
    operator: OperatorIntake<'a>,
    publish: Publish,
    recording: Recording<'a>,
    snapshots: Snapshots<'a>,
}

impl<'a, C: Clock> Loop<'a, C> {
    pub fn new(sim: &'a mut Simulation, env: Env<'a>, clock: C) -> Self {
        let o = env.opts;
        let pacer = Pacer::new(o.time, sim.tick_ns());
        let start_tick = sim.tick();
        Self {
            clock,
            publish: Publish::new(sim, pacer.code(), pacer.speed()),
            timeline: Timeline::new(env.timeline, start_tick, sim.tick_ns()),
            sim,
            ports: env.ports,
            health: env.health,
            stop: env.stop,
            opts: o,
            grant: env.grant,
            start_tick,
            counters: LoopCounters::default(),
            pacer,
            batch: Batch::default(),
            control: ControllerIntake::new(
                o.max_ahead_ticks,
                Watchdog::new(o.watchdog_ns, o.lockstep_timeout_ns),
            ),
            lockstep: LockstepWait::new(o.lockstep_timeout_ns),
            operator: OperatorIntake::default(),
            recording: Recording::new(env.recorder, env.alarms),
            snapshots: Snapshots::new(env.snapshots),
        }
    }

    /// Runs until the duration is stepped or the stop flag is set.
    pub fn run(&mut self) -> RunEnd {
        let cpu0 = rt::process_cpu_ns();
        let start_ns = self.clock.now_ns();
        let stop = loop {
            if self.opts.ticks.is_some_and(|n| self.counters.ticks >= n) {
                break StopReason::Duration;
            }
            if self.stop.load(Ordering::Relaxed) {
                break StopReason::Signal;
            }
            self.snapshots.poll(&mut &self.ports.events, &mut self.counters);
            let (wake, expired) = match self.pacer.next(&self.clock, &mut self.counters) {
                Pace::Idle => {
                    self.idle();
                    continue;
                }
                Pace::Lockstep => match self.await_controller() {
                    Some(expired) => (self.pacer.released(&self.clock), expired),
                    None => {
                        self.pacer.interrupted();
                        continue;
                    }
                },
                Pace::Go(w) => {
                    if w.skipped > 0 {
                        self.health.note(Note::Missed { tick: self.sim.tick(), count: w.skipped });
                    }
                    (w, false)
                }
            };
            self.tick(wake.wake_ns, expired);
            let record = self.pacer.finish_tick(&wake, self.clock.now_ns(), &mut self.counters);
            self.health.tick(record);
        };
        RunEnd {
            stop,
            wall_ns: self.clock.now_ns().saturating_sub(start_ns),
            cpu_ns: rt::process_cpu_ns() - cpu0,
        }
    }

    /// After the loop: a snapshot asked for is taken and its reply waited for; operator
    /// commands held for a tick that never came get no reply (the client sees the node gone).
    pub fn finish(mut self) -> LoopCounters {
        self.snapshots.finish(self.sim, &mut &self.ports.events, &mut self.counters);
        self.operator.finish();
        self.counters
    }

    /// One tick at the clock's `wake_ns`; `expired`: the lockstep wait for it timed out.
    fn tick(&mut self, wake_ns: u64, expired: bool) {
        let k = self.sim.tick();
        let ports = self.ports;
        let mut events = &ports.events;
        self.batch.clear();
        self.timeline.latch(k, &mut self.batch);
        self.take_control(k, wake_ns);
        let pace = self.pacer.watchdog_pace();
        if let Some(edge) = self.control.watch(pace, k, wake_ns, expired, &mut self.batch) {
            self.health.note(edge.note);
        }
        self.operator.latch_held(k, || self.clock.unix_ns(), &mut self.batch);
        self.serve(When::Tick, k);
        self.timeline.play(k, &mut self.batch);
        self.control.latch(k, &mut self.batch);

        self.sim.step(&Inputs { commands: self.batch.commands() });

        let verdicts = &self.sim.outputs().verdicts;
        self.operator.reply(k, verdicts);
        self.publish.latched(k, &self.batch, verdicts, &mut events, &mut self.counters);
        self.publish.edges(k, self.sim, &mut events, &mut self.counters, self.health);
        self.control.watchdog.observe(self.sim.outputs().control_mode, wake_ns);
        let wall_ns = self.clock.now_ns();
        let w = &self.control.watchdog;
        let view = view(self.health, &self.recording, self.grant, &self.pacer);
        let controller = (w.controller_alive(), w.heartbeat());
        let sample = self.publish.outputs(ports, self.sim, k, wall_ns, controller, &view, &mut self.counters);
        self.recording.tick(k, &self.batch, &sample, &mut events, &mut self.counters, self.health);
        // A snapshot asked for during this tick: the state at boundary k + 1.
        self.snapshots.take(self.sim);
        self.snapshots.poll(&mut events, &mut self.counters);
    }

    /// Takes the controller's commands from the `control` subscriber.
    fn take_control(&mut self, k: u64, now_ns: u64) {
        let ports = self.ports;
        let source = || match ports.control.receive() {
            Ok(Some(s)) => Some(*s.payload()),
            Ok(None) | Err(_) => None,
        };
        self.control.take(k, now_ns, source, &mut &ports.events, &mut self.counters);
    }

    /// Takes operator requests at tick `k` (see [`When`]) and answers the node's own.
    fn serve(&mut self, when: When, k: u64) {
        // The first tick a change of time mode governs.
        let next = if when == When::Tick { k + 1 } else { k };
        while let Some((req, action)) = self.operator.next(
            self.ports,
            when,
            k,
            self.sim.now_ns(),
            || self.clock.unix_ns(),
            self.pacer.afap(),
            &mut self.batch,
            &mut self.counters,
        ) {
            self.node_request(req, action, next);
        }
    }
}

/// What `Status` says of the loop now.
fn view<'x>(
    health: &'x HealthSender,
    recording: &Recording,
    grant: &'x RtGrant,
    pacer: &Pacer,
) -> LoopView<'x> {
    LoopView {
        health: health.shared(),
        recording_dropped: recording.dropped(),
        grant,
        time_mode: pacer.code(),
        speed: pacer.speed(),
    }
}
