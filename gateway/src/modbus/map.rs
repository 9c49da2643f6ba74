//! The register map: one table, in code, of every point the Modbus gateway serves. `--print-map`
//! prints it, `docs/modbus.md` is generated from it, and the server resolves addresses with it.
//!
//! Addresses are zero-based as on the wire, all within 0–1023 (OpenPLC's range); the 1-based
//! references (00001, 10001, 30001, 40001) are what PLC manuals show.

use crate::image::{Image, TRIP_CAUSES};
use bus::wire::DRIVES;
use std::sync::LazyLock;

/// The four Modbus tables.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Table {
    Coil,
    DiscreteInput,
    InputRegister,
    HoldingRegister,
}

impl Table {
    pub const ALL: [Table; 4] =
        [Table::Coil, Table::DiscreteInput, Table::InputRegister, Table::HoldingRegister];

    pub fn name(self) -> &'static str {
        match self {
            Self::Coil => "coil",
            Self::DiscreteInput => "discrete_input",
            Self::InputRegister => "input_register",
            Self::HoldingRegister => "holding_register",
        }
    }

    /// The 1-based reference of `address`, e.g. 30001 for input register 0.
    pub fn reference(self, address: u16) -> String {
        let base = match self {
            Self::Coil => 1,
            Self::DiscreteInput => 10_001,
            Self::InputRegister => 30_001,
            Self::HoldingRegister => 40_001,
        };
        format!("{:05}", base + u32::from(address))
    }
}

/// How a point is encoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Type {
    Bool,
    U16,
    /// Signed 16 bits: value = register × scale, saturated at ±32767 (NaN reads −32768).
    I16,
    /// Two registers, high word first.
    U32,
    /// IEEE-754 single precision in two registers, high word first.
    F32,
}

impl Type {
    pub fn name(self) -> &'static str {
        match self {
            Self::Bool => "bool",
            Self::U16 => "uint16",
            Self::I16 => "int16",
            Self::U32 => "uint32",
            Self::F32 => "float32",
        }
    }

    /// Registers (or bits) it takes.
    pub fn width(self) -> u16 {
        if matches!(self, Self::U32 | Self::F32) { 2 } else { 1 }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Access {
    Read,
    ReadWrite,
}

impl Access {
    pub fn name(self) -> &'static str {
        if self == Self::Read { "R" } else { "RW" }
    }
}

/// What a point is bound to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Point {
    /// An analogue channel of [`CHANNELS`].
    Channel(usize),
    Tick,
    RunState,
    ControlMode,
    OperatorCommand,
    ControllerRequest,
    WatchdogLeftMs,
    TripCode(usize),
    FaultMask,
    /// Bits 16–31 of the fault mask.
    FaultMaskHigh,
    Contactor(usize),
    ControlVoltage(usize),
    EstopLatched,
    BreakerClosed,
    ControllerAlive,
    NumericalFault,
    /// Any drive tripped with this wire code.
    TripCause(u8),
    OutControlVoltage(usize),
    OutContactor(usize),
    Estop,
    Reset,
    Start,
    Stop,
    Heartbeat,
    KzSetpoint,
    KzRampMs,
    FaultId,
    FaultMagnitude,
    FaultCommand,
    /// The target code of a fault injection.
    FaultTarget,
    /// A chain fault's position, m.
    FaultPosition,
}

/// One analogue channel: its int16 form's scale and its reader.
pub struct Channel {
    pub name: &'static str,
    pub unit: &'static str,
    /// Value per count of the int16 form.
    pub scale: f64,
    pub description: &'static str,
    pub get: fn(&Image) -> f64,
}

macro_rules! ch {
    ($name:literal, $unit:literal, $scale:expr, $desc:literal, $get:expr) => {
        Channel { name: $name, unit: $unit, scale: $scale, description: $desc, get: $get }
    };
}

/// Every analogue channel, measured first, then true.
pub static CHANNELS: [Channel; 21] = [
    ch!("v_n_meas_m_s", "m/s", 0.001, "chain speed at the head sprocket, measured", |i| i.v_n_meas_m_s),
    ch!("m_gn_meas_nm", "N·m", 10.0, "head sprocket torque, measured", |i| i.m_gn_meas_nm),
    ch!("m_gp_meas_nm", "N·m", 10.0, "tail sprocket torque, measured", |i| i.m_gp_meas_nm),
    ch!("i0_meas_a", "A", 0.1, "RMS current of main drive 0, measured", |i| i.i_meas_a[0]),
    ch!("i1_meas_a", "A", 0.1, "RMS current of main drive 1, measured", |i| i.i_meas_a[1]),
    ch!("i2_meas_a", "A", 0.1, "RMS current of the auxiliary drive 2, measured", |i| i.i_meas_a[2]),
    ch!("v_n_m_s", "m/s", 0.001, "chain speed at the head sprocket, true", |i| i.v_n_m_s),
    ch!("m_gn_nm", "N·m", 10.0, "head sprocket torque, true", |i| i.m_gn_nm),
    ch!("m_gp_nm", "N·m", 10.0, "tail sprocket torque, true", |i| i.m_gp_nm),
    ch!("i0_a", "A", 0.1, "RMS current of main drive 0, true", |i| i.i_a[0]),
    ch!("i1_a", "A", 0.1, "RMS current of main drive 1, true", |i| i.i_a[1]),
    ch!("i2_a", "A", 0.1, "RMS current of the auxiliary drive 2, true", |i| i.i_a[2]),
    ch!("w0_rad_s", "rad/s", 0.01, "motor speed of drive 0", |i| i.w_rad_s[0]),
    ch!("w1_rad_s", "rad/s", 0.01, "motor speed of drive 1", |i| i.w_rad_s[1]),
    ch!("w2_rad_s", "rad/s", 0.01, "motor speed of drive 2", |i| i.w_rad_s[2]),
    ch!("me0_nm", "N·m", 1.0, "electromagnetic torque of motor 0", |i| i.me_nm[0]),
    ch!("me1_nm", "N·m", 1.0, "electromagnetic torque of motor 1", |i| i.me_nm[1]),
    ch!("me2_nm", "N·m", 1.0, "electromagnetic torque of motor 2", |i| i.me_nm[2]),
    ch!("f_max_n", "N", 100.0, "largest chain segment force", |i| i.f_max_n),
    ch!("f_min_n", "N", 100.0, "smallest chain segment force (negative: the linear chain pushes)", |i| i
        .f_min_n),
    ch!("k_z", "1", 0.001, "loading coefficient k_z in force", |i| i.k_z),
];

/// First input register of the int16 forms, and of the float32 forms.
pub const INT16_BASE: u16 = 16;
pub const FLOAT32_BASE: u16 = 64;

/// One point of the map.
#[derive(Debug, Clone, PartialEq)]
pub struct Entry {
    pub name: String,
    pub table: Table,
    pub address: u16,
    pub ty: Type,
    /// Value per count (1 unless the type is int16 or the unit says otherwise).
    pub scale: f64,
    pub unit: &'static str,
    pub access: Access,
    pub description: String,
    pub point: Point,
}

impl Entry {
    pub fn reference(&self) -> String {
        self.table.reference(self.address)
    }
}

/// The whole map, ordered by table and address.
pub fn map() -> &'static [Entry] {
    static MAP: LazyLock<Vec<Entry>> = LazyLock::new(super::map_table::build);
    &MAP
}

/// The entry named `name`.
pub fn by_name(name: &str) -> Option<&'static Entry> {
    map().iter().find(|e| e.name == name)
}

/// One past the highest address used in `table` (reads beyond it get exception 02).
pub fn table_end(table: Table) -> u16 {
    map().iter().filter(|e| e.table == table).map(|e| e.address + e.ty.width()).max().unwrap_or(0)
}

/// The entry covering `address` of `table`, and which of its words it is.
pub fn lookup(table: Table, address: u16) -> Option<(&'static Entry, u16)> {
    /// Per table, per address: the entry's index and the word within it.
    type Index = Vec<Vec<Option<(usize, u16)>>>;
    static INDEX: LazyLock<Index> = LazyLock::new(|| {
        Table::ALL
            .iter()
            .map(|t| {
                let mut v = vec![None; 1024];
                for (i, e) in map().iter().enumerate().filter(|(_, e)| e.table == *t) {
                    for w in 0..e.ty.width() {
                        v[usize::from(e.address + w)] = Some((i, w));
                    }
                }
                v
            })
            .collect()
    });
    let t = Table::ALL.iter().position(|t| *t == table)?;
    let (i, w) = (*INDEX[t].get(usize::from(address))?)?;
    Some((&map()[i], w))
}

/// Drives, for the builders of per-drive points.
pub(super) const DRIVE_RANGE: std::ops::Range<usize> = 0..DRIVES;
/// Trip causes with their wire codes.
pub(super) fn trip_causes() -> impl Iterator<Item = (u8, &'static str)> {
    TRIP_CAUSES.iter().enumerate().map(|(i, n)| (i as u8 + 1, *n))
}
