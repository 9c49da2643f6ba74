//! Remote control over OPC UA: the writable `contactor`, `control_voltage` and `Heartbeat`
//! variables, under the same [`Authority`] as the Modbus gateway (one owner, heartbeat-gated
//! watchdog feed). No I/O: a write returns the outputs to send, which the server hands to the bus
//! thread after releasing the lock.

use super::nodes::Write;
use crate::authority::{Authority, Beat, PeerId, Refused};
use crate::link::Outputs;
use opcua::types::{StatusCode, Variant};

/// The gateway's side of remote control.
#[derive(Debug, Clone)]
pub struct Control {
    pub authority: Authority,
    pub outputs: Outputs,
    /// The last heartbeat written.
    pub heartbeat: u32,
}

impl Control {
    pub fn new(authority: Authority) -> Self {
        Self { authority, outputs: Outputs::default(), heartbeat: 0 }
    }

    /// Applies a write of `value` to `target` by session `peer`. `Ok(Some(outputs))`: send these
    /// outputs to the node (an output changed, or the heartbeat moved).
    pub fn write(
        &mut self,
        peer: PeerId,
        target: Write,
        value: &Variant,
        now_ns: u64,
    ) -> Result<Option<Outputs>, StatusCode> {
        match (target, value) {
            (Write::Heartbeat, Variant::UInt32(v)) => {
                let beat = self.authority.heartbeat(peer, u64::from(*v), now_ns).map_err(refused)?;
                self.heartbeat = *v;
                Ok((beat == Beat::Moved).then_some(self.outputs))
            }
            (Write::Contactor(d), Variant::Boolean(on))
            | (Write::ControlVoltage(d), Variant::Boolean(on)) => {
                self.authority.claim(peer, now_ns).map_err(refused)?;
                let before = self.outputs;
                if matches!(target, Write::Contactor(_)) {
                    self.outputs.contactor[d] = *on;
                } else {
                    self.outputs.control_voltage[d] = *on;
                }
                Ok((self.outputs != before).then_some(self.outputs))
            }
            _ => Err(StatusCode::BadTypeMismatch),
        }
    }
}

/// Another session owns the outputs.
fn refused(r: Refused) -> StatusCode {
    match r {
        Refused::Busy { .. } => StatusCode::BadUserAccessDenied,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::authority::RELEASE_AFTER_NS;
    const MS: u64 = 1_000_000;

    #[test]
    fn the_first_writer_owns_and_its_heartbeat_sends_the_outputs() {
        let mut c = Control::new(Authority::new(RELEASE_AFTER_NS));
        let on = Variant::Boolean(true);
        let sent = c.write(1, Write::ControlVoltage(0), &on, 0).unwrap().expect("an output changed");
        assert!(sent.control_voltage[0] && !sent.contactor[0]);
        assert_eq!(c.write(1, Write::ControlVoltage(0), &on, MS), Ok(None), "no change, no command");
        assert_eq!(c.write(2, Write::Contactor(0), &on, MS), Err(StatusCode::BadUserAccessDenied));
        assert_eq!(
            c.write(1, Write::Heartbeat, &Variant::UInt32(7), MS),
            Ok(None),
            "the first is a reference"
        );
        let beat = c.write(1, Write::Heartbeat, &Variant::UInt32(8), 2 * MS).unwrap();
        assert_eq!(beat, Some(c.outputs), "a moved heartbeat resends the outputs");
        assert_eq!(c.heartbeat, 8);
    }

    #[test]
    fn a_wrong_variant_is_a_type_mismatch_and_changes_nothing() {
        let mut c = Control::new(Authority::new(RELEASE_AFTER_NS));
        assert_eq!(c.write(1, Write::Contactor(1), &Variant::Int32(1), 0), Err(StatusCode::BadTypeMismatch));
        assert_eq!(c.write(1, Write::Heartbeat, &Variant::Double(1.0), 0), Err(StatusCode::BadTypeMismatch));
        assert_eq!(c.authority.owner(0), None);
    }
}
