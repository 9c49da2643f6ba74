//! The targets the fault menu offers for a catalogue entry, from its target kind: every drive or
//! one, each transducer channel, each tendon at a position. Each choice is the target text of
//! the fault-spec grammar and is parsed by the catalogue's own parser, so the menu can only send
//! what `scraper-hmi fault inject ID:TARGET` would.

use bus::catalog::{
    ALL_DRIVES, CHANNEL_NAMES, FaultInfo, MAX_POSITION_M, ParsedTarget, Target, TargetKind, TargetSuffix,
    Tendon, parse_fault_target,
};
use bus::wire::DRIVES;

/// How far one `+`/`-` moves a chain fault's point, m.
pub const POSITION_STEP_M: f64 = 10.0;
/// Where a chain fault's point starts, m from the tail sprocket.
pub const START_POSITION_M: f64 = 100.0;

/// The number of choices for a fault of `kind` (0: it takes no target).
pub fn count(kind: TargetKind) -> usize {
    match kind {
        TargetKind::None => 0,
        // Every drive (the default), then each drive alone.
        TargetKind::Drives => 1 + DRIVES,
        TargetKind::Channel => CHANNEL_NAMES.len(),
        TargetKind::ChainPosition => TENDONS.len(),
    }
}

const TENDONS: [Tendon; 3] = [Tendon::Upper, Tendon::Lower, Tendon::Both];

/// The grammar text of choice `i` (`None`: the default, every drive), for a chain fault at
/// `position_m`.
pub fn text(kind: TargetKind, i: usize, position_m: f64) -> Option<String> {
    match kind {
        TargetKind::None => None,
        TargetKind::Drives => i.checked_sub(1).map(|d| format!("d{d}")),
        TargetKind::Channel => CHANNEL_NAMES.get(i).map(|n| (*n).to_string()),
        TargetKind::ChainPosition => TENDONS.get(i).map(|t| format!("{}:{position_m}m", t.name())),
    }
}

/// Choice `i` of `info` parsed by the catalogue's grammar (`None`: the default).
pub fn parsed(info: &FaultInfo, i: usize, position_m: f64) -> Option<ParsedTarget> {
    // The menu builds only texts the grammar takes; a refusal would be a bug here.
    text(info.target, i, position_m).and_then(|t| parse_fault_target(info.id, info.target, &t).ok())
}

/// A chain position moved by `steps` of [`POSITION_STEP_M`], kept within the grammar's range.
pub fn moved(position_m: f64, steps: f64) -> f64 {
    (position_m + steps * POSITION_STEP_M).clamp(0.0, MAX_POSITION_M)
}

/// The label suffix of a parsed target (`:d1`, `:v_n`, `:upper:120m`; empty for the default).
pub fn suffix(info: &FaultInfo, target: Option<ParsedTarget>) -> String {
    let (drive_mask, target) = match target {
        Some(ParsedTarget::Drives(mask)) => (mask, Target::None),
        Some(ParsedTarget::Other(t)) => (ALL_DRIVES, t),
        None => (ALL_DRIVES, Target::None),
    };
    TargetSuffix { kind: info.target, drive_mask, target: &target }.to_string()
}

#[cfg(test)]
mod tests {
    use super::*;
    use bus::catalog::{CATALOGUE, FaultKind};

    #[test]
    fn every_choice_of_every_fault_parses_and_names_itself() {
        for info in CATALOGUE.iter() {
            for i in 0..count(info.target) {
                let t = parsed(info, i, START_POSITION_M);
                let want = text(info.target, i, START_POSITION_M);
                assert_eq!(t.is_some(), want.is_some(), "{} choice {i}", info.id);
                if let Some(w) = want {
                    assert_eq!(suffix(info, t), format!(":{w}"), "{} choice {i}", info.id);
                }
            }
        }
        let kw = FaultKind::ContactorWelded.info();
        assert_eq!(parsed(kw, 0, 0.0), None, "the first drive choice is every drive");
        assert_eq!(parsed(kw, 2, 0.0), Some(ParsedTarget::Drives(0b010)));
        let ts = FaultKind::SensorStuck.info();
        assert_eq!(count(ts.target), CHANNEL_NAMES.len());
        assert_eq!(suffix(ts, parsed(ts, 2, 0.0)), ":v_n");
        let cb = FaultKind::ChainBreak.info();
        assert_eq!(suffix(cb, parsed(cb, 2, 120.0)), ":both:120m");
        assert_eq!(count(FaultKind::LowerGutterDust.info().target), 0);
    }

    #[test]
    fn positions_move_in_steps_within_the_grammar() {
        assert_eq!(moved(START_POSITION_M, 2.0), START_POSITION_M + 2.0 * POSITION_STEP_M);
        assert_eq!(moved(5.0, -1.0), 0.0);
        assert_eq!(moved(MAX_POSITION_M, 1.0), MAX_POSITION_M);
    }
}
