use sim_core::*;
fn main() {
    let sc: Scenario = std::env::args().nth(1).unwrap_or("S8".into()).parse().unwrap();
    let p = Params::joy_bls();
    let mut sim = Simulation::new(p, 1);
    let tl = sc.timeline(sim.tick_ns());
    let t0 = std::time::Instant::now();
    let mut peak = [0.0f64; 3];
    for k in 0..40_000u64 {
        let cmds: Vec<Command> = tl.iter().filter(|c| c.tick == k).map(|c| c.command).collect();
        let o = sim.step(&Inputs { commands: &cmds });
        for d in 0..3 { peak[d] = peak[d].max(o.current_a[d]); }
        if (k + 1) % 2000 == 0 {
            println!("t={:5.1} kz={:.2} v={:.4} mgn={:8.1} mgp={:8.1} me={:7.1} {:7.1} {:7.1} i={:6.1} {:6.1} {:6.1} w={:.2} fmax={:.0} fmin={:.0} {:?} trips={:?}",
                o.t_ns as f64 * 1e-9, o.k_z, o.v_n_m_s, o.m_gn_nm, o.m_gp_nm, o.motor_torque_nm[0], o.motor_torque_nm[1], o.motor_torque_nm[2],
                o.current_a[0], o.current_a[1], o.current_a[2], o.motor_speed_rad_s[0], o.spring_force_max_n, o.spring_force_min_n, o.run_state, o.trips.map(|t| t.map(|t| t.kind)));
        }
    }
    println!("elapsed {:?} peak currents {:?}", t0.elapsed(), peak);
}
