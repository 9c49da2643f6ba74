//! Draws a [`Dashboard`] into a ratatui frame: header, charts and lamps (or the "no simulator"
//! panel), the verdict line, the key help and, when open, the fault menu.

use super::link::RETRY;
use super::state::{Connection, Dashboard, FaultMenu, Trace, Traces};
use crate::status::{control_mode_name, fault_ids, run_state_name, time_mode_name, trip_name};
use bus::catalog::{CATALOGUE, FaultInfo, FaultKind};
use bus::convert::fault_target::text_of_label;
use bus::wire::{
    Alarm, DRIVES, DriveStatus, LoopHealth, MAX, P50, P99, Sample, Status, TIME_REALTIME, Truth,
};
use ratatui::Frame;
use ratatui::layout::{Constraint, Flex, Layout, Rect};
use ratatui::style::{Color, Style, Stylize};
use ratatui::symbols::Marker;
use ratatui::text::{Line, Span};
use ratatui::widgets::{
    Axis, Block, BorderType, Chart, Clear, Dataset, GraphType, LegendPosition, List, ListItem, ListState,
    Paragraph,
};

const OK: Color = Color::Green;
const BAD: Color = Color::Red;
const WARN: Color = Color::Yellow;
const DIM: Color = Color::DarkGray;
/// Width of the lamps-and-numbers column right of the charts.
const SIDE_WIDTH: u16 = 58;

pub fn render(frame: &mut Frame, d: &Dashboard) {
    use Constraint::{Fill, Length};
    let [header_area, body, message, help] =
        Layout::vertical([Length(3), Fill(1), Length(1), Length(1)]).areas(frame.area());
    header(frame, header_area, d);
    match (&d.connection, &d.status) {
        (Connection::Connected, Some(s)) => dashboard(frame, body, d, s),
        (Connection::Connected, None) => notice(
            frame,
            body,
            " connected ",
            WARN,
            &[
                Line::from(format!("connected to instance `{}`", d.instance)).bold(),
                Line::from("waiting for the node's first status"),
            ],
        ),
        (Connection::Reconnecting { reason }, _) => notice(
            frame,
            body,
            " reconnecting ",
            WARN,
            &[
                Line::from(format!("connecting to instance `{}`", d.instance)).bold().fg(WARN),
                Line::from(reason.clone()),
                Line::from(format!("retrying every {:.1} s", RETRY.as_secs_f64())),
            ],
        ),
        (Connection::NoSimulator { attempts }, _) => notice(
            frame,
            body,
            " no simulator ",
            BAD,
            &[
                Line::from(format!("no simulator on instance `{}`", d.instance)).bold().fg(BAD),
                Line::from(""),
                Line::from(format!("retrying every {:.1} s (attempt {attempts})", RETRY.as_secs_f64())),
                Line::from(format!("start a node with: scraper-sim run --instance {}", d.instance)).fg(DIM),
                Line::from(""),
                Line::from("the keys keep working; q quits"),
            ],
        ),
    }
    message_line(frame, message, d);
    help_bar(frame, help, &d.menu);
    if d.menu.open {
        fault_menu(frame, body, &d.menu, d.status.as_ref().map_or(0, |s| s.fault_mask));
    }
}

fn header(frame: &mut Frame, area: Rect, d: &Dashboard) {
    let (link, colour) = match &d.connection {
        Connection::Connected => ("connected", OK),
        Connection::Reconnecting { .. } => ("reconnecting", WARN),
        Connection::NoSimulator { .. } => ("no simulator", BAD),
    };
    let block = Block::bordered()
        .title(Line::from(format!(" scraper-hmi monitor · instance `{}` ", d.instance)).bold())
        .title(Line::from(vec![" ● ".fg(colour), Span::from(link), " ".into()]).right_aligned());
    let mut spans: Vec<Span> = Vec::new();
    match &d.status {
        Some(s) => {
            spans
                .push(format!(" {} ", run_state_name(s.run_state)).bold().fg(Color::Black).bg(run_colour(s)));
            let speed = if s.time_mode == TIME_REALTIME { format!(" ×{}", s.speed) } else { String::new() };
            spans.push(Span::from(format!(
                "   control {}   time {}{speed}   tick {}   t {:.3} s   k_z {:.2}",
                control_mode_name(s.control_mode),
                time_mode_name(s.time_mode),
                s.tick,
                s.sim_time_ns as f64 / 1e9,
                s.k_z
            )));
            if let Some(silent) = d.status_silent_for {
                spans.push(format!("   no status for {:.1} s", silent.as_secs_f64()).fg(WARN));
            }
        }
        None => spans.push(Span::from(" no data").fg(DIM)),
    }
    frame.render_widget(Paragraph::new(Line::from(spans)).block(block), area);
}

fn run_colour(s: &Status) -> Color {
    match run_state_name(s.run_state) {
        "Running" => OK,
        "Starting" | "Stopping" => WARN,
        "Stopped" => Color::Gray,
        _ => BAD,
    }
}

fn dashboard(frame: &mut Frame, area: Rect, d: &Dashboard, s: &Status) {
    use Constraint::{Fill, Length, Ratio};
    let side_width = SIDE_WIDTH.min(area.width / 2);
    let [charts, side] = Layout::horizontal([Fill(1), Length(side_width)]).areas(area);
    let [speed, torques, currents] = Layout::vertical([Ratio(1, 3); 3]).areas(charts);
    let t = &d.traces;
    let latest = d.sample.unwrap_or_default();
    chart(frame, speed, &format!(" v_n {:.4} m/s ", latest.v_n_m_s), &[("v_n", &t.v_n, Color::Cyan)], 0.1, t);
    chart(
        frame,
        torques,
        &format!(" M_gn {:.0} · M_gp {:.0} N·m ", latest.m_gn_nm, latest.m_gp_nm),
        &[("M_gn", &t.m_gn, Color::Yellow), ("M_gp", &t.m_gp, Color::Magenta)],
        100.0,
        t,
    );
    chart(
        frame,
        currents,
        &format!(" I0 {:.1} · I1 {:.1} · I2 {:.1} A ", latest.i0_a, latest.i1_a, latest.i2_a),
        &[
            ("I0", &t.currents[0], Color::Cyan),
            ("I1", &t.currents[1], Color::Green),
            ("I2", &t.currents[2], Color::Red),
        ],
        10.0,
        t,
    );
    let faults = fault_ids(s.fault_mask).len().max(1) as u16;
    let [gear, fault_area, signal_area, health_area] =
        Layout::vertical([Length(8), Length(faults + 3), Length(4), Fill(1)]).areas(side);
    switchgear(frame, gear, s);
    active_faults(frame, fault_area, s, d.truth.as_ref(), d.alarm.as_ref());
    signals(frame, signal_area, d.sample.as_ref());
    loop_health(frame, health_area, &s.health);
}

/// One chart over the rolling window; the value axis spans at least `min_span`.
fn chart(
    frame: &mut Frame,
    area: Rect,
    title: &str,
    series: &[(&'static str, &Trace, Color)],
    min_span: f64,
    traces: &Traces,
) {
    let datasets: Vec<Dataset> = series
        .iter()
        .map(|(name, trace, colour)| {
            Dataset::default()
                .name(*name)
                .marker(Marker::Braille)
                .graph_type(GraphType::Line)
                .style(Style::new().fg(*colour))
                .data(trace.points())
        })
        .collect();
    let [lo, hi] = value_bounds(series.iter().filter_map(|s| s.1.range()), min_span);
    let [t0, t1] = traces.time_bounds();
    let x = Axis::default()
        .bounds([t0, t1])
        .labels([format!("{t0:.0} s"), format!("{:.0} s", (t0 + t1) / 2.0), format!("{t1:.0} s")])
        .style(Style::new().fg(DIM));
    let y = Axis::default()
        .bounds([lo, hi])
        .labels([axis_label(lo, hi - lo), axis_label((lo + hi) / 2.0, hi - lo), axis_label(hi, hi - lo)])
        .style(Style::new().fg(DIM));
    let legend = (series.len() > 1).then_some(LegendPosition::TopLeft);
    let chart = Chart::new(datasets)
        .block(Block::bordered().title(title.to_owned()))
        .x_axis(x)
        .y_axis(y)
        .legend_position(legend)
        .hidden_legend_constraints((Constraint::Ratio(1, 3), Constraint::Ratio(1, 2)));
    frame.render_widget(chart, area);
}

/// The value axis: the data's range, widened to `min_span` about its middle, plus 5 % each side.
fn value_bounds(ranges: impl Iterator<Item = (f64, f64)>, min_span: f64) -> [f64; 2] {
    let (lo, hi) = ranges.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), (lo, hi)| (a.min(lo), b.max(hi)));
    if lo > hi {
        return [-min_span / 2.0, min_span / 2.0];
    }
    let (mid, span) = ((lo + hi) / 2.0, (hi - lo).max(min_span) * 1.1);
    [mid - span / 2.0, mid + span / 2.0]
}

fn axis_label(v: f64, span: f64) -> String {
    if span >= 100.0 {
        format!("{v:.0}")
    } else if span >= 1.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.3}")
    }
}

fn lamp(ok: bool, text: impl Into<String>) -> [Span<'static>; 2] {
    ["● ".fg(if ok { OK } else { BAD }), Span::from(text.into())]
}

fn switchgear(frame: &mut Frame, area: Rect, s: &Status) {
    let mut lines = vec![
        Line::from(
            [Span::from("e-stop ")]
                .into_iter()
                .chain(lamp(s.estop == 0, if s.estop == 1 { "LATCHED   " } else { "clear     " }))
                .chain([Span::from("breaker ")])
                .chain(lamp(s.breaker_closed == 1, if s.breaker_closed == 1 { "closed" } else { "OPEN" }))
                .collect::<Vec<_>>(),
        ),
        Line::from(""),
        Line::from("drive   U_s    contactor  current   trip").fg(DIM),
    ];
    for (d, x) in s.drives.iter().enumerate() {
        lines.push(drive_line(d, x));
    }
    frame.render_widget(Paragraph::new(lines).block(Block::bordered().title(" Switchgear ")), area);
}

fn drive_line(d: usize, x: &DriveStatus) -> Line<'static> {
    let role = if d + 1 == DRIVES { "aux " } else { "main" };
    // The value that tripped it; e-stop and watchdog trips carry none (0).
    let trip = match x.trip_code {
        0 => "none".to_string(),
        code if x.trip_value == 0.0 => trip_name(code).to_string(),
        code => format!("{} {}", trip_name(code), significant(x.trip_value)),
    };
    let mut spans = vec![Span::from(format!("{d} {role}  "))];
    spans.extend(lamp(x.control_voltage == 1, if x.control_voltage == 1 { "on     " } else { "off    " }));
    spans.extend(lamp(x.contactor == 1, if x.contactor == 1 { "closed   " } else { "open     " }));
    spans.push(Span::from(format!("{:>6.1} A  ", x.current_a)));
    spans.extend(lamp(x.trip_code == 0, trip));
    Line::from(spans)
}

/// A value with about four significant digits.
fn significant(v: f64) -> String {
    match v.abs() {
        a if a >= 100.0 => format!("{v:.0}"),
        a if a >= 10.0 => format!("{v:.1}"),
        a if a >= 1.0 => format!("{v:.2}"),
        _ => format!("{v:.4}"),
    }
}

/// The truth (the faults in force, each with its target from the latest `truth` labels) and,
/// beneath it, the detector's latest verdict.
fn active_faults(frame: &mut Frame, area: Rect, s: &Status, truth: Option<&Truth>, alarm: Option<&Alarm>) {
    let active: Vec<_> = CATALOGUE.iter().filter(|f| s.fault_mask & (1 << f.kind.index()) != 0).collect();
    // The target as the menu shows it (`‹d1›`, `‹v_n›`, `‹both:120m›`); none for the default.
    let target = |f: &FaultInfo| {
        // Labels sit at their kind's index; an empty slot's text is empty.
        let text = text_of_label(truth?.faults.get(f.kind.index())?);
        (!text.is_empty()).then(|| format!("  ‹{text}›"))
    };
    let mut lines: Vec<Line> = if active.is_empty() {
        vec![Line::from(lamp(true, "none").to_vec())]
    } else {
        active
            .iter()
            .map(|f| {
                let text = format!("{:<3} {}{}", f.id, f.name, target(f).unwrap_or_default());
                Line::from(lamp(false, text).to_vec())
            })
            .collect()
    };
    lines.push(match alarm {
        None => Line::from("detector: none").fg(DIM),
        Some(a) => {
            let diagnosed = match usize::from(a.fault_code).checked_sub(1).and_then(FaultKind::from_index) {
                Some(k) => k.id(),
                None if a.fault_code == 0 => "-",
                None => "?",
            };
            let text = format!(
                "detector: {} fault {diagnosed} score {:.2} @ {}",
                if a.alarm != 0 { "ALARM" } else { "quiet" },
                a.score,
                a.tick
            );
            Line::from(lamp(a.alarm == 0, text).to_vec())
        }
    });
    let title = format!(" Active faults ({}) ", active.len());
    frame.render_widget(Paragraph::new(lines).block(Block::bordered().title(title)), area);
}

fn signals(frame: &mut Frame, area: Rect, sample: Option<&Sample>) {
    let lines = match sample {
        Some(x) => vec![
            Line::from(format!(
                "v_n {:.4} m/s   M_gn {:.0} N·m   M_gp {:.0} N·m",
                x.v_n_m_s, x.m_gn_nm, x.m_gp_nm
            )),
            Line::from(format!("I0 {:.1} A   I1 {:.1} A   I2 {:.1} A", x.i0_a, x.i1_a, x.i2_a)),
        ],
        None => vec![Line::from("no sample yet").fg(DIM)],
    };
    frame.render_widget(Paragraph::new(lines).block(Block::bordered().title(" Signals ")), area);
}

fn loop_health(frame: &mut Frame, area: Rect, h: &LoopHealth) {
    let granted = |ok: u8, name: &str| {
        let [dot, text] = lamp(ok == 1, format!("{name} {}   ", if ok == 1 { "yes" } else { "no" }));
        [if ok == 1 { dot } else { dot.fg(WARN) }, text]
    };
    let lines = vec![
        Line::from(format!(
            "lateness p50 {}  p99 {}  max {}",
            duration(h.lateness_ns[P50]),
            duration(h.lateness_ns[P99]),
            duration(h.lateness_ns[MAX])
        )),
        Line::from(format!(
            "compute p99 {}  max {}",
            duration(h.compute_ns[P99]),
            duration(h.compute_ns[MAX])
        )),
        Line::from(format!(
            "misses {} (longest run {})  overruns {}  ticks {}",
            h.misses, h.longest_miss_run, h.overruns, h.ticks
        ))
        .fg(if h.misses == 0 { Color::Reset } else { WARN }),
        Line::from(
            [
                granted(h.fifo_granted, "FIFO"),
                granted(h.mlock_granted, "mlock"),
                granted(h.affinity_granted, "affinity"),
            ]
            .concat(),
        ),
    ];
    frame.render_widget(Paragraph::new(lines).block(Block::bordered().title(" Loop health ")), area);
}

/// A duration in ns as µs, ms or s.
fn duration(ns: u64) -> String {
    match ns {
        n if n < 1_000_000 => format!("{:.1} µs", n as f64 / 1e3),
        n if n < 1_000_000_000 => format!("{:.2} ms", n as f64 / 1e6),
        n => format!("{:.2} s", n as f64 / 1e9),
    }
}

/// A bordered panel with centred lines, for the screens without a node.
fn notice(frame: &mut Frame, area: Rect, title: &'static str, colour: Color, lines: &[Line<'static>]) {
    let block =
        Block::bordered().border_type(BorderType::Thick).border_style(Style::new().fg(colour)).title(title);
    let inner = block.inner(area);
    frame.render_widget(block, area);
    let [middle] = Layout::vertical([Constraint::Length(lines.len() as u16)]).flex(Flex::Center).areas(inner);
    frame.render_widget(Paragraph::new(lines.to_vec()).centered(), middle);
}

fn message_line(frame: &mut Frame, area: Rect, d: &Dashboard) {
    let line = match &d.message {
        Some(v) => Line::from(vec![" › ".into(), v.text.clone().fg(if v.accepted { OK } else { BAD })]),
        None => Line::from(" › commands answer here with the node's verdict").fg(DIM),
    };
    frame.render_widget(Paragraph::new(line), area);
}

fn help_bar(frame: &mut Frame, area: Rect, menu: &FaultMenu) {
    let keys: &[(&str, &str)] = if menu.open {
        &[
            ("↑/↓", "select"),
            ("←/→", "target"),
            ("+/-", "position"),
            ("Enter", "inject (default magnitude)"),
            ("c", "clear selected"),
            ("f/Esc", "close"),
            ("e", "e-stop"),
            ("q", "quit"),
        ]
    } else {
        &[("s", "start"), ("t", "stop"), ("e", "e-stop"), ("r", "reset"), ("f", "fault menu"), ("q", "quit")]
    };
    let spans: Vec<Span> = keys
        .iter()
        .flat_map(|(key, what)| [format!(" {key} ").bold().reversed(), Span::from(format!(" {what}  "))])
        .collect();
    frame.render_widget(Paragraph::new(Line::from(spans)), area);
}

fn fault_menu(frame: &mut Frame, area: Rect, menu: &FaultMenu, fault_mask: u32) {
    let width = area.width.min(90);
    let height = area.height.min(menu.entries.len() as u16 + 2);
    let [row] = Layout::vertical([Constraint::Length(height)]).flex(Flex::Center).areas(area);
    let [popup] = Layout::horizontal([Constraint::Length(width)]).flex(Flex::Center).areas(row);
    frame.render_widget(Clear, popup);
    let selected = &menu.entries[menu.selected];
    let block = Block::bordered()
        .border_type(BorderType::Double)
        .title(" Faults: Enter inject · c clear · f close ".bold())
        .title_bottom(Line::from(format!(
            " default: {} {} ",
            selected.default_magnitude, selected.magnitude_unit
        )));
    let items: Vec<ListItem> = menu
        .entries
        .iter()
        .enumerate()
        .map(|(i, f)| {
            let mut spans = vec![Span::from(format!("{:<3} {}", f.id, f.name))];
            // The selected fault's target, chosen with ←/→ (and +/- for a chain point).
            if let Some(t) = menu.target_text().filter(|_| i == menu.selected) {
                spans.push(format!("  ‹{t}›").bold());
            }
            if fault_mask & (1 << f.kind.index()) != 0 {
                spans.push("  ● active".fg(BAD));
            }
            ListItem::new(Line::from(spans))
        })
        .collect();
    let list = List::new(items).block(block).highlight_symbol("▶ ").highlight_style(Style::new().reversed());
    let mut state = ListState::default().with_selected(Some(menu.selected));
    frame.render_stateful_widget(list, popup, &mut state);
}
