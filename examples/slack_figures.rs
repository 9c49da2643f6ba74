//! Draws docs/figures/slack-*.svg: the linear chain beside the tension-only one (`chain.slack`)
//! where they differ: a loaded start (S5), the discharge side of the head sprocket, and a loaded
//! run-down (S3). `cargo run --release --example slack_figures -- docs/figures`

use plotters::prelude::*;
use sim_core::scenario::TimedCommand;
use sim_core::{Command, Inputs, Params, Scenario, Simulation};

static FONT: &[u8] = include_bytes!(concat!(env!("CARGO_MANIFEST_DIR"), "/assets/fonts/DejaVuSans.ttf"));

/// Per tick: t (s), v_n (m/s), smallest segment force and the force of the segment leaving the
/// head sprocket on the return side (kN).
struct Series {
    t: Vec<f64>,
    v_n: Vec<f64>,
    f_min: Vec<f64>,
    f_discharge: Vec<f64>,
}

fn run(p: &Params, scenario: &str, seconds: u64) -> Series {
    let mut sim = Simulation::new(p.clone(), 1);
    let sc: Scenario = scenario.parse().expect("scenario");
    let timeline: Vec<TimedCommand> = sc.timeline(sim.tick_ns());
    let head = sim.plant().chain.head_node();
    let nodes = sim.plant().chain.nodes();
    let mut s = Series { t: vec![], v_n: vec![], f_min: vec![], f_discharge: vec![] };
    let mut next = 0;
    for k in 0..seconds * 1000 {
        let mut cmds: Vec<Command> = Vec::new();
        while next < timeline.len() && timeline[next].tick == k {
            cmds.push(timeline[next].command);
            next += 1;
        }
        let o = sim.step(&Inputs { commands: &cmds }).clone();
        let chain = &sim.plant_state()[sim_core::plant::Plant::chain_offset()..];
        s.t.push((k + 1) as f64 * 1e-3);
        s.v_n.push(o.v_n_m_s);
        s.f_min.push(o.spring_force_min_n * 1e-3);
        s.f_discharge.push(sim.plant().chain.spring_force(&chain[..2 * nodes], head) * 1e-3);
    }
    s
}

type Panel<'a> = (&'a str, fn(&Series) -> &Vec<f64>);

fn draw(out: &str, title: &str, (from, to): (f64, f64), linear: &Series, slack: &Series, panels: &[Panel]) {
    let root = SVGBackend::new(out, (1000, 300 * panels.len() as u32 + 40)).into_drawing_area();
    root.fill(&WHITE).unwrap();
    let (top, body) = root.split_vertically(40);
    top.draw_text(title, &("sans-serif", 20).into_font().color(&BLACK), (20, 10)).unwrap();
    for (area, (label, pick)) in body.split_evenly((panels.len(), 1)).iter().zip(panels) {
        let window = |s: &Series| -> Vec<(f64, f64)> {
            s.t.iter().zip(pick(s)).filter(|(t, _)| (from..=to).contains(*t)).map(|(&t, &y)| (t, y)).collect()
        };
        let (a, b) = (window(linear), window(slack));
        let lo = a.iter().chain(&b).map(|p| p.1).fold(f64::INFINITY, f64::min);
        let hi = a.iter().chain(&b).map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
        let pad = 0.05 * (hi - lo).max(1e-9);
        let mut chart = ChartBuilder::on(area)
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(70)
            .build_cartesian_2d(from..to, (lo - pad)..(hi + pad))
            .unwrap();
        chart.configure_mesh().x_desc("t (s)").y_desc(*label).label_style(("sans-serif", 14)).draw().unwrap();
        let blue = RGBColor(31, 119, 180);
        let red = RGBColor(214, 39, 40);
        chart
            .draw_series(LineSeries::new(a, blue.stroke_width(2)))
            .unwrap()
            .label("linear (paper)")
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], blue.stroke_width(2)));
        chart
            .draw_series(LineSeries::new(b, red.stroke_width(2)))
            .unwrap()
            .label("slack (tension-only)")
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], red.stroke_width(2)));
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .draw()
            .unwrap();
    }
    root.present().unwrap();
    println!("wrote {out}");
}

fn main() {
    plotters::style::register_font("sans-serif", FontStyle::Normal, FONT).map_err(|_| "font").unwrap();
    let dir = std::env::args().nth(1).unwrap_or_else(|| "docs/figures".into());
    std::fs::create_dir_all(&dir).unwrap();
    let linear = Params::joy_bls();
    let mut slack = linear.clone();
    slack.chain.slack = true;
    let minimum: Panel = ("smallest segment force (kN)", |s| &s.f_min);
    let discharge: Panel = ("segment leaving the head sprocket (kN)", |s| &s.f_discharge);
    let speed: Panel = ("v_n (m/s)", |s| &s.v_n);
    let (a, b) = (run(&linear, "S5", 12), run(&slack, "S5", 12));
    draw(
        &format!("{dir}/slack-loaded-start.svg"),
        "S5, run-up with material: linear vs tension-only chain",
        (0.5, 12.0),
        &a,
        &b,
        &[minimum, discharge, speed],
    );
    let (a, b) = (run(&linear, "S3", 40), run(&slack, "S3", 40));
    draw(
        &format!("{dir}/slack-loaded-run-down.svg"),
        "S3, loaded run-down at 30 s: linear vs tension-only chain",
        (29.5, 40.0),
        &a,
        &b,
        &[minimum, discharge, speed],
    );
    for (name, s) in [("linear", &a), ("slack", &b)] {
        let f = s.f_min.iter().copied().fold(f64::INFINITY, f64::min);
        println!("S3 {name}: smallest segment force {f:.1} kN");
    }
}
