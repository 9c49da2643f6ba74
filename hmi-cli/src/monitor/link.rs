//! The dashboard's side of the bus: connects to the instance, drains `status`, `samples`, `truth`
//! (for the targets of the faults in force) and a detector's `alarms` into
//! the [`Dashboard`] without ever waiting, notices when the node dies and reconnects when one
//! comes back. Only [`Link::send`] waits, for at most the request timeout.

use super::events::Operator;
use super::state::{Dashboard, Verdict};
use bus::BusError;
use bus::client::{Bus, HmiClient, Subscription};
use bus::wire::{Alarm, Sample, Status, Truth};
use std::time::{Duration, Instant};

/// Between two attempts to open the instance.
pub const RETRY: Duration = Duration::from_millis(500);
/// Between two checks that the node's process is still alive.
pub const ALIVE_CHECK: Duration = Duration::from_millis(500);
/// No status for this long marks the display as silent (a paused or hung node).
pub const SILENT_AFTER: Duration = Duration::from_secs(1);
/// The samples subscriber's buffer (about 4 s at the default 1 ms tick).
const SAMPLE_BUFFER: usize = 4096;
/// The alarms subscriber's buffer: only the newest verdict is shown.
const ALARM_BUFFER: usize = 16;
/// The truth subscriber's buffer: only the newest labels are shown.
const TRUTH_BUFFER: usize = 4;
/// At most this many samples are taken per poll, so that an `afap` node cannot hold the UI.
const MAX_SAMPLES_PER_POLL: usize = 2 * SAMPLE_BUFFER;

/// The open ports of one connection. Fields drop in order: ports before the bus's node.
struct Ports {
    status: Subscription<Status>,
    samples: Subscription<Sample>,
    /// The fault labels, with their targets (only the latest are shown).
    truth: Subscription<Truth>,
    /// A detector's verdicts (only the latest is shown).
    alarms: Subscription<Alarm>,
    hmi: HmiClient,
    bus: Bus,
}

impl Ports {
    fn on(bus: Bus) -> Result<Self, BusError> {
        Ok(Self {
            status: bus.status(4)?,
            samples: bus.samples(SAMPLE_BUFFER)?,
            truth: bus.truth(TRUTH_BUFFER)?,
            alarms: bus.alarms(ALARM_BUFFER)?,
            hmi: bus.hmi()?,
            bus,
        })
    }
}

/// A connection to one instance that reconnects by itself.
pub struct Link {
    instance: String,
    ports: Option<Ports>,
    next_attempt: Instant,
    next_alive_check: Instant,
    last_status: Instant,
    attempts: u64,
}

impl Link {
    pub fn new(instance: &str) -> Self {
        let now = Instant::now();
        Self {
            instance: instance.to_owned(),
            ports: None,
            next_attempt: now,
            next_alive_check: now,
            last_status: now,
            attempts: 0,
        }
    }

    /// Connects when due, takes whatever the node published, and drops the connection when the
    /// node is gone. Never waits.
    pub fn poll(&mut self, state: &mut Dashboard, now: Instant) {
        if self.ports.is_none() {
            if now >= self.next_attempt {
                self.connect(state, now);
            }
            return;
        }
        if let Err(e) = self.drain(state, now) {
            self.disconnect(state, now, Some(e));
            return;
        }
        if now >= self.next_alive_check {
            self.next_alive_check = now + ALIVE_CHECK;
            if !self.ports.as_ref().is_some_and(|p| p.bus.node_alive()) {
                self.disconnect(state, now, None);
                return;
            }
        }
        let silent = now.saturating_duration_since(self.last_status);
        state.status_silent_for = (silent > SILENT_AFTER).then_some(silent);
    }

    /// Sends one command and waits at most `timeout` for the node's verdict.
    pub fn send(&mut self, op: Operator, timeout: Duration, state: &mut Dashboard, now: Instant) -> Verdict {
        let outcome = match self.ports.as_mut() {
            Some(p) => p.hmi.request(op.request(), timeout),
            None => Err(BusError::NoNode { instance: self.instance.clone() }),
        };
        if outcome.as_ref().is_err_and(BusError::is_no_node) && self.ports.is_some() {
            self.disconnect(state, now, None);
        }
        Verdict::of(&op.name(), &outcome)
    }

    fn connect(&mut self, state: &mut Dashboard, now: Instant) {
        self.attempts += 1;
        self.next_attempt = now + RETRY;
        let bus = match Bus::open(&self.instance) {
            Ok(bus) => bus,
            Err(e) if e.is_no_node() => return state.lost(self.attempts),
            Err(e) => return state.reconnecting(e.to_string()),
        };
        match Ports::on(bus) {
            Ok(p) => {
                self.ports = Some(p);
                self.attempts = 0;
                self.last_status = now;
                self.next_alive_check = now + ALIVE_CHECK;
                state.connected();
            }
            // The node is alive (`open` checked): it is still creating its services.
            Err(e) if e.is_no_node() => state.reconnecting("the node's services are not up yet".into()),
            Err(e) => state.reconnecting(e.to_string()),
        }
    }

    fn disconnect(&mut self, state: &mut Dashboard, now: Instant, error: Option<BusError>) {
        self.ports = None;
        self.next_attempt = now + RETRY;
        match error {
            Some(e) if !e.is_no_node() => state.reconnecting(e.to_string()),
            _ => state.lost(self.attempts),
        }
    }

    fn drain(&mut self, state: &mut Dashboard, now: Instant) -> Result<(), BusError> {
        let Some(p) = self.ports.as_ref() else { return Ok(()) };
        if let Some(s) = p.status.latest()? {
            state.status = Some(s);
            self.last_status = now;
        }
        for _ in 0..MAX_SAMPLES_PER_POLL {
            match p.samples.try_recv()? {
                Some(s) => state.push_sample(&s),
                None => break,
            }
        }
        if let Some(t) = p.truth.latest()? {
            state.truth = Some(t);
        }
        if let Some(a) = p.alarms.latest()? {
            state.alarm = Some(a);
        }
        Ok(())
    }
}
