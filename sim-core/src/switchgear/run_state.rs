//! The conveyor's run state, published as data.
//!
//! | from | to | when |
//! |---|---|---|
//! | any | EStop | an e-stop is latched |
//! | any but EStop | Tripped | a drive trip or the breaker is latched |
//! | EStop, Tripped | Stopped | reset accepted (reset never starts the conveyor) |
//! | Stopped, Stopping | Starting | start accepted (local) / controller closes a drive (remote) |
//! | Starting | Running | every commanded drive conducts and v_n ≥ 0.9·v_ref |
//! | Running | Running | stays while the drives stay commanded (a heavy load slowing the chain is not a restart) |
//! | Starting, Running | Stopping | stop (all drives commanded open) while \|v_n\| ≥ 0.01 m/s |
//! | Stopping | Stopped | \|v_n\| < 0.01 m/s |

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum RunState {
    Stopped,
    Starting,
    Running,
    Stopping,
    Tripped,
    EStop,
}

/// Inputs of the run-state transition, evaluated at the end of each tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunInputs {
    pub estop: bool,
    pub tripped: bool,
    /// Some drive is commanded to conduct.
    pub commanded_on: bool,
    /// Every commanded drive conducts.
    pub commanded_conduct: bool,
    pub v_n_m_s: f64,
    pub v_ref_m_s: f64,
}

impl RunState {
    pub fn name(self) -> &'static str {
        match self {
            Self::Stopped => "Stopped",
            Self::Starting => "Starting",
            Self::Running => "Running",
            Self::Stopping => "Stopping",
            Self::Tripped => "Tripped",
            Self::EStop => "EStop",
        }
    }

    pub fn code(self) -> u8 {
        self as u8
    }

    pub fn from_code(c: u8) -> Option<Self> {
        [Self::Stopped, Self::Starting, Self::Running, Self::Stopping, Self::Tripped, Self::EStop]
            .get(usize::from(c))
            .copied()
    }

    /// The transition table of the module docs.
    pub fn next(self, i: &RunInputs) -> Self {
        if i.estop {
            return Self::EStop;
        }
        if i.tripped {
            return Self::Tripped;
        }
        if i.commanded_on {
            let at_speed = i.commanded_conduct && i.v_n_m_s >= 0.9 * i.v_ref_m_s;
            return match self {
                Self::Running if i.commanded_conduct => Self::Running,
                _ if at_speed => Self::Running,
                _ => Self::Starting,
            };
        }
        if i.v_n_m_s.abs() >= 0.01 { Self::Stopping } else { Self::Stopped }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn inputs(on: bool, v: f64) -> RunInputs {
        RunInputs {
            estop: false,
            tripped: false,
            commanded_on: on,
            commanded_conduct: on,
            v_n_m_s: v,
            v_ref_m_s: 1.2,
        }
    }

    #[test]
    fn start_run_stop_cycle() {
        let s = RunState::Stopped.next(&inputs(true, 0.0));
        assert_eq!(s, RunState::Starting);
        let s = s.next(&inputs(true, 1.1));
        assert_eq!(s, RunState::Running);
        assert_eq!(s.next(&inputs(true, 0.9)), RunState::Running);
        let s = s.next(&inputs(false, 1.0));
        assert_eq!(s, RunState::Stopping);
        assert_eq!(s.next(&inputs(false, 0.005)), RunState::Stopped);
        let e = RunInputs { estop: true, ..inputs(true, 1.0) };
        assert_eq!(RunState::Running.next(&e), RunState::EStop);
    }
}
