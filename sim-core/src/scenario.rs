//! Scenarios S1–S8 of the paper's Table 4 as data: a timeline of commands on sim time.

use crate::command::Command;
use crate::params::StartOrder;
use std::fmt;
use std::str::FromStr;

/// One row of Table 4 (times in seconds; `None` = does not happen).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scenario {
    pub id: &'static str,
    pub name: &'static str,
    pub initial_load: f64,
    pub on_s: f64,
    /// Load ramp 0 → 1 (start, end).
    pub load_ramp_s: Option<(f64, f64)>,
    /// Unload ramp 1 → 0 (start, end).
    pub unload_ramp_s: Option<(f64, f64)>,
    pub off_s: Option<f64>,
}

/// Table 4 (MODEL.md §11). Each runs 40 s.
pub const SCENARIOS: [Scenario; 8] = [
    Scenario {
        id: "S1",
        name: "idle run-up",
        initial_load: 0.0,
        on_s: 1.0,
        load_ramp_s: None,
        unload_ramp_s: None,
        off_s: None,
    },
    Scenario {
        id: "S2",
        name: "idle run-up, run-down",
        initial_load: 0.0,
        on_s: 1.0,
        load_ramp_s: None,
        unload_ramp_s: None,
        off_s: Some(20.0),
    },
    Scenario {
        id: "S3",
        name: "idle run-up, loading, run-down",
        initial_load: 0.0,
        on_s: 1.0,
        load_ramp_s: Some((8.0, 16.0)),
        unload_ramp_s: None,
        off_s: Some(30.0),
    },
    Scenario {
        id: "S4",
        name: "idle run-up, loading, unloading, run-down",
        initial_load: 0.0,
        on_s: 1.0,
        load_ramp_s: Some((8.0, 16.0)),
        unload_ramp_s: Some((22.0, 30.0)),
        off_s: Some(34.0),
    },
    Scenario {
        id: "S5",
        name: "run-up with material",
        initial_load: 1.0,
        on_s: 1.0,
        load_ramp_s: None,
        unload_ramp_s: None,
        off_s: None,
    },
    Scenario {
        id: "S6",
        name: "run-up with material, unloading, run-down",
        initial_load: 1.0,
        on_s: 1.0,
        load_ramp_s: None,
        unload_ramp_s: Some((15.0, 23.0)),
        off_s: Some(30.0),
    },
    Scenario {
        id: "S7",
        name: "run-up with loading",
        initial_load: 0.0,
        on_s: 1.0,
        load_ramp_s: Some((1.0, 9.0)),
        unload_ramp_s: None,
        off_s: None,
    },
    Scenario {
        id: "S8",
        name: "run-up with loading, unloading, run-down",
        initial_load: 0.0,
        on_s: 1.0,
        load_ramp_s: Some((1.0, 9.0)),
        unload_ramp_s: Some((22.0, 30.0)),
        off_s: Some(34.0),
    },
];

/// The paper's scenario length (s).
pub const SCENARIO_DURATION_S: f64 = 40.0;

/// Most events one scenario has.
pub const MAX_EVENTS: usize = 5;

/// A command at a tick offset from the scenario's start.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimedCommand {
    pub tick: u64,
    pub command: Command,
}

fn ticks(s: f64, tick_ns: u64) -> u64 {
    (s * 1.0e9 / tick_ns as f64).round() as u64
}

impl Scenario {
    /// The scenario as commands at tick offsets, in order. All three drives switch together.
    pub fn timeline(&self, tick_ns: u64) -> Vec<TimedCommand> {
        let mut out = vec![TimedCommand {
            tick: 0,
            command: Command::SetLoad { target: self.initial_load, ramp_ns: 0 },
        }];
        out.push(TimedCommand {
            tick: ticks(self.on_s, tick_ns),
            command: Command::Start { order: Some(StartOrder::AllAtOnce) },
        });
        for (ramp, target) in [(self.load_ramp_s, 1.0), (self.unload_ramp_s, 0.0)] {
            if let Some((a, b)) = ramp {
                let ramp_ns = ((b - a) * 1.0e9).round() as u64;
                out.push(TimedCommand {
                    tick: ticks(a, tick_ns),
                    command: Command::SetLoad { target, ramp_ns },
                });
            }
        }
        if let Some(off) = self.off_s {
            out.push(TimedCommand { tick: ticks(off, tick_ns), command: Command::Stop });
        }
        out.sort_by_key(|c| c.tick);
        out
    }
}

impl fmt::Display for Scenario {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.id)
    }
}

impl FromStr for Scenario {
    type Err = crate::Error;
    fn from_str(s: &str) -> Result<Self, crate::Error> {
        SCENARIOS
            .iter()
            .find(|x| x.id.eq_ignore_ascii_case(s))
            .copied()
            .ok_or_else(|| crate::Error::UnknownScenario { text: s.to_string() })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn s4_timeline() {
        let s: Scenario = "S4".parse().unwrap();
        let t = s.timeline(1_000_000);
        let ticks: Vec<u64> = t.iter().map(|c| c.tick).collect();
        assert_eq!(ticks, vec![0, 1000, 8000, 22000, 34000]);
        assert!(matches!(t[4].command, Command::Stop));
    }
}
