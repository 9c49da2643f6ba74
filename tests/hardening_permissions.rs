//! Who may touch a node's shared memory: the node, the HMI and controllers run as one user, and
//! iceoryx2 creates every file of a service and a node owner-only. These tests look at the files
//! a running node and its clients create (under a prefix of their own), check that another user
//! cannot attach, and that iceoryx2's `dev_permissions` feature (everything world-accessible) is
//! enabled nowhere in the workspace.

use crate::node_support;

use bus::services;
use node_support::*;
use std::os::unix::fs::{MetadataExt, PermissionsExt};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

/// The prefixes of the two tests that start nodes (they run in parallel).
const PREFIX: &str = "hperm_files_";
const PREFIX_OTHER: &str = "hperm_other_";

/// Every file and directory under `dir` (recursively) for which `pick` holds.
fn walk(dir: &Path, pick: &dyn Fn(&Path) -> bool, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).into_iter().flatten().flatten() {
        let p = e.path();
        let Ok(md) = std::fs::symlink_metadata(&p) else { continue };
        if md.is_dir() {
            walk(&p, pick, out);
        }
        if pick(&p) {
            out.push(p);
        }
    }
}

fn named_with(prefix: &str) -> impl Fn(&Path) -> bool + '_ {
    move |p: &Path| p.file_name().is_some_and(|n| n.to_string_lossy().starts_with(prefix))
}

fn mode(p: &Path) -> u32 {
    std::fs::symlink_metadata(p).unwrap().permissions().mode() & 0o7777
}

/// This process's effective user: the owner of /proc/self.
fn euid() -> u32 {
    std::fs::metadata("/proc/self").unwrap().uid()
}

#[test]
fn the_nodes_shared_memory_files_are_owner_only() {
    let instance = unique_instance("perm");
    let mut node = NodeProc::start_with_prefix(&instance, &["--rt", "off"], Some(PREFIX));
    // Clients make files too: a subscriber, an HMI client, a controller, a listener.
    let bus = node.bus();
    let samples = bus.samples(64).unwrap();
    let _status = bus.status(8).unwrap();
    let _ticks = bus.ticks().unwrap();
    let mut hmi = bus.hmi().unwrap();
    hmi.request(bus::wire::HmiRequest::ping(), PATIENCE).unwrap();
    samples.recv_timeout(PATIENCE).unwrap().expect("a sample");

    let root = Path::new("/tmp/iceoryx2");
    let mut shm = Vec::new();
    walk(Path::new("/dev/shm"), &named_with(PREFIX), &mut shm);
    let mut iox = Vec::new();
    walk(root, &named_with(PREFIX), &mut iox);
    // The per-node directories (named by node id) that hold this prefix's files.
    let mut node_dirs: Vec<PathBuf> = iox.iter().filter_map(|p| p.parent().map(Path::to_path_buf)).collect();
    node_dirs.retain(|d| d.parent().is_some_and(|pp| pp.ends_with("nodes")));
    node_dirs.sort();
    node_dirs.dedup();

    let count = |v: &[PathBuf], ext: &str| v.iter().filter(|p| p.to_string_lossy().ends_with(ext)).count();
    eprintln!(
        "{} files in /dev/shm ({} data segments, {} dynamic configs), {} under {} ({} service configs), {} node directories",
        shm.len(),
        count(&shm, ".data"),
        count(&shm, ".dynamic"),
        iox.len(),
        root.display(),
        count(&iox, ".service"),
        node_dirs.len()
    );
    // Seven services: a data segment for each publish-subscribe and request-response service,
    // a dynamic config and a static config for each.
    assert!(count(&shm, ".dynamic") >= 7 && count(&shm, ".data") >= 5, "{shm:#?}");
    assert!(count(&iox, ".service") >= 7 && node_dirs.len() >= 2, "{iox:#?}");

    let me = euid();
    let mut open_to_others = Vec::new();
    for p in shm.iter().chain(&iox) {
        let md = std::fs::symlink_metadata(p).unwrap();
        assert_eq!(md.uid(), me, "{} belongs to another user", p.display());
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        // iceoryx2's node counter (4 bytes, one per prefix) is world-writable by design
        // (`enable_global_access`): it holds no data of any service.
        if name.ends_with(".global_mgmt") {
            assert!(name.contains("_node.") && md.len() <= 64, "{}: {} bytes", p.display(), md.len());
            continue;
        }
        if md.is_file() && mode(p) & 0o077 != 0 {
            open_to_others.push(format!("{} {:o}", p.display(), mode(p)));
        }
    }
    assert!(open_to_others.is_empty(), "group- or world-accessible: {open_to_others:#?}");
    // Directories: iceoryx2 gives its group read and search (0750), never the world.
    for d in node_dirs.iter().chain([&root.join("nodes"), &root.join("services")]) {
        assert_eq!(mode(d) & 0o007, 0, "{} is {:o}", d.display(), mode(d));
        assert_eq!(mode(d) & 0o020, 0, "{} is group-writable: {:o}", d.display(), mode(d));
    }
    drop((samples, hmi));
    node.interrupt();
    assert!(node.finish().status.success());
}

/// Run as another user (root only: `setpriv` to `nobody`), the HMI cannot attach to the node.
#[test]
fn another_user_cannot_attach_to_the_node() {
    if euid() != 0 || !Path::new("/usr/bin/setpriv").exists() {
        eprintln!("skipped: needs root and setpriv to act as another user");
        return;
    }
    let hmi = workspace_bin("scraper-hmi");
    // The binary must be reachable by `nobody`.
    let reachable = hmi.ancestors().skip(1).all(|d| mode(d) & 0o001 != 0) && mode(&hmi) & 0o001 != 0;
    if !reachable {
        eprintln!("skipped: {} is not reachable by other users", hmi.display());
        return;
    }
    let instance = unique_instance("perm-other");
    let mut node = NodeProc::start_with_prefix(&instance, &["--rt", "off"], Some(PREFIX_OTHER));
    let bus = node.bus();
    let o = Command::new("/usr/bin/setpriv")
        .args(["--reuid=65534", "--regid=65534", "--clear-groups", "--"])
        .arg(&hmi)
        .args(["--instance", &instance, "--timeout", "2s", "status"])
        .env(services::PREFIX_ENV, PREFIX_OTHER)
        .current_dir("/")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    eprintln!("as nobody: exit {:?}: {err}", o.status.code());
    assert!(!o.status.success(), "another user attached: {}", String::from_utf8_lossy(&o.stdout));
    assert!(!err.contains("panicked"), "{err}");
    // The node is undisturbed.
    assert!(node.running());
    let mut hmi_client = bus.hmi().unwrap();
    hmi_client.request(bus::wire::HmiRequest::ping(), Duration::from_secs(10)).unwrap();
    node.interrupt();
    assert!(node.finish().status.success());
}

/// `dev_permissions` would make every iceoryx2 resource readable and writable by every user: it
/// must not be enabled by any manifest of the workspace (features are additive: one is enough).
#[test]
fn the_dev_permissions_feature_is_never_enabled() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let ws: toml::Table = std::fs::read_to_string(root.join("Cargo.toml")).unwrap().parse().unwrap();
    let members: Vec<String> = ws["workspace"]["members"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m.as_str().unwrap().to_owned())
        .collect();
    let iox = &ws["workspace"]["dependencies"]["iceoryx2"];
    assert_eq!(iox["default-features"].as_bool(), Some(false), "{iox}");
    let features: Vec<&str> =
        iox["features"].as_array().unwrap().iter().map(|f| f.as_str().unwrap()).collect();
    assert!(!features.contains(&"dev_permissions"), "{features:?}");
    for m in std::iter::once(".".to_owned()).chain(members) {
        let path = root.join(&m).join("Cargo.toml");
        let text = std::fs::read_to_string(&path).unwrap();
        // In a feature list, a dependency's `features = [...]` or a `[features]` entry
        // (`iceoryx2/dev_permissions`): any mention at all is refused.
        assert!(!text.contains("dev_permissions"), "{} mentions dev_permissions", path.display());
    }
}
