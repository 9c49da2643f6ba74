//! One build of sim-core behind a C function: the 40 s S8 run of `model_run` (healthy, seed 1),
//! optionally hashing every output row as `model_run` does. `scripts/model-pair.sh` compiles this
//! file once per commit into a shared library, and `pair.py` loads several of them into one
//! process and times them in turn: the host's speed, which wanders from second to second on a
//! shared VM, is then the same for each build's runs.
use sim_core::outputs::Outputs;
use sim_core::{Command, Inputs, Params, Scenario, Simulation};

/// FNV-1a over the bits of one row's outputs, in `model_run`'s order.
fn hash_row(h: &mut u64, o: &Outputs) {
    let mut w = |x: u64| {
        for b in x.to_le_bytes() {
            *h = (*h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3);
        }
    };
    for x in [o.k_z, o.v_n_m_s, o.m_gn_nm, o.m_gp_nm, o.spring_force_max_n, o.spring_force_min_n] {
        w(x.to_bits());
    }
    for d in 0..3 {
        for x in [o.motor_torque_nm[d], o.current_a[d], o.motor_speed_rad_s[d], o.thermal_fraction[d]] {
            w(x.to_bits());
        }
        w(u64::from(o.contactor_closed[d]));
        w(o.trips[d].map_or(0, |t| t.tick + 1));
    }
    for x in o.measured.iter().chain(o.truth.iter()) {
        w(x.to_bits());
    }
    w(u64::from(o.fault_mask));
    w(u64::from(o.numerical_fault));
}

/// The 40 s S8 run; returns the row hash when `hashing`, else the FNV offset basis.
#[unsafe(no_mangle)]
pub extern "C" fn run_s8(hashing: bool) -> u64 {
    let params = Params::joy_bls();
    let scenario: Scenario = "S8".parse().unwrap();
    let mut sim = Simulation::new(params, 1);
    let mut timeline = scenario.timeline(sim.tick_ns());
    timeline.sort_by_key(|c| c.tick);
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    let mut next = 0;
    let mut batch: Vec<Command> = Vec::with_capacity(timeline.len());
    for k in 0..40_000u64 {
        batch.clear();
        while next < timeline.len() && timeline[next].tick == k {
            batch.push(timeline[next].command);
            next += 1;
        }
        let o = sim.step(&Inputs { commands: &batch });
        if hashing {
            hash_row(&mut h, o);
        } else {
            std::hint::black_box(o.v_n_m_s);
        }
    }
    h
}
