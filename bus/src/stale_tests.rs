//! Unit tests of [`super`]: each under its own iceoryx2 root directory and prefix, with the
//! half-made state built exactly as a creator killed mid-creation leaves it (a locked static
//! config, and, for a creator still at work, its service tag).

use super::*;
use std::fs::{DirBuilder, OpenOptions};
use std::os::unix::fs::{DirBuilderExt, OpenOptionsExt};
use std::time::Duration;

/// An iceoryx2 root of the test's own, removed at the end.
struct Root {
    dir: PathBuf,
    prefix: String,
    config: Config,
}

impl Root {
    fn new(tag: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("scraper-stale-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let prefix = format!("scraper_test_stale_{tag}_{}_", std::process::id());
        let mut config = services::config_with(Some(&prefix), Some(dir.to_str().unwrap())).unwrap();
        // HangsInCreation within 50 ms instead of 1 s.
        config.global.creation_timeout = Duration::from_millis(50);
        Self { dir, prefix, config }
    }

    /// What a creator killed after its exclusive create of the static config leaves.
    fn locked_static_config(&self, instance: &str, leaf: Leaf) -> PathBuf {
        let path = static_config_path(&self.config, &service_hash(instance, leaf).unwrap());
        DirBuilder::new().recursive(true).mode(0o750).create(path.parent().unwrap()).unwrap();
        OpenOptions::new().write(true).create_new(true).mode(0o600).open(&path).unwrap();
        path
    }

    fn node(&self) -> Node<ipc::Service> {
        NodeBuilder::new().config(&self.config).create::<ipc::Service>().unwrap()
    }
}

impl Drop for Root {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
        // The shared memory under the test's prefix (the node counter stays otherwise).
        for e in std::fs::read_dir(dynamic::SHM_DIR).into_iter().flatten().flatten() {
            if e.file_name().as_bytes().starts_with(self.prefix.as_bytes()) {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}

fn samples_name(instance: &str) -> ServiceName {
    services::service_name(instance, Leaf::Samples).unwrap()
}

#[test]
fn a_locked_static_config_without_a_live_creator_is_removed_and_the_name_is_usable_again() {
    let root = Root::new("dead");
    let path = root.locked_static_config("rig", Leaf::Samples);
    let node = root.node();
    // What every later node met: the name hangs in creation.
    let e = node
        .service_builder(&samples_name("rig"))
        .publish_subscribe::<u64>()
        .open_or_create()
        .expect_err("a locked static config blocks the name");
    assert!(format!("{e:?}").contains("HangsInCreation"), "{e:?}");

    let sweep = remove_half_made(&root.config, "rig").unwrap();
    assert_eq!(sweep.removed, vec![path.clone()]);
    assert!(sweep.kept.is_empty(), "{sweep:?}");
    assert!(!path.exists());
    let _service = node
        .service_builder(&samples_name("rig"))
        .publish_subscribe::<u64>()
        .open_or_create()
        .expect("the name is usable again");
    // Nothing more to remove.
    assert_eq!(remove_half_made(&root.config, "rig").unwrap(), Sweep::default());
}

#[test]
fn a_locked_static_config_whose_creator_lives_is_kept_and_named() {
    let root = Root::new("live");
    let path = root.locked_static_config("rig", Leaf::Hmi);
    // A creator at work: alive, with the service tag it made before the static config.
    let creator = root.node();
    let hash = service_hash("rig", Leaf::Hmi).unwrap();
    let tag = service_tag_path(&root.config, creator.id().value(), &hash);
    OpenOptions::new().write(true).create_new(true).mode(0o600).open(&tag).unwrap();

    let sweep = remove_half_made(&root.config, "rig").unwrap();
    assert!(sweep.removed.is_empty(), "{sweep:?}");
    let pid = std::process::id();
    assert_eq!(
        sweep.kept,
        vec![HalfMade {
            service: "scraper/rig/hmi".into(),
            path: path.clone(),
            why: Kept::HeldByNode { pid: Some(pid) }
        }]
    );
    assert!(path.exists());
    let text = sweep.kept_text().unwrap();
    assert!(text.contains("scraper/rig/hmi") && text.contains(&format!("pid {pid}")), "{text}");
    assert!(text.contains(path.to_str().unwrap()), "{text}");

    // Once the creator is gone (here: its tag; a dead node's tag does not count either), the
    // file goes.
    std::fs::remove_file(&tag).unwrap();
    assert_eq!(remove_half_made(&root.config, "rig").unwrap().removed, vec![path]);
}

#[test]
fn a_finalised_service_is_untouched_and_the_paths_are_iceoryx2s() {
    let root = Root::new("final");
    let node = root.node();
    let _service =
        node.service_builder(&samples_name("rig")).publish_subscribe::<u64>().open_or_create().unwrap();
    let hash = service_hash("rig", Leaf::Samples).unwrap();
    let path = static_config_path(&root.config, &hash);
    assert!(path.exists(), "iceoryx2 keeps the static config at {}", path.display());
    assert!(service_tag_path(&root.config, node.id().value(), &hash).exists(), "the creator's tag");

    assert_eq!(remove_half_made(&root.config, "rig").unwrap(), Sweep::default());
    assert!(path.exists());
    node.service_builder(&samples_name("rig")).publish_subscribe::<u64>().open().expect("still opens");
}

#[test]
fn a_file_another_cleaner_holds_is_left_to_it() {
    let root = Root::new("busy");
    let path = root.locked_static_config("rig", Leaf::Tick);
    let other = File::open(&path).unwrap();
    other.lock().unwrap();
    let sweep = remove_half_made(&root.config, "rig").unwrap();
    assert!(sweep.removed.is_empty());
    assert_eq!(sweep.kept.len(), 1);
    assert_eq!(sweep.kept[0].why, Kept::BeingCleaned);
    assert!(path.exists());
    drop(other);
    assert_eq!(remove_half_made(&root.config, "rig").unwrap().removed, vec![path]);
}

#[test]
fn only_a_locked_regular_file_of_the_instance_is_touched() {
    let root = Root::new("other");
    // Another instance's half-made service is not this instance's business.
    let theirs = root.locked_static_config("another", Leaf::Samples);
    // A file of the right name in another mode is no half-made static config.
    let odd = root.locked_static_config("rig", Leaf::Status);
    std::fs::set_permissions(&odd, std::os::unix::fs::PermissionsExt::from_mode(0o644)).unwrap();
    assert_eq!(remove_half_made(&root.config, "rig").unwrap(), Sweep::default());
    assert!(theirs.exists() && odd.exists());
}

/// Runs `f` on a thread and fails the test if it does not return within 20 s: what these tests
/// guard against is a hang.
fn within_20_s<T: Send + 'static>(f: impl FnOnce() -> T + Send + 'static) -> T {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(f());
    });
    rx.recv_timeout(Duration::from_secs(20)).expect("hung (or panicked: see its output above)")
}

/// A service made and closed again: its static config's bytes and its dynamic config's path,
/// which the test checks against the segment iceoryx2 really creates.
fn made_and_closed(root: &Root, leaf: Leaf) -> (Vec<u8>, PathBuf) {
    let node = root.node();
    let name = services::service_name("rig", leaf).unwrap();
    let service = node.service_builder(&name).publish_subscribe::<u64>().open_or_create().unwrap();
    let path = static_config_path(&root.config, &service_hash("rig", leaf).unwrap());
    let bytes = std::fs::read(&path).unwrap();
    let id = dynamic::unique_service_id(&bytes).expect("iceoryx2's static config names its id");
    let segment = dynamic::dynamic_config_path(&root.config, id).unwrap().expect("found in /dev/shm");
    let meta = std::fs::metadata(&segment).unwrap();
    assert!(meta.len() > 0, "a live service's dynamic config is sized");
    drop(service);
    drop(node);
    assert!(!segment.exists() && !path.exists(), "the last user removes the service");
    (bytes, segment)
}

#[test]
fn the_dynamic_config_path_is_the_segment_iceoryx2_creates() {
    let root = Root::new("dynpath");
    let (bytes, segment) = made_and_closed(&root, Leaf::Status);
    let parsed: iceoryx2::service::static_config::StaticConfig =
        toml::from_str(std::str::from_utf8(&bytes).unwrap()).unwrap();
    // iceoryx2's own name for the segment, with the prefix, type hash and suffix around it.
    let id = parsed.unique_service_id();
    let name = iceoryx2::testing::dynamic_config_name(id);
    let file = segment.file_name().unwrap().as_bytes();
    let g = &root.config.global;
    let tail = [b"_", name.as_bytes(), g.service.dynamic_config_storage_suffix.as_bytes()].concat();
    assert!(file.starts_with(g.prefix.as_bytes()) && file.ends_with(&tail), "{}", segment.display());
    let value = u128::from_str_radix(&id.to_string(), 16).unwrap();
    assert!(dynamic::is_dynamic_config_name(&root.config, value, file));
    // Another id, another prefix, a middle part that is no type hash: not that segment.
    assert!(!dynamic::is_dynamic_config_name(&root.config, value + 1, file));
    let other = services::config_with(Some("scraper_test_stale_other_"), None).unwrap();
    assert!(!dynamic::is_dynamic_config_name(&other, value, file));
    let short = [g.prefix.as_bytes(), b"abc", &tail].concat();
    assert!(!dynamic::is_dynamic_config_name(&root.config, value, &short));
    assert_eq!(dynamic::unique_service_id(b"not = 'a static config'"), None);
}

#[test]
fn an_unsized_dynamic_config_of_a_dead_creator_is_removed_without_hanging() {
    let root = Root::new("unsized");
    let (bytes, segment) = made_and_closed(&root, Leaf::Control);
    // What a creator killed between `shm_open` and `ftruncate` of the dynamic config leaves: the
    // finalised static config (0400) and a zero-sized segment in mode 0200.
    let path = static_config_path(&root.config, &service_hash("rig", Leaf::Control).unwrap());
    OpenOptions::new().write(true).create_new(true).mode(0o400).open(&path).unwrap();
    std::fs::write(&path, &bytes).unwrap();
    OpenOptions::new().write(true).create_new(true).mode(0o200).open(&segment).unwrap();
    std::fs::set_permissions(&segment, std::os::unix::fs::PermissionsExt::from_mode(0o200)).unwrap();
    std::fs::set_permissions(&path, std::os::unix::fs::PermissionsExt::from_mode(0o400)).unwrap();
    assert_eq!(std::fs::metadata(&segment).unwrap().len(), 0);

    // A creator still at work (alive, its tag made) is left alone.
    let creator = root.node();
    let hash = service_hash("rig", Leaf::Control).unwrap();
    let tag = service_tag_path(&root.config, creator.id().value(), &hash);
    OpenOptions::new().write(true).create_new(true).mode(0o600).open(&tag).unwrap();
    let config = root.config.clone();
    let sweep = within_20_s(move || remove_half_made(&config, "rig").unwrap());
    assert!(sweep.removed.is_empty(), "{sweep:?}");
    assert_eq!(sweep.kept.len(), 1, "{sweep:?}");
    assert_eq!(sweep.kept[0].why, Kept::HeldByNode { pid: Some(std::process::id()) });
    assert!(segment.exists() && path.exists());

    // Once it is gone, both go (no dead node's tag is left to iceoryx2's cleanup), and the name
    // can be created and opened again instead of hanging.
    std::fs::remove_file(&tag).unwrap();
    drop(creator);
    let config = root.config.clone();
    let sweep = within_20_s(move || remove_half_made(&config, "rig").unwrap());
    assert_eq!(sweep.removed, vec![segment.clone(), path.clone()]);
    assert_eq!(sweep.services_removed, 1);
    assert!(!segment.exists() && !path.exists());
    let config = root.config.clone();
    within_20_s(move || {
        let node = NodeBuilder::new().config(&config).create::<ipc::Service>().unwrap();
        let name = services::service_name("rig", Leaf::Control).unwrap();
        let _made = node.service_builder(&name).publish_subscribe::<u64>().open_or_create().unwrap();
        node.service_builder(&name).publish_subscribe::<u64>().open().expect("opens");
    });
}

#[test]
fn an_unfinished_node_counter_is_removed_once_the_creation_timeout_passed() {
    let root = Root::new("mgmt");
    drop(root.node());
    let path = mgmt::mgmt_path(&root.config).unwrap().expect("the first node made the counter");
    assert!(mgmt::is_mgmt_name(&root.config, path.file_name().unwrap().as_bytes()));
    // A finished one (mode 0666, sized) is iceoryx2's: untouched.
    assert!(!mgmt::remove_unfinished(&root.config).unwrap());
    assert!(path.exists());
    // What a first node killed between `shm_open` and `ftruncate` leaves: zero-sized, mode 0200.
    std::fs::remove_file(&path).unwrap();
    OpenOptions::new().write(true).create_new(true).mode(0o200).open(&path).unwrap();
    std::fs::set_permissions(&path, std::os::unix::fs::PermissionsExt::from_mode(0o200)).unwrap();
    let config = root.config.clone();
    let sweep = within_20_s(move || remove_half_made(&config, "rig").unwrap());
    assert_eq!(sweep.removed, vec![path.clone()]);
    let config = root.config.clone();
    within_20_s(move || drop(NodeBuilder::new().config(&config).create::<ipc::Service>().unwrap()));
    assert!(std::fs::metadata(&path).unwrap().len() > 0, "a new counter");
    let other = services::config_with(Some("scraper_test_stale_other_"), None).unwrap();
    assert!(!mgmt::is_mgmt_name(&other, path.file_name().unwrap().as_bytes()));
}
