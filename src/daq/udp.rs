//! The UDP backend: a DAQ endpoint speaking [`super::protocol`] at HOST:PORT.

use std::io::ErrorKind;
use std::net::{SocketAddr, ToSocketAddrs, UdpSocket};
use std::time::{Duration, Instant};

use super::backend::{Backend, Command, Received, Sample, WaitFor};
use super::protocol::{cmd, period_to_us, Frame, Kind, FRAME_LEN};
use super::DaqError;

/// How long `start` keeps probing an endpoint that does not answer.
pub const PROBE_TIMEOUT: Duration = Duration::from_secs(2);
/// Interval between repeated probes.
const PROBE_INTERVAL: Duration = Duration::from_millis(100);

pub struct UdpBackend {
    sock: UdpSocket,
    peer: SocketAddr,
    period_us: u32,
    buf: [u8; 2048],
}

impl UdpBackend {
    /// Connect to `target` ("HOST:PORT"). The local socket binds the unspecified address of the
    /// target's family on an ephemeral port and only accepts datagrams from the target.
    pub fn connect(target: &str) -> Result<Self, DaqError> {
        let peer = target
            .to_socket_addrs()
            .map_err(|e| DaqError::Input(format!("udp backend: cannot resolve `{target}`: {e}")))?
            .next()
            .ok_or_else(|| DaqError::Input(format!("udp backend: `{target}` resolves to no address")))?;
        let local: SocketAddr = if peer.is_ipv4() { "0.0.0.0:0" } else { "[::]:0" }.parse().expect("literal");
        let local = if peer.ip().is_loopback() { SocketAddr::new(peer.ip(), 0) } else { local };
        let sock = UdpSocket::bind(local).map_err(|e| DaqError::Backend(format!("cannot bind a UDP socket: {e}")))?;
        sock.connect(peer).map_err(|e| DaqError::Backend(format!("cannot connect UDP socket to {peer}: {e}")))?;
        Ok(UdpBackend { sock, peer, period_us: 0, buf: [0; 2048] })
    }

    pub fn peer(&self) -> SocketAddr {
        self.peer
    }

    fn send_frame(&self, f: &Frame) -> Result<(), DaqError> {
        match self.sock.send(&f.encode()) {
            Ok(n) if n == FRAME_LEN => Ok(()),
            Ok(n) => Err(DaqError::Backend(format!("short UDP send to {}: {n} of {FRAME_LEN} bytes", self.peer))),
            // An ICMP "port unreachable" from an earlier datagram surfaces here: the endpoint is gone,
            // which the watchdog sees as missing samples; the send itself is not the failure.
            Err(e) if e.kind() == ErrorKind::ConnectionRefused => Ok(()),
            Err(e) => Err(DaqError::Backend(format!("UDP send to {}: {e}", self.peer))),
        }
    }

    /// One datagram, or None when nothing is there within the socket's current timeout.
    fn recv_one(&mut self) -> Result<Option<Received>, DaqError> {
        match self.sock.recv(&mut self.buf) {
            Ok(n) => Ok(Some(decode_sample(&self.buf[..n]))),
            Err(e)
                if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut | ErrorKind::ConnectionRefused) =>
            {
                Ok(None)
            }
            Err(e) if e.kind() == ErrorKind::Interrupted => Ok(None),
            Err(e) => Err(DaqError::Backend(format!("UDP receive from {}: {e}", self.peer))),
        }
    }

    fn set_wait(&self, timeout: Option<Duration>) -> Result<(), DaqError> {
        let r = match timeout {
            None => self.sock.set_nonblocking(true),
            Some(d) => self
                .sock
                .set_nonblocking(false)
                .and_then(|_| self.sock.set_read_timeout(Some(d.max(Duration::from_micros(1))))),
        };
        r.map_err(|e| DaqError::Backend(format!("UDP socket setup: {e}")))
    }

    /// One datagram if one arrives within `d`, else None; the socket is non-blocking (`set_wait(None)`
    /// by the caller, once). On Linux the wait is ppoll(2), a
    /// high-resolution timer: a socket read timeout is rounded up to the kernel's tick (10–12 ms
    /// measured for a 5 ms wait), which made every tick without a fresh sample miss its deadline.
    #[cfg(target_os = "linux")]
    fn recv_within(&mut self, d: Duration) -> Result<Option<Received>, DaqError> {
        use std::os::fd::AsRawFd;
        let mut pfd = libc::pollfd { fd: self.sock.as_raw_fd(), events: libc::POLLIN, revents: 0 };
        let ts = libc::timespec {
            tv_sec: d.as_secs().min(i32::MAX as u64) as libc::time_t,
            tv_nsec: d.subsec_nanos() as libc::c_long,
        };
        // SAFETY: one valid pollfd that lives across the call, a valid timespec, no signal mask.
        let ready = unsafe { libc::ppoll(&mut pfd, 1, &ts, std::ptr::null()) };
        if ready < 0 {
            let e = std::io::Error::last_os_error();
            if e.kind() == ErrorKind::Interrupted {
                return Ok(None);
            }
            return Err(DaqError::Backend(format!("UDP wait for {}: {e}", self.peer)));
        }
        if ready == 0 {
            return Ok(None);
        }
        self.recv_one()
    }

    /// One datagram if one arrives within `d`, else None (the socket's read timeout elsewhere).
    #[cfg(not(target_os = "linux"))]
    fn recv_within(&mut self, d: Duration) -> Result<Option<Received>, DaqError> {
        self.set_wait(Some(d))?;
        self.recv_one()
    }
}

fn decode_sample(b: &[u8]) -> Received {
    let f = Frame::decode(b)?;
    if f.kind != Kind::Sample {
        return Err(super::protocol::FrameError::Kind(f.kind as u8));
    }
    Ok(Sample { seq: f.seq, ack: f.ack, status: f.status, y: f.value, period_us: f.period_us })
}

impl Backend for UdpBackend {
    fn describe(&self) -> String {
        format!("udp {}", self.peer)
    }

    fn start(&mut self, ts: f64) -> Result<Sample, DaqError> {
        self.period_us = period_to_us(ts);
        let probe = Frame::command(0, 0, cmd::PROBE, self.period_us, 0.0);
        let t0 = Instant::now();
        let mut malformed = None;
        self.set_wait(None)?;
        while t0.elapsed() < PROBE_TIMEOUT {
            self.send_frame(&probe)?;
            let until = Instant::now() + PROBE_INTERVAL;
            loop {
                let left = until.saturating_duration_since(Instant::now());
                if left.is_zero() {
                    break;
                }
                match self.recv_within(left)? {
                    Some(Ok(s)) => return Ok(s),
                    Some(Err(e)) => malformed = Some(e),
                    None => {}
                }
            }
        }
        let why = match malformed {
            Some(e) => format!("it answered with malformed frames ({e})"),
            None => "no answer".to_string(),
        };
        Err(DaqError::Backend(format!(
            "DAQ endpoint {} did not answer the probe within {} s: {why}",
            self.peer,
            PROBE_TIMEOUT.as_secs_f64()
        )))
    }

    fn send(&mut self, c: &Command) -> Result<(), DaqError> {
        self.send_frame(&Frame::command(c.seq, c.ack, c.status, self.period_us, c.u))
    }

    fn receive(&mut self, wait: Option<WaitFor>, out: &mut Vec<Received>) -> Result<(), DaqError> {
        let ok = |r: &Received| matches!((r, wait), (Ok(s), Some(w)) if w.satisfied_by(s));
        // Take what is there.
        self.set_wait(None)?;
        let mut got = false;
        while let Some(r) = self.recv_one()? {
            got |= ok(&r);
            out.push(r);
        }
        // Then wait for the sample this tick needs, if asked.
        if let Some(w) = wait {
            while !got {
                let left = w.until.saturating_duration_since(Instant::now());
                if left.is_zero() {
                    break;
                }
                if let Some(r) = self.recv_within(left)? {
                    got = ok(&r);
                    out.push(r);
                }
            }
        }
        Ok(())
    }
}
