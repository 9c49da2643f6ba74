//! The target of a Modbus fault injection: `fault_target` (a code whose meaning is the fault's
//! target kind in the catalogue) and `fault_position_m` (a chain fault's point). The channel and
//! tendon codes are the wire's (`bus::convert::fault_target`), so the gateway adds no table of
//! its own; the register descriptions are written from the catalogue too.

use bus::catalog::{CATALOGUE, CHANNEL_NAMES, FaultInfo, Target, TargetKind};
use bus::convert::{WireError, fault_target};
use bus::wire::{DRIVES, HmiRequest};

/// Aims an injection request at the target the two registers name for the fault `info`; the
/// reason of a refusal is one line (the gateway answers it with exception 03).
pub fn aim(r: HmiRequest, info: &FaultInfo, code: u16, position_m: f32) -> Result<HmiRequest, String> {
    let bad = || format!("{} fault_target {code} invalid: {}", info.id, expected(info.target));
    match info.target {
        TargetKind::None if code == 0 => Ok(r),
        TargetKind::None => Err(format!("{} takes no target (fault_target {code})", info.id)),
        TargetKind::Drives if code == 0 => Ok(r),
        TargetKind::Drives if u32::from(code) < 1 << DRIVES => Ok(r.on_drives(code as u8)),
        TargetKind::Drives => Err(bad()),
        TargetKind::Channel => match fault_target::decode(code.into(), 0, 0.0) {
            Ok(t @ Target::Channel(_)) => Ok(r.at_target(&t)),
            _ => Err(bad()),
        },
        TargetKind::ChainPosition => match fault_target::decode(0, code.into(), position_m.into()) {
            Ok(t @ Target::Chain { .. }) => Ok(r.at_target(&t)),
            Ok(_) | Err(WireError::UnknownTendon { .. }) => Err(bad()),
            Err(e) => Err(format!("{} fault_position_m invalid: {e}", info.id)),
        },
    }
}

/// What `fault_target` means for a fault of `kind`, with its codes.
pub fn expected(kind: TargetKind) -> String {
    match kind {
        TargetKind::None => "0 (no target)".into(),
        TargetKind::Drives => {
            let bits: Vec<String> = (0..DRIVES).map(|d| format!("{} drive {d}", 1 << d)).collect();
            format!("drives as a bit mask: {}, sums combine, 0 every drive", bits.join(", "))
        }
        TargetKind::Channel => {
            let codes: Vec<String> =
                CHANNEL_NAMES.iter().enumerate().map(|(i, n)| format!("{} {n}", i + 1)).collect();
            format!("the channel: {}", codes.join(", "))
        }
        TargetKind::ChainPosition => {
            let codes: Vec<String> = (1..4u32)
                .filter_map(|c| match fault_target::decode(0, c, 0.0) {
                    Ok(Target::Chain { tendon, .. }) => Some(format!("{c} {}", tendon.name())),
                    _ => None,
                })
                .collect();
            format!("the tendon: {}, at fault_position_m", codes.join(", "))
        }
    }
}

/// The ids of the catalogue's faults of target `kind` (`KW, KO, …`).
fn ids_of(kind: TargetKind) -> String {
    let ids: Vec<&str> = CATALOGUE.iter().filter(|f| f.target == kind).map(|f| f.id).collect();
    ids.join(", ")
}

/// The description of `fault_target` in the register map: every target kind the catalogue uses,
/// with its faults and codes.
pub fn target_register_description() -> String {
    let kinds = [TargetKind::None, TargetKind::Drives, TargetKind::Channel, TargetKind::ChainPosition];
    let parts: Vec<String> = kinds
        .into_iter()
        .filter(|k| CATALOGUE.iter().any(|f| f.target == *k))
        .map(|k| format!("{} ({}): {}", k.name(), ids_of(k), expected(k)))
        .collect();
    format!("with --allow-faults: the target of fault_id by its kind; {}", parts.join("; "))
}

/// The description of `fault_position_m`.
pub fn position_register_description() -> String {
    format!(
        "with --allow-faults: a chain fault's point ({}), metres from the tail sprocket",
        ids_of(TargetKind::ChainPosition)
    )
}

/// The mbpoll commands of `docs/modbus.md` that inject TS stuck at 0.5 on `v_n` and KW on drive 1
/// (default magnitude) in one block write each, with the map's addresses and the catalogue's codes.
pub fn example_md() -> String {
    use super::map::{Point, Table, map};
    use bus::catalog::FaultKind;
    let block = |kind: FaultKind, magnitude: f32, target: u16, why: &str| {
        let (hi, lo) = ((magnitude.to_bits() >> 16) as u16, magnitude.to_bits() as u16);
        let words: Vec<(u16, String)> = map()
            .iter()
            .filter(|e| e.table == Table::HoldingRegister)
            .flat_map(|e| {
                let w: Vec<u16> = match e.point {
                    Point::FaultId => vec![bus::convert::fault_code(kind).into()],
                    Point::FaultMagnitude => vec![hi, lo],
                    Point::FaultCommand => vec![1],
                    Point::FaultTarget => vec![target],
                    Point::FaultPosition => vec![0, 0],
                    _ => vec![],
                };
                w.into_iter().enumerate().map(move |(i, v)| (e.address + i as u16, v.to_string()))
            })
            .collect();
        let values: Vec<&str> = words.iter().map(|(_, v)| v.as_str()).collect();
        format!("mbpoll -0 -1 -m tcp -p 5020 -t 4 -r {} 127.0.0.1 {}   # {why}", words[0].0, values.join(" "))
    };
    let v_n = CHANNEL_NAMES.iter().position(|n| *n == "v_n").map_or(0, |i| i as u16 + 1);
    format!(
        "```sh\n{}\n{}\n```\n",
        block(FaultKind::SensorStuck, 0.5, v_n, "TS at 0.5 on v_n"),
        block(FaultKind::ContactorWelded, f32::NAN, 0b010, "KW on drive 1, default magnitude")
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use bus::catalog::{FaultKind, Tendon};
    use bus::wire::{HMI_CHANNEL_SHIFT, HMI_DRIVE_MASK_SHIFT, HMI_TENDON_SHIFT};

    fn aimed(kind: FaultKind, code: u16, position_m: f32) -> Result<HmiRequest, String> {
        aim(HmiRequest::inject_fault(kind, None, 0, 0), kind.info(), code, position_m)
    }

    #[test]
    fn codes_name_drives_channels_and_tendons_as_the_wire_does() {
        let r = aimed(FaultKind::ContactorWelded, 2, 0.0).unwrap();
        assert_eq!((r.flags >> HMI_DRIVE_MASK_SHIFT) & 0xff, 0b10);
        assert_eq!(
            aimed(FaultKind::ContactorWelded, 0, 0.0).unwrap().flags >> HMI_DRIVE_MASK_SHIFT & 0xff,
            0
        );
        let v_n = CHANNEL_NAMES.iter().position(|n| *n == "v_n").unwrap() as u32 + 1;
        let r = aimed(FaultKind::SensorStuck, v_n as u16, 0.0).unwrap();
        assert_eq!((r.flags >> HMI_CHANNEL_SHIFT) & 0xf, v_n);
        let r = aimed(FaultKind::ChainBreak, 3, 120.5).unwrap();
        let want = fault_target::encode(&Target::Chain { tendon: Tendon::Both, position_m: 120.5 });
        assert_eq!(((r.flags >> HMI_TENDON_SHIFT) & 0x3) as u8, want.1);
        assert_eq!(r.f64_args[1], 120.5);
        assert!(aimed(FaultKind::LowerGutterDust, 0, 0.0).is_ok());
    }

    #[test]
    fn bad_targets_are_one_line_refusals() {
        let channels = CHANNEL_NAMES.len() as u16;
        for (kind, code, pos) in [
            (FaultKind::ContactorWelded, 8, 0.0),
            (FaultKind::SensorStuck, 0, 0.0),
            (FaultKind::SensorStuck, channels + 1, 0.0),
            (FaultKind::ChainBreak, 0, 10.0),
            (FaultKind::ChainBreak, 4, 10.0),
            (FaultKind::ChainJam, 1, f32::NAN),
            (FaultKind::ChainJam, 1, -1.0),
            (FaultKind::LowerGutterDust, 1, 0.0),
        ] {
            let e = aimed(kind, code, pos).unwrap_err();
            assert!(e.starts_with(kind.id()) && !e.contains('\n'), "{e}");
        }
    }

    #[test]
    fn the_description_comes_from_the_catalogue() {
        let d = target_register_description();
        for f in CATALOGUE.iter() {
            assert!(d.contains(f.id), "{} in {d}", f.id);
        }
        assert!(d.contains("3 v_n") && d.contains("3 both") && d.contains("4 drive 2"), "{d}");
    }
}
