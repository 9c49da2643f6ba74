//! What the OPC UA node manager and the server's housekeeping share: the process image, the
//! remote-control state and the owner's session, the bus queue; and how a variable's value is
//! read from them.

use super::nodes::{Read, Value};
use super::writes::Control;
use crate::authority::PeerId;
use crate::image::Image;
use crate::link::{Request as BusRequest, Shared};
use crossbeam_channel::Sender;
use opcua::types::{DataValue, DateTime, StatusCode, Variant};
use std::any::Any;
use std::sync::atomic::Ordering::Relaxed;
use std::sync::{Arc, Mutex, MutexGuard, Weak};

/// What the node manager and the server's housekeeping share.
pub struct Ctx {
    pub shared: Arc<Shared>,
    pub control: Mutex<Control>,
    pub tx: Sender<BusRequest>,
    /// The node's watchdog time, for the `feeding` counter, ns.
    pub watchdog_ns: u64,
    /// The owner's session, held weakly: once the server has dropped it (closed, or expired),
    /// the owner has disconnected.
    pub owner_session: Mutex<Option<(PeerId, Weak<dyn Any + Send + Sync>)>>,
}

impl Ctx {
    pub fn control(&self) -> MutexGuard<'_, Control> {
        self.control.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Releases the outputs of an owner whose session is gone, and publishes the owner and
    /// whether the watchdog is being fed into the counters.
    pub fn refresh_owner(&self) {
        let now = self.shared.now_ns();
        let gone = {
            let mut s = self.owner_session.lock().unwrap_or_else(|e| e.into_inner());
            match s.as_ref() {
                Some((peer, w)) if w.strong_count() == 0 => {
                    let peer = *peer;
                    *s = None;
                    Some(peer)
                }
                _ => None,
            }
        };
        let mut c = self.control();
        if let Some(peer) = gone {
            c.authority.disconnect(peer);
        }
        let owner = c.authority.owner(now).unwrap_or(0);
        let feeding = c.authority.feeding(now, self.watchdog_ns);
        drop(c);
        self.shared.counters.owner.store(owner, Relaxed);
        self.shared.counters.feeding.store(feeding, Relaxed);
    }

    fn value(&self, read: Read, im: &Image) -> Variant {
        let v = match read {
            Read::Image(g) => g(im),
            Read::Drive(d, g) => g(im, d),
            Read::Label(k, g) => g(&im.faults[k]),
            Read::Heartbeat => Value::UInt32(self.control().heartbeat),
        };
        match v {
            Value::Double(x) => Variant::Double(x),
            Value::Boolean(b) => Variant::Boolean(b),
            Value::UInt32(x) => Variant::UInt32(x),
            Value::UInt64(x) => Variant::UInt64(x),
            Value::String(s) => Variant::from(s),
        }
    }

    /// The current value of `read`, or BadWaitingForInitialData before the node's first
    /// sample, truth and status.
    pub fn data_value(&self, read: Read) -> DataValue {
        let im = self.shared.image();
        if !im.complete && !matches!(read, Read::Heartbeat) {
            return bad_value(StatusCode::BadWaitingForInitialData);
        }
        DataValue::new_now(self.value(read, &im))
    }
}

/// A value with a Bad status and the server's timestamp.
pub fn bad_value(status: StatusCode) -> DataValue {
    DataValue { status: Some(status), server_timestamp: Some(DateTime::now()), ..Default::default() }
}
