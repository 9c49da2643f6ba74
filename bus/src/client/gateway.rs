//! A gateway's side of the bus: publishing its counters on `scraper/<instance>/gateway`, and
//! subscribing to them (`scraper-hmi status`).

use super::{Bus, Subscription};
use crate::error::BusError;
use crate::services::Leaf;
use crate::wire::GatewayStatus;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;

impl Bus {
    /// The publisher of a gateway's counters on `scraper/<instance>/gateway` (history 1),
    /// creating the service when it does not exist yet. One gateway per instance publishes.
    pub fn gateway_publisher(&self) -> Result<GatewaySender, BusError> {
        // The settings a tunnel holds it with too (`crate::service_set`).
        let service = crate::service_set::pubsub::<GatewayStatus>(&self.node, &self.instance, Leaf::Gateway)?;
        let publisher = service.publisher_builder().max_loaned_samples(2).create().map_err(|e| {
            BusError::iceoryx(format!("cannot publish on scraper/{}/gateway", self.instance), e)
        })?;
        Ok(GatewaySender { publisher, _service: service })
    }

    /// A subscription to the gateway's counters; `Ok(None)` when no gateway has created the
    /// service on this instance.
    pub fn gateway_status(&self) -> Result<Option<Subscription<GatewayStatus>>, BusError> {
        match self.subscribe(Leaf::Gateway, 4, 4) {
            Ok(s) => Ok(Some(s)),
            Err(BusError::NoNode { .. }) => Ok(None),
            Err(e) => Err(e),
        }
    }
}

/// Publishes a gateway's [`GatewayStatus`].
pub struct GatewaySender {
    publisher: Publisher<ipc::Service, GatewayStatus, ()>,
    _service: PubSubFactory<ipc::Service, GatewayStatus, ()>,
}

impl GatewaySender {
    pub fn send(&self, s: GatewayStatus) -> Result<(), BusError> {
        self.publisher
            .send_copy(s)
            .map(|_| ())
            .map_err(|e| BusError::iceoryx("cannot send the gateway status", e))
    }
}
