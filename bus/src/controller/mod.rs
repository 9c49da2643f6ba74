//! # The reference controller: a template to copy
//!
//! `scraper-ctl` (`bus/src/bin/scraper-ctl.rs`) is this module plus a command line. It closes the
//! loop with a node in remote control (`scraper-sim run --control remote`) the way a user's own
//! controller would, using nothing but [`crate::client`] and [`crate::wire`]. Copy this directory
//! and the binary, and replace [`logic`] with your own control law.
//!
//! ## The parts
//!
//! 1. **Connect** ([`Controller::connect`]): [`Bus::open`] fails with `NoNode` when no node
//!    serves the instance. Then one subscription each to `samples` (a deep buffer, so that no
//!    tick is lost), `status`, `events` (the operator's start/stop as edges), a publisher on
//!    `control`, and a listener on `tick` to sleep on. Every service carries the `wire-version`
//!    attribute; a node of another version is refused with both versions named.
//! 2. **Pair each sample with its status** ([`Controller::poll`]): the node publishes, per tick
//!    k, its events, then `Sample` k, then `Status` k, then notifies `tick`. Sample k is handed to
//!    the logic only together with status k and every event up to tick k, and held back until
//!    status k has arrived, so that the logic sees the same inputs at the same tick in every run
//!    (what makes a lockstep run bit-identical).
//! 3. **Decide** ([`logic::Logic`]): a start sequencer, stop, and a load supervisor, on sim time
//!    only, with no I/O: unit-tested without a bus.
//! 4. **Answer sample k with the command for tick k + 1** ([`Controller::poll`]): `for_tick` =
//!    k + 1, a heartbeat that increases by one with every command (the node's watchdog counts a
//!    controller alive only while the heartbeat *changes*), the per-drive control voltage and
//!    contactor (0 or 1; anything else is rejected), and the operator-request code. In
//!    `realtime` the command must arrive within the tick (1 ms) or it is rejected as past and
//!    counted in `Status::rejected_commands`. Across hosts the round trip takes longer than a
//!    tick: the controller then learns a lead from the node's rejection events
//!    ([`lead::Lead`]) and answers sample k with the command for k + lead, which the node
//!    holds until its tick. Only samples that arrived after a `tick`
//!    notification are answered there: the one sample kept as history for a late subscriber
//!    is older than a tick, and its command would be rejected as past.
//! 5. **Lockstep** (`Status::time_mode == TIME_LOCKSTEP`): the node steps tick k only once the
//!    command for k has arrived (or its lockstep timeout, 1 s by default, has expired, which
//!    trips the drives as the watchdog does). Before its first tick s it publishes a "ready"
//!    status with `health.ticks == s`: the controller answers that status with the command for
//!    s, and every sample k with the command for k + 1, once each, in local control too (it
//!    paces the node).
//! 6. **Keep alive** (`realtime` only): when no sample has come for [`Options::watchdog_margin`]
//!    (a node that is late), the current frame is sent again for [`FOR_NEXT_TICK`] with a new
//!    heartbeat, so that the node's watchdog (100 ms by default) never fires while this process
//!    is healthy.
//! 7. **Leave cleanly** ([`Controller::shutdown`]): on SIGINT/SIGTERM everything is opened (the
//!    chain runs down) before the process exits; the node's watchdog then trips the drives with
//!    cause "watchdog", as for any controller that goes away. A killed controller sends
//!    nothing: the watchdog trips every drive within the watchdog time + 1 tick.
//!
//! ## The skeleton, without the logic
//!
//! ```no_run
//! use bus::client::Bus;
//! use bus::wire::*;
//! use std::time::Duration;
//!
//! let bus = Bus::open("rig")?; // BusError::NoNode (exit 3) without a live node
//! let samples = bus.samples(256)?;
//! let control = bus.controller()?;
//! let ticks = bus.ticks()?;
//! let mut heartbeat = 0;
//! loop {
//!     ticks.wait(Duration::from_millis(20))?; // one notification per published tick
//!     while let Some(s) = samples.try_recv()? {
//!         // Decide from sample k (and status k, events up to k) …
//!         heartbeat += 1;
//!         control.send(ControlCommand {
//!             for_tick: s.tick + 1,
//!             heartbeat,
//!             control_voltage: [1, 1, 1],
//!             contactor: [1, 1, 1],
//!             ..Default::default()
//!         })?;
//!     }
//! }
//! # Ok::<(), bus::BusError>(())
//! ```

pub mod lead;
pub mod logic;

use crate::client::{Bus, ControlSender, Subscription, TickListener};
use crate::error::BusError;
use crate::wire::*;
use lead::Lead;
use logic::{Action, Logic, Operator, Settings};
use std::collections::VecDeque;
use std::time::{Duration, Instant};

/// Samples the subscription holds while the controller is descheduled (over a quarter second).
pub const SAMPLE_BUFFER: usize = 256;
const STATUS_BUFFER: usize = 256;
const EVENT_BUFFER: usize = 256;
/// How long without a sample before asking whether the node still lives.
const NODE_CHECK: Duration = Duration::from_secs(1);

/// How the controller runs.
#[derive(Debug, Clone, Copy)]
pub struct Options {
    pub settings: Settings,
    /// In `realtime`: resend the current frame after this long without a sample.
    pub watchdog_margin: Duration,
}

impl Default for Options {
    fn default() -> Self {
        Self { settings: Settings::default(), watchdog_margin: Duration::from_millis(20) }
    }
}

/// Something worth telling the user.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Note {
    /// The first status: the node's tick, control and time mode.
    Connected { tick: u64, control_mode: u8, time_mode: u8 },
    /// The logic acted on the sample of `tick` (sim time `sim_time_ns`); its command is for
    /// `tick + 1`.
    Action { tick: u64, sim_time_ns: u64, action: Action },
    /// In realtime, commands arrived at the node after their tick (seen in the events up to
    /// sample `tick`): sample k is answered with the command for k + `lead_ticks` from now on.
    Lead { tick: u64, lead_ticks: u64 },
}

/// Why [`Controller::poll`] says to stop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stop {
    /// The node's process is gone.
    NodeGone,
}

/// Counters for the exit report.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Counters {
    pub samples: u64,
    /// Commands answering a sample (or, in lockstep, the "ready" status).
    pub commands: u64,
    /// Commands resent by the keep-alive.
    pub keepalives: u64,
    /// The last sample's tick.
    pub last_tick: Option<u64>,
    /// What the node's latest status counted as rejected (from every controller).
    pub node_rejected: u64,
    /// The realtime lead: sample k is answered with the command for k + `lead_ticks`.
    pub lead_ticks: u64,
}

/// A connected controller.
pub struct Controller {
    bus: Bus,
    samples: Subscription<Sample>,
    status: Subscription<Status>,
    events: Subscription<Event>,
    control: ControlSender,
    ticks: TickListener,
    opts: Options,
    logic: Logic,
    heartbeat: u64,
    lead: Lead,
    // Received, not yet handed to the logic (in publication order).
    sample_q: VecDeque<Sample>,
    status_q: VecDeque<Status>,
    event_q: VecDeque<Event>,
    newest_status: Option<u64>,
    /// The next tick the node steps, as far as the logic has seen.
    next_tick: Option<u64>,
    /// The tick of the last command that answered a sample or a lockstep status.
    sent_for: Option<u64>,
    time_mode: u8,
    connected: bool,
    notified: bool,
    last_sample_at: Instant,
    last_send_at: Instant,
    last_node_check: Instant,
    counters: Counters,
}

impl Controller {
    /// Opens every port on `bus`.
    pub fn connect(bus: Bus, opts: Options) -> Result<Self, BusError> {
        let samples = bus.samples(SAMPLE_BUFFER)?;
        let status = bus.status(STATUS_BUFFER)?;
        let events = bus.events(EVENT_BUFFER)?;
        let control = bus.controller()?;
        let ticks = bus.ticks()?;
        let now = Instant::now();
        Ok(Self {
            bus,
            samples,
            status,
            events,
            control,
            ticks,
            opts,
            logic: Logic::new(opts.settings),
            heartbeat: 0,
            lead: Lead::default(),
            sample_q: VecDeque::with_capacity(SAMPLE_BUFFER),
            status_q: VecDeque::with_capacity(STATUS_BUFFER),
            event_q: VecDeque::with_capacity(EVENT_BUFFER),
            newest_status: None,
            next_tick: None,
            sent_for: None,
            time_mode: TIME_REALTIME,
            connected: false,
            notified: false,
            last_sample_at: now,
            last_send_at: now,
            last_node_check: now,
            counters: Counters::default(),
        })
    }

    pub fn logic(&self) -> &Logic {
        &self.logic
    }

    pub fn counters(&self) -> Counters {
        Counters { lead_ticks: self.lead.ticks(), ..self.counters }
    }

    /// Waits up to the watchdog margin for the next tick, hands every complete tick to the logic
    /// and answers the newest. Returns `Some(Stop)` when the node is gone.
    pub fn poll(&mut self, mut on: impl FnMut(Note)) -> Result<Option<Stop>, BusError> {
        // An interrupted wait (a signal) is not an error: the caller checks for termination.
        if let Ok(n) = self.ticks.wait(self.opts.watchdog_margin)
            && n > 0
        {
            self.notified = true;
        }
        // Samples first: every status and event of an earlier tick was published before them.
        while let Some(s) = self.samples.try_recv()? {
            self.sample_q.push_back(s);
        }
        while let Some(s) = self.status.try_recv()? {
            self.newest_status = Some(s.tick);
            self.status_q.push_back(s);
        }
        while let Some(e) = self.events.try_recv()? {
            self.event_q.push_back(e);
        }

        let mut answered = None;
        while let Some(s) = self.sample_q.front().copied() {
            let newest_sample = self.sample_q.back().map_or(s.tick, |b| b.tick);
            let complete = self.newest_status.is_some_and(|t| t >= s.tick) || s.tick < newest_sample;
            if !complete {
                break;
            }
            self.sample_q.pop_front();
            self.feed(&s, &mut on);
            answered = Some(s.tick);
        }
        // Statuses without a sample: lockstep's "ready" status before the first tick, and those
        // the node republishes while it is paused or waits.
        if answered.is_none() && self.sample_q.is_empty() {
            while let Some(st) = self.status_q.pop_front() {
                self.status_once(&st, &mut on);
            }
        }

        if answered.is_some() {
            self.last_sample_at = Instant::now();
        }
        if self.time_mode == TIME_LOCKSTEP {
            // The node waits for the command for its next tick (the first one too, announced by
            // a "ready" status): send it once, in local control as well (it paces the node).
            if let Some(k) = self.next_tick
                && self.sent_for.is_none_or(|s| s < k)
            {
                self.send_for(k)?;
            }
        } else if let Some(k) = answered {
            if self.logic.remote() && self.notified {
                self.send_for(k + self.lead.ticks())?;
            }
        } else if self.logic.remote()
            && self.time_mode == TIME_REALTIME
            && self.last_send_at.elapsed() >= self.opts.watchdog_margin
        {
            self.send(FOR_NEXT_TICK)?;
            self.counters.keepalives += 1;
        }
        if self.last_sample_at.elapsed() >= NODE_CHECK && self.last_node_check.elapsed() >= NODE_CHECK {
            self.last_node_check = Instant::now();
            if !self.bus.node_alive() {
                return Ok(Some(Stop::NodeGone));
            }
        }
        Ok(None)
    }

    /// Hands sample `s` to the logic, after the statuses and events up to its tick.
    fn feed(&mut self, s: &Sample, on: &mut impl FnMut(Note)) {
        while let Some(e) = self.event_q.front().copied() {
            if e.tick > s.tick {
                break;
            }
            self.event_q.pop_front();
            if self.time_mode == TIME_REALTIME
                && let Some(lead_ticks) = self.lead.on_event(&e, self.heartbeat)
            {
                on(Note::Lead { tick: s.tick, lead_ticks });
            }
            // The operator's start and stop, accepted by the node (in remote control they are
            // requests for this controller).
            if e.source == SOURCE_HMI && e.accepted == 1 {
                match e.kind {
                    EVENT_START => self.logic.on_operator(Operator::Start),
                    EVENT_STOP => self.logic.on_operator(Operator::Stop),
                    _ => {}
                }
            }
        }
        while let Some(st) = self.status_q.front().copied() {
            if st.tick > s.tick {
                break;
            }
            self.status_q.pop_front();
            self.status_once(&st, on);
        }
        self.counters.samples += 1;
        self.counters.last_tick = Some(s.tick);
        self.next_tick = Some(s.tick + 1);
        let (tick, sim_time_ns) = (s.tick, s.sim_time_ns);
        self.logic.on_sample(s.sim_time_ns, [s.i0_a, s.i1_a, s.i2_a], &mut |action| {
            on(Note::Action { tick, sim_time_ns, action });
        });
    }

    fn status_once(&mut self, st: &Status, on: &mut impl FnMut(Note)) {
        if !self.connected {
            self.connected = true;
            on(Note::Connected { tick: st.tick, control_mode: st.control_mode, time_mode: st.time_mode });
        }
        self.time_mode = st.time_mode;
        self.next_tick = Some(st.health.ticks);
        self.counters.node_rejected = st.rejected_commands;
        let (tick, sim_time_ns) = (st.tick, st.sim_time_ns);
        self.logic.on_status(st, &mut |action| on(Note::Action { tick, sim_time_ns, action }));
    }

    /// The logic's current frame as a command for `for_tick`, with the next heartbeat.
    pub fn command(&mut self, for_tick: u64) -> ControlCommand {
        self.heartbeat += 1;
        let closed = self.logic.closed().map(u8::from);
        ControlCommand {
            for_tick,
            heartbeat: self.heartbeat,
            control_voltage: closed,
            contactor: closed,
            operator_request: self.logic.request(),
            ..Default::default()
        }
    }

    fn send_for(&mut self, k: u64) -> Result<(), BusError> {
        self.sent_for = Some(k);
        self.counters.commands += 1;
        self.send(k)
    }

    fn send(&mut self, for_tick: u64) -> Result<(), BusError> {
        let c = self.command(for_tick);
        self.last_send_at = Instant::now();
        self.control.send(c)
    }

    /// Opens every drive before the process leaves: at the next tick in realtime, at the tick
    /// after the last one answered in lockstep.
    pub fn shutdown(&mut self) -> Result<(), BusError> {
        if !self.logic.remote() {
            return Ok(());
        }
        let for_tick = match (self.time_mode, self.sent_for) {
            (TIME_LOCKSTEP, Some(k)) => k + 1,
            _ => FOR_NEXT_TICK,
        };
        self.heartbeat += 1;
        self.control.send(ControlCommand {
            for_tick,
            heartbeat: self.heartbeat,
            operator_request: self.logic.request(),
            ..Default::default()
        })
    }
}
