//! Steal time per CPU from /proc/stat: how long the hypervisor ran something else while a vCPU
//! had work. Beside a stall of one loop alone, it tells a vCPU descheduled by the host (which
//! the other loop, on the other vCPU, does not see) from a stall of the loop itself.

/// Steal time of `cpu` since boot, ms; `None` where /proc/stat has no such line.
pub fn steal_ms(cpu: usize) -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/stat").ok()?;
    // SAFETY: sysconf takes a plain constant.
    let hz = unsafe { libc::sysconf(libc::_SC_CLK_TCK) };
    let hz = if hz > 0 { hz as f64 } else { 100.0 };
    Some(steal_ticks(&stat, cpu)? as f64 * 1e3 / hz)
}

/// The steal field (the eighth value) of the `cpuN` line, in clock ticks.
fn steal_ticks(stat: &str, cpu: usize) -> Option<u64> {
    let name = format!("cpu{cpu}");
    let line = stat.lines().find(|l| l.split_whitespace().next() == Some(name.as_str()))?;
    line.split_whitespace().nth(8)?.parse().ok()
}

/// The CPU the node's loop runs on by default: the last this process may run on.
pub fn node_cpu() -> Option<usize> {
    // SAFETY: a zeroed cpu_set_t is a valid empty set; the size matches the buffer.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        if libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set) != 0 {
            return None;
        }
        (0..libc::CPU_SETSIZE as usize).rev().find(|c| libc::CPU_ISSET(*c, &set))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_steal_field_of_a_cpu_line() {
        let stat = "cpu  1906726 0 217996 576470 6423 0 3006 3195 0 0\n\
                    cpu0 948498 0 107852 295484 2421 0 576 1612 0 0\n\
                    cpu1 958227 0 110143 280986 4001 0 2430 1583 0 0\n\
                    cpu10 1 0 1 1 1 0 1 7 0 0\n";
        assert_eq!(steal_ticks(stat, 0), Some(1612));
        assert_eq!(steal_ticks(stat, 1), Some(1583));
        assert_eq!(steal_ticks(stat, 10), Some(7));
        assert_eq!(steal_ticks(stat, 2), None);
        assert!(steal_ms(0).is_some(), "this machine's /proc/stat has cpu0");
    }
}
