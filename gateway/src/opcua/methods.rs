//! The methods of `ScraperConveyor`: their arguments, the operator request each one sends, and
//! how the node's verdict comes back (Good with the tick of effect as the output argument, or a
//! Bad status code with the node's reason as diagnostic info).

use bus::catalog::CATALOGUE;
use bus::convert::fault_code;
use bus::wire::{
    HMI_CLEAR_FAULT, HMI_ESTOP, HMI_INJECT_FAULT, HMI_RESET, HMI_SET_LOAD, HMI_START, HMI_STOP, HmiReply,
    HmiRequest, REASON_INVALID,
};
use opcua::types::{DataTypeId, StatusCode, Variant};

/// Largest k_z `SetLoad` accepts (as the Modbus `k_z_setpoint`).
pub const K_Z_MAX: f64 = 2.0;
/// Longest ramp `SetLoad` accepts, s.
pub const RAMP_MAX_S: f64 = 3600.0;

/// One method.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    Start,
    Stop,
    EStop,
    Reset,
    SetLoad,
    InjectFault,
    ClearFault,
}

impl Method {
    pub const ALL: [Method; 7] = [
        Method::Start,
        Method::Stop,
        Method::EStop,
        Method::Reset,
        Method::SetLoad,
        Method::InjectFault,
        Method::ClearFault,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Self::Start => "Start",
            Self::Stop => "Stop",
            Self::EStop => "EStop",
            Self::Reset => "Reset",
            Self::SetLoad => "SetLoad",
            Self::InjectFault => "InjectFault",
            Self::ClearFault => "ClearFault",
        }
    }

    pub fn description(self) -> &'static str {
        match self {
            Self::Start => "start the conveyor (the operator's start)",
            Self::Stop => "stop the conveyor",
            Self::EStop => "emergency stop: every contactor opens on the tick of effect",
            Self::Reset => "reset trips and a released e-stop",
            Self::SetLoad => "ramp the loading coefficient k_z to a value over ramp_s seconds",
            Self::InjectFault => {
                "inject a catalogue fault, id with its target as in `TS:v_n` (--allow-faults only)"
            }
            Self::ClearFault => "clear a catalogue fault (--allow-faults only)",
        }
    }

    /// Input arguments: name, type.
    pub fn inputs(self) -> &'static [(&'static str, DataTypeId)] {
        match self {
            Self::SetLoad => &[("k_z", DataTypeId::Double), ("ramp_s", DataTypeId::Double)],
            Self::InjectFault => &[("id", DataTypeId::String), ("magnitude", DataTypeId::Double)],
            Self::ClearFault => &[("id", DataTypeId::String)],
            _ => &[],
        }
    }

    pub fn is_fault(self) -> bool {
        matches!(self, Self::InjectFault | Self::ClearFault)
    }

    /// The browse name of the method node's id part.
    pub fn by_name(name: &str) -> Option<Method> {
        Self::ALL.into_iter().find(|m| m.name() == name)
    }

    /// The operator request for `args`, or why they are refused (the text goes into the
    /// diagnostic info).
    pub fn request(self, args: &[Variant]) -> Result<HmiRequest, (StatusCode, String)> {
        let kind = match self {
            Self::Start => HMI_START,
            Self::Stop => HMI_STOP,
            Self::EStop => HMI_ESTOP,
            Self::Reset => HMI_RESET,
            Self::SetLoad => HMI_SET_LOAD,
            Self::InjectFault => HMI_INJECT_FAULT,
            Self::ClearFault => HMI_CLEAR_FAULT,
        };
        let mut r = HmiRequest { kind, ..Default::default() };
        let want = self.inputs().len();
        if args.len() < want {
            return Err((StatusCode::BadArgumentsMissing, format!("{} takes {want} arguments", self.name())));
        }
        match self {
            Self::SetLoad => {
                let k_z = double(args, 0, "k_z")?;
                let ramp_s = double(args, 1, "ramp_s")?;
                if !(0.0..=K_Z_MAX).contains(&k_z) {
                    return Err(invalid(format!("k_z {k_z} is outside 0 … {K_Z_MAX}")));
                }
                if !(0.0..=RAMP_MAX_S).contains(&ramp_s) {
                    return Err(invalid(format!("ramp_s {ramp_s} is outside 0 … {RAMP_MAX_S} s")));
                }
                r.f64_args[0] = k_z;
                r.u64_args[0] = (ramp_s * 1e9).round() as u64;
            }
            Self::InjectFault => {
                let info = fault(args)?;
                let m = double(args, 1, "magnitude")?;
                let (lo, hi) = info.magnitude_range;
                if !(lo..=hi).contains(&m) {
                    return Err(invalid(format!(
                        "magnitude {m} of {} is outside {lo} … {hi} ({})",
                        info.id, info.magnitude_unit
                    )));
                }
                r.u64_args[0] = u64::from(fault_code(info.kind));
                r.f64_args[0] = m;
                r = bus::convert::fault_target::aim(r, info, fault_target_text(args)).map_err(invalid)?;
            }
            Self::ClearFault => r.u64_args[0] = u64::from(fault_code(fault(args)?.kind)),
            _ => {}
        }
        Ok(r)
    }
}

/// The target part of a fault id argument (`v_n` of `TS:v_n`).
fn fault_target_text(args: &[Variant]) -> Option<&str> {
    match &args[0] {
        Variant::String(s) => s.as_ref().split_once(':').map(|(_, t)| t),
        _ => None,
    }
}

fn invalid(why: String) -> (StatusCode, String) {
    (StatusCode::BadInvalidArgument, why)
}

fn double(args: &[Variant], i: usize, name: &str) -> Result<f64, (StatusCode, String)> {
    match &args[i] {
        Variant::Double(x) if x.is_finite() => Ok(*x),
        Variant::Double(x) => Err(invalid(format!("{name} is {x}"))),
        v => Err((StatusCode::BadTypeMismatch, format!("{name} must be a Double, not {:?}", v.type_id()))),
    }
}

fn fault(args: &[Variant]) -> Result<&'static bus::catalog::FaultInfo, (StatusCode, String)> {
    let Variant::String(s) = &args[0] else {
        return Err((StatusCode::BadTypeMismatch, "id must be a String such as U2".into()));
    };
    // `TS:v_n`: the id, then the target of the fault-spec grammar (see `fault_target_text`).
    let id = s.as_ref().split_once(':').map_or(s.as_ref(), |(id, _)| id);
    CATALOGUE.iter().find(|f| f.id == id).ok_or_else(|| {
        let ids: Vec<&str> = CATALOGUE.iter().map(|f| f.id).collect();
        invalid(format!("unknown fault id {id:?} (one of {})", ids.join(", ")))
    })
}

/// The method's result from the node's reply: the tick of effect, or a Bad code and the reason.
pub fn verdict(reply: &HmiReply) -> Result<u64, (StatusCode, String)> {
    if reply.accepted == 1 {
        return Ok(reply.tick);
    }
    let code = if reply.reason_code == REASON_INVALID {
        StatusCode::BadInvalidArgument
    } else {
        StatusCode::BadInvalidState
    };
    Err((code, format!("refused by the node at tick {}: {}", reply.tick, reply.reason_text())))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fault_arguments_are_checked_against_the_catalogue() {
        let m = Method::InjectFault;
        let r = m.request(&[Variant::from("U2"), Variant::Double(0.5)]).unwrap();
        assert_eq!((r.kind, r.u64_args[0], r.f64_args[0]), (HMI_INJECT_FAULT, 2, 0.5));
        let bad = |args: &[Variant]| m.request(args).unwrap_err().0;
        assert_eq!(bad(&[Variant::from("U9"), Variant::Double(0.5)]), StatusCode::BadInvalidArgument);
        assert_eq!(bad(&[Variant::from("U2"), Variant::Double(1e9)]), StatusCode::BadInvalidArgument);
        assert_eq!(bad(&[Variant::from("U2"), Variant::Double(f64::NAN)]), StatusCode::BadInvalidArgument);
        assert_eq!(bad(&[Variant::Int32(2), Variant::Double(0.5)]), StatusCode::BadTypeMismatch);
        assert_eq!(bad(&[Variant::from("U2")]), StatusCode::BadArgumentsMissing);
        let c = Method::ClearFault.request(&[Variant::from("PL")]).unwrap();
        assert_eq!((c.kind, c.u64_args[0]), (HMI_CLEAR_FAULT, 8));
        // A targeted fault names its target after the id; a missing one is refused.
        let t = m.request(&[Variant::from("TS:v_n"), Variant::Double(0.5)]).unwrap();
        assert_eq!((t.flags >> bus::wire::HMI_CHANNEL_SHIFT) & 0xf, 3);
        let (code, why) = m.request(&[Variant::from("TS"), Variant::Double(0.5)]).unwrap_err();
        assert_eq!(code, StatusCode::BadInvalidArgument);
        assert!(why.starts_with("TS needs a target"), "{why}");
        // Gear wear, the catalogue's last entry, by its string id and a drive.
        let g = m.request(&[Variant::from("GW:d1"), Variant::Double(0.2)]).unwrap();
        let mut want = HmiRequest { kind: HMI_INJECT_FAULT, ..Default::default() };
        (want.u64_args[0], want.f64_args[0]) = (18, 0.2);
        assert_eq!(g, want.on_drives(0b10));
        let (code, why) = m.request(&[Variant::from("GW:v_n"), Variant::Double(0.2)]).unwrap_err();
        assert_eq!(code, StatusCode::BadInvalidArgument);
        assert!(why.starts_with("GW target `v_n` invalid"), "{why}");
    }

    #[test]
    fn set_load_takes_k_z_and_a_ramp_in_seconds() {
        let r = Method::SetLoad.request(&[Variant::Double(0.8), Variant::Double(2.5)]).unwrap();
        assert_eq!((r.f64_args[0], r.u64_args[0]), (0.8, 2_500_000_000));
        let e = Method::SetLoad.request(&[Variant::Double(3.0), Variant::Double(0.0)]).unwrap_err();
        assert_eq!(e.0, StatusCode::BadInvalidArgument);
    }

    #[test]
    fn the_verdict_carries_the_tick_or_the_reason() {
        let ok = HmiReply { accepted: 1, tick: 42, ..Default::default() };
        assert_eq!(verdict(&ok), Ok(42));
        let no = HmiReply {
            accepted: 0,
            tick: 7,
            reason_code: 3,
            reason: bus::wire::fixed_text("tripped: reset first"),
            ..Default::default()
        };
        let (code, why) = verdict(&no).unwrap_err();
        assert_eq!(code, StatusCode::BadInvalidState);
        assert!(why.contains("tripped: reset first") && why.contains("tick 7"), "{why}");
    }
}
