//! A guard between the TCP socket and tokio-modbus's framing: it passes on whole, well-formed
//! MBAP frames only, and ends the connection on garbage (a protocol id other than 0), a bad MBAP
//! length (0, 1 or over 254), a frame left half-sent for [`Limits::frame_timeout`] (slowloris)
//! and a client silent for [`Limits::idle_timeout`] (half-open). It also turns a Write Single
//! Coil with a value other than 0x0000/0xFF00 — which tokio-modbus's decoder would reject by
//! dropping the connection — into exception 03 (see [`BAD_COIL_FC`]).

use std::collections::VecDeque;
use std::io;
use std::pin::Pin;
use std::task::{Context, Poll, ready};
use std::time::Duration;
use tokio::io::{AsyncRead, AsyncWrite, ReadBuf};
use tokio::time::{Instant, Sleep};

/// The user-defined function code a bad Write Single Coil is passed on as; the service answers
/// it with exception 03, and the guard writes that answer back as function 0x85.
pub const BAD_COIL_FC: u8 = 0x65;
const MBAP_LEN: usize = 7;
/// Largest MBAP length field: unit id + a 253-byte PDU.
const MAX_LENGTH_FIELD: usize = 254;

/// Timeouts of a connection.
#[derive(Debug, Clone, Copy)]
pub struct Limits {
    pub idle_timeout: Duration,
    pub frame_timeout: Duration,
}

/// Why the guard ended a connection.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Drop {
    Garbage,
    BadLength,
    Slow,
    Idle,
}

pub struct Guard<S> {
    inner: S,
    limits: Limits,
    /// Bytes read, not yet a whole frame.
    pending: Vec<u8>,
    /// Whole frames ready for the decoder.
    ready: Vec<u8>,
    /// When the oldest byte of `pending` arrived.
    partial_since: Option<Instant>,
    last_frame: Instant,
    timer: Pin<Box<Sleep>>,
    /// Transaction ids of rewritten bad-coil requests, oldest first.
    rewritten: VecDeque<u16>,
    out: Vec<u8>,
    /// Where the next outgoing frame starts in `out`, and how many bytes were parsed.
    out_parsed: usize,
    on_drop: Box<dyn Fn(Drop) + Send + Sync>,
}

impl<S> Guard<S> {
    pub fn new(inner: S, limits: Limits, on_drop: impl Fn(Drop) + Send + Sync + 'static) -> Self {
        let now = Instant::now();
        Self {
            inner,
            limits,
            pending: Vec::with_capacity(512),
            ready: Vec::with_capacity(512),
            partial_since: None,
            last_frame: now,
            timer: Box::pin(tokio::time::sleep_until(now + limits.idle_timeout)),
            rewritten: VecDeque::new(),
            out: Vec::with_capacity(512),
            out_parsed: 0,
            on_drop: Box::new(on_drop),
        }
    }

    fn fail(&self, why: Drop) -> io::Error {
        (self.on_drop)(why);
        let kind = if matches!(why, Drop::Slow | Drop::Idle) {
            io::ErrorKind::TimedOut
        } else {
            io::ErrorKind::InvalidData
        };
        io::Error::new(kind, format!("{why:?}"))
    }

    /// Moves whole frames from `pending` to `ready`.
    fn split_frames(&mut self) -> Result<(), Drop> {
        let mut start = 0;
        while self.pending.len() - start >= MBAP_LEN {
            let f = &self.pending[start..];
            if f[2] != 0 || f[3] != 0 {
                return Err(Drop::Garbage);
            }
            let len = usize::from(u16::from_be_bytes([f[4], f[5]]));
            if !(2..=MAX_LENGTH_FIELD).contains(&len) {
                return Err(Drop::BadLength);
            }
            let total = MBAP_LEN - 1 + len;
            if f.len() < total {
                break;
            }
            let mut frame = f[..total].to_vec();
            if frame[7] == 0x05 && total == 12 {
                let value = u16::from_be_bytes([frame[10], frame[11]]);
                if value != 0 && value != 0xFF00 {
                    frame[7] = BAD_COIL_FC;
                    self.rewritten.push_back(u16::from_be_bytes([frame[0], frame[1]]));
                }
            }
            self.ready.extend(frame);
            self.last_frame = Instant::now();
            start += total;
        }
        self.pending.drain(..start);
        if self.pending.is_empty() {
            self.partial_since = None;
        } else if start > 0 || self.partial_since.is_none() {
            self.partial_since = Some(Instant::now());
        }
        Ok(())
    }

    fn deadline(&self) -> (Instant, Drop) {
        let idle = self.last_frame + self.limits.idle_timeout;
        match self.partial_since {
            Some(t) if t + self.limits.frame_timeout < idle => (t + self.limits.frame_timeout, Drop::Slow),
            _ => (idle, Drop::Idle),
        }
    }

    /// Rewrites the function code of answers to rewritten requests (0x80 | BAD_COIL_FC → 0x85).
    fn fix_outgoing(&mut self) {
        while self.out.len() - self.out_parsed > MBAP_LEN {
            let f = &mut self.out[self.out_parsed..];
            let total = MBAP_LEN - 1 + usize::from(u16::from_be_bytes([f[4], f[5]]));
            if f.len() < total {
                // The rest of this answer comes with a later write.
                break;
            }
            let txid = u16::from_be_bytes([f[0], f[1]]);
            if f[7] == 0x80 | BAD_COIL_FC && self.rewritten.front() == Some(&txid) {
                f[7] = 0x85;
                self.rewritten.pop_front();
            }
            self.out_parsed += total;
        }
    }
}

impl<S: AsyncWrite + Unpin> Guard<S> {
    fn poll_drain(&mut self, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        while !self.out.is_empty() {
            let n = ready!(Pin::new(&mut self.inner).poll_write(cx, &self.out))?;
            if n == 0 {
                return Poll::Ready(Err(io::ErrorKind::WriteZero.into()));
            }
            self.out.drain(..n);
            self.out_parsed = self.out_parsed.saturating_sub(n);
        }
        Poll::Ready(Ok(()))
    }
}

impl<S: AsyncRead + Unpin> AsyncRead for Guard<S> {
    fn poll_read(self: Pin<&mut Self>, cx: &mut Context<'_>, buf: &mut ReadBuf<'_>) -> Poll<io::Result<()>> {
        let me = self.get_mut();
        loop {
            if !me.ready.is_empty() {
                let n = me.ready.len().min(buf.remaining());
                buf.put_slice(&me.ready[..n]);
                me.ready.drain(..n);
                return Poll::Ready(Ok(()));
            }
            let mut scratch = [0u8; 512];
            let mut rb = ReadBuf::new(&mut scratch);
            match Pin::new(&mut me.inner).poll_read(cx, &mut rb) {
                Poll::Ready(Ok(())) if rb.filled().is_empty() => return Poll::Ready(Ok(())),
                Poll::Ready(Ok(())) => {
                    me.pending.extend_from_slice(rb.filled());
                    if let Err(why) = me.split_frames() {
                        return Poll::Ready(Err(me.fail(why)));
                    }
                }
                Poll::Ready(Err(e)) => return Poll::Ready(Err(e)),
                Poll::Pending => {
                    let (at, why) = me.deadline();
                    if me.timer.deadline() != at {
                        me.timer.as_mut().reset(at);
                    }
                    ready!(me.timer.as_mut().poll(cx));
                    return Poll::Ready(Err(me.fail(why)));
                }
            }
        }
    }
}

impl<S: AsyncWrite + Unpin> AsyncWrite for Guard<S> {
    fn poll_write(self: Pin<&mut Self>, cx: &mut Context<'_>, data: &[u8]) -> Poll<io::Result<usize>> {
        let me = self.get_mut();
        if me.out.len() > 64 * 1024 {
            ready!(me.poll_drain(cx))?;
        }
        me.out.extend_from_slice(data);
        me.fix_outgoing();
        Poll::Ready(Ok(data.len()))
    }

    fn poll_flush(self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        let me = self.get_mut();
        me.fix_outgoing();
        ready!(me.poll_drain(cx))?;
        Pin::new(&mut me.inner).poll_flush(cx)
    }

    fn poll_shutdown(self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        let me = self.get_mut();
        ready!(me.poll_drain(cx))?;
        Pin::new(&mut me.inner).poll_shutdown(cx)
    }
}
