//! The EPA DAQ wire protocol: how the DAQ host talks to a DAQ endpoint (the virtual rig's
//! `epa rig-server`, or a small box with an ADC and a DAC in front of the real valve and sensor).
//!
//! One UDP datagram carries exactly one frame of [`FRAME_LEN`] = 32 bytes, little-endian:
//!
//! | offset | size | type  | field     | meaning |
//! |-------:|-----:|-------|-----------|---------|
//! | 0      | 4    | bytes | magic     | `"EPAD"` = `45 50 41 44` |
//! | 4      | 1    | u8    | version   | [`VERSION`] = 1 |
//! | 5      | 1    | u8    | kind      | 1 = command (host → rig), 2 = sample (rig → host) |
//! | 6      | 2    | u16   | length    | frame length in bytes, 32 |
//! | 8      | 4    | u32   | seq       | command: the host's command number (0 = probe, then 1, 2, … one per tick); sample: the rig's sample counter (1, 2, … +1 per sample frame sent) |
//! | 12     | 4    | u32   | ack       | sample: `seq` of the newest command applied before the sample was taken (0 = none yet); command: `seq` of the newest sample the host had (diagnostic) |
//! | 16     | 4    | u32   | status    | bit field, see [`cmd`] and [`smp`]; undefined bits are sent as 0 and ignored |
//! | 20     | 4    | u32   | period_us | command: the host's sample period in µs; sample: the rig's period in µs (0 = unknown) |
//! | 24     | 8    | f64   | value     | command: valve command `u` in V (0 = spool null, closed centre); sample: piston position `y` in m |
//!
//! Timing (DESIGN.md §4, Gauss-Seidel): the host runs ticks k = 0, 1, … at t_k = k·Ts. Before tick 0
//! it sends a probe (seq 0, [`cmd::PROBE`]); the rig answers with the position at t_0 and does not
//! apply anything. At tick k the host uses y(t_k), computes u(t_k) and sends it as command seq k + 1.
//! - **lockstep** (default): the rig answers every command with one sample: the position one period
//!   after applying the command, y(t_{k+1}) (the virtual rig advances its model by Ts; a hardware
//!   endpoint samples its ADC one period after writing the DAC). The host takes the sample with
//!   `ack = k` as y(t_k); one without it at tick k is *stale*.
//! - **streaming** ([`smp::STREAMING`] set): the rig samples on its own clock, one sample frame per
//!   period, `ack` = the newest command it had; the host takes the newest sample.
//!
//! **Order (both modes).** UDP may reorder or repeat datagrams. An endpoint applies a command only
//! when its `seq` is newer than that of every command it applied since the last probe; a final null
//! it always applies. Otherwise an enabling command delayed past the final null would open the
//! valve again. (`seq` wraps after 2³² commands, 497 days at 100 Hz: a session is shorter.)
//!
//! **Command timeout (both modes).** An endpoint in front of a real valve must put it at null by
//! itself when no command came for a few periods (the virtual rig streaming: 2). The host sends a
//! final null ([`cmd::FINAL`]) on every exit it can see, including its own panics, but it cannot
//! send one when it is killed (SIGKILL, the out-of-memory killer), crashes inside an FMU, or loses
//! the cable. (The virtual rig in lockstep has nothing to hold: its model only moves when a command
//! comes.)
//!
//! A receiver rejects a datagram whose length, magic, version, kind or length field is wrong (a
//! [`FrameError`]); it never guesses. A NaN or infinite value is a well-formed frame: the host's
//! watchdog, not the decoder, treats it as a sensor fault.

/// Frame size in bytes (also the UDP payload size).
pub const FRAME_LEN: usize = 32;
/// The magic bytes at offset 0.
pub const MAGIC: [u8; 4] = *b"EPAD";
/// The protocol version this code speaks.
pub const VERSION: u8 = 1;

/// Status bits of a command frame (host → rig).
pub mod cmd {
    /// The valve is enabled. Cleared: the host is in a fault state; the rig must hold u = 0 V.
    pub const ENABLE: u32 = 1 << 0;
    /// Apply nothing; answer with a sample of the current position (the handshake before tick 0).
    pub const PROBE: u32 = 1 << 1;
    /// The host is leaving (end of run, fault stop, Ctrl-C); the value is 0 V. Hold null.
    pub const FINAL: u32 = 1 << 2;
}

/// Status bits of a sample frame (rig → host).
pub mod smp {
    /// The position sensor reports a fault (cable break, out of its range): the value is not a position.
    pub const SENSOR_FAULT: u32 = 1 << 0;
    /// The rig itself is in a fault state (valve amplifier, supply pressure, emergency stop).
    pub const RIG_FAULT: u32 = 1 << 1;
    /// The piston is at a mechanical end stop (information only).
    pub const END_STOP: u32 = 1 << 2;
    /// The rig samples on its own clock (streaming mode) instead of answering each command.
    pub const STREAMING: u32 = 1 << 3;
    /// The last command was refused (non-finite value, period mismatch, …); the rig holds null.
    pub const COMMAND_REJECTED: u32 = 1 << 4;
    /// Bits that make the host's watchdog stop the valve.
    pub const FAULTS: u32 = SENSOR_FAULT | RIG_FAULT | COMMAND_REJECTED;
}

/// What a frame carries.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// Host → rig: a valve command in V.
    Command = 1,
    /// Rig → host: a position sample in m.
    Sample = 2,
}

/// One decoded frame (see the module docs for the meaning of each field).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    pub kind: Kind,
    pub seq: u32,
    pub ack: u32,
    pub status: u32,
    pub period_us: u32,
    pub value: f64,
}

/// Why a datagram is not a frame.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum FrameError {
    #[error("datagram of {0} bytes, a frame has {FRAME_LEN}")]
    Size(usize),
    #[error("bad magic {0:02x?}, expected \"EPAD\"")]
    Magic([u8; 4]),
    #[error("protocol version {0}, this host speaks {VERSION}")]
    Version(u8),
    #[error("unknown frame kind {0} (1 = command, 2 = sample)")]
    Kind(u8),
    #[error("length field says {0} bytes, a frame has {FRAME_LEN}")]
    Length(u16),
}

impl Frame {
    pub fn command(seq: u32, ack: u32, status: u32, period_us: u32, u: f64) -> Self {
        Frame { kind: Kind::Command, seq, ack, status, period_us, value: u }
    }

    pub fn sample(seq: u32, ack: u32, status: u32, period_us: u32, y: f64) -> Self {
        Frame { kind: Kind::Sample, seq, ack, status, period_us, value: y }
    }

    pub fn encode(&self) -> [u8; FRAME_LEN] {
        let mut b = [0u8; FRAME_LEN];
        b[0..4].copy_from_slice(&MAGIC);
        b[4] = VERSION;
        b[5] = self.kind as u8;
        b[6..8].copy_from_slice(&(FRAME_LEN as u16).to_le_bytes());
        b[8..12].copy_from_slice(&self.seq.to_le_bytes());
        b[12..16].copy_from_slice(&self.ack.to_le_bytes());
        b[16..20].copy_from_slice(&self.status.to_le_bytes());
        b[20..24].copy_from_slice(&self.period_us.to_le_bytes());
        b[24..32].copy_from_slice(&self.value.to_le_bytes());
        b
    }

    /// Decode one datagram; any malformation is an error (checked in layout order).
    pub fn decode(b: &[u8]) -> Result<Self, FrameError> {
        if b.len() != FRAME_LEN {
            return Err(FrameError::Size(b.len()));
        }
        let magic: [u8; 4] = b[0..4].try_into().expect("4 bytes");
        if magic != MAGIC {
            return Err(FrameError::Magic(magic));
        }
        if b[4] != VERSION {
            return Err(FrameError::Version(b[4]));
        }
        let kind = match b[5] {
            1 => Kind::Command,
            2 => Kind::Sample,
            k => return Err(FrameError::Kind(k)),
        };
        let length = u16::from_le_bytes([b[6], b[7]]);
        if length as usize != FRAME_LEN {
            return Err(FrameError::Length(length));
        }
        let u32_at = |o: usize| u32::from_le_bytes(b[o..o + 4].try_into().expect("4 bytes"));
        Ok(Frame {
            kind,
            seq: u32_at(8),
            ack: u32_at(12),
            status: u32_at(16),
            period_us: u32_at(20),
            value: f64::from_le_bytes(b[24..32].try_into().expect("8 bytes")),
        })
    }
}

/// A period in s as the protocol's µs field (saturating; 0 for nonsense).
pub fn period_to_us(ts: f64) -> u32 {
    if ts.is_finite() && ts > 0.0 {
        (ts * 1e6).round().min(u32::MAX as f64) as u32
    } else {
        0
    }
}
