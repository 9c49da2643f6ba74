//! What a fault acts on (docs/model.md §13, "Targets"): nothing in particular, some drives, one
//! transducer channel, or a point of the chain. The text forms are those of the fault-spec
//! grammar (`ID[:TARGET][=MAGNITUDE][@ONSET]`, see [`super::parse_fault_arg`]) and of the labels.

use crate::Error;
use crate::transducers::CHANNEL_NAMES;
use serde::{Deserialize, Serialize};
use std::fmt;

/// The kind of target a catalogue entry takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum TargetKind {
    /// The whole plant (U1–U6).
    None,
    /// Some drives, a bit mask (`d0`, `d02`; default all).
    Drives,
    /// One transducer channel (`v_n`, `m_gn`, `m_gp`, `i0`, `i1`, `i2`; required).
    Channel,
    /// A point of the chain: tendon and metres from the tail sprocket (`upper:120m`; required).
    ChainPosition,
}

impl TargetKind {
    pub fn name(self) -> &'static str {
        match self {
            Self::None => "none",
            Self::Drives => "drives",
            Self::Channel => "channel",
            Self::ChainPosition => "chain position",
        }
    }

    /// What the grammar expects, for messages and the catalogue listing.
    pub fn syntax(self) -> &'static str {
        match self {
            Self::None => "",
            Self::Drives => "d<drives>, e.g. d0 or d02 (default: every drive)",
            Self::Channel => "a channel: m_gn, m_gp, v_n, i0, i1 or i2",
            Self::ChainPosition => "upper|lower|both:<metres from the tail>, e.g. upper:120m",
        }
    }
}

/// Which tendon a chain target lies on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Tendon {
    /// The loaded (upper) tendon.
    Upper,
    /// The return (lower) tendon.
    Lower,
    /// Both tendons at the same distance from the tail.
    Both,
}

impl Tendon {
    pub fn name(self) -> &'static str {
        match self {
            Self::Upper => "upper",
            Self::Lower => "lower",
            Self::Both => "both",
        }
    }

    pub fn includes_upper(self) -> bool {
        matches!(self, Self::Upper | Self::Both)
    }

    pub fn includes_lower(self) -> bool {
        matches!(self, Self::Lower | Self::Both)
    }
}

/// A fault's channel or chain target (drive targets stay in `FaultSpec::drive_mask`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub enum Target {
    #[default]
    None,
    /// A channel index (`transducers::Channel as u8`).
    Channel(u8),
    Chain {
        tendon: Tendon,
        position_m: f64,
    },
}

impl Target {
    /// The channel index of a channel target.
    pub fn channel(&self) -> Option<usize> {
        match *self {
            Self::Channel(c) => Some(usize::from(c)),
            _ => None,
        }
    }
}

/// The parsed target text of one fault: a drive mask, or a channel/chain target.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ParsedTarget {
    Drives(u8),
    Other(Target),
}

/// Longest chain position accepted by the grammar (m); the simulation checks the real length.
pub const MAX_POSITION_M: f64 = 100_000.0;

/// Parses the target text of a fault of `kind` (`id` names it in errors).
pub fn parse(id: &'static str, kind: TargetKind, text: &str) -> Result<ParsedTarget, Error> {
    let bad = || Error::FaultTarget { id, text: text.to_string(), expected: kind.syntax() };
    let t = text.trim();
    match kind {
        TargetKind::None => Err(Error::FaultTakesNoTarget { id, text: text.to_string() }),
        TargetKind::Drives => {
            let digits = t.strip_prefix(['d', 'D']).ok_or_else(bad)?;
            let mut mask = 0u8;
            for c in digits.chars() {
                match c {
                    '0'..='2' => mask |= 1 << (c as u8 - b'0'),
                    _ => return Err(bad()),
                }
            }
            if mask == 0 { Err(bad()) } else { Ok(ParsedTarget::Drives(mask)) }
        }
        TargetKind::Channel => CHANNEL_NAMES
            .iter()
            .position(|n| n.eq_ignore_ascii_case(t))
            .map(|c| ParsedTarget::Other(Target::Channel(c as u8)))
            .ok_or_else(bad),
        TargetKind::ChainPosition => {
            let (tendon, pos) = t.split_once(':').ok_or_else(bad)?;
            let tendon = match tendon.trim().to_ascii_lowercase().as_str() {
                "upper" => Tendon::Upper,
                "lower" => Tendon::Lower,
                "both" => Tendon::Both,
                _ => return Err(bad()),
            };
            let pos = pos.trim();
            let metres: f64 = pos.strip_suffix('m').unwrap_or(pos).trim().parse().map_err(|_| bad())?;
            if !(0.0..=MAX_POSITION_M).contains(&metres) {
                return Err(bad());
            }
            Ok(ParsedTarget::Other(Target::Chain { tendon, position_m: metres }))
        }
    }
}

/// The label suffix of a target (`d0`, `v_n`, `both:120m`); empty for the defaults.
pub struct Suffix<'a> {
    pub kind: TargetKind,
    pub drive_mask: u8,
    pub target: &'a Target,
}

impl fmt::Display for Suffix<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (self.kind, self.target) {
            (TargetKind::Drives, _) if self.drive_mask != super::ALL_DRIVES => {
                f.write_str(":d")?;
                for d in 0..3 {
                    if self.drive_mask & (1 << d) != 0 {
                        write!(f, "{d}")?;
                    }
                }
                Ok(())
            }
            (TargetKind::Channel, Target::Channel(c)) => {
                write!(f, ":{}", CHANNEL_NAMES.get(usize::from(*c)).unwrap_or(&"?"))
            }
            (TargetKind::ChainPosition, Target::Chain { tendon, position_m }) => {
                write!(f, ":{}:{}m", tendon.name(), position_m)
            }
            _ => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn targets_parse_and_print_back() {
        assert_eq!(parse("PL", TargetKind::Drives, "d02"), Ok(ParsedTarget::Drives(0b101)));
        assert_eq!(parse("TS", TargetKind::Channel, "V_N"), Ok(ParsedTarget::Other(Target::Channel(2))));
        let chain = parse("CB", TargetKind::ChainPosition, "both:120.5m").unwrap();
        let ParsedTarget::Other(t) = chain else { panic!("{chain:?}") };
        assert_eq!(t, Target::Chain { tendon: Tendon::Both, position_m: 120.5 });
        let s = Suffix { kind: TargetKind::ChainPosition, drive_mask: 0, target: &t };
        assert_eq!(s.to_string(), ":both:120.5m");
        let s = Suffix { kind: TargetKind::Drives, drive_mask: 0b101, target: &Target::None };
        assert_eq!(s.to_string(), ":d02");
        let s = Suffix { kind: TargetKind::Drives, drive_mask: 0b111, target: &Target::None };
        assert_eq!(s.to_string(), "");
    }

    #[test]
    fn bad_targets_name_what_is_expected() {
        for (kind, text) in [
            (TargetKind::Drives, "d3"),
            (TargetKind::Drives, "d"),
            (TargetKind::Drives, "1"),
            (TargetKind::Channel, "speed"),
            (TargetKind::ChainPosition, "middle:10m"),
            (TargetKind::ChainPosition, "upper"),
            (TargetKind::ChainPosition, "upper:-5m"),
            (TargetKind::ChainPosition, "upper:nanm"),
        ] {
            let e = parse("XX", kind, text).unwrap_err().to_string();
            assert!(e.starts_with(&format!("XX target `{text}` invalid: expected ")), "{e}");
            assert!(!e.contains('\n'));
        }
        let e = parse("U2", TargetKind::None, "d0").unwrap_err().to_string();
        assert_eq!(e, "U2 takes no target (got `d0`)");
    }
}
