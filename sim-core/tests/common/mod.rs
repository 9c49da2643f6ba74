//! Shared helpers of the integration tests: play a scenario with faults tick by tick, compare
//! outputs bit for bit, and run short summaries (averages, first-crossing times).

#![allow(dead_code)]

use sim_core::scenario::TimedCommand;
use sim_core::{Command, FaultKind, FaultSpec, Inputs, Outputs, Params, Scenario, Simulation};

/// Ticks per second at the default 1 ms tick.
pub const TICKS_PER_S: u64 = 1000;

/// Overload pickup I_pn = 1.2·I_n (A).
pub const I_PN: f64 = 321.6;

/// Plays a scenario timeline (and faults injected at tick 0) on a simulation, one tick at a time.
pub struct Player {
    pub sim: Simulation,
    timeline: Vec<TimedCommand>,
    next: usize,
    cmds: Vec<Command>,
}

impl Player {
    /// `scenario` = "S1" … "S8" or `None` (no commands); `faults` are injected at tick 0, first.
    pub fn new(params: Params, seed: u64, scenario: Option<&str>, faults: &[FaultSpec]) -> Self {
        params.validate("test").expect("test params must be valid");
        let sim = Simulation::new(params, seed);
        let mut timeline: Vec<TimedCommand> =
            faults.iter().map(|f| TimedCommand { tick: 0, command: Command::InjectFault(*f) }).collect();
        if let Some(s) = scenario {
            let sc: Scenario = s.parse().expect("scenario id");
            timeline.extend(sc.timeline(sim.tick_ns()));
        }
        // Stable sort: faults stay ahead of the scenario's tick-0 commands.
        timeline.sort_by_key(|c| c.tick);
        Self { sim, timeline, next: 0, cmds: Vec::new() }
    }

    /// A healthy run of the default parameters.
    pub fn scenario(scenario: &str, seed: u64) -> Self {
        Self::new(Params::joy_bls(), seed, Some(scenario), &[])
    }

    /// Steps one tick with the timeline's commands for this tick, then `extra`.
    pub fn step_with(&mut self, extra: &[Command]) -> &Outputs {
        self.cmds.clear();
        let tick = self.sim.tick();
        while self.next < self.timeline.len() && self.timeline[self.next].tick <= tick {
            self.cmds.push(self.timeline[self.next].command);
            self.next += 1;
        }
        self.cmds.extend_from_slice(extra);
        self.sim.step(&Inputs { commands: &self.cmds })
    }

    pub fn step(&mut self) -> &Outputs {
        self.step_with(&[])
    }

    /// Steps `ticks` ticks, handing each tick's outputs to `f`.
    pub fn run(&mut self, ticks: u64, mut f: impl FnMut(&Outputs)) {
        for _ in 0..ticks {
            f(self.step());
        }
    }

    /// Steps `ticks` ticks and keeps every tick's outputs.
    pub fn collect(&mut self, ticks: u64) -> Vec<Outputs> {
        let mut v = Vec::with_capacity(ticks as usize);
        self.run(ticks, |o| v.push(o.clone()));
        v
    }

    /// Sim time now (s).
    pub fn t_s(&self) -> f64 {
        self.sim.now_ns() as f64 * 1e-9
    }
}

/// A fault with its default magnitude from t = 0.
pub fn fault(kind: FaultKind) -> FaultSpec {
    FaultSpec::new(kind, 0)
}

/// Table 5's faults U1–U6 by index (1 … 6); 0 = healthy (no fault).
pub fn paper_fault(u: usize) -> Vec<FaultSpec> {
    match u {
        0 => vec![],
        1 => vec![fault(FaultKind::SupplyDrop)],
        2 => vec![fault(FaultKind::LowerGutterDust)],
        3 => vec![fault(FaultKind::MaterialOverload)],
        4 => vec![fault(FaultKind::MgpTransducer)],
        5 => vec![fault(FaultKind::MgnTransducer)],
        6 => vec![fault(FaultKind::VnTransducer)],
        _ => panic!("no fault U{u}"),
    }
}

/// Every floating-point output of a tick, by name, for bit-for-bit comparison.
pub fn floats(o: &Outputs) -> Vec<(String, f64)> {
    let mut v = vec![
        ("k_z".to_string(), o.k_z),
        ("v_n".into(), o.v_n_m_s),
        ("m_gn".into(), o.m_gn_nm),
        ("m_gp".into(), o.m_gp_nm),
        ("spring_force_max".into(), o.spring_force_max_n),
        ("spring_force_min".into(), o.spring_force_min_n),
    ];
    for d in 0..3 {
        v.push((format!("motor_torque[{d}]"), o.motor_torque_nm[d]));
        v.push((format!("current[{d}]"), o.current_a[d]));
        v.push((format!("motor_speed[{d}]"), o.motor_speed_rad_s[d]));
        v.push((format!("thermal_fraction[{d}]"), o.thermal_fraction[d]));
        if let Some(t) = o.trips[d] {
            v.push((format!("trip[{d}].value"), t.value));
        }
    }
    for c in 0..6 {
        v.push((format!("measured[{c}]"), o.measured[c]));
        v.push((format!("truth[{c}]"), o.truth[c]));
    }
    v
}

/// Names of the float outputs whose bits differ between `a` and `b` (None if the sets differ).
pub fn differing_floats(a: &Outputs, b: &Outputs) -> Vec<String> {
    let (fa, fb) = (floats(a), floats(b));
    assert_eq!(fa.len(), fb.len(), "tick {}: different trip sets", a.tick);
    fa.iter().zip(&fb).filter(|(x, y)| x.1.to_bits() != y.1.to_bits()).map(|(x, _)| x.0.clone()).collect()
}

/// The non-float outputs (everything but the floats of [`floats`]) as a comparable debug string.
/// `ignore_faults` leaves out what a run with injected faults differs in by construction: the
/// fault mask (the label) and the verdicts (the `InjectFault` commands of tick 0).
pub fn discrete(o: &Outputs, ignore_faults: bool) -> String {
    format!(
        "tick {} t {} mask {} run {:?} mode {:?} k {:?} u {:?} trips {:?} estop {} breaker {} op {:?} req {} nf {} verdicts {:?}",
        o.tick,
        o.t_ns,
        if ignore_faults { 0 } else { o.fault_mask },
        o.run_state,
        o.control_mode,
        o.contactor_closed,
        o.control_voltage_on,
        o.trips.map(|t| t.map(|t| (t.drive, t.kind, t.tick))),
        o.estop_latched,
        o.breaker_closed,
        o.operator_command,
        o.controller_request,
        o.numerical_fault,
        if ignore_faults { &[] } else { o.verdicts() },
    )
}

/// Mean of `f` over the outputs whose time t (s, end of tick) lies in [from_s, to_s).
pub fn mean_over(outs: &[Outputs], from_s: f64, to_s: f64, f: impl Fn(&Outputs) -> f64) -> f64 {
    let sel: Vec<f64> =
        outs.iter().filter(|o| (from_s..to_s).contains(&(o.t_ns as f64 * 1e-9))).map(f).collect();
    assert!(!sel.is_empty(), "no outputs in [{from_s}, {to_s})");
    sel.iter().sum::<f64>() / sel.len() as f64
}

/// Time (s) of the first output at or after `from_s` for which `pred` holds.
pub fn first_time(outs: &[Outputs], from_s: f64, pred: impl Fn(&Outputs) -> bool) -> Option<f64> {
    outs.iter().filter(|o| o.t_ns as f64 * 1e-9 >= from_s).find(|o| pred(o)).map(|o| o.t_ns as f64 * 1e-9)
}

/// Chain speed at rated motor speed, v_ref = ω_sn·r/i (m/s).
pub fn v_ref(p: &Params) -> f64 {
    p.reference_speed_m_s()
}
