//! `scraper-sim tunnel` over Zenoh's TLS with mutual authentication (the configuration
//! documented in docs/hosts.md), with a throwaway CA and certificates made by `openssl` for
//! the test: samples cross between two hosts whose certificates the CA signed, without a gap,
//! and a tunnel without a client certificate receives nothing. The listener outlives the peer it
//! refused, both tunnels outlive SIGPIPE, and the connecting side, whose file names no `listen`
//! endpoint, listens on loopback alone.

use crate::node_support;
use crate::tunnel_support;

use bus::client::Bus;
use bus::wire::Sample;
use node_support::{ChildProc, unique_instance};
use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};
use tunnel_support::*;

fn openssl(dir: &Path, args: &[&str]) {
    let o = Command::new("openssl").current_dir(dir).args(args).output().expect("run openssl");
    assert!(o.status.success(), "openssl {}: {}", args.join(" "), String::from_utf8_lossy(&o.stderr));
}

/// A CA, and a key and certificate signed by it for `name` with `ip` as its address.
fn certificates(dir: &Path, names: &[(&str, &str)]) {
    let ec = ["-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes"];
    openssl(
        dir,
        &[
            &["req", "-x509"][..],
            &ec,
            &["-keyout", "ca.key", "-out", "ca.crt", "-days", "2", "-subj", "/CN=scraper test CA"],
            &[
                "-addext",
                "basicConstraints=critical,CA:TRUE",
                "-addext",
                "keyUsage=critical,keyCertSign,cRLSign",
            ],
        ]
        .concat(),
    );
    for (name, ip) in names {
        let (key, csr, crt, ext) =
            (format!("{name}.key"), format!("{name}.csr"), format!("{name}.crt"), format!("{name}.ext"));
        std::fs::write(
            dir.join(&ext),
            format!(
                "subjectAltName=IP:{ip}\nbasicConstraints=CA:FALSE\nextendedKeyUsage=serverAuth,clientAuth\n"
            ),
        )
        .unwrap();
        openssl(
            dir,
            &[&["req"][..], &ec, &["-keyout", &key, "-out", &csr, "-subj", &format!("/CN={name}")]].concat(),
        );
        openssl(
            dir,
            &[
                "x509",
                "-req",
                "-in",
                &csr,
                "-CA",
                "ca.crt",
                "-CAkey",
                "ca.key",
                "-CAcreateserial",
                "-out",
                &crt,
                "-days",
                "2",
                "-extfile",
                &ext,
            ],
        );
    }
}

/// The documented mTLS configuration of one host (docs/hosts.md), paths into `dir`.
fn mtls_config(dir: &Path, name: &str, with_client_cert: bool) -> std::path::PathBuf {
    let p = |f: &str| dir.join(f).display().to_string();
    let client = if with_client_cert {
        format!(
            r#"connect_private_key: "{}", connect_certificate: "{}","#,
            p(&format!("{name}.key")),
            p(&format!("{name}.crt"))
        )
    } else {
        String::new()
    };
    let text = format!(
        r#"{{
  transport: {{ link: {{ tls: {{
    root_ca_certificate: "{ca}",
    listen_private_key: "{key}",
    listen_certificate: "{crt}",
    {client}
    enable_mtls: true,
    verify_name_on_connect: true,
  }} }} }},
}}
"#,
        ca = p("ca.crt"),
        key = p(&format!("{name}.key")),
        crt = p(&format!("{name}.crt")),
    );
    let path = dir.join(format!("{name}-{with_client_cert}.json5"));
    std::fs::write(&path, text).unwrap();
    path
}

/// Samples of B's subscription after `wait`.
fn samples_within(sub: &bus::client::Subscription<Sample>, want: usize, wait: Duration) -> Vec<Sample> {
    let t0 = Instant::now();
    let mut got = Vec::new();
    while got.len() < want && t0.elapsed() < wait {
        sub.drain_into(&mut got).unwrap();
        std::thread::sleep(Duration::from_millis(5));
    }
    got
}

#[test]
fn samples_cross_over_mutual_tls_and_a_peer_without_a_certificate_gets_nothing() {
    let Some(pair) = NetPair::create("tls") else { return };
    if Command::new("openssl").arg("version").output().map(|o| !o.status.success()).unwrap_or(true) {
        eprintln!("skipped: openssl is not installed");
        return;
    }
    let dir = pair.a.root.join("tls");
    std::fs::create_dir_all(&dir).unwrap();
    certificates(&dir, &[("host-a", &pair.a.addr), ("host-b", &pair.b.addr)]);
    let instance = unique_instance("tun-tls");
    let endpoint = format!("tls/{}:{PORT}", pair.a.addr);
    let cfg_a = mtls_config(&dir, "host-a", true);
    let mut ta = tunnel_logged(
        &pair.a,
        &instance,
        &["--listen", &endpoint, "--zenoh-config", cfg_a.to_str().unwrap()],
        "a",
    );
    let mut node = ChildProc::spawn(
        &mut pair.a.sim(&["run", "--instance", &instance, "--rt", "off"]),
        &format!("tun-node-{instance}"),
    );

    // Without a client certificate, A's listener refuses the link: nothing arrives.
    let cfg_anon = mtls_config(&dir, "host-b", false);
    let anon = tunnel(
        &pair.b,
        &instance,
        &["--connect", &endpoint, "--zenoh-config", cfg_anon.to_str().unwrap()],
        "anon",
    );
    let bus_b = Bus::open_unchecked_in(&instance, pair.b.config()).unwrap();
    let sub = bus_b.samples(8192).unwrap();
    let none = samples_within(&sub, 1, Duration::from_secs(3));
    assert!(node.running(), "{}", node.stderr());
    assert!(none.is_empty(), "{} samples reached a peer without a certificate", none.len());
    drop(anon);
    // The refused peer's socket is closed under A's last writes (an alert): EPIPE, which
    // ended the tunnel when SIGPIPE had its default action.
    assert!(ta.running(), "A's tunnel ended after refusing a peer: {}{}", ta.stdout(), ta.stderr());

    let cfg_b = mtls_config(&dir, "host-b", true);
    let mut tb = tunnel_logged(
        &pair.b,
        &instance,
        &["--connect", &endpoint, "--zenoh-config", cfg_b.to_str().unwrap()],
        "b",
    );
    // B names no `listen` endpoint: it listens on loopback alone, not in plain TCP on every
    // interface (zenoh's default) beside the TLS.
    let ss = Command::new("ip").args(["netns", "exec", &pair.b.netns, "ss", "-Hltn"]).output().unwrap();
    let listening = String::from_utf8_lossy(&ss.stdout);
    assert!(ss.status.success() && listening.contains("127.0.0.1:7447"), "B listens on: {listening}");
    for local in listening.lines().filter_map(|l| l.split_whitespace().nth(3)) {
        assert!(local.starts_with("127.0.0.1:"), "B listens on {local}: {listening}");
    }
    let got = samples_within(&sub, 500, node_support::PATIENCE);
    let logs = |ta: &ChildProc, tb: &ChildProc| {
        format!(
            "\nA: {}{}\nB: {}{}\nnode: {}",
            ta.stdout(),
            ta.stderr(),
            tb.stdout(),
            tb.stderr(),
            node.stderr()
        )
    };
    assert!(got.len() >= 500, "only {} samples over TLS: {}", got.len(), logs(&ta, &tb));
    for (i, w) in got.windows(2).enumerate() {
        assert_eq!(w[1].tick, w[0].tick + 1, "a gap over TLS after {i} samples: {}", logs(&ta, &tb));
    }

    // SIGPIPE, what the kernel sends a writer to a socket its peer has closed, ends neither
    // tunnel: the write fails with EPIPE instead, and the link carries on.
    ta.signal("-PIPE");
    tb.signal("-PIPE");
    let more = samples_within(&sub, 200, node_support::PATIENCE);
    assert!(more.len() >= 200, "only {} samples after SIGPIPE", more.len());
    assert!(ta.running() && tb.running(), "a tunnel ended by SIGPIPE: {}{}", ta.stderr(), tb.stderr());

    // A tunnel whose stdout has gone (a closed pipe) drops its status lines and runs on; SIGTERM
    // still ends it cleanly. Its first line says it runs (its SIGTERM handler is up); then the
    // pipe is closed, so its last line, "tunnel: stopped", meets a reader that has gone. Another
    // instance, on B's loopback: nothing leaves the host.
    let mut orphan = pair
        .b
        .sim(&["tunnel", "--instance", &unique_instance("tun-orphan"), "--listen", "tcp/127.0.0.1:17448"])
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let stdout = orphan.stdout.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    // The reader thread owns the pipe: it closes it once it has the first line.
    std::thread::spawn(move || {
        let mut line = String::new();
        let _ = std::io::BufRead::read_line(&mut std::io::BufReader::new(stdout), &mut line);
        let _ = tx.send(line);
    });
    let first = rx.recv_timeout(node_support::PATIENCE).unwrap_or_default();
    std::thread::sleep(Duration::from_millis(100)); // the pipe is closed by now
    let ran = first.starts_with("tunnel: scraper/") && orphan.try_wait().unwrap().is_none();
    let term = Command::new("kill").args(["-TERM", &orphan.id().to_string()]).status().unwrap();
    // A bounded wait: a tunnel that ignored SIGTERM fails the test instead of hanging it.
    let t0 = Instant::now();
    while orphan.try_wait().unwrap().is_none() {
        if t0.elapsed() > node_support::PATIENCE {
            let _ = orphan.kill();
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let o = orphan.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(ran && term.success(), "the tunnel did not run ({first:?}): {:?} {err}", o.status);
    assert!(o.status.success() && err.is_empty(), "{:?}: {err}", o.status);
}
