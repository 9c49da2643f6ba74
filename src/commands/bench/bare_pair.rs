//! The yardstick of sample latency: a bare iceoryx2 publish-subscribe pair with an event
//! notification per sample (what a WaitSet wakes on), at the node's tick, in two threads of
//! this process. Nothing else happens on either side.

use bus::rt;
use hdrhistogram::Histogram;
use iceoryx2::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Barrier};
use std::time::Duration;

/// Latency publish → wake-up and take, ns, over `samples` samples at `period_ns`.
pub fn measure(samples: u64, period_ns: u64) -> anyhow::Result<Histogram<u64>> {
    let name = format!("scraper-bench-{}", std::process::id());
    let node =
        NodeBuilder::new().create::<ipc::Service>().map_err(|e| anyhow::anyhow!("iceoryx2 node: {e:?}"))?;
    let data = node
        .service_builder(&format!("{name}/pair").as_str().try_into()?)
        .publish_subscribe::<u64>()
        .subscriber_max_buffer_size(64)
        .open_or_create()
        .map_err(|e| anyhow::anyhow!("bench service: {e:?}"))?;
    let event = node
        .service_builder(&format!("{name}/pair-tick").as_str().try_into()?)
        .event()
        .open_or_create()
        .map_err(|e| anyhow::anyhow!("bench event: {e:?}"))?;
    let subscriber =
        data.subscriber_builder().buffer_size(64).create().map_err(|e| anyhow::anyhow!("{e:?}"))?;
    let listener = event.listener_builder().create().map_err(|e| anyhow::anyhow!("{e:?}"))?;
    let done = Arc::new(AtomicBool::new(false));
    let ready = Arc::new(Barrier::new(2));
    let (done2, ready2, name2) = (done.clone(), ready.clone(), name.clone());
    // The publisher side runs like the node's loop: absolute deadlines, the same RT requests.
    let publisher = std::thread::spawn(move || -> anyhow::Result<()> {
        let node = NodeBuilder::new().create::<ipc::Service>().map_err(|e| anyhow::anyhow!("{e:?}"))?;
        let data = node
            .service_builder(&format!("{name2}/pair").as_str().try_into()?)
            .publish_subscribe::<u64>()
            .subscriber_max_buffer_size(64)
            .open_or_create()
            .map_err(|e| anyhow::anyhow!("{e:?}"))?;
        let event = node
            .service_builder(&format!("{name2}/pair-tick").as_str().try_into()?)
            .event()
            .open_or_create()
            .map_err(|e| anyhow::anyhow!("{e:?}"))?;
        let publisher = data.publisher_builder().create().map_err(|e| anyhow::anyhow!("{e:?}"))?;
        let notifier = event.notifier_builder().create().map_err(|e| anyhow::anyhow!("{e:?}"))?;
        let _grant = rt::apply(&rt::RtRequest::FULL);
        ready2.wait();
        let mut deadline = rt::monotonic_ns() + period_ns;
        while !done2.load(Ordering::Relaxed) {
            rt::sleep_until(deadline);
            let _ = publisher.send_copy(rt::monotonic_ns());
            let _ = notifier.notify();
            deadline += period_ns;
        }
        rt::unlock_memory();
        Ok(())
    });
    ready.wait();
    let mut h = Histogram::<u64>::new_with_bounds(1, 60_000_000_000, 3).expect("bounds");
    while h.len() < samples {
        let _ = listener.timed_wait(|_| {}, Duration::from_millis(100));
        while let Ok(Some(s)) = subscriber.receive() {
            h.record(rt::monotonic_ns().saturating_sub(*s.payload()).max(1)).expect("in bounds");
        }
    }
    done.store(true, Ordering::Relaxed);
    publisher.join().map_err(|_| anyhow::anyhow!("publisher thread panicked"))??;
    Ok(h)
}
