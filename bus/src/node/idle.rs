//! The loop while nothing is stepped: paused (a look at the HMI and the controller every
//! millisecond), waiting in lockstep for the controller's command (see
//! [`crate::node::lockstep::LockstepWait`]), and
//! the node's own operator requests (time mode, step, snapshot, ping, play scenario), answered
//! at once in any mode.

use super::Loop;
use super::view;
use crate::convert::{self, HmiAction};
use crate::node::clock::Clock;
use crate::node::events::emit;
use crate::node::lockstep::IDLE_NAP_NS;
use crate::node::operator_intake::When;
use crate::node::ports::{HmiActive, reply_refused};
use crate::wire::*;
use sim_core::command::ControlMode;
use std::sync::atomic::Ordering;

impl<'a, C: Clock> Loop<'a, C> {
    /// One look at the HMI and the controller while paused, then a nap.
    pub(super) fn idle(&mut self) {
        let now = self.clock.now_ns();
        let k = self.sim.tick();
        self.take_control(k, now);
        self.serve(When::Idle, k);
        let view = view(self.health, &self.recording, self.grant, &self.pacer);
        self.publish.idle_status(self.ports, k, now, &view, &mut self.counters);
        if self.pacer.idle() {
            self.clock.sleep_until(now + IDLE_NAP_NS);
        }
    }

    /// Lockstep: waits until the controller's command for the next tick k has arrived
    /// (`Some(false)`) or the lockstep timeout expired (`Some(true)`), serving the HMI
    /// meanwhile; `None` when the wait was cut short (stop flag, or the time mode changed).
    pub(super) fn await_controller(&mut self) -> Option<bool> {
        let k = self.sim.tick();
        self.lockstep.begin(self.clock.now_ns());
        loop {
            let now = self.clock.now_ns();
            self.take_control(k, now);
            if self.control.has_frame_for(k) {
                if let Some(note) = self.lockstep.released(k) {
                    self.health.note(note);
                }
                return Some(false);
            }
            if self.stop.load(Ordering::Relaxed) {
                return None;
            }
            if let Some(note) = self.lockstep.expired(now, k, &mut self.counters) {
                if let Some(note) = note {
                    self.health.note(note);
                }
                return Some(true);
            }
            self.serve(When::Idle, k);
            if !self.pacer.lockstep() {
                return None;
            }
            self.snapshots.poll(&mut &self.ports.events, &mut self.counters);
            let view = view(self.health, &self.recording, self.grant, &self.pacer);
            self.publish.idle_status(self.ports, k, now, &view, &mut self.counters);
            let nap = self.lockstep.nap_ns(now);
            self.clock.sleep_until(now + nap);
        }
    }

    /// The node's own requests. `next`: the first tick a change of time mode governs.
    pub(super) fn node_request(&mut self, req: HmiActive<'a>, action: HmiAction, next: u64) {
        let id = req.payload().request_id;
        let k = self.sim.tick();
        match action {
            HmiAction::Command(_) => {}
            HmiAction::Ping => {
                let _ = req.send_copy(convert::reply(id, k, Ok(())));
            }
            HmiAction::PlayScenario(i) => {
                self.timeline.play_from(i, k);
                let _ = req.send_copy(convert::reply(id, k, Ok(())));
            }
            HmiAction::SetTime(t) => {
                // Before the first tick the command line's control mode is not latched yet.
                let remote = self.sim.outputs().control_mode == ControlMode::Remote
                    || (k == self.start_tick && self.opts.control == ControlMode::Remote);
                match self.pacer.set_time(t, remote) {
                    Ok(()) => self.time_mode_changed(req, next),
                    Err((code, why)) => reply_refused(&req, k, code, &why),
                }
            }
            HmiAction::Step(n) => match self.pacer.add_steps(n) {
                Some(before) => {
                    let _ = req.send_copy(convert::reply(id, k + before, Ok(())));
                }
                None => reply_refused(
                    &req,
                    k,
                    REASON_NOT_PAUSED,
                    &"stepping works only while paused (time pause)",
                ),
            },
            HmiAction::Snapshot => {
                if self.snapshots.request(req, k) && next == k {
                    // Idle: the tick boundary is now.
                    self.snapshots.take(self.sim);
                }
            }
        }
    }

    /// A new time mode, governing from tick `next`: the controller gets a fresh watchdog
    /// period; the reply, an `EVENT_TIME_MODE`, and while idle a `Status` at once.
    fn time_mode_changed(&mut self, req: HmiActive<'a>, next: u64) {
        self.control.watchdog.grace(self.clock.now_ns());
        let _ = req.send_copy(convert::reply(req.payload().request_id, next, Ok(())));
        let e = Event {
            tick: next,
            kind: EVENT_TIME_MODE,
            source: SOURCE_HMI,
            accepted: 1,
            arg0: self.pacer.code().into(),
            value: self.pacer.speed(),
            ..Default::default()
        };
        emit(&mut &self.ports.events, &mut self.counters, e);
        if next == self.sim.tick() {
            // Idle: say so at once, not only with the next tick.
            let now = self.clock.now_ns();
            let view = view(self.health, &self.recording, self.grant, &self.pacer);
            self.publish.status_now(self.ports, next, now, &view, &mut self.counters);
        }
    }
}
