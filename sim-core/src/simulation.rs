//! [`Simulation::step`]: one control tick = latch commands, then fixed RK4 substeps of the plant
//! with the switchgear evaluated after each, then sampling. No allocation, no clock, no I/O.

use crate::command::{Command, ControlFrame, ControlMode, Refusal, Verdict};
use crate::fault::FaultKind;
use crate::integrator::{Lanes, Scratch};
use crate::outputs::{MAX_COMMANDS_PER_TICK, OperatorCommand, Outputs};
use crate::params::Params;
use crate::plant::chain_faults::ChainFaults;
use crate::plant::gear_wear;
use crate::plant::{AUX_DRIVE, DRIVES, Plant, PlantSignals, StageInputs, W_M, drive_state, supply};
use crate::profile::Ramp;
use crate::rms::SlidingRms;
use crate::state::SimState;
use crate::switchgear::{
    ProtectionRelay, RunState, Sequencer, Trip, TripKind, contactor_faults, run_state::RunInputs,
};
use crate::transducer_faults;
use crate::transducers::{CHANNELS, Channel, Transducers};

/// The discrete inputs of one tick.
#[derive(Debug, Clone, Copy, Default)]
pub struct Inputs<'a> {
    /// Commands taking effect at this tick, in order.
    pub commands: &'a [Command],
}

/// Largest k_z a load command may ask for.
pub const MAX_LOAD: f64 = 2.0;
/// Longest load ramp (ns): one hour.
pub const MAX_RAMP_NS: u64 = 3_600_000_000_000;

/// A running simulation of the conveyor.
#[derive(Debug, Clone)]
pub struct Simulation {
    params: Params,
    plant: Plant,
    seed: u64,
    state: SimState,
    transducers: Transducers,
    scratch: Scratch,
    /// Which build of the RK4 substep runs (the same bits either way).
    lanes: Lanes,
    outputs: Outputs,
    signals: PlantSignals,
    h_ns: u64,
    tick_ns: u64,
    /// sin θ, cos θ of the supply at the RK4 stage times (every h/2).
    supply_table: supply::SinCosTable,
    substeps_per_tick: u32,
    substeps_per_sample: u64,
    /// The stage inputs at the last substep's end (or at the state the simulation was made
    /// from).
    last_stage: StageInputs,
    /// Whether no command has changed what `last_stage` depends on (the faults and the load)
    /// since: the next substep then starts from it, rather than from a stage of its own.
    last_stage_current: bool,
    /// Whether `scratch.k[0]` holds the derivative of the current state at `last_stage` (the
    /// step-end evaluation, which is then the next step's first; an open-stator flux reset
    /// ends that).
    k1_at_last_stage: bool,
    /// Which classes of fault the table holds, for the checks each substep skips without them.
    fault_classes: FaultClasses,
    /// The stage inputs with an empty fault table (at t = 0): their fields that do not depend
    /// on the time, for [`Self::stage_at`].
    healthy_stage: StageInputs,
    v_ref: f64,
    /// Each window's RMS (`state.rms`, drive-major) as of its last sample: derived from the
    /// windows, kept so that the transducers and outputs need no square root of their own.
    rms_a: [f64; 3 * DRIVES],
}

impl Simulation {
    /// A conveyor at rest at t = 0 (docs/model.md §1). `params` must be validated.
    pub fn new(params: Params, seed: u64) -> Self {
        let plant = Plant::new(&params);
        let n = plant.state_len();
        let mut x = vec![0.0; n];
        plant.initial_state(&params, &mut x);
        let h_ns = params.substep_ns();
        let window = (1.0e9 / params.supply.frequency_hz / h_ns as f64).round() as usize;
        let transducers = Transducers::new(&params, seed);
        let (streams, held) = transducers.save();
        let relay = ProtectionRelay::new(&params);
        let state = SimState {
            tick: 0,
            x,
            load: Ramp::constant(0.0),
            faults: Default::default(),
            control_mode: ControlMode::Local,
            control: ControlFrame::default(),
            operator_command: OperatorCommand::None,
            sequencer: Sequencer::new(&params),
            relays: [relay.clone(), relay.clone(), relay],
            trips: [None; DRIVES],
            estop: false,
            breaker_closed: true,
            undervoltage_s: 0.0,
            controller_missing: false,
            rms: (0..3 * DRIVES).map(|_| SlidingRms::new(window)).collect(),
            conducted: [[false; 2]; DRIVES],
            last_conducted_ns: [None; DRIVES],
            contacts_closed: [false; DRIVES],
            run_state: RunState::Stopped,
            streams,
            held,
            numerical_fault: false,
        };
        Self::from_state(params, seed, state)
    }

    /// Continues from a saved state (a snapshot) of the same params and seed.
    pub fn from_state(params: Params, seed: u64, state: SimState) -> Self {
        let plant = Plant::new(&params);
        let n = plant.state_len();
        let mut transducers = Transducers::new(&params, seed);
        transducers.restore(&state.streams, &state.held);
        let h_ns = params.substep_ns();
        let sample_ns = (1.0e9 / params.transducers.sample_rate_hz).round() as u64;
        let period_ns = (1.0e9 / params.supply.frequency_hz).round() as u64;
        let mut sim = Self {
            plant,
            seed,
            transducers,
            scratch: Scratch::new(n),
            lanes: Lanes::detect(),
            outputs: Outputs::default(),
            signals: PlantSignals::default(),
            h_ns,
            tick_ns: params.tick_ns(),
            supply_table: supply::SinCosTable::new(period_ns, h_ns / 2, params.supply.phase_angle_rad),
            substeps_per_tick: params.substeps_per_tick(),
            substeps_per_sample: sample_ns / h_ns,
            last_stage: StageInputs::default(),
            last_stage_current: false,
            k1_at_last_stage: false,
            fault_classes: FaultClasses::of(&state.faults),
            healthy_stage: StageInputs::default(),
            v_ref: params.reference_speed_m_s(),
            rms_a: std::array::from_fn(|w| state.rms[w].rms()),
            state,
            params,
        };
        sim.healthy_stage = {
            let faults = std::mem::take(&mut sim.state.faults);
            let classes = std::mem::take(&mut sim.fault_classes);
            let healthy = sim.faulty_stage_at(0, [[false; 2]; DRIVES]);
            (sim.state.faults, sim.fault_classes) = (faults, classes);
            healthy
        };
        let st = sim.stage_at(sim.now_ns(), sim.state.conducted);
        sim.signals = sim.plant.derivatives(&sim.state.x, &mut sim.scratch.k[0], &st);
        (sim.last_stage, sim.k1_at_last_stage) = (st, true);
        sim.outputs.faults = sim.state.faults;
        sim.fill_outputs();
        sim
    }

    /// Which build of the tick (its RK4 substeps, protections and sampling) runs: the widest
    /// the CPU has by default. Both give the same bits; tests and benchmarks pick one.
    pub fn set_lanes(&mut self, lanes: Lanes) {
        self.lanes = lanes;
    }

    pub fn params(&self) -> &Params {
        &self.params
    }

    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// The state, with the transducer streams' positions brought up to date (for snapshots).
    pub fn state(&mut self) -> &SimState {
        let (streams, held) = self.transducers.save();
        self.state.streams = streams;
        self.state.held = held;
        &self.state
    }

    /// The continuous plant state vector.
    pub fn plant_state(&self) -> &[f64] {
        &self.state.x
    }

    /// Ticks stepped so far (the index of the next tick).
    pub fn tick(&self) -> u64 {
        self.state.tick
    }

    /// Sim time now, tick·dt (ns).
    pub fn now_ns(&self) -> u64 {
        self.state.tick * self.tick_ns
    }

    pub fn tick_ns(&self) -> u64 {
        self.tick_ns
    }

    /// Outputs of the last tick.
    pub fn outputs(&self) -> &Outputs {
        &self.outputs
    }

    pub fn faults(&self) -> &crate::fault::FaultTable {
        &self.state.faults
    }

    /// Stage inputs at absolute time `t_ns` with the given conduction.
    #[inline(always)]
    fn stage_at(&self, t_ns: u64, conducts: [[bool; 2]; DRIVES]) -> StageInputs {
        if !self.fault_classes.any {
            // No fault: only the supply angle and the load depend on the time. The rest is what
            // the general path gives with an empty table, kept from it (`healthy_stage`).
            return StageInputs {
                supply_sin_cos: self.supply_table.at(t_ns),
                conducts,
                k_z: self.state.load.value(t_ns),
                ..self.healthy_stage
            };
        }
        self.faulty_stage_at(t_ns, conducts)
    }

    /// [`Self::stage_at`] with the fault table read.
    #[inline(always)]
    fn faulty_stage_at(&self, t_ns: u64, conducts: [[bool; 2]; DRIVES]) -> StageInputs {
        let f = &self.state.faults;
        let mut phase_scale = [[1.0; 3]; DRIVES];
        if let Some(sag) = f.get(FaultKind::PhaseSag) {
            let depth = sag.effect(t_ns);
            for (d, s) in phase_scale.iter_mut().enumerate() {
                if sag.acts_on_drive(d) {
                    s[0] = 1.0 - depth;
                }
            }
        }
        StageInputs {
            supply_sin_cos: self.supply_table.at(t_ns),
            line_voltage_v: self.bus_voltage(t_ns),
            phase_scale,
            conducts,
            k_z: self.state.load.value(t_ns),
            friction_lower: self.params.resistance.friction_a + f.effect(FaultKind::LowerGutterDust, t_ns),
            material_kg_per_m: self.params.material.mass_kg_per_m
                + f.effect(FaultKind::MaterialOverload, t_ns),
            chain_faults: self.chain_faults(t_ns),
            gear_wear: gear_wear::amplitudes(f, t_ns),
        }
    }

    /// The chain faults at `t_ns` (none without a chain fault in the table).
    fn chain_faults(&self, t_ns: u64) -> ChainFaults {
        if self.fault_classes.chain {
            ChainFaults::at(&self.state.faults, t_ns, &self.plant.chain, self.h_ns as f64 * 1.0e-9)
        } else {
            ChainFaults::default()
        }
    }

    /// Line-to-line RMS voltage of the supply bus after U1 (V).
    fn bus_voltage(&self, t_ns: u64) -> f64 {
        (self.params.supply.line_voltage_v - self.state.faults.effect(FaultKind::SupplyDrop, t_ns)).max(0.0)
    }

    /// Whether drive `d` is asked to conduct (sequencer in local, controller in remote).
    fn requested(&self, d: usize, now_ns: u64) -> (bool, bool) {
        match self.state.control_mode {
            ControlMode::Local => {
                let on = self.state.sequencer.requests(d, now_ns);
                (on, on)
            }
            ControlMode::Remote => {
                let r = self.state.control.drives[d];
                (r.control_voltage_on, r.contactor_closed)
            }
        }
    }

    /// Whether each drive's main contactor's contacts are closed: as commanded (control voltage,
    /// contactor, no trip), unless a contactor fault (KW, KO) holds them.
    #[inline(always)]
    fn contacts(&self, now_ns: u64) -> [bool; DRIVES] {
        let s = &self.state;
        let commanded = std::array::from_fn(|d| {
            let (u_s, k) = self.requested(d, now_ns);
            u_s && k && s.trips[d].is_none()
        });
        if self.fault_classes.contactor {
            contactor_faults::contacts(&s.faults, now_ns, commanded, s.contacts_closed)
        } else {
            commanded
        }
    }

    /// Whether each drive conducts (contacts closed, breaker closed, no e-stop), and per axis
    /// with phase loss.
    #[inline(always)]
    fn conduction(&self, now_ns: u64) -> ([bool; DRIVES], [[bool; 2]; DRIVES]) {
        let s = &self.state;
        let loss = s.faults.get(FaultKind::PhaseLoss).filter(|f| f.activation.is_active(now_ns));
        let contacts = self.contacts(now_ns);
        let mut drive = [false; DRIVES];
        let mut axes = [[false; 2]; DRIVES];
        for d in 0..DRIVES {
            drive[d] = contacts[d] && s.breaker_closed && !s.estop;
            let alpha_open = loss.is_some_and(|f| f.acts_on_drive(d));
            axes[d] = [drive[d] && !alpha_open, drive[d]];
        }
        (drive, axes)
    }

    /// Steps one control tick: latch `inputs.commands`, integrate, evaluate the switchgear, sample.
    pub fn step(&mut self, inputs: &Inputs<'_>) -> &Outputs {
        match self.lanes {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: `Lanes::Avx2` is only made after the CPU reported AVX2.
            Lanes::Avx2 => unsafe { self.step_avx2(inputs) },
            _ => self.control_tick(inputs),
        }
        &self.outputs
    }

    /// [`Self::control_tick`] built with AVX2: the bookkeeping around the substeps (stage inputs,
    /// protections, outputs) is then encoded with three-operand VEX instructions too. No FMA,
    /// so the same bits as the baseline build.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn step_avx2(&mut self, inputs: &Inputs<'_>) {
        self.control_tick(inputs)
    }

    #[inline(always)]
    fn control_tick(&mut self, inputs: &Inputs<'_>) {
        self.outputs.verdict_count = 0;
        if !inputs.commands.is_empty() {
            self.last_stage_current = false;
        }
        for (i, cmd) in inputs.commands.iter().enumerate() {
            let v = if i < MAX_COMMANDS_PER_TICK {
                self.apply(cmd)
            } else {
                Verdict::Rejected(Refusal::TooManyCommands)
            };
            if i < MAX_COMMANDS_PER_TICK {
                self.outputs.verdicts[i] = v;
                self.outputs.verdict_count = i + 1;
            }
        }
        if !inputs.commands.is_empty() {
            self.fault_classes = FaultClasses::of(&self.state.faults);
            // The table changes only with a command: copied here, not every tick (it is a
            // kilobyte).
            self.outputs.faults = self.state.faults;
        }
        let t0 = self.now_ns();
        for s in 0..u64::from(self.substeps_per_tick) {
            self.substep(t0 + s * self.h_ns);
        }
        self.state.tick += 1;
        self.update_run_state();
        self.fill_outputs();
    }

    /// One RK4 substep from `t_ns`, then protections and sampling at its end.
    #[inline(always)]
    fn substep(&mut self, t_ns: u64) {
        let (drive_on, axes) = self.conduction(t_ns);
        self.state.contacts_closed = self.contacts(t_ns);
        // An axis that has just stopped conducting: i_s = 0, so ψ_s follows the rotor (docs/model.md §3).
        for d in 0..DRIVES {
            for axis in 0..2 {
                if self.state.conducted[d][axis] && !axes[d][axis] {
                    let flux = |j: usize| drive_state(d, axis * 3 + j);
                    let x = &mut self.state.x;
                    x[flux(0)] = self.plant.motor.open_stator_flux(x[flux(1)], x[flux(2)]);
                    self.k1_at_last_stage = false;
                }
            }
        }
        self.state.conducted = axes;
        for d in 0..DRIVES {
            if axes[d][0] || axes[d][1] {
                self.state.last_conducted_ns[d] = Some(t_ns + self.h_ns);
            }
        }
        let h = self.h_ns as f64 * 1.0e-9;
        // Whether `k[0]` holds the derivative at s1 already: from the last stage kept, only
        // the conduction can differ; after a command, the stage is made anew and compared.
        let last = self.last_stage;
        let (s1, k1_current) = if self.last_stage_current {
            (StageInputs { conducts: axes, ..last }, self.k1_at_last_stage && last.conducts == axes)
        } else {
            let s1 = self.stage_at(t_ns, axes);
            (s1, self.k1_at_last_stage && last.same_bits(&s1))
        };
        let s2 = self.stage_at(t_ns + self.h_ns / 2, axes);
        let s3 = self.stage_at(t_ns + self.h_ns, axes);
        if !k1_current {
            self.plant.derivatives(&self.state.x, &mut self.scratch.k[0], &s1);
        }
        // The signals at the step end come with the next step's first stage.
        let step = if k1_current && self.rests(&axes, [&s1, &s2, &s3]) {
            // x, k[0] and the signals are already the step's (Self::rests).
            Some(self.signals)
        } else {
            self.lanes.step(&self.plant, &mut self.state.x, &mut self.scratch, h, [&s1, &s2, &s3])
        };
        match step {
            Some(signals) => self.signals = signals,
            None => {
                // Quarantine: the last finite state stays (the step left it), reported, never a
                // NaN downstream.
                self.state.numerical_fault = true;
                self.signals = self.plant.derivatives(&self.state.x, &mut self.scratch.k[0], &s3);
            }
        }
        (self.last_stage, self.last_stage_current, self.k1_at_last_stage) = (s3, true, true);
        let t_end = t_ns + self.h_ns;
        self.protect(h, drive_on, &s3);
        let substep_index = t_end / self.h_ns;
        if substep_index.is_multiple_of(self.substeps_per_sample) {
            let truth = self.truth();
            let f = &self.state.faults;
            let mut sigma = [1.0; CHANNELS];
            sigma[Channel::Mgp as usize] = f.effect(FaultKind::MgpTransducer, t_end);
            sigma[Channel::Mgn as usize] = f.effect(FaultKind::MgnTransducer, t_end);
            sigma[Channel::Vn as usize] = f.effect(FaultKind::VnTransducer, t_end);
            let channel_faults = if self.fault_classes.transducer {
                transducer_faults::at(f, t_end)
            } else {
                Default::default()
            };
            self.transducers.sample_faulty(&truth, &sigma, &channel_faults, t_end);
        }
    }

    /// Whether the plant rests exactly, so that the RK4 step from it is the identity and is
    /// skipped: nothing conducts, `k[0]` (the derivative at the first stage, current) is ±0 in
    /// every element, +0 only where the state is not −0 (so x + c·k[0] is x to the bit, and
    /// the RK4 sum of four equal zeros keeps their sign), and the later stages
    /// differ from the first in nothing that the derivative reads when nothing conducts (the
    /// supply is read only by conducting axes). Then every stage's state is x, every stage's
    /// derivative the same zeros, and the new state, k[0] and the signals are the ones there
    /// are. At rest before a start, every state and rate is exactly constant.
    #[inline(always)]
    fn rests(&self, axes: &[[bool; 2]; DRIVES], [s1, s2, s3]: [&StageInputs; 3]) -> bool {
        let same_but_for_the_supply = |s: &StageInputs| {
            s.loading_bits() == s1.loading_bits()
                && s.chain_faults == s1.chain_faults
                && (0..DRIVES).all(|d| s.gear_wear[d].to_bits() == s1.gear_wear[d].to_bits())
        };
        *axes == [[false; 2]; DRIVES]
            && same_but_for_the_supply(s2)
            && same_but_for_the_supply(s3)
            && self.scratch.k[0].iter().zip(&self.state.x).all(|(&k, &x)| {
                // x + c·(−0) is x for every x, x + c·(+0) for every x but −0.
                k == 0.0 && (k.is_sign_negative() || x.to_bits() != (-0.0f64).to_bits())
            })
    }

    /// RMS windows, protection relays and the breaker after a substep.
    #[inline(always)]
    fn protect(&mut self, h: f64, drive_on: [bool; DRIVES], stage: &StageInputs) {
        let tick = self.state.tick;
        for d in 0..DRIVES {
            let m = &self.signals.motor[d];
            let ia = m.stator_alpha_a;
            let ib = -0.5 * ia + 0.866_025_403_784_438_6 * m.stator_beta_a;
            let raw = [ia, ib, -ia - ib];
            let mut rms = [0.0; 3];
            for (p, r) in rms.iter_mut().enumerate() {
                let w = &mut self.state.rms[3 * d + p];
                w.push(raw[p]);
                *r = w.rms();
                self.rms_a[3 * d + p] = *r;
            }
            if let Some((kind, value)) = self.state.relays[d].update(h, rms, raw, drive_on[d]) {
                self.latch_trip(d, kind, value, tick);
            }
        }
        let u = stage.line_voltage_v;
        if u < self.params.breaker.undervoltage_ratio * self.params.supply.line_voltage_v {
            self.state.undervoltage_s += h;
            if self.state.breaker_closed
                && self.state.undervoltage_s >= self.params.breaker.undervoltage_delay_s - 0.5 * h
            {
                self.state.breaker_closed = false;
                for d in 0..DRIVES {
                    self.latch_trip(d, TripKind::Undervoltage, u, tick);
                }
            }
        } else {
            self.state.undervoltage_s = 0.0;
        }
    }

    /// Latches a trip on drive `d` unless one is latched already (the first cause stands).
    fn latch_trip(&mut self, d: usize, kind: TripKind, value: f64, tick: u64) {
        if self.state.trips[d].is_none() {
            self.state.trips[d] = Some(Trip { drive: d as u8, kind, value, tick });
        }
        // A tripped drive must be closed again deliberately by the controller after reset.
        self.state.control.drives[d] = Default::default();
    }

    /// The true values the transducers see, in channel order.
    #[inline(always)]
    fn truth(&self) -> [f64; CHANNELS] {
        let s = &self.signals;
        let head = Plant::chain_offset() + self.plant.chain.head_node();
        let i = |d: usize| self.rms_a[3 * d..3 * d + 3].iter().fold(0.0, |m: f64, &r| m.max(r));
        [
            s.sprocket_torque_nm[0] + s.sprocket_torque_nm[1],
            s.sprocket_torque_nm[AUX_DRIVE],
            self.state.x[head],
            i(0),
            i(1),
            i(2),
        ]
    }

    #[inline(always)]
    fn update_run_state(&mut self) {
        let now = self.now_ns();
        let (drive_on, _) = self.conduction(now);
        let mut commanded_on = false;
        let mut conduct = true;
        for (d, on) in drive_on.iter().enumerate() {
            // In local control a start commands all three drives, even those the sequence has
            // not closed yet: Running waits for the whole sequence.
            let commanded = match self.state.control_mode {
                ControlMode::Local => self.state.sequencer.on,
                ControlMode::Remote => {
                    let (u_s, k) = self.requested(d, now);
                    u_s && k
                }
            };
            if commanded {
                commanded_on = true;
                conduct &= on;
            }
        }
        let head = Plant::chain_offset() + self.plant.chain.head_node();
        let inputs = RunInputs {
            estop: self.state.estop,
            tripped: self.state.trips.iter().any(Option::is_some) || !self.state.breaker_closed,
            commanded_on,
            commanded_conduct: conduct,
            v_n_m_s: self.state.x[head],
            v_ref_m_s: self.v_ref,
        };
        self.state.run_state = self.state.run_state.next(&inputs);
    }

    #[inline(always)]
    fn fill_outputs(&mut self) {
        let now = self.now_ns();
        let (drive_on, _) = self.conduction(now);
        let truth = self.truth();
        let chain_faults = self.chain_faults(now);
        let o = &mut self.outputs;
        let st = &self.state;
        o.tick = st.tick.saturating_sub(1);
        o.t_ns = now;
        o.k_z = st.load.value(now);
        o.v_n_m_s = truth[Channel::Vn as usize];
        o.m_gn_nm = truth[Channel::Mgn as usize];
        o.m_gp_nm = truth[Channel::Mgp as usize];
        for d in 0..DRIVES {
            o.motor_torque_nm[d] = self.signals.motor[d].torque_nm;
            o.current_a[d] = truth[Channel::I0 as usize + d];
            o.motor_speed_rad_s[d] = st.x[drive_state(d, W_M)];
            o.thermal_fraction[d] = st.relays[d].thermal_fraction();
            o.control_voltage_on[d] = match st.control_mode {
                ControlMode::Local => st.sequencer.requests(d, now),
                ControlMode::Remote => st.control.drives[d].control_voltage_on,
            } && !st.estop;
        }
        let chain = &st.x[Plant::chain_offset()..];
        let (fmax, fmin) = if chain_faults.is_none() {
            self.plant.chain.spring_force_range(chain)
        } else {
            // A parted segment carries only what is left of its tension.
            (0..self.plant.chain.nodes())
                .map(|j| self.plant.chain.spring_force(chain, j) * chain_faults.tension_scale(j))
                .fold((f64::NEG_INFINITY, f64::INFINITY), |(hi, lo), f| (hi.max(f), lo.min(f)))
        };
        o.spring_force_max_n = fmax;
        o.spring_force_min_n = fmin;
        o.measured = *self.transducers.held();
        o.truth = truth;
        o.fault_mask = st.faults.active_mask(now);
        o.run_state = st.run_state;
        o.control_mode = st.control_mode;
        o.contactor_closed = drive_on;
        o.trips = st.trips;
        o.estop_latched = st.estop;
        o.breaker_closed = st.breaker_closed;
        o.operator_command = st.operator_command;
        o.controller_request = st.control.operator_request;
        o.numerical_fault = st.numerical_fault;
    }

    /// Applies one command at the current tick boundary.
    fn apply(&mut self, cmd: &Command) -> Verdict {
        match self.try_apply(cmd) {
            Ok(()) => Verdict::Accepted,
            Err(r) => Verdict::Rejected(r),
        }
    }

    fn latched_refusal(&self) -> Option<Refusal> {
        if self.state.estop {
            return Some(Refusal::EStopLatched);
        }
        if let Some(t) = self.state.trips.iter().flatten().next() {
            return Some(Refusal::TripLatched { drive: t.drive });
        }
        None
    }

    /// The local sequencer does not reclose onto running-down motors: their residual flux, out of
    /// phase with the supply, draws more than the short-circuit setting (measured: 2.7–3.3 kA
    /// RMS for restarts 0.2–0.5 s after a stop, 2.2 kA after 1 s, against 2.4 kA). A remote
    /// controller is not stopped: that is its own logic under test.
    /// Only drives that are open now count: one still conducting is not reclosed.
    fn check_restart_lockout(&self, now_ns: u64) -> Result<(), Refusal> {
        let lockout_ns = (self.params.sequencer.restart_lockout_s * 1.0e9).round() as u64;
        let mut free_at = None;
        for d in 0..DRIVES {
            let open = !self.state.conducted[d].iter().any(|&a| a);
            if let (true, Some(last)) = (open, self.state.last_conducted_ns[d]) {
                free_at = free_at.max(Some(last.saturating_add(lockout_ns)));
            }
        }
        match free_at {
            Some(t) if now_ns < t => {
                Err(Refusal::RestartLockout { remaining_s: (t - now_ns) as f64 * 1.0e-9 })
            }
            _ => Ok(()),
        }
    }

    fn try_apply(&mut self, cmd: &Command) -> Result<(), Refusal> {
        let now = self.now_ns();
        match *cmd {
            Command::Start { order } => {
                if let Some(r) = self.latched_refusal() {
                    return Err(r);
                }
                match self.state.control_mode {
                    ControlMode::Local => {
                        if !self.state.sequencer.on {
                            self.check_restart_lockout(now)?;
                            self.state.sequencer.start(now, order);
                        }
                    }
                    ControlMode::Remote => self.state.operator_command = OperatorCommand::Start,
                }
            }
            Command::Stop => match self.state.control_mode {
                ControlMode::Local => self.state.sequencer.stop(),
                ControlMode::Remote => self.state.operator_command = OperatorCommand::Stop,
            },
            Command::EStop => {
                // Like a hard-wired safety chain: everything opens on this very tick.
                self.state.estop = true;
                self.state.breaker_closed = false;
                self.state.sequencer.stop();
                self.state.operator_command = OperatorCommand::None;
                let tick = self.state.tick;
                for d in 0..DRIVES {
                    self.latch_trip(d, TripKind::EStop, 0.0, tick);
                }
            }
            Command::Reset => self.reset(now)?,
            Command::SetLoad { target, ramp_ns } => {
                if !target.is_finite() || !(0.0..=MAX_LOAD).contains(&target) || ramp_ns > MAX_RAMP_NS {
                    return Err(Refusal::InvalidValue);
                }
                self.state.load = self.state.load.retarget(now, target, ramp_ns);
            }
            Command::InjectFault(spec) => {
                spec.validate_for(&self.params).map_err(|_| Refusal::InvalidValue)?;
                self.state.faults.insert(spec);
            }
            Command::ClearFault(kind) => self.state.faults.clear(kind),
            Command::SetControlMode(mode) => self.set_mode(mode, now),
            Command::Control(frame) => {
                if self.state.control_mode != ControlMode::Remote {
                    return Err(Refusal::NotRemoteControl);
                }
                self.state.control = frame;
                // The controller has acted on the operator's command: a start once it closes a
                // drive, a stop once every drive is open (a stop arriving while the frame still
                // closes drives stays shown until the controller opens them).
                let closes = frame.drives.iter().any(|d| d.contactor_closed);
                let acted = match self.state.operator_command {
                    OperatorCommand::Start => closes,
                    OperatorCommand::Stop => !closes,
                    OperatorCommand::None => false,
                };
                if acted {
                    self.state.operator_command = OperatorCommand::None;
                }
            }
            Command::WatchdogExpired => {
                self.state.controller_missing = true;
                let tick = self.state.tick;
                for d in 0..DRIVES {
                    self.latch_trip(d, TripKind::Watchdog, 0.0, tick);
                }
            }
            Command::ControllerAlive => self.state.controller_missing = false,
        }
        Ok(())
    }

    fn set_mode(&mut self, mode: ControlMode, now: u64) {
        if mode == self.state.control_mode {
            return;
        }
        // Bumpless transfer: the new authority starts from what the old one was asking for.
        match mode {
            ControlMode::Remote => {
                for d in 0..DRIVES {
                    let on = self.state.sequencer.requests(d, now);
                    self.state.control.drives[d] =
                        crate::command::DriveRequest { control_voltage_on: on, contactor_closed: on };
                }
            }
            ControlMode::Local => {
                let any =
                    self.state.control.drives.iter().any(|r| r.contactor_closed && r.control_voltage_on);
                if any {
                    self.state.sequencer.start(0, Some(crate::params::StartOrder::AllAtOnce));
                } else {
                    self.state.sequencer.stop();
                }
                self.state.control = ControlFrame::default();
            }
        }
        self.state.operator_command = OperatorCommand::None;
        self.state.control_mode = mode;
    }

    /// Clears the latches if no cause persists (docs/model.md §10); refuses naming the first that does.
    fn reset(&mut self, now: u64) -> Result<(), Refusal> {
        let p = &self.params;
        let low = p.breaker.undervoltage_ratio * p.supply.line_voltage_v;
        for (d, trip) in self.state.trips.iter().enumerate() {
            let Some(t) = trip else { continue };
            let relay = &self.state.relays[d];
            match t.kind {
                TripKind::Overload if relay.thermal_fraction() > p.protection.thermal_reset_fraction => {
                    return Err(Refusal::ThermalStillHot {
                        drive: d as u8,
                        percent_of_trip: 100.0 * relay.thermal_fraction(),
                    });
                }
                TripKind::Asymmetry => {
                    let on = [FaultKind::PhaseLoss, FaultKind::PhaseSag].iter().any(|k| {
                        self.state
                            .faults
                            .get(*k)
                            .is_some_and(|f| f.activation.is_active(now) && f.acts_on_drive(d))
                    });
                    if on {
                        return Err(Refusal::PhaseFaultStillOn { drive: d as u8 });
                    }
                }
                TripKind::Undervoltage if self.bus_voltage(now) < low => {
                    return Err(Refusal::UndervoltageStillPresent { volts: self.bus_voltage(now) });
                }
                TripKind::Watchdog if self.state.controller_missing => {
                    return Err(Refusal::ControllerStillMissing);
                }
                _ => {}
            }
        }
        let s = &mut self.state;
        s.trips = [None; DRIVES];
        s.estop = false;
        s.breaker_closed = true;
        s.undervoltage_s = 0.0;
        s.sequencer.stop();
        s.control = ControlFrame { operator_request: s.control.operator_request, ..Default::default() };
        for r in &mut s.relays {
            r.overcurrent_s = 0.0;
            r.asymmetric_s = 0.0;
        }
        if matches!(s.run_state, RunState::EStop | RunState::Tripped) {
            s.run_state = RunState::Stopped;
        }
        Ok(())
    }

    /// Total motion resistance Σ W_j now (N), for the hand check of docs/model.md §11.
    pub fn total_resistance_n(&self) -> f64 {
        let st = self.stage_at(self.now_ns(), self.state.conducted);
        self.plant.chain.total_resistance(&self.state.x[Plant::chain_offset()..], &st)
    }
}

/// Which classes of fault a table holds: they change only with a command, so each is one flag
/// per tick, and a substep without a fault of a class skips its checks.
#[derive(Debug, Clone, Copy, Default)]
struct FaultClasses {
    /// Whether the table holds any fault.
    any: bool,
    chain: bool,
    contactor: bool,
    transducer: bool,
}

impl FaultClasses {
    fn of(table: &crate::fault::FaultTable) -> Self {
        use FaultKind::*;
        let holds = |kinds: &[FaultKind]| kinds.iter().any(|&k| table.get(k).is_some());
        Self {
            any: table.iter().next().is_some(),
            chain: holds(&[ChainBreak, ChainJam]),
            contactor: holds(&[ContactorWelded, ContactorFailedOpen]),
            transducer: holds(&[SensorStuck, SensorBias, SensorDrift, SensorDropout, SensorSpikes]),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bits(v: &[f64]) -> Vec<u64> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    /// `healthy_stage` is kept from the simulation's making: with an empty fault table, a stage
    /// made from it is the general path's to the bit, at any time and conduction, through S8's
    /// load ramps, and again after a fault has come and gone.
    #[test]
    fn the_healthy_stage_template_is_the_general_paths_stage() {
        let mut sim = Simulation::new(Params::joy_bls(), 1);
        let s8: crate::Scenario = "S8".parse().expect("S8 is a scenario");
        let mut timeline = s8.timeline(sim.tick_ns());
        let fault = crate::fault::parse_fault_arg("U1").expect("U1 parses")[0];
        timeline.push(crate::scenario::TimedCommand { tick: 12_000, command: Command::InjectFault(fault) });
        timeline.push(crate::scenario::TimedCommand { tick: 13_000, command: Command::ClearFault(None) });
        timeline.sort_by_key(|c| c.tick);
        let (mut next, mut compared) = (0, 0);
        for k in 0..40_000u64 {
            let batch: Vec<Command> =
                timeline[next..].iter().take_while(|c| c.tick == k).map(|c| c.command).collect();
            next += batch.len();
            sim.step(&Inputs { commands: &batch });
            if k % 97 == 0 && !sim.fault_classes.any {
                let t = sim.now_ns() + sim.h_ns / 2;
                let (_, axes) = sim.conduction(t);
                assert!(sim.stage_at(t, axes).same_bits(&sim.faulty_stage_at(t, axes)), "tick {k}");
                compared += 1;
            }
        }
        assert!(compared > 390, "{compared} ticks compared: the fault's second is left out, no more");
    }

    /// The substep that `rests` skips is the RK4 step's own result: from the rest before a
    /// start, the integrator's step returns the state, k[0] and the signals to the bit. A second
    /// of ticks (every substep skipped) then leaves the state as it was, and a start ends the
    /// rest.
    #[test]
    fn a_substep_from_an_exact_rest_is_the_identity_that_is_skipped() {
        let mut sim = Simulation::new(Params::joy_bls(), 1);
        let x0 = sim.state.x.clone();
        let axes = [[false; 2]; DRIVES];
        let t = sim.now_ns();
        let [s1, s2, s3] = [t, t + sim.h_ns / 2, t + sim.h_ns].map(|t| sim.stage_at(t, axes));
        assert!(sim.rests(&axes, [&s1, &s2, &s3]), "the initial state is an exact rest");
        let (mut x, mut scratch) = (x0.clone(), sim.scratch.clone());
        let h = sim.h_ns as f64 * 1.0e-9;
        let signals = sim.lanes.step(&sim.plant, &mut x, &mut scratch, h, [&s1, &s2, &s3]).expect("finite");
        assert_eq!(bits(&x), bits(&x0), "the step's new state");
        assert_eq!(bits(&scratch.k[0]), bits(&sim.scratch.k[0]), "the step's end derivative");
        assert_eq!(signals, sim.signals);

        for _ in 0..1000 {
            sim.step(&Inputs { commands: &[] });
        }
        assert_eq!(bits(&sim.state.x), bits(&x0), "a second at rest");

        sim.step(&Inputs { commands: &[Command::Start { order: None }] });
        for _ in 0..1000 {
            sim.step(&Inputs { commands: &[] });
        }
        assert_ne!(bits(&sim.state.x), bits(&x0), "started, the plant moves");
        let t = sim.now_ns();
        let (_, axes) = sim.conduction(t);
        let [s1, s2, s3] = [t, t + sim.h_ns / 2, t + sim.h_ns].map(|t| sim.stage_at(t, axes));
        assert!(!sim.rests(&axes, [&s1, &s2, &s3]), "running is no rest");
    }
}
