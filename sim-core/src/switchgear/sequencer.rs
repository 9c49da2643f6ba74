//! The PLC's built-in start/stop sequencer for local control: `start` closes the drives in the
//! configured order (auxiliary first, the main drives `main_delay_s` later; or all at once),
//! `stop` opens them all for a run-down.

use crate::params::{Params, StartOrder};
use crate::plant::AUX_DRIVE;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sequencer {
    /// Whether the conveyor is commanded on.
    pub on: bool,
    /// Sim time of the accepted start (ns).
    pub started_ns: u64,
    /// The order of the current start.
    pub order: StartOrder,
    pub configured_order: StartOrder,
    pub main_delay_ns: u64,
}

impl Sequencer {
    pub fn new(p: &Params) -> Self {
        Self {
            on: false,
            started_ns: 0,
            order: p.sequencer.start_order,
            configured_order: p.sequencer.start_order,
            main_delay_ns: (p.sequencer.main_delay_s * 1.0e9).round() as u64,
        }
    }

    pub fn start(&mut self, now_ns: u64, order: Option<StartOrder>) {
        self.on = true;
        self.started_ns = now_ns;
        self.order = order.unwrap_or(self.configured_order);
    }

    pub fn stop(&mut self) {
        self.on = false;
    }

    /// Whether drive `d` is requested to conduct at `now_ns`.
    pub fn requests(&self, d: usize, now_ns: u64) -> bool {
        if !self.on {
            return false;
        }
        match self.order {
            StartOrder::AllAtOnce => true,
            StartOrder::AuxiliaryFirst => {
                d == AUX_DRIVE || now_ns >= self.started_ns.saturating_add(self.main_delay_ns)
            }
        }
    }
}
