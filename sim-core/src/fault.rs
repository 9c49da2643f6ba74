//! Faults as data (docs/model.md §13, paper Table 5, plus the phase faults of §2 and the
//! chain, switchgear, transducer and gearbox faults beyond the paper). This catalogue is the one
//! list of faults: the wire, the gateways, the HMI and the CLI all read it.

pub mod target;

use crate::Error;
use crate::profile::Activation;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;
pub use target::{Target, TargetKind, Tendon};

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
    /// CB: a chain segment parts, magnitude = fraction of its strength lost.
    ChainBreak,
    /// CJ: a local obstruction, magnitude = its Coulomb resistance (kN).
    ChainJam,
    /// KW: a drive's main contactor welded: stays closed when commanded open.
    ContactorWelded,
    /// KO: a drive's main contactor failed open: will not close.
    ContactorFailedOpen,
    /// TS: a channel stuck at a value (per unit of its reference).
    SensorStuck,
    /// TB: a channel's bias (per unit of its reference).
    SensorBias,
    /// TD: a channel drifting (per unit of its reference per second).
    SensorDrift,
    /// TF: a channel's sample-and-hold frozen (dropout); no magnitude.
    SensorDropout,
    /// TP: spikes on a channel, magnitude = their height (per unit of its reference).
    SensorSpikes,
    /// GW: a drive's gears worn, magnitude = the tooth-mesh torque ripple's amplitude as a
    /// fraction of the gearbox's output torque.
    GearWear,
}

/// Number of fault kinds (slots in the active-fault table).
pub const FAULT_KINDS: usize = 18;

/// One catalogue entry: id, name, target, unit and default magnitude.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FaultInfo {
    pub kind: FaultKind,
    pub id: &'static str,
    pub name: &'static str,
    /// What the fault acts on, named in the fault spec after the id (`KW:d1`, `TS:v_n`).
    pub target: TargetKind,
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
        target: TargetKind::None,
        magnitude_unit: "V line-to-line RMS drop",
        default_magnitude: 19.0,
        magnitude_range: (0.0, 500.0),
    },
    FaultInfo {
        kind: FaultKind::LowerGutterDust,
        id: "U2",
        name: "dust in the lower gutter space",
        target: TargetKind::None,
        magnitude_unit: "added friction coefficient Δa",
        default_magnitude: 0.5,
        magnitude_range: (0.0, 5.0),
    },
    FaultInfo {
        kind: FaultKind::MaterialOverload,
        id: "U3",
        name: "overload by material",
        target: TargetKind::None,
        magnitude_unit: "added kg/m of material (scaled by k_z)",
        default_magnitude: 100.0,
        magnitude_range: (0.0, 2000.0),
    },
    FaultInfo {
        kind: FaultKind::MgpTransducer,
        id: "U4",
        name: "M_gp transducer fault",
        target: TargetKind::None,
        magnitude_unit: "noise σ multiplier",
        default_magnitude: 50.0,
        magnitude_range: (1.0, 1000.0),
    },
    FaultInfo {
        kind: FaultKind::MgnTransducer,
        id: "U5",
        name: "M_gn transducer fault",
        target: TargetKind::None,
        magnitude_unit: "noise σ multiplier",
        default_magnitude: 50.0,
        magnitude_range: (1.0, 1000.0),
    },
    FaultInfo {
        kind: FaultKind::VnTransducer,
        id: "U6",
        name: "v_n transducer fault",
        target: TargetKind::None,
        magnitude_unit: "noise σ multiplier",
        default_magnitude: 50.0,
        magnitude_range: (1.0, 1000.0),
    },
    FaultInfo {
        kind: FaultKind::PhaseSag,
        id: "PS",
        name: "sagging phase a of the drive feeders",
        target: TargetKind::Drives,
        magnitude_unit: "sag depth d (0..1)",
        default_magnitude: 0.5,
        magnitude_range: (0.0, 1.0),
    },
    FaultInfo {
        kind: FaultKind::PhaseLoss,
        id: "PL",
        name: "loss of phase a of the drive feeders (blown fuse)",
        target: TargetKind::Drives,
        magnitude_unit: "none",
        default_magnitude: 1.0,
        magnitude_range: (0.0, 1.0),
    },
    FaultInfo {
        kind: FaultKind::ChainBreak,
        id: "CB",
        name: "chain break",
        target: TargetKind::ChainPosition,
        magnitude_unit: "fraction of the segment's strength lost (1 = parted)",
        default_magnitude: 1.0,
        magnitude_range: (0.0, 1.0),
    },
    FaultInfo {
        kind: FaultKind::ChainJam,
        id: "CJ",
        name: "chain jam (local obstruction)",
        target: TargetKind::ChainPosition,
        magnitude_unit: "kN obstruction resistance",
        default_magnitude: 1000.0,
        magnitude_range: (0.0, 5000.0),
    },
    FaultInfo {
        kind: FaultKind::ContactorWelded,
        id: "KW",
        name: "main contactor welded (stays closed)",
        target: TargetKind::Drives,
        magnitude_unit: "none",
        default_magnitude: 1.0,
        magnitude_range: (0.0, 1.0),
    },
    FaultInfo {
        kind: FaultKind::ContactorFailedOpen,
        id: "KO",
        name: "main contactor failed open (will not close)",
        target: TargetKind::Drives,
        magnitude_unit: "none",
        default_magnitude: 1.0,
        magnitude_range: (0.0, 1.0),
    },
    FaultInfo {
        kind: FaultKind::SensorStuck,
        id: "TS",
        name: "transducer stuck at a value",
        target: TargetKind::Channel,
        magnitude_unit: "stuck value, per unit of the channel's reference",
        default_magnitude: 0.0,
        magnitude_range: (-8.0, 8.0),
    },
    FaultInfo {
        kind: FaultKind::SensorBias,
        id: "TB",
        name: "transducer bias",
        target: TargetKind::Channel,
        magnitude_unit: "offset, per unit of the channel's reference",
        default_magnitude: 0.1,
        magnitude_range: (-8.0, 8.0),
    },
    FaultInfo {
        kind: FaultKind::SensorDrift,
        id: "TD",
        name: "transducer drift",
        target: TargetKind::Channel,
        magnitude_unit: "per unit of the channel's reference per second",
        default_magnitude: 0.01,
        magnitude_range: (-1.0, 1.0),
    },
    FaultInfo {
        kind: FaultKind::SensorDropout,
        id: "TF",
        name: "transducer dropout (sample-and-hold frozen)",
        target: TargetKind::Channel,
        magnitude_unit: "none",
        default_magnitude: 1.0,
        magnitude_range: (0.0, 1.0),
    },
    FaultInfo {
        kind: FaultKind::SensorSpikes,
        id: "TP",
        name: "transducer spikes",
        target: TargetKind::Channel,
        magnitude_unit: "spike height, per unit of the channel's reference",
        default_magnitude: 1.0,
        magnitude_range: (0.0, 8.0),
    },
    FaultInfo {
        kind: FaultKind::GearWear,
        id: "GW",
        name: "gear wear (tooth-mesh torque ripple)",
        target: TargetKind::Drives,
        // A fraction of the transmitted torque (docs/model.md §13, "Gear wear"): beyond 0.5 the
        // mesh would unload at every tooth, which takes backlash and impacts to model.
        magnitude_unit: "ripple amplitude, fraction of the gearbox output torque",
        default_magnitude: 0.1,
        magnitude_range: (0.0, 0.5),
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

/// One fault: kind, when it acts, how strongly, and on what (drives, a channel, a chain point).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FaultSpec {
    pub kind: FaultKind,
    pub activation: Activation,
    pub magnitude: f64,
    /// Drives a drive-targeted fault acts on (bit mask); the other kinds ignore it.
    pub drive_mask: u8,
    /// The channel or chain point of a channel or chain fault; `Target::None` for the others.
    pub target: Target,
}

impl FaultSpec {
    /// The fault with its default magnitude, abrupt, from `onset_ns` on, on every drive.
    pub fn new(kind: FaultKind, onset_ns: u64) -> Self {
        Self {
            kind,
            activation: Activation { onset_ns, end_ns: u64::MAX, ramp_ns: 0 },
            magnitude: kind.info().default_magnitude,
            drive_mask: ALL_DRIVES,
            target: Target::None,
        }
    }

    /// The same fault aimed at `target`.
    pub fn at(self, target: Target) -> Self {
        Self { target, ..self }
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
        let fits = match (info.target, self.target) {
            (TargetKind::Channel, Target::Channel(c)) => usize::from(c) < crate::transducers::CHANNELS,
            (TargetKind::ChainPosition, Target::Chain { position_m, .. }) => {
                (0.0..=target::MAX_POSITION_M).contains(&position_m)
            }
            (TargetKind::Channel | TargetKind::ChainPosition, _) => false,
            (TargetKind::None | TargetKind::Drives, t) => t == Target::None,
        };
        if !fits {
            return Err(Error::FaultNeedsTarget { id: info.id, expected: info.target.syntax() });
        }
        Ok(())
    }

    /// [`Self::validate`], and a chain position within the chain of `p`.
    pub fn validate_for(&self, p: &crate::Params) -> Result<(), Error> {
        self.validate()?;
        match self.target {
            Target::Chain { position_m, .. } if position_m > p.chain.length_m => {
                Err(Error::FaultPosition { id: self.kind.id(), position_m, length_m: p.chain.length_m })
            }
            _ => Ok(()),
        }
    }

    /// The fault's label: its id and, unless the default, its target (`KW:d1`, `TS:v_n`).
    pub fn label(&self) -> String {
        let suffix = target::Suffix {
            kind: self.kind.info().target,
            drive_mask: self.drive_mask,
            target: &self.target,
        };
        format!("{}{suffix}", self.kind.id())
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
    pub fn active_mask(&self, t_ns: u64) -> u32 {
        self.iter().filter(|f| f.activation.is_active(t_ns)).fold(0, |m, f| m | (1 << f.kind.index()))
    }
}

/// The dataset label of an active-fault mask: `U0`, `U2` or `U2+U6` (ids only, no targets).
pub fn label(mask: u32) -> String {
    if mask == 0 {
        return "U0".into();
    }
    let ids: Vec<&str> =
        CATALOGUE.iter().filter(|f| mask & (1 << f.kind.index()) != 0).map(|f| f.id).collect();
    ids.join("+")
}

/// The label of the faults of `table` active in `mask`, naming their targets: `U0`, `U2+U6`,
/// `KW:d1+TS:v_n`. The same as [`label`] for faults at their default targets.
pub fn table_label(table: &FaultTable, mask: u32) -> String {
    if mask == 0 {
        return "U0".into();
    }
    let labels: Vec<String> =
        table.iter().filter(|f| mask & (1 << f.kind.index()) != 0).map(FaultSpec::label).collect();
    labels.join("+")
}

/// The label of a list of faults (a run's name): targets named, in catalogue order.
pub fn specs_label(specs: &[FaultSpec]) -> String {
    let mut table = FaultTable::default();
    specs.iter().for_each(|f| table.insert(*f));
    let mask = table.iter().fold(0u32, |m, f| m | (1 << f.kind.index()));
    table_label(&table, mask)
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

/// Parses a command-line fault: `U0` (none), `U2`, `U2@12.5s` (onset), `U2+U6` (several), each
/// as `ID[:TARGET][=MAGNITUDE][@ONSET]`: `KW:d1@5s`, `TS:v_n=0.5`, `CB:both:120m@10s`. A fault
/// without `=` has its default magnitude; a channel or chain fault must name its target.
pub fn parse_fault_arg(s: &str) -> Result<Vec<FaultSpec>, Error> {
    let mut out = Vec::new();
    for part in s.split('+') {
        let (head, at) = match part.split_once('@') {
            Some((h, at)) => (h, Some(at)),
            None => (part, None),
        };
        let (head, magnitude) = match head.split_once('=') {
            Some((h, m)) => (h, Some(m)),
            None => (head, None),
        };
        let (id, target) = match head.split_once(':') {
            Some((id, t)) => (id, Some(t)),
            None => (head, None),
        };
        if id.trim().eq_ignore_ascii_case("U0") && target.is_none() && magnitude.is_none() {
            continue;
        }
        let kind: FaultKind = id.trim().parse()?;
        let info = kind.info();
        let onset_ns = match at {
            Some(t) => crate::grammar::parse_duration_ns(t)?,
            None => 0,
        };
        let mut spec = FaultSpec::new(kind, onset_ns);
        match target.map(|t| target::parse(info.id, info.target, t)).transpose()? {
            Some(target::ParsedTarget::Drives(mask)) => spec.drive_mask = mask,
            Some(target::ParsedTarget::Other(t)) => spec.target = t,
            None => {}
        }
        if let Some(m) = magnitude {
            spec.magnitude = m
                .trim()
                .parse()
                .map_err(|_| Error::FaultMagnitudeText { id: info.id, text: m.to_string() })?;
        }
        spec.validate()?;
        out.push(spec);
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

    #[test]
    fn targets_magnitudes_and_labels() {
        let f = parse_fault_arg("KW:d1@5s+TS:v_n=0.5+CB:both:120m").unwrap();
        assert_eq!(
            (f[0].kind, f[0].drive_mask, f[0].activation.onset_ns),
            (FaultKind::ContactorWelded, 0b10, 5_000_000_000)
        );
        assert_eq!((f[1].target, f[1].magnitude), (Target::Channel(2), 0.5));
        assert_eq!(f[2].target, Target::Chain { tendon: Tendon::Both, position_m: 120.0 });
        assert_eq!(specs_label(&f), "CB:both:120m+KW:d1+TS:v_n");
        // The paper's faults keep their labels, and PL/PS on every drive too.
        assert_eq!(specs_label(&parse_fault_arg("U6+U2+PL").unwrap()), "U2+U6+PL");
        assert_eq!(parse_fault_arg("PL:d0").unwrap()[0].label(), "PL:d0");
        let gw = parse_fault_arg("GW:d1=0.2@10s").unwrap()[0];
        assert_eq!((gw.kind, gw.drive_mask, gw.magnitude), (FaultKind::GearWear, 0b10, 0.2));
        assert_eq!((gw.label(), gw.activation.onset_ns), ("GW:d1".to_string(), 10_000_000_000));
    }

    #[test]
    fn bad_specs_are_one_line_errors() {
        for (text, want) in [
            ("TS", "TS needs a target: a channel"),
            ("CB@1s", "CB needs a target: upper|lower|both"),
            ("U2:d0", "U2 takes no target (got `d0`)"),
            ("KW:d7", "KW target `d7` invalid: expected d<drives>"),
            ("GW:d7", "GW target `d7` invalid: expected d<drives>"),
            ("GW:v_n", "GW target `v_n` invalid: expected d<drives>"),
            ("GW:d1=0.6", "GW magnitude 0.6 out of range: allowed 0 ≤ x ≤ 0.5"),
            ("TS:speed", "TS target `speed` invalid: expected a channel"),
            ("TB:v_n=lots", "TB magnitude `lots` is not a number"),
            ("TB:v_n=9", "TB magnitude 9 out of range: allowed -8 ≤ x ≤ 8"),
            ("CJ:upper:10m=nan", "CJ magnitude NaN out of range"),
            ("ZZ:v_n", "unknown fault `ZZ`"),
        ] {
            let e = parse_fault_arg(text).unwrap_err().to_string();
            assert!(e.starts_with(want), "{text}: {e}");
            assert!(!e.contains('\n'), "{e}");
        }
    }
}
