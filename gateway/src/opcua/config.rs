//! How the OPC UA server is exposed: the `opc.tcp://host:port` listen address, the security
//! rules (loopback: policy None and anonymous; any other address: users or a certificate, or no
//! start), and the endpoints and limits handed to async-opcua.

use super::users::{self, User};
use crate::error::GatewayError;
use opcua::crypto::{CertificateStore, SecurityPolicy};
use opcua::server::{ANONYMOUS_USER_TOKEN_ID, ServerBuilder, ServerEndpoint, ServerUserToken};
use opcua::types::MessageSecurityMode;
use std::collections::BTreeSet;
use std::net::{IpAddr, Ipv4Addr, SocketAddr, ToSocketAddrs};
use std::path::PathBuf;
use std::sync::Arc;

/// The default listen address.
pub const DEFAULT_LISTEN: &str = "opc.tcp://127.0.0.1:4840";

/// Parses `opc.tcp://host:port` (host an IP address or `localhost`; port 0 picks a free one).
pub fn parse_listen(url: &str) -> Result<SocketAddr, GatewayError> {
    let bad = |why: &str| GatewayError::Usage(format!("--listen {url}: {why} (e.g. {DEFAULT_LISTEN})"));
    let rest = url.strip_prefix("opc.tcp://").ok_or_else(|| bad("must start with opc.tcp://"))?;
    let hostport = rest.strip_suffix('/').unwrap_or(rest);
    if hostport.contains('/') {
        return Err(bad("no path is served"));
    }
    let (host, port) = hostport.rsplit_once(':').ok_or_else(|| bad("needs a port"))?;
    let port: u16 = port.parse().map_err(|_| bad("the port is not a number from 0 to 65535"))?;
    let host = host.trim_start_matches('[').trim_end_matches(']');
    if host == "localhost" {
        return Ok(SocketAddr::new(IpAddr::V4(Ipv4Addr::LOCALHOST), port));
    }
    let ip: IpAddr = host.parse().map_err(|_| bad("the host must be an IP address or localhost"))?;
    Ok(SocketAddr::new(ip, port))
}

/// The certificate and private key of the server (DER or PEM certificate, PEM key).
#[derive(Debug, Clone)]
pub struct Certificate {
    pub cert: PathBuf,
    pub key: PathBuf,
}

/// Who may connect, and how.
#[derive(Debug, Clone, Default)]
pub struct Security {
    /// From `--users`: user-name sessions only (no anonymous ones).
    pub users: Option<Vec<User>>,
    pub certificate: Option<Certificate>,
    /// Where trusted and rejected client certificates live.
    pub pki_dir: PathBuf,
}

impl Security {
    /// Refuses a non-loopback address without users or a certificate, and a certificate or key
    /// that cannot be read.
    pub fn check(&self, listen: SocketAddr) -> Result<(), GatewayError> {
        if !listen.ip().is_loopback() && self.users.is_none() && self.certificate.is_none() {
            return Err(GatewayError::Usage(format!(
                "--listen {listen} is not loopback: give --users FILE or --cert FILE --key FILE"
            )));
        }
        if let Some(c) = &self.certificate {
            CertificateStore::read_cert(&c.cert).map_err(|e| GatewayError::Usage(format!("--cert: {e}")))?;
            CertificateStore::read_pkey(&c.key).map_err(|e| GatewayError::Usage(format!("--key: {e}")))?;
        }
        Ok(())
    }

    /// Adds the endpoints, user tokens and certificate to `b`. Policy None is offered on
    /// loopback, and elsewhere only when there is no certificate (users then log in over None).
    pub fn apply(&self, mut b: ServerBuilder, listen: SocketAddr) -> ServerBuilder {
        let mut ids = BTreeSet::new();
        match &self.users {
            None => {
                ids.insert(ANONYMOUS_USER_TOKEN_ID.to_owned());
            }
            Some(list) => {
                for u in list {
                    let id = users::token_id(&u.name);
                    b = b.add_user_token(
                        &id,
                        ServerUserToken::user_pass(u.name.clone(), u.password_hash.clone()),
                    );
                    ids.insert(id);
                }
            }
        }
        let ids: Vec<String> = ids.into_iter().collect();
        let endpoint = |policy, mode| {
            let mut e = ServerEndpoint::new("/", policy, mode, &ids);
            e.password_security_policy = None;
            e
        };
        if listen.ip().is_loopback() || self.certificate.is_none() {
            b = b.add_endpoint("none", endpoint(SecurityPolicy::None, MessageSecurityMode::None));
        }
        if let Some(c) = &self.certificate {
            for (id, policy) in [
                ("basic256sha256", SecurityPolicy::Basic256Sha256),
                ("aes128sha256rsaoaep", SecurityPolicy::Aes128Sha256RsaOaep),
                ("aes256sha256rsapss", SecurityPolicy::Aes256Sha256RsaPss),
            ] {
                b = b
                    .add_endpoint(format!("{id}_sign"), endpoint(policy, MessageSecurityMode::Sign))
                    .add_endpoint(
                        format!("{id}_sign_encrypt"),
                        endpoint(policy, MessageSecurityMode::SignAndEncrypt),
                    );
            }
            b = b.certificate_path(absolute(&c.cert)).private_key_path(absolute(&c.key));
        }
        let users = self.users.clone().unwrap_or_default();
        b.with_authenticator(Arc::new(users::Authenticator { users }))
            .pki_dir(&self.pki_dir)
            .create_sample_keypair(false)
            .trust_client_certs(false)
    }
}

fn absolute(p: &std::path::Path) -> PathBuf {
    std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf())
}

/// The host name endpoints advertise for `listen` (a wildcard address advertises the host's
/// name, which clients resolve).
pub fn advertised_host(listen: SocketAddr) -> String {
    if listen.ip().is_unspecified() {
        let name = std::fs::read_to_string("/etc/hostname").unwrap_or_default();
        let name = name.trim();
        if !name.is_empty() && (name, 0).to_socket_addrs().is_ok() {
            return name.to_owned();
        }
    }
    listen.ip().to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn listen_urls_parse_or_say_why_not() {
        assert_eq!(parse_listen("opc.tcp://127.0.0.1:4840").unwrap(), "127.0.0.1:4840".parse().unwrap());
        assert_eq!(parse_listen("opc.tcp://localhost:0/").unwrap().port(), 0);
        assert_eq!(parse_listen("opc.tcp://[::1]:4841").unwrap(), "[::1]:4841".parse().unwrap());
        for (bad, why) in [
            ("127.0.0.1:4840", "opc.tcp://"),
            ("opc.tcp://127.0.0.1", "needs a port"),
            ("opc.tcp://127.0.0.1:99999", "port"),
            ("opc.tcp://plc.example:4840", "IP address"),
            ("opc.tcp://127.0.0.1:4840/x", "path"),
        ] {
            let e = parse_listen(bad).unwrap_err().to_string();
            assert!(e.contains(why), "{bad}: {e}");
        }
    }

    #[test]
    fn only_loopback_runs_without_users_or_a_certificate() {
        let open = Security::default();
        assert!(open.check("127.0.0.1:4840".parse().unwrap()).is_ok());
        let e = open.check("0.0.0.0:4840".parse().unwrap()).unwrap_err().to_string();
        assert!(e.contains("not loopback") && e.contains("--users"), "{e}");
        let with_users = Security {
            users: Some(vec![User { name: "op".into(), password_hash: "h".into() }]),
            ..Default::default()
        };
        assert!(with_users.check("0.0.0.0:4840".parse().unwrap()).is_ok());
        let missing = Security {
            certificate: Some(Certificate {
                cert: "/nonexistent.der".into(),
                key: "/nonexistent.pem".into(),
            }),
            ..Default::default()
        };
        assert!(
            missing.check("0.0.0.0:4840".parse().unwrap()).unwrap_err().to_string().starts_with("--cert")
        );
    }
}
