//! A fault's channel or chain target on the wire: in a [`FaultLabel`] (`channel`, `tendon`,
//! `position_m`) and in an [`HmiRequest`] injecting it (flags bits from
//! [`HMI_CHANNEL_SHIFT`] and [`HMI_TENDON_SHIFT`], `f64_args[1]` the position).

use super::WireError;
use crate::wire::*;
use sim_core::fault::{Target, Tendon};

/// `(channel code, tendon code, position m)`: channel 0 = none else index + 1; tendon 0 =
/// none, 1 upper, 2 lower, 3 both.
pub fn encode(t: &Target) -> (u8, u8, f64) {
    match *t {
        Target::None => (0, 0, 0.0),
        Target::Channel(c) => (c + 1, 0, 0.0),
        Target::Chain { tendon, position_m } => {
            let code = match tendon {
                Tendon::Upper => TENDON_UPPER,
                Tendon::Lower => TENDON_LOWER,
                Tendon::Both => TENDON_BOTH,
            };
            (0, code, position_m)
        }
    }
}

/// The inverse of [`encode`]; out-of-range codes and non-finite positions are errors.
pub fn decode(channel: u32, tendon: u32, position_m: f64) -> Result<Target, WireError> {
    let tendon = match tendon {
        0 => None,
        TENDON_UPPER_U32 => Some(Tendon::Upper),
        TENDON_LOWER_U32 => Some(Tendon::Lower),
        TENDON_BOTH_U32 => Some(Tendon::Both),
        code => return Err(WireError::UnknownTendon { code }),
    };
    match (channel, tendon) {
        (0, None) => Ok(Target::None),
        (c, None) if (c as usize) <= CHANNELS => Ok(Target::Channel((c - 1) as u8)),
        (c, None) => Err(WireError::UnknownChannel { code: c }),
        (0, Some(tendon)) => {
            let position_m = super::in_range(
                "fault position (m)",
                position_m,
                0.0,
                sim_core::fault::target::MAX_POSITION_M,
            )?;
            Ok(Target::Chain { tendon, position_m })
        }
        (c, Some(_)) => Err(WireError::UnknownChannel { code: c }),
    }
}

/// The target of a fault label.
pub fn of_label(l: &FaultLabel) -> Result<Target, WireError> {
    decode(l.channel.into(), l.tendon.into(), l.position_m)
}

const TENDON_UPPER_U32: u32 = TENDON_UPPER as u32;
const TENDON_LOWER_U32: u32 = TENDON_LOWER as u32;
const TENDON_BOTH_U32: u32 = TENDON_BOTH as u32;

/// Aims an injection request at `text`, a target of the fault-spec grammar (`d1`, `v_n`,
/// `upper:120m`) for the fault `info`; a channel or chain fault must have one. The reason of a
/// refusal is one line (the gateways' use).
pub fn aim(
    r: HmiRequest,
    info: &sim_core::fault::FaultInfo,
    text: Option<&str>,
) -> Result<HmiRequest, String> {
    use sim_core::fault::{TargetKind, target};
    match text.map(|t| target::parse(info.id, info.target, t)).transpose().map_err(|e| e.to_string())? {
        Some(target::ParsedTarget::Drives(mask)) => Ok(r.on_drives(mask)),
        Some(target::ParsedTarget::Other(t)) => Ok(r.at_target(&t)),
        None if matches!(info.target, TargetKind::Channel | TargetKind::ChainPosition) => {
            Err(format!("{} needs a target: {}", info.id, info.target.syntax()))
        }
        None => Ok(r),
    }
}

/// A label's target as the grammar writes it (`d1`, `v_n`, `both:120m`), empty for the default.
pub fn text_of_label(l: &FaultLabel) -> String {
    let Ok(Some(kind)) = super::fault_kind(l.kind.into()) else { return String::new() };
    let target = of_label(l).unwrap_or_default();
    let suffix = sim_core::fault::target::Suffix {
        kind: kind.info().target,
        drive_mask: l.drive_mask,
        target: &target,
    };
    suffix.to_string().trim_start_matches(':').to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn targets_round_trip_and_bad_codes_are_refused() {
        for t in [
            Target::None,
            Target::Channel(0),
            Target::Channel(5),
            Target::Chain { tendon: Tendon::Both, position_m: 120.5 },
            Target::Chain { tendon: Tendon::Lower, position_m: 0.0 },
        ] {
            let (c, k, p) = encode(&t);
            assert_eq!(decode(c.into(), k.into(), p), Ok(t));
        }
        assert_eq!(decode(7, 0, 0.0), Err(WireError::UnknownChannel { code: 7 }));
        assert_eq!(decode(0, 4, 0.0), Err(WireError::UnknownTendon { code: 4 }));
        assert!(decode(0, 1, f64::NAN).is_err());
        assert!(decode(1, 1, 3.0).is_err());
    }
}
