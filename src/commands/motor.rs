//! `scraper-sim motor`: the motor's steady-state data sheet from its equivalent circuit
//! (docs/model.md §3), beside the paper's Table 3, as a table or as JSON.

use crate::common::CommonArgs;
use anyhow::Result;
use clap::Args;
use sim_core::equivalent_circuit::{self as ec, DataSheet};
use std::f64::consts::PI;

#[derive(Debug, Args)]
pub struct MotorArgs {
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

pub fn run(common: &CommonArgs, args: &MotorArgs) -> Result<()> {
    let params = common.params()?;
    let sheet = ec::data_sheet(&params.motor, &params.supply);
    if args.json {
        println!("{}", serde_json::to_string_pretty(&sheet)?);
    } else {
        print!("{}", table(&sheet));
    }
    Ok(())
}

/// One row of the comparison: quantity, Table 3's figure, this model's, and the format digits.
struct Row {
    quantity: String,
    table3: f64,
    model: f64,
    decimals: usize,
}

fn row(quantity: impl Into<String>, table3: f64, model: f64, decimals: usize) -> Row {
    Row { quantity: quantity.into(), table3, model, decimals }
}

/// The data sheet beside Table 3 as a plain-text table with a footnote.
fn table(ds: &DataSheet) -> String {
    let r = &ds.rated;
    let b = &ds.breakdown;
    let l = &ds.locked_rotor;
    let rows = [
        row(format!("rated torque at s = {} (N·m)", r.slip), ec::TABLE3_RATED_TORQUE_NM, r.torque_nm, 0),
        row("rated current (A)", ec::TABLE3_RATED_CURRENT_A, r.current_a, 0),
        row("rated power factor cos φ", ec::TABLE3_RATED_POWER_FACTOR, r.power_factor, 3),
        row("rated mechanical power (kW) ¹", ec::TABLE3_RATED_POWER_W / 1e3, r.mechanical_power_w / 1e3, 1),
        row("rated speed (rpm)", ec::TABLE3_RATED_SPEED_RPM, r.speed_rad_s * 30.0 / PI, 1),
        row("breakdown torque (N·m)", ec::TABLE3_BREAKDOWN_TORQUE_NM, b.torque_nm, 0),
        row("breakdown slip", ec::TABLE3_BREAKDOWN_SLIP, b.slip, 4),
        row("locked-rotor torque (N·m)", ec::TABLE3_LOCKED_ROTOR_TORQUE_NM, l.torque_nm, 0),
        row("locked-rotor current (A)", ec::TABLE3_LOCKED_ROTOR_CURRENT_A, l.current_a, 0),
    ];
    let headers = ["quantity", "Table 3", "this model", "deviation %"];
    let cells: Vec<[String; 4]> = rows
        .iter()
        .map(|x| {
            [
                x.quantity.clone(),
                format!("{:.*}", x.decimals, x.table3),
                format!("{:.*}", x.decimals, x.model),
                format!("{:+.1}", 100.0 * (x.model - x.table3) / x.table3),
            ]
        })
        .collect();
    let mut width = headers.map(|h| h.chars().count());
    for c in &cells {
        for (w, s) in width.iter_mut().zip(c) {
            *w = (*w).max(s.chars().count());
        }
    }
    let line = |c: &[String; 4]| {
        // Left-align the quantity, right-align the numbers (counted in chars, not bytes).
        let pad = |s: &str, w: usize| " ".repeat(w - s.chars().count());
        format!(
            "{}{}  {}{}  {}{}  {}{}\n",
            c[0],
            pad(&c[0], width[0]),
            pad(&c[1], width[1]),
            c[1],
            pad(&c[2], width[2]),
            c[2],
            pad(&c[3], width[3]),
            c[3],
        )
    };

    let mut out = format!(
        "Motor data sheet from the equivalent circuit: {} V line-to-line, {} Hz, \
         synchronous speed {:.2} rad/s\n\n",
        ds.line_voltage_v, ds.frequency_hz, ds.synchronous_speed_rad_s
    );
    out += &line(&headers.map(String::from));
    let rule: usize = width.iter().sum::<usize>() + 6;
    out += &format!("{}\n", "-".repeat(rule));
    for c in &cells {
        out += &line(c);
    }
    out += "\n";
    if !ds.breakdown_below_slip_limit {
        out += &format!(
            "Note: T(s) has no local maximum below s = {}; the breakdown shown is the first \
             maximum up to standstill.\n",
            ec::BREAKDOWN_SLIP_LIMIT
        );
    }
    let table3_power_kw = ec::TABLE3_RATED_TORQUE_NM * ec::TABLE3_RATED_SPEED_RPM * PI / 30.0 / 1e3;
    out += &format!(
        "¹ Table 3's {} N·m at {} rpm is {:.0} kW, not its printed {:.0} kW: the electrical data \
         describe a 200 kW machine (docs/model.md §3).\n",
        ec::TABLE3_RATED_TORQUE_NM,
        ec::TABLE3_RATED_SPEED_RPM,
        table3_power_kw,
        ec::TABLE3_RATED_POWER_W / 1e3
    );
    out
}
