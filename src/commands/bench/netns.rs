//! Two "hosts" for `bench --tunnel`: network namespaces joined by a veth pair connected to
//! nothing else (a private IPv4 /30), each with its own iceoryx2 prefix and root; removed on
//! drop. Needs root.

use anyhow::{Context, Result, bail};
use std::path::PathBuf;
use std::process::Command;

/// One side.
pub struct Host {
    pub netns: String,
    pub veth: String,
    pub addr: String,
    pub prefix: String,
    pub root: PathBuf,
}

impl Host {
    /// Its iceoryx2 configuration.
    pub fn config(&self) -> Result<bus::services::Config> {
        Ok(bus::services::config_with(Some(&self.prefix), Some(&self.root.display().to_string()))?)
    }

    /// This binary with `args`, in the namespace, under the host's prefix and root.
    pub fn this_binary(&self, args: &[&str]) -> Result<Command> {
        let mut c = Command::new("ip");
        c.args(["netns", "exec", &self.netns]).arg(std::env::current_exe()?).args(args);
        c.env(bus::services::PREFIX_ENV, &self.prefix).env(bus::services::ROOT_ENV, &self.root);
        Ok(c)
    }
}

fn ip(args: &[&str]) -> Result<()> {
    let o = Command::new("ip").args(args).output().context("cannot run `ip` (install iproute2)")?;
    if !o.status.success() {
        bail!("ip {}: {}", args.join(" "), String::from_utf8_lossy(&o.stderr).trim());
    }
    Ok(())
}

pub struct NetPair {
    pub a: Host,
    pub b: Host,
}

impl NetPair {
    pub fn create() -> Result<Self> {
        // SAFETY: geteuid has no preconditions.
        if unsafe { libc::geteuid() } != 0 {
            bail!("bench --tunnel creates network namespaces: run it as root");
        }
        let pid = std::process::id();
        let host = |side: &str, last: u8| Host {
            netns: format!("ssb-{side}-{pid}"),
            veth: format!("sb{side}{}", pid % 10_000_000),
            addr: format!("10.202.0.{last}"),
            prefix: format!("ssb_{side}_{pid}_"),
            root: std::env::temp_dir().join(format!("ssb-{pid}-{side}")),
        };
        let pair = Self { a: host("a", 1), b: host("b", 2) };
        for h in [&pair.a, &pair.b] {
            std::fs::create_dir_all(&h.root)?;
            ip(&["netns", "add", &h.netns])?;
        }
        ip(&["link", "add", &pair.a.veth, "type", "veth", "peer", "name", &pair.b.veth])?;
        for h in [&pair.a, &pair.b] {
            ip(&["link", "set", &h.veth, "netns", &h.netns])?;
            ip(&["-n", &h.netns, "link", "set", "lo", "up"])?;
            ip(&["-n", &h.netns, "addr", "add", &format!("{}/30", h.addr), "dev", &h.veth])?;
            ip(&["-n", &h.netns, "link", "set", &h.veth, "up"])?;
        }
        Ok(pair)
    }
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
