//! One offline run: a scenario's timeline and a set of faults, stepped for a duration.

use sim_core::scenario::TimedCommand;
use sim_core::{Command, FaultSpec, Inputs, Outputs, Params, Scenario, Simulation};

/// What one dataset file holds.
#[derive(Debug, Clone)]
pub struct RunSpec {
    pub scenario: Scenario,
    pub faults: Vec<FaultSpec>,
    pub seed: u64,
    pub ticks: u64,
}

impl RunSpec {
    /// The file stem `S4_U2_seed1` (the run's name in an alarms file).
    pub fn stem(&self) -> String {
        format!("{}_{}_seed{}", self.scenario.id, self.fault_label(), self.seed)
    }

    /// The file name `S4_U2_seed1.csv` / `S4_U2_seed1.parquet`.
    pub fn file_name(&self, format: crate::sink::Format) -> String {
        format!("{}.{}", self.stem(), format.extension())
    }

    /// `U0`, `U2`, `U2+U6` or, naming targets, `KW:d1+TS:v_n`.
    pub fn fault_label(&self) -> String {
        if self.faults.is_empty() { "U0".into() } else { sim_core::fault::specs_label(&self.faults) }
    }
}

/// Steps the run and hands every tick's outputs to `each`. Commands are the scenario's timeline
/// plus fault injections at tick 0 (each fault carries its own onset).
pub fn simulate(
    params: &Params,
    spec: &RunSpec,
    each: impl FnMut(&Outputs) -> std::io::Result<()>,
) -> std::io::Result<()> {
    simulate_from(Simulation::new(params.clone(), spec.seed), spec, each)
}

/// Steps `spec.ticks` ticks on from wherever `sim` stands (tick 0, or a snapshot's tick): the
/// scenario's timeline from that tick on, the faults injected at it.
pub fn simulate_from(
    sim: Simulation,
    spec: &RunSpec,
    mut each: impl FnMut(&Outputs) -> std::io::Result<()>,
) -> std::io::Result<()> {
    simulate_with(sim, spec, |sim, _| each(sim.outputs()))
}

/// As [`simulate_from`], handing `each` the simulation and the tick's commands (an MCAP
/// export needs the fault table and the commands' verdicts).
pub fn simulate_with(
    mut sim: Simulation,
    spec: &RunSpec,
    mut each: impl FnMut(&Simulation, &[Command]) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let start = sim.tick();
    let mut timeline: Vec<TimedCommand> =
        spec.scenario.timeline(sim.tick_ns()).into_iter().filter(|c| c.tick >= start).collect();
    for f in &spec.faults {
        timeline.push(TimedCommand { tick: start, command: Command::InjectFault(*f) });
    }
    timeline.sort_by_key(|c| c.tick);
    let mut next = 0;
    let mut batch: Vec<Command> = Vec::with_capacity(timeline.len());
    for k in start..start + spec.ticks {
        batch.clear();
        while next < timeline.len() && timeline[next].tick == k {
            batch.push(timeline[next].command);
            next += 1;
        }
        sim.step(&Inputs { commands: &batch });
        each(&sim, &batch)?;
    }
    Ok(())
}
