//! The wire types of the bus (DESIGN.md "Bus contract"): fixed-size `#[repr(C)]` payloads with
//! versioned type names. iceoryx2 checks only a payload's name, size and alignment when a service
//! is opened, so every padding byte is an explicit field and `layout_tests` pins each offset.
//!
//! Codes on the wire are small integers; the `*_CODE` constants and the `code` helpers of
//! `sim_core` (`RunState::code`, `TripKind::code`, `Refusal::code`) define them.

use iceoryx2::prelude::ZeroCopySend;

/// The version of this module's layouts; every service carries it as its `wire-version` attribute.
pub const WIRE_VERSION: u32 = 1;
/// Drives of the conveyor (two main drives at the head, one auxiliary at the tail).
pub const DRIVES: usize = sim_core::plant::DRIVES;
/// Measured channels, in the order M_gn, M_gp, v_n, I0, I1, I2.
pub const CHANNELS: usize = sim_core::transducers::CHANNELS;
/// Slots in the fault-label table (one per fault kind, indexed by `FaultKind::index`).
pub const FAULT_SLOTS: usize = sim_core::fault::FAULT_KINDS;

/// `ControlCommand::for_tick` value meaning "latch at the next tick boundary".
pub const FOR_NEXT_TICK: u64 = u64::MAX;
/// `FaultLabel::end_ns` / `end` of a fault that lasts until cleared.
pub const NO_END: u64 = u64::MAX;

/// Index of each statistic in the `[u64; 4]` arrays of [`LoopHealth`].
pub const P50: usize = 0;
pub const P99: usize = 1;
pub const P999: usize = 2;
pub const MAX: usize = 3;

/// One transducer sample per tick (node → controllers, HMI, recorders).
///
/// `tick` is the index k of the tick just stepped: commands for tick k were latched before it.
/// `sim_time_ns` is the sim time the sample describes, the end of that tick: (k + 1)·dt (the
/// `t_s` column of the batch CSV files).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("scraper.Sample.v1")]
pub struct Sample {
    pub tick: u64,
    pub sim_time_ns: u64,
    /// CLOCK_MONOTONIC at publication (ns), comparable across processes on this machine.
    pub wall_time_ns: u64,
    /// Head sprocket torque (both main drives), N·m.
    pub m_gn: f64,
    /// Tail sprocket torque, N·m.
    pub m_gp: f64,
    /// Chain speed at the head sprocket, m/s.
    pub v_n: f64,
    /// One-cycle RMS current of drives 0, 1, 2, A.
    pub i0: f64,
    pub i1: f64,
    pub i2: f64,
}

impl Sample {
    /// The six channels in channel order.
    pub fn channels(&self) -> [f64; CHANNELS] {
        [self.m_gn, self.m_gp, self.v_n, self.i0, self.i1, self.i2]
    }
}

/// One fault in force, as a label for fault detection and isolation.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("scraper.FaultLabel.v1")]
pub struct FaultLabel {
    /// 0 = empty slot, else `FaultKind::index() + 1` (1 = U1 … 6 = U6, 7 = PS, 8 = PL).
    pub kind: u8,
    /// 1 when the fault acts at this sample's sim time.
    pub active: u8,
    /// Drives a phase fault acts on (bit d = drive d).
    pub drive_mask: u8,
    pub _pad: [u8; 5],
    /// First tick whose sample time lies at or after the onset.
    pub onset_tick: u64,
    pub onset_ns: u64,
    /// [`NO_END`] when the fault lasts until cleared.
    pub end_ns: u64,
    /// 0 = abrupt.
    pub ramp_ns: u64,
    pub magnitude: f64,
    /// The fault's effect at this sample's time: neutral + r(t)·(magnitude − neutral).
    pub effect: f64,
}

/// The noise-free channels and the fault labels (node → FDI scorers, tests).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("scraper.Truth.v1")]
pub struct Truth {
    pub tick: u64,
    pub sim_time_ns: u64,
    pub m_gn: f64,
    pub m_gp: f64,
    pub v_n: f64,
    pub i0: f64,
    pub i1: f64,
    pub i2: f64,
    /// Loading coefficient k_z.
    pub k_z: f64,
    /// Kinds active at this sample's time (bit = `FaultKind::index`).
    pub fault_mask: u32,
    /// Slots in use in `faults`.
    pub fault_count: u32,
    /// Indexed by `FaultKind::index`.
    pub faults: [FaultLabel; FAULT_SLOTS],
}

/// One drive's switchgear in [`Status`].
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("scraper.DriveStatus.v1")]
pub struct DriveStatus {
    /// 1 when the control voltage U_s is on.
    pub control_voltage: u8,
    /// 1 when the main contactor conducts.
    pub contactor: u8,
    /// 0 = none, else `TripKind::code`.
    pub trip_code: u8,
    pub _pad: [u8; 5],
    /// The measured value that tripped it (A, A², ratio or V; 0 for e-stop and watchdog).
    pub trip_value: f64,
    pub trip_tick: u64,
    /// Thermal image as a fraction of its trip level.
    pub thermal_fraction: f64,
    pub current_a: f64,
    pub motor_speed_rad_s: f64,
}

/// Health of the real-time loop. Percentiles are over the whole run so far, updated about every
/// 100 ms by the node's helper thread; counters are exact at the tick of the status.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("scraper.LoopHealth.v1")]
pub struct LoopHealth {
    /// Wake-up lateness after the absolute deadline, ns: [p50, p99, p99.9, max].
    pub lateness_ns: [u64; 4],
    /// Work of one tick (latch, step, publish), ns: [p50, p99, p99.9, max].
    pub compute_ns: [u64; 4],
    /// Time between two wake-ups, ns: [p50, p99, p99.9, max].
    pub cycle_ns: [u64; 4],
    /// Ticks stepped in the simulation's life (from a snapshot: counting those before it), which
    /// is the index of the next tick to step. Before the first tick it is the start tick: a
    /// lockstep controller may send its first command for this tick.
    pub ticks: u64,
    /// Deadlines skipped (overrun policy: skip and count, never burst).
    pub misses: u64,
    /// Longest run of consecutive skipped deadlines.
    pub longest_miss_run: u64,
    /// Ticks whose work took longer than one period.
    pub overruns: u64,
    /// Records the node's helper threads never saw because their channel was full: health
    /// records, and with `--record` recording records (the file says where, with a
    /// `Record::Dropped`).
    pub dropped_records: u64,
    pub fifo_granted: u8,
    pub mlock_granted: u8,
    pub affinity_granted: u8,
    pub _pad: [u8; 5],
}

/// Run state, control authority, switchgear and loop health (node → all).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("scraper.Status.v1")]
pub struct Status {
    /// The tick this status follows (as in [`Sample::tick`]).
    pub tick: u64,
    pub sim_time_ns: u64,
    pub wall_time_ns: u64,
    /// Control tick dt, ns.
    pub tick_ns: u64,
    pub seed: u64,
    /// `RunState::code`: 0 stopped, 1 starting, 2 running, 3 stopping, 4 tripped, 5 e-stop.
    pub run_state: u8,
    /// 0 local, 1 remote ([`CONTROL_LOCAL`], [`CONTROL_REMOTE`]).
    pub control_mode: u8,
    /// [`TIME_REALTIME`], [`TIME_AFAP`], [`TIME_PAUSED`] or [`TIME_LOCKSTEP`].
    pub time_mode: u8,
    pub estop: u8,
    pub breaker_closed: u8,
    pub numerical_fault: u8,
    /// 1 while a remote controller's heartbeat is fresh.
    pub controller_alive: u8,
    pub _pad: u8,
    pub fault_mask: u32,
    /// The operator's start/stop waiting for a remote controller: 0 none, 1 start, 2 stop.
    pub operator_command: u32,
    /// The remote controller's request to the operator (0 = none).
    pub controller_request: u32,
    /// Reason code of the last rejected controller command (0 = none yet).
    pub last_reject_reason: u32,
    /// Speed factor of `realtime` (sim seconds per wall second); 0 in the other modes.
    pub speed: f64,
    pub k_z: f64,
    /// Heartbeat of the last controller command latched.
    pub controller_heartbeat: u64,
    /// Controller commands rejected so far (invalid values, past or too far ahead).
    pub rejected_commands: u64,
    pub drives: [DriveStatus; DRIVES],
    pub health: LoopHealth,
}

/// What the node latched or saw, with its tick of effect (node → recorders, HMI).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("scraper.Event.v1")]
pub struct Event {
    /// Tick of effect.
    pub tick: u64,
    /// Sequence number, from 0, without gaps.
    pub seq: u64,
    /// One of the `EVENT_*` codes.
    pub kind: u16,
    /// One of the `SOURCE_*` codes.
    pub source: u8,
    /// 1 when the command was accepted.
    pub accepted: u8,
    /// 0 when accepted, else the reason code (`Refusal::code` or a `REASON_*`).
    pub reason: u32,
    /// Kind-specific (see the `EVENT_*` docs).
    pub arg0: u64,
    pub arg1: u64,
    pub value: f64,
}

/// A remote controller's command (controller → node).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("scraper.ControlCommand.v1")]
pub struct ControlCommand {
    /// The tick it is for: latched before that tick is stepped. [`FOR_NEXT_TICK`] = at the next
    /// boundary. A past tick or one too far ahead is rejected.
    pub for_tick: u64,
    /// Must change from command to command for the watchdog to see the controller alive.
    pub heartbeat: u64,
    /// Per drive: 0 off, 1 on; anything else is invalid.
    pub control_voltage: [u8; DRIVES],
    /// Per drive: 0 open, 1 close; anything else is invalid.
    pub contactor: [u8; DRIVES],
    pub _pad: [u8; 2],
    /// A request to the operator (0 = none), shown in [`Status::controller_request`].
    pub operator_request: u32,
    pub _pad2: u32,
}

/// Length of the text argument of an [`HmiRequest`].
pub const HMI_TEXT_LEN: usize = 256;
/// Length of the reason text of an [`HmiReply`].
pub const REASON_LEN: usize = 96;

/// An operator request (HMI → node); see the `HMI_*` kind codes for the arguments.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("scraper.HmiRequest.v1")]
pub struct HmiRequest {
    /// Chosen by the client; echoed in the reply.
    pub request_id: u64,
    /// One of the `HMI_*` codes.
    pub kind: u32,
    /// Kind-specific flags (see the `HMI_*` docs).
    pub flags: u32,
    pub f64_args: [f64; 4],
    pub u64_args: [u64; 4],
    /// UTF-8, zero-padded: the path of [`HMI_SNAPSHOT`].
    pub text: [u8; HMI_TEXT_LEN],
}

impl Default for HmiRequest {
    fn default() -> Self {
        Self {
            request_id: 0,
            kind: 0,
            flags: 0,
            f64_args: [0.0; 4],
            u64_args: [0; 4],
            text: [0; HMI_TEXT_LEN],
        }
    }
}

/// The node's answer to one [`HmiRequest`].
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("scraper.HmiReply.v1")]
pub struct HmiReply {
    pub request_id: u64,
    /// Tick of effect when accepted; the tick it was judged at when rejected.
    pub tick: u64,
    pub accepted: u8,
    pub _pad: [u8; 3],
    /// 0 when accepted, else `Refusal::code` or a `REASON_*` code.
    pub reason_code: u32,
    /// A value that goes with the reason (e.g. the thermal image in % of trip), else 0.
    pub value: f64,
    /// The reason in words, UTF-8, zero-padded.
    pub reason: [u8; REASON_LEN],
}

impl Default for HmiReply {
    fn default() -> Self {
        Self {
            request_id: 0,
            tick: 0,
            accepted: 0,
            _pad: [0; 3],
            reason_code: 0,
            value: 0.0,
            reason: [0; REASON_LEN],
        }
    }
}

impl HmiReply {
    /// The reason text up to its first zero byte (lossy on invalid UTF-8).
    pub fn reason_text(&self) -> String {
        let end = self.reason.iter().position(|b| *b == 0).unwrap_or(REASON_LEN);
        String::from_utf8_lossy(&self.reason[..end]).into_owned()
    }
}

// Control modes.
pub const CONTROL_LOCAL: u8 = 0;
pub const CONTROL_REMOTE: u8 = 1;

// Time modes.
pub const TIME_REALTIME: u8 = 0;
pub const TIME_AFAP: u8 = 1;
pub const TIME_PAUSED: u8 = 2;
pub const TIME_LOCKSTEP: u8 = 3;
/// [`HMI_SET_TIME_MODE`] argument only: leave `paused` for the mode before it.
pub const TIME_RESUME: u8 = 4;

// HMI request kinds.
/// Start; `u64_args[0]`: start order 0 = configured, 1 = auxiliary first, 2 = all at once.
pub const HMI_START: u32 = 1;
pub const HMI_STOP: u32 = 2;
pub const HMI_ESTOP: u32 = 3;
pub const HMI_RESET: u32 = 4;
/// Ramp k_z: `f64_args[0]` target (0 ≤ k_z ≤ 2), `u64_args[0]` ramp time, ns.
pub const HMI_SET_LOAD: u32 = 5;
/// Inject a fault: `u64_args[0]` kind code (1 = U1 … 8 = PL), `f64_args[0]` magnitude (unless
/// flag [`HMI_FLAG_DEFAULT_MAGNITUDE`]), `u64_args[1]` onset delay after the tick of effect (ns;
/// absolute sim time with flag [`HMI_FLAG_ABSOLUTE_ONSET`]),
/// `u64_args[2]` duration (ns, 0 = until cleared), `u64_args[3]` ramp (ns, 0 = abrupt),
/// flags bits 8–10 drive mask of a phase fault (0 = every drive).
pub const HMI_INJECT_FAULT: u32 = 6;
/// Clear a fault: `u64_args[0]` kind code, 0 = all.
pub const HMI_CLEAR_FAULT: u32 = 7;
/// `u64_args[0]`: 0 local, 1 remote.
pub const HMI_SET_CONTROL_MODE: u32 = 8;
/// No command: answered with the current tick (a liveness check).
pub const HMI_PING: u32 = 9;
/// Change the time mode: `u64_args[0]` one of [`TIME_REALTIME`] (speed factor in `f64_args[0]`,
/// 0 < k ≤ 1000; 0 means 1), [`TIME_AFAP`], [`TIME_PAUSED`], [`TIME_LOCKSTEP`] or
/// [`TIME_RESUME`] (back to the mode before the pause; a no-op when not paused). Answered at
/// once with the tick the new mode governs first (the next tick to step). `afap` with remote
/// control is refused ([`REASON_CONFLICT`]).
pub const HMI_SET_TIME_MODE: u32 = 10;
/// While paused: step exactly `u64_args[0]` (≥ 1) more ticks as fast as possible, then pause
/// again. Answered at once with the first of those ticks; refused with [`REASON_NOT_PAUSED`]
/// unless paused.
pub const HMI_STEP: u32 = 11;
/// Write a snapshot to the path in `text` (UTF-8, zero-padded; relative paths are relative to
/// the node's working directory, so send an absolute one). Taken at the next tick boundary T,
/// written off the loop thread; answered once the file is written, with `tick` = T (the
/// snapshot holds every input of the ticks before T, none of T), or refused with [`REASON_IO`]
/// and the error, or [`REASON_BUSY`] while another one is being written.
pub const HMI_SNAPSHOT: u32 = 12;
/// Play a scenario's timeline (Table 4) from the tick of effect: `u64_args[0]` its number,
/// 1 = S1 … 8 = S8. A new one replaces the one playing.
pub const HMI_PLAY_SCENARIO: u32 = 13;

/// [`HMI_INJECT_FAULT`]: use the catalogue's default magnitude.
pub const HMI_FLAG_DEFAULT_MAGNITUDE: u32 = 1;
/// [`HMI_INJECT_FAULT`]: `u64_args[1]` is the onset as absolute sim time (ns), not a delay.
pub const HMI_FLAG_ABSOLUTE_ONSET: u32 = 2;

// Reason codes of the bus (the model's refusals use `Refusal::code`, 1–11).
/// A value out of range, non-finite or unknown.
pub const REASON_INVALID: u32 = 100;
/// A request kind this node does not support (yet).
pub const REASON_NOT_SUPPORTED: u32 = 101;
/// A controller command for a tick already stepped.
pub const REASON_PAST_TICK: u32 = 102;
/// A controller command for a tick too far ahead.
pub const REASON_TOO_FAR_AHEAD: u32 = 103;
/// More commands for one tick than the node latches.
pub const REASON_TOO_MANY: u32 = 104;
/// A controller command whose heartbeat did not change since the last one taken (a stale or
/// stuck controller).
pub const REASON_STALE_HEARTBEAT: u32 = 109;
/// [`HMI_STEP`] while not paused.
pub const REASON_NOT_PAUSED: u32 = 105;
/// A snapshot is still being written.
pub const REASON_BUSY: u32 = 106;
/// The node could not write a file (the reason text has the error).
pub const REASON_IO: u32 = 107;
/// The request contradicts the node's modes (remote control with `afap`).
pub const REASON_CONFLICT: u32 = 108;

// Event kinds. The first eleven are the model's commands.
pub const EVENT_START: u16 = 1;
pub const EVENT_STOP: u16 = 2;
pub const EVENT_ESTOP: u16 = 3;
pub const EVENT_RESET: u16 = 4;
/// `value` target k_z, `arg0` ramp (ns).
pub const EVENT_SET_LOAD: u16 = 5;
/// `arg0` kind code, `arg1` onset (ns of sim time), `value` magnitude.
pub const EVENT_INJECT_FAULT: u16 = 6;
/// `arg0` kind code, 0 = all.
pub const EVENT_CLEAR_FAULT: u16 = 7;
/// `arg0` 0 local, 1 remote.
pub const EVENT_SET_CONTROL_MODE: u16 = 8;
/// A changed controller frame: `arg0` bit d control voltage of drive d, bit 3 + d contactor;
/// `arg1` heartbeat; `value` operator request.
pub const EVENT_CONTROL: u16 = 9;
pub const EVENT_WATCHDOG_EXPIRED: u16 = 10;
pub const EVENT_CONTROLLER_ALIVE: u16 = 11;
/// A protection trip latched: `arg0` drive, `arg1` `TripKind::code`, `value` the tripping value.
pub const EVENT_TRIP: u16 = 20;
/// A controller command rejected before it reached the model: `reason`, `arg0` its for_tick,
/// `arg1` its heartbeat.
pub const EVENT_CONTROL_REJECTED: u16 = 21;
/// The recording's writer fell behind and records were dropped (the file holds a
/// `Record::Dropped` at `tick`): `arg0` dropped in this burst, `arg1` dropped in all.
pub const EVENT_RECORDING_DROPPED: u16 = 22;
/// A snapshot written (`accepted` 1) or not (0, `reason` [`REASON_IO`]): `tick` its tick
/// boundary, `arg0` its size in bytes.
pub const EVENT_SNAPSHOT: u16 = 23;
/// The time mode changed: `tick` the first tick it governs, `arg0` the `TIME_*` code, `value`
/// the speed factor of `realtime`.
pub const EVENT_TIME_MODE: u16 = 24;

// Event sources.
pub const SOURCE_NODE: u8 = 0;
/// The command line: `--scenario`, `--fault`, `--control`.
pub const SOURCE_TIMELINE: u8 = 1;
pub const SOURCE_HMI: u8 = 2;
pub const SOURCE_CONTROLLER: u8 = 3;
pub const SOURCE_PLANT: u8 = 4;

/// Copies `s` into a zero-padded fixed buffer, cut at a character boundary.
pub fn fixed_text<const N: usize>(s: &str) -> [u8; N] {
    let mut out = [0u8; N];
    let mut w = FixedWriter::new(&mut out);
    let _ = core::fmt::Write::write_str(&mut w, s);
    out
}

/// A `fmt::Write` into a fixed byte buffer that cuts at a character boundary instead of
/// failing, so that reasons can be formatted without allocating.
pub struct FixedWriter<'a> {
    buf: &'a mut [u8],
    len: usize,
    /// Set at the first character that did not fit: nothing after it is written, so a cut
    /// text is always a prefix of the whole.
    cut: bool,
}

impl<'a> FixedWriter<'a> {
    pub fn new(buf: &'a mut [u8]) -> Self {
        buf.fill(0);
        Self { buf, len: 0, cut: false }
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}

impl core::fmt::Write for FixedWriter<'_> {
    fn write_str(&mut self, s: &str) -> core::fmt::Result {
        for c in s.chars() {
            let n = c.len_utf8();
            if self.cut || self.len + n > self.buf.len() {
                self.cut = true;
                return Ok(());
            }
            c.encode_utf8(&mut self.buf[self.len..self.len + n]);
            self.len += n;
        }
        Ok(())
    }
}

#[path = "wire/gateway.rs"]
mod gateway;
pub use gateway::*;

#[cfg(test)]
#[path = "wire/layout_tests.rs"]
mod layout_tests;
