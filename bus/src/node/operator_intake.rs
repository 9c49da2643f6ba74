//! Operator intake: the HMI's requests, one path for every state of the loop. During a tick,
//! a model command (start, fault, load …) is latched at that tick and answered with the model's
//! verdict once it is stepped; while the loop is idle (paused, or waiting in lockstep) it is
//! held and latched at the next tick that is stepped, ahead of the new ones. The node's own
//! requests (time mode, step, snapshot, ping, play scenario) go back to the loop, which answers
//! them at once. Requests come from `hmi` (request-response) and `hmi_request` (publish-
//! subscribe, the form that crosses hosts) alike ([`super::requests`]).

use super::batch::Batch;
use super::counters::LoopCounters;
use super::pacer::CONFLICT;
use super::ports::NodePorts;
use super::requests::{self, HmiActive, reply_refused};
use crate::convert::{self, HmiAction};
use crate::wire::*;
use sim_core::command::{Command, ControlMode, Verdict};
use sim_core::outputs::MAX_COMMANDS_PER_TICK;

/// Operator commands received while idle, held for the next tick, at most.
const HELD_CAPACITY: usize = MAX_COMMANDS_PER_TICK;

/// Where the loop stands when it takes requests.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum When {
    /// During tick k, before its step: commands are latched at k (as many as the tick takes).
    Tick,
    /// Idle before tick k: commands are held for k.
    Idle,
}

/// Requests waiting for their reply; `'p`: the node's ports.
pub struct OperatorIntake<'p> {
    /// Latched this tick: the request and its command's index in the batch.
    replies: Vec<(HmiActive<'p>, usize)>,
    /// Held while idle, for the next tick.
    held: Vec<(HmiActive<'p>, Command)>,
}

impl Default for OperatorIntake<'_> {
    fn default() -> Self {
        Self { replies: Vec::with_capacity(MAX_COMMANDS_PER_TICK), held: Vec::with_capacity(HELD_CAPACITY) }
    }
}

impl<'p> OperatorIntake<'p> {
    /// At the start of tick `k`: latches the commands held while idle (answered after the step),
    /// but those whose client has given up by calendar time `unix_ns` are refused instead.
    pub fn latch_held(&mut self, k: u64, unix_ns: impl Fn() -> u64, batch: &mut Batch) {
        if self.held.is_empty() {
            return;
        }
        let unix_ns = unix_ns();
        for (req, c) in self.held.drain(..) {
            if let Err(e) = convert::check_expiry(req.payload(), unix_ns) {
                reply_refused(&req, k, e.code(), &e);
                continue;
            }
            match batch.push(c, SOURCE_HMI, 0) {
                Some(i) => self.replies.push((req, i)),
                None => reply_refused(&req, k, REASON_TOO_MANY, &"too many commands in one tick"),
            }
        }
    }

    /// Takes requests for tick `k` (the next to step) until one is the node's own, which it
    /// returns; `None` when there is none left (or, during a tick, the tick takes no more).
    /// `sim_now_ns`: the sim time the requests take effect at; `unix_ns`: calendar time, read
    /// for a request's expiry when one has arrived; `afap`: the pace is afap (remote control is refused).
    #[allow(clippy::too_many_arguments)]
    pub fn next(
        &mut self,
        ports: &'p NodePorts,
        when: When,
        k: u64,
        sim_now_ns: u64,
        unix_ns: impl Fn() -> u64,
        afap: bool,
        batch: &mut Batch,
        counters: &mut LoopCounters,
    ) -> Option<(HmiActive<'p>, HmiAction)> {
        loop {
            if when == When::Tick && batch.is_full() {
                return None;
            }
            let req = requests::take(ports)?;
            counters.hmi_requests += 1;
            counters.hmi_routed_requests += u64::from(matches!(req, HmiActive::Routed { .. }));
            match convert::received_action(req.payload(), sim_now_ns, unix_ns()) {
                Ok(HmiAction::Command(c))
                    if afap && matches!(c, Command::SetControlMode(ControlMode::Remote)) =>
                {
                    reply_refused(&req, k, REASON_CONFLICT, &CONFLICT);
                }
                Ok(HmiAction::Command(c)) => self.command(req, c, when, k, batch),
                Ok(a) => return Some((req, a)),
                Err(e) => reply_refused(&req, k, e.code(), &e),
            }
        }
    }

    fn command(&mut self, req: HmiActive<'p>, c: Command, when: When, k: u64, batch: &mut Batch) {
        match when {
            When::Tick => {
                if let Some(i) = batch.push(c, SOURCE_HMI, 0) {
                    self.replies.push((req, i));
                }
            }
            When::Idle if self.held.len() < HELD_CAPACITY => self.held.push((req, c)),
            When::Idle => {
                reply_refused(&req, k, REASON_TOO_MANY, &"too many commands waiting for the next tick")
            }
        }
    }

    /// After tick `k`'s step: answers each latched command with the model's verdict.
    pub fn reply(&mut self, k: u64, verdicts: &[Verdict]) {
        for (req, i) in self.replies.drain(..) {
            let id = req.payload().request_id;
            let r = match verdicts[i] {
                Verdict::Accepted => convert::reply(id, k, Ok(())),
                Verdict::Rejected(why) => {
                    convert::reply(id, k, Err((why.code(), convert::refusal_value(&why), &why)))
                }
            };
            let _ = req.send_copy(r);
        }
    }

    /// After the loop: commands held for a tick that never came get no reply (the client sees
    /// the node gone).
    pub fn finish(&mut self) {
        self.held.clear();
    }
}
