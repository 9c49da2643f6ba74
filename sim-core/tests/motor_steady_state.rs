//! The dynamic flux model of `plant::motor`, held at a fixed slip on the balanced supply, settles
//! to the torque and current of the steady-state equivalent circuit (docs/model.md §3).

use sim_core::Params;
use sim_core::equivalent_circuit::{self, OperatingPoint};
use sim_core::plant::motor::MotorModel;
use sim_core::plant::supply::{peak_phase_voltage, space_vector};
use std::f64::consts::PI;
use std::path::Path;

/// RK4 step (s).
const H_S: f64 = 1.0e-4;
/// Settling time before the measurement (s).
const SETTLE_S: f64 = 2.0;
/// Supply cycles averaged for the measurement.
const MEASURE_CYCLES: usize = 5;

/// Steady torque (N·m, mean) and stator current (A RMS) of the dynamic model at `slip`.
struct Measured {
    torque_nm: f64,
    current_a: f64,
    /// RMS of phase a, i_a = i_α, over the same cycles (A).
    phase_a_current_a: f64,
    /// Largest deviation of one cycle's mean torque from the mean over all measured cycles,
    /// relative: small when the model has settled.
    torque_spread: f64,
}

fn simulate(params: &Params, slip: f64) -> Measured {
    let motor = MotorModel::new(&params.motor);
    let f = params.supply.frequency_hz;
    let omega_sync = equivalent_circuit::synchronous_speed_rad_s(&params.motor, &params.supply);
    let omega_m = (1.0 - slip) * omega_sync;
    let u_m = peak_phase_voltage(params.supply.line_voltage_v);
    let steps_per_cycle = (1.0 / (f * H_S)).round() as usize;
    let settle_steps = (SETTLE_S / H_S).round() as usize;

    let voltage = |t: f64| {
        let th = 2.0 * PI * f * t;
        space_vector(libm::sin(th), libm::cos(th), u_m, [1.0; 3])
    };
    let deriv =
        |psi: &[f64; 6], t: f64, d: &mut [f64; 6]| motor.derivatives(psi, omega_m, voltage(t), [true; 2], d);

    let mut psi = [0.0f64; 6];
    let (mut k1, mut k2, mut k3, mut k4) = ([0.0; 6], [0.0; 6], [0.0; 6], [0.0; 6]);
    let mut stage = [0.0; 6];
    let mut cycle_torque = [0.0; MEASURE_CYCLES];
    let (mut sum_i2, mut sum_ia2) = (0.0, 0.0);
    let total = settle_steps + MEASURE_CYCLES * steps_per_cycle;
    for n in 0..total {
        let t = n as f64 * H_S;
        let out = deriv(&psi, t, &mut k1);
        if n >= settle_steps {
            // Samples at the start of each step: a whole number of cycles, rectangle rule.
            let m = n - settle_steps;
            cycle_torque[m / steps_per_cycle] += out.torque_nm / steps_per_cycle as f64;
            let (ia, ib) = (out.stator_alpha_a, out.stator_beta_a);
            sum_i2 += ia * ia + ib * ib;
            sum_ia2 += ia * ia;
        }
        for i in 0..6 {
            stage[i] = psi[i] + 0.5 * H_S * k1[i];
        }
        deriv(&stage, t + 0.5 * H_S, &mut k2);
        for i in 0..6 {
            stage[i] = psi[i] + 0.5 * H_S * k2[i];
        }
        deriv(&stage, t + 0.5 * H_S, &mut k3);
        for i in 0..6 {
            stage[i] = psi[i] + H_S * k3[i];
        }
        deriv(&stage, t + H_S, &mut k4);
        for i in 0..6 {
            psi[i] += H_S / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }
    let samples = (MEASURE_CYCLES * steps_per_cycle) as f64;
    let torque_nm = cycle_torque.iter().sum::<f64>() / MEASURE_CYCLES as f64;
    let torque_spread = cycle_torque.iter().map(|t| ((t - torque_nm) / torque_nm).abs()).fold(0.0, f64::max);
    Measured {
        torque_nm,
        // Amplitude-invariant: |i_s| is the phase peak, so RMS = √(mean |i_s|² / 2).
        current_a: (sum_i2 / samples / 2.0).sqrt(),
        phase_a_current_a: (sum_ia2 / samples).sqrt(),
        torque_spread,
    }
}

fn assert_within(what: &str, got: f64, want: f64, rel: f64) {
    let dev = (got - want) / want;
    assert!(dev.abs() <= rel, "{what}: {got} vs {want} ({:+.3} %)", 100.0 * dev);
}

fn check_settles_to_circuit(params: &Params, slip: f64) -> (Measured, OperatingPoint) {
    let measured = simulate(params, slip);
    let circuit = equivalent_circuit::operating_point(&params.motor, &params.supply, slip);
    assert!(measured.torque_spread < 1e-4, "not settled at s = {slip}: {}", measured.torque_spread);
    assert_within(&format!("torque at s = {slip}"), measured.torque_nm, circuit.torque_nm, 0.005);
    assert_within(&format!("current at s = {slip}"), measured.current_a, circuit.current_a, 0.005);
    assert_within(
        &format!("phase-a current at s = {slip}"),
        measured.phase_a_current_a,
        circuit.current_a,
        0.005,
    );
    (measured, circuit)
}

#[test]
fn double_cage_settles_to_equivalent_circuit_at_rated_slip() {
    let params = Params::joy_bls();
    let (m, _) = check_settles_to_circuit(&params, 0.01);
    // And both agree with docs/model.md's check (1290 N·m, 269 A) to 1 %.
    assert_within("rated torque", m.torque_nm, 1290.0, 0.01);
    assert_within("rated current", m.current_a, 269.0, 0.01);
}

#[test]
fn double_cage_settles_to_equivalent_circuit_near_breakdown() {
    check_settles_to_circuit(&Params::joy_bls(), 0.03);
}

#[test]
fn paper_single_cage_settles_to_equivalent_circuit() {
    let path = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../configs/joy-bls-paper.toml"));
    let params = sim_core::params::load_params(path, &[]).expect("paper preset loads");
    assert_eq!(params.motor.rotor_cages, 1);
    let (m, c) = check_settles_to_circuit(&params, params.motor.rated_slip);
    // docs/model.md §3: Table 3's printed values give only about 85 N·m at the rated slip.
    assert_within("paper rated torque", m.torque_nm, 85.0, 0.10);
    assert_within("paper rated torque (circuit)", c.torque_nm, 85.0, 0.10);
}
