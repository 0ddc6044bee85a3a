//! The DAQ host's loop: at each tick k (t_k = k·Ts, Gauss-Seidel timing of DESIGN.md §4) take the
//! sample y(t_k), let the watchdog judge it, run the controller u(t_k) = C(t_k, r(t_k), y(t_k)),
//! limit and send the command, record the row.
//!
//! Safety: any [`Fault`] sends u = 0 V in the same tick, logs one line, and then stops
//! ([`OnFault::Stop`]) or keeps sending null and recording until the end of the profile
//! ([`OnFault::Wait`]; it never re-arms by itself: resuming motion needs a new run). Every exit —
//! end of profile, fault, Ctrl-C/SIGTERM via `stop`, backend error — ends with a final null command.
//!
//! Deadlines are absolute. A late tick is caught up (ticks run back to back until the schedule is
//! met again) so the record stays regularly sampled; each counts as a missed deadline when its
//! command goes out after the next deadline, and a tick more than `max_late` behind is a fault.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use serde::Serialize;

use super::backend::{Backend, Command, Sample, WaitFor};
use super::controller::LoopController;
use super::profile::Profile;
use super::protocol::{cmd, smp};
use super::recorder::Recorder;
use super::timing::{Pacer, TimingReport, TimingStats};
use super::watchdog::{Fault, Limiter, SafetyConfig, Watchdog};
use super::DaqError;

/// What to do after a fault (the valve is at null either way).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum OnFault {
    /// End the run.
    Stop,
    /// Keep the valve at null, keep sampling and recording until the end of the profile or Ctrl-C.
    Wait,
}

#[derive(Clone, Debug)]
pub struct HostConfig {
    /// Sample period in s.
    pub ts: f64,
    /// Number of ticks (rows) to run.
    pub ticks: u64,
    /// Paced on the wall clock (true) or as fast as possible (false).
    pub realtime: bool,
    pub on_fault: OnFault,
    pub safety: SafetyConfig,
    /// Real time: how long a tick waits for its sample (a hardware endpoint answers with some
    /// latency) before it counts as stale, counted from its deadline or, when the host itself is
    /// late and catching up, from when the previous command went out.
    pub rx_window: Duration,
    /// Real time: a tick starting this much after its deadline is a fault (the host cannot keep
    /// time: nothing it commands is timely any more).
    pub max_late: Duration,
    /// As fast as possible: how long to wait for a sample before the tick counts as stale.
    pub fast_timeout: Duration,
}

impl HostConfig {
    pub fn new(ts: f64, ticks: u64) -> Self {
        HostConfig {
            ts,
            ticks,
            realtime: true,
            on_fault: OnFault::Stop,
            safety: SafetyConfig::default(),
            rx_window: Duration::from_secs_f64(ts / 2.0),
            max_late: Duration::from_millis(100),
            fast_timeout: Duration::from_millis(500),
        }
    }
}

/// The fault that put the valve to null.
#[derive(Clone, Debug, Serialize)]
pub struct FaultEvent {
    pub tick: u64,
    pub time_s: f64,
    pub kind: &'static str,
    pub message: String,
}

/// What happened in a run (also the sidecar JSON, with the timing).
#[derive(Clone, Debug, Serialize)]
pub struct RunReport {
    pub backend: String,
    pub controller: String,
    pub ticks_planned: u64,
    pub ticks_run: u64,
    /// The whole profile ran without a fault.
    pub completed: bool,
    pub fault: Option<FaultEvent>,
    pub on_fault: OnFault,
    /// Ticks that used the held previous position (no fresh sample yet, under the stale limit).
    pub stale_ticks: u64,
    /// Sample frames lost in transit (sequence gaps).
    pub lost_samples: u64,
    /// Datagrams that were not valid sample frames.
    pub malformed_frames: u64,
    pub timing: TimingReport,
    /// The limits the run was judged by, so that a recording tells how strict its watchdog was.
    pub safety: SafetyConfig,
    /// Real time: the host's lateness limit in s (null as fast as possible, where none applies).
    pub max_late_s: Option<f64>,
    /// The recording could not be written completely (null: it is): the CSV misses rows.
    pub recording_error: Option<String>,
}

/// Run the loop. `log` receives the one-line messages (fault, first malformed frame); `stop` is
/// the Ctrl-C/SIGTERM flag. Errors are returned only when nothing was commanded yet (start-up);
/// once running, every failure is a fault in the report. A panic inside the loop (a bug, or a
/// `log` whose stderr is gone) still leaves the valve at null: the final null command goes out
/// before the panic continues.
#[allow(clippy::too_many_arguments)]
pub fn run(
    cfg: &HostConfig,
    ctrl: &mut dyn LoopController,
    backend: &mut dyn Backend,
    profile: &Profile,
    rec: Option<&mut Recorder>,
    stop: &AtomicBool,
    log: &mut dyn FnMut(&str),
) -> Result<RunReport, DaqError> {
    let last = std::cell::Cell::new((0u32, 0u32));
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        run_loop(cfg, ctrl, &mut *backend, profile, rec, stop, log, &last)
    }));
    match outcome {
        Ok(result) => result,
        Err(panic) => {
            let (seq, ack) = last.get();
            send_final(backend, seq.wrapping_add(1), ack);
            std::panic::resume_unwind(panic)
        }
    }
}

/// Leave the valve at null whatever happened (sent three times: UDP may drop one; a send that
/// panics does not stop the next).
fn send_final(backend: &mut dyn Backend, seq: u32, ack: u32) {
    let fin = Command { seq, ack, status: cmd::FINAL, u: 0.0 };
    for _ in 0..3 {
        let _ = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| backend.send(&fin)));
    }
}

/// [`run`]'s body; `last` holds the (seq, ack) of the last command sent, for the final null.
#[allow(clippy::too_many_arguments)]
fn run_loop(
    cfg: &HostConfig,
    ctrl: &mut dyn LoopController,
    backend: &mut dyn Backend,
    profile: &Profile,
    mut rec: Option<&mut Recorder>,
    stop: &AtomicBool,
    log: &mut dyn FnMut(&str),
    last: &std::cell::Cell<(u32, u32)>,
) -> Result<RunReport, DaqError> {
    let ts = cfg.ts;
    if !(ts.is_finite() && ts > 0.0) {
        return Err(DaqError::Input(format!("sample period {ts} s must be positive")));
    }
    cfg.safety.check().map_err(|e| DaqError::Input(format!("safety settings: {e}")))?;
    let s0 = backend.start(ts)?;
    let host_us = super::protocol::period_to_us(ts);
    if s0.period_us != 0 && s0.period_us != host_us {
        return Err(DaqError::Input(format!(
            "{} samples every {} µs but the host period is {host_us} µs: give --period {} or restart the endpoint at the host's period",
            backend.describe(),
            s0.period_us,
            s0.period_us as f64 / 1e6
        )));
    }
    let mut wd = Watchdog::new(cfg.safety, ts, &s0);
    if let Err(f) = wd.check(&s0) {
        return Err(DaqError::Backend(format!("{}: refusing to start: {f}", backend.describe())));
    }
    let streaming = s0.status & smp::STREAMING != 0;
    let mut lim = Limiter::new(&cfg.safety, ts);
    let mut stats = TimingStats::default();
    let mut fault: Option<FaultEvent> = None;
    let (mut stale, mut malformed) = (0u64, 0u64);
    let mut newest_seq = s0.seq;
    let mut shown_y = s0.y;
    let mut buf = Vec::new();
    let mut ticks_run = 0;
    let mut pacer = Pacer::new(ts, cfg.realtime);
    pacer.restart();
    let mut last_send = Instant::now();
    let mut recording_error: Option<String> = None;

    let raise = |fault: &mut Option<FaultEvent>, k: u64, f: Fault, log: &mut dyn FnMut(&str)| {
        if fault.is_some() {
            return;
        }
        let t = k as f64 * ts;
        let then = match (&f, cfg.on_fault) {
            (Fault::Interrupted, _) | (_, OnFault::Stop) => "stopping",
            (_, OnFault::Wait) => "holding null and recording (--on-fault wait)",
        };
        log(&format!("FAULT at t = {t:.3} s (tick {k}): {f}; valve set to null (u = 0 V), {then}"));
        *fault = Some(FaultEvent { tick: k, time_s: t, kind: f.name(), message: f.to_string() });
    };

    for k in 0..cfg.ticks {
        let due = pacer.wait(k);
        let start = Instant::now();
        if cfg.realtime {
            stats.lateness.record(start.saturating_duration_since(due));
        }
        let t = k as f64 * ts;
        let r = profile.at(t);
        let interrupted = stop.load(Ordering::SeqCst);
        if interrupted {
            raise(&mut fault, k, Fault::Interrupted, log);
        }
        let late = start.saturating_duration_since(due);
        if cfg.realtime && late > cfg.max_late {
            raise(&mut fault, k, Fault::Overrun { late_s: late.as_secs_f64() }, log);
        }

        // The sample for this tick.
        let mut fresh: Option<Sample> = None;
        if k == 0 {
            fresh = Some(s0);
        } else {
            buf.clear();
            let until =
                if cfg.realtime { due.max(last_send) + cfg.rx_window } else { Instant::now() + cfg.fast_timeout };
            let wait = fault.is_none().then_some(WaitFor { ack: (!streaming).then_some(k as u32), until });
            if let Err(e) = backend.receive(wait, &mut buf) {
                raise(&mut fault, k, Fault::Backend(e.to_string()), log);
            }
            for item in buf.drain(..) {
                match item {
                    Ok(s) => {
                        if fault.is_none() {
                            if let Err(f) = wd.on_sample(&s) {
                                raise(&mut fault, k, f, log);
                            }
                        }
                        newest_seq = newest_seq.max(s.seq);
                        if streaming || s.ack == k as u32 {
                            fresh = Some(s);
                        }
                    }
                    Err(e) => {
                        malformed += 1;
                        if malformed == 1 {
                            log(&format!("warning: ignoring a malformed frame from {}: {e}", backend.describe()));
                        }
                    }
                }
            }
        }

        // Judge it.
        let mut status = String::from("ok");
        if fault.is_none() {
            match wd.position(k, fresh.as_ref()) {
                Ok(y) => {
                    shown_y = y;
                    if fresh.is_none() {
                        stale += 1;
                        status = "stale".into();
                    }
                }
                Err(f) => raise(&mut fault, k, f, log),
            }
        } else if let Some(s) = fresh.filter(|s| s.y.is_finite()) {
            shown_y = s.y; // after a fault: keep showing where the piston is
        }

        // Command.
        let mut u = 0.0;
        if fault.is_none() {
            let tc = Instant::now();
            let out = ctrl.step(t, r, shown_y);
            stats.compute.record(tc.elapsed());
            match out {
                Ok(v) if v.is_finite() => u = lim.apply(v),
                Ok(v) => raise(&mut fault, k, Fault::Controller(format!("non-finite command {v}")), log),
                Err(e) => raise(&mut fault, k, Fault::Controller(e.to_string()), log),
            }
        }
        if fault.is_some() {
            u = lim.null();
            status = format!("fault:{}", fault.as_ref().map_or("", |f| f.kind));
        }
        let c =
            Command { seq: (k + 1) as u32, ack: newest_seq, status: if fault.is_none() { cmd::ENABLE } else { 0 }, u };
        last.set((c.seq, c.ack)); // before the send: a panic inside it may follow the datagram
        let sent = backend.send(&c);
        last_send = Instant::now();
        if let Err(e) = sent {
            raise(&mut fault, k, Fault::Backend(e.to_string()), log);
        }
        if let Some(f) = &fault {
            status = format!("fault:{}", f.kind);
        }
        wd.commanded(u);

        if let Some(rec) = rec.as_deref_mut() {
            if let Err(e) = rec.row(t, r, u, shown_y, &status) {
                raise(&mut fault, k, Fault::Recording(e.to_string()), log);
                recording_error.get_or_insert(e.to_string());
            }
        }
        ticks_run = k + 1;
        let done = Instant::now();
        stats.work.record(done - start);
        if cfg.realtime && done > pacer.deadline(k + 1) {
            stats.missed += 1;
        }
        let stop_now = match &fault {
            None => false,
            Some(f) => cfg.on_fault == OnFault::Stop || f.kind == Fault::Interrupted.name() || interrupted,
        };
        if stop_now {
            break;
        }
    }

    send_final(backend, (ticks_run + 1) as u32, newest_seq);
    // The rows still buffered: if they cannot be written (a full disk) the run's report still
    // comes back, with the fault on it, so the user learns what happened and the sidecar is tried.
    if let Some(rec) = rec {
        if let Err(e) = rec.flush() {
            let f = Fault::Recording(e.to_string());
            match fault {
                None => raise(&mut fault, ticks_run.saturating_sub(1), f.clone(), log),
                Some(_) => log(&format!("also: {f}")),
            }
            recording_error.get_or_insert(e.to_string());
        }
    }
    Ok(RunReport {
        backend: backend.describe(),
        controller: ctrl.describe(),
        ticks_planned: cfg.ticks,
        ticks_run,
        completed: fault.is_none() && ticks_run == cfg.ticks,
        fault,
        on_fault: cfg.on_fault,
        stale_ticks: stale,
        lost_samples: wd.lost,
        malformed_frames: malformed,
        timing: stats.report(ts, cfg.realtime),
        safety: cfg.safety,
        max_late_s: cfg.realtime.then_some(cfg.max_late.as_secs_f64()),
        recording_error,
    })
}
