//! The dashboard in a real terminal: `scraper-hmi monitor` runs in a detached tmux session on its
//! own tmux server, against the real node over the real bus. Keys go in with `send-keys`, the
//! screen comes back with `capture-pane`: start → inject a fault from the menu, and a targeted one
//! (TS on the channel v_n chosen in the menu) → e-stop (checked
//! with `scraper-hmi status` too) → the node is killed ("no simulator") → a node comes back
//! (reconnected) → q quits with exit code 0. The same again with the dashboard on the
//! publish-subscribe request path (`SCRAPER_HMI_TRANSPORT=pubsub`, as on a host without the node).
//!
//! Needs `tmux` and the release `scraper-hmi` binary next to this test's directory
//! (`cargo build --release --workspace`, as scripts/test.sh does).

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// Longest wait for the screen to show an expected state: a safety net against a hung test on a
/// loaded machine, not a timing assertion.
const PATIENCE: Duration = Duration::from_secs(30);
/// The dashboard must notice a dead node promptly (it checks every 0.5 s); generous for load.
const NOTICE_DEATH: Duration = Duration::from_secs(10);
const COLUMNS: u16 = 160;
const ROWS: u16 = 50;

/// `target/release/scraper-hmi`: this test runs from `target/release/deps/`.
fn hmi_bin() -> PathBuf {
    let exe = std::env::current_exe().expect("the test's own path");
    let bin = exe.parent().and_then(Path::parent).expect("target/release").join("scraper-hmi");
    assert!(
        bin.exists(),
        "{} missing: build it first with `cargo build --release --workspace`",
        bin.display()
    );
    bin
}

/// A `scraper-sim run` node; SIGKILLed by its PID and reaped on drop.
struct Node {
    child: Child,
    stderr: PathBuf,
}

impl Node {
    fn start(instance: &str, generation: u32) -> Self {
        let stderr = std::env::temp_dir().join(format!("scraper-{instance}-{generation}.err"));
        let child = Command::new(env!("CARGO_BIN_EXE_scraper-sim"))
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .args(["run", "--instance", instance, "--time", "realtime", "--rt", "off"])
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(std::fs::File::create(&stderr).unwrap())
            .spawn()
            .expect("start scraper-sim run");
        Self { child, stderr }
    }

    fn kill(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }

    fn stderr(&self) -> String {
        std::fs::read_to_string(&self.stderr).unwrap_or_default()
    }
}

impl Drop for Node {
    fn drop(&mut self) {
        self.kill();
        let _ = std::fs::remove_file(&self.stderr);
    }
}

/// A detached tmux session on a private server (`-L`); the server is killed on drop.
struct Tmux {
    socket: String,
    session: String,
}

impl Tmux {
    fn start(name: &str, command: &str) -> Self {
        let t = Self { socket: name.to_owned(), session: name.to_owned() };
        let (x, y) = (COLUMNS.to_string(), ROWS.to_string());
        let out = t.tmux(&["new-session", "-d", "-s", name, "-x", &x, "-y", &y, command]);
        assert!(out.status.success(), "tmux new-session: {}", String::from_utf8_lossy(&out.stderr));
        t
    }

    fn tmux(&self, args: &[&str]) -> std::process::Output {
        Command::new("tmux")
            .args(["-u", "-L", &self.socket, "-f", "/dev/null"])
            .args(args)
            .stdin(Stdio::null())
            .output()
            .expect("run tmux (is it installed? apt-get install tmux)")
    }

    fn keys(&self, keys: &[&str]) {
        let mut args = vec!["send-keys", "-t", &self.session];
        args.extend_from_slice(keys);
        let out = self.tmux(&args);
        assert!(out.status.success(), "tmux send-keys {keys:?}: {}", String::from_utf8_lossy(&out.stderr));
    }

    fn capture(&self) -> String {
        String::from_utf8_lossy(&self.tmux(&["capture-pane", "-p", "-t", &self.session]).stdout).into_owned()
    }

    /// Polls the pane until `done` holds; panics with the last screen after `patience`.
    fn wait_for(
        &self,
        what: &str,
        patience: Duration,
        node: Option<&Node>,
        done: impl Fn(&str) -> bool,
    ) -> String {
        let t0 = Instant::now();
        loop {
            let pane = self.capture();
            if done(&pane) {
                return pane;
            }
            if t0.elapsed() > patience {
                let log = node.map(Node::stderr).unwrap_or_default();
                panic!("waited {patience:?} for {what}; the screen:\n{pane}\nnode stderr:\n{log}");
            }
            std::thread::sleep(Duration::from_millis(100));
        }
    }
}

impl Drop for Tmux {
    fn drop(&mut self) {
        let _ = self.tmux(&["kill-server"]);
    }
}

/// `'…'` for sh, with embedded quotes escaped.
fn quoted(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

/// The screen row of drive `label` (`0 main`, `2 aux`).
fn drive_row<'a>(pane: &'a str, label: &str) -> &'a str {
    pane.lines().find(|l| l.contains(label)).unwrap_or("")
}

fn status_json(hmi: &Path, instance: &str) -> serde_json::Value {
    let out = Command::new(hmi).args(["--instance", instance, "--json", "status"]).output().unwrap();
    assert!(out.status.success(), "scraper-hmi status: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("status as JSON")
}

#[test]
fn monitor_drives_start_fault_estop_and_survives_the_node() {
    monitor_session(&format!("monitor-tmux-{}", std::process::id()), "");
}

#[test]
fn monitor_over_publish_subscribe_drives_start_fault_estop_and_survives_the_node() {
    monitor_session(&format!("monitor-tmux-ps-{}", std::process::id()), "SCRAPER_HMI_TRANSPORT=pubsub ");
}

/// The whole session on `instance`, the dashboard started with the shell prefix `env` (variable
/// assignments, or nothing).
fn monitor_session(instance: &str, env: &str) {
    let instance = instance.to_owned();
    let hmi = hmi_bin();
    let mut node = Node::start(&instance, 0);
    // After the dashboard quits, the pane shows its exit code; the sleep keeps it open to read.
    let command = format!(
        "{env}{} --instance {instance} monitor; echo \"monitor exited with $?\"; sleep 600",
        quoted(hmi.to_str().unwrap())
    );
    let tmux = Tmux::start(&instance, &command);

    tmux.wait_for("the dashboard to connect", PATIENCE, Some(&node), |p| {
        p.contains("● connected") && p.contains("Stopped")
    });

    tmux.keys(&["s"]);
    tmux.wait_for("Running after s", PATIENCE, Some(&node), |p| {
        p.contains("start accepted at tick") && p.contains(" Running ")
    });

    tmux.keys(&["f"]);
    tmux.wait_for("the fault menu", PATIENCE, Some(&node), |p| p.contains("Faults: Enter inject"));
    tmux.keys(&["Down", "Down", "Down", "Down", "Down"]);
    tmux.wait_for("U6 selected", PATIENCE, Some(&node), |p| p.contains("▶ U6"));
    tmux.keys(&["Enter"]);
    tmux.wait_for("U6 injected", PATIENCE, Some(&node), |p| p.contains("fault inject U6 accepted at tick"));
    // A targeted fault: TS (seven entries below U6), its channel chosen with → (m_gn, m_gp, v_n).
    tmux.keys(&["Down", "Down", "Down", "Down", "Down", "Down", "Down"]);
    tmux.wait_for("TS selected on its first channel", PATIENCE, Some(&node), |p| {
        p.contains("▶ TS") && p.contains("‹m_gn›")
    });
    tmux.keys(&["Right", "Right"]);
    tmux.wait_for("TS aimed at v_n", PATIENCE, Some(&node), |p| p.contains("‹v_n›"));
    tmux.keys(&["Enter"]);
    tmux.wait_for("TS:v_n injected", PATIENCE, Some(&node), |p| {
        p.contains("fault inject TS:v_n accepted at tick")
    });
    tmux.keys(&["f"]);
    // The menu closed, so the target shown is the panel's, from the node's truth labels.
    tmux.wait_for("U6 and TS on v_n among the active faults", PATIENCE, Some(&node), |p| {
        p.contains("Active faults (2)")
            && p.contains("U6  v_n transducer fault")
            && p.contains("TS  transducer stuck at a value  ‹v_n›")
            && !p.contains("Faults: Enter")
    });

    tmux.keys(&["e"]);
    // The verdict line is part of the wait, not asserted on its capture: tmux may capture a
    // frame half drawn over the last verdict (seen once: "estop accepted av_n accepted at tick").
    tmux.wait_for("EStop with every drive open", PATIENCE, Some(&node), |p| {
        p.contains(" EStop ")
            && p.contains("estop accepted at tick")
            && p.contains("e-stop ● LATCHED")
            && ["0 main", "1 main", "2 aux"].iter().all(|d| {
                let row = drive_row(p, d);
                row.contains("● open") && row.contains("● estop")
            })
    });
    let status = status_json(&hmi, &instance);
    assert_eq!(status["run_state"], "EStop", "{status}");
    assert_eq!(status["estop"], true, "{status}");
    for d in status["drives"].as_array().unwrap() {
        assert_eq!(d["contactor"], false, "{status}");
    }
    assert_eq!(status["active_faults"], serde_json::json!(["U6", "TS"]), "{status}");

    node.kill();
    tmux.wait_for("\"no simulator\" after the node died", NOTICE_DEATH, None, |p| {
        p.contains(&format!("no simulator on instance `{instance}`")) && p.contains("q quits")
    });

    let node = Node::start(&instance, 1);
    tmux.wait_for("the dashboard to reconnect to the new node", PATIENCE, Some(&node), |p| {
        p.contains("● connected") && p.contains(" Stopped ") && p.contains("Active faults (0)")
    });

    tmux.keys(&["q"]);
    tmux.wait_for("q to quit with exit code 0", PATIENCE, Some(&node), |p| {
        p.contains("monitor exited with 0")
    });
}
