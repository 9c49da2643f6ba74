//! The node's subscription to `scraper/<instance>/alarms`, made only when it records: each tick
//! the recording stage drains what a detector published into the recording's preallocated
//! channel (`Record::Alarm`, no allocation); after the loop, [`AlarmIntake::settle`] waits a
//! little for the detector's verdict on the last tick before the end record is written.

use crate::error::BusError;
use crate::services::{self, Leaf, capacity};
use crate::wire::Alarm;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;
use sim_core::recording::Record;
use std::time::{Duration, Instant};

/// Alarms the node's subscription holds between two drains (8 s at 1 kHz while the writer is
/// slow; the loop drains every tick).
pub const ALARM_BUFFER: usize = capacity::ALARM_MAX_BUFFER;
/// Most alarms taken in one tick (a detector flooding the service cannot stretch a tick).
pub const ALARMS_PER_TICK: usize = 64;
/// How long, after the loop, the node waits for the detector to judge the last tick.
pub const SETTLE: Duration = Duration::from_millis(200);

/// The node's subscriber of the alarms service.
pub struct AlarmIntake {
    sub: Subscriber<ipc::Service, Alarm, ()>,
    _service: PubSubFactory<ipc::Service, Alarm, ()>,
    /// The latest tick judged so far (None before the first alarm).
    last_judged: Option<u64>,
}

impl AlarmIntake {
    /// Opens or creates the service with the capacities every client uses (bus::client).
    pub fn create(node: &Node<ipc::Service>, instance: &str) -> Result<Self, BusError> {
        let leaf = Leaf::Alarms;
        let name = services::service_name(instance, leaf)?;
        let service = node
            .service_builder(&name)
            .publish_subscribe::<Alarm>()
            .max_publishers(capacity::ALARM_PUBLISHERS)
            .max_subscribers(capacity::ALARM_SUBSCRIBERS)
            .subscriber_max_buffer_size(capacity::ALARM_MAX_BUFFER)
            .history_size(0)
            .subscriber_max_borrowed_samples(capacity::BORROWED)
            .enable_safe_overflow(true)
            .max_nodes(capacity::NODES)
            .open_or_create_with_attributes(&services::wire_attributes())
            .map_err(|e| services::open_failure(node.config(), instance, leaf, format!("{e:?}")))?;
        let sub =
            service.subscriber_builder().buffer_size(ALARM_BUFFER).create().map_err(|e| {
                BusError::iceoryx(format!("cannot subscribe to scraper/{instance}/alarms"), e)
            })?;
        Ok(Self { sub, _service: service, last_judged: None })
    }

    /// Takes up to `max` waiting alarms, oldest first, handing each to `f` as a record.
    #[inline]
    pub fn drain(&mut self, max: usize, mut f: impl FnMut(Record)) -> usize {
        let mut n = 0;
        while n < max {
            let Ok(Some(s)) = self.sub.receive() else { break };
            let a = *s.payload();
            drop(s);
            self.last_judged = Some(self.last_judged.map_or(a.tick, |t| t.max(a.tick)));
            f(record(&a));
            n += 1;
        }
        n
    }

    /// After the loop (blocking allowed): when a detector has published at all, waits up to
    /// [`SETTLE`] for its verdict on `last_tick`, handing every alarm to `f`.
    pub fn settle(&mut self, last_tick: u64, mut f: impl FnMut(Record)) {
        let until = Instant::now() + SETTLE;
        loop {
            self.drain(usize::MAX, &mut f);
            if self.last_judged.is_none_or(|t| t >= last_tick) || Instant::now() >= until {
                return;
            }
            std::thread::sleep(Duration::from_millis(2));
        }
    }
}

/// The recording's form of an alarm.
pub fn record(a: &Alarm) -> Record {
    Record::Alarm { tick: a.tick, alarm: a.alarm, fault_code: a.fault_code, score: a.score }
}
