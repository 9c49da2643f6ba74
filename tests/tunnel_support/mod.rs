//! Shared by the `tunnel_*` tests: two "hosts" in two network namespaces joined by a veth pair
//! connected to nothing else (a private IPv4 /30 of the test's own), each with its own
//! iceoryx2 prefix and root directory, so that no shared memory is shared between them; the
//! processes of a host are started in its namespace with `ip netns exec`. Everything is removed
//! on drop, also when the test fails. Needs root: [`NetPair::create`] returns `None` (and says
//! why) without it.

#![allow(dead_code)]

use crate::node_support::{ChildProc, PATIENCE, bin, workspace_bin};
use bus::services::{self, Config};
use std::path::PathBuf;
use std::process::Command;
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::{Mutex, MutexGuard};
use std::time::{Duration, Instant};

static COUNTER: AtomicU32 = AtomicU32::new(0);

/// Held by each pair while it lives, so that the tests of one binary run one pair at a time.
/// Each pair is a node at 1 kHz, two tunnels and clients: several at once oversubscribe a
/// two-core machine, and then the tests measure the scheduler (a tunnel descheduled for a
/// second) instead of the link's behaviour they are about (watchdog trips, unreachable, back).
static ONE_PAIR_AT_A_TIME: Mutex<()> = Mutex::new(());

/// The tunnels' port on the veth.
pub const PORT: u16 = 7447;

/// One side of the pair.
#[derive(Debug, Clone)]
pub struct Host {
    /// Network namespace.
    pub netns: String,
    /// The end of the veth pair inside it.
    pub veth: String,
    /// Its address on the veth.
    pub addr: String,
    /// iceoryx2 file-name prefix.
    pub prefix: String,
    /// iceoryx2 root directory.
    pub root: PathBuf,
}

impl Host {
    /// Its iceoryx2 configuration (what a process started with [`Host::command`] uses).
    pub fn config(&self) -> Config {
        services::config_with(Some(&self.prefix), Some(self.root.to_str().unwrap())).unwrap()
    }

    /// `ip netns exec <netns> <program>` with this host's iceoryx2 prefix and root.
    pub fn command(&self, program: &std::path::Path) -> Command {
        let mut c = Command::new("ip");
        c.args(["netns", "exec", &self.netns]).arg(program);
        c.env(services::PREFIX_ENV, &self.prefix).env(services::ROOT_ENV, &self.root);
        c.current_dir(env!("CARGO_MANIFEST_DIR"));
        c
    }

    /// `scraper-sim <args>` on this host.
    pub fn sim(&self, args: &[&str]) -> Command {
        let mut c = self.command(std::path::Path::new(bin().get_program()));
        c.args(args);
        c
    }

    /// A workspace binary (`scraper-ctl`, `scraper-hmi`) on this host.
    pub fn tool(&self, name: &str, args: &[&str]) -> Command {
        let mut c = self.command(&workspace_bin(name));
        c.args(args);
        c
    }

    /// `ip -n <netns> <args>`, which must succeed.
    pub fn ip(&self, args: &[&str]) {
        ip(&[&["-n", &self.netns], args].concat());
    }

    /// The tunnel endpoint on its address.
    pub fn endpoint(&self) -> String {
        format!("tcp/{}:{PORT}", self.addr)
    }
}

/// Runs `ip <args>`; panics with its stderr unless it succeeds.
fn ip(args: &[&str]) {
    let o = Command::new("ip").args(args).output().expect("run ip");
    assert!(o.status.success(), "ip {}: {}", args.join(" "), String::from_utf8_lossy(&o.stderr));
}

/// Why the pair cannot be made here, if it cannot.
fn unavailable() -> Option<String> {
    // SAFETY: geteuid has no preconditions.
    if unsafe { libc::geteuid() } != 0 {
        return Some("not root (network namespaces need root; CI runs as root)".into());
    }
    match Command::new("ip").arg("-V").output() {
        Ok(o) if o.status.success() => None,
        _ => Some("`ip` (iproute2) is not installed".into()),
    }
}

/// Two hosts and the veth between them; both namespaces (and with them the veth) and both
/// iceoryx2 roots and prefixes' files are removed on drop.
pub struct NetPair {
    pub a: Host,
    pub b: Host,
    /// Released after [`Drop`] has removed the pair (a field is dropped after `drop` runs).
    _turn: MutexGuard<'static, ()>,
}

impl NetPair {
    /// Creates the pair, or prints why not and returns `None` (the caller skips).
    pub fn create(tag: &str) -> Option<Self> {
        if let Some(why) = unavailable() {
            eprintln!("skipped: {why}");
            return None;
        }
        // A test that failed with the pair held poisons the lock; the pair was removed all the same.
        let turn = ONE_PAIR_AT_A_TIME.lock().unwrap_or_else(|p| p.into_inner());
        let pid = std::process::id();
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let host = |side: &str, last: u8| Host {
            netns: format!("sst-{tag}-{side}-{pid}-{n}"),
            // Interface names are at most 15 bytes.
            veth: format!("st{side}{}{n}", pid % 1_000_000),
            addr: format!("10.201.{}.{last}", n % 250),
            prefix: format!("sst_{side}_{pid}_{n}_"),
            root: std::env::temp_dir().join(format!("sst-{tag}-{pid}-{n}-{side}")),
        };
        let pair = Self { a: host("a", 1), b: host("b", 2), _turn: turn };
        for h in [&pair.a, &pair.b] {
            std::fs::create_dir_all(&h.root).unwrap();
            ip(&["netns", "add", &h.netns]);
        }
        ip(&["link", "add", &pair.a.veth, "type", "veth", "peer", "name", &pair.b.veth]);
        for h in [&pair.a, &pair.b] {
            ip(&["link", "set", &h.veth, "netns", &h.netns]);
            h.ip(&["link", "set", "lo", "up"]);
            h.ip(&["addr", "add", &format!("{}/30", h.addr), "dev", &h.veth]);
            h.ip(&["link", "set", &h.veth, "up"]);
        }
        Some(pair)
    }

    /// Takes the link down (`ip link set <veth> down` on A's end).
    pub fn cut(&self) {
        self.a.ip(&["link", "set", &self.a.veth, "down"]);
    }

    /// Brings it back up.
    pub fn restore(&self) {
        self.a.ip(&["link", "set", &self.a.veth, "up"]);
    }

    /// `scraper-sim tunnel` on both hosts (A listens, B connects), waiting until both run.
    pub fn tunnels(&self, instance: &str) -> (ChildProc, ChildProc) {
        // Their warnings (a lost peer, a descriptor not served) are in their stderr for a failure.
        let a = tunnel_logged(&self.a, instance, &["--listen", &self.a.endpoint()], "a");
        let b = tunnel_logged(&self.b, instance, &["--connect", &self.a.endpoint()], "b");
        (a, b)
    }
}

/// `scraper-sim tunnel --instance <instance> <args>` on `host`, once it has said it runs; its
/// stderr holds only what the tunnel itself says (no library logs).
pub fn tunnel(host: &Host, instance: &str, args: &[&str], side: &str) -> ChildProc {
    spawn_tunnel(host, instance, args, side, |_| {})
}

/// [`tunnel`] with the libraries' warnings (`RUST_LOG=warn`) in its stderr too, for a failure.
pub fn tunnel_logged(host: &Host, instance: &str, args: &[&str], side: &str) -> ChildProc {
    spawn_tunnel(host, instance, args, side, |c| {
        c.env("RUST_LOG", "warn");
    })
}

fn spawn_tunnel(
    host: &Host,
    instance: &str,
    args: &[&str],
    side: &str,
    env: impl Fn(&mut Command),
) -> ChildProc {
    let mut cmd = host.sim(&["tunnel", "--instance", instance]);
    cmd.args(args);
    env(&mut cmd);
    let mut p = ChildProc::spawn(&mut cmd, &format!("tunnel-{instance}-{side}"));
    let t0 = Instant::now();
    while !p.stdout().contains("tunnel: scraper/") {
        assert!(p.running(), "tunnel on {side} exited: {}", p.stderr());
        assert!(t0.elapsed() < PATIENCE, "tunnel on {side} did not start: {}", p.stderr());
        std::thread::sleep(Duration::from_millis(10));
    }
    p
}

impl Drop for NetPair {
    fn drop(&mut self) {
        for h in [&self.a, &self.b] {
            let _ = Command::new("ip").args(["netns", "del", &h.netns]).output();
            let _ = std::fs::remove_dir_all(&h.root);
            for e in std::fs::read_dir("/dev/shm").into_iter().flatten().flatten() {
                if e.file_name().to_string_lossy().starts_with(&h.prefix) {
                    let _ = std::fs::remove_file(e.path());
                }
            }
        }
    }
}

/// Waits (up to [`PATIENCE`]) for `what` to hold, checking `alive` for a process gone.
pub fn wait_for(what: &str, mut alive: impl FnMut() -> Option<String>, mut done: impl FnMut() -> bool) {
    let t0 = Instant::now();
    while !done() {
        if let Some(why) = alive() {
            panic!("waiting for {what}: {why}");
        }
        assert!(t0.elapsed() < PATIENCE, "never saw {what}");
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// A controller of the test's own on a host: a thread that sends a frame for the next tick
/// with a new heartbeat every `period` (drives off), until stopped or dropped.
pub struct Heartbeat {
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
    thread: Option<std::thread::JoinHandle<u64>>,
}

impl Heartbeat {
    pub fn start(host: &Host, instance: &str, period: Duration) -> Self {
        let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let (config, instance, flag) = (host.config(), instance.to_owned(), stop.clone());
        let thread = std::thread::spawn(move || {
            let bus = bus::client::Bus::open_unchecked_in(&instance, config).unwrap();
            let control = bus.controller().unwrap();
            let mut heartbeat = 0;
            while !flag.load(Ordering::Relaxed) {
                heartbeat += 1;
                let c = bus::wire::ControlCommand {
                    for_tick: bus::wire::FOR_NEXT_TICK,
                    heartbeat,
                    ..Default::default()
                };
                control.send(c).unwrap();
                std::thread::sleep(period);
            }
            heartbeat
        });
        Self { stop, thread: Some(thread) }
    }

    /// Stops sending; the heartbeats sent.
    pub fn stop(mut self) -> u64 {
        self.stop.store(true, Ordering::Relaxed);
        self.thread.take().unwrap().join().unwrap()
    }
}

impl Drop for Heartbeat {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// Every status a subscription has delivered, in order, with the tick of the watchdog trip.
pub struct StatusLog {
    sub: bus::client::Subscription<bus::wire::Status>,
    pub all: Vec<bus::wire::Status>,
}

impl StatusLog {
    /// Subscribes on `host` (its services exist as soon as its tunnel runs).
    pub fn on(host: &Host, instance: &str) -> (bus::client::Bus, Self) {
        let bus = bus::client::Bus::open_unchecked_in(instance, host.config()).unwrap();
        let sub = bus.status(2048).unwrap();
        (bus, Self { sub, all: Vec::new() })
    }

    pub fn pump(&mut self) {
        self.sub.drain_into(&mut self.all).unwrap();
    }

    /// Pumps until a status from now on satisfies `pred`; returns it.
    pub fn until(
        &mut self,
        what: &str,
        mut alive: impl FnMut() -> Option<String>,
        pred: impl Fn(&bus::wire::Status) -> bool,
    ) -> bus::wire::Status {
        let mut seen = self.all.len();
        let mut found = None;
        wait_for(what, &mut alive, || {
            self.pump();
            found = self.all[seen..].iter().find(|s| pred(s)).copied();
            seen = self.all.len();
            found.is_some()
        });
        found.unwrap()
    }
}

/// Whether any drive is tripped.
pub fn tripped(s: &bus::wire::Status) -> bool {
    s.drives.iter().any(|d| d.trip_code != 0)
}

/// Checks a watchdog trip in `log` (of the host with the node): every drive tripped by the
/// watchdog on one tick, no more than `watchdog_ns` + 1 tick after the last heartbeat change
/// the node saw. Returns (last heartbeat tick, trip tick).
pub fn assert_watchdog_trip(
    log: &StatusLog,
    trip: &bus::wire::Status,
    watchdog_ns: u64,
    dt_ns: u64,
) -> (u64, u64) {
    let code = sim_core::switchgear::TripKind::Watchdog.code();
    for (d, ds) in trip.drives.iter().enumerate() {
        assert_eq!(ds.trip_code, code, "drive {d}: cause {} (watchdog is {code}): {trip:?}", ds.trip_code);
        assert_eq!(ds.trip_tick, trip.drives[0].trip_tick, "every drive on the same tick");
    }
    let trip_tick = trip.drives[0].trip_tick;
    let window: Vec<&bus::wire::Status> = log.all.iter().filter(|s| s.tick <= trip_tick).collect();
    let last = window
        .windows(2)
        .rev()
        .find(|w| w[1].controller_heartbeat != w[0].controller_heartbeat)
        .map(|w| w[1].tick)
        .expect("a heartbeat change before the trip");
    for w in window.windows(2).filter(|w| w[1].tick >= last) {
        assert_eq!(w[1].tick, w[0].tick + 1, "a status was lost before the trip");
    }
    let ticks = trip_tick - last;
    assert!(
        ticks * dt_ns <= watchdog_ns + dt_ns,
        "tripped {ticks} ticks after the last heartbeat (tick {last} → {trip_tick}): more than the watchdog + 1 tick"
    );
    assert!(ticks * dt_ns >= watchdog_ns / 2, "tripped only {ticks} ticks after the last heartbeat");
    (last, trip_tick)
}

/// Waits until a command sent on B's `control` arrives on A's (the link is up and bridged),
/// so that a node started next hears its controller from its first tick.
pub fn wait_control_crosses(pair: &NetPair, instance: &str) {
    let bus = bus::client::Bus::open_unchecked_in(instance, pair.a.config()).unwrap();
    let name = services::service_name(instance, services::Leaf::Control).unwrap();
    let node = iceoryx2::prelude::NodeBuilder::new()
        .config(&pair.a.config())
        .create::<iceoryx2::prelude::ipc::Service>()
        .unwrap();
    let service = node
        .service_builder(&name)
        .publish_subscribe::<bus::wire::ControlCommand>()
        .open_with_attributes(&services::wire_attributes())
        .unwrap();
    let sub = service.subscriber_builder().create().unwrap();
    wait_for("a command from B on A's control", || None, || matches!(sub.receive(), Ok(Some(_))));
    drop(bus);
}
