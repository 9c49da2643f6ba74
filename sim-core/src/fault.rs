//! Faults as data (MODEL.md §12, paper Table 5, plus the phase faults of §2).

use crate::Error;
use crate::profile::Activation;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// The kinds of fault. `U0` (healthy) is the absence of any.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum FaultKind {
    /// U1: supply drop, magnitude = line-to-line RMS drop (V).
    SupplyDrop,
    /// U2: dust in the lower gutter space, magnitude = added friction Δa on the lower tendon.
    LowerGutterDust,
    /// U3: overload by material, magnitude = added material (kg/m), scaled by k_z.
    MaterialOverload,
    /// U4: M_gp transducer, magnitude = σ multiplier.
    MgpTransducer,
    /// U5: M_gn transducer, magnitude = σ multiplier.
    MgnTransducer,
    /// U6: v_n transducer, magnitude = σ multiplier.
    VnTransducer,
    /// PS: a sagging phase of the drives' feeders, magnitude = sag depth d ∈ [0, 1].
    PhaseSag,
    /// PL: loss of one phase (a blown fuse) of the drives' feeders; no magnitude.
    PhaseLoss,
}

/// Number of fault kinds (slots in the active-fault table).
pub const FAULT_KINDS: usize = 8;

/// One catalogue entry: id, name, unit and default magnitude.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FaultInfo {
    pub kind: FaultKind,
    pub id: &'static str,
    pub name: &'static str,
    pub magnitude_unit: &'static str,
    pub default_magnitude: f64,
    /// Allowed magnitudes (inclusive).
    pub magnitude_range: (f64, f64),
}

/// The fault catalogue, in id order.
pub const CATALOGUE: [FaultInfo; FAULT_KINDS] = [
    FaultInfo {
        kind: FaultKind::SupplyDrop,
        id: "U1",
        name: "supply drop",
        magnitude_unit: "V line-to-line RMS drop",
        default_magnitude: 19.0,
        magnitude_range: (0.0, 500.0),
    },
    FaultInfo {
        kind: FaultKind::LowerGutterDust,
        id: "U2",
        name: "dust in the lower gutter space",
        magnitude_unit: "added friction coefficient Δa",
        default_magnitude: 0.5,
        magnitude_range: (0.0, 5.0),
    },
    FaultInfo {
        kind: FaultKind::MaterialOverload,
        id: "U3",
        name: "overload by material",
        magnitude_unit: "added kg/m of material (scaled by k_z)",
        default_magnitude: 100.0,
        magnitude_range: (0.0, 2000.0),
    },
    FaultInfo {
        kind: FaultKind::MgpTransducer,
        id: "U4",
        name: "M_gp transducer fault",
        magnitude_unit: "noise σ multiplier",
        default_magnitude: 50.0,
        magnitude_range: (1.0, 1000.0),
    },
    FaultInfo {
        kind: FaultKind::MgnTransducer,
        id: "U5",
        name: "M_gn transducer fault",
        magnitude_unit: "noise σ multiplier",
        default_magnitude: 50.0,
        magnitude_range: (1.0, 1000.0),
    },
    FaultInfo {
        kind: FaultKind::VnTransducer,
        id: "U6",
        name: "v_n transducer fault",
        magnitude_unit: "noise σ multiplier",
        default_magnitude: 50.0,
        magnitude_range: (1.0, 1000.0),
    },
    FaultInfo {
        kind: FaultKind::PhaseSag,
        id: "PS",
        name: "sagging phase a of the drive feeders",
        magnitude_unit: "sag depth d (0..1)",
        default_magnitude: 0.5,
        magnitude_range: (0.0, 1.0),
    },
    FaultInfo {
        kind: FaultKind::PhaseLoss,
        id: "PL",
        name: "loss of phase a of the drive feeders (blown fuse)",
        magnitude_unit: "none",
        default_magnitude: 1.0,
        magnitude_range: (0.0, 1.0),
    },
];

impl FaultKind {
    pub fn info(self) -> &'static FaultInfo {
        &CATALOGUE[self.index()]
    }

    /// Slot in the active-fault table.
    pub fn index(self) -> usize {
        self as usize
    }

    pub fn id(self) -> &'static str {
        self.info().id
    }

    /// Whether the magnitude multiplies a transducer's σ (neutral 1) rather than adds (neutral 0).
    pub fn is_multiplier(self) -> bool {
        matches!(self, Self::MgpTransducer | Self::MgnTransducer | Self::VnTransducer)
    }

    pub fn from_index(i: usize) -> Option<Self> {
        CATALOGUE.get(i).map(|f| f.kind)
    }
}

impl fmt::Display for FaultKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.id())
    }
}

impl FromStr for FaultKind {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self, Error> {
        CATALOGUE
            .iter()
            .find(|f| f.id.eq_ignore_ascii_case(s))
            .map(|f| f.kind)
            .ok_or_else(|| Error::UnknownFault { text: s.to_string() })
    }
}

/// The catalogue's ids in order, comma-separated (`U1, U2, …`), for messages.
pub fn catalogue_ids() -> String {
    let ids: Vec<&str> = CATALOGUE.iter().map(|f| f.id).collect();
    ids.join(", ")
}

/// Drives a phase fault acts on, as a bit mask (bit d = drive d).
pub const ALL_DRIVES: u8 = 0b111;

/// One fault: kind, when it acts, how strongly, and (for phase faults) on which drives.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FaultSpec {
    pub kind: FaultKind,
    pub activation: Activation,
    pub magnitude: f64,
    /// Drives a phase fault acts on (bit mask); the other kinds ignore it.
    pub drive_mask: u8,
}

impl FaultSpec {
    /// The fault with its default magnitude, abrupt, from `onset_ns` on, on every drive.
    pub fn new(kind: FaultKind, onset_ns: u64) -> Self {
        Self {
            kind,
            activation: Activation { onset_ns, end_ns: u64::MAX, ramp_ns: 0 },
            magnitude: kind.info().default_magnitude,
            drive_mask: ALL_DRIVES,
        }
    }

    /// Checks the magnitude and times; the reason names the fault and the range.
    pub fn validate(&self) -> Result<(), Error> {
        let info = self.kind.info();
        let (lo, hi) = info.magnitude_range;
        if !self.magnitude.is_finite() || self.magnitude < lo || self.magnitude > hi {
            return Err(Error::FaultMagnitude {
                id: info.id,
                magnitude: self.magnitude,
                lo,
                hi,
                unit: info.magnitude_unit,
            });
        }
        if self.activation.end_ns <= self.activation.onset_ns {
            return Err(Error::FaultEndBeforeOnset { id: info.id });
        }
        if self.drive_mask == 0 || self.drive_mask > ALL_DRIVES {
            return Err(Error::FaultDriveMask { id: info.id, mask: self.drive_mask });
        }
        Ok(())
    }

    /// The fault's effect at time t: neutral + r(t)·(magnitude − neutral).
    pub fn effect(&self, t_ns: u64) -> f64 {
        let r = self.activation.value(t_ns);
        if self.kind.is_multiplier() { 1.0 + r * (self.magnitude - 1.0) } else { r * self.magnitude }
    }

    pub fn acts_on_drive(&self, drive: usize) -> bool {
        self.drive_mask & (1 << drive) != 0
    }
}

/// The faults in force: at most one per kind (injecting a kind again replaces it).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct FaultTable {
    slots: [Option<FaultSpec>; FAULT_KINDS],
}

impl FaultTable {
    pub fn insert(&mut self, spec: FaultSpec) {
        self.slots[spec.kind.index()] = Some(spec);
    }

    pub fn clear(&mut self, kind: Option<FaultKind>) {
        match kind {
            Some(k) => self.slots[k.index()] = None,
            None => self.slots = [None; FAULT_KINDS],
        }
    }

    pub fn get(&self, kind: FaultKind) -> Option<&FaultSpec> {
        self.slots[kind.index()].as_ref()
    }

    pub fn iter(&self) -> impl Iterator<Item = &FaultSpec> {
        self.slots.iter().flatten()
    }

    /// Effect of a kind at t (neutral when absent).
    pub fn effect(&self, kind: FaultKind, t_ns: u64) -> f64 {
        match self.get(kind) {
            Some(f) => f.effect(t_ns),
            None if kind.is_multiplier() => 1.0,
            None => 0.0,
        }
    }

    /// Bit mask of the kinds active at t (bit = kind index).
    pub fn active_mask(&self, t_ns: u64) -> u16 {
        self.iter().filter(|f| f.activation.is_active(t_ns)).fold(0, |m, f| m | (1 << f.kind.index()))
    }
}

/// The dataset label of an active-fault mask: `U0`, `U2` or `U2+U6`.
pub fn label(mask: u16) -> String {
    if mask == 0 {
        return "U0".into();
    }
    let ids: Vec<&str> =
        CATALOGUE.iter().filter(|f| mask & (1 << f.kind.index()) != 0).map(|f| f.id).collect();
    ids.join("+")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_and_parsing() {
        assert_eq!(label(0), "U0");
        let m = (1 << FaultKind::LowerGutterDust.index()) | (1 << FaultKind::VnTransducer.index());
        assert_eq!(label(m), "U2+U6");
        assert_eq!("u3".parse::<FaultKind>(), Ok(FaultKind::MaterialOverload));
        assert_eq!("U9".parse::<FaultKind>(), Err(Error::UnknownFault { text: "U9".into() }));
    }

    #[test]
    fn multiplier_is_neutral_before_onset() {
        let f = FaultSpec::new(FaultKind::VnTransducer, 1000);
        assert_eq!(f.effect(0), 1.0);
        assert_eq!(f.effect(1000), 50.0);
        let mut bad = f;
        bad.magnitude = f64::NAN;
        let e = bad.validate().unwrap_err().to_string();
        assert!(e.starts_with("U6 magnitude NaN out of range: allowed "), "{e}");
    }
}

/// Parses a command-line fault: `U0` (none), `U2`, `U2@12.5s` (onset), `U2+U6` (several).
pub fn parse_fault_arg(s: &str) -> Result<Vec<FaultSpec>, Error> {
    let mut out = Vec::new();
    for part in s.split('+') {
        let (id, at) = match part.split_once('@') {
            Some((id, at)) => (id, Some(at)),
            None => (part, None),
        };
        if id.trim().eq_ignore_ascii_case("U0") {
            continue;
        }
        let kind: FaultKind = id.trim().parse()?;
        let onset_ns = match at {
            Some(t) => crate::grammar::parse_duration_ns(t)?,
            None => 0,
        };
        out.push(FaultSpec::new(kind, onset_ns));
    }
    Ok(out)
}

#[cfg(test)]
mod parse_tests {
    use super::*;

    #[test]
    fn fault_args() {
        assert!(parse_fault_arg("U0").unwrap().is_empty());
        let f = parse_fault_arg("U2@12.5s").unwrap();
        assert_eq!(f[0].kind, FaultKind::LowerGutterDust);
        assert_eq!(f[0].activation.onset_ns, 12_500_000_000);
        assert_eq!(parse_fault_arg("U2+U6").unwrap().len(), 2);
        assert!(parse_fault_arg("U2@soon").is_err());
    }
}
