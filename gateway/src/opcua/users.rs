//! Users of the OPC UA server: a TOML file of names and salted, iterated password hashes
//! (PBKDF2-HMAC-SHA256, PHC-like string `pbkdf2-sha256$<iterations>$<salt hex>$<hash hex>`),
//! `--hash-password` to make one, and the [`AuthManager`] that checks user names and passwords
//! (and lets anonymous sessions in only on endpoints that allow them).
//!
//! ```toml
//! [[user]]
//! name = "operator"
//! password_hash = "pbkdf2-sha256$100000$…$…"
//! ```

use crate::error::GatewayError;
use opcua::server::authenticator::{
    AuthManager, Password, UserToken, user_pass_security_policy_id, user_pass_security_policy_uri,
};
use opcua::server::{ANONYMOUS_USER_TOKEN_ID, ServerEndpoint};
use opcua::types::{Error, StatusCode, UAString, UserTokenPolicy, UserTokenType};
use sha2::{Digest, Sha256};

/// Iterations of new hashes.
pub const ITERATIONS: u32 = 100_000;
const SCHEME: &str = "pbkdf2-sha256";
const SALT_BYTES: usize = 16;

/// One user of the users file.
#[derive(Debug, Clone, PartialEq, Eq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct User {
    pub name: String,
    pub password_hash: String,
}

#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    #[serde(default)]
    user: Vec<User>,
}

/// Parses a users file's text; every hash must be well-formed.
pub fn parse(text: &str) -> Result<Vec<User>, GatewayError> {
    let f: File =
        toml::from_str(text).map_err(|e| GatewayError::Usage(format!("users file: {}", e.message())))?;
    if f.user.is_empty() {
        return Err(GatewayError::Usage("users file: no [[user]] entries".into()));
    }
    for u in &f.user {
        if u.name.is_empty() {
            return Err(GatewayError::Usage("users file: a user with an empty name".into()));
        }
        if Hash::parse(&u.password_hash).is_none() {
            return Err(GatewayError::Usage(format!(
                "users file: the password_hash of {} is not {SCHEME}$<iterations>$<salt hex>$<hash hex>",
                u.name
            )));
        }
        if f.user.iter().filter(|o| o.name == u.name).count() > 1 {
            return Err(GatewayError::Usage(format!("users file: {} twice", u.name)));
        }
    }
    Ok(f.user)
}

struct Hash {
    iterations: u32,
    salt: Vec<u8>,
    hash: Vec<u8>,
}

impl Hash {
    fn parse(s: &str) -> Option<Self> {
        let mut p = s.split('$');
        let (scheme, it, salt, hash) = (p.next()?, p.next()?, p.next()?, p.next()?);
        let iterations: u32 = it.parse().ok()?;
        let (salt, hash) = (unhex(salt)?, unhex(hash)?);
        (scheme == SCHEME && p.next().is_none() && iterations > 0 && !salt.is_empty() && hash.len() == 32)
            .then_some(Self { iterations, salt, hash })
    }
}

fn unhex(s: &str) -> Option<Vec<u8>> {
    if !s.len().is_multiple_of(2) {
        return None;
    }
    (0..s.len()).step_by(2).map(|i| u8::from_str_radix(s.get(i..i + 2)?, 16).ok()).collect()
}

fn hex(b: &[u8]) -> String {
    b.iter().map(|x| format!("{x:02x}")).collect()
}

fn hmac_sha256(key: &[u8], parts: &[&[u8]]) -> [u8; 32] {
    let mut k = [0u8; 64];
    if key.len() > 64 {
        k[..32].copy_from_slice(&Sha256::digest(key));
    } else {
        k[..key.len()].copy_from_slice(key);
    }
    let mut inner = Sha256::new();
    inner.update(k.map(|b| b ^ 0x36));
    for p in parts {
        inner.update(p);
    }
    let mut outer = Sha256::new();
    outer.update(k.map(|b| b ^ 0x5c));
    outer.update(inner.finalize());
    outer.finalize().into()
}

/// PBKDF2-HMAC-SHA256 with one 32-byte block (RFC 8018).
pub fn pbkdf2_sha256(password: &[u8], salt: &[u8], iterations: u32) -> [u8; 32] {
    let mut u = hmac_sha256(password, &[salt, &1u32.to_be_bytes()]);
    let mut out = u;
    for _ in 1..iterations {
        u = hmac_sha256(password, &[&u]);
        for (o, x) in out.iter_mut().zip(u) {
            *o ^= x;
        }
    }
    out
}

/// A new hash string of `password` with a random salt (from the OS).
pub fn hash_password(password: &str) -> Result<String, GatewayError> {
    let mut salt = [0u8; SALT_BYTES];
    use std::io::Read as _;
    std::fs::File::open("/dev/urandom")
        .and_then(|mut f| f.read_exact(&mut salt))
        .map_err(|e| GatewayError::Io { what: "cannot read /dev/urandom".into(), source: e })?;
    Ok(hash_with(password, &salt, ITERATIONS))
}

fn hash_with(password: &str, salt: &[u8], iterations: u32) -> String {
    format!(
        "{SCHEME}${iterations}${}${}",
        hex(salt),
        hex(&pbkdf2_sha256(password.as_bytes(), salt, iterations))
    )
}

/// Whether `password` matches the hash string `stored` (compared in constant time).
pub fn verify(password: &str, stored: &str) -> bool {
    let Some(h) = Hash::parse(stored) else { return false };
    let got = pbkdf2_sha256(password.as_bytes(), &h.salt, h.iterations);
    got.iter().zip(&h.hash).fold(0u8, |acc, (a, b)| acc | (a ^ b)) == 0
}

/// The user-token id of a user in the server's configuration.
pub fn token_id(name: &str) -> String {
    format!("user:{name}")
}

/// Checks anonymous, user-name and password identities against the users file.
pub struct Authenticator {
    pub users: Vec<User>,
}

#[async_trait::async_trait]
impl AuthManager for Authenticator {
    async fn authenticate_anonymous_token(&self, endpoint: &ServerEndpoint) -> Result<(), Error> {
        if endpoint.user_token_ids.contains(ANONYMOUS_USER_TOKEN_ID) {
            Ok(())
        } else {
            Err(Error::new(StatusCode::BadIdentityTokenRejected, "anonymous sessions are not allowed here"))
        }
    }

    async fn authenticate_username_identity_token(
        &self,
        endpoint: &ServerEndpoint,
        username: &str,
        password: &Password,
    ) -> Result<UserToken, Error> {
        let user = self
            .users
            .iter()
            .find(|u| u.name == username && endpoint.user_token_ids.contains(&token_id(&u.name)));
        match user {
            Some(u) if verify(password.get(), &u.password_hash) => Ok(UserToken(u.name.clone())),
            _ => Err(Error::new(StatusCode::BadUserAccessDenied, "wrong user name or password")),
        }
    }

    fn user_token_policies(&self, endpoint: &ServerEndpoint) -> Vec<UserTokenPolicy> {
        let mut out = Vec::new();
        if endpoint.user_token_ids.contains(ANONYMOUS_USER_TOKEN_ID) {
            out.push(UserTokenPolicy {
                policy_id: UAString::from("anonymous"),
                token_type: UserTokenType::Anonymous,
                issued_token_type: UAString::null(),
                issuer_endpoint_url: UAString::null(),
                security_policy_uri: UAString::null(),
            });
        }
        if endpoint.user_token_ids.iter().any(|id| id != ANONYMOUS_USER_TOKEN_ID) {
            out.push(UserTokenPolicy {
                policy_id: user_pass_security_policy_id(endpoint),
                token_type: UserTokenType::UserName,
                issued_token_type: UAString::null(),
                issuer_endpoint_url: UAString::null(),
                security_policy_uri: user_pass_security_policy_uri(endpoint),
            });
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pbkdf2_matches_the_rfc_7914_vector() {
        // RFC 7914 §11: PBKDF2-HMAC-SHA256("passwd", "salt", 1), first 32 bytes.
        let got = pbkdf2_sha256(b"passwd", b"salt", 1);
        assert_eq!(hex(&got), "55ac046e56e3089fec1691c22544b605f94185216dde0465e68b9d57c20dacbc");
    }

    #[test]
    fn a_hash_verifies_its_password_only() {
        let h = hash_with("s3cret", b"0123456789abcdef", 1000);
        assert!(verify("s3cret", &h));
        assert!(!verify("s3cre", &h));
        assert!(!verify("s3cret", "plain text"));
        let text = format!("[[user]]\nname = \"op\"\npassword_hash = \"{h}\"\n");
        assert_eq!(parse(&text).unwrap()[0].name, "op");
    }

    #[test]
    fn bad_users_files_say_what_is_wrong() {
        let e = |t: &str| parse(t).unwrap_err().to_string();
        assert!(e("").contains("no [[user]]"));
        assert!(e("[[user]]\nname = \"op\"\npassword_hash = \"x\"\n").contains("password_hash of op"));
        assert!(e("[[user]]\nname = \"op\"\npassword = \"x\"\n").starts_with("users file:"));
    }
}
