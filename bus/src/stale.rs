//! Half-made services: what a process SIGKILLed while it creates a service leaves behind, and
//! their removal once the creator is proven dead (docs/reliability.md, bug 6).
//!
//! iceoryx2 0.10 creates a service in this order: the creator's *service tag* (an empty file in
//! its node directory, named by the service hash), then the *static config* file
//! `<root>/services/<prefix><hash>.service`, created exclusively with mode 0600 ("locked"),
//! written and switched to 0400 ("finalised"), then the service's resources and its dynamic
//! config. A creator killed between the exclusive create of the static config and its finalisation
//! leaves a locked file that nothing ever removes: iceoryx2's dead-node cleanup skips a service
//! whose static config is not finalised (it only drops the dead node's tag), and every later
//! open or create of that name fails with `HangsInCreation`. A creator killed after the
//! finalisation and before it created the dynamic config is covered by the dead-node cleanup
//! (it removes a service without dynamic config completely); one killed between creating the
//! dynamic config's segment and sizing it leaves a zero-sized segment on which iceoryx2 waits
//! forever, the dead-node cleanup included ([`dynamic`]). Before any service, the first node of
//! a domain creates iceoryx2's node counter; a kill then leaves it unfinished ([`mgmt`]).
//!
//! [`remove_half_made`] removes such a locked file of one of the instance's services, or such
//! a zero-sized segment of a finalised one (with the static config when no dead node's tag
//! leaves the rest to the dead-node cleanup), when, with an exclusive `flock` on the static
//! config held:
//! 1. the path still names the very file that was locked and it is still in the same mode (0600
//!    locked, or 0400 finalised with the zero-sized segment its unique service id names) and
//!    owned by this user;
//! 2. no node that is not dead (alive, or of unknown state) holds a service tag for that service.
//!    A live creator made its tag *before* the file and keeps it while it lives (past sizing the
//!    segment), so such a file without a live node's tag was made by a process that is gone (node liveness is
//!    iceoryx2's own monitor, a lock the kernel releases on death: no pid is guessed).
//!
//! The `flock` serialises concurrent cleaners (two nodes starting at once): the second one
//! finds the path gone or naming another file and leaves it. Nothing else ever unlinks a
//! locked static config of a dead creator, so the path cannot change between the last check and
//! the unlink; a segment is named by a system-unique service id, so no new creator reuses it.
//! Only what such a creator left half made is removed.

use crate::error::BusError;
use crate::services::{self, Config, Leaf};
use iceoryx2::node::NodeView;
use iceoryx2::prelude::*;
use iceoryx2::service::service_hash::ServiceHash;
use std::ffi::OsStr;
use std::fs::{File, Metadata};
use std::os::unix::ffi::OsStrExt;
use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};

/// Every service of an instance, in the order the node creates them.
pub const LEAVES: [Leaf; 10] = [
    Leaf::Samples,
    Leaf::Truth,
    Leaf::Status,
    Leaf::Events,
    Leaf::Control,
    Leaf::Hmi,
    Leaf::HmiRequest,
    Leaf::HmiReply,
    Leaf::Alarms,
    Leaf::Tick,
];

/// The mode of a static config that is still being created (iceoryx2-cal's `INIT_PERMISSIONS`).
const LOCKED_MODE: u32 = 0o600;

/// A locked static config that was left in place.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct HalfMade {
    /// `scraper/<instance>/<leaf>`.
    pub service: String,
    pub path: PathBuf,
    pub why: Kept,
}

/// Why a locked static config was not removed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kept {
    /// A node that is alive (or whose state cannot be told) holds its service tag: a creator at
    /// work, or one that hangs. `pid`: that node's process, when its details are readable.
    HeldByNode { pid: Option<u32> },
    /// Another cleaner holds the file's `flock` right now.
    BeingCleaned,
}

/// What [`remove_half_made`] did.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Sweep {
    /// The files removed (their creators were dead): locked static configs, unsized dynamic
    /// configs' segments and their static configs, an unfinished node counter ([`mgmt`]).
    pub removed: Vec<PathBuf>,
    /// How many services those files were of.
    pub services_removed: u64,
    /// Locked static configs left in place, and why.
    pub kept: Vec<HalfMade>,
}

impl Sweep {
    /// One line naming every half-made service left in place, for an error message.
    pub fn kept_text(&self) -> Option<String> {
        let parts: Vec<String> = self
            .kept
            .iter()
            .map(|h| match h.why {
                Kept::HeldByNode { pid } => format!(
                    "{} hangs in creation ({}), held by a live node{}",
                    h.service,
                    h.path.display(),
                    pid.map_or_else(String::new, |p| format!(" (pid {p})"))
                ),
                Kept::BeingCleaned => {
                    format!(
                        "{} hangs in creation ({}), another process is removing it",
                        h.service,
                        h.path.display()
                    )
                }
            })
            .collect();
        (!parts.is_empty()).then(|| parts.join("; "))
    }
}

fn os_path(bytes: &[u8]) -> PathBuf {
    PathBuf::from(OsStr::from_bytes(bytes))
}

/// The hash iceoryx2 names the files of `service` by.
pub fn service_hash(instance: &str, leaf: Leaf) -> Result<ServiceHash, BusError> {
    let name = services::service_name(instance, leaf)?;
    Ok(ServiceHash::new::<<ipc::Service as Service>::ServiceNameHasher>(&name, leaf.pattern()))
}

/// The static config file of a service: `<root>/<service dir>/<prefix><hash><suffix>`.
pub fn static_config_path(config: &Config, hash: &ServiceHash) -> PathBuf {
    let g = &config.global;
    let file =
        [g.prefix.as_bytes(), hash.as_str().as_bytes(), g.service.static_config_storage_suffix.as_bytes()]
            .concat();
    os_path(g.service_dir().as_bytes()).join(os_path(&file))
}

/// The service tag of `hash` in the directory of node `node_id`.
pub fn service_tag_path(config: &Config, node_id: u128, hash: &ServiceHash) -> PathBuf {
    let g = &config.global;
    let file = [g.prefix.as_bytes(), hash.as_str().as_bytes(), g.node.service_tag_suffix.as_bytes()].concat();
    os_path(g.node_dir().as_bytes()).join(node_id.to_string()).join(os_path(&file))
}

/// Removes the half-made services of `instance` whose creators are dead (see the module docs);
/// reports the ones left in place.
pub fn remove_half_made(config: &Config, instance: &str) -> Result<Sweep, BusError> {
    let mut sweep = Sweep::default();
    if let Some(path) = mgmt::mgmt_path(config)?
        && mgmt::remove_unfinished(config)?
    {
        sweep.removed.push(path);
    }
    for leaf in LEAVES {
        let hash = service_hash(instance, leaf)?;
        let path = static_config_path(config, &hash);
        let service = format!("scraper/{instance}/{}", leaf.name());
        match remove_if_orphaned(config, &hash, &path, &mut sweep.removed)? {
            None => {}
            Some(Ok(())) => sweep.services_removed += 1,
            Some(Err(why)) => sweep.kept.push(HalfMade { service, path, why }),
        }
    }
    Ok(sweep)
}

/// Runs `create` (the node's services and ports); when it fails on the bus (not a refusal such
/// as a second node or another wire version), sweeps once more, for a creator killed after the
/// sweep at start-up, and retries once when that removed something; otherwise the error names
/// the half-made services left in place.
pub fn create_after_sweep<T>(
    config: &Config,
    instance: &str,
    mut create: impl FnMut() -> Result<T, BusError>,
) -> Result<T, BusError> {
    match create() {
        Err(BusError::Iceoryx { what, detail }) => {
            let sweep = remove_half_made(config, instance)?;
            if !sweep.removed.is_empty() {
                return create();
            }
            let detail = match sweep.kept_text() {
                Some(kept) => format!("{detail}; {kept}"),
                None => detail,
            };
            Err(BusError::Iceoryx { what, detail })
        }
        r => r,
    }
}

/// The state of a static config that may be half made.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Shape {
    /// Mode 0600: never finalised.
    Locked,
    /// Mode 0400: finalised; half made when its dynamic config is unsized.
    Finalised,
}

fn shape(m: &Metadata) -> Option<Shape> {
    match m.mode() & 0o7777 {
        _ if !m.file_type().is_file() => None,
        LOCKED_MODE => Some(Shape::Locked),
        dynamic::FINALISED_MODE => Some(Shape::Finalised),
        _ => None,
    }
}

/// `None`: nothing half made there; `Some(Ok)`: removed; `Some(Err)`: kept. `removed` gets
/// every file removed.
fn remove_if_orphaned(
    config: &Config,
    hash: &ServiceHash,
    path: &Path,
    removed: &mut Vec<PathBuf>,
) -> Result<Option<Result<(), Kept>>, BusError> {
    let io = |what: &str, p: &Path, source| BusError::Io { what: format!("{what} {}", p.display()), source };
    let seen = match std::fs::symlink_metadata(path) {
        Ok(m) => match shape(&m) {
            Some(s) => s,
            None => return Ok(None),
        },
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(io("cannot inspect", path, e)),
    };
    let file = match File::open(path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(io("cannot open", path, e)),
    };
    match file.try_lock() {
        Ok(()) => {}
        Err(std::fs::TryLockError::WouldBlock) => return Ok(Some(Err(Kept::BeingCleaned))),
        Err(std::fs::TryLockError::Error(e)) => return Err(io("cannot lock", path, e)),
    }
    // The lock is on the file opened; the path must still name that file, in the same state, ours.
    let held = file.metadata().map_err(|e| io("cannot inspect", path, e))?;
    let same = |m: &Metadata| m.dev() == held.dev() && m.ino() == held.ino();
    match std::fs::symlink_metadata(path) {
        Ok(now) if same(&now) => {}
        Ok(_) => return Ok(None),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(io("cannot inspect", path, e)),
    }
    if shape(&held) != Some(seen) || !dynamic::is_ours(&held) {
        return Ok(None);
    }
    let segment = match seen {
        Shape::Locked => None,
        Shape::Finalised => match dynamic::unsized_segment(config, &file, path)? {
            Some(s) => Some(s),
            None => return Ok(None),
        },
    };
    let holders = holders(config, hash)?;
    if let Some(pid) = holders.live {
        return Ok(Some(Err(Kept::HeldByNode { pid })));
    }
    let unlink = |p: &Path, removed: &mut Vec<PathBuf>| match std::fs::remove_file(p) {
        Ok(()) => {
            removed.push(p.to_path_buf());
            Ok(true)
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(false),
        Err(e) => Err(io("cannot remove the half-made service's", p, e)),
    };
    match segment {
        None => Ok(unlink(path, removed)?.then_some(Ok(()))),
        Some(segment) => {
            if !unlink(&segment, removed)? {
                return Ok(None);
            }
            // A dead node's tag: its cleanup (the node scan, next) removes the service whole, now
            // that the segment is gone. Without one nothing would: the static config goes too.
            if !holders.dead {
                unlink(path, removed)?;
            }
            Ok(Some(Ok(())))
        }
    }
}

/// Who holds the service tag of a service.
struct Holders {
    /// A node that is not dead: `Some(pid)` (`None` inside when its details are unreadable). A
    /// tag whose existence cannot be told counts as held.
    live: Option<Option<u32>>,
    /// Some dead node.
    dead: bool,
}

fn holders(config: &Config, hash: &ServiceHash) -> Result<Holders, BusError> {
    let mut holders = Holders { live: None, dead: false };
    Node::<ipc::Service>::list(config, |state| {
        let (id, pid, alive) = match &state {
            NodeState::Dead(view) => (view.id().value(), None, false),
            NodeState::Alive(view) => {
                (view.id().value(), view.details().as_ref().map(|d| d.process_id().value() as u32), true)
            }
            NodeState::Inaccessible(id) | NodeState::Undefined(id) => (id.value(), None, true),
        };
        let tag = service_tag_path(config, id, hash);
        match std::fs::symlink_metadata(&tag) {
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => CallbackProgression::Continue,
            _ if !alive => {
                holders.dead = true;
                CallbackProgression::Continue
            }
            _ => {
                holders.live = Some(pid);
                CallbackProgression::Stop
            }
        }
    })
    .map_err(|e| BusError::iceoryx("cannot list the iceoryx2 nodes", e))?;
    Ok(holders)
}

#[path = "stale_dynamic.rs"]
pub mod dynamic;
#[path = "stale_mgmt.rs"]
pub mod mgmt;

#[cfg(test)]
#[path = "stale_tests.rs"]
mod tests;
