//! The unfinished global management segment: what a process SIGKILLed while it creates
//! iceoryx2's node counter leaves behind (docs/reliability.md, bug 6).
//!
//! The first node of an iceoryx2 domain (a prefix) creates the segment
//! `/dev/shm/<prefix><type hash>_node.<iceoryx2 version><global mgmt suffix>` that numbers the
//! node ids: `shm_open` in mode 0200, `ftruncate`, initialise, then the final mode 0666. A kill
//! in between leaves it zero-sized (every later open waits forever) or in mode 0200 (every later
//! node fails with `UnableToGenerateUniqueNodeId` after iceoryx2's creation timeout), for the
//! whole domain, forever. No node exists yet at that point of a start-up, so there is no node
//! liveness to prove the creator dead by; [`remove_unfinished`] goes by iceoryx2's own rule
//! instead: a segment still unfinished once the creation timeout has passed since its last
//! change is given up (iceoryx2's open gives up on it then too). The creator needs microseconds
//! for these steps. Should a live one have been stopped in between, removing the name costs it
//! nothing: it keeps its mapping, and node ids stay unique without the shared counter (they hold
//! the pid and the creation time).

use crate::error::BusError;
use crate::services::Config;
use crate::stale::dynamic::{SHM_DIR, is_ours};
use iceoryx2::prelude::*;
use std::fs::{File, Metadata, OpenOptions};
use std::os::unix::ffi::OsStrExt;
use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime};

/// The length of the type hash in the segment's name (iceoryx2-cal's SHA-1, hex).
const TYPE_HASH_LEN: usize = 40;

/// Whether `file` is the name of the global management segment of `config`'s domain (the type
/// hash and the iceoryx2 version are matched by form, the rest byte for byte).
pub fn is_mgmt_name(config: &Config, file: &[u8]) -> bool {
    let g = &config.global;
    let Some(rest) = file.strip_prefix(g.prefix.as_bytes()) else { return false };
    let Some(rest) = rest.strip_suffix(g.node.global_mgmt_suffix.as_bytes()) else { return false };
    let Some((hash, version)) = rest.split_at_checked(TYPE_HASH_LEN) else { return false };
    let Some(version) = version.strip_prefix(b"_node.") else { return false };
    let parts: Vec<&[u8]> = version.split(|&b| b == b'_').collect();
    hash.iter().all(u8::is_ascii_hexdigit)
        && parts.len() == 3
        && parts.iter().all(|p| !p.is_empty() && p.iter().all(u8::is_ascii_digit))
}

/// The domain's global management segment, when it exists.
pub fn mgmt_path(config: &Config) -> Result<Option<PathBuf>, BusError> {
    let io = |source| BusError::Io { what: format!("cannot list {SHM_DIR}"), source };
    for entry in std::fs::read_dir(SHM_DIR).map_err(io)? {
        let entry = entry.map_err(io)?;
        if is_mgmt_name(config, entry.file_name().as_bytes()) {
            return Ok(Some(entry.path()));
        }
    }
    Ok(None)
}

/// Zero-sized, or not yet readable by its owner (iceoryx2's mark of an unfinished segment).
fn is_unfinished(m: &Metadata) -> bool {
    m.file_type().is_file() && is_ours(m) && (m.size() == 0 || m.mode() & 0o400 == 0)
}

/// Time since the last change of `m` (its `ctime`: mode and size changes count).
fn age(m: &Metadata) -> Duration {
    let changed = SystemTime::UNIX_EPOCH + Duration::new(m.ctime().max(0) as u64, m.ctime_nsec() as u32);
    SystemTime::now().duration_since(changed).unwrap_or(Duration::ZERO)
}

/// Removes the domain's global management segment when it is unfinished and has not changed
/// for the creation timeout (waiting out the rest of that timeout for a young one). `true`:
/// removed. Concurrent cleaners are serialised by an exclusive `flock` on the segment, under
/// which the path must still name the file locked, in the same state.
pub fn remove_unfinished(config: &Config) -> Result<bool, BusError> {
    let Some(path) = mgmt_path(config)? else { return Ok(false) };
    let io = |what: &str, p: &Path, source| BusError::Io { what: format!("{what} {}", p.display()), source };
    let timeout = config.global.creation_timeout;
    for _ in 0..2 {
        let seen = match std::fs::symlink_metadata(&path) {
            Ok(m) if is_unfinished(&m) => m,
            Ok(_) => return Ok(false),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(false),
            Err(e) => return Err(io("cannot inspect", &path, e)),
        };
        let young = timeout.saturating_sub(age(&seen));
        if !young.is_zero() {
            std::thread::sleep(young);
            continue;
        }
        let file: File = match OpenOptions::new().write(true).open(&path) {
            Ok(f) => f,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(false),
            Err(e) => return Err(io("cannot open", &path, e)),
        };
        match file.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => return Ok(false),
            Err(std::fs::TryLockError::Error(e)) => return Err(io("cannot lock", &path, e)),
        }
        let held = file.metadata().map_err(|e| io("cannot inspect", &path, e))?;
        let same = match std::fs::symlink_metadata(&path) {
            Ok(now) => now.dev() == held.dev() && now.ino() == held.ino(),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => false,
            Err(e) => return Err(io("cannot inspect", &path, e)),
        };
        if !same || !is_unfinished(&held) || age(&held) < timeout {
            return Ok(false);
        }
        return match std::fs::remove_file(&path) {
            Ok(()) => Ok(true),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(false),
            Err(e) => Err(io("cannot remove the unfinished", &path, e)),
        };
    }
    Ok(false)
}
