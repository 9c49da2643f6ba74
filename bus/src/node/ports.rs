//! The node's services and ports, built once at start-up with every capacity fixed.

use crate::error::BusError;
use crate::services::{self, Leaf, capacity};
use crate::wire::*;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::server::Server;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;
use std::fmt::Debug;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

type Pub<T> = Publisher<ipc::Service, T, ()>;

/// An operator request being answered (the `hmi` server's side).
pub type HmiActive = iceoryx2::active_request::ActiveRequest<ipc::Service, HmiRequest, (), HmiReply, ()>;

/// Refuses an operator request at `tick` with reason `code` and the text `why`.
pub fn reply_refused(req: &HmiActive, tick: u64, code: u32, why: &dyn core::fmt::Display) {
    let _ = req.send_copy(crate::convert::reply(req.payload().request_id, tick, Err((code, 0.0, why))));
}

/// Every port the loop uses, and the services they belong to.
pub struct NodePorts {
    pub samples: Pub<Sample>,
    pub truth: Pub<Truth>,
    pub status: Pub<Status>,
    pub events: Pub<Event>,
    pub control: Subscriber<ipc::Service, ControlCommand, ()>,
    pub hmi: Server<ipc::Service, HmiRequest, (), HmiReply, ()>,
    pub tick: Notifier<ipc::Service>,
    samples_service: PubSubFactory<ipc::Service, Sample, ()>,
}

/// Capacities of one publish-subscribe service.
struct PubSubSpec {
    leaf: Leaf,
    publishers: usize,
    subscribers: usize,
    max_buffer: usize,
    history: usize,
}

fn pubsub<T: Debug + ZeroCopySend>(
    node: &Node<ipc::Service>,
    instance: &str,
    s: &PubSubSpec,
) -> Result<PubSubFactory<ipc::Service, T, ()>, BusError> {
    let name = services::service_name(instance, s.leaf)?;
    node.service_builder(&name)
        .publish_subscribe::<T>()
        .max_publishers(s.publishers)
        .max_subscribers(s.subscribers)
        .subscriber_max_buffer_size(s.max_buffer)
        .history_size(s.history)
        .subscriber_max_borrowed_samples(capacity::BORROWED)
        .enable_safe_overflow(true)
        .max_nodes(capacity::NODES)
        .open_or_create_with_attributes(&services::wire_attributes())
        .map_err(|e| services::open_failure(node.config(), instance, s.leaf, format!("{e:?}")))
}

/// The node's publisher of a service that has exactly one: a second node is refused here too
/// (the scan at start-up may race with one starting at the same moment).
fn sole_publisher<T: Debug + ZeroCopySend>(
    f: &PubSubFactory<ipc::Service, T, ()>,
    instance: &str,
    leaf: Leaf,
) -> Result<Pub<T>, BusError> {
    f.publisher_builder().max_loaned_samples(2).create().map_err(|e| match e {
        iceoryx2::port::publisher::PublisherCreateError::ExceedsMaxSupportedPublishers => {
            BusError::AlreadyRunning { instance: instance.to_owned(), pid: None }
        }
        e => {
            BusError::iceoryx(format!("cannot create the publisher of scraper/{instance}/{}", leaf.name()), e)
        }
    })
}

impl NodePorts {
    pub fn create(node: &Node<ipc::Service>, instance: &str) -> Result<Self, BusError> {
        let one = |leaf, subscribers, max_buffer, history| PubSubSpec {
            leaf,
            publishers: 1,
            subscribers,
            max_buffer,
            history,
        };
        let samples_service: PubSubFactory<ipc::Service, Sample, ()> = pubsub(
            node,
            instance,
            &one(Leaf::Samples, capacity::SAMPLE_SUBSCRIBERS, capacity::SAMPLE_MAX_BUFFER, 1),
        )?;
        let samples = sole_publisher(&samples_service, instance, Leaf::Samples)?;
        let truth_service = pubsub::<Truth>(
            node,
            instance,
            &one(Leaf::Truth, capacity::TRUTH_SUBSCRIBERS, capacity::TRUTH_MAX_BUFFER, 1),
        )?;
        let truth = sole_publisher(&truth_service, instance, Leaf::Truth)?;
        let status_service = pubsub::<Status>(
            node,
            instance,
            &one(Leaf::Status, capacity::STATUS_SUBSCRIBERS, capacity::STATUS_MAX_BUFFER, 1),
        )?;
        let status = sole_publisher(&status_service, instance, Leaf::Status)?;
        let events_service = pubsub::<Event>(
            node,
            instance,
            &one(Leaf::Events, capacity::EVENT_SUBSCRIBERS, capacity::EVENT_MAX_BUFFER, 0),
        )?;
        let events = sole_publisher(&events_service, instance, Leaf::Events)?;
        let control_service = pubsub::<ControlCommand>(
            node,
            instance,
            &PubSubSpec {
                leaf: Leaf::Control,
                publishers: capacity::CONTROL_PUBLISHERS,
                subscribers: capacity::CONTROL_SUBSCRIBERS,
                max_buffer: capacity::CONTROL_BUFFER,
                history: 0,
            },
        )?;
        let control =
            control_service.subscriber_builder().buffer_size(capacity::CONTROL_BUFFER).create().map_err(
                |e| BusError::iceoryx(format!("cannot subscribe to scraper/{instance}/control"), e),
            )?;

        let hmi_name = services::service_name(instance, Leaf::Hmi)?;
        let hmi_service = node
            .service_builder(&hmi_name)
            .request_response::<HmiRequest, HmiReply>()
            .max_servers(1)
            .max_clients(capacity::HMI_CLIENTS)
            .max_active_requests_per_client(capacity::HMI_ACTIVE_REQUESTS_PER_CLIENT)
            .max_response_buffer_size(2)
            .max_nodes(capacity::NODES)
            .open_or_create_with_attributes(&services::wire_attributes())
            .map_err(|e| services::open_failure(node.config(), instance, Leaf::Hmi, format!("{e:?}")))?;
        let hmi = hmi_service.server_builder().create().map_err(|e| match e {
            iceoryx2::service::port_factory::server::ServerCreateError::ExceedsMaxSupportedServers => {
                BusError::AlreadyRunning { instance: instance.to_owned(), pid: None }
            }
            e => BusError::iceoryx(format!("cannot serve scraper/{instance}/hmi"), e),
        })?;

        let tick_name = services::service_name(instance, Leaf::Tick)?;
        let tick_service = node
            .service_builder(&tick_name)
            .event()
            .max_notifiers(1)
            .max_listeners(capacity::TICK_LISTENERS)
            .max_nodes(capacity::NODES)
            .open_or_create_with_attributes(&services::wire_attributes())
            .map_err(|e| services::open_failure(node.config(), instance, Leaf::Tick, format!("{e:?}")))?;
        let tick = tick_service.notifier_builder().create().map_err(|e| match e {
            iceoryx2::port::notifier::NotifierCreateError::ExceedsMaxSupportedNotifiers => {
                BusError::AlreadyRunning { instance: instance.to_owned(), pid: None }
            }
            e => BusError::iceoryx(format!("cannot notify on scraper/{instance}/tick"), e),
        })?;

        Ok(Self { samples, truth, status, events, control, hmi, tick, samples_service })
    }

    /// Blocks (before tick 0) until `n` subscribers listen to `samples`, or `stop` is set.
    pub fn wait_for_subscribers(&self, n: usize, stop: &AtomicBool) {
        while n > 0
            && self.samples_service.dynamic_config().number_of_subscribers() < n
            && !stop.load(Ordering::Relaxed)
        {
            std::thread::sleep(Duration::from_millis(2));
        }
    }
}
