//! The DAQ endpoint on the virtual rig (`epa rig-server`): speaks [`super::protocol`] over UDP with
//! a plant in process, and can misbehave on purpose ([`Injection`]) so the host's watchdog can be
//! tested on loopback.
//!
//! Lockstep (default): each command is applied for one period (the plant advances by Ts) and
//! answered with one sample. Streaming: the rig runs on its own clock and sends one sample per
//! period to the host that probed it, applying the newest command; with no command for two periods
//! it holds null on its own (what a hardware endpoint must do too when the host dies).

use std::collections::VecDeque;
use std::fs::File;
use std::io::{BufWriter, ErrorKind, Write};
use std::net::{SocketAddr, UdpSocket};
use std::path::PathBuf;
use std::str::FromStr;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use super::protocol::{cmd, period_to_us, smp, Frame, Kind, FRAME_LEN};
use super::DaqError;
use crate::model::Plant;

/// A deliberate misbehaviour, counted in sample frames (`n` = the sample's sequence number; the
/// probe's answer is 1 and in lockstep the answer to command s is s + 1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Injection {
    /// Send no sample after the n-th (commands are still received, applied and logged).
    Stop { after: u32 },
    /// Sample n carries NaN.
    Nan { at: u32 },
    /// Sample n carries a position 0.1 m beyond the stroke.
    OutOfRange { at: u32 },
    /// Sample n is sent twice.
    Duplicate { at: u32 },
    /// Sample n is held back and sent after sample n + 1.
    Reorder { at: u32 },
    /// Samples from n on are sent `ms` milliseconds late.
    Late { from: u32, ms: f64 },
    /// From sample n on the position is frozen at its value then (stuck sensor).
    Stuck { from: u32 },
}

impl FromStr for Injection {
    type Err = DaqError;
    /// `stop@N`, `nan@N`, `range@N`, `dup@N`, `reorder@N`, `late@N:MS`, `stuck@N`.
    fn from_str(s: &str) -> Result<Self, DaqError> {
        let bad = |why: &str| {
            DaqError::Input(format!(
                "fault `{s}`: {why} (expected stop@N, nan@N, range@N, dup@N, reorder@N, late@N:MS or stuck@N)"
            ))
        };
        let (kind, arg) = s.split_once('@').ok_or_else(|| bad("no `@`"))?;
        let num = |t: &str| t.trim().parse::<u32>().map_err(|_| bad("N must be a sample number"));
        Ok(match kind.trim() {
            "stop" => Injection::Stop { after: num(arg)? },
            "nan" => Injection::Nan { at: num(arg)? },
            "range" => Injection::OutOfRange { at: num(arg)? },
            "dup" => Injection::Duplicate { at: num(arg)? },
            "reorder" => Injection::Reorder { at: num(arg)? },
            "stuck" => Injection::Stuck { from: num(arg)? },
            "late" => {
                let (n, ms) = arg.split_once(':').ok_or_else(|| bad("late needs N:MS"))?;
                let ms: f64 = ms.trim().parse().map_err(|_| bad("MS must be a number of milliseconds"))?;
                if !(ms.is_finite() && ms >= 0.0) {
                    return Err(bad("MS must be >= 0"));
                }
                Injection::Late { from: num(n)?, ms }
            }
            _ => return Err(bad("unknown kind")),
        })
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ServerMode {
    Lockstep,
    Streaming,
}

#[derive(Clone, Debug)]
pub struct ServerConfig {
    pub listen: SocketAddr,
    pub mode: ServerMode,
    pub injections: Vec<Injection>,
    /// Exit after the host's final command.
    pub once: bool,
    /// Exit after this long without a datagram.
    pub idle_exit: Option<Duration>,
    /// The valve's command range ±u_max in V (commands beyond are clipped, as an amplifier does).
    pub u_max: f64,
    /// The stroke in m (for the end-stop bit and the out-of-range injection).
    pub stroke: (f64, f64),
    /// CSV of every command received: `recv_s,seq,status,u`.
    pub command_log: Option<PathBuf>,
}

impl ServerConfig {
    pub fn new(listen: SocketAddr) -> Self {
        ServerConfig {
            listen,
            mode: ServerMode::Lockstep,
            injections: Vec::new(),
            once: false,
            idle_exit: None,
            u_max: 5.0,
            stroke: (0.0, 0.5),
            command_log: None,
        }
    }
}

/// Counts at the end of a session.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ServerReport {
    pub commands: u64,
    pub samples_sent: u64,
    pub rejected: u64,
    pub malformed: u64,
    /// Commands not newer than one already applied (a reordered or repeated datagram): ignored.
    pub out_of_order: u64,
}

pub struct RigServer {
    sock: UdpSocket,
    cfg: ServerConfig,
    plant: Box<dyn Plant + Send>,
    period_us: u32,
    // session
    peer: Option<SocketAddr>,
    seq: u32,
    last_cmd: u32,
    /// Newest command seq applied in this session (a probe starts one at 0).
    applied_seq: u32,
    u: f64,
    last_cmd_at: Instant,
    stuck_y: Option<f64>,
    held: Option<[u8; FRAME_LEN]>,
    pending: VecDeque<(Instant, [u8; FRAME_LEN])>,
    log: Option<BufWriter<File>>,
    t0: Instant,
    report: ServerReport,
}

impl RigServer {
    /// Bind the socket. Refuses a non-loopback address unless `allow_remote`.
    pub fn bind(cfg: ServerConfig, plant: Box<dyn Plant + Send>, allow_remote: bool) -> Result<Self, DaqError> {
        if !cfg.listen.ip().is_loopback() && !allow_remote {
            return Err(DaqError::Input(format!(
                "refusing to listen on {}: the virtual rig serves loopback only unless --allow-remote",
                cfg.listen
            )));
        }
        let sock = UdpSocket::bind(cfg.listen)
            .map_err(|e| DaqError::Backend(format!("cannot listen on {}: {e}", cfg.listen)))?;
        let log = match &cfg.command_log {
            None => None,
            Some(p) => {
                let f = File::create(p).map_err(|e| DaqError::Io(format!("{}: cannot create: {e}", p.display())))?;
                let mut w = BufWriter::new(f);
                writeln!(w, "recv_s,seq,status,u").map_err(|e| DaqError::Io(e.to_string()))?;
                Some(w)
            }
        };
        let period_us = period_to_us(plant.ts());
        let now = Instant::now();
        Ok(RigServer {
            sock,
            cfg,
            plant,
            period_us,
            peer: None,
            seq: 0,
            last_cmd: 0,
            applied_seq: 0,
            u: 0.0,
            last_cmd_at: now,
            stuck_y: None,
            held: None,
            pending: VecDeque::new(),
            log,
            t0: now,
            report: ServerReport::default(),
        })
    }

    pub fn local_addr(&self) -> SocketAddr {
        self.sock.local_addr().expect("bound socket has an address")
    }

    /// Serve until `stop`, the final command (with `once`) or the idle timeout.
    pub fn run(mut self, stop: &AtomicBool, log: &mut dyn FnMut(&str)) -> Result<ServerReport, DaqError> {
        let ts = Duration::from_secs_f64(self.plant.ts());
        let mut next_tick = Instant::now() + ts;
        let mut last_rx = Instant::now();
        let mut buf = [0u8; 2048];
        let mut warned_malformed = false;
        while !stop.load(Ordering::SeqCst) {
            let now = Instant::now();
            self.flush_pending(now)?;
            if let Some(idle) = self.cfg.idle_exit {
                if now.duration_since(last_rx) > idle {
                    log(&format!("no datagram for {:.1} s: exiting", idle.as_secs_f64()));
                    break;
                }
            }
            if self.cfg.mode == ServerMode::Streaming && self.peer.is_some() && now >= next_tick {
                // The rig's own clock; null when the host went quiet for two periods.
                if now.duration_since(self.last_cmd_at) > 2 * ts {
                    self.u = 0.0;
                }
                self.plant.step(self.u);
                self.emit(0)?;
                next_tick += ts;
                if next_tick < now {
                    next_tick = now + ts; // fell far behind: do not burst
                }
                continue;
            }
            let mut wake = now + Duration::from_millis(20);
            if self.cfg.mode == ServerMode::Streaming && self.peer.is_some() {
                wake = wake.min(next_tick);
            }
            if let Some((at, _)) = self.pending.front() {
                wake = wake.min(*at);
            }
            let timeout = wake.saturating_duration_since(now).max(Duration::from_micros(50));
            self.sock.set_read_timeout(Some(timeout)).map_err(|e| DaqError::Backend(e.to_string()))?;
            let (n, from) = match self.sock.recv_from(&mut buf) {
                Ok(x) => x,
                Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut | ErrorKind::Interrupted) => {
                    continue
                }
                Err(e) if e.kind() == ErrorKind::ConnectionRefused => continue,
                Err(e) => return Err(DaqError::Backend(format!("receive: {e}"))),
            };
            last_rx = Instant::now();
            let f = match Frame::decode(&buf[..n]) {
                Ok(f) if f.kind == Kind::Command => f,
                Ok(_) => continue,
                Err(e) => {
                    self.report.malformed += 1;
                    if !warned_malformed {
                        log(&format!("ignoring a malformed datagram from {from}: {e}"));
                        warned_malformed = true;
                    }
                    continue;
                }
            };
            if self.on_command(f, from, log)? {
                break;
            }
            if self.cfg.mode == ServerMode::Streaming && f.status & cmd::PROBE != 0 {
                next_tick = Instant::now() + ts;
            }
        }
        if let Some(w) = self.log.as_mut() {
            w.flush().map_err(|e| DaqError::Io(e.to_string()))?;
        }
        Ok(self.report)
    }

    /// Handle one command; true = the session is over and the server should exit.
    fn on_command(&mut self, f: Frame, from: SocketAddr, log: &mut dyn FnMut(&str)) -> Result<bool, DaqError> {
        self.report.commands += 1;
        let t = self.t0.elapsed().as_secs_f64();
        if let Some(w) = self.log.as_mut() {
            writeln!(w, "{t},{},{},{}", f.seq, f.status, f.value).map_err(|e| DaqError::Io(e.to_string()))?;
            if self.report.commands.is_multiple_of(10) {
                w.flush().map_err(|e| DaqError::Io(e.to_string()))?;
            }
        }
        self.peer = Some(from);
        // UDP may reorder or repeat datagrams: a command not newer than one already applied is
        // ignored (an enabling command arriving after the final null would open the valve again).
        // A probe starts a session; a final null is always safe to apply.
        let (probe, fin) = (f.status & cmd::PROBE != 0, f.status & cmd::FINAL != 0);
        if probe {
            self.applied_seq = 0;
        } else if f.seq <= self.applied_seq && !fin {
            if self.report.out_of_order == 0 {
                log(&format!(
                    "ignoring command {} from {from}: not newer than command {} already applied (a reordered or \
                     repeated datagram)",
                    f.seq, self.applied_seq
                ));
            }
            self.report.out_of_order += 1;
            return Ok(false);
        } else {
            self.applied_seq = self.applied_seq.max(f.seq);
        }
        self.last_cmd = f.seq;
        self.last_cmd_at = Instant::now();
        let mut rejected = 0;
        if f.period_us != 0 && f.period_us != self.period_us {
            rejected = smp::COMMAND_REJECTED;
            if self.report.rejected == 0 {
                log(&format!(
                    "rejecting commands from {from}: host period {} µs, the rig runs at {} µs",
                    f.period_us, self.period_us
                ));
            }
        }
        let u = if f.status & cmd::ENABLE != 0 && f.value.is_finite() {
            f.value.clamp(-self.cfg.u_max, self.cfg.u_max)
        } else {
            if f.status & cmd::ENABLE != 0 && rejected == 0 {
                rejected = smp::COMMAND_REJECTED; // an enabled command with a non-finite value
            }
            0.0
        };
        if rejected != 0 {
            self.report.rejected += 1;
        }
        if f.status & cmd::FINAL != 0 {
            self.u = 0.0;
            self.pending.clear();
            return Ok(self.cfg.once);
        }
        if f.status & cmd::PROBE != 0 {
            self.emit(rejected)?;
            return Ok(false);
        }
        self.u = if rejected != 0 { 0.0 } else { u };
        if self.cfg.mode == ServerMode::Lockstep {
            self.plant.step(self.u);
            self.emit(rejected)?;
        }
        Ok(false)
    }

    /// Build the next sample (with the injections) and send or queue it.
    fn emit(&mut self, extra_status: u32) -> Result<(), DaqError> {
        if self.peer.is_none() {
            return Ok(());
        }
        self.seq = self.seq.wrapping_add(1);
        let n = self.seq;
        let mut y = self.plant.output();
        let (lo, hi) = self.cfg.stroke;
        let mut status = extra_status;
        if self.cfg.mode == ServerMode::Streaming {
            status |= smp::STREAMING;
        }
        if y <= lo || y >= hi {
            status |= smp::END_STOP;
        }
        let (mut delay, mut dup, mut hold) = (0.0, false, false);
        for inj in &self.cfg.injections {
            match *inj {
                Injection::Stop { after } if n > after => return Ok(()),
                Injection::Nan { at } if n == at => y = f64::NAN,
                Injection::OutOfRange { at } if n == at => y = hi + 0.1,
                Injection::Duplicate { at } if n == at => dup = true,
                Injection::Reorder { at } if n == at => hold = true,
                Injection::Late { from, ms } if n >= from => delay = ms,
                Injection::Stuck { from } if n >= from => y = *self.stuck_y.get_or_insert(y),
                _ => {}
            }
        }
        let bytes = Frame::sample(n, self.last_cmd, status, self.period_us, y).encode();
        let at = Instant::now() + Duration::from_secs_f64(delay / 1e3);
        if hold {
            self.held = Some(bytes);
            return Ok(());
        }
        self.pending.push_back((at, bytes));
        if dup {
            self.pending.push_back((at, bytes));
        }
        if let Some(h) = self.held.take() {
            self.pending.push_back((at, h));
        }
        self.flush_pending(Instant::now())
    }

    fn flush_pending(&mut self, now: Instant) -> Result<(), DaqError> {
        let Some(peer) = self.peer else { return Ok(()) };
        while let Some((at, _)) = self.pending.front() {
            if *at > now {
                break;
            }
            let (_, bytes) = self.pending.pop_front().expect("front exists");
            match self.sock.send_to(&bytes, peer) {
                Ok(_) => self.report.samples_sent += 1,
                Err(e) if e.kind() == ErrorKind::ConnectionRefused => {}
                Err(e) => return Err(DaqError::Backend(format!("send to {peer}: {e}"))),
            }
        }
        Ok(())
    }
}
