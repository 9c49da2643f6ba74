//! Pure conversions between the wire types and `sim_core`: validation of what arrives (invalid
//! values give an error with the reason, never a panic; non-finite floats are rejected) and
//! encoding of what the node publishes. Nothing here allocates.

use crate::wire::*;
use core::fmt;
use sim_core::command::{Command, ControlFrame, ControlMode, DriveRequest, Refusal, Verdict};
use sim_core::fault::{ALL_DRIVES, FaultKind, FaultSpec, FaultTable};
use sim_core::outputs::{OperatorCommand, Outputs};
use sim_core::params::StartOrder;
use sim_core::profile::Activation;
use sim_core::scenario::SCENARIOS;
use sim_core::simulation::{MAX_LOAD, MAX_RAMP_NS};

/// Why a wire value was not turned into a command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum WireError {
    /// A per-drive byte other than 0 or 1.
    InvalidSwitch {
        field: &'static str,
        drive: usize,
        value: u8,
    },
    NonFinite {
        field: &'static str,
    },
    OutOfRange {
        field: &'static str,
        value: f64,
        min: f64,
        max: f64,
    },
    UnknownRequest {
        kind: u32,
    },
    UnknownFault {
        code: u64,
    },
    UnknownStartOrder {
        code: u64,
    },
    UnknownControlMode {
        code: u64,
    },
    UnknownScenario {
        code: u64,
    },
    InvalidDriveMask {
        mask: u32,
    },
    UnknownTimeMode {
        code: u64,
    },
    /// A text argument that is empty or not UTF-8.
    InvalidText {
        why: &'static str,
    },
    /// A request kind that a later step implements.
    NotSupported {
        what: &'static str,
    },
}

impl WireError {
    /// The reason code on the wire.
    pub fn code(&self) -> u32 {
        match self {
            Self::NotSupported { .. } => REASON_NOT_SUPPORTED,
            _ => REASON_INVALID,
        }
    }
}

impl fmt::Display for WireError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::InvalidSwitch { field, drive, value } => {
                write!(f, "{field}[{drive}] = {value}: allowed 0 or 1")
            }
            Self::NonFinite { field } => write!(f, "{field} is not a finite number"),
            Self::OutOfRange { field, value, min, max } => {
                // Huge values in exponent form, so that the allowed range fits the reply.
                if value.abs() >= 1.0e9 {
                    write!(f, "{field} = {value:e} out of range: allowed {min} ≤ x ≤ {max}")
                } else {
                    write!(f, "{field} = {value} out of range: allowed {min} ≤ x ≤ {max}")
                }
            }
            Self::UnknownRequest { kind } => write!(f, "unknown request kind {kind}"),
            Self::UnknownFault { code } => write!(f, "unknown fault code {code}: allowed 1 (U1) … 8 (PL)"),
            Self::UnknownStartOrder { code } => write!(f, "unknown start order {code}: allowed 0, 1, 2"),
            Self::UnknownControlMode { code } => {
                write!(f, "unknown control mode {code}: allowed 0 local, 1 remote")
            }
            Self::UnknownScenario { code } => write!(f, "unknown scenario {code}: allowed 1 (S1) … 8 (S8)"),
            Self::InvalidDriveMask { mask } => write!(f, "drive mask {mask:#b} names no valid drive"),
            Self::UnknownTimeMode { code } => write!(
                f,
                "unknown time mode {code}: allowed 0 realtime, 1 afap, 2 paused, 3 lockstep, 4 resume"
            ),
            Self::InvalidText { why } => f.write_str(why),
            Self::NotSupported { what } => write!(f, "{what} is not supported by this node yet"),
        }
    }
}

impl std::error::Error for WireError {}

fn switch(field: &'static str, drive: usize, value: u8) -> Result<bool, WireError> {
    match value {
        0 => Ok(false),
        1 => Ok(true),
        _ => Err(WireError::InvalidSwitch { field, drive, value }),
    }
}

/// A controller command's frame, validated.
pub fn control_frame(c: &ControlCommand) -> Result<ControlFrame, WireError> {
    let mut frame = ControlFrame { operator_request: c.operator_request, ..Default::default() };
    for d in 0..DRIVES {
        frame.drives[d] = DriveRequest {
            control_voltage_on: switch("control_voltage", d, c.control_voltage[d])?,
            contactor_closed: switch("contactor", d, c.contactor[d])?,
        };
    }
    Ok(frame)
}

/// The wire code of a fault kind: `index + 1`.
pub fn fault_code(kind: FaultKind) -> u8 {
    kind.index() as u8 + 1
}

/// A fault kind from its wire code (1 …); 0 is `None` where "all" is allowed.
pub fn fault_kind(code: u64) -> Result<Option<FaultKind>, WireError> {
    if code == 0 {
        return Ok(None);
    }
    usize::try_from(code - 1)
        .ok()
        .and_then(FaultKind::from_index)
        .map(Some)
        .ok_or(WireError::UnknownFault { code })
}

fn finite(field: &'static str, v: f64) -> Result<f64, WireError> {
    if v.is_finite() { Ok(v) } else { Err(WireError::NonFinite { field }) }
}

fn in_range(field: &'static str, v: f64, min: f64, max: f64) -> Result<f64, WireError> {
    let v = finite(field, v)?;
    if (min..=max).contains(&v) { Ok(v) } else { Err(WireError::OutOfRange { field, value: v, min, max }) }
}

fn ns_in_range(field: &'static str, v: u64, max: u64) -> Result<u64, WireError> {
    if v <= max {
        Ok(v)
    } else {
        Err(WireError::OutOfRange { field, value: v as f64, min: 0.0, max: max as f64 })
    }
}

/// Longest onset delay or fault duration an HMI request may ask for: 11 days.
pub const MAX_FAULT_TIME_NS: u64 = 1_000_000_000_000_000;

/// Most ticks one [`HMI_STEP`] may ask for (about 11.6 days of sim time at 1 ms).
pub const MAX_STEP_TICKS: u64 = 1_000_000_000;

/// A time-mode change ([`HMI_SET_TIME_MODE`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TimeRequest {
    Realtime {
        speed: f64,
    },
    Afap,
    Pause,
    Lockstep,
    /// Back to the mode before the pause.
    Resume,
}

/// What an operator request asks of the node.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum HmiAction {
    /// A command for the model.
    Command(Command),
    /// Nothing: answered with the current tick.
    Ping,
    /// Play the scenario `SCENARIOS[index]` from the tick of effect.
    PlayScenario(usize),
    SetTime(TimeRequest),
    /// Step this many ticks while paused.
    Step(u64),
    /// Write a snapshot to the path in the request's `text` (validated: non-empty UTF-8).
    Snapshot,
}

/// What an HMI request asks for, taking effect at sim time `now_ns`; validated.
pub fn hmi_action(r: &HmiRequest, now_ns: u64) -> Result<HmiAction, WireError> {
    let a = &r.u64_args;
    let cmd = match r.kind {
        HMI_START => Command::Start {
            order: match a[0] {
                0 => None,
                1 => Some(StartOrder::AuxiliaryFirst),
                2 => Some(StartOrder::AllAtOnce),
                code => return Err(WireError::UnknownStartOrder { code }),
            },
        },
        HMI_STOP => Command::Stop,
        HMI_ESTOP => Command::EStop,
        HMI_RESET => Command::Reset,
        HMI_SET_LOAD => Command::SetLoad {
            target: in_range("load target", r.f64_args[0], 0.0, MAX_LOAD)?,
            ramp_ns: ns_in_range("load ramp (ns)", a[0], MAX_RAMP_NS)?,
        },
        HMI_INJECT_FAULT => Command::InjectFault(fault_spec(r, now_ns)?),
        HMI_CLEAR_FAULT => Command::ClearFault(fault_kind(a[0])?),
        HMI_SET_CONTROL_MODE => Command::SetControlMode(match a[0] {
            0 => ControlMode::Local,
            1 => ControlMode::Remote,
            code => return Err(WireError::UnknownControlMode { code }),
        }),
        HMI_PING => return Ok(HmiAction::Ping),
        HMI_PLAY_SCENARIO => {
            let n = usize::try_from(a[0]).unwrap_or(usize::MAX);
            if n == 0 || n > SCENARIOS.len() {
                return Err(WireError::UnknownScenario { code: a[0] });
            }
            return Ok(HmiAction::PlayScenario(n - 1));
        }
        HMI_SET_TIME_MODE => return time_request(r).map(HmiAction::SetTime),
        HMI_STEP => {
            if a[0] == 0 || a[0] > MAX_STEP_TICKS {
                return Err(WireError::OutOfRange {
                    field: "ticks to step",
                    value: a[0] as f64,
                    min: 1.0,
                    max: MAX_STEP_TICKS as f64,
                });
            }
            return Ok(HmiAction::Step(a[0]));
        }
        HMI_SNAPSHOT => {
            crate::recorder::request_path(&r.text).map_err(|why| WireError::InvalidText { why })?;
            return Ok(HmiAction::Snapshot);
        }
        kind => return Err(WireError::UnknownRequest { kind }),
    };
    Ok(HmiAction::Command(cmd))
}

fn time_request(r: &HmiRequest) -> Result<TimeRequest, WireError> {
    let code = r.u64_args[0];
    Ok(match u8::try_from(code) {
        Ok(TIME_REALTIME) => {
            let speed = if r.f64_args[0] == 0.0 { 1.0 } else { r.f64_args[0] };
            let speed = finite("speed", speed)?;
            if !(speed > 0.0 && speed <= crate::node::MAX_SPEED) {
                return Err(WireError::OutOfRange {
                    field: "speed",
                    value: speed,
                    min: 0.0,
                    max: crate::node::MAX_SPEED,
                });
            }
            TimeRequest::Realtime { speed }
        }
        Ok(TIME_AFAP) => TimeRequest::Afap,
        Ok(TIME_PAUSED) => TimeRequest::Pause,
        Ok(TIME_LOCKSTEP) => TimeRequest::Lockstep,
        Ok(TIME_RESUME) => TimeRequest::Resume,
        _ => return Err(WireError::UnknownTimeMode { code }),
    })
}

fn fault_spec(r: &HmiRequest, now_ns: u64) -> Result<FaultSpec, WireError> {
    let kind = fault_kind(r.u64_args[0])?.ok_or(WireError::UnknownFault { code: 0 })?;
    let info = kind.info();
    let magnitude = if r.flags & HMI_FLAG_DEFAULT_MAGNITUDE != 0 {
        info.default_magnitude
    } else {
        let (lo, hi) = info.magnitude_range;
        in_range("fault magnitude", r.f64_args[0], lo, hi)?
    };
    let onset = ns_in_range("fault onset (ns)", r.u64_args[1], MAX_FAULT_TIME_NS)?;
    let duration = ns_in_range("fault duration (ns)", r.u64_args[2], MAX_FAULT_TIME_NS)?;
    let ramp_ns = ns_in_range("fault ramp (ns)", r.u64_args[3], MAX_FAULT_TIME_NS)?;
    let mask = (r.flags >> 8) & 0xff;
    let drive_mask = match mask {
        0 => ALL_DRIVES,
        m if m <= u32::from(ALL_DRIVES) => m as u8,
        m => return Err(WireError::InvalidDriveMask { mask: m }),
    };
    let onset_ns = if r.flags & HMI_FLAG_ABSOLUTE_ONSET != 0 { onset } else { now_ns + onset };
    let end_ns = if duration == 0 { u64::MAX } else { onset_ns + duration };
    let spec =
        FaultSpec { kind, activation: Activation { onset_ns, end_ns, ramp_ns }, magnitude, drive_mask };
    Ok(spec)
}

/// The event kind of a model command.
pub fn command_event_kind(c: &Command) -> u16 {
    match c {
        Command::Start { .. } => EVENT_START,
        Command::Stop => EVENT_STOP,
        Command::EStop => EVENT_ESTOP,
        Command::Reset => EVENT_RESET,
        Command::SetLoad { .. } => EVENT_SET_LOAD,
        Command::InjectFault(_) => EVENT_INJECT_FAULT,
        Command::ClearFault(_) => EVENT_CLEAR_FAULT,
        Command::SetControlMode(_) => EVENT_SET_CONTROL_MODE,
        Command::Control(_) => EVENT_CONTROL,
        Command::WatchdogExpired => EVENT_WATCHDOG_EXPIRED,
        Command::ControllerAlive => EVENT_CONTROLLER_ALIVE,
    }
}

/// Drive bits of a frame: bit d control voltage of drive d, bit 3 + d its contactor.
pub fn frame_bits(f: &ControlFrame) -> u64 {
    let mut bits = 0;
    for (d, r) in f.drives.iter().enumerate() {
        bits |= u64::from(r.control_voltage_on) << d;
        bits |= u64::from(r.contactor_closed) << (DRIVES + d);
    }
    bits
}

/// The event of one latched command and its verdict (`seq` left 0 for the node to number).
pub fn command_event(c: &Command, verdict: &Verdict, tick: u64, source: u8, heartbeat: u64) -> Event {
    let (accepted, reason) = match verdict {
        Verdict::Accepted => (1, 0),
        Verdict::Rejected(r) => (0, r.code()),
    };
    let mut e = Event { tick, kind: command_event_kind(c), source, accepted, reason, ..Default::default() };
    match *c {
        Command::Start { order } => {
            e.arg0 = match order {
                None => 0,
                Some(StartOrder::AuxiliaryFirst) => 1,
                Some(StartOrder::AllAtOnce) => 2,
            }
        }
        Command::SetLoad { target, ramp_ns } => {
            e.value = target;
            e.arg0 = ramp_ns;
        }
        Command::InjectFault(s) => {
            e.arg0 = fault_code(s.kind).into();
            e.arg1 = s.activation.onset_ns;
            e.value = s.magnitude;
        }
        Command::ClearFault(k) => e.arg0 = k.map_or(0, |k| fault_code(k).into()),
        Command::SetControlMode(m) => e.arg0 = u64::from(m == ControlMode::Remote),
        Command::Control(f) => {
            e.arg0 = frame_bits(&f);
            e.arg1 = heartbeat;
            e.value = f64::from(f.operator_request);
        }
        _ => {}
    }
    e
}

/// The value that goes with a refusal in an [`HmiReply`].
pub fn refusal_value(r: &Refusal) -> f64 {
    match *r {
        Refusal::ThermalStillHot { percent_of_trip, .. } => percent_of_trip,
        Refusal::UndervoltageStillPresent { volts } => volts,
        Refusal::RestartLockout { remaining_s } => remaining_s,
        Refusal::TripLatched { drive } | Refusal::PhaseFaultStillOn { drive } => f64::from(drive),
        _ => 0.0,
    }
}

/// A reply: accepted at `tick`, or rejected with a code, a value and a reason in words.
pub fn reply(request_id: u64, tick: u64, outcome: Result<(), (u32, f64, &dyn fmt::Display)>) -> HmiReply {
    let mut r = HmiReply { request_id, tick, ..Default::default() };
    match outcome {
        Ok(()) => r.accepted = 1,
        Err((code, value, why)) => {
            r.reason_code = code;
            r.value = value;
            let mut w = FixedWriter::new(&mut r.reason);
            let _ = fmt::Write::write_fmt(&mut w, format_args!("{why}"));
        }
    }
    r
}

/// The sample of the tick just stepped.
pub fn sample(o: &Outputs, wall_time_ns: u64) -> Sample {
    let m = &o.measured;
    Sample {
        tick: o.tick,
        sim_time_ns: o.t_ns,
        wall_time_ns,
        m_gn: m[0],
        m_gp: m[1],
        v_n: m[2],
        i0: m[3],
        i1: m[4],
        i2: m[5],
    }
}

/// The truth of the tick just stepped, with the fault table's labels.
pub fn truth(o: &Outputs, faults: &FaultTable, tick_ns: u64) -> Truth {
    let t = &o.truth;
    let mut out = Truth {
        tick: o.tick,
        sim_time_ns: o.t_ns,
        m_gn: t[0],
        m_gp: t[1],
        v_n: t[2],
        i0: t[3],
        i1: t[4],
        i2: t[5],
        k_z: o.k_z,
        fault_mask: u32::from(o.fault_mask),
        ..Default::default()
    };
    for f in faults.iter() {
        let a = f.activation;
        out.faults[f.kind.index()] = FaultLabel {
            kind: fault_code(f.kind),
            active: u8::from(a.is_active(o.t_ns)),
            drive_mask: f.drive_mask,
            _pad: [0; 5],
            // The sample of tick k describes t = (k + 1)·dt.
            onset_tick: a.onset_ns.div_ceil(tick_ns).saturating_sub(1),
            onset_ns: a.onset_ns,
            end_ns: a.end_ns,
            ramp_ns: a.ramp_ns,
            magnitude: f.magnitude,
            effect: f.effect(o.t_ns),
        };
        out.fault_count += 1;
    }
    out
}

/// The switchgear part of a status (loop health and node fields are the node's).
pub fn fill_status(s: &mut Status, o: &Outputs) {
    s.tick = o.tick;
    s.sim_time_ns = o.t_ns;
    s.run_state = o.run_state.code();
    s.control_mode = match o.control_mode {
        ControlMode::Local => CONTROL_LOCAL,
        ControlMode::Remote => CONTROL_REMOTE,
    };
    s.estop = o.estop_latched.into();
    s.breaker_closed = o.breaker_closed.into();
    s.numerical_fault = o.numerical_fault.into();
    s.fault_mask = o.fault_mask.into();
    s.operator_command = match o.operator_command {
        OperatorCommand::None => 0,
        OperatorCommand::Start => 1,
        OperatorCommand::Stop => 2,
    };
    s.controller_request = o.controller_request;
    s.k_z = o.k_z;
    for d in 0..DRIVES {
        let ds = &mut s.drives[d];
        ds.control_voltage = o.control_voltage_on[d].into();
        ds.contactor = o.contactor_closed[d].into();
        match o.trips[d] {
            Some(t) => {
                ds.trip_code = t.kind.code();
                ds.trip_value = t.value;
                ds.trip_tick = t.tick;
            }
            None => {
                ds.trip_code = 0;
                ds.trip_value = 0.0;
                ds.trip_tick = 0;
            }
        }
        ds.thermal_fraction = o.thermal_fraction[d];
        ds.current_a = o.current_a[d];
        ds.motor_speed_rad_s = o.motor_speed_rad_s[d];
    }
}

/// Request builders for clients.
impl HmiRequest {
    fn of(kind: u32) -> Self {
        Self { kind, ..Default::default() }
    }

    /// Start with the configured order.
    pub fn start() -> Self {
        Self::of(HMI_START)
    }

    pub fn stop() -> Self {
        Self::of(HMI_STOP)
    }

    pub fn estop() -> Self {
        Self::of(HMI_ESTOP)
    }

    pub fn reset() -> Self {
        Self::of(HMI_RESET)
    }

    pub fn ping() -> Self {
        Self::of(HMI_PING)
    }

    /// Ramp k_z to `target` over `ramp_ns`.
    pub fn set_load(target: f64, ramp_ns: u64) -> Self {
        let mut r = Self::of(HMI_SET_LOAD);
        r.f64_args[0] = target;
        r.u64_args[0] = ramp_ns;
        r
    }

    /// Inject a fault `delay_ns` after the tick of effect; `magnitude` `None` = the default.
    pub fn inject_fault(kind: FaultKind, magnitude: Option<f64>, delay_ns: u64, duration_ns: u64) -> Self {
        let mut r = Self::of(HMI_INJECT_FAULT);
        r.u64_args = [fault_code(kind).into(), delay_ns, duration_ns, 0];
        match magnitude {
            Some(m) => r.f64_args[0] = m,
            None => r.flags |= HMI_FLAG_DEFAULT_MAGNITUDE,
        }
        r
    }

    /// Clear one fault kind, or all.
    pub fn clear_fault(kind: Option<FaultKind>) -> Self {
        let mut r = Self::of(HMI_CLEAR_FAULT);
        r.u64_args[0] = kind.map_or(0, |k| fault_code(k).into());
        r
    }

    /// Change the time mode (`TIME_*`); `speed` matters for [`TIME_REALTIME`] only.
    pub fn set_time_mode(mode: u8, speed: f64) -> Self {
        let mut r = Self::of(HMI_SET_TIME_MODE);
        r.u64_args[0] = mode.into();
        r.f64_args[0] = speed;
        r
    }

    /// Step `ticks` while paused.
    pub fn step(ticks: u64) -> Self {
        let mut r = Self::of(HMI_STEP);
        r.u64_args[0] = ticks;
        r
    }

    /// Write a snapshot to `path` (send an absolute one: the node resolves relative paths
    /// against its own working directory). A path longer than [`HMI_TEXT_LEN`] bytes is cut:
    /// [`HmiRequest::try_snapshot`] refuses it instead.
    pub fn snapshot(path: &str) -> Self {
        let mut r = Self::of(HMI_SNAPSHOT);
        r.text = fixed_text(path);
        r
    }

    /// [`HmiRequest::snapshot`], refused when the path is empty or longer than
    /// [`HMI_TEXT_LEN`] bytes.
    pub fn try_snapshot(path: &str) -> Result<Self, WireError> {
        if path.len() > HMI_TEXT_LEN {
            return Err(WireError::InvalidText { why: "the snapshot path is longer than 256 bytes" });
        }
        let r = Self::snapshot(path);
        crate::recorder::request_path(&r.text).map_err(|why| WireError::InvalidText { why })?;
        Ok(r)
    }

    pub fn set_control_mode(mode: ControlMode) -> Self {
        let mut r = Self::of(HMI_SET_CONTROL_MODE);
        r.u64_args[0] = u64::from(mode == ControlMode::Remote);
        r
    }
}

impl ControlCommand {
    /// Every drive with the same control voltage and contactor request.
    pub fn all(for_tick: u64, heartbeat: u64, on: bool) -> Self {
        let v = u8::from(on);
        Self {
            for_tick,
            heartbeat,
            control_voltage: [v; DRIVES],
            contactor: [v; DRIVES],
            ..Default::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn control_frames_are_validated() {
        let ok = ControlCommand::all(5, 1, true);
        let f = control_frame(&ok).unwrap();
        assert!(f.drives.iter().all(|d| d.contactor_closed && d.control_voltage_on));
        let mut bad = ok;
        bad.contactor[2] = 2;
        let e = control_frame(&bad).unwrap_err();
        assert_eq!(e, WireError::InvalidSwitch { field: "contactor", drive: 2, value: 2 });
        assert!(e.to_string().contains("contactor[2] = 2"));
    }

    #[test]
    fn hmi_requests_reject_bad_values() {
        assert!(matches!(
            hmi_action(&HmiRequest::start(), 0),
            Ok(HmiAction::Command(Command::Start { order: None }))
        ));
        assert!(matches!(hmi_action(&HmiRequest::ping(), 0), Ok(HmiAction::Ping)));
        let mut play = HmiRequest { kind: HMI_PLAY_SCENARIO, ..Default::default() };
        play.u64_args[0] = 4;
        assert_eq!(hmi_action(&play, 0), Ok(HmiAction::PlayScenario(3)));
        play.u64_args[0] = 9;
        assert!(matches!(hmi_action(&play, 0), Err(WireError::UnknownScenario { code: 9 })));
        for bad in [f64::NAN, f64::INFINITY, -0.5, 2.5] {
            let e = hmi_action(&HmiRequest::set_load(bad, 0), 0).unwrap_err();
            assert_eq!(e.code(), REASON_INVALID, "{bad}");
        }
        let mut r = HmiRequest::inject_fault(FaultKind::LowerGutterDust, Some(f64::NAN), 0, 0);
        assert!(matches!(hmi_action(&r, 0), Err(WireError::NonFinite { .. })));
        r.u64_args[0] = 99;
        assert!(matches!(hmi_action(&r, 0), Err(WireError::UnknownFault { code: 99 })));
        let r = HmiRequest { kind: 77, ..Default::default() };
        assert!(matches!(hmi_action(&r, 0), Err(WireError::UnknownRequest { kind: 77 })));
        let r = HmiRequest { kind: HMI_STEP, ..Default::default() };
        assert_eq!(hmi_action(&r, 0).unwrap_err().code(), REASON_INVALID);
    }

    #[test]
    fn time_step_and_snapshot_requests() {
        let mut r = HmiRequest { kind: HMI_SET_TIME_MODE, ..Default::default() };
        assert_eq!(hmi_action(&r, 0), Ok(HmiAction::SetTime(TimeRequest::Realtime { speed: 1.0 })));
        r.f64_args[0] = 2.5;
        assert_eq!(hmi_action(&r, 0), Ok(HmiAction::SetTime(TimeRequest::Realtime { speed: 2.5 })));
        for bad in [-1.0, 1001.0, f64::NAN] {
            r.f64_args[0] = bad;
            assert_eq!(hmi_action(&r, 0).unwrap_err().code(), REASON_INVALID, "{bad}");
        }
        for (code, want) in [
            (TIME_AFAP, TimeRequest::Afap),
            (TIME_PAUSED, TimeRequest::Pause),
            (TIME_LOCKSTEP, TimeRequest::Lockstep),
            (TIME_RESUME, TimeRequest::Resume),
        ] {
            r.u64_args[0] = code.into();
            assert_eq!(hmi_action(&r, 0), Ok(HmiAction::SetTime(want)));
        }
        r.u64_args[0] = 5;
        assert!(hmi_action(&r, 0).unwrap_err().to_string().contains("unknown time mode 5"));
        let mut step = HmiRequest { kind: HMI_STEP, ..Default::default() };
        step.u64_args[0] = 7;
        assert_eq!(hmi_action(&step, 0), Ok(HmiAction::Step(7)));
        let mut snap = HmiRequest { kind: HMI_SNAPSHOT, ..Default::default() };
        assert!(hmi_action(&snap, 0).unwrap_err().to_string().contains("path is empty"));
        snap.text = fixed_text("/tmp/x.snap");
        assert_eq!(hmi_action(&snap, 0), Ok(HmiAction::Snapshot));
        assert_eq!(HmiRequest::try_snapshot("/tmp/x.snap").unwrap().text, snap.text);
        assert!(HmiRequest::try_snapshot(&"x".repeat(HMI_TEXT_LEN + 1)).is_err());
        assert!(HmiRequest::try_snapshot("").is_err());
        snap.text[0] = 0xff;
        assert!(hmi_action(&snap, 0).unwrap_err().to_string().contains("not UTF-8"));
    }

    #[test]
    fn fault_injection_is_relative_to_the_tick_of_effect() {
        let r = HmiRequest::inject_fault(FaultKind::VnTransducer, None, 500, 1000);
        let Ok(HmiAction::Command(Command::InjectFault(s))) = hmi_action(&r, 2_000) else { panic!() };
        assert_eq!((s.activation.onset_ns, s.activation.end_ns), (2_500, 3_500));
        let mut abs = r;
        abs.flags |= HMI_FLAG_ABSOLUTE_ONSET;
        let Ok(HmiAction::Command(Command::InjectFault(s))) = hmi_action(&abs, 2_000) else { panic!() };
        assert_eq!((s.activation.onset_ns, s.activation.end_ns), (500, 1_500));
        assert_eq!(s.magnitude, FaultKind::VnTransducer.info().default_magnitude);
        assert!(s.validate().is_ok());
    }

    #[test]
    fn replies_carry_the_reason() {
        let r = reply(7, 42, Err((Refusal::EStopLatched.code(), 0.0, &Refusal::EStopLatched)));
        assert_eq!((r.request_id, r.tick, r.accepted, r.reason_code), (7, 42, 0, 1));
        assert_eq!(r.reason_text(), "e-stop latched, send reset first");
        let long = "é".repeat(200);
        let r = reply(1, 1, Err((1, 0.0, &long)));
        assert_eq!(r.reason_text().chars().count(), REASON_LEN / 2);
    }
}
