//! `scraper-sim bench`: model step cost and real-time factor of a 40 s S8 run, and the batch
//! matrix's throughput, each as the median of repeated measurements in this run.

mod bare_pair;
mod foxglove;
mod gateway;
mod hmi;
mod netns;
mod node;
mod opcua;
mod tunnel;
mod zenoh_pair;

use crate::common::CommonArgs;
use crate::dataset::run::{self, RunSpec};
use anyhow::Result;
use clap::Args;
use sim_core::scenario::SCENARIOS;
use sim_core::{Params, Scenario};
use std::time::Instant;

#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Repetitions of each measurement (the median is reported).
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u32).range(1..=100))]
    pub repeat: u32,
    /// Skip the 8 × 7 matrix with noise (in memory, every 10th tick formatted).
    #[arg(long)]
    pub no_matrix: bool,
    /// Skip the node's loop and sample latency against their bare baselines (about 20 s).
    #[arg(long)]
    pub no_node: bool,
    /// Seconds of each node measurement.
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u64).range(1..=600))]
    pub node_seconds: u64,
    /// Only the gateways: Modbus read round trip beside a bare tokio-modbus server, coil write →
    /// feedback on the bus, the node's lateness with 32 polling clients; OPC UA subscription
    /// latency at 1 and 20 clients and the server's CPU.
    #[arg(long)]
    pub gateway: bool,
    /// Only the live view: the node's lateness p99 beside `gateway foxglove` with no client, a
    /// client reading the samples at 1 kHz, and one that stops reading (and is dropped).
    #[arg(long, conflicts_with = "gateway")]
    pub foxglove: bool,
    /// Only the operator's request paths: round trip over `hmi` request-response beside the
    /// `hmi_request` / `hmi_reply` publish-subscribe path, in realtime and afap.
    #[arg(long)]
    pub hmi: bool,
    /// Only the bus between two hosts: `scraper-sim tunnel` in two network namespaces joined
    /// by a veth pair (made and removed here; needs root), beside a bare Zenoh pair over it.
    #[arg(long, conflicts_with = "gateway")]
    pub tunnel: bool,
    /// Seconds of each `--tunnel` measurement at 1 kHz.
    #[arg(long, default_value_t = 60, value_parser = clap::value_parser!(u64).range(1..=3600))]
    pub tunnel_seconds: u64,
    /// Internal to `--tunnel`: one side of the bare Zenoh pair.
    #[arg(long, hide = true, value_parser = ["publish", "subscribe"])]
    pub zenoh_bare: Option<String>,
    #[arg(long, hide = true, default_value = "")]
    pub zenoh_bare_endpoint: String,
    #[arg(long, hide = true, default_value_t = 0)]
    pub zenoh_bare_count: u64,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Wall time of one 40 s S8 run, in seconds, formatting nothing.
fn time_s8(params: &Params) -> f64 {
    let spec =
        RunSpec { scenario: "S8".parse::<Scenario>().expect("S8"), faults: vec![], seed: 1, ticks: 40_000 };
    let t = Instant::now();
    let mut sink = 0.0;
    run::simulate(params, &spec, |o| {
        sink += o.v_n_m_s;
        Ok(())
    })
    .expect("no I/O");
    std::hint::black_box(sink);
    t.elapsed().as_secs_f64()
}

/// Wall time of the 56-run matrix over the cores, rows at every 10th tick formatted to memory.
fn time_matrix(params: &Params) -> (f64, u64) {
    let specs: Vec<RunSpec> = SCENARIOS
        .iter()
        .flat_map(|s| {
            ["U0", "U1", "U2", "U3", "U4", "U5", "U6"].into_iter().map(move |f| RunSpec {
                scenario: *s,
                faults: sim_core::fault::parse_fault_arg(f).expect("catalogue id"),
                seed: 1,
                ticks: 40_000,
            })
        })
        .collect();
    let channel = sim_core::transducers::channel_specs(params);
    let next = std::sync::atomic::AtomicUsize::new(0);
    let bytes = std::sync::atomic::AtomicU64::new(0);
    let t = Instant::now();
    let jobs = std::thread::available_parallelism().map_or(1, |n| n.get());
    std::thread::scope(|s| {
        for _ in 0..jobs {
            s.spawn(|| {
                let mut buf = Vec::with_capacity(8 << 20);
                while let Some(spec) = specs.get(next.fetch_add(1, std::sync::atomic::Ordering::Relaxed)) {
                    buf.clear();
                    run::simulate(params, spec, |o| {
                        if (o.tick + 1) % 10 == 0 {
                            crate::dataset::row::write_row(&mut buf, o, &channel)?;
                        }
                        Ok(())
                    })
                    .expect("in memory");
                    bytes.fetch_add(buf.len() as u64, std::sync::atomic::Ordering::Relaxed);
                }
            });
        }
    });
    (t.elapsed().as_secs_f64(), bytes.into_inner())
}

pub fn run(common: &CommonArgs, args: &BenchArgs) -> Result<()> {
    if args.hmi {
        let h = hmi::compare(&common.config, args.node_seconds)?;
        if args.json {
            println!("{h}");
        } else {
            print_hmi(&h);
        }
        return Ok(());
    }
    match args.zenoh_bare.as_deref() {
        Some("publish") => {
            return zenoh_pair::publish(&args.zenoh_bare_endpoint, args.zenoh_bare_count, 1_000_000);
        }
        Some(_) => return zenoh_pair::subscribe(&args.zenoh_bare_endpoint, args.zenoh_bare_count, 1_000_000),
        None => {}
    }
    if args.tunnel {
        let t = tunnel::compare(&common.config, args.tunnel_seconds)?;
        if args.json {
            println!("{t}");
        } else {
            print_tunnel(&t);
        }
        return Ok(());
    }
    if args.foxglove {
        let v = foxglove::compare(&common.config, args.node_seconds)?;
        if args.json {
            println!("{v}");
        } else {
            let l = &v["node_lateness_p99_us"];
            let f = |k: &str| l[k].as_f64().unwrap_or(f64::NAN);
            println!(
                "node lateness p99 beside the live view: {:.1} µs with no client, {:.1} µs with one reading at 1 kHz (×{:.2}), {:.1} µs with one stalled (×{:.2})",
                f("no_client"),
                f("reading_client_1khz"),
                f("reading_ratio"),
                f("stalled_client"),
                f("stalled_ratio")
            );
        }
        return Ok(());
    }
    if args.gateway {
        let mut g = gateway::compare(&common.config, args.node_seconds)?;
        g["opcua"] = opcua::measure(&common.config)?;
        if args.json {
            println!("{g}");
        } else {
            let rt = &g["read_round_trip_us"];
            let f = |v: &serde_json::Value| v.as_f64().unwrap_or(f64::NAN);
            println!(
                "Modbus read of 32 registers, p50/p99: gateway {:.1}/{:.1} µs, bare tokio-modbus {:.1}/{:.1} µs (×{:.2}/×{:.2})",
                f(&rt["gateway"]["p50"]),
                f(&rt["gateway"]["p99"]),
                f(&rt["bare_tokio_modbus"]["p50"]),
                f(&rt["bare_tokio_modbus"]["p99"]),
                f(&rt["p50_ratio"]),
                f(&rt["p99_ratio"])
            );
            let c = &g["coil_to_feedback_ticks"];
            println!(
                "coil write → switchgear feedback on the bus: p50 {} p99 {} max {} ticks",
                c["p50"], c["p99"], c["max"]
            );
            let l = &g["node_lateness_p99_us"];
            println!(
                "node lateness p99: {:.1} µs with no client, {:.1} µs with 32 polling every 10 ms (×{:.2})",
                f(&l["no_clients"]),
                f(&l["clients_32_every_10ms"]),
                f(&l["ratio"])
            );
            for (key, n) in [("clients_1", 1), ("clients_20", 20)] {
                let u = &g["opcua"][key];
                println!(
                    "OPC UA subscription, node publish → asyncua notification, {n} client(s) at 10 ms: p50 {:.0} µs p99 {:.0} µs; gateway CPU {:.1} %",
                    f(&u["p50_us"]),
                    f(&u["p99_us"]),
                    f(&u["gateway_cpu_percent"])
                );
            }
            println!(
                "OPC UA gateway CPU with no client: {:.1} %",
                f(&g["opcua"]["gateway_cpu_percent_idle"])
            );
        }
        return Ok(());
    }
    let params = common.params()?;
    let steps = 40_000.0 * f64::from(params.substeps_per_tick());
    let runs: Vec<f64> = (0..args.repeat).map(|_| time_s8(&params)).collect();
    let s8 = median(runs);
    let mut report = serde_json::json!({
        "s8_40s_run_ms": s8 * 1e3,
        "ns_per_rk4_step": s8 * 1e9 / steps,
        "real_time_factor": 40.0 / s8,
        "nodes_per_tendon": params.chain.nodes_per_tendon,
        "substep_us": params.numerics.substep_us,
        "repeat": args.repeat,
    });
    if !args.no_matrix {
        let (secs, bytes) = time_matrix(&params);
        report["matrix_56_runs_s"] = secs.into();
        report["matrix_csv_mb_every_10"] = (bytes as f64 / 1e6).into();
        report["matrix_runs_per_s"] = (56.0 / secs).into();
    }
    if !args.no_node {
        report["node"] = node::compare(&common.config, args.node_seconds)?;
    }
    if args.json {
        println!("{report}");
    } else {
        println!("40 s S8 run: {:.1} ms (median of {})", s8 * 1e3, args.repeat);
        println!("RK4 step:    {:.0} ns", s8 * 1e9 / steps);
        println!("real time:   {:.0}×", 40.0 / s8);
        if !args.no_matrix {
            println!(
                "8 × 7 matrix with noise, every 10th row: {:.2} s, {:.1} MB of CSV",
                report["matrix_56_runs_s"].as_f64().unwrap_or(0.0),
                report["matrix_csv_mb_every_10"].as_f64().unwrap_or(0.0)
            );
        }
        if let Some(n) = report.get("node") {
            let l = &n["loop_lateness_us"];
            println!(
                "node loop lateness p99 {:.1} µs vs bare clock_nanosleep loop {:.1} µs (×{:.2})",
                l["node"]["p99"].as_f64().unwrap_or(f64::NAN),
                l["bare_clock_nanosleep"]["p99"].as_f64().unwrap_or(f64::NAN),
                l["p99_ratio_node_to_bare"].as_f64().unwrap_or(f64::NAN)
            );
            let s = &n["sample_latency_us"];
            println!(
                "sample latency p50/p99 {:.1}/{:.1} µs vs bare iceoryx2 pair {:.1}/{:.1} µs (p99 ×{:.2})",
                s["node_to_subscriber"]["p50"].as_f64().unwrap_or(f64::NAN),
                s["node_to_subscriber"]["p99"].as_f64().unwrap_or(f64::NAN),
                s["bare_iceoryx2_pair"]["p50"].as_f64().unwrap_or(f64::NAN),
                s["bare_iceoryx2_pair"]["p99"].as_f64().unwrap_or(f64::NAN),
                s["p99_ratio_node_to_bare"].as_f64().unwrap_or(f64::NAN)
            );
        }
    }
    Ok(())
}

fn print_hmi(h: &serde_json::Value) {
    let f = |v: &serde_json::Value| v.as_f64().unwrap_or(f64::NAN);
    for time in ["realtime", "afap"] {
        let m = &h[time];
        println!(
            "operator request round trip ({time}), p50/p99: request-response {:.1}/{:.1} µs, publish-subscribe {:.1}/{:.1} µs (×{:.2}/×{:.2}), {} each",
            f(&m["request_response"]["p50"]),
            f(&m["request_response"]["p99"]),
            f(&m["pubsub"]["p50"]),
            f(&m["pubsub"]["p99"]),
            f(&m["p50_ratio_pubsub_to_rr"]),
            f(&m["p99_ratio_pubsub_to_rr"]),
            m["pubsub"]["samples"]
        );
    }
}

fn print_tunnel(t: &serde_json::Value) {
    let f = |v: &serde_json::Value| v.as_f64().unwrap_or(f64::NAN);
    let l = &t["sample_latency_us"];
    println!(
        "sample A → B p50/p99: tunnel {:.0}/{:.0} µs, bare Zenoh pair {:.0}/{:.0} µs",
        f(&l["tunnel_a_to_b"]["p50"]),
        f(&l["tunnel_a_to_b"]["p99"]),
        f(&l["bare_zenoh_pair"]["p50"]),
        f(&l["bare_zenoh_pair"]["p99"])
    );
    let c = &t["command_to_effect_ticks"];
    println!(
        "command → effect p50/p99/max: from B {}/{}/{} ticks, on A {}/{}/{} ticks",
        c["from_b_over_the_tunnel"]["p50"],
        c["from_b_over_the_tunnel"]["p99"],
        c["from_b_over_the_tunnel"]["max"],
        c["on_a_locally"]["p50"],
        c["on_a_locally"]["p99"],
        c["on_a_locally"]["max"]
    );
    let s = &t["samples_lost"];
    println!(
        "samples lost over {} s at 1 kHz: tunnel {} (of {} received), bare Zenoh pair {}",
        t["seconds"], s["tunnel"], s["tunnel_received"], s["bare_zenoh_pair"]
    );
}
