mod common;
use common::*;
use sim_core::*;
use sim_core::params::OverloadModel;

#[test]
fn explore() {
    let p = Params::joy_bls();
    let vr = v_ref(&p);
    for s in ["S1", "S5", "S7"] {
        let mut pl = Player::scenario(s, 1);
        let outs = pl.collect(40_000);
        let t90 = first_time(&outs, 1.0, |o| o.v_n_m_s >= 0.9 * vr);
        let peak: f64 = outs.iter().take(4000).map(|o| o.motor_torque_nm[0]).fold(0.0, f64::max);
        let mean2 = mean_over(&outs, 1.0, 3.0, |o| o.motor_torque_nm.iter().sum::<f64>());
        let mgn2 = mean_over(&outs, 1.0, 3.0, |o| o.m_gn_nm);
        let ipk: f64 = outs.iter().map(|o| o.current_a[0].max(o.current_a[1]).max(o.current_a[2])).fold(0.0, f64::max);
        let imax_after: f64 = outs.iter().filter(|o| o.t_ns >= 2_500_000_000).map(|o| o.current_a.iter().cloned().fold(0.0, f64::max)).fold(0.0, f64::max);
        let last_above = outs.iter().filter(|o| o.current_a.iter().any(|&i| i >= I_PN)).last().map(|o| o.t_ns as f64*1e-9);
        println!("{s}: t90 {t90:?} peakMe {peak:.0} meanSumMe1-3 {mean2:.0} meanMgn {mgn2:.0} ipk {ipk:.0} imax>2.5 {imax_after:.1} last_above {last_above:?}");
        for k in [1100, 1200, 1500, 2000, 2500, 3000, 4000] { let o=&outs[k-1]; println!("  t={} v {:.3} i {:.0?} w {:.1?} Me {:.0?}", o.t_ns as f64*1e-9, o.v_n_m_s, o.current_a, o.motor_speed_rad_s, o.motor_torque_nm); }
    }
    // S5 + U2
    for model in [OverloadModel::Thermal, OverloadModel::DefiniteTime] {
        let mut p = Params::joy_bls(); p.protection.overload_model = model;
        let mut pl = Player::new(p, 1, Some("S5"), &paper_fault(2));
        let outs = pl.collect(40_000);
        let trip = outs.iter().find(|o| o.trips.iter().any(|t| t.is_some())).map(|o| (o.t_ns, o.trips));
        println!("S5U2 {model:?}: trip {trip:?} thermal {:?}", outs.last().unwrap().thermal_fraction);
        for k in [1500, 2000, 3000, 5000, 8000, 9000, 9500] { let o=&outs[k-1]; println!("  t={} v {:.3} i {:.0?}", o.t_ns as f64*1e-9, o.v_n_m_s, o.current_a); }
    }
}
