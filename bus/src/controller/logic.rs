//! The reference controller's decisions, with no I/O and no clock: everything it knows arrives as
//! `Status`, operator edges and `Sample`s, and every timer runs on sim time (`Sample::sim_time_ns`),
//! so that a lockstep run decides the same at the same tick every time.
//!
//! Three parts, each a few lines below:
//!
//! - **start sequencer**: on the operator's start, close the auxiliary drive (2) first; close the
//!   main drives (0, 1) once its measured current has fallen below
//!   [`Settings::aux_release_ratio`]·I_n *and* [`Settings::main_delay_ns`] have passed, whichever
//!   is later; give up after [`Settings::start_timeout_ns`];
//! - **stop**: on the operator's stop, open everything (the chain runs down);
//! - **load supervisor** on the measured currents: ask the operator to cut the load
//!   ([`REQUEST_CUT_LOAD`]) when a drive stays above I_pn for longer than
//!   [`Settings::cut_load_after_ns`]; keep a thermal image θ per drive like the node's relay,
//!   dθ/dt = (I² − θ)/τ, and open everything at [`Settings::thermal_stop_fraction`]·I_pn², before
//!   the relay trips at I_pn².
//!
//! After an e-stop or a trip it opens everything and waits for the next start.

use crate::wire::{CONTROL_REMOTE, DRIVES, Status};

/// Codes of `Status::run_state` the controller reads.
pub const RUN_RUNNING: u8 = 2;
pub const RUN_TRIPPED: u8 = 4;
pub const RUN_ESTOP: u8 = 5;

/// The auxiliary drive (tail sprocket).
pub const AUX_DRIVE: usize = 2;
/// The main drives (head sprocket).
pub const MAIN_DRIVES: [usize; 2] = [0, 1];

/// Operator-request codes this controller raises (shown in `Status::controller_request`).
pub const REQUEST_NONE: u32 = 0;
/// "Cut the load": a drive's current has stayed above I_pn for longer than
/// [`Settings::cut_load_after_ns`].
pub const REQUEST_CUT_LOAD: u32 = 1;
/// Stopped on the thermal image; a start is refused until every image has cooled below
/// [`Settings::thermal_restart_fraction`].
pub const REQUEST_THERMAL_STOP: u32 = 2;
/// The auxiliary drive's current never fell below the release level: the start was abandoned.
pub const REQUEST_START_FAILED: u32 = 3;

/// The name of an operator-request code, for logs and the HMI.
pub fn request_name(code: u32) -> &'static str {
    match code {
        REQUEST_NONE => "none",
        REQUEST_CUT_LOAD => "cut the load",
        REQUEST_THERMAL_STOP => "stopped on the thermal image, cooling",
        REQUEST_START_FAILED => "start failed: the auxiliary drive did not run up",
        _ => "unknown",
    }
}

/// The controller's settings. [`Settings::default`] matches `configs/joy-bls.toml`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    /// I_n, A.
    pub rated_current_a: f64,
    /// The main drives close once the auxiliary drive's current is below this times I_n.
    pub aux_release_ratio: f64,
    /// … and no sooner than this after the auxiliary drive closed, ns of sim time.
    pub main_delay_ns: u64,
    /// A start whose auxiliary drive has not released by then is abandoned, ns of sim time.
    pub start_timeout_ns: u64,
    /// I_pn, the overload pickup of the relay, A.
    pub overload_pickup_a: f64,
    /// Above I_pn for longer than this raises [`REQUEST_CUT_LOAD`] (and below it for as long
    /// clears it), ns of sim time.
    pub cut_load_after_ns: u64,
    /// τ of the thermal image, s (the relay's `protection.thermal_time_constant_s`).
    pub thermal_tau_s: f64,
    /// Open everything when θ reaches this fraction of I_pn².
    pub thermal_stop_fraction: f64,
    /// Refuse a start while θ is above this fraction of I_pn² (the relay's reset level).
    pub thermal_restart_fraction: f64,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            rated_current_a: 268.0,
            aux_release_ratio: 2.0,
            main_delay_ns: 500_000_000,
            start_timeout_ns: 10_000_000_000,
            overload_pickup_a: 321.6,
            cut_load_after_ns: 2_000_000_000,
            thermal_tau_s: 284.0,
            thermal_stop_fraction: 0.9,
            thermal_restart_fraction: 0.8,
        }
    }
}

/// Where the start sequence is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// Everything open; waiting for the operator's start.
    Idle,
    /// The auxiliary drive is closed since `since_ns` (sim time); the main drives wait.
    AuxOnly { since_ns: u64 },
    /// Every drive is closed.
    AllOn,
}

/// An operator command, from `Status::operator_command` or from the `events` service.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Operator {
    Start,
    Stop,
}

/// Why the controller opened everything.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StopCause {
    Operator,
    /// θ of `drive` reached `fraction` of I_pn².
    Thermal {
        drive: usize,
        fraction: f64,
    },
    StartTimeout,
    /// The node latched a trip or an e-stop.
    Latched,
    /// The node left remote control.
    Local,
}

/// What the controller did, for logs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Action {
    /// Took over what the node's drives were doing (bumpless), at the first status in remote.
    TookOver {
        phase: Phase,
    },
    CloseAux,
    CloseMains {
        aux_current_a: f64,
    },
    OpenAll {
        cause: StopCause,
    },
    /// A start ignored: why.
    StartRefused {
        reason: &'static str,
    },
    /// The operator request changed to `code`.
    Request {
        code: u32,
    },
}

/// The state of the reference controller.
#[derive(Debug, Clone)]
pub struct Logic {
    settings: Settings,
    phase: Phase,
    request: u32,
    /// Thermal image per drive, A².
    theta_a2: [f64; DRIVES],
    /// Sim time of the first sample above I_pn (cut-load timer), and of the first below again.
    above_since_ns: Option<u64>,
    below_since_ns: Option<u64>,
    // What the latest status said.
    seen_status: bool,
    remote: bool,
    latched: bool,
    running: bool,
    operator_level: u32,
    tick_ns: u64,
    /// An operator edge waiting for the next sample.
    pending: Option<Operator>,
    last_sim_ns: Option<u64>,
}

impl Logic {
    pub fn new(settings: Settings) -> Self {
        Self {
            settings,
            phase: Phase::Idle,
            request: REQUEST_NONE,
            theta_a2: [0.0; DRIVES],
            above_since_ns: None,
            below_since_ns: None,
            seen_status: false,
            remote: false,
            latched: false,
            running: false,
            operator_level: 0,
            tick_ns: 1_000_000,
            pending: None,
            last_sim_ns: None,
        }
    }

    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// The operator-request code the controller raises now.
    pub fn request(&self) -> u32 {
        self.request
    }

    /// Whether the node is in remote control (commands are only sent then).
    pub fn remote(&self) -> bool {
        self.remote
    }

    /// Thermal image of drive `d` as a fraction of the relay's trip level I_pn².
    pub fn thermal_fraction(&self, d: usize) -> f64 {
        self.theta_a2[d] / self.pickup_a2()
    }

    fn pickup_a2(&self) -> f64 {
        self.settings.overload_pickup_a * self.settings.overload_pickup_a
    }

    /// Per drive: closed (control voltage on and contactor closed) or open.
    pub fn closed(&self) -> [bool; DRIVES] {
        let mut c = [false; DRIVES];
        match self.phase {
            Phase::Idle => {}
            Phase::AuxOnly { .. } => c[AUX_DRIVE] = true,
            Phase::AllOn => c = [true; DRIVES],
        }
        c
    }

    /// The node's status. The first one in remote control adopts what the drives are doing
    /// (bumpless takeover) and seeds the thermal images from the relay's.
    pub fn on_status(&mut self, s: &Status, out: &mut impl FnMut(Action)) {
        let remote = s.control_mode == CONTROL_REMOTE;
        let first = !self.seen_status;
        self.seen_status = true;
        self.tick_ns = s.tick_ns.max(1);
        self.latched = matches!(s.run_state, RUN_TRIPPED | RUN_ESTOP)
            || s.estop == 1
            || s.drives.iter().any(|d| d.trip_code != 0);
        self.running = s.run_state == RUN_RUNNING;
        if first {
            for (t, d) in self.theta_a2.iter_mut().zip(&s.drives) {
                *t = d.thermal_fraction.max(0.0) * self.settings.overload_pickup_a.powi(2);
            }
        }
        if remote && (first || !self.remote) {
            let closed = |d: usize| s.drives[d].contactor == 1 && s.drives[d].control_voltage == 1;
            self.phase = if !self.latched && (0..DRIVES).all(closed) {
                Phase::AllOn
            } else if !self.latched && closed(AUX_DRIVE) {
                Phase::AuxOnly { since_ns: s.sim_time_ns }
            } else {
                Phase::Idle
            };
            out(Action::TookOver { phase: self.phase });
        }
        if !remote && self.remote && self.phase != Phase::Idle {
            self.phase = Phase::Idle;
            out(Action::OpenAll { cause: StopCause::Local });
        }
        self.remote = remote;
        // The operator's start/stop wait in the status as a level: act on its rising edge (and
        // on one that already waits when the controller connects).
        let level = s.operator_command;
        if level != self.operator_level || first {
            match level {
                1 => self.pending = Some(Operator::Start),
                2 => self.pending = Some(Operator::Stop),
                _ => {}
            }
        }
        self.operator_level = level;
        if self.latched && self.phase != Phase::Idle {
            self.phase = Phase::Idle;
            out(Action::OpenAll { cause: StopCause::Latched });
        }
    }

    /// An operator command seen on the `events` service (the edge of the same press that
    /// `Status::operator_command` shows as a level).
    pub fn on_operator(&mut self, op: Operator) {
        self.pending = Some(op);
    }

    /// One sample: integrate the thermal images, then sequence and supervise.
    pub fn on_sample(&mut self, sim_time_ns: u64, currents_a: [f64; DRIVES], out: &mut impl FnMut(Action)) {
        let dt_s = match self.last_sim_ns {
            Some(t) if sim_time_ns > t => (sim_time_ns - t) as f64 * 1e-9,
            Some(_) => 0.0,
            None => self.tick_ns as f64 * 1e-9,
        };
        self.last_sim_ns = Some(sim_time_ns);
        let s = self.settings;
        for (t, i) in self.theta_a2.iter_mut().zip(currents_a) {
            let i = if i.is_finite() { i } else { 0.0 };
            *t += dt_s * (i * i - *t) / s.thermal_tau_s;
        }

        // In local control the node's own sequencer obeys the operator: nothing to do here.
        let op = self.pending.take();
        if !self.remote {
            return;
        }
        if let Some(op) = op {
            self.operator(op, out);
        }

        // Start sequencer: the main drives follow the auxiliary one.
        if let Phase::AuxOnly { since_ns } = self.phase {
            let elapsed = sim_time_ns.saturating_sub(since_ns);
            let aux = currents_a[AUX_DRIVE];
            if elapsed >= s.main_delay_ns && aux < s.aux_release_ratio * s.rated_current_a {
                self.phase = Phase::AllOn;
                out(Action::CloseMains { aux_current_a: aux });
            } else if elapsed >= s.start_timeout_ns {
                self.open_all(StopCause::StartTimeout, out);
                self.set_request(REQUEST_START_FAILED, out);
            }
        }

        // Load supervisor, 1: the thermal image stops before the relay would trip.
        let pickup_a2 = self.pickup_a2();
        let (hot, theta) = self
            .theta_a2
            .iter()
            .enumerate()
            .fold((0, 0.0), |(bd, bt), (d, t)| if *t > bt { (d, *t) } else { (bd, bt) });
        if self.phase != Phase::Idle && theta >= s.thermal_stop_fraction * pickup_a2 {
            self.open_all(StopCause::Thermal { drive: hot, fraction: theta / pickup_a2 }, out);
            self.set_request(REQUEST_THERMAL_STOP, out);
        } else if self.request == REQUEST_THERMAL_STOP && theta < s.thermal_restart_fraction * pickup_a2 {
            self.set_request(REQUEST_NONE, out);
        }

        // Load supervisor, 2: above I_pn for too long asks the operator to cut the load.
        let above = currents_a.iter().any(|i| *i > s.overload_pickup_a);
        let supervised = self.phase == Phase::AllOn && self.running;
        if supervised && above {
            self.below_since_ns = None;
            let since = *self.above_since_ns.get_or_insert(sim_time_ns);
            if sim_time_ns - since > s.cut_load_after_ns && self.request == REQUEST_NONE {
                self.set_request(REQUEST_CUT_LOAD, out);
            }
        } else {
            self.above_since_ns = None;
            if self.request == REQUEST_CUT_LOAD {
                let since = *self.below_since_ns.get_or_insert(sim_time_ns);
                if sim_time_ns - since > s.cut_load_after_ns {
                    self.below_since_ns = None;
                    self.set_request(REQUEST_NONE, out);
                }
            }
        }
    }

    fn operator(&mut self, op: Operator, out: &mut impl FnMut(Action)) {
        match op {
            Operator::Stop => {
                if self.phase != Phase::Idle {
                    self.open_all(StopCause::Operator, out);
                }
            }
            Operator::Start => {
                if self.phase != Phase::Idle {
                    return;
                }
                let pickup_a2 = self.pickup_a2();
                let reason = if self.latched {
                    Some("a trip or e-stop is latched: reset first")
                } else if self
                    .theta_a2
                    .iter()
                    .any(|t| *t > self.settings.thermal_restart_fraction * pickup_a2)
                {
                    Some("a thermal image is still above its restart level")
                } else {
                    None
                };
                match reason {
                    Some(reason) => out(Action::StartRefused { reason }),
                    None => {
                        if self.request == REQUEST_START_FAILED {
                            self.set_request(REQUEST_NONE, out);
                        }
                        // Stamped with the first sample after the close is sent: the command
                        // takes effect at the next tick.
                        self.phase = Phase::AuxOnly { since_ns: self.last_sim_ns.unwrap_or(0) };
                        out(Action::CloseAux);
                    }
                }
            }
        }
    }

    fn open_all(&mut self, cause: StopCause, out: &mut impl FnMut(Action)) {
        self.phase = Phase::Idle;
        self.above_since_ns = None;
        out(Action::OpenAll { cause });
    }

    fn set_request(&mut self, code: u32, out: &mut impl FnMut(Action)) {
        if self.request != code {
            self.request = code;
            out(Action::Request { code });
        }
    }
}

#[cfg(test)]
#[path = "logic_tests.rs"]
mod tests;
