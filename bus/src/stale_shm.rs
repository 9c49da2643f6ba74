//! Empty shared-memory segments left by a process killed while it created one
//! (docs/reliability.md, bug 6).
//!
//! iceoryx2 0.10 creates a shared-memory segment (`/dev/shm/<prefix>…`) in three steps:
//! `shm_open(O_CREAT | O_EXCL)` with write-only permissions, `ftruncate` to its size, then its
//! initialisation and the switch to readable permissions. A process SIGKILLed between the first
//! two steps leaves a segment of 0 bytes, and every later open of it waits for it to grow, for
//! ever: iceoryx2's open loop has a timeout for every unfinished state but this one. The node
//! process-wide unique-id segment (`…global_mgmt`) is opened by every node a process creates, so
//! one such segment hangs every later node and client under that prefix.
//!
//! [`remove_abandoned`] removes such a segment when, with an exclusive `flock` on it held:
//! 1. the path still names the very file that was opened, still empty, still unreadable and owned
//!    by this user;
//! 2. no process on this machine has it open. Its creator holds it open from `shm_open` until it
//!    is sized (a 0-byte segment cannot be mapped), so a segment nobody holds was abandoned.
//!
//! The `flock` serialises concurrent cleaners: a cleaner unlinks only a file it holds the lock
//! of, so it can never remove a new segment that another process created under the same name
//! after a first cleaner removed the old one.

use crate::services::Config;
use crate::stale::dynamic::{SHM_DIR, is_ours};
use iceoryx2::prelude::SemanticString;
use std::fs::{self, OpenOptions};
use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};

/// Removes the abandoned empty segments of `config` (those named with its global prefix);
/// returns the paths removed. Call it before iceoryx2 opens anything: before a node is created.
pub fn remove_abandoned(config: &Config) -> Vec<PathBuf> {
    remove_abandoned_prefixed(config.global.prefix.as_bytes())
}

fn remove_abandoned_prefixed(prefix: &[u8]) -> Vec<PathBuf> {
    let Ok(entries) = fs::read_dir(SHM_DIR) else { return Vec::new() };
    let candidates: Vec<PathBuf> = entries
        .flatten()
        .filter(|e| e.file_name().as_encoded_bytes().starts_with(prefix))
        .filter(|e| e.metadata().is_ok_and(|m| is_unfinished(&m)))
        .map(|e| e.path())
        .collect();
    candidates.into_iter().filter(|p| remove_if_abandoned(p)).collect()
}

/// Empty, not readable by its owner (iceoryx2 makes it readable once initialised), ours.
fn is_unfinished(m: &fs::Metadata) -> bool {
    m.file_type().is_file() && m.len() == 0 && m.mode() & 0o400 == 0 && is_ours(m)
}

fn remove_if_abandoned(path: &Path) -> bool {
    // Write access is what the segment's owner has while it is unfinished.
    let Ok(file) = OpenOptions::new().write(true).open(path) else { return false };
    if file.try_lock().is_err() {
        return false;
    }
    let (Ok(held), Ok(now)) = (file.metadata(), fs::symlink_metadata(path)) else { return false };
    let same = held.ino() == now.ino() && held.dev() == now.dev();
    if !same || !is_unfinished(&held) || open_elsewhere(path) {
        return false;
    }
    fs::remove_file(path).is_ok()
    // The lock goes with `file`.
}

/// Whether a process other than this one has `path` open (every /proc/<pid>/fd it can read).
fn open_elsewhere(path: &Path) -> bool {
    let me = std::process::id().to_string();
    let Ok(procs) = fs::read_dir("/proc") else { return true };
    for p in procs.flatten() {
        let name = p.file_name();
        let Some(pid) = name.to_str().filter(|n| n.bytes().all(|b| b.is_ascii_digit())) else { continue };
        if pid == me {
            continue;
        }
        let Ok(fds) = fs::read_dir(p.path().join("fd")) else { continue };
        if fds.flatten().any(|fd| fs::read_link(fd.path()).is_ok_and(|t| t == path)) {
            return true;
        }
    }
    false
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::fs::File;
    use std::os::unix::fs::PermissionsExt;

    fn segment(name: &str, mode: u32, bytes: &[u8]) -> PathBuf {
        let path = Path::new(SHM_DIR).join(name);
        fs::write(&path, bytes).unwrap();
        fs::set_permissions(&path, fs::Permissions::from_mode(mode)).unwrap();
        path
    }

    fn prefix(tag: &str) -> String {
        format!("stale_shm_{tag}_{}_", std::process::id())
    }

    #[test]
    fn an_empty_unreadable_segment_nobody_holds_is_removed() {
        let p = prefix("gone");
        let path = segment(&format!("{p}x.global_mgmt"), 0o200, b"");
        assert_eq!(remove_abandoned_prefixed(p.as_bytes()), vec![path.clone()]);
        assert!(!path.exists());
    }

    #[test]
    fn a_segment_held_open_by_another_process_is_kept() {
        let p = prefix("held");
        let path = segment(&format!("{p}x.dynamic"), 0o200, b"");
        // A live creator between shm_open and ftruncate: another process holding it open.
        let mut holder = std::process::Command::new("sh")
            .arg("-c")
            .arg(format!("exec 3>>{} ; exec sleep 30", path.display()))
            .spawn()
            .unwrap();
        let t0 = std::time::Instant::now();
        while !open_elsewhere(&path) {
            assert!(t0.elapsed() < std::time::Duration::from_secs(10), "the holder never opened it");
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        assert!(remove_abandoned_prefixed(p.as_bytes()).is_empty());
        assert!(path.exists());
        holder.kill().unwrap();
        holder.wait().unwrap();
        assert_eq!(remove_abandoned_prefixed(p.as_bytes()), vec![path.clone()]);
    }

    #[test]
    fn finished_or_other_segments_are_left_alone() {
        let p = prefix("kept");
        let sized = segment(&format!("{p}sized"), 0o200, b"12345678");
        let readable = segment(&format!("{p}readable"), 0o600, b"");
        let other = segment(&format!("other_{p}x"), 0o200, b"");
        assert!(remove_abandoned_prefixed(p.as_bytes()).is_empty());
        for f in [&sized, &readable, &other] {
            assert!(f.exists());
            fs::remove_file(f).unwrap();
        }
    }

    /// The hang itself: iceoryx2's unique-id segment left empty by a killed creator. Without
    /// the sweep, creating a client's node waits for ever; with it, the node is made.
    #[test]
    fn a_client_starts_over_an_empty_unique_id_segment() {
        let p = prefix("mgmt");
        let config = crate::services::config_with(Some(&p), None).unwrap();
        // Let iceoryx2 make the segment, then cut it back to what a killed creator leaves.
        drop(crate::client::Bus::open_unchecked_in("stale-shm-mgmt", config.clone()).unwrap());
        let made: Vec<PathBuf> = fs::read_dir(SHM_DIR)
            .unwrap()
            .flatten()
            .filter(|e| e.file_name().to_string_lossy().starts_with(&p))
            .map(|e| e.path())
            .collect();
        let mgmt =
            made.iter().find(|f| f.to_string_lossy().ends_with("global_mgmt")).expect("iceoryx2's segment");
        File::create(mgmt).unwrap();
        fs::set_permissions(mgmt, fs::Permissions::from_mode(0o200)).unwrap();
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let _ = tx.send(crate::client::Bus::open_unchecked_in("stale-shm-mgmt", config).is_ok());
        });
        let opened = rx.recv_timeout(std::time::Duration::from_secs(20));
        for f in fs::read_dir(SHM_DIR).unwrap().flatten() {
            if f.file_name().to_string_lossy().starts_with(&p) {
                let _ = fs::remove_file(f.path());
            }
        }
        assert_eq!(opened, Ok(true), "the client's node hung on (or failed over) the empty segment");
    }
}
