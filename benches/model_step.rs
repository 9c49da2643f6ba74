//! Criterion benchmark: one control tick (2 RK4 substeps) of the loaded conveyor at N = 25,
//! against a baseline in the same run: one derivative evaluation, so the ratio shows the
//! overhead of switchgear, sampling and outputs around the integrator.

use criterion::{Criterion, criterion_group, criterion_main};
use sim_core::{Command, Inputs, Params, Simulation};
use std::hint::black_box;

fn loaded_running_sim() -> Simulation {
    let mut sim = Simulation::new(Params::joy_bls(), 1);
    let start = [Command::Start { order: None }, Command::SetLoad { target: 1.0, ramp_ns: 0 }];
    sim.step(&Inputs { commands: &start });
    for _ in 0..3000 {
        sim.step(&Inputs::default());
    }
    sim
}

fn bench(c: &mut Criterion) {
    let mut sim = loaded_running_sim();
    c.bench_function("tick (2 × RK4 at h = 0.5 ms, N = 25)", |b| {
        b.iter(|| black_box(sim.step(&Inputs::default()).v_n_m_s))
    });
    let sim = loaded_running_sim();
    let x = sim.plant_state().to_vec();
    let mut dx = vec![0.0; x.len()];
    let stage = sim_core::plant::StageInputs {
        supply_sin_cos: sim_core::plant::supply::sin_cos(0.3),
        line_voltage_v: 500.0,
        phase_scale: [[1.0; 3]; 3],
        conducts: [[true; 2]; 3],
        k_z: 1.0,
        friction_lower: 0.3,
        material_kg_per_m: 461.54,
        chain_faults: Default::default(),
        gear_wear: [0.0; 3],
    };
    c.bench_function("baseline: one plant derivative", |b| {
        b.iter(|| {
            sim.plant().derivatives(black_box(&x), &mut dx, &stage);
            black_box(dx[0])
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
