//! A fault detector's side of the bus: publishing [`Alarm`]s on `scraper/<instance>/alarms`, and
//! subscribing to them (the node's recorder, `scraper-hmi monitor`, `soak --detector`). Either side
//! may come first: both open the service or create it with the same capacities.

use super::{Bus, Subscription};
use crate::error::BusError;
use crate::services::{Leaf, capacity};
use crate::wire::Alarm;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;

impl Bus {
    fn alarms_service(&self) -> Result<PubSubFactory<ipc::Service, Alarm, ()>, BusError> {
        crate::service_set::pubsub(&self.node, &self.instance, Leaf::Alarms)
    }

    /// The publisher of a detector's alarms.
    pub fn alarm_publisher(&self) -> Result<AlarmSender, BusError> {
        let service = self.alarms_service()?;
        let publisher = service.publisher_builder().max_loaned_samples(2).create().map_err(|e| {
            BusError::iceoryx(format!("cannot publish on scraper/{}/alarms", self.instance), e)
        })?;
        Ok(AlarmSender { publisher, _service: service })
    }

    /// A subscription to the alarms, holding up to `buffer` unread ones (the oldest are
    /// overwritten when it falls behind).
    pub fn alarms(&self, buffer: usize) -> Result<Subscription<Alarm>, BusError> {
        let service = self.alarms_service()?;
        let sub = service
            .subscriber_builder()
            .buffer_size(buffer.clamp(1, capacity::ALARM_MAX_BUFFER))
            .create()
            .map_err(|e| {
                BusError::iceoryx(format!("cannot subscribe to scraper/{}/alarms", self.instance), e)
            })?;
        Ok(Subscription { sub, _service: service })
    }
}

/// Publishes a detector's [`Alarm`]s.
pub struct AlarmSender {
    publisher: Publisher<ipc::Service, Alarm, ()>,
    _service: PubSubFactory<ipc::Service, Alarm, ()>,
}

impl AlarmSender {
    pub fn send(&self, a: Alarm) -> Result<(), BusError> {
        self.publisher.send_copy(a).map(|_| ()).map_err(|e| BusError::iceoryx("cannot send an alarm", e))
    }
}

#[cfg(test)]
mod tests {
    use crate::client::Bus;
    use crate::services::config_with;
    use crate::wire::Alarm;

    #[test]
    fn an_alarm_goes_from_a_detector_to_a_subscriber_that_came_first() {
        let prefix = format!("scraper_alarm_test_{}_", std::process::id());
        let config = config_with(Some(&prefix), None).unwrap();
        let bus = Bus::open_unchecked_in("alarms-test", config.clone()).unwrap();
        let sub = bus.alarms(16).unwrap();
        let detector = Bus::open_unchecked_in("alarms-test", config).unwrap();
        let tx = detector.alarm_publisher().unwrap();
        for k in 0..3u64 {
            tx.send(Alarm {
                tick: k,
                alarm: u8::from(k == 2),
                fault_code: 2,
                score: k as f64,
                ..Default::default()
            })
            .unwrap();
        }
        let got: Vec<Alarm> = std::iter::from_fn(|| sub.try_recv().unwrap()).collect();
        assert_eq!(got.len(), 3);
        assert_eq!((got[2].tick, got[2].alarm, got[2].fault_code, got[2].score), (2, 1, 2, 2.0));
        assert_eq!(got[0].alarm, 0);
        drop(tx);
        drop(detector);
        drop(sub);
        drop(bus);
        crate::services::remove_node_counter(&prefix);
    }
}
