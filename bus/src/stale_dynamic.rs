//! Unsized dynamic configs: what a creator SIGKILLed between creating a service's dynamic-config
//! shared memory and sizing it leaves behind (docs/reliability.md, bug 6).
//!
//! After finalising the static config (mode 0400), iceoryx2 0.10 creates the dynamic config, a
//! POSIX shared-memory segment `<prefix><type hash>_<unique service id><dynamic suffix>` (in
//! `/dev/shm`),
//! with `shm_open` in mode 0200 and only then `ftruncate`s it to its size. A kill in between
//! leaves a zero-sized segment, and iceoryx2's open of a dynamic config waits for a zero-sized
//! segment to grow without a timeout: its dead-node cleanup and every later open of the name
//! hang. [`unsized_segment`] finds such a segment from the static config (the file the caller
//! holds the `flock` of, see [`crate::stale`]); [`crate::stale`] removes it under the same proof
//! of death as a locked static config.

use crate::error::BusError;
use crate::services::Config;
use iceoryx2::prelude::*;
use iceoryx2::service::static_config::StaticConfig;
use std::fs::File;
use std::io::Read;
use std::os::unix::ffi::OsStrExt;
use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};

/// Where Linux keeps the POSIX shared-memory objects iceoryx2 names.
pub const SHM_DIR: &str = "/dev/shm";

/// The mode of a finalised static config (iceoryx2-cal's `FINAL_PERMISSIONS`).
pub const FINALISED_MODE: u32 = 0o400;

/// The largest static config read (iceoryx2's are about 1 KiB).
const MAX_STATIC_CONFIG_BYTES: u64 = 64 * 1024;

/// The length of the type hash in a dynamic-config segment's name: iceoryx2-cal's SHA-1 of the
/// Rust type name of the dynamic config, in hex (`dynamic_storage_configuration.rs`).
const TYPE_HASH_LEN: usize = 40;

/// Whether `file` is the name of the dynamic-config segment of the service with
/// `unique_service_id` (the 128-bit value iceoryx2's `UniqueServiceId` prints in hex):
/// `<prefix><type hash>_<id in decimal><suffix>`, as iceoryx2's `dynamic_config_name` and
/// `path_for_with_type` compose it. The type hash (of a type private to iceoryx2) is matched as
/// exactly 40 hex digits; the rest must match byte for byte.
pub fn is_dynamic_config_name(config: &Config, unique_service_id: u128, file: &[u8]) -> bool {
    let g = &config.global;
    let tail =
        [b"_", unique_service_id.to_string().as_bytes(), g.service.dynamic_config_storage_suffix.as_bytes()]
            .concat();
    file.strip_prefix(g.prefix.as_bytes())
        .and_then(|rest| rest.strip_suffix(&tail[..]))
        .is_some_and(|hash| hash.len() == TYPE_HASH_LEN && hash.iter().all(u8::is_ascii_hexdigit))
}

/// The dynamic-config segment of the service with `unique_service_id`, when it exists.
pub fn dynamic_config_path(config: &Config, unique_service_id: u128) -> Result<Option<PathBuf>, BusError> {
    let io = |source| BusError::Io { what: format!("cannot list {SHM_DIR}"), source };
    for entry in std::fs::read_dir(SHM_DIR).map_err(io)? {
        let entry = entry.map_err(io)?;
        if is_dynamic_config_name(config, unique_service_id, entry.file_name().as_bytes()) {
            return Ok(Some(entry.path()));
        }
    }
    Ok(None)
}

/// The unique service id a static config's text names (`None`: not a static config iceoryx2
/// 0.10 wrote, e.g. another version's).
pub fn unique_service_id(static_config: &[u8]) -> Option<u128> {
    let text = std::str::from_utf8(static_config).ok()?;
    let parsed: StaticConfig = toml::from_str(text).ok()?;
    u128::from_str_radix(&parsed.unique_service_id().to_string(), 16).ok()
}

/// The dynamic-config segment of the finalised static config open in `file`, when that segment
/// exists and is zero-sized (its creator never sized it). `None` for any other state: sized
/// (iceoryx2 opens it, or times out on it), missing (iceoryx2's dead-node cleanup removes such
/// a service whole), or a file that is no static config of this iceoryx2 version.
pub fn unsized_segment(config: &Config, file: &File, path: &Path) -> Result<Option<PathBuf>, BusError> {
    let mut bytes = Vec::new();
    file.take(MAX_STATIC_CONFIG_BYTES)
        .read_to_end(&mut bytes)
        .map_err(|e| BusError::Io { what: format!("cannot read {}", path.display()), source: e })?;
    let Some(id) = unique_service_id(&bytes) else { return Ok(None) };
    let Some(segment) = dynamic_config_path(config, id)? else { return Ok(None) };
    match std::fs::symlink_metadata(&segment) {
        Ok(m) if m.file_type().is_file() && m.size() == 0 && is_ours(&m) => Ok(Some(segment)),
        Ok(_) => Ok(None),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(BusError::Io { what: format!("cannot inspect {}", segment.display()), source: e }),
    }
}

/// Owned by this user.
pub fn is_ours(m: &std::fs::Metadata) -> bool {
    // SAFETY: geteuid has no preconditions and cannot fail.
    m.uid() == unsafe { libc::geteuid() }
}
