mod common;
use common::*;
use sim_core::*;
use sim_core::params::StartOrder;

#[test]
fn explore_lock() {
    // brief's suggestion: chain blocked
    let mut p = Params::joy_bls();
    p.resistance.friction_a = 10.0;
    let mut pl = Player::new(p.clone(), 1, None, &[]);
    pl.step_with(&[Command::SetLoad { target: 2.0, ramp_ns: 0 }, Command::Start { order: Some(StartOrder::AllAtOnce) }]);
    let outs = pl.collect(20_000);
    for k in [100, 1000, 5000, 19000] { let o = &outs[k]; println!("blocked t={:.3} v {:.4} i {:.0?} w {:.1?} th {:.3?}", o.t_ns as f64*1e-9, o.v_n_m_s, o.current_a, o.motor_speed_rad_s, o.thermal_fraction); }
    // locked rotor: clamp
    let mut p = Params::joy_bls();
    p.motor.rotor_inertia_kg_m2 = 1000.0;
    let mut sim = Simulation::new(p.clone(), 1);
    sim.step(&Inputs { commands: &[Command::Start { order: Some(StartOrder::AllAtOnce) }] });
    let mut sumsq = 0.0; let mut n = 0; let mut trip = None; let mut wmax: f64 = 0.0;
    for _ in 0..20_000 {
        let mut st = sim.state().clone();
        for d in 0..3 { wmax = wmax.max(st.x[d*10+6]); st.x[d * 10 + 6] = 0.0; }
        sim = Simulation::from_state(p.clone(), 1, st);
        let o = sim.step(&Inputs::default());
        if o.contactor_closed[0] { sumsq += o.current_a[0].powi(2); n += 1; }
        if let Some(t) = o.trips[0] { trip = Some((t, o.t_ns)); break; }
        if o.tick % 2000 == 0 { println!("locked t={:.3} i {:.0?} w {:.4?} th {:.3?}", o.t_ns as f64*1e-9, o.current_a, o.motor_speed_rad_s, o.thermal_fraction); }
    }
    let ieff = (sumsq / n as f64).sqrt();
    let want = -284.0 * (1.0 - (321.6 / ieff).powi(2)).ln();
    println!("locked trip {trip:?} ieff {ieff:.1} want {want:.3} wmax {wmax}");
    // phase loss
    let mut pl = Player::scenario("S1", 1);
    pl.run(5000, |_| {});
    let mut f = FaultSpec::new(FaultKind::PhaseLoss, 5_000_000_000); f.drive_mask = 1;
    pl.step_with(&[Command::InjectFault(f)]);
    let outs = pl.collect(3000);
    let t = outs.iter().find(|o| o.trips.iter().any(|t| t.is_some())).unwrap();
    println!("phase loss trip at {} {:?} i {:.0?}", t.t_ns as f64*1e-9, t.trips, t.current_a);
    for k in [10, 100, 500, 990] { let o=&outs[k]; println!(" t {:.3} i {:.0?} w {:.1?} v {:.3}", o.t_ns as f64*1e-9, o.current_a, o.motor_speed_rad_s, o.v_n_m_s); }
    let o = pl.step_with(&[Command::Reset]); println!("{:?}", o.verdicts());
    let o = pl.step_with(&[Command::ClearFault(Some(FaultKind::PhaseLoss)), Command::Reset]); println!("{:?} {:?}", o.verdicts(), o.trips);
}
