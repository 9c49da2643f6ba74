//! Pins the tunnels of one instance to one wire version: each announces its version on the
//! Zenoh session (a liveliness token `scraper/tunnel/<instance>/<version>/<peer id>`) and
//! watches the others'; a peer of another version is refused with the one-line message a
//! client of another version gets.

use anyhow::{Result, anyhow};
use std::sync::{Arc, Mutex};
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::Subscriber;
use zenoh::{Session, Wait};

/// The first peer seen with another version: its id and version.
type Seen = Arc<Mutex<Option<(String, String)>>>;

/// This tunnel's announcement, and what it saw of the others'.
pub struct VersionPin {
    _token: LivelinessToken,
    _watch: Subscriber<()>,
    other: Seen,
    instance: String,
    ours: u32,
}

impl VersionPin {
    /// Announces `ours` for `instance` and starts watching the peers' announcements.
    pub fn announce(session: &Session, instance: &str, ours: u32) -> Result<Self> {
        let key = format!("scraper/tunnel/{instance}/{ours}/{}", session.zid());
        let token = session
            .liveliness()
            .declare_token(key.as_str())
            .wait()
            .map_err(|e| anyhow!("cannot announce the wire version on zenoh: {e}"))?;
        let other: Seen = Arc::default();
        let seen = other.clone();
        let own = session.zid().to_string();
        let watch = session
            .liveliness()
            .declare_subscriber(format!("scraper/tunnel/{instance}/*/*"))
            .history(true)
            .callback(move |sample| {
                let key = sample.key_expr().as_str();
                let mut parts = key.rsplit('/');
                let (Some(peer), Some(version)) = (parts.next(), parts.next()) else { return };
                if peer != own && version != ours.to_string() {
                    let mut seen = seen.lock().unwrap_or_else(|p| p.into_inner());
                    seen.get_or_insert_with(|| (peer.to_owned(), version.to_owned()));
                }
            })
            .wait()
            .map_err(|e| anyhow!("cannot watch the peers' wire versions on zenoh: {e}"))?;
        Ok(Self { _token: token, _watch: watch, other, instance: instance.to_owned(), ours })
    }

    /// The refusal of the first peer of another version, if any.
    pub fn check(&self) -> Result<()> {
        match &*self.other.lock().unwrap_or_else(|p| p.into_inner()) {
            None => Ok(()),
            Some((peer, theirs)) => Err(bus::BusError::VersionMismatch {
                service: format!("the tunnel peer {peer} of scraper/{}", self.instance),
                theirs: theirs.clone(),
                ours: self.ours,
            }
            .into()),
        }
    }
}
