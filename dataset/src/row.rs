//! One dataset row per kept tick, as typed cells: CSV writes them as text (floats in Rust's
//! shortest round-trip form, so a file read back gives the exact bits the simulation produced),
//! Parquet as INT64, DOUBLE and UTF-8 columns (parquet_file.rs).

use sim_core::Outputs;
use sim_core::fault;
use sim_core::transducers::{CHANNELS, Channel, ChannelSpec};
use std::io::{self, Write};

/// The header, in column order (`tick` = k, the index of the tick just stepped, beside
/// `t_s` = (k + 1)·dt; docs/model.md §12 row timing; `*_meas` transducer outputs, `*_norm`
/// measured ÷ the channel's reference).
pub const HEADER: &str = "tick,t_s,k_z,v_n_m_s,m_gn_nm,m_gp_nm,me0_nm,me1_nm,me2_nm,i0_a,i1_a,i2_a,\
w0_rad_s,w1_rad_s,w2_rad_s,f_max_n,f_min_n,v_n_meas_m_s,m_gn_meas_nm,m_gp_meas_nm,i0_meas_a,\
i1_meas_a,i2_meas_a,v_n_norm,m_gn_norm,m_gp_norm,fault,run_state,contactor0,contactor1,\
contactor2,trip0,trip1,trip2";

/// The type of a column's cells.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Int,
    Float,
    Text,
}

/// The kind of the column `name` of [`HEADER`].
pub fn kind(name: &str) -> Kind {
    match name {
        "tick" | "contactor0" | "contactor1" | "contactor2" => Kind::Int,
        "fault" | "run_state" | "trip0" | "trip1" | "trip2" => Kind::Text,
        _ => Kind::Float,
    }
}

/// One cell of a row.
#[derive(Debug, Clone, PartialEq)]
pub enum Cell {
    Int(i64),
    Float(f64),
    Text(String),
}

/// The cells of one row, in [`HEADER`] order, into `out` (cleared first).
pub fn cells(o: &Outputs, specs: &[ChannelSpec; CHANNELS], out: &mut Vec<Cell>) {
    use Cell::{Float, Int, Text};
    out.clear();
    let m = &o.measured;
    let (vn, mgn, mgp) = (Channel::Vn as usize, Channel::Mgn as usize, Channel::Mgp as usize);
    out.push(Int(o.tick as i64));
    // Division, not × 1e-9: 999 ms prints as 0.999.
    out.push(Float(o.t_ns as f64 / 1.0e9));
    out.extend([o.k_z, o.v_n_m_s, o.m_gn_nm, o.m_gp_nm].map(Float));
    let per_motor = o.motor_torque_nm.iter().chain(&o.current_a).chain(&o.motor_speed_rad_s);
    out.extend(per_motor.map(|v| Float(*v)));
    out.extend([o.spring_force_max_n, o.spring_force_min_n, m[vn], m[mgn], m[mgp]].map(Float));
    out.extend([Channel::I0, Channel::I1, Channel::I2].map(|c| Float(m[c as usize])));
    out.extend(
        [m[vn] / specs[vn].reference, m[mgn] / specs[mgn].reference, m[mgp] / specs[mgp].reference]
            .map(Float),
    );
    out.push(Text(fault::table_label(&o.faults, o.fault_mask)));
    out.push(Text(o.run_state.name().into()));
    out.extend(o.contactor_closed.map(|c| Int(i64::from(c))));
    out.extend(o.trips.map(|t| Text(t.map_or("none", |t| t.kind.name()).into())));
}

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

/// Writes one row of cells as a CSV line.
pub fn write_csv<W: Write>(w: &mut W, row: &[Cell]) -> io::Result<()> {
    for (i, c) in row.iter().enumerate() {
        if i > 0 {
            w.write_all(b",")?;
        }
        match c {
            Cell::Int(v) => write!(w, "{v}")?,
            Cell::Float(v) => write!(w, "{}", F(*v))?,
            Cell::Text(s) => w.write_all(s.as_bytes())?,
        }
    }
    w.write_all(b"\n")
}

/// Writes one row of outputs as a CSV line.
pub fn write_row<W: Write>(w: &mut W, o: &Outputs, specs: &[ChannelSpec; CHANNELS]) -> io::Result<()> {
    let mut row = Vec::with_capacity(HEADER.split(',').count());
    cells(o, specs, &mut row);
    write_csv(w, &row)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_row_has_one_cell_per_column_of_the_right_kind() {
        let p = sim_core::Params::joy_bls();
        let mut sim = sim_core::Simulation::new(p.clone(), 1);
        let o = sim.step(&sim_core::Inputs { commands: &[] }).clone();
        let mut row = Vec::new();
        cells(&o, &sim_core::transducers::channel_specs(&p), &mut row);
        let names: Vec<&str> = HEADER.split(',').collect();
        assert_eq!(row.len(), names.len());
        for (c, n) in row.iter().zip(&names) {
            let k = match c {
                Cell::Int(_) => Kind::Int,
                Cell::Float(_) => Kind::Float,
                Cell::Text(_) => Kind::Text,
            };
            assert_eq!(k, kind(n), "column {n}");
        }
        assert_eq!(row[0], Cell::Int(0));
        let mut line = Vec::new();
        write_csv(&mut line, &row).unwrap();
        assert!(String::from_utf8(line).unwrap().starts_with("0,0.001,"));
    }
}
