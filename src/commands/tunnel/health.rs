//! When a tunnel gives its Zenoh session up for a fresh one.
//!
//! A Zenoh session that lost its peer and found it again carries state from before, and under
//! load such a session has been seen to stop carrying queries and their replies in both
//! directions for minutes, although the peers were connected: the peers' offers then never got
//! their descriptors, and the services never crossed again (the same class as zenoh's issues
//! 1876 and 2581, which the session did not recover from). A fresh session is what start-up
//! does, which always works, so a tunnel opens one:
//! - when it had a peer and now has none: the link is lost, and the peers will meet again as
//!   new ones;
//! - when a peer's offer has waited for its descriptor longer than [`STALL_LIMIT`], far longer
//!   than a query takes (one round trip) and longer than zenoh's 10 s query timeout.

use std::time::Duration;

/// The longest a peer's offer may wait for its descriptor before the session is given up.
pub const STALL_LIMIT: Duration = Duration::from_secs(15);

/// What the tunnel has seen of its session so far.
#[derive(Debug, Default)]
pub struct Health {
    had_peer: bool,
}

/// What to do with the session.
#[derive(Debug, PartialEq)]
pub enum Verdict {
    Keep,
    /// Open a fresh session, for this reason.
    Reopen(String),
}

impl Health {
    /// Looks at the session: `peers` connected now, and the longest a peer's offer has been
    /// waiting for its descriptor.
    pub fn look(&mut self, peers: usize, longest_pending: Option<Duration>) -> Verdict {
        if peers > 0 {
            self.had_peer = true;
        } else if self.had_peer {
            return Verdict::Reopen("the link to every peer was lost".into());
        }
        match longest_pending {
            Some(waited) if waited > STALL_LIMIT => Verdict::Reopen(format!(
                "a peer's offer has waited {} s for its descriptor",
                waited.as_secs()
            )),
            _ => Verdict::Keep,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_session_that_never_had_a_peer_is_kept() {
        let mut h = Health::default();
        for _ in 0..3 {
            assert_eq!(h.look(0, None), Verdict::Keep);
        }
    }

    #[test]
    fn losing_every_peer_reopens_and_losing_one_of_two_does_not() {
        let mut h = Health::default();
        assert_eq!(h.look(2, None), Verdict::Keep);
        assert_eq!(h.look(1, None), Verdict::Keep);
        let Verdict::Reopen(why) = h.look(0, None) else { panic!("kept a session with no peer left") };
        assert!(why.contains("lost"), "{why}");
    }

    #[test]
    fn an_offer_waiting_past_the_limit_reopens_and_a_slow_one_does_not() {
        let mut h = Health::default();
        assert_eq!(h.look(1, Some(Duration::from_secs(2))), Verdict::Keep);
        assert_eq!(h.look(1, Some(STALL_LIMIT)), Verdict::Keep);
        let Verdict::Reopen(why) = h.look(1, Some(STALL_LIMIT + Duration::from_secs(1))) else {
            panic!("kept a session whose offer waits for ever")
        };
        assert!(why.contains("16 s"), "{why}");
    }
}
