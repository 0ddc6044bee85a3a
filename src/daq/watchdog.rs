//! Safety: the watchdog that decides when the valve must go to null, and the command limiter.
//!
//! The host asks the watchdog at every tick, before the controller runs; a [`Fault`] makes the
//! host send u = 0 V (spool null, closed centre: the piston stops, the chambers hold their air) in
//! that same tick, i.e. within one period of the evidence.

use std::fmt;

use super::backend::{status_fault, Sample};
use super::protocol::smp;

/// What the watchdog checks against. Defaults: the paper's 500 mm cylinder. Written into the
/// run's timing file (an infinite slew limit, i.e. none, as null).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct SafetyConfig {
    /// Valid position range in m (the stroke).
    pub stroke: (f64, f64),
    /// Tolerance beyond the stroke before a position counts as impossible, in m.
    pub stroke_margin: f64,
    /// A fault when the newest fresh sample is this many periods old (2: one missed sample is held).
    pub max_stale_periods: u32,
    /// Stuck sensor: identical position (within `stuck_tol`) for this long, in s (0 = off) …
    pub stuck_time: f64,
    /// … while the command is at least this large in magnitude, in V (the valve is surely open) …
    pub stuck_u: f64,
    /// … where identical means |Δy| ≤ this, in m.
    pub stuck_tol: f64,
    /// Command limit ±u_max in V.
    pub u_max: f64,
    /// Slew limit in V/s (infinite = off). Going to null on a fault is never slew limited.
    pub slew: f64,
}

impl Default for SafetyConfig {
    fn default() -> Self {
        SafetyConfig {
            stroke: (0.0, 0.5),
            stroke_margin: 0.005,
            max_stale_periods: 2,
            stuck_time: 0.5,
            stuck_u: 2.5,
            stuck_tol: 1e-9,
            u_max: 5.0,
            slew: f64::INFINITY,
        }
    }
}

/// The largest stale-sample limit allowed at period `ts`: the fault at most 1 s after the last
/// fresh sample (every held tick runs the controller on an old position; a second of that is
/// no control), but never below the default 2, so that a slow period keeps the default.
pub fn most_stale_periods(ts: f64) -> u32 {
    (1.0 / ts + 1e-9).floor().clamp(2.0, f64::from(u32::MAX)) as u32
}

impl SafetyConfig {
    /// Every limit a number the checks can compare with: a NaN would switch its check off
    /// silently (every comparison with it is false), so it is refused by name instead.
    pub fn check(&self) -> Result<(), String> {
        let (lo, hi) = self.stroke;
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            return Err(format!("stroke [{lo}, {hi}] m must be a finite range"));
        }
        let at_least_zero = [
            ("stroke margin", self.stroke_margin),
            ("stuck-sensor time", self.stuck_time),
            ("stuck-sensor command", self.stuck_u),
            ("stuck-sensor tolerance", self.stuck_tol),
        ];
        for (name, v) in at_least_zero {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{name} must be a finite number ≥ 0 (got {v})"));
            }
        }
        if self.max_stale_periods == 0 {
            return Err("the stale-sample limit must be at least 1 period (1: no missed sample is held)".into());
        }
        if !(self.u_max.is_finite() && self.u_max > 0.0) {
            return Err(format!("command limit u_max must be positive (got {})", self.u_max));
        }
        if self.slew.is_nan() || self.slew <= 0.0 {
            return Err(format!("slew limit must be positive or infinite (got {})", self.slew));
        }
        // The command is clipped to ±u_max, so a threshold above it would switch the check off.
        if self.stuck_time > 0.0 && self.stuck_u > self.u_max {
            return Err(format!(
                "the stuck-sensor check watches |u| ≥ {} V, which u_max = {} V never reaches: lower the \
                 stuck-sensor command (--stuck-u) to at most u_max, or set its time to 0 to switch it off",
                self.stuck_u, self.u_max
            ));
        }
        Ok(())
    }
}

/// Why the valve went to null.
#[derive(Clone, Debug, PartialEq)]
pub enum Fault {
    /// No fresh sample for `periods` periods.
    Stale { periods: u64 },
    /// The position is NaN or infinite.
    NotFinite { y: f64 },
    /// The position is outside the stroke.
    OutOfStroke { y: f64, stroke: (f64, f64) },
    /// The position did not change for `secs` while commanding `u`.
    Stuck { secs: f64, u: f64, y: f64 },
    /// A sample sequence number seen before (or equal to the newest).
    Duplicate { seq: u32 },
    /// A sample older than one already seen.
    OutOfOrder { seq: u32, newest: u32 },
    /// The rig reported fault bits.
    RigStatus { status: u32 },
    /// The controller failed or produced a non-finite command.
    Controller(String),
    /// The I/O backend failed.
    Backend(String),
    /// The recording could not be written (a full disk): the valve goes to null as for any fault.
    Recording(String),
    /// The host started a tick this late (s): it cannot keep time.
    Overrun { late_s: f64 },
    /// Ctrl-C or SIGTERM.
    Interrupted,
}

impl Fault {
    /// Short snake_case name, used in the recording's `status` column (`fault:<name>`).
    pub fn name(&self) -> &'static str {
        match self {
            Fault::Stale { .. } => "stale",
            Fault::NotFinite { .. } => "not_finite",
            Fault::OutOfStroke { .. } => "out_of_stroke",
            Fault::Stuck { .. } => "stuck_sensor",
            Fault::Duplicate { .. } => "duplicate",
            Fault::OutOfOrder { .. } => "out_of_order",
            Fault::RigStatus { .. } => "rig_status",
            Fault::Controller(_) => "controller",
            Fault::Backend(_) => "backend",
            Fault::Recording(_) => "recording",
            Fault::Overrun { .. } => "overrun",
            Fault::Interrupted => "interrupted",
        }
    }
}

impl fmt::Display for Fault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Fault::Stale { periods } => write!(f, "no fresh sample for {periods} periods"),
            Fault::NotFinite { y } => write!(f, "position sample is {y}"),
            Fault::OutOfStroke { y, stroke } => write!(
                f,
                "position {:.1} mm is outside the stroke [{:.1}, {:.1}] mm",
                y * 1e3,
                stroke.0 * 1e3,
                stroke.1 * 1e3
            ),
            Fault::Stuck { secs, u, y } => write!(
                f,
                "stuck sensor: position {:.3} mm unchanged for {secs:.3} s while commanding {u:.2} V",
                y * 1e3
            ),
            Fault::Duplicate { seq } => write!(f, "duplicate sample sequence number {seq}"),
            Fault::OutOfOrder { seq, newest } => {
                write!(f, "out-of-order sample: sequence number {seq} after {newest}")
            }
            Fault::RigStatus { status } => {
                let mut why = Vec::new();
                if status & smp::SENSOR_FAULT != 0 {
                    why.push("sensor fault");
                }
                if status & smp::RIG_FAULT != 0 {
                    why.push("rig fault");
                }
                if status & smp::COMMAND_REJECTED != 0 {
                    why.push("command rejected");
                }
                write!(f, "rig reports {} (status 0x{status:08x})", why.join(", "))
            }
            Fault::Controller(m) => write!(f, "controller: {m}"),
            Fault::Backend(m) => write!(f, "DAQ backend: {m}"),
            Fault::Recording(m) => write!(f, "recording: {m}"),
            Fault::Overrun { late_s } => {
                write!(f, "host overrun: tick started {:.1} ms after its deadline", late_s * 1e3)
            }
            Fault::Interrupted => write!(f, "interrupted (Ctrl-C / SIGTERM)"),
        }
    }
}

/// Per-tick checks on the samples. Feed it every received sample (`on_sample`, in arrival order),
/// then ask it for the position of the tick (`position`), then tell it the command (`commanded`).
#[derive(Clone, Debug)]
pub struct Watchdog {
    cfg: SafetyConfig,
    ts: f64,
    newest_seq: Option<u32>,
    last_fresh_tick: u64,
    held_y: f64,
    stuck_periods: u64,
    last_u: f64,
    /// Sample frames lost in transit (gaps in the sequence).
    pub lost: u64,
}

impl Watchdog {
    /// `start` is the sample at t_0 (tick 0 uses it).
    pub fn new(cfg: SafetyConfig, ts: f64, start: &Sample) -> Self {
        Watchdog {
            cfg,
            ts,
            newest_seq: Some(start.seq),
            last_fresh_tick: 0,
            held_y: start.y,
            stuck_periods: 0,
            last_u: 0.0,
            lost: 0,
        }
    }

    pub fn config(&self) -> &SafetyConfig {
        &self.cfg
    }

    /// Sequence checks on one received sample.
    pub fn on_sample(&mut self, s: &Sample) -> Result<(), Fault> {
        if let Some(n) = self.newest_seq {
            if s.seq == n {
                return Err(Fault::Duplicate { seq: s.seq });
            }
            if s.seq < n {
                return Err(Fault::OutOfOrder { seq: s.seq, newest: n });
            }
            self.lost += u64::from(s.seq - n - 1);
        }
        self.newest_seq = Some(s.seq);
        Ok(())
    }

    /// The position to use at tick `k`: the fresh sample's (checked), or the held one while the
    /// newest fresh sample is less than `max_stale_periods` old.
    pub fn position(&mut self, k: u64, fresh: Option<&Sample>) -> Result<f64, Fault> {
        let Some(s) = fresh else {
            let age = k - self.last_fresh_tick;
            if age >= u64::from(self.cfg.max_stale_periods) {
                return Err(Fault::Stale { periods: age });
            }
            return Ok(self.held_y);
        };
        self.check(s)?;
        self.last_fresh_tick = k;
        // Stuck sensor: unchanged while the valve is surely open, away from the end stops.
        let (lo, hi) = self.cfg.stroke;
        let at_stop =
            s.status & smp::END_STOP != 0 || s.y <= lo + self.cfg.stroke_margin || s.y >= hi - self.cfg.stroke_margin;
        if self.cfg.stuck_time > 0.0
            && !at_stop
            && self.last_u.abs() >= self.cfg.stuck_u
            && (s.y - self.held_y).abs() <= self.cfg.stuck_tol
        {
            self.stuck_periods += 1;
            let secs = self.stuck_periods as f64 * self.ts;
            if secs >= self.cfg.stuck_time - 1e-9 {
                return Err(Fault::Stuck { secs, u: self.last_u, y: s.y });
            }
        } else {
            self.stuck_periods = 0;
        }
        self.held_y = s.y;
        Ok(s.y)
    }

    /// Checks on one sample's content (also used on the start sample).
    pub fn check(&self, s: &Sample) -> Result<(), Fault> {
        if status_fault(s.status) {
            return Err(Fault::RigStatus { status: s.status });
        }
        if !s.y.is_finite() {
            return Err(Fault::NotFinite { y: s.y });
        }
        let (lo, hi) = self.cfg.stroke;
        let m = self.cfg.stroke_margin;
        if s.y < lo - m || s.y > hi + m {
            return Err(Fault::OutOfStroke { y: s.y, stroke: self.cfg.stroke });
        }
        Ok(())
    }

    /// The last valid position (what the recording shows while no valid sample is there).
    pub fn held(&self) -> f64 {
        self.held_y
    }

    pub fn commanded(&mut self, u: f64) {
        self.last_u = u;
    }
}

/// Command limit and slew limit.
#[derive(Clone, Debug)]
pub struct Limiter {
    u_max: f64,
    max_step: f64,
    last: f64,
}

impl Limiter {
    pub fn new(cfg: &SafetyConfig, ts: f64) -> Self {
        Limiter { u_max: cfg.u_max, max_step: cfg.slew * ts, last: 0.0 }
    }

    /// The command actually sent for the controller's `u`.
    pub fn apply(&mut self, u: f64) -> f64 {
        let mut v = u.clamp(-self.u_max, self.u_max);
        if self.max_step.is_finite() {
            v = v.clamp(self.last - self.max_step, self.last + self.max_step);
        }
        self.last = v;
        v
    }

    /// Null now (no slew limit).
    pub fn null(&mut self) -> f64 {
        self.last = 0.0;
        0.0
    }
}
