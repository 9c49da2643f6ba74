//! The settings every publish-subscribe and event service of an instance is created with, in
//! one place: the node builds its ports on them, and `scraper-sim tunnel` holds the same
//! services on a host without the node, so that a service mirrored from another host has the
//! node's capacities and its `wire-version` attribute (a tunnel would otherwise create it with
//! iceoryx2's defaults and no attribute, and every client there would be refused).

use crate::error::BusError;
use crate::services::{self, Leaf, capacity};
use crate::wire::{
    Alarm, ControlCommand, Event, GatewayStatus, RoutedHmiReply, RoutedHmiRequest, Sample, Status, Truth,
};
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::event::PortFactory as EventFactory;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;
use std::fmt::Debug;

/// Publishers of a service the node alone publishes on: the node, and a tunnel that mirrors it
/// to another host (a second node is refused by the `hmi` server's limit of one).
pub const NODE_PUBLISHERS: usize = 2;
/// Notifiers of `tick`: the node, and a tunnel.
pub const TICK_NOTIFIERS: usize = 2;

/// Capacities of one publish-subscribe service.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PubSubSpec {
    pub publishers: usize,
    pub subscribers: usize,
    pub max_buffer: usize,
    pub history: usize,
}

/// Publishers of the gateway's counters: the gateway, and a tunnel.
pub const GATEWAY_PUBLISHERS: usize = 2;

/// The capacities of a publish-subscribe leaf; `None` for the other patterns.
pub fn spec(leaf: Leaf) -> Option<PubSubSpec> {
    let node = |subscribers, max_buffer, history| PubSubSpec {
        publishers: NODE_PUBLISHERS,
        subscribers,
        max_buffer,
        history,
    };
    match leaf {
        Leaf::Samples => Some(node(capacity::SAMPLE_SUBSCRIBERS, capacity::SAMPLE_MAX_BUFFER, 1)),
        Leaf::Truth => Some(node(capacity::TRUTH_SUBSCRIBERS, capacity::TRUTH_MAX_BUFFER, 1)),
        Leaf::Status => Some(node(capacity::STATUS_SUBSCRIBERS, capacity::STATUS_MAX_BUFFER, 1)),
        Leaf::Events => Some(node(capacity::EVENT_SUBSCRIBERS, capacity::EVENT_MAX_BUFFER, 0)),
        Leaf::Control => Some(PubSubSpec {
            publishers: capacity::CONTROL_PUBLISHERS,
            subscribers: capacity::CONTROL_SUBSCRIBERS,
            max_buffer: capacity::CONTROL_BUFFER,
            history: 0,
        }),
        Leaf::HmiRequest => Some(PubSubSpec {
            publishers: capacity::HMI_REQUEST_PUBLISHERS,
            subscribers: capacity::HMI_REQUEST_SUBSCRIBERS,
            max_buffer: capacity::HMI_REQUEST_BUFFER,
            history: 0,
        }),
        Leaf::HmiReply => Some(PubSubSpec {
            publishers: capacity::HMI_REPLY_PUBLISHERS,
            subscribers: capacity::HMI_REPLY_SUBSCRIBERS,
            max_buffer: capacity::HMI_REPLY_BUFFER,
            history: 0,
        }),
        Leaf::Alarms => Some(PubSubSpec {
            publishers: capacity::ALARM_PUBLISHERS,
            subscribers: capacity::ALARM_SUBSCRIBERS,
            max_buffer: capacity::ALARM_MAX_BUFFER,
            history: 0,
        }),
        Leaf::Gateway => Some(PubSubSpec {
            publishers: GATEWAY_PUBLISHERS,
            subscribers: capacity::GATEWAY_SUBSCRIBERS,
            max_buffer: 4,
            history: 1,
        }),
        Leaf::Hmi | Leaf::Tick => None,
    }
}

/// Opens (or creates) the publish-subscribe leaf with its [`spec`] and the wire attributes.
pub fn pubsub<T: Debug + ZeroCopySend>(
    node: &Node<ipc::Service>,
    instance: &str,
    leaf: Leaf,
) -> Result<PubSubFactory<ipc::Service, T, ()>, BusError> {
    let s = spec(leaf).expect("a publish-subscribe leaf of the instance");
    let name = services::service_name(instance, leaf)?;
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
        .map_err(|e| services::open_failure(node.config(), instance, leaf, format!("{e:?}")))
}

/// Opens (or creates) the `tick` event service with the wire attributes.
pub fn tick(node: &Node<ipc::Service>, instance: &str) -> Result<EventFactory<ipc::Service>, BusError> {
    let name = services::service_name(instance, Leaf::Tick)?;
    node.service_builder(&name)
        .event()
        .max_notifiers(TICK_NOTIFIERS)
        .max_listeners(capacity::TICK_LISTENERS)
        .max_nodes(capacity::NODES)
        .open_or_create_with_attributes(&services::wire_attributes())
        .map_err(|e| services::open_failure(node.config(), instance, Leaf::Tick, format!("{e:?}")))
}

/// Every publish-subscribe and event service of an instance, held without ports.
pub struct ServiceSet {
    _samples: PubSubFactory<ipc::Service, Sample, ()>,
    _truth: PubSubFactory<ipc::Service, Truth, ()>,
    _status: PubSubFactory<ipc::Service, Status, ()>,
    _events: PubSubFactory<ipc::Service, Event, ()>,
    _control: PubSubFactory<ipc::Service, ControlCommand, ()>,
    _hmi_request: PubSubFactory<ipc::Service, RoutedHmiRequest, ()>,
    _hmi_reply: PubSubFactory<ipc::Service, RoutedHmiReply, ()>,
    _alarms: PubSubFactory<ipc::Service, Alarm, ()>,
    _gateway: PubSubFactory<ipc::Service, GatewayStatus, ()>,
    tick: EventFactory<ipc::Service>,
}

impl ServiceSet {
    /// Opens or creates them all under `node` (a wire-version mismatch is refused as the node
    /// and the clients refuse it).
    pub fn hold(node: &Node<ipc::Service>, instance: &str) -> Result<Self, BusError> {
        Ok(Self {
            _samples: pubsub(node, instance, Leaf::Samples)?,
            _truth: pubsub(node, instance, Leaf::Truth)?,
            _status: pubsub(node, instance, Leaf::Status)?,
            _events: pubsub(node, instance, Leaf::Events)?,
            _control: pubsub(node, instance, Leaf::Control)?,
            _hmi_request: pubsub(node, instance, Leaf::HmiRequest)?,
            _hmi_reply: pubsub(node, instance, Leaf::HmiReply)?,
            _alarms: pubsub(node, instance, Leaf::Alarms)?,
            _gateway: pubsub(node, instance, Leaf::Gateway)?,
            tick: tick(node, instance)?,
        })
    }

    /// The `tick` service (a tunnel listens on it to forward samples as they are published).
    pub fn tick(&self) -> &EventFactory<ipc::Service> {
        &self.tick
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_node_service_leaves_a_slot_for_a_tunnel() {
        for leaf in [Leaf::Samples, Leaf::Truth, Leaf::Status, Leaf::Events] {
            assert_eq!(spec(leaf).unwrap().publishers, 2, "{leaf:?}");
        }
        assert!(spec(Leaf::Control).unwrap().publishers >= 2);
        assert!(spec(Leaf::Hmi).is_none() && spec(Leaf::Tick).is_none());
    }

    #[test]
    fn a_held_set_is_opened_by_clients_with_the_wire_attribute() {
        let prefix = format!("scraper_test_set_{}_", std::process::id());
        let config = services::config_with(Some(&prefix), None).unwrap();
        let node = NodeBuilder::new().config(&config).create::<ipc::Service>().unwrap();
        let _set = ServiceSet::hold(&node, "held").unwrap();
        let bus = crate::client::Bus::open_unchecked_in("held", config).unwrap();
        assert!(bus.samples(8192).is_ok() && bus.controller().is_ok() && bus.ticks().is_ok());
        assert!(bus.gateway_status().unwrap().is_some() && bus.gateway_publisher().is_ok());
        drop(bus);
        drop(_set);
        drop(node);
        services::remove_node_counter(&prefix);
    }
}
