//! The process image: everything a gateway serves, read from the node's latest `Sample`, `Truth`
//! and `Status`. This is the one place that reads wire fields; every protocol reads [`Image`].
//!
//! Names are the batch CSV's unit-suffixed column names (`v_n_m_s`, `i0_meas_a`, …).

use bus::wire::{DRIVES, FAULT_SLOTS, FaultLabel, P99, Sample, Status, Truth};

/// Trip causes in wire-code order (`trip_code` 1 = `short_circuit` …).
pub const TRIP_CAUSES: [&str; 6] =
    ["short_circuit", "overload", "asymmetry", "estop", "undervoltage", "watchdog"];

/// The latest published state of the node, as a gateway serves it.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Image {
    /// Whether a sample, a truth and a status have all arrived at least once.
    pub complete: bool,
    /// Tick of the newest sample.
    pub tick: u64,
    /// CLOCK_MONOTONIC at the newest sample's publication by the node, ns.
    pub sample_wall_time_ns: u64,
    /// Measured channels (the transducers), in their units.
    pub v_n_meas_m_s: f64,
    pub m_gn_meas_nm: f64,
    pub m_gp_meas_nm: f64,
    pub i_meas_a: [f64; DRIVES],
    /// True (noise-free) channels.
    pub v_n_m_s: f64,
    pub m_gn_nm: f64,
    pub m_gp_nm: f64,
    pub i_a: [f64; DRIVES],
    pub w_rad_s: [f64; DRIVES],
    pub me_nm: [f64; DRIVES],
    pub f_max_n: f64,
    pub f_min_n: f64,
    pub k_z: f64,
    /// `RunState` code: 0 stopped, 1 starting, 2 running, 3 stopping, 4 tripped, 5 e-stop.
    pub run_state: u8,
    pub control_mode: u8,
    pub operator_command: u32,
    pub controller_request: u32,
    pub fault_mask: u32,
    pub trip_code: [u8; DRIVES],
    pub contactor: [bool; DRIVES],
    pub control_voltage: [bool; DRIVES],
    pub estop_latched: bool,
    pub breaker_closed: bool,
    pub controller_alive: bool,
    pub numerical_fault: bool,
    /// Thermal image of each drive as a fraction of its trip level.
    pub thermal_fraction: [f64; DRIVES],
    /// The loop's wake-up lateness p99 over the run so far, ns.
    pub lateness_p99_ns: u64,
    /// Deadlines the loop skipped, and ticks whose work overran the period.
    pub misses: u64,
    pub overruns: u64,
    /// The truth labels (indexed by `FaultKind::index`; `kind` 0 = empty slot).
    pub faults: [FaultLabel; FAULT_SLOTS],
}

impl Image {
    pub fn set_sample(&mut self, s: &Sample) {
        self.tick = s.tick;
        self.sample_wall_time_ns = s.wall_time_ns;
        self.v_n_meas_m_s = s.v_n_m_s;
        self.m_gn_meas_nm = s.m_gn_nm;
        self.m_gp_meas_nm = s.m_gp_nm;
        self.i_meas_a = [s.i0_a, s.i1_a, s.i2_a];
    }

    pub fn set_truth(&mut self, t: &Truth) {
        self.v_n_m_s = t.v_n_m_s;
        self.m_gn_nm = t.m_gn_nm;
        self.m_gp_nm = t.m_gp_nm;
        self.i_a = [t.i0_a, t.i1_a, t.i2_a];
        self.me_nm = [t.me0_nm, t.me1_nm, t.me2_nm];
        self.w_rad_s = [t.w0_rad_s, t.w1_rad_s, t.w2_rad_s];
        self.f_max_n = t.f_max_n;
        self.f_min_n = t.f_min_n;
        self.k_z = t.k_z;
        self.faults = t.faults;
    }

    pub fn set_status(&mut self, s: &Status) {
        self.run_state = s.run_state;
        self.control_mode = s.control_mode;
        self.operator_command = s.operator_command;
        self.controller_request = s.controller_request;
        self.fault_mask = s.fault_mask;
        self.estop_latched = s.estop == 1;
        self.breaker_closed = s.breaker_closed == 1;
        self.controller_alive = s.controller_alive == 1;
        self.numerical_fault = s.numerical_fault == 1;
        self.lateness_p99_ns = s.health.lateness_ns[P99];
        self.misses = s.health.misses;
        self.overruns = s.health.overruns;
        for (d, x) in s.drives.iter().enumerate() {
            self.thermal_fraction[d] = x.thermal_fraction;
            self.trip_code[d] = x.trip_code;
            self.contactor[d] = x.contactor == 1;
            self.control_voltage[d] = x.control_voltage == 1;
        }
    }

    /// Whether any drive has tripped with cause `code` (1-based wire code).
    pub fn tripped_with(&self, code: u8) -> bool {
        self.trip_code.contains(&code)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trip_cause_names_follow_the_wire_codes() {
        for (i, name) in TRIP_CAUSES.iter().enumerate() {
            let kind = bus::catalog::TripKind::from_code(i as u8 + 1).expect("a code");
            assert_eq!(kind.name(), *name);
        }
        assert!(bus::catalog::TripKind::from_code(TRIP_CAUSES.len() as u8 + 1).is_none());
    }

    #[test]
    fn the_image_takes_each_payload_apart() {
        let mut im = Image::default();
        im.set_sample(&Sample { tick: 7, v_n_m_s: 1.1, i2_a: 30.0, ..Default::default() });
        let mut st = Status { estop: 1, ..Default::default() };
        st.drives[1].contactor = 1;
        st.drives[2].trip_code = 6;
        im.set_status(&st);
        assert_eq!((im.tick, im.v_n_meas_m_s, im.i_meas_a[2]), (7, 1.1, 30.0));
        assert!(im.estop_latched && im.contactor[1] && !im.contactor[0]);
        assert!(im.tripped_with(6) && !im.tripped_with(1));
    }
}
