//! `scraper-sim plot`: the paper's figures (Figs. 6–13) from a `batch` dataset.
//!
//! Three stacked panels over time — M_gp, M_gn and v_n — with one run per fault overlaid in its
//! own colour, read from `DIR/{scenario}_{fault}_seed{N}.csv`. True physical values by default,
//! the transducers' measured values with `--measured`, normalised measured values with
//! `--normalised`. PNG or SVG, chosen by the extension of `--out`.

mod data;
pub(crate) mod figure;

use crate::common::CommonArgs;
use anyhow::{Result, bail};
use clap::Args;
use sim_core::{FaultKind, Scenario};
use std::path::{Path, PathBuf};

#[derive(Debug, Args)]
pub struct PlotArgs {
    /// Dataset directory written by `batch`.
    pub dir: PathBuf,
    /// Scenario S1 … S8 (paper Table 4).
    #[arg(long, value_parser = parse_scenario, value_name = "S")]
    pub scenario: Scenario,
    /// Runs to overlay, by fault id, comma separated (U0 = healthy; combinations as `U2+U6`).
    #[arg(long, value_delimiter = ',', default_value = "U0", value_parser = parse_fault_id, value_name = "IDS")]
    pub faults: Vec<String>,
    /// Seed of the runs (the `seed{N}` part of the file names).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Plot the transducers' measured signals (with their noise) instead of the true values.
    #[arg(long)]
    pub measured: bool,
    /// Plot the normalised measured signals (implies --measured).
    #[arg(long, alias = "normalized")]
    pub normalised: bool,
    /// Output image; `.png` or `.svg`.
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// Print what was written as JSON.
    #[arg(long)]
    pub json: bool,
}

/// Which columns a figure shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SignalKind {
    True,
    Measured,
    Normalised,
}

impl SignalKind {
    /// Columns for M_gp, M_gn and v_n, in panel order.
    pub fn columns(self) -> [&'static str; 3] {
        match self {
            Self::True => ["m_gp_nm", "m_gn_nm", "v_n_m_s"],
            Self::Measured => ["m_gp_meas_nm", "m_gn_meas_nm", "v_n_meas_m_s"],
            Self::Normalised => ["m_gp_norm", "m_gn_norm", "v_n_norm"],
        }
    }

    /// Y axis labels with units, in panel order.
    pub fn axis_labels(self) -> [&'static str; 3] {
        match self {
            Self::Normalised => ["M_gp [-]", "M_gn [-]", "v_n [-]"],
            _ => ["M_gp [N·m]", "M_gn [N·m]", "v_n [m/s]"],
        }
    }

    pub fn describe(self) -> &'static str {
        match self {
            Self::True => "true values",
            Self::Measured => "measured values (transducer noise)",
            Self::Normalised => "normalised measured values",
        }
    }
}

/// Output format, from the file's extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    Png,
    Svg,
}

/// Figure size in pixels.
pub const SIZE: (u32, u32) = (1200, 900);

fn parse_scenario(s: &str) -> Result<Scenario, sim_core::Error> {
    s.trim().parse::<Scenario>()
}

/// Canonical fault label, as `batch` names its files: `U0`, a catalogue id with its target, or
/// several joined by `+` in catalogue order (`u6+u2` → `U2+U6`, `ts:V_N` → `TS:v_n`).
fn parse_fault_id(s: &str) -> Result<String, String> {
    let s = s.trim();
    if s.eq_ignore_ascii_case("U0") {
        return Ok("U0".to_string());
    }
    if s.split('+').any(|part| part.trim().eq_ignore_ascii_case("U0")) {
        return Err(format!("`{s}`: U0 (healthy) cannot be combined with faults"));
    }
    let specs = sim_core::fault::parse_fault_arg(s).map_err(|e| e.to_string())?;
    Ok(sim_core::fault::specs_label(&specs))
}

/// Legend label of a run: "S8 U0 (healthy)", "S8 U1 (supply drop)", "S8 U2+U6".
fn run_label(scenario: &Scenario, fault: &str) -> String {
    if fault == "U0" {
        return format!("{} U0 (healthy)", scenario.id);
    }
    let id = fault.split_once(':').map_or(fault, |(id, _)| id);
    match id.parse::<FaultKind>() {
        Ok(kind) => format!("{} {} ({})", scenario.id, fault, kind.info().name),
        Err(_) => format!("{} {}", scenario.id, fault),
    }
}

pub(crate) fn output_format(out: &Path) -> Result<Format> {
    let ext = out.extension().and_then(|e| e.to_str()).unwrap_or("");
    match ext.to_ascii_lowercase().as_str() {
        "png" => Ok(Format::Png),
        "svg" => Ok(Format::Svg),
        "" => bail!("output {} has no extension: use .png or .svg", out.display()),
        _ => bail!("unknown output extension `.{ext}` of {}: use .png or .svg", out.display()),
    }
}

/// The dataset file of one run, as `batch` names it.
pub fn dataset_path(dir: &Path, scenario: &Scenario, fault: &str, seed: u64) -> PathBuf {
    dir.join(format!("{}_{}_seed{}.csv", scenario.id, fault, seed))
}

pub fn run(_common: &CommonArgs, args: &PlotArgs) -> Result<()> {
    let format = output_format(&args.out)?;
    if let Some(parent) = args.out.parent().filter(|p| !p.as_os_str().is_empty())
        && !parent.is_dir()
    {
        bail!("cannot write {}: directory {} does not exist", args.out.display(), parent.display());
    }
    let kind = if args.normalised {
        SignalKind::Normalised
    } else if args.measured {
        SignalKind::Measured
    } else {
        SignalKind::True
    };
    let mut faults: Vec<&str> = Vec::new();
    for f in &args.faults {
        if !faults.contains(&f.as_str()) {
            faults.push(f);
        }
    }
    if faults.is_empty() {
        bail!("--faults names no run");
    }
    let columns = kind.columns();
    let mut runs = Vec::with_capacity(faults.len());
    for fault in &faults {
        let path = dataset_path(&args.dir, &args.scenario, fault, args.seed);
        if !path.is_file() {
            bail!(
                "dataset file {} not found: write it first with \
                 `scraper-sim batch --scenarios {} --faults {} --seeds {} --out {}`",
                path.display(),
                args.scenario.id,
                fault,
                args.seed,
                args.dir.display()
            );
        }
        let table = data::read_columns(&path, &columns)?;
        runs.push(figure::Run { label: run_label(&args.scenario, fault), healthy: *fault == "U0", table });
    }
    let title = format!(
        "Scenario {} ({}), seed {}: {}",
        args.scenario.id,
        args.scenario.name,
        args.seed,
        kind.describe()
    );
    let fig =
        figure::Figure { title, axis_labels: kind.axis_labels(), thick: kind == SignalKind::True, runs };
    figure::render(&fig, &args.out, format)?;
    if args.json {
        let summary = serde_json::json!({
            "out": args.out.display().to_string(),
            "scenario": args.scenario.id,
            "faults": faults,
            "seed": args.seed,
            "signals": kind.describe(),
        });
        println!("{summary}");
    } else {
        println!(
            "wrote {} ({} {}, seed {}, {})",
            args.out.display(),
            args.scenario.id,
            faults.join(","),
            args.seed,
            kind.describe()
        );
    }
    Ok(())
}

/// Registers the bundled font for every figure of the tool (the soak's plots too).
pub(crate) fn ensure_font() -> Result<()> {
    figure::register_font()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fault_ids_are_canonical() {
        assert_eq!(parse_fault_id("u0").unwrap(), "U0");
        assert_eq!(parse_fault_id("u2+U6").unwrap(), "U2+U6");
        assert_eq!(parse_fault_id("U6+u2").unwrap(), "U2+U6");
        assert_eq!(parse_fault_id("PS").unwrap(), "PS");
        assert!(parse_fault_id("U9").is_err());
        assert!(parse_fault_id("U0+U1").is_err());
    }

    #[test]
    fn labels_and_paths() {
        let s: Scenario = "s8".parse().unwrap();
        assert_eq!(run_label(&s, "U0"), "S8 U0 (healthy)");
        assert_eq!(run_label(&s, "U1"), "S8 U1 (supply drop)");
        assert_eq!(run_label(&s, "U2+U6"), "S8 U2+U6");
        assert_eq!(dataset_path(Path::new("d"), &s, "U2+U6", 3), Path::new("d/S8_U2+U6_seed3.csv"));
    }

    #[test]
    fn formats() {
        assert_eq!(output_format(Path::new("a.PNG")).unwrap(), Format::Png);
        assert_eq!(output_format(Path::new("a.svg")).unwrap(), Format::Svg);
        let e = output_format(Path::new("a.jpg")).unwrap_err().to_string();
        assert!(e.contains(".jpg"), "{e}");
        assert!(output_format(Path::new("a")).is_err());
    }
}
