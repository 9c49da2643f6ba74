//! Recording stage: hands the tick's latched inputs (in apply order) and, with samples, its
//! sample to the recording's writer thread; a writer that fell behind is reported with an
//! `EVENT_RECORDING_DROPPED` and a note. When recording, it also drains what a detector
//! published on `alarms` into the same channel (`Record::Alarm`, after the tick's sample).

use super::alarm_intake::{ALARMS_PER_TICK, AlarmIntake};
use super::batch::Batch;
use super::counters::LoopCounters;
use super::events::{EventSink, emit};
use crate::health::{HealthSender, Note};
use crate::recorder::RecordSender;
use crate::wire::*;
use sim_core::recording::Record;

/// The loop's end of the recording.
pub struct Recording<'a> {
    tx: &'a mut RecordSender,
    alarms: Option<&'a mut AlarmIntake>,
}

impl<'a> Recording<'a> {
    pub fn new(tx: &'a mut RecordSender, alarms: Option<&'a mut AlarmIntake>) -> Self {
        Self { tx, alarms }
    }

    /// Records the writer never saw.
    pub fn dropped(&self) -> u64 {
        self.tx.dropped()
    }

    /// Records tick `k`: every latched input, then the sample.
    pub fn tick(
        &mut self,
        k: u64,
        batch: &Batch,
        sample: &Sample,
        events: &mut impl EventSink,
        counters: &mut LoopCounters,
        health: &HealthSender,
    ) {
        if !self.tx.enabled() {
            return;
        }
        for c in batch.commands() {
            if let Some(n) = self.tx.send(k, Record::Input { tick: k, command: *c }) {
                self.report_dropped(k, n, events, counters, health);
            }
        }
        if self.tx.samples()
            && let Some(n) = self.tx.send(k, Record::Sample { tick: k, measured: sample.channels() })
        {
            self.report_dropped(k, n, events, counters, health);
        }
        if let Some(alarms) = self.alarms.as_deref_mut() {
            let mut reported = None;
            alarms.drain(ALARMS_PER_TICK, |r| reported = self.tx.send(k, r).or(reported));
            if let Some(n) = reported {
                self.report_dropped(k, n, events, counters, health);
            }
        }
    }

    fn report_dropped(
        &self,
        k: u64,
        n: u64,
        events: &mut impl EventSink,
        counters: &mut LoopCounters,
        health: &HealthSender,
    ) {
        let e = Event {
            tick: k,
            kind: EVENT_RECORDING_DROPPED,
            source: SOURCE_NODE,
            accepted: 1,
            arg0: n,
            arg1: self.tx.dropped(),
            ..Default::default()
        };
        emit(events, counters, e);
        health.note(Note::RecordingDropped { tick: k, count: n });
    }
}
