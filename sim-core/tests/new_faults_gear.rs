//! Gear wear (GW, docs/model.md §13) against its closed form: on a drive running at a steady
//! speed v, the torque into its sprocket ripples at the output mesh's frequency
//! f_m = z_m·v/(2π·r), with the amplitude a·M̄ (a the fault's magnitude, M̄ the mean torque),
//! so in proportion to the magnitude; the other drives feel it only through the chain.

mod common;

use common::*;
use sim_core::command::{Refusal, Verdict};
use sim_core::fault::parse_fault_arg;
use sim_core::{Command, FaultKind, FaultSpec, Outputs, Params};

/// Settled at full load (S5) from here on (s); the window runs from here.
const FROM_S: f64 = 16.0;
/// The window's length (s): 0.25 Hz lines.
const WINDOW_S: f64 = 4.0;

fn gear_wear(drives: u8, magnitude: f64) -> FaultSpec {
    let mut f = FaultSpec::new(FaultKind::GearWear, 10_000_000_000);
    f.drive_mask = drives;
    f.magnitude = magnitude;
    f
}

/// S5 without noise, with `faults`, over the window.
fn window(faults: &[FaultSpec]) -> Vec<Outputs> {
    let mut p = Params::joy_bls();
    p.transducers.noise_enabled = false;
    let mut pl = Player::new(p, 1, Some("S5"), faults);
    pl.run((FROM_S * 1000.0) as u64, |o| assert!(!o.numerical_fault && o.trips.iter().all(Option::is_none)));
    pl.collect((WINDOW_S * 1000.0) as u64)
}

/// The amplitude of x's component at `f_hz` over samples 1 ms apart, after removing the mean
/// and the linear trend (a one-bin DFT).
fn amplitude_at(x: &[f64], f_hz: f64) -> f64 {
    let n = x.len() as f64;
    let (mean_k, mean_x) = ((n - 1.0) / 2.0, x.iter().sum::<f64>() / n);
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for (k, v) in x.iter().enumerate() {
        sxy += (k as f64 - mean_k) * (v - mean_x);
        sxx += (k as f64 - mean_k).powi(2);
    }
    let slope = sxy / sxx;
    let (mut re, mut im) = (0.0, 0.0);
    for (k, v) in x.iter().enumerate() {
        let d = v - mean_x - slope * (k as f64 - mean_k);
        let ph = 2.0 * std::f64::consts::PI * f_hz * k as f64 * 1.0e-3;
        re += d * ph.cos();
        im += d * ph.sin();
    }
    2.0 * (re * re + im * im).sqrt() / n
}

/// The strongest line of x between 1 and 450 Hz on a 0.25 Hz grid: (frequency, amplitude).
fn peak(x: &[f64]) -> (f64, f64) {
    (4..=1800)
        .map(|k| k as f64 * 0.25)
        .map(|f| (f, amplitude_at(x, f)))
        .fold((0.0, 0.0), |best, c| if c.1 > best.1 { c } else { best })
}

fn series(outs: &[Outputs], f: impl Fn(&Outputs) -> f64) -> Vec<f64> {
    outs.iter().map(f).collect()
}

/// The mesh frequency at the window's mean chain speed (Hz).
fn mesh_hz(outs: &[Outputs]) -> f64 {
    let p = Params::joy_bls();
    let v = mean_over(outs, 0.0, f64::MAX, |o| o.v_n_m_s);
    f64::from(p.gearbox.mesh_teeth) * v / (2.0 * std::f64::consts::PI * p.gearbox.sprocket_radius_m)
}

#[test]
fn the_tail_torque_ripples_at_the_mesh_frequency_in_proportion_to_the_magnitude() {
    let healthy = window(&[]);
    let f_m = mesh_hz(&healthy);
    let m_gp = mean_over(&healthy, 0.0, f64::MAX, |o| o.m_gp_nm);
    let base = amplitude_at(&series(&healthy, |o| o.m_gp_nm), f_m);
    println!("healthy: f_m = {f_m:.3} Hz, M̄_gp = {m_gp:.0} N·m, its line at f_m {base:.3} N·m");
    let mut per_unit = Vec::new();
    for a in [0.05, 0.1, 0.2] {
        let worn = window(&[gear_wear(0b100, a)]);
        let gp = series(&worn, |o| o.m_gp_nm);
        let (f_peak, a_peak) = peak(&gp);
        let ripple = amplitude_at(&gp, f_m);
        let head = amplitude_at(&series(&worn, |o| o.m_gn_nm), f_m);
        println!(
            "GW:d2={a}: M_gp peak {a_peak:.1} N·m at {f_peak:.2} Hz; at f_m {ripple:.1} N·m = \
             {:.4}·a·M̄_gp; M_gn at f_m {head:.2} N·m",
            ripple / (a * m_gp)
        );
        assert!((f_peak - f_m).abs() <= 0.25, "a = {a}: peak at {f_peak} Hz, mesh {f_m} Hz");
        // a·M̄ from the mesh itself; the shaft's answer to the sprocket's speed ripple adds
        // about 2 % in phase (docs/model.md §13).
        assert!((ripple / (a * m_gp) - 1.0).abs() < 0.05, "a = {a}: {ripple} N·m vs a·M̄ {}", a * m_gp);
        // The head drives feel the tail's gears only through 250 m of chain.
        assert!(head < 1.0e-3 * ripple, "a = {a}: M_gn's line {head} N·m");
        per_unit.push(ripple / (a * m_gp));
    }
    assert!(base < 1.0e-4 * per_unit[0] * 0.05 * m_gp, "healthy line at f_m {base} N·m");
    // Proportional to the magnitude: the same ripple per unit of a at 0.05, 0.1 and 0.2.
    for k in &per_unit[1..] {
        assert!((k / per_unit[0] - 1.0).abs() < 1.0e-3, "per unit of a: {per_unit:?}");
    }
}

#[test]
fn on_a_head_drive_the_head_torque_ripples_and_the_tail_keeps_its_own() {
    let healthy = window(&[]);
    let worn = window(&[gear_wear(0b001, 0.1)]);
    let f_m = mesh_hz(&healthy);
    // M_gn is the sum of drives 0 and 1, which share the head sprocket's load about equally.
    let half_gn = 0.5 * mean_over(&healthy, 0.0, f64::MAX, |o| o.m_gn_nm);
    let gn = series(&worn, |o| o.m_gn_nm);
    let (f_peak, _) = peak(&gn);
    let ripple = amplitude_at(&gn, f_m);
    let tail = amplitude_at(&series(&worn, |o| o.m_gp_nm), f_m);
    println!(
        "GW:d0=0.1: M_gn at f_m {ripple:.1} N·m = {:.4}·a·M̄_gn/2; M_gp {tail:.2} N·m",
        ripple / (0.1 * half_gn)
    );
    assert!((f_peak - f_m).abs() <= 0.25, "peak at {f_peak} Hz, mesh {f_m} Hz");
    assert!((ripple / (0.1 * half_gn) - 1.0).abs() < 0.05, "{ripple} N·m vs {}", 0.1 * half_gn);
    assert!(tail < 1.0e-3 * ripple, "M_gp's line {tail} N·m");
    // The tail drive's own torque moves only as the chain passes the head's ripple on.
    let (h, w) = (series(&healthy, |o| o.motor_torque_nm[2]), series(&worn, |o| o.motor_torque_nm[2]));
    let worst = h.iter().zip(&w).map(|(a, b)| (a - b).abs() / a.abs()).fold(0.0, f64::max);
    assert!(worst < 1.0e-3, "tail motor torque moved by {worst:.2e} of itself");
}

#[test]
fn before_its_onset_gear_wear_changes_no_bit() {
    let onset_ticks = 10 * TICKS_PER_S;
    let healthy = Player::scenario("S5", 1).collect(onset_ticks);
    let worn = Player::new(Params::joy_bls(), 1, Some("S5"), &[gear_wear(0b111, 0.5)]).collect(onset_ticks);
    // The last row, at t = onset, shows the torque the fault already acts on.
    for (h, w) in healthy.iter().zip(&worn).filter(|(h, _)| h.t_ns < 10_000_000_000) {
        assert!(differing_floats(h, w).is_empty(), "tick {}: {:?}", h.tick, differing_floats(h, w));
        assert_eq!(discrete(h, true), discrete(w, true));
    }
}

#[test]
fn a_bad_target_is_refused_in_one_line() {
    for (text, want) in [
        ("GW:v_n", "GW target `v_n` invalid: expected d<drives>"),
        ("GW:d7", "GW target `d7` invalid: expected d<drives>"),
        ("GW:upper:10m", "GW target `upper:10m` invalid: expected d<drives>"),
        ("GW:d1=0.9", "GW magnitude 0.9 out of range: allowed 0 ≤ x ≤ 0.5"),
    ] {
        let e = parse_fault_arg(text).unwrap_err().to_string();
        assert!(e.starts_with(want) && !e.contains('\n'), "{text}: {e}");
    }
    assert_eq!(parse_fault_arg("GW:d02=0.2@3s").unwrap()[0].label(), "GW:d02");
    // A spec built by hand (the bus, a gateway) with no such drive is refused by the model.
    let mut pl = Player::new(Params::joy_bls(), 1, None, &[]);
    let o = pl.step_with(&[Command::InjectFault(gear_wear(0b1000, 0.1))]);
    assert_eq!(o.verdicts(), [Verdict::Rejected(Refusal::InvalidValue)]);
    assert_eq!(pl.sim.faults().get(FaultKind::GearWear), None);
}
