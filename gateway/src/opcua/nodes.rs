//! The variables of the OPC UA address space, in code: folder, browse name, data type, unit,
//! range, and which field of the process image (or of the gateway's own state) each one shows.
//! [`super::space`] builds the nodes from this table and [`super::manager`] reads them with it.
//!
//! Browse names are the batch CSV's unit-suffixed names (`v_n_m_s`, `m_gn_meas_nm`), as in the
//! Modbus map; under `Drives/DriveN` the drive index lives in the path, so drive 0's `i0_a` is
//! `Drives/Drive0/current_a` (its description names the CSV column).

use crate::image::{Image, TRIP_CAUSES};
use bus::catalog::CATALOGUE;
use bus::wire::FaultLabel;
use std::sync::LazyLock;

/// An engineering unit: its symbol and its UNECE (UN/CEFACT) common code.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Unit {
    pub symbol: &'static str,
    pub unece: &'static str,
    pub description: &'static str,
}

pub const M_S: Unit = Unit { symbol: "m/s", unece: "MTS", description: "metre per second" };
pub const N_M: Unit = Unit { symbol: "N·m", unece: "NU", description: "newton metre" };
pub const NEWTON: Unit = Unit { symbol: "N", unece: "NEW", description: "newton" };
pub const AMPERE: Unit = Unit { symbol: "A", unece: "AMP", description: "ampere" };
pub const RAD_S: Unit = Unit { symbol: "rad/s", unece: "2A", description: "radian per second" };
pub const MICROSECOND: Unit = Unit { symbol: "µs", unece: "B98", description: "microsecond" };
pub const ONE: Unit = Unit { symbol: "1", unece: "C62", description: "one (dimensionless)" };

impl Unit {
    /// The `UnitId` of OPC UA's EUInformation: the common code's characters packed into an
    /// integer, first character highest (OPC 10000-8, §5.6.3).
    pub fn unit_id(self) -> i32 {
        self.unece.bytes().fold(0i32, |acc, b| (acc << 8) | i32::from(b))
    }
}

/// The OPC UA data type of a variable.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Kind {
    /// A Double AnalogItemType with EngineeringUnits and EURange (low, high).
    Analog {
        unit: Unit,
        range: (f64, f64),
    },
    /// A Double without a unit (a fault's magnitude in its own unit).
    Double,
    Boolean,
    UInt32,
    UInt64,
    String,
}

/// A value read from the image.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    Double(f64),
    Boolean(bool),
    UInt32(u32),
    UInt64(u64),
    String(String),
}

/// Where a variable's value comes from.
#[derive(Debug, Clone, Copy)]
pub enum Read {
    Image(fn(&Image) -> Value),
    Drive(usize, fn(&Image, usize) -> Value),
    /// A truth label, by catalogue index.
    Label(usize, fn(&FaultLabel) -> Value),
    /// The last heartbeat written by a client (the gateway's own state).
    Heartbeat,
}

/// What a write to a variable does (variables without one are read-only).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Write {
    ControlVoltage(usize),
    Contactor(usize),
    Heartbeat,
}

/// One variable of the address space.
#[derive(Debug, Clone)]
pub struct Var {
    /// Folders below `ScraperConveyor`, `/`-separated (`Drives/Drive0`).
    pub folder: String,
    pub name: String,
    pub description: String,
    pub kind: Kind,
    pub read: Read,
    pub write: Option<Write>,
}

impl Var {
    /// The string part of the node id: `ScraperConveyor.<folder with dots>.<name>`.
    pub fn id(&self) -> String {
        format!("{}.{}.{}", super::ROOT, self.folder.replace('/', "."), self.name)
    }
}

/// Every variable, in browse order.
pub fn vars() -> &'static [Var] {
    static VARS: LazyLock<Vec<Var>> = LazyLock::new(super::nodes_table::build);
    &VARS
}

/// The name of a trip code (`none` for 0).
pub fn trip_name(code: u8) -> &'static str {
    usize::from(code).checked_sub(1).and_then(|i| TRIP_CAUSES.get(i)).copied().unwrap_or("none")
}

/// The catalogue ids of the faults in `mask` (bit = catalogue index), comma-separated.
pub fn fault_ids(mask: u32) -> String {
    let ids: Vec<&str> =
        CATALOGUE.iter().enumerate().filter(|(i, _)| mask & (1 << i) != 0).map(|(_, f)| f.id).collect();
    ids.join(",")
}

/// Folders in first-seen order, each with its parent (`""` = ScraperConveyor itself).
pub fn folders() -> Vec<(String, String)> {
    let mut out: Vec<(String, String)> = Vec::new();
    for v in vars() {
        let mut path = String::new();
        for part in v.folder.split('/') {
            let parent = path.clone();
            if !path.is_empty() {
                path.push('/');
            }
            path.push_str(part);
            if !out.iter().any(|(p, _)| *p == path) {
                out.push((path.clone(), parent));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use bus::wire::DRIVES;

    #[test]
    fn unit_ids_pack_the_common_code() {
        assert_eq!(M_S.unit_id(), 0x4D_54_53);
        assert_eq!(RAD_S.unit_id(), 0x32_41);
    }

    #[test]
    fn names_are_unique_per_folder_and_the_chain_uses_the_csv_vocabulary() {
        let mut seen = std::collections::HashSet::new();
        for v in vars() {
            assert!(seen.insert(v.id()), "{} twice", v.id());
        }
        let modbus: Vec<&str> = crate::modbus::map::CHANNELS.iter().map(|c| c.name).collect();
        for v in vars().iter().filter(|v| v.folder == "Chain") {
            assert!(modbus.contains(&v.name.as_str()), "{} is not a Modbus/CSV channel", v.name);
        }
        let writable: Vec<_> = vars().iter().filter(|v| v.write.is_some()).map(|v| v.id()).collect();
        assert_eq!(writable.len(), 2 * DRIVES + 1, "{writable:?}");
    }

    #[test]
    fn readers_follow_the_image() {
        let mut im = Image { v_n_m_s: 1.25, fault_mask: 0b10, ..Default::default() };
        im.trip_code[1] = 4;
        im.faults[1].active = 1;
        let get = |id: &str| {
            let v = vars().iter().find(|v| v.id() == id).unwrap_or_else(|| panic!("{id}"));
            match v.read {
                Read::Image(g) => g(&im),
                Read::Drive(d, g) => g(&im, d),
                Read::Label(k, g) => g(&im.faults[k]),
                Read::Heartbeat => Value::UInt32(0),
            }
        };
        assert_eq!(get("ScraperConveyor.Chain.v_n_m_s"), Value::Double(1.25));
        assert_eq!(get("ScraperConveyor.Drives.Drive1.trip"), Value::String("estop".into()));
        assert_eq!(get("ScraperConveyor.Faults.active"), Value::String("U2".into()));
        assert_eq!(get("ScraperConveyor.Faults.Truth.U2.active"), Value::Boolean(true));
        assert_eq!(folders()[0], ("Chain".to_owned(), String::new()));
    }
}
