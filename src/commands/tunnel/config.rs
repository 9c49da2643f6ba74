//! The Zenoh configuration a tunnel runs with: peer mode, explicit endpoints only (multicast
//! and gossip scouting off), listening on loopback unless told otherwise, quick reconnection;
//! optionally on top of a user's file (TLS, mTLS).

use super::{DEFAULT_PORT, TunnelArgs};
use anyhow::{Context, Result, anyhow};

/// Listened on when no `--listen` (and no file's `listen`) is given.
pub fn default_listen() -> String {
    format!("tcp/127.0.0.1:{DEFAULT_PORT}")
}

/// The configuration the command line asks for.
pub fn zenoh_config(args: &TunnelArgs) -> Result<zenoh::Config> {
    let from_file = args.zenoh_config.is_some();
    let mut c = match &args.zenoh_config {
        Some(path) => {
            zenoh::Config::from_file(path).map_err(|e| anyhow!("--zenoh-config {}: {e}", path.display()))?
        }
        None => zenoh::Config::default(),
    };
    for e in args.listen.iter().chain(&args.connect) {
        check_endpoint(e)?;
    }
    // A file's own `listen` endpoints stand. Without them, zenoh would listen on every interface
    // on a random port in plain TCP (its peer default), beside the file's TLS: the loopback
    // default applies then too.
    let endpoints = |c: &zenoh::Config| c.get_json("listen/endpoints").unwrap_or_default();
    let file_listens = from_file && endpoints(&c) != endpoints(&zenoh::Config::default());
    let listen =
        if args.listen.is_empty() && !file_listens { vec![default_listen()] } else { args.listen.clone() };
    let mut set = |key: &str, value: String| {
        c.insert_json5(key, &value).map_err(|e| anyhow!("zenoh setting {key} = {value}: {e}"))
    };
    set("mode", "\"peer\"".into())?;
    if !listen.is_empty() {
        set("listen/endpoints", serde_json::to_string(&listen)?)?;
    }
    if !args.connect.is_empty() {
        set("connect/endpoints", serde_json::to_string(&args.connect)?)?;
    }
    set("scouting/multicast/enabled", "false".into())?;
    set("scouting/gossip/enabled", "false".into())?;
    // A lost peer is looked for again every second at most, for ever.
    set("connect/timeout_ms", "-1".into())?;
    set("connect/exit_on_failure", "false".into())?;
    set("connect/retry", "{period_init_ms: 250, period_max_ms: 1000, period_increase_factor: 2}".into())?;
    // A silent peer is given up after 2 s (a keep-alive every 500 ms), and looked for again.
    set("transport/link/tx/lease", "2000".into())?;
    Ok(c)
}

/// `proto/address…`, one line, with a protocol this build carries.
fn check_endpoint(e: &str) -> Result<()> {
    let (proto, rest) = e
        .split_once('/')
        .with_context(|| format!("endpoint `{e}`: expected proto/address, e.g. tcp/192.0.2.1:7447"))?;
    anyhow::ensure!(!rest.is_empty(), "endpoint `{e}`: no address");
    anyhow::ensure!(
        matches!(proto, "tcp" | "tls"),
        "endpoint `{e}`: protocol `{proto}` is not carried (use tcp or tls)"
    );
    e.parse::<zenoh::config::EndPoint>().map_err(|err| anyhow!("endpoint `{e}`: {err}"))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(listen: &[&str], connect: &[&str]) -> TunnelArgs {
        TunnelArgs {
            instance: "t".into(),
            listen: listen.iter().map(|s| s.to_string()).collect(),
            connect: connect.iter().map(|s| s.to_string()).collect(),
            zenoh_config: None,
            poll: "1ms".into(),
            announce_wire_version: None,
        }
    }

    #[test]
    fn loopback_and_no_scouting_by_default() {
        let c = zenoh_config(&args(&[], &[])).unwrap();
        let json = |k: &str| c.get_json(k).unwrap();
        assert_eq!(json("listen/endpoints"), r#"["tcp/127.0.0.1:7447"]"#);
        assert_eq!(json("scouting/multicast/enabled"), "false");
        assert_eq!(json("scouting/gossip/enabled"), "false");
        assert_eq!(json("mode"), r#""peer""#);
    }

    #[test]
    fn a_file_without_listen_endpoints_listens_on_loopback_only() {
        let dir = std::env::temp_dir().join(format!("tunnel-config-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (bare, own) = (dir.join("bare.json5"), dir.join("own.json5"));
        std::fs::write(&bare, "{ transport: { link: { tls: { enable_mtls: true } } } }").unwrap();
        std::fs::write(&own, r#"{ listen: { endpoints: ["tls/10.0.0.1:7447"] } }"#).unwrap();
        let with_file = |path: &std::path::Path, listen: &[&str]| {
            let mut a = args(listen, &["tls/10.0.0.2:7447"]);
            a.zenoh_config = Some(path.to_path_buf());
            zenoh_config(&a).unwrap().get_json("listen/endpoints").unwrap()
        };
        // Not zenoh's peer default, `tcp/[::]:0`: every interface, plain TCP, beside the TLS.
        assert_eq!(with_file(&bare, &[]), r#"["tcp/127.0.0.1:7447"]"#);
        assert_eq!(with_file(&own, &[]), r#"["tls/10.0.0.1:7447"]"#);
        assert_eq!(with_file(&bare, &["tls/10.0.0.3:7447"]), r#"["tls/10.0.0.3:7447"]"#);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn explicit_endpoints_are_taken_and_bad_ones_named() {
        let c = zenoh_config(&args(&["tcp/10.0.0.1:7447"], &["tcp/10.0.0.2:7447"])).unwrap();
        assert_eq!(c.get_json("connect/endpoints").unwrap(), r#"["tcp/10.0.0.2:7447"]"#);
        for bad in ["10.0.0.1:7447", "udp/10.0.0.1:7447", "tcp/"] {
            let Err(e) = zenoh_config(&args(&[bad], &[])) else { panic!("{bad} accepted") };
            let e = e.to_string();
            assert!(e.contains(bad), "{e}");
        }
    }
}
