//! Shared by the `node_*` tests: start the real `scraper-sim run` on a unique instance, wait
//! until its services are up, stop it by its own PID, and always clean up.

#![allow(dead_code)]

use bus::client::{Bus, Subscription, TickListener};
use bus::wire::Sample;
use std::path::PathBuf;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

/// Longest wait for a node to come up or exit; a safety net against a hung test, not a timing
/// assertion.
pub const PATIENCE: Duration = Duration::from_secs(120);

static COUNTER: AtomicU32 = AtomicU32::new(0);

/// Cleans up a test's own iceoryx2 prefix once its processes have ended: opening a bus there
/// removes what dead nodes left, then the prefix's node counter goes, which outlives them all.
pub fn cleanup_test_prefix(prefix: &str) {
    if let Ok(config) = bus::services::config_with(Some(prefix), None) {
        drop(bus::client::Bus::open_unchecked_in("cleanup", config));
    }
    bus::services::remove_node_counter(prefix);
}

/// A fresh instance name per test and process.
pub fn unique_instance(tag: &str) -> String {
    format!("t-{tag}-{}-{}", std::process::id(), COUNTER.fetch_add(1, Ordering::Relaxed))
}

/// A binary of the workspace beside the test executable (`target/release/…`): tests run from
/// `target/release/deps/`.
pub fn workspace_bin(name: &str) -> PathBuf {
    let exe = std::env::current_exe().expect("the test's own path");
    let p = exe.parent().and_then(|d| d.parent()).expect("target/release").join(name);
    assert!(
        p.exists(),
        "{} is missing: build the workspace first (cargo build --release --workspace)",
        p.display()
    );
    p
}

pub fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_scraper-sim"));
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

/// A child process with its stdout and stderr in temporary files: SIGKILLed (by its PID) and
/// reaped on drop if still running, and its files removed. The node's and the controllers'
/// wrappers are built on it.
pub struct ChildProc {
    child: Child,
    out: PathBuf,
    err: PathBuf,
    exited: Option<ExitStatus>,
}

impl ChildProc {
    /// Starts `cmd` with stdin closed, stdout and stderr into `<temp>/<stem>.out` and `.err`.
    pub fn spawn(cmd: &mut Command, stem: &str) -> Self {
        let dir = std::env::temp_dir();
        let out = dir.join(format!("{stem}.out"));
        let err = dir.join(format!("{stem}.err"));
        let child = cmd
            .stdin(Stdio::null())
            .stdout(std::fs::File::create(&out).unwrap())
            .stderr(std::fs::File::create(&err).unwrap())
            .spawn()
            .unwrap_or_else(|e| panic!("start {:?}: {e}", cmd.get_program()));
        Self { child, out, err, exited: None }
    }

    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// Whether the process is still running.
    pub fn running(&mut self) -> bool {
        if self.exited.is_some() {
            return false;
        }
        match self.child.try_wait().unwrap() {
            Some(s) => {
                self.exited = Some(s);
                false
            }
            None => true,
        }
    }

    /// SIGKILL to this child only, and reap it.
    pub fn kill(&mut self) {
        let _ = self.child.kill();
        self.exited = Some(self.child.wait().unwrap());
    }

    /// `kill <sig> <pid>` to this child only.
    pub fn signal(&self, sig: &str) {
        let s = Command::new("kill").args([sig, &self.pid().to_string()]).status().expect("run kill");
        assert!(s.success(), "kill {sig} {}", self.pid());
    }

    /// Waits for the exit (SIGKILL after [`PATIENCE`]).
    pub fn wait_exit(&mut self) -> ExitStatus {
        let t0 = Instant::now();
        while self.running() {
            if t0.elapsed() > PATIENCE {
                self.kill();
                break;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        self.exited.unwrap()
    }

    pub fn stdout(&self) -> String {
        std::fs::read_to_string(&self.out).unwrap_or_default()
    }

    pub fn stderr(&self) -> String {
        std::fs::read_to_string(&self.err).unwrap_or_default()
    }
}

impl Drop for ChildProc {
    fn drop(&mut self) {
        if self.exited.is_none() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
        // SCRAPER_TEST_KEEP_OUTPUT=1 keeps them, to read after a failure.
        if std::env::var_os("SCRAPER_TEST_KEEP_OUTPUT").is_none() {
            let _ = std::fs::remove_file(&self.out);
            let _ = std::fs::remove_file(&self.err);
        }
    }
}

/// A running node; killed (SIGKILL, by PID) and reaped on drop if still running.
pub struct NodeProc {
    pub instance: String,
    process: ChildProc,
    /// The iceoryx2 configuration the node runs under.
    pub config: bus::services::Config,
}

/// What a node printed and how it ended.
pub struct Finished {
    pub status: ExitStatus,
    pub stdout: String,
    pub stderr: String,
}

impl NodeProc {
    /// `scraper-sim run --instance <instance> <args>`, output into temporary files.
    pub fn start(instance: &str, args: &[&str]) -> Self {
        Self::start_with_prefix(instance, args, None)
    }

    /// Like [`NodeProc::start`], under its own iceoryx2 prefix (`SCRAPER_IOX_PREFIX`): nothing
    /// outside sees its nodes or services.
    pub fn start_with_prefix(instance: &str, args: &[&str], prefix: Option<&str>) -> Self {
        let mut cmd = bin();
        if let Some(p) = prefix {
            cmd.env(bus::services::PREFIX_ENV, p);
        }
        cmd.args(["run", "--instance", instance]).args(args);
        let process = ChildProc::spawn(&mut cmd, &format!("scraper-{instance}"));
        let config = bus::services::config_with(prefix, None).unwrap();
        Self { instance: instance.to_owned(), process, config }
    }

    pub fn pid(&self) -> u32 {
        self.process.pid()
    }

    /// Whether the process is still running.
    pub fn running(&mut self) -> bool {
        self.process.running()
    }

    /// Opens the instance once the node's services exist (panics if the node exits first).
    pub fn bus(&mut self) -> Bus {
        let t0 = Instant::now();
        loop {
            if let Ok(bus) = Bus::open_in(&self.instance, self.config.clone())
                && bus.samples(1).is_ok()
                && bus.ticks().is_ok()
                && bus.hmi().is_ok()
            {
                return bus;
            }
            assert!(self.running(), "node exited early: {}", self.stderr());
            assert!(t0.elapsed() < PATIENCE, "node did not come up: {}", self.stderr());
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// Waits for the node's start-up line on stderr, without touching the bus (a client's node
    /// would clean dead nodes before the node under test could).
    pub fn wait_announced(&mut self) {
        let t0 = Instant::now();
        while !self.stderr().contains(&format!("node `{}`:", self.instance)) {
            assert!(self.running(), "node exited early: {}", self.stderr());
            assert!(t0.elapsed() < PATIENCE, "node did not come up: {}", self.stderr());
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    /// Sends SIGINT to this child only.
    pub fn interrupt(&self) {
        self.process.signal("-INT");
    }

    /// SIGKILL to this child only, and reap it.
    pub fn kill(&mut self) {
        self.process.kill();
    }

    /// SIGSTOP to this child only: a frozen node (a SIGKILL on drop still ends it).
    pub fn freeze(&self) {
        self.process.signal("-STOP");
    }

    /// SIGCONT to this child only.
    pub fn thaw(&self) {
        self.process.signal("-CONT");
    }

    pub fn stderr(&self) -> String {
        self.process.stderr()
    }

    /// Every sample each of `subs` receives until the node exits (woken by its ticks), for a
    /// node that ends by itself (`--duration`).
    pub fn samples_until_exit(
        &mut self,
        subs: &[Subscription<Sample>],
        ticks: &TickListener,
    ) -> Vec<Vec<Sample>> {
        let mut got = vec![Vec::new(); subs.len()];
        let t0 = Instant::now();
        loop {
            let running = self.running();
            let _ = ticks.wait(Duration::from_millis(50));
            for (s, g) in subs.iter().zip(got.iter_mut()) {
                s.drain_into(g).unwrap();
            }
            if !running {
                return got;
            }
            assert!(t0.elapsed() < PATIENCE, "node did not finish: {}", self.stderr());
        }
    }

    /// Waits for the exit (SIGKILL after [`PATIENCE`]).
    pub fn finish(mut self) -> Finished {
        let status = self.process.wait_exit();
        Finished { status, stdout: self.process.stdout(), stderr: self.process.stderr() }
    }
}

/// Subscribes to `samples` once the node's services exist (before tick 0 with
/// `--wait-subscribers`).
pub fn subscribe_when_up(node: &mut NodeProc, buffer: usize) -> (Bus, Subscription<Sample>) {
    let t0 = Instant::now();
    loop {
        // `tick` is the last service the node creates: once it exists, all do.
        if let Ok(bus) = Bus::open_in(&node.instance, node.config.clone())
            && bus.ticks().is_ok()
            && let Ok(s) = bus.samples(buffer)
        {
            return (bus, s);
        }
        assert!(node.running(), "node exited early: {}", node.stderr());
        assert!(t0.elapsed() < PATIENCE, "node did not come up: {}", node.stderr());
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Asserts consecutive ticks from `first` and sim time (tick + 1)·dt.
pub fn assert_every_tick(samples: &[Sample], first: u64, tick_ns: u64) {
    for (i, s) in samples.iter().enumerate() {
        assert_eq!(s.tick, first + i as u64, "sample {i}: tick gap");
        assert_eq!(s.sim_time_ns, (s.tick + 1) * tick_ns, "tick {}: sim time", s.tick);
    }
}
