//! Contactor feedback faults (docs/model.md §13, "Contactor faults"), per drive: a welded
//! contactor (KW) stays closed once closed, whatever its coil is told; one failed open (KO) never
//! closes. Both leave the command as it was: only the contacts, and so the conduction and the
//! PLC-visible feedback (`Outputs::contactor_closed`), disagree with it. The breaker and the
//! e-stop chain upstream still cut the supply.

use crate::fault::{FaultKind, FaultTable};
use crate::plant::DRIVES;

/// Whether each drive's contacts are closed at `t_ns`, given what the coils are told
/// (`commanded`) and whether the contacts were closed just before (`was_closed`).
pub fn contacts(
    faults: &FaultTable,
    t_ns: u64,
    commanded: [bool; DRIVES],
    was_closed: [bool; DRIVES],
) -> [bool; DRIVES] {
    let acting =
        |kind, d| faults.get(kind).is_some_and(|f| f.activation.is_active(t_ns) && f.acts_on_drive(d));
    std::array::from_fn(|d| {
        if acting(FaultKind::ContactorWelded, d) && was_closed[d] {
            true
        } else if acting(FaultKind::ContactorFailedOpen, d) {
            false
        } else {
            commanded[d]
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fault::FaultSpec;

    #[test]
    fn welded_holds_closed_and_failed_open_never_closes_on_their_drives_only() {
        let mut t = FaultTable::default();
        let mut w = FaultSpec::new(FaultKind::ContactorWelded, 100);
        w.drive_mask = 0b001;
        t.insert(w);
        let mut o = FaultSpec::new(FaultKind::ContactorFailedOpen, 100);
        o.drive_mask = 0b010;
        t.insert(o);
        let healthy = contacts(&t, 0, [false, true, true], [true, false, true]);
        assert_eq!(healthy, [false, true, true], "before the onset the commands rule");
        assert_eq!(contacts(&t, 200, [false, true, false], [true, false, true]), [true, false, false]);
        // A welded contactor that was open stays open until it is first closed.
        assert_eq!(contacts(&t, 200, [false; 3], [false; 3]), [false; 3]);
    }
}
