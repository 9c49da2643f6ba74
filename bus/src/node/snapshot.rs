//! Snapshot stage: an operator's `HMI_SNAPSHOT` is taken at the tick boundary after the tick
//! in progress (at once when the loop is idle), handed to the writer thread (the state clone
//! is the loop thread's one operator-triggered allocation), and answered once the file is
//! written, with an `EVENT_SNAPSHOT`.

use super::counters::LoopCounters;
use super::events::{EventSink, emit};
use super::ports::{HmiActive, reply_refused};
use crate::convert;
use crate::recorder::{SnapshotDone, SnapshotJob, SnapshotSender};
use crate::wire::*;
use sim_core::Simulation;
use sim_core::snapshot::Snapshot;
use std::time::Duration;

/// After the loop, how long it waits for a snapshot still being written before it gives up.
const FINISH_WAIT: Duration = Duration::from_secs(30);

/// An operator's snapshot request on its way.
enum State<'a> {
    Idle,
    /// To be taken at the end of the tick in progress.
    Requested(HmiActive<'a>),
    /// Handed to the writer; the reply waits for the outcome.
    Writing(HmiActive<'a>),
}

/// At most one snapshot at a time.
pub struct Snapshots<'a> {
    writer: &'a SnapshotSender,
    state: State<'a>,
}

impl<'a> Snapshots<'a> {
    pub fn new(writer: &'a SnapshotSender) -> Self {
        Self { writer, state: State::Idle }
    }

    /// An operator asks for one (taken by the next [`Snapshots::take`]); refused while one is
    /// still on its way (answered at tick `k`). Whether it was taken on.
    pub fn request(&mut self, req: HmiActive<'a>, k: u64) -> bool {
        if matches!(self.state, State::Idle) {
            self.state = State::Requested(req);
            true
        } else {
            reply_refused(&req, k, REASON_BUSY, &"a snapshot is still being written");
            false
        }
    }

    /// Takes the snapshot asked for (the state at the current tick boundary) and hands it to
    /// the writer.
    pub fn take(&mut self, sim: &mut Simulation) {
        let req = match std::mem::replace(&mut self.state, State::Idle) {
            State::Requested(req) => req,
            other => {
                self.state = other;
                return;
            }
        };
        let tick = sim.tick();
        // The one allocation of the loop thread: a clone of the state, asked for by an operator.
        let job = SnapshotJob { path: req.payload().text, snapshot: Snapshot::of(sim), tick };
        if self.writer.submit(job) {
            self.state = State::Writing(req);
        } else {
            reply_refused(&req, tick, REASON_BUSY, &"a snapshot is still being written");
        }
    }

    /// Replies to the request once the writer is done with it.
    pub fn poll(&mut self, events: &mut impl EventSink, counters: &mut LoopCounters) {
        if !matches!(self.state, State::Writing(_)) {
            return;
        }
        if let Some(done) = self.writer.poll() {
            self.done(done, events, counters);
        }
    }

    /// After the loop: a snapshot asked for is taken and its reply waited for.
    pub fn finish(&mut self, sim: &mut Simulation, events: &mut impl EventSink, counters: &mut LoopCounters) {
        self.take(sim);
        if matches!(self.state, State::Writing(_))
            && let Some(done) = self.writer.wait(FINISH_WAIT)
        {
            self.done(done, events, counters);
        }
    }

    fn done(&mut self, done: SnapshotDone, events: &mut impl EventSink, counters: &mut LoopCounters) {
        let State::Writing(req) = std::mem::replace(&mut self.state, State::Idle) else {
            return;
        };
        let mut e = Event { tick: done.tick, kind: EVENT_SNAPSHOT, source: SOURCE_HMI, ..Default::default() };
        match done.result {
            Ok(bytes) => {
                counters.snapshots += 1;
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
        emit(events, counters, e);
    }
}
