//! Who may drive the outputs, and when the node's watchdog is fed: the rules every gateway
//! shares (Modbus today, OPC UA later).
//!
//! - Any number of peers may read. The first peer that writes owns the outputs until it
//!   disconnects or its heartbeat has not changed for [`Authority::release_after_ns`]; writes
//!   from the others are refused ([`Refused::Busy`]).
//! - The watchdog is fed only while the owner's heartbeat moves: the gateway sends the node a
//!   command when an output changes and each time the heartbeat changes, never on its own.
//! - E-stop is not an output: it is taken from any peer, owner or not.
//!
//! Time is passed in (ns on any monotonic clock), so that the rules are tested without sleeping.

/// A peer, as numbered by the protocol server (connection number, from 1).
pub type PeerId = u64;

/// Why a write was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refused {
    /// Another peer owns the outputs.
    Busy { owner: PeerId },
}

/// What a heartbeat write means for the node.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Beat {
    /// The value changed: send a command (feeds the watchdog).
    Moved,
    /// The same value again: send nothing.
    Same,
}

/// The ownership and heartbeat state.
#[derive(Debug, Clone)]
pub struct Authority {
    owner: Option<PeerId>,
    heartbeat: Option<u64>,
    /// When the owner took over or its heartbeat last changed, ns.
    last_move_ns: u64,
    /// An owner whose heartbeat stands still this long loses the outputs, ns.
    pub release_after_ns: u64,
}

/// Default of [`Authority::release_after_ns`]: 1 s.
pub const RELEASE_AFTER_NS: u64 = 1_000_000_000;

impl Authority {
    pub fn new(release_after_ns: u64) -> Self {
        Self { owner: None, heartbeat: None, last_move_ns: 0, release_after_ns }
    }

    /// The owner at `now_ns` (an owner whose heartbeat stopped is released here).
    pub fn owner(&mut self, now_ns: u64) -> Option<PeerId> {
        if self.owner.is_some() && now_ns.saturating_sub(self.last_move_ns) >= self.release_after_ns {
            self.owner = None;
            self.heartbeat = None;
        }
        self.owner
    }

    /// Checks (and on success takes) the right to write for `peer`.
    pub fn claim(&mut self, peer: PeerId, now_ns: u64) -> Result<(), Refused> {
        match self.owner(now_ns) {
            Some(o) if o != peer => Err(Refused::Busy { owner: o }),
            Some(_) => Ok(()),
            None => {
                self.owner = Some(peer);
                self.heartbeat = None;
                self.last_move_ns = now_ns;
                Ok(())
            }
        }
    }

    /// A heartbeat write by `peer` (claims the outputs like any write).
    pub fn heartbeat(&mut self, peer: PeerId, value: u64, now_ns: u64) -> Result<Beat, Refused> {
        self.claim(peer, now_ns)?;
        if self.heartbeat == Some(value) {
            return Ok(Beat::Same);
        }
        let first = self.heartbeat.is_none();
        self.heartbeat = Some(value);
        self.last_move_ns = now_ns;
        // The first value written is a reference, not yet a move.
        Ok(if first { Beat::Same } else { Beat::Moved })
    }

    /// Whether the owner's heartbeat moved within `window_ns` before `now_ns`.
    pub fn feeding(&mut self, now_ns: u64, window_ns: u64) -> bool {
        self.owner(now_ns).is_some()
            && self.heartbeat.is_some()
            && now_ns.saturating_sub(self.last_move_ns) < window_ns
    }

    /// `peer` has gone: it no longer owns anything.
    pub fn disconnect(&mut self, peer: PeerId) {
        if self.owner == Some(peer) {
            self.owner = None;
            self.heartbeat = None;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    const MS: u64 = 1_000_000;

    #[test]
    fn the_first_writer_owns_until_it_disconnects() {
        let mut a = Authority::new(RELEASE_AFTER_NS);
        assert_eq!(a.claim(1, 0), Ok(()));
        assert_eq!(a.claim(2, MS), Err(Refused::Busy { owner: 1 }));
        assert_eq!(a.heartbeat(2, 5, MS), Err(Refused::Busy { owner: 1 }));
        a.disconnect(2);
        assert_eq!(a.owner(MS), Some(1));
        a.disconnect(1);
        assert_eq!(a.claim(2, 2 * MS), Ok(()));
    }

    #[test]
    fn a_heartbeat_that_stops_releases_the_outputs_and_stops_the_feed() {
        let mut a = Authority::new(RELEASE_AFTER_NS);
        assert_eq!(a.heartbeat(1, 0, 0), Ok(Beat::Same));
        assert_eq!(a.heartbeat(1, 1, 10 * MS), Ok(Beat::Moved));
        assert_eq!(a.heartbeat(1, 1, 20 * MS), Ok(Beat::Same));
        assert!(a.feeding(20 * MS, 100 * MS));
        assert!(!a.feeding(110 * MS, 100 * MS), "frozen for the window: no feed");
        assert_eq!(a.owner(10 * MS + RELEASE_AFTER_NS - 1), Some(1));
        assert_eq!(a.owner(10 * MS + RELEASE_AFTER_NS), None, "released after the release time");
        assert_eq!(a.claim(2, 2 * RELEASE_AFTER_NS), Ok(()));
    }

    #[test]
    fn an_owner_that_never_beats_is_released_too() {
        let mut a = Authority::new(RELEASE_AFTER_NS);
        a.claim(3, 5 * MS).unwrap();
        assert!(!a.feeding(6 * MS, 100 * MS));
        assert_eq!(a.owner(5 * MS + RELEASE_AFTER_NS), None);
    }
}
