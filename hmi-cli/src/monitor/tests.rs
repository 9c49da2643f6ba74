//! The dashboard's screens, rendered into `TestBackend` and read back as text (and colours).

use super::render::render;
use super::state::{Connection, Dashboard};
use bus::catalog::FaultKind;
use bus::catalog::{RunState, TripKind};
use bus::wire::{DriveStatus, LoopHealth, Sample, Status};
use ratatui::Terminal;
use ratatui::backend::TestBackend;
use ratatui::buffer::Buffer;
use ratatui::style::Color;

/// The screen as one string per row, and its buffer for colour checks.
fn draw(d: &Dashboard, width: u16, height: u16) -> (Vec<String>, Buffer) {
    let mut terminal = Terminal::new(TestBackend::new(width, height)).unwrap();
    terminal.draw(|frame| render(frame, d)).unwrap();
    let buf = terminal.backend().buffer().clone();
    let rows = (0..height).map(|y| (0..width).map(|x| buf[(x, y)].symbol()).collect::<String>()).collect();
    (rows, buf)
}

fn contains(rows: &[String], text: &str) -> bool {
    rows.iter().any(|r| r.contains(text))
}

/// The colour of the lamp (`●`) just before `label` on the row that contains `row_text`.
fn lamp_colour(rows: &[String], buf: &Buffer, row_text: &str, label: &str) -> Color {
    let y =
        rows.iter().position(|r| r.contains(row_text)).unwrap_or_else(|| panic!("no row with {row_text:?}"));
    let cells: Vec<&str> = (0..buf.area.width).map(|x| buf[(x, y as u16)].symbol()).collect();
    let at = (0..cells.len())
        .find(|&i| cells[i..].concat().starts_with(label))
        .unwrap_or_else(|| panic!("no {label:?} in {:?}", rows[y]));
    let dot = (0..at).rev().find(|&i| cells[i] == "●").expect("a lamp before the label");
    buf[(dot as u16, y as u16)].fg
}

fn bit(kind: FaultKind) -> u32 {
    1 << kind.index()
}

fn running() -> Dashboard {
    let drive = DriveStatus { control_voltage: 1, contactor: 1, current_a: 69.6, ..Default::default() };
    let status = Status {
        tick: 12_345,
        sim_time_ns: 12_346_000_000,
        tick_ns: 1_000_000,
        run_state: RunState::Running.code(),
        time_mode: bus::wire::TIME_REALTIME,
        speed: 1.0,
        breaker_closed: 1,
        fault_mask: bit(FaultKind::MaterialOverload) | bit(FaultKind::VnTransducer),
        drives: [drive; 3],
        health: LoopHealth {
            lateness_ns: [52_600, 394_500, 3_629_100, 3_778_600],
            misses: 25,
            longest_miss_run: 3,
            fifo_granted: 1,
            ..Default::default()
        },
        ..Default::default()
    };
    let mut d = Dashboard::new("face-7");
    d.connected();
    for ms in 0..=12_346u64 {
        let t = ms as f64 / 1e3;
        d.push_sample(&Sample {
            tick: ms,
            sim_time_ns: ms * 1_000_000,
            v_n_m_s: 1.2 * (1.0 - (-t).exp()),
            m_gn_nm: 20_000.0 + 500.0 * t.sin(),
            m_gp_nm: 9_000.0,
            i0_a: 69.6,
            i1_a: 69.6,
            i2_a: 91.9,
            ..Default::default()
        });
    }
    d.status = Some(status);
    d
}

#[test]
fn a_running_node_shows_its_state_lamps_faults_and_loop_health() {
    let d = running();
    let (rows, buf) = draw(&d, 160, 50);
    let screen = rows.join("\n");
    for text in [
        "instance `face-7`",
        "connected",
        "Running",
        "control local",
        "time realtime ×1",
        "tick 12345",
        "e-stop ● clear",
        "breaker ● closed",
        "0 main  ● on     ● closed",
        "2 aux   ● on     ● closed",
        "Active faults (2)",
        "U3  overload by material",
        "U6  v_n transducer fault",
        "lateness p50 52.6 µs  p99 394.5 µs  max 3.78 ms",
        "misses 25 (longest run 3)",
        "FIFO yes",
        "v_n 1.2000 m/s",
        " s  start",
        " f  fault menu",
        " q  quit",
    ] {
        assert!(screen.contains(text), "{text:?} missing from\n{screen}");
    }
    assert_eq!(lamp_colour(&rows, &buf, "1 main", "closed"), Color::Green);
    assert_eq!(lamp_colour(&rows, &buf, "1 main", "none"), Color::Green);
    assert_eq!(lamp_colour(&rows, &buf, "U3  overload", "U3"), Color::Red);
    assert!(
        screen.contains('⣿') || screen.chars().any(|c| ('\u{2801}'..='\u{28ff}').contains(&c)),
        "no chart"
    );
}

#[test]
fn an_estop_opens_every_lamp_and_names_the_trip() {
    let mut d = running();
    let s = d.status.as_mut().unwrap();
    s.run_state = RunState::EStop.code();
    s.estop = 1;
    s.breaker_closed = 0;
    for x in &mut s.drives {
        *x = DriveStatus { trip_code: TripKind::EStop.code(), ..Default::default() };
    }
    s.drives[1].trip_code = TripKind::Overload.code();
    s.drives[1].trip_value = 1234.56;
    let (rows, buf) = draw(&d, 160, 50);
    for text in [
        "EStop",
        "e-stop ● LATCHED",
        "breaker ● OPEN",
        "0 main  ● off    ● open",
        "● estop",
        "● overload 1235",
    ] {
        assert!(contains(&rows, text), "{text:?} missing from\n{}", rows.join("\n"));
    }
    assert_eq!(lamp_colour(&rows, &buf, "0 main", "open"), Color::Red);
    assert_eq!(lamp_colour(&rows, &buf, "1 main", "overload"), Color::Red);
    assert_eq!(lamp_colour(&rows, &buf, "e-stop", "LATCHED"), Color::Red);
}

#[test]
fn without_a_node_the_screen_says_no_simulator_and_names_the_instance() {
    let mut d = Dashboard::new("face-7");
    d.lost(3);
    let (rows, _) = draw(&d, 120, 40);
    let screen = rows.join("\n");
    for text in
        ["no simulator on instance `face-7`", "attempt 3", "scraper-sim run --instance face-7", "q quits"]
    {
        assert!(screen.contains(text), "{text:?} missing from\n{screen}");
    }
    assert!(!screen.contains("Switchgear"), "no stale lamps without a node:\n{screen}");
}

#[test]
fn losing_the_node_forgets_its_data() {
    let mut d = running();
    d.lost(1);
    assert_eq!(d.connection, Connection::NoSimulator { attempts: 1 });
    assert!(d.status.is_none() && d.traces.v_n.points().is_empty());
}

#[test]
fn the_fault_menu_lists_the_catalogue_and_marks_active_faults() {
    let mut d = running();
    d.menu.open = true;
    d.menu.selected = 2;
    let (rows, _) = draw(&d, 160, 50);
    let screen = rows.join("\n");
    for text in [
        "U1  supply drop",
        "U2  dust in the lower gutter space",
        "▶ U3  overload by material  ● active",
        "U4  M_gp transducer fault",
        "U5  M_gn transducer fault",
        "U6  v_n transducer fault  ● active",
        "PS  sagging phase a of the drive feeders",
        "PL  loss of phase a of the drive feeders (blown fuse)",
        "default: 100 added kg/m of material",
        "Enter  inject (default magnitude)",
        " c  clear selected",
    ] {
        assert!(screen.contains(text), "{text:?} missing from\n{screen}");
    }
}

#[test]
fn the_fault_menu_shows_the_selected_faults_target() {
    let mut d = running();
    d.menu.open = true;
    d.menu.selected = FaultKind::ContactorWelded.index();
    d.menu.target = 2;
    let (rows, _) = draw(&d, 160, 50);
    let screen = rows.join("\n");
    assert!(screen.contains("▶ KW  main contactor welded (stays closed)  ‹d1›"), "{screen}");
    assert!(screen.contains("←/→  target") && screen.contains("+/-  position"), "{screen}");
    d.menu.selected = FaultKind::ChainJam.index();
    d.menu.target = 1;
    let (rows, _) = draw(&d, 160, 50);
    assert!(contains(&rows, "▶ CJ  chain jam (local obstruction)  ‹lower:100m›"), "{}", rows.join("\n"));
    d.menu.selected = FaultKind::SupplyDrop.index();
    let (rows, _) = draw(&d, 160, 50);
    assert!(!contains(&rows, "‹"), "U1 takes no target");
}

#[test]
fn the_fault_menu_opens_without_a_node_too() {
    let mut d = Dashboard::new("x");
    d.menu.open = true;
    let (rows, _) = draw(&d, 100, 30);
    assert!(contains(&rows, "▶ U1  supply drop") && contains(&rows, "PL  loss of phase a"));
}

#[test]
fn small_terminals_still_draw() {
    for (w, h) in [(80, 24), (40, 10), (10, 4), (1, 1)] {
        let mut d = running();
        draw(&d, w, h);
        d.menu.open = true;
        draw(&d, w, h);
        d.lost(1);
        draw(&d, w, h);
    }
}

#[test]
fn the_detectors_latest_verdict_shows_beside_the_faults_in_force() {
    let mut d = running();
    let (rows, _) = draw(&d, 120, 40);
    assert!(contains(&rows, "detector: none"), "{}", rows.join("\n"));
    d.alarm = Some(bus::wire::Alarm {
        tick: 12_340,
        alarm: 1,
        fault_code: FaultKind::MaterialOverload.index() as u8 + 1,
        score: 3.25,
        ..Default::default()
    });
    let (rows, buf) = draw(&d, 120, 40);
    let id = FaultKind::MaterialOverload.id();
    let line = format!("detector: ALARM fault {id} score 3.25 @ 12340");
    assert!(contains(&rows, &line), "{line:?} missing from\n{}", rows.join("\n"));
    // The truth stays beside it: the faults in force, in the same box.
    assert!(contains(&rows, "Active faults (2)"), "{}", rows.join("\n"));
    assert_eq!(
        lamp_colour(&rows, &buf, "detector: ALARM", "detector"),
        lamp_colour(&rows, &buf, "U6 ", "U6")
    );
    d.alarm = Some(bus::wire::Alarm { tick: 12_341, alarm: 0, score: -0.5, ..Default::default() });
    let (rows, _) = draw(&d, 120, 40);
    assert!(contains(&rows, "detector: quiet fault - score -0.50 @ 12341"), "{}", rows.join("\n"));
    d.lost(1);
    assert!(d.alarm.is_none(), "a lost node's verdicts are forgotten");
}

#[test]
fn each_fault_in_force_shows_its_target_from_the_truth() {
    use bus::wire::{FaultLabel, TENDON_BOTH, Truth};
    let mut d = running();
    let (cb, ts, kw) = (FaultKind::ChainBreak, FaultKind::SensorStuck, FaultKind::ContactorWelded);
    d.status.as_mut().unwrap().fault_mask = bit(cb) | bit(ts) | bit(kw);
    // Before the first truth the panel names the faults alone.
    let (rows, _) = draw(&d, 160, 50);
    assert!(contains(&rows, "CB  chain break") && !contains(&rows, "‹"), "{}", rows.join("\n"));
    let label =
        |kind: FaultKind| FaultLabel { kind: kind.index() as u8 + 1, active: 1, ..Default::default() };
    let mut t = Truth::default();
    t.faults[cb.index()] = FaultLabel { tendon: TENDON_BOTH, position_m: 120.0, ..label(cb) };
    t.faults[ts.index()] = FaultLabel { channel: 3, ..label(ts) }; // v_n
    t.faults[kw.index()] = FaultLabel { drive_mask: 0b111, ..label(kw) }; // every drive: no target
    d.truth = Some(t);
    let (rows, _) = draw(&d, 160, 50);
    let screen = rows.join("\n");
    assert!(screen.contains("CB  chain break  ‹both:120m›"), "{screen}");
    assert!(screen.contains("TS  transducer stuck at a value  ‹v_n›"), "{screen}");
    assert!(
        screen.contains("KW  main contactor welded (stays closed)") && !screen.contains("closed)  ‹"),
        "{screen}"
    );
}
