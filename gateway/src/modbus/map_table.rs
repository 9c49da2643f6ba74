//! The rows of the register map (see [`super::map`] for the types). Change addresses here only:
//! `--print-map` and `docs/modbus.md` follow.

use super::map::*;
use bus::catalog::{CATALOGUE, FaultKind};
use bus::convert::fault_code;

struct B(Vec<Entry>);

impl B {
    #[allow(clippy::too_many_arguments)]
    fn add(
        &mut self,
        table: Table,
        address: u16,
        name: impl Into<String>,
        ty: Type,
        scale: f64,
        unit: &'static str,
        access: Access,
        description: impl Into<String>,
        point: Point,
    ) {
        self.0.push(Entry {
            name: name.into(),
            table,
            address,
            ty,
            scale,
            unit,
            access,
            description: description.into(),
            point,
        });
    }

    fn bit(
        &mut self,
        table: Table,
        address: u16,
        name: impl Into<String>,
        access: Access,
        d: impl Into<String>,
        p: Point,
    ) {
        self.add(table, address, name, Type::Bool, 1.0, "", access, d, p);
    }

    fn word(&mut self, address: u16, name: &str, ty: Type, unit: &'static str, d: &str, p: Point) {
        self.add(Table::InputRegister, address, name, ty, 1.0, unit, Access::Read, d, p);
    }
}

/// Builds the map, ordered by table and address.
pub(super) fn build() -> Vec<Entry> {
    use Access::{Read as R, ReadWrite as RW};
    use Table::*;
    let mut b = B(Vec::new());

    // Coils: the controller's outputs, then the operator's momentary commands.
    for d in DRIVE_RANGE {
        let what = if d == 2 { "the auxiliary drive 2" } else { "main drive" };
        let what = if d == 2 { what.to_owned() } else { format!("{what} {d}") };
        b.bit(
            Coil,
            d as u16,
            format!("control_voltage{d}"),
            RW,
            format!("control voltage U_s of {what} (1 on)"),
            Point::OutControlVoltage(d),
        );
    }
    for d in DRIVE_RANGE {
        b.bit(
            Coil,
            3 + d as u16,
            format!("contactor{d}"),
            RW,
            format!("main contactor of drive {d} (1 close)"),
            Point::OutContactor(d),
        );
    }
    b.bit(
        Coil,
        8,
        "estop",
        RW,
        "write 1: emergency stop, from any client, at the next tick (reads 0)",
        Point::Estop,
    );
    b.bit(Coil, 9, "reset", RW, "write 1: the operator's reset of trips and e-stop (reads 0)", Point::Reset);
    b.bit(
        Coil,
        10,
        "start",
        RW,
        "write 1: the operator's start; in remote control it shows in operator_command (reads 0)",
        Point::Start,
    );
    b.bit(Coil, 11, "stop", RW, "write 1: the operator's stop (reads 0)", Point::Stop);

    // Discrete inputs: switchgear feedback and trip causes.
    for d in DRIVE_RANGE {
        b.bit(
            DiscreteInput,
            d as u16,
            format!("contactor{d}_closed"),
            R,
            format!("contactor of drive {d} conducts"),
            Point::Contactor(d),
        );
    }
    for d in DRIVE_RANGE {
        b.bit(
            DiscreteInput,
            3 + d as u16,
            format!("control_voltage{d}_on"),
            R,
            format!("control voltage of drive {d} is on"),
            Point::ControlVoltage(d),
        );
    }
    b.bit(
        DiscreteInput,
        6,
        "estop_latched",
        R,
        "an e-stop is latched (clear with reset)",
        Point::EstopLatched,
    );
    b.bit(DiscreteInput, 7, "breaker_closed", R, "the supply breaker is closed", Point::BreakerClosed);
    b.bit(
        DiscreteInput,
        8,
        "controller_alive",
        R,
        "the node sees a remote controller's heartbeat",
        Point::ControllerAlive,
    );
    b.bit(DiscreteInput, 9, "numerical_fault", R, "the model met a numerical fault", Point::NumericalFault);
    for (code, name) in trip_causes() {
        b.bit(
            DiscreteInput,
            15 + u16::from(code),
            format!("trip_{name}"),
            R,
            format!("a drive has tripped on {name}"),
            Point::TripCause(code),
        );
    }

    // Input registers: state words, then every channel as int16 and as float32.
    b.word(
        0,
        "tick",
        Type::U32,
        "tick",
        "the tick of the newest sample (staleness: it stops moving)",
        Point::Tick,
    );
    b.word(
        2,
        "run_state",
        Type::U16,
        "",
        "0 stopped, 1 starting, 2 running, 3 stopping, 4 tripped, 5 e-stop",
        Point::RunState,
    );
    b.word(3, "control_mode", Type::U16, "", "0 local, 1 remote", Point::ControlMode);
    b.word(
        4,
        "operator_command",
        Type::U16,
        "",
        "the operator's command for the controller: 0 none, 1 start, 2 stop",
        Point::OperatorCommand,
    );
    b.word(
        5,
        "controller_request",
        Type::U16,
        "",
        "the controller's request to the operator, as latched by the node",
        Point::ControllerRequest,
    );
    b.word(6, "watchdog_left_ms", Type::U16, "ms", "time before the node's watchdog trips the drives unless fed (--watchdog minus the time since the last command)", Point::WatchdogLeftMs);
    for d in DRIVE_RANGE {
        let d_codes = format!("trip code of drive: 0 none, {}", trip_code_list());
        b.word(7 + d as u16, &format!("trip{d}"), Type::U16, "", &d_codes, Point::TripCode(d));
    }
    // The catalogue outgrew 16 bits: word 10 keeps bits 0–15 where they always were, word 11
    // carries bits 16–31.
    let low = fault_list_where(|k| k.index(), |k| k.index() < 16);
    b.word(10, "fault_mask", Type::U16, "", &format!("faults active (bit {low})"), Point::FaultMask);
    let high = fault_list_where(|k| k.index() - 16, |k| k.index() >= 16);
    let high = format!("faults active, mask bits 16–31 (bit {high})");
    b.word(11, "fault_mask_high", Type::U16, "", &high, Point::FaultMaskHigh);
    for (i, c) in CHANNELS.iter().enumerate() {
        let desc = format!("{} ({} per count)", c.description, fmt_scale(c.scale, c.unit));
        b.add(
            InputRegister,
            INT16_BASE + i as u16,
            c.name,
            Type::I16,
            c.scale,
            c.unit,
            R,
            desc,
            Point::Channel(i),
        );
    }
    for (i, c) in CHANNELS.iter().enumerate() {
        b.add(
            InputRegister,
            FLOAT32_BASE + 2 * i as u16,
            format!("{}_f32", c.name),
            Type::F32,
            1.0,
            c.unit,
            R,
            c.description,
            Point::Channel(i),
        );
    }

    // Holding registers: the controller's heartbeat and setpoints.
    let h = |b: &mut B, a, name: &str, ty, scale, unit, d: &str, p| {
        b.add(HoldingRegister, a, name, ty, scale, unit, RW, d, p)
    };
    h(
        &mut b,
        0,
        "heartbeat",
        Type::U16,
        1.0,
        "",
        "change it every scan: the node's watchdog is fed only while it moves; the first writer owns the outputs",
        Point::Heartbeat,
    );
    h(
        &mut b,
        1,
        "k_z_setpoint",
        Type::U16,
        0.001,
        "1",
        "write: ramp the loading coefficient k_z to this (0–2000 = 0–2.000) over k_z_ramp_ms",
        Point::KzSetpoint,
    );
    h(
        &mut b,
        2,
        "k_z_ramp_ms",
        Type::U16,
        1.0,
        "ms",
        "ramp time of the next k_z_setpoint write (0 = a step)",
        Point::KzRampMs,
    );
    h(
        &mut b,
        8,
        "fault_id",
        Type::U16,
        1.0,
        "",
        &format!("with --allow-faults: {} (0 with clear = all)", fault_list(|k| usize::from(fault_code(k)))),
        Point::FaultId,
    );
    h(
        &mut b,
        9,
        "fault_magnitude",
        Type::F32,
        1.0,
        "",
        "with --allow-faults: the fault's magnitude in its catalogue unit; NaN = the default",
        Point::FaultMagnitude,
    );
    h(
        &mut b,
        11,
        "fault_command",
        Type::U16,
        1.0,
        "",
        "with --allow-faults, write: 1 inject fault_id (at fault_target), 2 clear it; acts after the other registers of the same write",
        Point::FaultCommand,
    );
    h(
        &mut b,
        12,
        "fault_target",
        Type::U16,
        1.0,
        "",
        &super::fault_target::target_register_description(),
        Point::FaultTarget,
    );
    h(
        &mut b,
        13,
        "fault_position_m",
        Type::F32,
        1.0,
        "m",
        &super::fault_target::position_register_description(),
        Point::FaultPosition,
    );
    b.0
}

/// The catalogue as `n ID, …` (the numbers from `number`): written from it, never by hand.
fn fault_list(number: impl Fn(FaultKind) -> usize) -> String {
    fault_list_where(number, |_| true)
}

/// [`fault_list`] of the kinds `keep` selects.
fn fault_list_where(number: impl Fn(FaultKind) -> usize, keep: impl Fn(FaultKind) -> bool) -> String {
    let entries = CATALOGUE.iter().filter(|f| keep(f.kind));
    entries.map(|f| format!("{} {}", number(f.kind), f.id)).collect::<Vec<_>>().join(", ")
}

/// The trip codes as `1 short_circuit, …`.
fn trip_code_list() -> String {
    trip_causes().map(|(c, n)| format!("{c} {n}")).collect::<Vec<_>>().join(", ")
}

fn fmt_scale(scale: f64, unit: &str) -> String {
    let unit = if unit == "1" { "" } else { unit };
    format!("{scale} {unit}").trim_end().to_owned()
}
