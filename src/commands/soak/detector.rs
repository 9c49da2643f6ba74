//! `soak --detector CMD`: runs a fault detector beside the rig and scores it live.
//!
//! The soak records the node (`--record session.rec --record-samples` in the report directory),
//! subscribes to `truth` and `alarms` before it starts the detector (`sh -c CMD`, with
//! `{instance}` in CMD replaced by the soak's instance), and keeps every tick's true label
//! (`fault::label` of `Truth.fault_mask`, as the dataset's `fault` column) and every verdict.
//! After the node has stopped it scores them as one run with `score`'s own metrics
//! (`score::metrics`): ticks without a verdict count as alarm 0 and diagnosis `U0`, as
//! `score` counts rows an alarms file does not name. The ticks from 0 to the first truth sample
//! the soak saw (the node's run-up before the soak subscribed) count as healthy with no
//! verdict, when that first sample is healthy: the soak starts the node without faults and
//! injects the first one later, and the detector starts after the subscriptions, so it has
//! judged none of them. `scraper-sim replay session.rec --out DIR` then
//! `score --data DIR --alarms DIR/alarms.csv` scores the same session offline, with the same
//! figures (tests/soak_detector.rs).

use super::procs::Proc;
use crate::commands::score::metrics::{self, RunRows, Score};
use anyhow::{Context, Result};
use bus::client::Bus;
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

/// Truth samples and verdicts the soak's subscriptions hold between two drains.
const BUFFER: usize = 8192;
/// How often the collector drains them.
const POLL: Duration = Duration::from_millis(5);

/// The recording's file name in the report directory.
pub const RECORDING: &str = "session.rec";

/// What the collector saw.
#[derive(Default)]
struct Seen {
    /// Tick → the true label.
    truth: BTreeMap<u64, String>,
    /// Tick → (alarm, diagnosed fault code), the last verdict per tick.
    verdicts: BTreeMap<u64, (bool, u8)>,
}

/// The live scoring: a thread draining `truth` and `alarms` until [`Live::finish`].
pub struct Live {
    stop: Arc<AtomicBool>,
    handle: JoinHandle<Result<Seen>>,
    pub detector: Option<Proc>,
}

/// The live figures, for the report.
#[derive(Debug, Clone, serde::Serialize)]
pub struct LiveFigures {
    pub command: String,
    /// The first and last tick with a truth sample (the window scored).
    pub first_tick: Option<u64>,
    pub last_tick: Option<u64>,
    /// Truth samples the soak missed inside that window (a full buffer; 0 normally).
    pub missing_truth: u64,
    /// Ticks before `first_tick` counted as healthy, unjudged (see the module comment).
    pub assumed_healthy_ticks: u64,
    pub verdicts: u64,
    pub alarms: u64,
    pub score: Score,
}

/// Subscribes to `truth` and `alarms` of `instance` (on the collector's thread: iceoryx2 ports
/// are not Send), then, once subscribed, starts `cmd` with its output in `dir`.
pub fn start(instance: &str, cmd: &str, dir: &Path) -> Result<Live> {
    let stop = Arc::new(AtomicBool::new(false));
    let (tx, rx) = std::sync::mpsc::channel::<Result<(), String>>();
    let (flag, name) = (stop.clone(), instance.to_string());
    let handle = std::thread::Builder::new()
        .name("soak-detector".into())
        .spawn(move || {
            let opened = (|| {
                let bus = Bus::open(&name)?;
                let truth = bus.truth(BUFFER)?;
                let alarms = bus.alarms(BUFFER)?;
                Ok::<_, bus::error::BusError>((bus, truth, alarms))
            })();
            match opened {
                Ok((_bus, truth, alarms)) => {
                    let _ = tx.send(Ok(()));
                    Ok(collect(&truth, &alarms, &flag))
                }
                Err(e) => {
                    let _ = tx.send(Err(e.to_string()));
                    Err(anyhow::anyhow!("{e}"))
                }
            }
        })
        .context("cannot start the detector's collector")?;
    match rx.recv() {
        Ok(Ok(())) => {}
        Ok(Err(e)) => anyhow::bail!("soak --detector: cannot subscribe to truth and alarms: {e}"),
        Err(_) => anyhow::bail!("soak --detector: the collector stopped at start"),
    }
    let line = cmd.replace("{instance}", instance);
    let detector = Proc::spawn("detector", Path::new("/bin/sh"), &["-c".to_string(), line], dir)?;
    Ok(Live { stop, handle, detector: Some(detector) })
}

fn collect(
    truth: &bus::client::Subscription<bus::wire::Truth>,
    alarms: &bus::client::Subscription<bus::wire::Alarm>,
    stop: &AtomicBool,
) -> Seen {
    let mut seen = Seen::default();
    loop {
        // Read the flag first: after it is set, one last drain takes what is left.
        let last = stop.load(Ordering::Relaxed);
        while let Ok(Some(t)) = truth.try_recv() {
            seen.truth.insert(t.tick, sim_core::fault::label(t.fault_mask));
        }
        while let Ok(Some(a)) = alarms.try_recv() {
            seen.verdicts.insert(a.tick, (a.alarm != 0, a.fault_code));
        }
        if last {
            return seen;
        }
        std::thread::sleep(POLL);
    }
}

impl Live {
    /// After the node and the detector have stopped: the last drain, then the figures.
    pub fn finish(self, command: &str, tick_ns: u64) -> Result<LiveFigures> {
        self.stop.store(true, Ordering::Relaxed);
        let seen = self.handle.join().map_err(|_| anyhow::anyhow!("the detector's collector panicked"))??;
        Ok(figures(&seen, command, tick_ns))
    }
}

/// One run over the ticks with truth, scored like `score --consecutive 1`.
fn figures(seen: &Seen, command: &str, tick_ns: u64) -> LiveFigures {
    let first_tick = seen.truth.keys().next().copied();
    let last_tick = seen.truth.keys().next_back().copied();
    let mut run = RunRows { diagnosed: Some(Vec::new()), ..Default::default() };
    let diagnosed = run.diagnosed.as_mut().expect("set");
    let before = match seen.truth.first_key_value() {
        Some((&k, label)) if metrics::healthy(label) => k,
        _ => 0,
    };
    let healthy = "U0".to_string();
    let ticks = (0..before).map(|k| (k, &healthy)).chain(seen.truth.iter().map(|(&k, l)| (k, l)));
    for (k, label) in ticks {
        let (alarm, code) = seen.verdicts.get(&k).copied().unwrap_or((false, 0));
        run.t_s.push(((k + 1) * tick_ns) as f64 / 1.0e9);
        run.label.push(label.clone());
        run.alarm.push(alarm);
        diagnosed.push(crate::commands::replay_alarms::fault_id(code).to_string());
    }
    run.class = run.label.iter().find(|l| !metrics::healthy(l)).cloned().unwrap_or_else(|| "U0".into());
    let span = first_tick.zip(last_tick).map_or(0, |(a, b)| b - a + 1);
    LiveFigures {
        command: command.to_string(),
        first_tick,
        last_tick,
        missing_truth: span - seen.truth.len() as u64,
        assumed_healthy_ticks: before,
        verdicts: seen.verdicts.len() as u64,
        alarms: seen.verdicts.values().filter(|v| v.0).count() as u64,
        score: metrics::score(&[run], 1),
    }
}

/// The node's extra arguments with `--detector`: record the session with its samples.
pub fn node_args(args: &super::SoakArgs) -> Vec<String> {
    match args.detector {
        Some(_) => {
            let rec = args.report.join(RECORDING).display().to_string();
            vec!["--record".into(), rec, "--record-samples".into()]
        }
        None => vec![],
    }
}

/// One line for the soak's summary.
pub fn summary(d: &LiveFigures) -> String {
    let o = &d.score.overall;
    let pct = |v: Option<f64>| v.map_or("n/a".to_string(), |v| format!("{:.2} %", 100.0 * v));
    let s = |v: Option<f64>| v.map_or("n/a".to_string(), |v| format!("{v:.3} s"));
    format!(
        "detector: {} verdicts ({} alarms) on ticks {}..={}; detection rate {}, false-alarm rate {}, delay mean {} max {}, {} of {} faulty runs undetected",
        d.verdicts,
        d.alarms,
        d.first_tick.map_or("-".into(), |t| t.to_string()),
        d.last_tick.map_or("-".into(), |t| t.to_string()),
        pct(o.detection_rate),
        pct(o.false_alarm_rate),
        s(o.delay_mean_s),
        s(o.delay_max_s),
        o.undetected_runs,
        o.faulty_runs
    )
}
