//! The real-time edge of the node: CLOCK_MONOTONIC, absolute sleeps, SCHED_FIFO, mlockall, a
//! pinned core and timer slack. Each request is tried once; what the system refuses is reported
//! (the node runs on without it).

use std::fmt;

/// CLOCK_MONOTONIC now, ns.
#[inline]
pub fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: `ts` is a valid out-pointer; CLOCK_MONOTONIC always exists on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// CLOCK_REALTIME now, ns since the Unix epoch (0 before 1970): the clock of
/// [`HmiRequest::expires_unix_ns`](crate::wire::HmiRequest::expires_unix_ns).
#[inline]
pub fn realtime_ns() -> u64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: `ts` is a valid out-pointer; CLOCK_REALTIME always exists on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_REALTIME, &mut ts) };
    u64::try_from(ts.tv_sec).map_or(0, |s| s * 1_000_000_000 + ts.tv_nsec as u64)
}

/// Sleeps until CLOCK_MONOTONIC reaches `deadline_ns` (TIMER_ABSTIME), resuming after signals.
#[inline]
pub fn sleep_until(deadline_ns: u64) {
    let ts = libc::timespec {
        tv_sec: (deadline_ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (deadline_ns % 1_000_000_000) as libc::c_long,
    };
    loop {
        // SAFETY: `ts` is valid; a null remainder is allowed with TIMER_ABSTIME.
        let r = unsafe {
            libc::clock_nanosleep(libc::CLOCK_MONOTONIC, libc::TIMER_ABSTIME, &ts, std::ptr::null_mut())
        };
        if r != libc::EINTR {
            return;
        }
    }
}

/// What the node asks of the system for its loop thread.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RtRequest {
    /// SCHED_FIFO priority (1–99), `None` = stay SCHED_OTHER.
    pub fifo_priority: Option<i32>,
    /// mlockall(MCL_CURRENT | MCL_FUTURE).
    pub lock_memory: bool,
    /// Pin the loop thread to this CPU; `Some(usize::MAX)` = the last one allowed.
    pub cpu: Option<usize>,
}

impl RtRequest {
    /// FIFO 80, locked memory, the last core.
    pub const FULL: Self = Self { fifo_priority: Some(80), lock_memory: true, cpu: Some(usize::MAX) };
    /// Nothing (a plain thread), e.g. for tests that run many nodes on few cores.
    pub const NONE: Self = Self { fifo_priority: None, lock_memory: false, cpu: None };
}

/// Outcome of one request: not asked, granted, or refused with the OS error.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Grant {
    NotAsked,
    Granted,
    Refused(i32),
}

impl Grant {
    pub fn granted(self) -> bool {
        self == Self::Granted
    }

    fn of(r: libc::c_int) -> Self {
        if r == 0 {
            Self::Granted
        } else {
            Self::Refused(std::io::Error::last_os_error().raw_os_error().unwrap_or(0))
        }
    }
}

/// What the system granted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RtGrant {
    pub fifo: Grant,
    pub fifo_priority: i32,
    pub mlock: Grant,
    pub affinity: Grant,
    pub cpu: Option<usize>,
    /// Timer slack set to 1 ns.
    pub slack: Grant,
}

impl RtGrant {
    /// Whether anything asked for was refused.
    pub fn any_refused(&self) -> bool {
        [self.fifo, self.mlock, self.affinity, self.slack].iter().any(|g| matches!(g, Grant::Refused(_)))
    }
}

fn errno_text(e: i32) -> String {
    std::io::Error::from_raw_os_error(e).to_string()
}

impl fmt::Display for RtGrant {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let one = |g: Grant, what: String| match g {
            Grant::NotAsked => format!("{what} not asked"),
            Grant::Granted => format!("{what} granted"),
            Grant::Refused(e) => format!("{what} refused ({})", errno_text(e)),
        };
        let cpu = self.cpu.map_or_else(|| "a core".to_owned(), |c| format!("cpu {c}"));
        write!(
            f,
            "{}, {}, {}",
            one(
                self.fifo,
                if self.fifo == Grant::NotAsked {
                    "SCHED_FIFO".to_owned()
                } else {
                    format!("SCHED_FIFO {}", self.fifo_priority)
                }
            ),
            one(self.mlock, "mlockall".into()),
            one(self.affinity, format!("pinning to {cpu}"))
        )
    }
}

/// The CPUs this thread may run on.
fn allowed_cpus() -> Vec<usize> {
    // SAFETY: a zeroed cpu_set_t is a valid empty set; the size matches the buffer.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        if libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set) != 0 {
            return Vec::new();
        }
        (0..libc::CPU_SETSIZE as usize).filter(|c| libc::CPU_ISSET(*c, &set)).collect()
    }
}

/// Applies `req` to the calling thread (FIFO, affinity, slack) and the process (mlockall).
pub fn apply(req: &RtRequest) -> RtGrant {
    // SAFETY: prctl(PR_SET_TIMERSLACK) takes a plain integer.
    let slack = Grant::of(unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, 1 as libc::c_ulong, 0, 0, 0) });
    let mlock = if req.lock_memory {
        // SAFETY: plain flags.
        Grant::of(unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) })
    } else {
        Grant::NotAsked
    };
    let (affinity, cpu) = match req.cpu {
        None => (Grant::NotAsked, None),
        Some(want) => {
            let cpus = allowed_cpus();
            let cpu = if want == usize::MAX { cpus.last().copied() } else { Some(want) };
            match cpu {
                None => (Grant::Refused(libc::EINVAL), None),
                Some(c) => {
                    // SAFETY: a zeroed set with one CPU added; the size matches.
                    let r = unsafe {
                        let mut set: libc::cpu_set_t = std::mem::zeroed();
                        libc::CPU_SET(c, &mut set);
                        libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set)
                    };
                    (Grant::of(r), Some(c))
                }
            }
        }
    };
    let (fifo, fifo_priority) = match req.fifo_priority {
        None => (Grant::NotAsked, 0),
        Some(p) => {
            let param = libc::sched_param { sched_priority: p };
            // SAFETY: `param` is valid for the call; the target is this thread.
            let r = unsafe { libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &param) };
            // pthread_setschedparam returns the error number instead of setting errno.
            (if r == 0 { Grant::Granted } else { Grant::Refused(r) }, p)
        }
    };
    RtGrant { fifo, fifo_priority, mlock, affinity, cpu, slack }
}

/// Undoes mlockall (at the end of a run inside a longer-lived process, e.g. tests).
pub fn unlock_memory() {
    // SAFETY: no arguments.
    unsafe { libc::munlockall() };
}

/// CPU time this process used so far (user + system), ns.
pub fn process_cpu_ns() -> u64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: `ts` is a valid out-pointer.
    unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn absolute_sleep_reaches_its_deadline() {
        let t0 = monotonic_ns();
        sleep_until(t0 + 2_000_000);
        assert!(monotonic_ns() >= t0 + 2_000_000);
        // A deadline in the past returns at once.
        sleep_until(t0);
    }

    #[test]
    fn nothing_asked_is_nothing_refused() {
        let g = apply(&RtRequest::NONE);
        assert_eq!((g.fifo, g.mlock, g.affinity), (Grant::NotAsked, Grant::NotAsked, Grant::NotAsked));
        assert!(!allowed_cpus().is_empty());
    }
}
