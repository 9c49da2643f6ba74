//! Reads and writes of the four tables against the map: encoding of the process image, and the
//! checks and effects of writes (exceptions 02, 03 and 06). No I/O: a write returns the
//! [`Effect`]s for the bus, which the server sends after releasing the lock.

use super::map::{CHANNELS, Entry, Point, Table, Type, lookup, table_end};
use crate::authority::{Authority, Beat, PeerId, Refused};
use crate::image::Image;
use crate::link::Outputs;
use bus::wire::{
    HMI_CLEAR_FAULT, HMI_ESTOP, HMI_FLAG_DEFAULT_MAGNITUDE, HMI_INJECT_FAULT, HMI_RESET, HMI_SET_LOAD,
    HMI_START, HMI_STOP, HmiRequest,
};
use tokio_modbus::ExceptionCode;

/// Most bits one read may ask for, and most registers (the protocol's limits).
pub const MAX_READ_BITS: u16 = 2000;
pub const MAX_READ_WORDS: u16 = 125;
/// Fault codes the node knows: 1 … the catalogue's length (`fault_code`).
pub const FAULT_CODES: u16 = bus::catalog::FAULT_KINDS as u16;
/// Largest `k_z_setpoint` (2.000).
pub const K_Z_SETPOINT_MAX: u16 = 2000;

/// The gateway's own state behind the map: the outputs, the holding registers, the authority.
#[derive(Debug, Clone)]
pub struct Core {
    pub authority: Authority,
    pub outputs: Outputs,
    pub heartbeat: u16,
    pub k_z_setpoint: Option<u16>,
    pub k_z_ramp_ms: u16,
    pub fault_id: u16,
    pub fault_magnitude: f32,
    /// The target code of the next injection (see [`super::fault_target`]).
    pub fault_target: u16,
    pub fault_position_m: f32,
    pub allow_faults: bool,
}

impl Core {
    pub fn new(authority: Authority, allow_faults: bool) -> Self {
        Self {
            authority,
            outputs: Outputs::default(),
            heartbeat: 0,
            k_z_setpoint: None,
            k_z_ramp_ms: 0,
            fault_id: 0,
            fault_magnitude: f32::NAN,
            fault_target: 0,
            fault_position_m: 0.0,
            allow_faults,
        }
    }
}

/// What a write asks of the bus, in order.
#[derive(Debug, Clone, PartialEq)]
pub enum Effect {
    /// Send the outputs (feeds the watchdog).
    Control(Outputs),
    /// An operator request; the node's refusal turns into exception 03.
    Operator(Box<HmiRequest>),
}

/// Everything a read may need besides the core.
pub struct View<'a> {
    pub image: &'a Image,
    pub watchdog_left_ms: u16,
}

fn span(table: Table, address: u16, count: u16, max: u16) -> Result<(), ExceptionCode> {
    let end = u32::from(address) + u32::from(count);
    if count == 0 || count > max || end > u32::from(table_end(table)) {
        return Err(ExceptionCode::IllegalDataAddress);
    }
    Ok(())
}

fn i16_of(v: f64, scale: f64) -> u16 {
    if v.is_nan() {
        return 0x8000;
    }
    (v / scale).round().clamp(-32767.0, 32767.0) as i16 as u16
}

fn words_of(e: &Entry, core: &Core, v: &View) -> [u16; 2] {
    let im = v.image;
    let f32_words = |x: f32| [(x.to_bits() >> 16) as u16, x.to_bits() as u16];
    let value: f64 = match e.point {
        Point::Channel(i) => {
            let x = (CHANNELS[i].get)(im);
            return if e.ty == Type::F32 { f32_words(x as f32) } else { [i16_of(x, e.scale), 0] };
        }
        Point::Tick => {
            let t = im.tick.min(u64::from(u32::MAX)) as u32;
            return [(t >> 16) as u16, t as u16];
        }
        Point::FaultMagnitude => return f32_words(core.fault_magnitude),
        Point::FaultPosition => return f32_words(core.fault_position_m),
        Point::RunState => im.run_state.into(),
        Point::ControlMode => im.control_mode.into(),
        Point::OperatorCommand => im.operator_command.min(0xFFFF).into(),
        Point::ControllerRequest => im.controller_request.min(0xFFFF).into(),
        Point::WatchdogLeftMs => v.watchdog_left_ms.into(),
        Point::TripCode(d) => im.trip_code[d].into(),
        Point::FaultMask => (im.fault_mask & 0xFFFF).into(),
        Point::FaultMaskHigh => (im.fault_mask >> 16).into(),
        Point::Heartbeat => core.heartbeat.into(),
        Point::KzSetpoint => {
            core.k_z_setpoint.map_or((im.k_z * 1000.0).round().clamp(0.0, 65535.0), f64::from)
        }
        Point::KzRampMs => core.k_z_ramp_ms.into(),
        Point::FaultId => core.fault_id.into(),
        Point::FaultTarget => core.fault_target.into(),
        _ => 0.0,
    };
    [value as u16, 0]
}

/// Registers `address .. address + count` of an input or holding table.
pub fn read_words(
    table: Table,
    address: u16,
    count: u16,
    core: &Core,
    v: &View,
) -> Result<Vec<u16>, ExceptionCode> {
    span(table, address, count, MAX_READ_WORDS)?;
    Ok((address..address + count)
        .map(|a| lookup(table, a).map_or(0, |(e, w)| words_of(e, core, v)[usize::from(w)]))
        .collect())
}

fn bit_of(e: &Entry, core: &Core, im: &Image) -> bool {
    match e.point {
        Point::Contactor(d) => im.contactor[d],
        Point::ControlVoltage(d) => im.control_voltage[d],
        Point::EstopLatched => im.estop_latched,
        Point::BreakerClosed => im.breaker_closed,
        Point::ControllerAlive => im.controller_alive,
        Point::NumericalFault => im.numerical_fault,
        Point::TripCause(c) => im.tripped_with(c),
        Point::OutControlVoltage(d) => core.outputs.control_voltage[d],
        Point::OutContactor(d) => core.outputs.contactor[d],
        _ => false,
    }
}

/// Bits `address .. address + count` of the coil or discrete-input table.
pub fn read_bits(
    table: Table,
    address: u16,
    count: u16,
    core: &Core,
    im: &Image,
) -> Result<Vec<bool>, ExceptionCode> {
    span(table, address, count, MAX_READ_BITS)?;
    Ok((address..address + count)
        .map(|a| lookup(table, a).is_some_and(|(e, _)| bit_of(e, core, im)))
        .collect())
}

fn busy(r: Refused) -> ExceptionCode {
    match r {
        Refused::Busy { .. } => ExceptionCode::ServerDeviceBusy,
    }
}

fn op(kind: u32) -> HmiRequest {
    HmiRequest { kind, ..Default::default() }
}

/// Writes `values` to coils from `address` for `peer`: checks everything first, then applies.
pub fn write_coils(
    core: &mut Core,
    peer: PeerId,
    address: u16,
    values: &[bool],
    now_ns: u64,
) -> Result<Vec<Effect>, ExceptionCode> {
    let mut points = Vec::with_capacity(values.len());
    for (i, v) in values.iter().enumerate() {
        let a = u32::from(address) + i as u32;
        let (e, _) = u16::try_from(a)
            .ok()
            .and_then(|a| lookup(Table::Coil, a))
            .ok_or(ExceptionCode::IllegalDataAddress)?;
        points.push((e.point, *v));
    }
    if points.is_empty() {
        return Err(ExceptionCode::IllegalDataAddress);
    }
    let mut effects = Vec::new();
    // E-stop from anyone, before any ownership check.
    if points.iter().any(|(p, v)| *p == Point::Estop && *v) {
        effects.push(Effect::Operator(Box::new(op(HMI_ESTOP))));
    }
    if points.iter().any(|(p, _)| *p != Point::Estop) {
        core.authority.claim(peer, now_ns).map_err(busy)?;
    }
    let before = core.outputs;
    for (p, v) in points {
        match p {
            Point::OutControlVoltage(d) => core.outputs.control_voltage[d] = v,
            Point::OutContactor(d) => core.outputs.contactor[d] = v,
            Point::Reset if v => effects.push(Effect::Operator(Box::new(op(HMI_RESET)))),
            Point::Start if v => effects.push(Effect::Operator(Box::new(op(HMI_START)))),
            Point::Stop if v => effects.push(Effect::Operator(Box::new(op(HMI_STOP)))),
            _ => {}
        }
    }
    if core.outputs != before {
        effects.push(Effect::Control(core.outputs));
    }
    Ok(effects)
}

/// Writes `values` to holding registers from `address` for `peer`.
pub fn write_registers(
    core: &mut Core,
    peer: PeerId,
    address: u16,
    values: &[u16],
    now_ns: u64,
) -> Result<Vec<Effect>, ExceptionCode> {
    let mut points = Vec::with_capacity(values.len());
    for (i, v) in values.iter().enumerate() {
        let a = u32::from(address) + i as u32;
        let (e, w) = u16::try_from(a)
            .ok()
            .and_then(|a| lookup(Table::HoldingRegister, a))
            .ok_or(ExceptionCode::IllegalDataAddress)?;
        points.push((e.point, w, *v));
    }
    if points.is_empty() {
        return Err(ExceptionCode::IllegalDataAddress);
    }
    for (p, _, v) in &points {
        let fault = matches!(
            p,
            Point::FaultId
                | Point::FaultMagnitude
                | Point::FaultCommand
                | Point::FaultTarget
                | Point::FaultPosition
        );
        let bad = (fault && !core.allow_faults)
            || (*p == Point::KzSetpoint && *v > K_Z_SETPOINT_MAX)
            || (*p == Point::FaultId && *v > FAULT_CODES)
            || (*p == Point::FaultCommand && !(1..=2).contains(v));
        if bad {
            return Err(ExceptionCode::IllegalDataValue);
        }
    }
    core.authority.claim(peer, now_ns).map_err(busy)?;
    let mut effects = Vec::new();
    // A fault command acts once every register of the same write is stored, so that one block
    // write of fault_id … fault_position_m injects what it says whatever the order.
    let mut command = None;
    for (p, w, v) in points {
        match p {
            Point::Heartbeat => {
                core.heartbeat = v;
                if core.authority.heartbeat(peer, v.into(), now_ns).map_err(busy)? == Beat::Moved {
                    effects.push(Effect::Control(core.outputs));
                }
            }
            Point::KzSetpoint => {
                core.k_z_setpoint = Some(v);
                let mut r = op(HMI_SET_LOAD);
                r.f64_args[0] = f64::from(v) / 1000.0;
                r.u64_args[0] = u64::from(core.k_z_ramp_ms) * 1_000_000;
                effects.push(Effect::Operator(Box::new(r)));
            }
            Point::KzRampMs => core.k_z_ramp_ms = v,
            Point::FaultId => core.fault_id = v,
            Point::FaultMagnitude => set_f32_word(&mut core.fault_magnitude, w, v),
            Point::FaultTarget => core.fault_target = v,
            Point::FaultPosition => set_f32_word(&mut core.fault_position_m, w, v),
            Point::FaultCommand => command = Some(v),
            _ => return Err(ExceptionCode::IllegalDataAddress),
        }
    }
    if let Some(v) = command {
        effects.push(Effect::Operator(Box::new(fault_request(core, v)?)));
    }
    Ok(effects)
}

/// Word `w` (0 = high) of a float32 register pair.
fn set_f32_word(x: &mut f32, w: u16, v: u16) {
    let bits = x.to_bits();
    let bits =
        if w == 0 { (bits & 0xFFFF) | (u32::from(v) << 16) } else { (bits & 0xFFFF_0000) | u32::from(v) };
    *x = f32::from_bits(bits);
}

fn fault_request(core: &Core, command: u16) -> Result<HmiRequest, ExceptionCode> {
    let id = u64::from(core.fault_id);
    if command == 1 {
        let m = f64::from(core.fault_magnitude);
        if id == 0 || m.is_infinite() {
            return Err(ExceptionCode::IllegalDataValue);
        }
        let mut r = op(HMI_INJECT_FAULT);
        r.u64_args[0] = id;
        if m.is_nan() {
            r.flags = HMI_FLAG_DEFAULT_MAGNITUDE;
        } else {
            r.f64_args[0] = m;
        }
        let kind = bus::convert::fault_kind(id).ok().flatten().ok_or(ExceptionCode::IllegalDataValue)?;
        super::fault_target::aim(r, kind.info(), core.fault_target, core.fault_position_m)
            .map_err(|_| ExceptionCode::IllegalDataValue)
    } else {
        let mut r = op(HMI_CLEAR_FAULT);
        r.u64_args[0] = id;
        Ok(r)
    }
}
