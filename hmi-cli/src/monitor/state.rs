//! The dashboard's state: plain data, no terminal and no bus. The link fills it from the node's
//! `status`, `samples` and a detector's `alarms`, the keys change the menu and the message, and `render` draws it.

use super::targets;
use bus::BusError;
use bus::catalog::{CATALOGUE, FaultInfo, FaultKind, ParsedTarget, TargetKind};
use bus::wire::{Alarm, DRIVES, HmiReply, Sample, Status, Truth};
use std::time::Duration;

/// Sim time the charts show, ns (the last 10 s).
pub const WINDOW_NS: u64 = 10_000_000_000;
/// At most one chart point per this much sim time, ns (10 ms: 1000 points per window).
pub const DECIMATION_NS: u64 = 10_000_000;

/// Everything the dashboard shows.
#[derive(Debug, Clone)]
pub struct Dashboard {
    /// The instance this dashboard watches.
    pub instance: String,
    pub connection: Connection,
    /// The node's latest status (None until one arrived on this connection).
    pub status: Option<Status>,
    /// The latest sample (None until one arrived on this connection).
    pub sample: Option<Sample>,
    /// How long no status has arrived, once that exceeds the link's staleness limit (a hung or
    /// paused node); None while statuses flow.
    pub status_silent_for: Option<Duration>,
    pub traces: Traces,
    pub menu: FaultMenu,
    /// The verdict of the last command the operator sent.
    pub message: Option<Verdict>,
    /// A detector's latest verdict on `alarms` (None until one arrived on this connection).
    pub alarm: Option<Alarm>,
    /// The latest truth: the targets of the faults in force (None until one arrived).
    pub truth: Option<Truth>,
}

impl Dashboard {
    pub fn new(instance: &str) -> Self {
        Self {
            instance: instance.to_owned(),
            connection: Connection::NoSimulator { attempts: 0 },
            status: None,
            sample: None,
            status_silent_for: None,
            traces: Traces::default(),
            menu: FaultMenu::default(),
            message: None,
            alarm: None,
            truth: None,
        }
    }

    /// A new connection: forget what the previous node showed.
    pub fn connected(&mut self) {
        self.connection = Connection::Connected;
        self.forget_node();
    }

    /// The node is gone (or never was): show "no simulator" and forget its data.
    pub fn lost(&mut self, attempts: u64) {
        self.connection = Connection::NoSimulator { attempts };
        self.forget_node();
    }

    /// A node is alive but its services could not be opened yet.
    pub fn reconnecting(&mut self, reason: String) {
        self.connection = Connection::Reconnecting { reason };
        self.forget_node();
    }

    fn forget_node(&mut self) {
        self.status = None;
        self.sample = None;
        self.status_silent_for = None;
        self.alarm = None;
        self.truth = None;
        self.traces.clear();
    }

    pub fn push_sample(&mut self, s: &Sample) {
        self.traces.push(s);
        self.sample = Some(*s);
    }
}

/// Whether the dashboard talks to a node.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Connection {
    /// Subscribed to the node's services.
    Connected,
    /// No live node serves the instance; the link retries, `attempts` so far.
    NoSimulator { attempts: u64 },
    /// A node is alive but its services could not be opened (it is starting, or a bus error);
    /// the link retries.
    Reconnecting { reason: String },
}

/// One channel's rolling window: (sim time s, value) points, oldest first.
#[derive(Debug, Clone, Default)]
pub struct Trace {
    points: Vec<(f64, f64)>,
}

impl Trace {
    pub fn points(&self) -> &[(f64, f64)] {
        &self.points
    }

    /// (min, max) of the values, None when empty.
    pub fn range(&self) -> Option<(f64, f64)> {
        self.points
            .iter()
            .map(|p| p.1)
            .filter(|v| v.is_finite())
            .fold(None, |r, v| Some(r.map_or((v, v), |(lo, hi): (f64, f64)| (lo.min(v), hi.max(v)))))
    }

    fn push(&mut self, t_s: f64, v: f64, oldest_s: f64) {
        self.points.push((t_s, v));
        let stale = self.points.iter().take_while(|p| p.0 < oldest_s).count();
        if stale > 0 {
            self.points.drain(..stale);
        }
    }
}

/// The rolling windows of the charted channels, decimated by sim time.
#[derive(Debug, Clone, Default)]
pub struct Traces {
    /// Chain speed at the head sprocket, m/s.
    pub v_n: Trace,
    /// Head sprocket torque, N·m.
    pub m_gn: Trace,
    /// Tail sprocket torque, N·m.
    pub m_gp: Trace,
    /// Motor currents I0, I1, I2, A.
    pub currents: [Trace; DRIVES],
    last_kept_ns: Option<u64>,
}

impl Traces {
    /// Keeps the sample if at least [`DECIMATION_NS`] after the last kept one; a sample from
    /// before it (a new node) starts the windows afresh.
    pub fn push(&mut self, s: &Sample) {
        if let Some(last) = self.last_kept_ns {
            if s.sim_time_ns < last {
                self.clear();
            } else if s.sim_time_ns < last + DECIMATION_NS {
                return;
            }
        }
        self.last_kept_ns = Some(s.sim_time_ns);
        let t = s.sim_time_ns as f64 / 1e9;
        let oldest = s.sim_time_ns.saturating_sub(WINDOW_NS) as f64 / 1e9;
        self.v_n.push(t, s.v_n_m_s, oldest);
        self.m_gn.push(t, s.m_gn_nm, oldest);
        self.m_gp.push(t, s.m_gp_nm, oldest);
        for (trace, i) in self.currents.iter_mut().zip([s.i0_a, s.i1_a, s.i2_a]) {
            trace.push(t, i, oldest);
        }
    }

    pub fn clear(&mut self) {
        *self = Self::default();
    }

    /// The time axis, s: the window ending at the newest point (or the first 10 s).
    pub fn time_bounds(&self) -> [f64; 2] {
        let end_ns = self.last_kept_ns.unwrap_or(0).max(WINDOW_NS);
        [(end_ns - WINDOW_NS) as f64 / 1e9, end_ns as f64 / 1e9]
    }
}

/// The fault-injection menu: the catalogue with one entry selected, and that entry's target
/// (see [`super::targets`]).
#[derive(Debug, Clone)]
pub struct FaultMenu {
    pub entries: &'static [FaultInfo],
    pub selected: usize,
    pub open: bool,
    /// The chosen target of the selected entry, an index of its choices.
    pub target: usize,
    /// A chain fault's point, m from the tail sprocket.
    pub position_m: f64,
}

impl Default for FaultMenu {
    fn default() -> Self {
        Self {
            entries: &CATALOGUE,
            selected: 0,
            open: false,
            target: 0,
            position_m: targets::START_POSITION_M,
        }
    }
}

impl FaultMenu {
    pub fn up(&mut self) {
        self.selected = self.selected.checked_sub(1).unwrap_or(self.entries.len() - 1);
        self.target = 0;
    }

    pub fn down(&mut self) {
        self.selected = (self.selected + 1) % self.entries.len();
        self.target = 0;
    }

    pub fn selected_info(&self) -> &'static FaultInfo {
        &self.entries[self.selected]
    }

    pub fn selected_kind(&self) -> FaultKind {
        self.selected_info().kind
    }

    /// The next (`step` 1) or previous (−1) target of the selected entry, wrapping around.
    pub fn cycle_target(&mut self, step: isize) {
        let n = targets::count(self.selected_info().target);
        if n > 0 {
            self.target = (self.target as isize + step).rem_euclid(n as isize) as usize;
        }
    }

    /// Moves a chain fault's point by `steps` of [`targets::POSITION_STEP_M`].
    pub fn move_position(&mut self, steps: f64) {
        if self.selected_info().target == TargetKind::ChainPosition {
            self.position_m = targets::moved(self.position_m, steps);
        }
    }

    /// The selected entry's target, parsed (`None`: its default, or it takes none).
    pub fn selected_target(&self) -> Option<ParsedTarget> {
        targets::parsed(self.selected_info(), self.target, self.position_m)
    }

    /// The selected target as the grammar writes it (`d1`, `v_n`, `upper:100m`; `every drive`).
    pub fn target_text(&self) -> Option<String> {
        let info = self.selected_info();
        match info.target {
            TargetKind::None => None,
            kind => Some(targets::text(kind, self.target, self.position_m).unwrap_or("every drive".into())),
        }
    }
}

/// The node's verdict on one command, as the message line shows it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Verdict {
    pub text: String,
    pub accepted: bool,
}

impl Verdict {
    /// "start accepted at tick N", "start refused: <the node's reason>", or what went wrong on
    /// the way.
    pub fn of(command: &str, outcome: &Result<HmiReply, BusError>) -> Self {
        match outcome {
            Ok(r) if r.accepted == 1 => {
                Self { text: format!("{command} accepted at tick {}", r.tick), accepted: true }
            }
            Ok(r) => Self { text: format!("{command} refused: {}", r.reason_text()), accepted: false },
            Err(BusError::NoNode { instance }) => {
                Self { text: format!("{command}: no simulator on instance `{instance}`"), accepted: false }
            }
            Err(BusError::Timeout { timeout_ms, .. }) => {
                Self { text: format!("{command}: no reply within {timeout_ms} ms"), accepted: false }
            }
            Err(e) => Self { text: format!("{command} failed: {e}"), accepted: false },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use bus::wire::fixed_text;

    fn sample(t_ms: u64, v: f64) -> Sample {
        Sample { tick: t_ms, sim_time_ns: t_ms * 1_000_000, v_n_m_s: v, ..Default::default() }
    }

    #[test]
    fn traces_keep_one_point_per_10_ms_over_10_s() {
        let mut t = Traces::default();
        for ms in 1..=20_000 {
            t.push(&sample(ms, ms as f64));
        }
        let p = t.v_n.points();
        assert_eq!(p.len(), 1001, "10 s at one point per 10 ms, both ends included");
        assert_eq!((p[0].1, p[1000].1), (9_991.0, 19_991.0), "kept at 1, 11, 21 … ms");
        let [t0, t1] = t.time_bounds();
        assert!((t0 - 9.991).abs() < 1e-9 && (t1 - 19.991).abs() < 1e-9, "{t0} … {t1}");
        assert_eq!(t.v_n.range(), Some((9_991.0, 19_991.0)));
    }

    #[test]
    fn traces_restart_when_sim_time_goes_back() {
        let mut t = Traces::default();
        t.push(&sample(5_000, 1.0));
        t.push(&sample(1, 2.0));
        assert_eq!(t.v_n.points(), &[(0.001, 2.0)]);
        assert_eq!(t.time_bounds(), [0.0, 10.0]);
    }

    #[test]
    fn the_menu_cycles_the_selected_faults_targets() {
        let mut m = FaultMenu::default();
        assert_eq!(m.target_text(), None, "U1 takes no target");
        m.cycle_target(1);
        assert_eq!((m.target, m.selected_target()), (0, None));
        while m.selected_kind() != FaultKind::SensorStuck {
            m.down();
        }
        assert_eq!(m.target_text().as_deref(), Some(bus::catalog::CHANNEL_NAMES[0]));
        m.cycle_target(-1);
        assert_eq!(m.target_text().as_deref(), Some(bus::catalog::CHANNEL_NAMES[5]));
        m.up();
        m.down();
        assert_eq!(m.target, 0, "a new selection starts at its first target");
        while m.selected_kind() != FaultKind::ChainJam {
            m.up();
        }
        m.cycle_target(2);
        m.move_position(2.0);
        assert_eq!(m.target_text().as_deref(), Some("both:120m"));
        let want = bus::catalog::Target::Chain { tendon: bus::catalog::Tendon::Both, position_m: 120.0 };
        assert_eq!(m.selected_target(), Some(ParsedTarget::Other(want)));
    }

    #[test]
    fn menu_wraps_around_the_catalogue() {
        let mut m = FaultMenu::default();
        m.up();
        assert_eq!(m.entries[m.selected].id, CATALOGUE[CATALOGUE.len() - 1].id);
        m.down();
        assert_eq!(m.selected_kind(), FaultKind::SupplyDrop);
    }

    #[test]
    fn verdicts_read_as_sentences() {
        let ok = HmiReply { accepted: 1, tick: 42, ..Default::default() };
        assert_eq!(Verdict::of("start", &Ok(ok)).text, "start accepted at tick 42");
        let no = HmiReply { reason: fixed_text("e-stop latched, send reset first"), ..Default::default() };
        let v = Verdict::of("start", &Ok(no));
        assert_eq!(v.text, "start refused: e-stop latched, send reset first");
        assert!(!v.accepted);
        let gone = Verdict::of("stop", &Err(BusError::NoNode { instance: "x".into() }));
        assert_eq!(gone.text, "stop: no simulator on instance `x`");
    }
}
