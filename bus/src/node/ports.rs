//! The node's services and ports, built once at start-up with every capacity fixed.

use crate::error::BusError;
use crate::service_set;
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

pub use super::requests::{HmiActive, reply_refused};

/// Every port the loop uses, and the services they belong to.
pub struct NodePorts {
    pub samples: Pub<Sample>,
    pub truth: Pub<Truth>,
    pub status: Pub<Status>,
    pub events: Pub<Event>,
    pub control: Subscriber<ipc::Service, ControlCommand, ()>,
    pub hmi: Server<ipc::Service, HmiRequest, (), HmiReply, ()>,
    /// Operator requests on publish-subscribe (the form that crosses hosts) and their replies.
    pub hmi_request: Subscriber<ipc::Service, RoutedHmiRequest, ()>,
    pub hmi_reply: Pub<RoutedHmiReply>,
    pub tick: Notifier<ipc::Service>,
    samples_service: PubSubFactory<ipc::Service, Sample, ()>,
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
        let samples_service: PubSubFactory<ipc::Service, Sample, ()> =
            service_set::pubsub(node, instance, Leaf::Samples)?;
        let samples = sole_publisher(&samples_service, instance, Leaf::Samples)?;
        let truth_service = service_set::pubsub::<Truth>(node, instance, Leaf::Truth)?;
        let truth = sole_publisher(&truth_service, instance, Leaf::Truth)?;
        let status_service = service_set::pubsub::<Status>(node, instance, Leaf::Status)?;
        let status = sole_publisher(&status_service, instance, Leaf::Status)?;
        let events_service = service_set::pubsub::<Event>(node, instance, Leaf::Events)?;
        let events = sole_publisher(&events_service, instance, Leaf::Events)?;
        let control_service = service_set::pubsub::<ControlCommand>(node, instance, Leaf::Control)?;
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

        let request_service = service_set::pubsub::<RoutedHmiRequest>(node, instance, Leaf::HmiRequest)?;
        let hmi_request =
            request_service.subscriber_builder().buffer_size(capacity::HMI_REQUEST_BUFFER).create().map_err(
                |e| BusError::iceoryx(format!("cannot subscribe to scraper/{instance}/hmi_request"), e),
            )?;
        let reply_service = service_set::pubsub::<RoutedHmiReply>(node, instance, Leaf::HmiReply)?;
        let hmi_reply = reply_service.publisher_builder().max_loaned_samples(2).create().map_err(|e| {
            BusError::iceoryx(format!("cannot create the publisher of scraper/{instance}/hmi_reply"), e)
        })?;

        let tick_service = service_set::tick(node, instance)?;
        let tick = tick_service.notifier_builder().create().map_err(|e| match e {
            iceoryx2::port::notifier::NotifierCreateError::ExceedsMaxSupportedNotifiers => {
                BusError::AlreadyRunning { instance: instance.to_owned(), pid: None }
            }
            e => BusError::iceoryx(format!("cannot notify on scraper/{instance}/tick"), e),
        })?;

        Ok(Self {
            samples,
            truth,
            status,
            events,
            control,
            hmi,
            hmi_request,
            hmi_reply,
            tick,
            samples_service,
        })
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
