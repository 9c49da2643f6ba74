//! The node's writer thread: everything that touches the disk, off the loop thread.
//!
//! - **Recording** (`scraper-sim run --record FILE [--record-samples]`): the loop thread hands
//!   every latched input (`Record::Input`, in apply order) and, with samples, every published
//!   sample (`Record::Sample`) to a [`RecordSender`], which `try_send`s it into a bounded
//!   crossbeam channel ([`RECORD_CHANNEL`] records, preallocated). It never blocks: when the
//!   channel is full the record is dropped and counted, and as soon as there is room again a
//!   `Record::Dropped { tick, records }` goes into the file in its place (the loop also reports
//!   it in `Status.health.dropped_records`, an `EVENT_RECORDING_DROPPED` event and the exit
//!   report). The writer polls the channel every [`POLL_EVERY`] (a receiver blocked in `recv`
//!   would turn each of the loop's sends into a futex wake-up), gathers the records into a frame
//!   of at most [`FRAME_RECORDS`] records or [`FRAME_EVERY`] of wall time, and writes and flushes
//!   each frame with one `write_all` ([`sim_core::recording::encode_block`]). A SIGKILL loses
//!   what is still in the channel and the frame being written, never the file: the reader keeps
//!   every intact frame. On a clean exit the loop sends `Record::End { last_tick,
//!   state_checksum }` (blocking: the loop is over) and the writer syncs the file.
//! - **Snapshots** (`HMI_SNAPSHOT`): the loop thread takes [`Snapshot::of`] at a tick boundary
//!   (a clone of the state: one operator-triggered allocation) and hands it over here; this
//!   thread encodes it, writes `PATH.tmp`, syncs and renames it to `PATH` (so a crash never
//!   leaves half a snapshot under the name), and sends the outcome back for the loop to reply.
//! - **Taps** (`scraper-sim run --record-mcap FILE`): a [`RecordTap`] in
//!   [`RecordOptions::tap`] gets every frame's records on this thread, after the file (if any)
//!   has them; [`RecordOptions::file`] `false` records for the tap alone. A tap that is slow
//!   delays this thread, never the loop: the loop's channel fills and drops, as above.

use crate::wire::{HMI_TEXT_LEN, REASON_LEN, fixed_text, request_path};
use crossbeam_channel::{Receiver, Sender, TryRecvError};
use sim_core::recording::{self, Header, Record};
use sim_core::snapshot::Snapshot;
use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Records the channel holds: several seconds of a 1 kHz run with samples and a remote
/// controller (≈ 2000 records a second), about 2.5 MB preallocated.
pub const RECORD_CHANNEL: usize = 32_768;
/// Most records in one frame.
pub const FRAME_RECORDS: usize = 1000;
/// Longest wall time a record waits in the writer before its frame is written.
pub const FRAME_EVERY: Duration = Duration::from_millis(100);
/// How often the writer looks at its channels.
pub const POLL_EVERY: Duration = Duration::from_millis(10);

/// What to record, decided before the loop starts.
#[derive(Debug, Clone)]
pub struct RecordOptions {
    pub path: PathBuf,
    /// Also record every published sample (what `replay --verify` compares against).
    pub samples: bool,
    /// Records the channel holds ([`RECORD_CHANNEL`]; smaller only in tests of the drop path).
    pub channel: usize,
    /// Write the recording to `path` (`false`: the records go to the tap alone, and `path`
    /// only names what is recorded in messages).
    pub file: bool,
    /// Also hand every record to this tap, on the writer thread.
    pub tap: Option<TapSlot>,
}

impl RecordOptions {
    pub fn new(path: impl Into<PathBuf>, samples: bool) -> Self {
        Self { path: path.into(), samples, channel: RECORD_CHANNEL, file: true, tap: None }
    }
}

/// What the writer thread hands the records to besides the file.
pub trait RecordTap: Send {
    /// Before the loop starts, on the caller's thread: an error refuses the start.
    fn start(&mut self, header: &Header) -> std::io::Result<()>;
    /// The records of one frame, in order.
    fn records(&mut self, records: &[Record]);
    /// After the last record, and after the recording's file (`Some` when written) is synced:
    /// a line saying what the tap wrote, or why it stopped.
    fn finish(self: Box<Self>, recording: Option<&Path>) -> Result<String, String>;
}

/// A tap in the options (taken out once, by [`start`]).
#[derive(Clone)]
pub struct TapSlot(pub Arc<Mutex<Option<Box<dyn RecordTap>>>>);

impl TapSlot {
    pub fn new(tap: Box<dyn RecordTap>) -> Self {
        Self(Arc::new(Mutex::new(Some(tap))))
    }

    fn take(&self) -> Option<Box<dyn RecordTap>> {
        self.0.lock().ok()?.take()
    }
}

impl std::fmt::Debug for TapSlot {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("TapSlot")
    }
}

/// What the writer did with the recording, for the exit report.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RecordingSummary {
    pub path: PathBuf,
    /// Records written (excluding the header).
    pub records: u64,
    /// Frames written after the header.
    pub frames: u64,
    /// File size, bytes.
    pub bytes: u64,
    /// Records the loop dropped because the channel was full (`Record::Dropped` says where).
    pub dropped: u64,
    /// Whether a `Record::End` was written (a clean end).
    pub complete: bool,
    /// The first write error; nothing after it reached the file.
    pub error: Option<String>,
    /// What the tap said at the end (with [`RecordOptions::tap`]).
    pub tap: Option<Result<String, String>>,
}

/// A snapshot for the writer: where and what.
pub struct SnapshotJob {
    /// The request's `text` (UTF-8 path, zero-padded), copied without allocating.
    pub path: [u8; HMI_TEXT_LEN],
    pub snapshot: Snapshot,
    /// The tick boundary it was taken at (`Snapshot.state.tick`).
    pub tick: u64,
}

/// How a snapshot write went: `Ok(bytes)` or the error in words (fixed buffer, no allocation
/// on the loop thread that copies it into the reply).
pub struct SnapshotDone {
    pub tick: u64,
    pub result: Result<u64, [u8; REASON_LEN]>,
}

/// The loop thread's end of the recording: non-blocking sends only.
pub struct RecordSender {
    tx: Option<Sender<Record>>,
    samples: bool,
    /// Dropped since the last `Record::Dropped` made it into the channel.
    pending_dropped: u64,
    dropped: Arc<AtomicU64>,
}

impl RecordSender {
    /// A sender that records nothing.
    pub fn disabled() -> Self {
        Self { tx: None, samples: false, pending_dropped: 0, dropped: Arc::default() }
    }

    pub fn enabled(&self) -> bool {
        self.tx.is_some()
    }

    /// Whether samples are recorded too.
    pub fn samples(&self) -> bool {
        self.tx.is_some() && self.samples
    }

    /// Records dropped so far.
    pub fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }

    /// Queues a record at `tick`; a full channel drops it and counts. Returns `Some(n)` when a
    /// `Record::Dropped` for `n` earlier records was queued first (the loop reports that).
    #[inline]
    pub fn send(&mut self, tick: u64, r: Record) -> Option<u64> {
        let tx = self.tx.as_ref()?;
        let mut reported = None;
        if self.pending_dropped > 0 {
            match tx.try_send(Record::Dropped { tick, records: self.pending_dropped }) {
                Ok(()) => {
                    reported = Some(self.pending_dropped);
                    self.pending_dropped = 0;
                }
                Err(_) => {
                    self.drop_one();
                    return None;
                }
            }
        }
        if tx.try_send(r).is_err() {
            self.drop_one();
        }
        reported
    }

    fn drop_one(&mut self) {
        self.pending_dropped += 1;
        self.dropped.fetch_add(1, Ordering::Relaxed);
    }

    /// After the loop: the outstanding `Dropped` and the `End`, waiting for room (the loop is
    /// over, blocking is allowed). Closes the channel.
    pub fn finish(&mut self, last_tick: u64, state_checksum: u64) {
        if let Some(tx) = self.tx.take() {
            if self.pending_dropped > 0 {
                let _ = tx.send(Record::Dropped { tick: last_tick + 1, records: self.pending_dropped });
                self.pending_dropped = 0;
            }
            let _ = tx.send(Record::End { last_tick, state_checksum });
        }
    }
}

/// The loop thread's end of the snapshot writer.
pub struct SnapshotSender {
    jobs: Sender<SnapshotJob>,
    done: Receiver<SnapshotDone>,
}

impl SnapshotSender {
    /// Hands a snapshot to the writer; `false` (the job dropped) while one is still being
    /// written.
    pub fn submit(&self, job: SnapshotJob) -> bool {
        self.jobs.try_send(job).is_ok()
    }

    /// The outcome of the snapshot being written, once it is.
    pub fn poll(&self) -> Option<SnapshotDone> {
        self.done.try_recv().ok()
    }

    /// Waits up to `timeout` for the outcome (after the loop).
    pub fn wait(&self, timeout: Duration) -> Option<SnapshotDone> {
        self.done.recv_timeout(timeout).ok()
    }
}

/// The writer thread.
pub struct Writer {
    handle: Option<JoinHandle<Option<RecordingSummary>>>,
}

impl Writer {
    /// Waits for the writer to drain its channels (the senders must be dropped or finished
    /// first); returns what it did with the recording.
    pub fn finish(mut self) -> Option<RecordingSummary> {
        self.handle.take().and_then(|h| h.join().ok()).flatten()
    }
}

impl Drop for Writer {
    fn drop(&mut self) {
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

/// Creates the recording file (when asked) and writes its header, then starts the writer.
/// Errors here (an unwritable path) refuse the start.
pub fn start(
    record: Option<(&RecordOptions, &Header)>,
    quiet: bool,
) -> std::io::Result<(Writer, RecordSender, SnapshotSender)> {
    let dropped = Arc::new(AtomicU64::new(0));
    let (file, rx, sender) = match record {
        Some((o, header)) => {
            let f = if o.file {
                let mut f = File::create(&o.path)?;
                f.write_all(&recording::encode_start(header))?;
                f.flush()?;
                Some(f)
            } else {
                None
            };
            let tap = match o.tap.as_ref().and_then(TapSlot::take) {
                Some(mut t) => {
                    t.start(header)?;
                    Some(t)
                }
                None => None,
            };
            let (tx, rx) = crossbeam_channel::bounded(o.channel.max(1));
            let sender = RecordSender {
                tx: Some(tx),
                samples: o.samples,
                pending_dropped: 0,
                dropped: dropped.clone(),
            };
            (Some((f, tap, o.path.clone())), Some(rx), sender)
        }
        None => (None, None, RecordSender::disabled()),
    };
    let (jobs_tx, jobs_rx) = crossbeam_channel::bounded(1);
    let (done_tx, done_rx) = crossbeam_channel::bounded(1);
    let handle = std::thread::Builder::new()
        .name("scraper-writer".into())
        .spawn(move || writer_loop(file, rx.as_ref(), &jobs_rx, &done_tx, &dropped, quiet))?;
    Ok((Writer { handle: Some(handle) }, sender, SnapshotSender { jobs: jobs_tx, done: done_rx }))
}

/// The recording file as the writer keeps it.
struct RecFile {
    /// `None` when recording for the tap alone.
    file: Option<File>,
    tap: Option<Box<dyn RecordTap>>,
    path: PathBuf,
    summary: RecordingSummary,
    block: Vec<Record>,
    since: Instant,
}

impl RecFile {
    fn push(&mut self, r: Record, quiet: bool) {
        if matches!(r, Record::End { .. }) {
            self.summary.complete = true;
        }
        self.block.push(r);
        if self.block.len() >= FRAME_RECORDS {
            self.flush(quiet);
        }
    }

    fn flush(&mut self, quiet: bool) {
        self.since = Instant::now();
        if self.block.is_empty() {
            return;
        }
        if self.summary.error.is_none()
            && let Some(file) = self.file.as_mut()
        {
            let frame = recording::encode_block(&self.block);
            match file.write_all(&frame).and_then(|()| file.flush()) {
                Ok(()) => {
                    self.summary.records += self.block.len() as u64;
                    self.summary.frames += 1;
                    self.summary.bytes += frame.len() as u64;
                }
                Err(e) => {
                    if !quiet {
                        eprintln!(
                            "node: cannot write the recording {}: {e}; recording stopped (the file keeps every frame before this one)",
                            self.path.display()
                        );
                    }
                    self.summary.error = Some(e.to_string());
                    self.summary.complete = false;
                }
            }
        }
        if let Some(tap) = self.tap.as_mut() {
            tap.records(&self.block);
        }
        self.block.clear();
    }
}

/// What the writer records into: the file (unless tap-only), the tap, and the path.
type Target = (Option<File>, Option<Box<dyn RecordTap>>, PathBuf);

fn writer_loop(
    file: Option<Target>,
    rx: Option<&Receiver<Record>>,
    jobs: &Receiver<SnapshotJob>,
    done: &Sender<SnapshotDone>,
    dropped: &AtomicU64,
    quiet: bool,
) -> Option<RecordingSummary> {
    let mut rec = file.map(|(file, tap, path)| {
        let bytes = file.as_ref().and_then(|f| f.metadata().ok()).map_or(0, |m| m.len());
        RecFile {
            file,
            tap,
            summary: RecordingSummary { path: path.clone(), bytes, ..Default::default() },
            path,
            block: Vec::with_capacity(FRAME_RECORDS),
            since: Instant::now(),
        }
    });
    let mut records_open = rx.is_some();
    let mut jobs_open = true;
    while records_open || jobs_open {
        std::thread::sleep(POLL_EVERY);
        if let (Some(rx), Some(rec)) = (rx, rec.as_mut()) {
            loop {
                match rx.try_recv() {
                    Ok(r) => rec.push(r, quiet),
                    Err(TryRecvError::Empty) => break,
                    Err(TryRecvError::Disconnected) => {
                        records_open = false;
                        break;
                    }
                }
            }
            if !records_open || rec.since.elapsed() >= FRAME_EVERY {
                rec.flush(quiet);
            }
        }
        match jobs.try_recv() {
            Ok(job) => {
                let result = write_snapshot(&job);
                let _ = done.send(SnapshotDone { tick: job.tick, result });
            }
            Err(TryRecvError::Empty) => {}
            Err(TryRecvError::Disconnected) => jobs_open = false,
        }
    }
    rec.map(|mut r| {
        r.flush(quiet);
        if let (true, Some(f)) = (r.summary.complete, r.file.as_ref()) {
            let _ = f.sync_data();
        }
        let written = r.file.is_some().then_some(r.path.as_path());
        r.summary.tap = r.tap.take().map(|t| t.finish(written));
        r.summary.dropped = dropped.load(Ordering::Relaxed);
        r.summary
    })
}

fn write_snapshot(job: &SnapshotJob) -> Result<u64, [u8; REASON_LEN]> {
    let path = request_path(&job.path).map_err(fixed_text)?;
    let bytes = job.snapshot.to_bytes();
    write_atomically(Path::new(path), &bytes)
        .map(|()| bytes.len() as u64)
        .map_err(|e| fixed_text(&format!("cannot write the snapshot {path}: {e}")))
}

/// Writes `PATH.tmp`, syncs it and renames it to `PATH`.
fn write_atomically(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    let result = (|| {
        let mut f = File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;
    use sim_core::command::{Command, ControlMode};
    use sim_core::{Inputs, Params, Simulation};

    fn header() -> Header {
        Header {
            tool_version: "test".into(),
            params: Params::joy_bls(),
            seed: 1,
            start_tick: 0,
            tick_ns: 1_000_000,
            time_mode: "afap".into(),
            control_mode: ControlMode::Local,
            snapshot: None,
            with_samples: true,
        }
    }

    fn temp(name: &str) -> PathBuf {
        std::env::temp_dir().join(format!("scraper-recorder-{name}-{}", std::process::id()))
    }

    #[test]
    fn a_full_channel_drops_counts_and_says_so_in_the_file() {
        let path = temp("drops.rec");
        let mut o = RecordOptions::new(&path, true);
        o.channel = 8;
        let (writer, mut tx, snaps) = start(Some((&o, &header())), true).unwrap();
        // 1000 records into 8 places, drained every 10 ms: most are dropped; whenever there
        // is room again, a Dropped record says how many.
        let mut reported = 0;
        for t in 0..1000 {
            reported += tx.send(t, Record::Input { tick: t, command: Command::Stop }).unwrap_or(0);
        }
        let dropped = tx.dropped();
        assert!(dropped > 0);
        tx.finish(999, 42);
        drop(snaps);
        let summary = writer.finish().unwrap();
        assert!(summary.complete && summary.error.is_none(), "{summary:?}");
        assert_eq!(summary.dropped, dropped);
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(summary.bytes, bytes.len() as u64);
        let r = recording::decode(&bytes).unwrap();
        assert!(r.is_complete());
        assert_eq!(r.records.len() as u64, summary.records);
        let inputs = r.records.iter().filter(|r| matches!(r, Record::Input { .. })).count() as u64;
        let said: u64 = r
            .records
            .iter()
            .map(|r| if let Record::Dropped { records, .. } = r { *records } else { 0 })
            .sum();
        assert_eq!(inputs + dropped, 1000);
        assert_eq!(said, dropped, "every dropped record is accounted for in the file");
        assert!(said >= reported);
        assert_eq!(r.records.last(), Some(&Record::End { last_tick: 999, state_checksum: 42 }));
        let _ = std::fs::remove_file(&path);
    }

    #[test]
    fn snapshots_are_written_whole_or_not_at_all() {
        let (writer, _tx, snaps) = start(None, true).unwrap();
        let mut sim = Simulation::new(Params::joy_bls(), 3);
        sim.step(&Inputs::default());
        let path = temp("snap.bin");
        let job = SnapshotJob {
            path: fixed_text(path.to_str().unwrap()),
            snapshot: Snapshot::of(&mut sim),
            tick: sim.tick(),
        };
        assert!(snaps.submit(job));
        let done = snaps.wait(Duration::from_secs(10)).expect("written");
        assert_eq!(done.tick, 1);
        let n = done.result.expect("no error");
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(n, bytes.len() as u64);
        assert_eq!(Snapshot::from_bytes(&bytes).unwrap().state.tick, 1);

        let bad = SnapshotJob {
            path: fixed_text("/nonexistent-dir/x/snap.bin"),
            snapshot: Snapshot::of(&mut sim),
            tick: sim.tick(),
        };
        assert!(snaps.submit(bad));
        let why = snaps.wait(Duration::from_secs(10)).unwrap().result.expect_err("an error");
        let text = String::from_utf8_lossy(&why);
        assert!(text.contains("cannot write the snapshot /nonexistent-dir/x/snap.bin"), "{text}");
        assert!(!Path::new("/nonexistent-dir/x/snap.bin.tmp").exists());
        drop(snaps);
        assert!(writer.finish().is_none());
        let _ = std::fs::remove_file(&path);
        assert_eq!(request_path(&[0; 4]), Err("the snapshot path is empty"));
    }
}
