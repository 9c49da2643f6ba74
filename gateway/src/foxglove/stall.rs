//! Dropping a client that stops reading. The foxglove server drops the oldest queued data of a
//! slow client, and drops the client once its control queue is full, but then waits on the
//! socket to say goodbye: a peer that never reads again would hold its connection forever. The
//! kernel ends that: with `TCP_USER_TIMEOUT` a connection whose peer has advertised a zero
//! window (it reads nothing) for that long is aborted, the server's read fails and it forgets
//! the client. The crate binds its own listener and offers no hook, so the listening socket is
//! found by its port among our descriptors; accepted sockets inherit the option from it.

use std::io;
use std::os::fd::RawFd;
use std::time::Duration;

/// Sets `TCP_USER_TIMEOUT = after` on this process's listening TCP socket on `port`.
pub fn drop_stalled_after(port: u16, after: Duration) -> io::Result<()> {
    let ms = libc::c_uint::try_from(after.as_millis())
        .map_err(|_| io::Error::new(io::ErrorKind::InvalidInput, "the timeout is too long"))?;
    for entry in std::fs::read_dir("/proc/self/fd")? {
        let Some(fd) = entry?.file_name().to_str().and_then(|s| s.parse::<RawFd>().ok()) else {
            continue;
        };
        if listens_on(fd, port) {
            return set(fd, libc::IPPROTO_TCP, libc::TCP_USER_TIMEOUT, ms);
        }
    }
    Err(io::Error::new(io::ErrorKind::NotFound, format!("no listening socket on port {port}")))
}

/// Whether `fd` is a listening IPv4 or IPv6 socket bound to `port`.
fn listens_on(fd: RawFd, port: u16) -> bool {
    let mut accepting: libc::c_int = 0;
    let mut len = size_of::<libc::c_int>() as libc::socklen_t;
    // SAFETY: a valid out-pointer and its length; a descriptor that is not a socket only fails.
    let r = unsafe {
        libc::getsockopt(fd, libc::SOL_SOCKET, libc::SO_ACCEPTCONN, (&raw mut accepting).cast(), &mut len)
    };
    if r != 0 || accepting != 1 {
        return false;
    }
    // SAFETY: sockaddr_storage is plain data, large enough for any address.
    let mut addr: libc::sockaddr_storage = unsafe { std::mem::zeroed() };
    let mut len = size_of::<libc::sockaddr_storage>() as libc::socklen_t;
    // SAFETY: a valid out-pointer and its length.
    if unsafe { libc::getsockname(fd, (&raw mut addr).cast(), &mut len) } != 0 {
        return false;
    }
    let bound = match libc::c_int::from(addr.ss_family) {
        // SAFETY: the family says which address this is.
        libc::AF_INET => unsafe { (*(&raw const addr).cast::<libc::sockaddr_in>()).sin_port },
        libc::AF_INET6 => unsafe { (*(&raw const addr).cast::<libc::sockaddr_in6>()).sin6_port },
        _ => return false,
    };
    u16::from_be(bound) == port
}

fn set(fd: RawFd, level: libc::c_int, name: libc::c_int, value: libc::c_uint) -> io::Result<()> {
    // SAFETY: a valid pointer to the value and its length.
    let r = unsafe {
        libc::setsockopt(
            fd,
            level,
            name,
            (&raw const value).cast(),
            size_of::<libc::c_uint>() as libc::socklen_t,
        )
    };
    if r == 0 { Ok(()) } else { Err(io::Error::last_os_error()) }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::os::fd::AsRawFd;

    #[test]
    fn the_timeout_lands_on_our_listener_and_accepted_sockets_inherit_it() {
        let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        let port = listener.local_addr().unwrap().port();
        drop_stalled_after(port, Duration::from_millis(1234)).unwrap();
        let client = std::net::TcpStream::connect(("127.0.0.1", port)).unwrap();
        let (accepted, _) = listener.accept().unwrap();
        let get = |fd: RawFd| {
            let mut v: libc::c_uint = 0;
            let mut len = size_of::<libc::c_uint>() as libc::socklen_t;
            // SAFETY: a valid out-pointer and its length.
            let r = unsafe {
                libc::getsockopt(fd, libc::IPPROTO_TCP, libc::TCP_USER_TIMEOUT, (&raw mut v).cast(), &mut len)
            };
            assert_eq!(r, 0);
            v
        };
        assert_eq!(get(listener.as_raw_fd()), 1234);
        assert_eq!(get(accepted.as_raw_fd()), 1234);
        assert_eq!(get(client.as_raw_fd()), 0);
        drop(client);
    }

    #[test]
    fn a_port_nobody_listens_on_is_an_error() {
        let port = {
            let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
            l.local_addr().unwrap().port()
        };
        let e = drop_stalled_after(port, Duration::from_secs(1)).unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::NotFound);
    }
}
