//! Service names under `scraper/<instance>/`, their capacities (fixed at creation, the same for
//! the node that creates and the clients that open), the `wire-version` attribute, and the
//! iceoryx2 configuration (isolated per test by instance name or `SCRAPER_IOX_PREFIX`).

use crate::error::BusError;
use crate::wire::WIRE_VERSION;
pub use iceoryx2::config::Config;
use iceoryx2::node::NodeView;
use iceoryx2::prelude::*;
use iceoryx2::service::attribute::{AttributeKey, AttributeValue};

/// The instance used when none is given.
pub const DEFAULT_INSTANCE: &str = "default";
/// Service attribute that carries [`WIRE_VERSION`].
pub const WIRE_VERSION_KEY: &str = "wire-version";
/// Environment variable: a file-name prefix for every iceoryx2 resource (default `iox2_`), so
/// that test runs or CI jobs never see each other's services.
pub const PREFIX_ENV: &str = "SCRAPER_IOX_PREFIX";
/// Environment variable: the directory iceoryx2 keeps its node and service files in.
pub const ROOT_ENV: &str = "SCRAPER_IOX_ROOT";

/// Longest instance name.
pub const MAX_INSTANCE_LEN: usize = 64;

/// Capacities of the services (set explicitly, never iceoryx2's defaults).
pub mod capacity {
    /// Subscribers of `samples` (controllers, HMI, recorders, tests).
    pub const SAMPLE_SUBSCRIBERS: usize = 16;
    /// Deepest buffer a `samples` subscriber may ask for (a recorder that must see every tick).
    pub const SAMPLE_MAX_BUFFER: usize = 8192;
    pub const TRUTH_SUBSCRIBERS: usize = 8;
    pub const TRUTH_MAX_BUFFER: usize = 2048;
    pub const STATUS_SUBSCRIBERS: usize = 16;
    pub const STATUS_MAX_BUFFER: usize = 2048;
    pub const EVENT_SUBSCRIBERS: usize = 16;
    pub const EVENT_MAX_BUFFER: usize = 1024;
    /// Controllers (one drives at a time; a second may stand by) plus tools.
    pub const CONTROL_PUBLISHERS: usize = 8;
    /// The node and a recorder or two.
    pub const CONTROL_SUBSCRIBERS: usize = 4;
    /// Commands waiting for the node (it drains them every tick).
    pub const CONTROL_BUFFER: usize = 256;
    pub const HMI_CLIENTS: usize = 16;
    pub const HMI_ACTIVE_REQUESTS_PER_CLIENT: usize = 4;
    /// Publishers of `hmi_request`: the HMI clients, plus a link tunnel or two.
    pub const HMI_REQUEST_PUBLISHERS: usize = HMI_CLIENTS + 4;
    /// Subscribers of `hmi_request`: the node and a link tunnel or two.
    pub const HMI_REQUEST_SUBSCRIBERS: usize = 4;
    /// Requests waiting for the node on `hmi_request` (it takes them every tick, and every
    /// millisecond while idle): as many as the request-response path lets be outstanding.
    pub const HMI_REQUEST_BUFFER: usize = HMI_CLIENTS * HMI_ACTIVE_REQUESTS_PER_CLIENT;
    /// Publishers of `hmi_reply`: the node and a link tunnel or two.
    pub const HMI_REPLY_PUBLISHERS: usize = 4;
    /// Subscribers of `hmi_reply`: the HMI clients, plus a link tunnel or two.
    pub const HMI_REPLY_SUBSCRIBERS: usize = HMI_CLIENTS + 4;
    /// Replies a client may miss taking before the oldest is overwritten: every client sees
    /// every client's replies.
    pub const HMI_REPLY_BUFFER: usize = HMI_CLIENTS * HMI_ACTIVE_REQUESTS_PER_CLIENT;
    pub const TICK_LISTENERS: usize = 32;
    /// Nodes that may open one service.
    pub const NODES: usize = 64;
    /// Subscribers of a gateway's counters (HMIs, tests).
    pub const GATEWAY_SUBSCRIBERS: usize = 16;
    /// Samples a subscriber may hold at once.
    pub const BORROWED: usize = 4;
    /// Detectors publishing on `alarms` (one per instance is usual; a second may stand by).
    pub const ALARM_PUBLISHERS: usize = 4;
    /// The node's recorder, HMIs, `soak --detector`, tests.
    pub const ALARM_SUBSCRIBERS: usize = 16;
    /// Deepest `alarms` buffer (a recorder that must see every tick).
    pub const ALARM_MAX_BUFFER: usize = 8192;
}

/// One of the services of an instance.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Leaf {
    Samples,
    Truth,
    Status,
    Control,
    Hmi,
    Events,
    Tick,
    /// A protocol gateway's counters ([`crate::wire::GatewayStatus`]).
    Gateway,
    /// Operator requests on publish-subscribe ([`crate::wire::RoutedHmiRequest`]), the form
    /// that crosses hosts.
    HmiRequest,
    /// The node's replies to them ([`crate::wire::RoutedHmiReply`]).
    HmiReply,
    /// A fault detector's verdicts ([`crate::wire::Alarm`]).
    Alarms,
}

impl Leaf {
    pub fn name(self) -> &'static str {
        match self {
            Self::Samples => "samples",
            Self::Truth => "truth",
            Self::Status => "status",
            Self::Control => "control",
            Self::Hmi => "hmi",
            Self::Events => "events",
            Self::Tick => "tick",
            Self::Gateway => "gateway",
            Self::HmiRequest => "hmi_request",
            Self::HmiReply => "hmi_reply",
            Self::Alarms => "alarms",
        }
    }

    pub fn pattern(self) -> MessagingPattern {
        match self {
            Self::Hmi => MessagingPattern::RequestResponse,
            Self::Tick => MessagingPattern::Event,
            _ => MessagingPattern::PublishSubscribe,
        }
    }
}

/// Checks an instance name: 1 to 64 of `A-Z a-z 0-9 - _ .`.
pub fn validate_instance(instance: &str) -> Result<(), BusError> {
    let ok = !instance.is_empty()
        && instance.len() <= MAX_INSTANCE_LEN
        && instance.bytes().all(|b| b.is_ascii_alphanumeric() || b"-_.".contains(&b));
    if ok {
        Ok(())
    } else {
        Err(BusError::InvalidInstance {
            instance: instance.to_owned(),
            reason: "use 1 to 64 letters, digits, `-`, `_` or `.`",
        })
    }
}

/// `scraper/<instance>/<leaf>`.
pub fn service_name(instance: &str, leaf: Leaf) -> Result<ServiceName, BusError> {
    validate_instance(instance)?;
    let s = format!("scraper/{instance}/{}", leaf.name());
    ServiceName::new(&s).map_err(|e| BusError::iceoryx(format!("service name `{s}`"), e))
}

/// The node's iceoryx2 node name; one live node per instance.
pub fn node_name(instance: &str) -> String {
    format!("scraper-node-{instance}")
}

/// The iceoryx2 configuration: defaults (no config file is looked up, so iceoryx2 prints no
/// warning about a missing one), with the prefix and root from [`PREFIX_ENV`] and [`ROOT_ENV`].
pub fn config() -> Result<Config, BusError> {
    let prefix = std::env::var(PREFIX_ENV).ok().filter(|p| !p.is_empty());
    let root = std::env::var(ROOT_ENV).ok().filter(|r| !r.is_empty());
    config_with(prefix.as_deref(), root.as_deref())
}

/// The iceoryx2 configuration with an explicit file-name prefix and root directory (`None` =
/// iceoryx2's default), e.g. for a test that isolates itself from every other.
pub fn config_with(prefix: Option<&str>, root: Option<&str>) -> Result<Config, BusError> {
    let mut c = Config::default();
    if let Some(p) = prefix {
        c.global.prefix = FileName::new(p.as_bytes())
            .map_err(|e| BusError::iceoryx(format!("`{p}` is no valid file-name prefix"), e))?;
    }
    if let Some(r) = root {
        let path =
            Path::new(r.as_bytes()).map_err(|e| BusError::iceoryx(format!("`{r}` is no valid path"), e))?;
        c.global.set_root_path(&path);
    }
    Ok(c)
}

fn key() -> AttributeKey {
    AttributeKey::new(WIRE_VERSION_KEY.as_bytes()).expect("a valid attribute key")
}

fn version_value() -> AttributeValue {
    AttributeValue::new(WIRE_VERSION.to_string().as_bytes()).expect("a valid attribute value")
}

/// The attributes every service is created with and every client requires.
pub fn wire_attributes() -> AttributeVerifier {
    AttributeVerifier::new().require(&key(), &version_value()).expect("one attribute fits")
}

/// The `wire-version` of an existing service, if it exists and has one.
pub fn existing_wire_version(config: &Config, instance: &str, leaf: Leaf) -> Option<String> {
    let name = service_name(instance, leaf).ok()?;
    let details = ipc::Service::details(&name, config, leaf.pattern()).ok()??;
    let key = key();
    let attrs = details.static_details.attributes();
    attrs.iter().find(|a| *a.key() == key).map(|a| a.value().to_string())
}

/// Explains an open failure: a different wire version when the service has one, else `other`.
pub fn open_failure(config: &Config, instance: &str, leaf: Leaf, other: String) -> BusError {
    match existing_wire_version(config, instance, leaf) {
        Some(v) if v != WIRE_VERSION.to_string() => BusError::VersionMismatch {
            service: format!("scraper/{instance}/{}", leaf.name()),
            theirs: v,
            ours: WIRE_VERSION,
        },
        _ => BusError::Iceoryx {
            what: format!("cannot open scraper/{instance}/{}", leaf.name()),
            detail: other,
        },
    }
}

/// Looks for a live node serving `instance`; cleans the stale resources of dead nodes.
/// Returns the pid of a live one, and how many dead ones were cleaned.
pub fn scan_nodes(config: &iceoryx2::config::Config, instance: &str) -> Result<(Option<u32>, u64), BusError> {
    let name = node_name(instance);
    let mut alive = None;
    let mut cleaned = 0;
    Node::<ipc::Service>::list(config, |state| {
        match state {
            NodeState::Alive(view) => {
                if let Some(d) = view.details()
                    && d.name().as_str() == name
                {
                    alive = Some(d.process_id().value() as u32);
                }
            }
            NodeState::Dead(view) => {
                if view.try_remove_stale_resources().is_ok() {
                    cleaned += 1;
                }
            }
            NodeState::Inaccessible(_) | NodeState::Undefined(_) => {}
        }
        CallbackProgression::Continue
    })
    .map_err(|e| BusError::iceoryx("cannot list the iceoryx2 nodes", e))?;
    Ok((alive, cleaned))
}

/// Removes the `…global_mgmt` segment (iceoryx2's node counter) of `prefix` from /dev/shm. It
/// outlives every node of the prefix, so this is for a prefix no process will use again: a
/// test's own, once its processes have ended.
pub fn remove_node_counter(prefix: &str) {
    for e in std::fs::read_dir("/dev/shm").into_iter().flatten().flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if name.starts_with(prefix) && name.ends_with(".global_mgmt") {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::client::Bus;

    #[test]
    fn instance_names_are_checked() {
        assert!(validate_instance("default").is_ok());
        assert!(validate_instance("rig-2_a.b").is_ok());
        for bad in ["", "a/b", "a b", &"x".repeat(65)] {
            assert!(validate_instance(bad).is_err(), "{bad:?}");
        }
        assert_eq!(service_name("rig", Leaf::Samples).unwrap().as_str(), "scraper/rig/samples");
    }

    #[test]
    fn a_client_of_another_wire_version_is_told_both_versions() {
        // Under its own prefix, a service made by a "node" of wire version 0.
        let config = config_with(Some("scraper_test_wv_"), None).unwrap();
        let node = NodeBuilder::new().config(&config).create::<ipc::Service>().unwrap();
        let old = AttributeVerifier::new().require(&key(), &AttributeValue::new(b"0").unwrap()).unwrap();
        let _service = node
            .service_builder(&service_name("old", Leaf::Samples).unwrap())
            .publish_subscribe::<crate::wire::Sample>()
            .open_or_create_with_attributes(&old)
            .unwrap();
        let bus = Bus::open_unchecked_in("old", config).unwrap();
        let e = bus.samples(8).err().expect("refused");
        assert!(
            matches!(&e, BusError::VersionMismatch { theirs, ours: WIRE_VERSION, .. } if theirs == "0"),
            "{e}"
        );
        assert!(
            e.to_string().contains(&format!("speaks wire version 0, this program version {WIRE_VERSION}")),
            "{e}"
        );
    }
}
