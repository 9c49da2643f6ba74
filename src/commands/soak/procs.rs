//! The processes of a soak: start, resource readings from /proc, stop by PID.

use anyhow::{Context, Result};
use std::path::{Path, PathBuf};
use tokio::process::{Child, Command};

/// A supervised child process with its output in files of the report directory.
pub struct Proc {
    pub child: Child,
    pub pid: u32,
    pub stdout: PathBuf,
    pub stderr: PathBuf,
}

impl Proc {
    pub fn spawn(name: &'static str, program: &Path, args: &[String], dir: &Path) -> Result<Self> {
        let stdout = dir.join(format!("{name}.out"));
        let stderr = dir.join(format!("{name}.err"));
        let child = Command::new(program)
            .args(args)
            .stdin(std::process::Stdio::null())
            .stdout(std::fs::File::create(&stdout)?)
            .stderr(std::fs::File::create(&stderr)?)
            .kill_on_drop(true)
            // A group of its own: a terminal's Ctrl-C reaches the soak, which then stops its
            // children in order and writes the report, not the children behind its back.
            .process_group(0)
            .spawn()
            .with_context(|| format!("cannot start {name} ({})", program.display()))?;
        let pid = child.id().unwrap_or(0);
        Ok(Self { child, pid, stdout, stderr })
    }

    /// SIGTERM, then wait up to `grace` before SIGKILL.
    pub async fn stop(&mut self, grace: std::time::Duration) {
        signal(self.pid, libc::SIGTERM);
        if tokio::time::timeout(grace, self.child.wait()).await.is_err() {
            let _ = self.child.kill().await;
        }
    }

    /// SIGKILL, reaped.
    pub async fn kill(&mut self) {
        let _ = self.child.kill().await;
    }

    pub fn stderr_text(&self) -> String {
        std::fs::read_to_string(&self.stderr).unwrap_or_default()
    }
}

fn signal(pid: u32, sig: i32) {
    if pid > 0 {
        // SAFETY: a signal to our own child, by its PID.
        unsafe { libc::kill(pid as i32, sig) };
    }
}

/// Resident set size (KiB) and open file descriptors of a process, from /proc.
pub fn resources(pid: u32) -> Option<(u64, u64)> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let rss =
        status.lines().find_map(|l| l.strip_prefix("VmRSS:"))?.split_whitespace().next()?.parse().ok()?;
    let fds = std::fs::read_dir(format!("/proc/{pid}/fd")).ok()?.count() as u64;
    Some((rss, fds))
}

/// A program next to this executable (the workspace's other binaries).
pub fn sibling(name: &str) -> Result<PathBuf> {
    let exe = std::env::current_exe()?;
    let p = exe.with_file_name(name);
    anyhow::ensure!(
        p.exists(),
        "{} not found next to {} (build the workspace: cargo build --release --workspace)",
        name,
        exe.display()
    );
    Ok(p)
}
