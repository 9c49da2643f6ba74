//! `scraper-sim gateway opcua`: the OPC UA server in front of a node (see docs/gateways.md), and
//! `--hash-password` to make a users-file hash.

use crate::common::NoSimulator;
use anyhow::{Context, Result};
use clap::Args;
use gateway::opcua::{self, config};
use sim_core::grammar;
use std::io::Write as _;
use std::path::PathBuf;

#[derive(Debug, Args)]
pub struct OpcuaArgs {
    /// Instance name of the node (`scraper/<instance>/…`; namespace `urn:scraper-sim:<instance>`).
    #[arg(long, default_value = "default")]
    pub instance: String,
    /// Endpoint to listen on; loopback unless given (port 0 picks a free one; the bound
    /// address is printed on the first line). Any other address needs --users or --cert/--key.
    #[arg(long, default_value = config::DEFAULT_LISTEN)]
    pub listen: String,
    /// TOML users file (`[[user]] name, password_hash`): sessions must log in, none anonymous.
    #[arg(long)]
    pub users: Option<PathBuf>,
    /// The server's certificate (DER or PEM): adds the signed and encrypted endpoints.
    #[arg(long, requires = "key")]
    pub cert: Option<PathBuf>,
    /// The private key of --cert (PEM).
    #[arg(long, requires = "cert")]
    pub key: Option<PathBuf>,
    /// Directory of trusted (`trusted/certs`) and rejected client certificates.
    #[arg(long)]
    pub pki_dir: Option<PathBuf>,
    /// Allow the InjectFault and ClearFault methods.
    #[arg(long)]
    pub allow_faults: bool,
    /// Sessions served at once; more get BadTooManySessions.
    #[arg(long, default_value_t = 16)]
    pub max_sessions: usize,
    /// Subscriptions per session; more get BadTooManySubscriptions.
    #[arg(long, default_value_t = 10)]
    pub max_subscriptions: usize,
    /// The node's `--watchdog` (for the gateway's `feeding` counter).
    #[arg(long, default_value = "100ms")]
    pub watchdog: String,
    /// Read a password from stdin, print its users-file hash and exit.
    #[arg(long, conflicts_with_all = ["users", "cert", "allow_faults"])]
    pub hash_password: bool,
}

pub fn run(a: &OpcuaArgs) -> Result<()> {
    if a.hash_password {
        let mut line = String::new();
        std::io::stdin().read_line(&mut line).context("reading the password from stdin")?;
        let password = line.trim_end_matches(['\n', '\r']);
        anyhow::ensure!(!password.is_empty(), "--hash-password: an empty password on stdin");
        println!("{}", opcua::users::hash_password(password)?);
        return Ok(());
    }
    let mut opts = opcua::Options::new(&a.instance);
    opts.listen = config::parse_listen(&a.listen)?;
    if let Some(path) = &a.users {
        let text = std::fs::read_to_string(path).with_context(|| format!("--users {}", path.display()))?;
        opts.security.users = Some(opcua::users::parse(&text)?);
    }
    if let (Some(cert), Some(key)) = (&a.cert, &a.key) {
        opts.security.certificate = Some(config::Certificate { cert: cert.clone(), key: key.clone() });
    }
    if let Some(dir) = &a.pki_dir {
        opts.security.pki_dir = dir.clone();
    }
    opts.allow_faults = a.allow_faults;
    opts.max_sessions = a.max_sessions;
    opts.max_subscriptions = a.max_subscriptions;
    let ns = grammar::parse_duration_ns(&a.watchdog).map_err(anyhow::Error::msg).context("--watchdog")?;
    anyhow::ensure!(ns > 0, "--watchdog: must be above 0");
    opts.watchdog_ns = ns;
    let r = opcua::run(&opts, |addr| {
        println!(
            "opcua gateway for instance {} listening on opc.tcp://{addr} (namespace {})",
            opts.instance,
            opts.namespace_uri()
        );
        let _ = std::io::stdout().flush();
    });
    match r {
        Err(e) if e.is_no_node() => Err(NoSimulator(e.to_string()).into()),
        r => Ok(r?),
    }
}
