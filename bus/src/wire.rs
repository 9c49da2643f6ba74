//! The wire types of the bus (docs/controllers.md, "Services"): fixed-size `#[repr(C)]`
//! payloads with versioned type names. iceoryx2 checks only a payload's name, size and
//! alignment when a service is opened, so every padding byte is an explicit field and
//! `layout_tests` pins each offset.
//!
//! Codes on the wire are small integers; the `*_CODE` constants and the `code` helpers of
//! `sim_core` (`RunState::code`, `TripKind::code`, `Refusal::code`) define them. Measured
//! quantities carry the unit-suffixed names of the batch CSV columns (`v_n_m_s`, `m_gn_nm`, …).
//! The protocol's limits are in [`limits`] (re-exported here).
//!
//! Version 2 renamed the measured fields to the CSV names, fixed [`FAULT_SLOTS`] at 16, added
//! the spring forces to [`Truth`] and an expiry to every [`HmiRequest`]. Version 3 doubled
//! [`FAULT_SLOTS`] to 32 (the catalogue outgrew 16) and gave each [`FaultLabel`] its target
//! (channel, tendon, position); only those two types changed their names (`.v3`).
//!
//! ## Request expiry
//!
//! [`HmiRequest::expires_unix_ns`] is CLOCK_REALTIME (ns since the Unix epoch), not
//! CLOCK_MONOTONIC: a monotonic clock means nothing on another host, while the bus is meant to
//! be bridged to other hosts, whose realtime clocks are kept in step (NTP/PTP). The client sets
//! it from its own reply timeout; the node refuses a request whose expiry has passed
//! ([`REASON_EXPIRED`]) and never applies it, so a request the client gave up on (for example
//! while the node was frozen) cannot take effect later. 0 (no expiry) is refused as invalid.

use iceoryx2::prelude::ZeroCopySend;

pub mod codes;
pub mod limits;
pub use codes::*;
pub use limits::*;

/// The version of this module's layouts; every service carries it as its `wire-version` attribute.
pub const WIRE_VERSION: u32 = 3;
/// Drives of the conveyor (two main drives at the head, one auxiliary at the tail).
pub const DRIVES: usize = sim_core::plant::DRIVES;
/// Measured channels, in the order M_gn, M_gp, v_n, I0, I1, I2.
pub const CHANNELS: usize = sim_core::transducers::CHANNELS;
/// Slots in the fault-label table, indexed by `FaultKind::index`; a fixed 32 (the bits of the
/// `u32` fault masks) so that new fault kinds do not change the layout. Slots past the
/// catalogue stay empty (`kind` 0).
pub const FAULT_SLOTS: usize = 32;
const _: () = assert!(sim_core::fault::FAULT_KINDS <= FAULT_SLOTS);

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
#[type_name("scraper.Sample.v2")]
pub struct Sample {
    pub tick: u64,
    pub sim_time_ns: u64,
    /// CLOCK_MONOTONIC at publication (ns), comparable across processes on this machine.
    pub wall_time_ns: u64,
    /// Head sprocket torque (both main drives), N·m.
    pub m_gn_nm: f64,
    /// Tail sprocket torque, N·m.
    pub m_gp_nm: f64,
    /// Chain speed at the head sprocket, m/s.
    pub v_n_m_s: f64,
    /// One-cycle RMS current of drives 0, 1, 2, A.
    pub i0_a: f64,
    pub i1_a: f64,
    pub i2_a: f64,
}

impl Sample {
    /// The six channels in channel order.
    pub fn channels(&self) -> [f64; CHANNELS] {
        [self.m_gn_nm, self.m_gp_nm, self.v_n_m_s, self.i0_a, self.i1_a, self.i2_a]
    }
}

/// One fault in force, as a label for fault detection and isolation.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("scraper.FaultLabel.v3")]
pub struct FaultLabel {
    /// 0 = empty slot, else `FaultKind::index() + 1` (the catalogue's order, `scraper-sim faults`).
    pub kind: u8,
    /// 1 when the fault acts at this sample's sim time.
    pub active: u8,
    /// Drives a drive fault acts on (bit d = drive d).
    pub drive_mask: u8,
    /// Channel of a transducer fault: 0 = none, else the channel index + 1.
    pub channel: u8,
    /// Tendon of a chain fault: 0 = none, [`TENDON_UPPER`], [`TENDON_LOWER`] or [`TENDON_BOTH`].
    pub tendon: u8,
    pub _pad: [u8; 3],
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
    /// Position of a chain fault, m from the tail sprocket (0 for the others).
    pub position_m: f64,
}

/// The noise-free channels and the fault labels (node → FDI scorers, tests).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("scraper.Truth.v3")]
pub struct Truth {
    pub tick: u64,
    pub sim_time_ns: u64,
    /// The noise-free channels, units as in [`Sample`].
    pub m_gn_nm: f64,
    pub m_gp_nm: f64,
    pub v_n_m_s: f64,
    pub i0_a: f64,
    pub i1_a: f64,
    pub i2_a: f64,
    /// Loading coefficient k_z.
    pub k_z: f64,
    /// Largest and smallest chain spring force over the loop, N.
    pub f_max_n: f64,
    pub f_min_n: f64,
    /// Electromagnetic torque of motors 0, 1, 2, N·m.
    pub me0_nm: f64,
    pub me1_nm: f64,
    pub me2_nm: f64,
    /// Rotor speed of motors 0, 1, 2, rad/s.
    pub w0_rad_s: f64,
    pub w1_rad_s: f64,
    pub w2_rad_s: f64,
    /// Kinds active at this sample's time (bit = `FaultKind::index`).
    pub fault_mask: u32,
    /// Slots in use in `faults`.
    pub fault_count: u32,
    /// Indexed by `FaultKind::index`; slots past the catalogue stay empty.
    pub faults: [FaultLabel; FAULT_SLOTS],
}

/// One drive's switchgear in [`Status`].
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("scraper.DriveStatus.v2")]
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
#[type_name("scraper.LoopHealth.v2")]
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
#[type_name("scraper.Status.v2")]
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
    /// The operator's start/stop waiting for a remote controller: [`OPERATOR_NONE`],
    /// [`OPERATOR_START`] or [`OPERATOR_STOP`].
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
#[type_name("scraper.Event.v2")]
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
#[type_name("scraper.ControlCommand.v2")]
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

/// An operator request (HMI → node); see the `HMI_*` kind codes for the arguments.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("scraper.HmiRequest.v2")]
pub struct HmiRequest {
    /// Chosen by the client; echoed in the reply.
    pub request_id: u64,
    /// CLOCK_REALTIME (ns since the Unix epoch) after which the node must not apply the request
    /// (see the module docs); 0 is invalid.
    pub expires_unix_ns: u64,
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
            expires_unix_ns: 0,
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
#[type_name("scraper.HmiReply.v2")]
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
#[path = "wire/alarm.rs"]
mod alarm;
pub use alarm::*;

#[path = "wire/routed.rs"]
mod routed;
pub use routed::*;

#[cfg(test)]
#[path = "wire/layout_tests.rs"]
mod layout_tests;
