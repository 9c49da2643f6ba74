//! One CSV row per kept tick. Floats are written in Rust's shortest round-trip form, so a file
//! read back gives the exact bits the simulation produced.

use sim_core::Outputs;
use sim_core::fault;
use sim_core::transducers::{CHANNELS, Channel, ChannelSpec};
use std::io::{self, Write};

/// The header, in column order (docs/model.md §12 row timing; `*_meas` transducer outputs, `*_norm`
/// measured ÷ the channel's reference).
pub const HEADER: &str = "t_s,k_z,v_n_m_s,m_gn_nm,m_gp_nm,me0_nm,me1_nm,me2_nm,i0_a,i1_a,i2_a,\
w0_rad_s,w1_rad_s,w2_rad_s,f_max_n,f_min_n,v_n_meas_m_s,m_gn_meas_nm,m_gp_meas_nm,i0_meas_a,\
i1_meas_a,i2_meas_a,v_n_norm,m_gn_norm,m_gp_norm,fault,run_state,contactor0,contactor1,\
contactor2,trip0,trip1,trip2";

/// A float in its shortest round-trip form, in exponent notation when tiny or huge.
struct F(f64);

impl std::fmt::Display for F {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let a = self.0.abs();
        if a != 0.0 && !(1.0e-4..1.0e15).contains(&a) {
            write!(f, "{:e}", self.0)
        } else {
            write!(f, "{}", self.0)
        }
    }
}

/// Writes one row of outputs.
pub fn write_row<W: Write>(w: &mut W, o: &Outputs, specs: &[ChannelSpec; CHANNELS]) -> io::Result<()> {
    let m = &o.measured;
    let (vn, mgn, mgp) = (Channel::Vn as usize, Channel::Mgn as usize, Channel::Mgp as usize);
    // Division, not × 1e-9: 999 ms prints as 0.999.
    write!(w, "{},{},{},{},{},", o.t_ns as f64 / 1.0e9, F(o.k_z), F(o.v_n_m_s), F(o.m_gn_nm), F(o.m_gp_nm))?;
    for v in o.motor_torque_nm.iter().chain(&o.current_a).chain(&o.motor_speed_rad_s) {
        write!(w, "{},", F(*v))?;
    }
    write!(w, "{},{},", F(o.spring_force_max_n), F(o.spring_force_min_n))?;
    write!(w, "{},{},{},", F(m[vn]), F(m[mgn]), F(m[mgp]))?;
    for c in [Channel::I0, Channel::I1, Channel::I2] {
        write!(w, "{},", F(m[c as usize]))?;
    }
    write!(
        w,
        "{},{},{},{},{}",
        F(m[vn] / specs[vn].reference),
        F(m[mgn] / specs[mgn].reference),
        F(m[mgp] / specs[mgp].reference),
        fault::label(o.fault_mask),
        o.run_state.name()
    )?;
    for c in o.contactor_closed {
        write!(w, ",{}", u8::from(c))?;
    }
    for t in o.trips {
        write!(w, ",{}", t.map_or("none", |t| t.kind.name()))?;
    }
    w.write_all(b"\n")
}
