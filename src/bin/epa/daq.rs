//! `epa daq` (the DAQ host) and `epa rig-server` (the virtual rig as a UDP DAQ endpoint).
//! The work is in `epa::daq`; this file parses arguments, wires the parts and prints.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use anyhow::anyhow;
use epa::daq::{
    self, plant::PlantChoice, Backend, DaqError, HostConfig, Injection, LoopController, OnFault, Profile, Recorder,
    RigServer, RunReport, SafetyConfig, ServerConfig, ServerMode, SimBackend, UdpBackend,
};

use crate::cli::{CliError, CliResult};

const DAQ_HELP: &str = "\
Timing: ticks k = 0, 1, ... at t_k = k*period on absolute deadlines (sleep, then a short spin).
At each tick the host takes y(t_k), lets the watchdog judge it, runs the controller
u(t_k) = C(r(t_k), y(t_k)) (FMU: set r, y; get u; doStep t_k -> t_k + period), limits and
sends u, and writes the row. --fast runs the same loop without waiting (sim: identical numbers).

Reference: --steps \"0.25@0,0.35@1,0.30@3\" (position_m@time_s) or --profile FILE with lines
`time_s position_m` (# comments); held constant between breakpoints. Run length: --duration,
default the last breakpoint + 2 s.

Backends: sim (the virtual rig in process; --plant-model M.json simulates a Hammerstein model
instead) or udp:HOST:PORT (a DAQ endpoint speaking the EPA DAQ protocol, see
`epa rig-server --help` and src/daq/protocol.rs).

Safety: the valve goes to null (u = 0 V) in the same tick, with one line on stderr, when no fresh
sample came for --max-stale periods (default 2, up to 1 s of them; a sample is fresh when it
arrives by half a period after the tick; --fast waits up to 0.5 s of wall time for each), a
sample is NaN/Inf or outside --stroke (+5 mm), the position stays identical for --stuck-time
while |u| >= --stuck-u, sample sequence numbers repeat or go back, the rig reports a fault, the
controller fails, the host falls more than --max-late (default 0.1 s) behind its schedule, or
on Ctrl-C/SIGTERM.
A late tick is caught up (counted as a missed deadline). Then --on-fault stop ends the
run; wait keeps sending null and recording to the end (it never re-arms). Every exit sends a
final null command.

Output: --out rec.csv (time,r,u,y,status; flushed every <= 100 ms) and rec.timing.json (jitter,
missed deadlines, controller compute time, faults). Exit: 0 completed, 1 fault/failure, 2 usage.

Examples:
  epa daq --fmu target/fmu/EpaController.fmu --backend sim --steps 0.25@0,0.35@1 --fast --out rec.csv
  epa rig-server --listen 127.0.0.1:5555 &
  epa daq --fmu target/fmu/EpaController.fmu --backend udp:127.0.0.1:5555 \\
      --steps 0.25@0,0.35@1,0.30@3 --period 0.01 --realtime --out rec.csv";

#[derive(clap::Args)]
#[command(after_help = DAQ_HELP, allow_negative_numbers = true)]
pub struct Args {
    /// The controller FMU (FMI 2.0 CS; inputs r, y in m, output u in V).
    #[arg(long, value_name = "FILE", default_value = "target/fmu/EpaController.fmu")]
    pub fmu: PathBuf,

    /// Run the native controller designed for this model.json instead of the FMU.
    #[arg(long, value_name = "MODEL_JSON")]
    pub native: Option<PathBuf>,

    /// Native controller mode: PP, NGIDZ or FFIDZ.
    #[arg(long, default_value = "FFIDZ", requires = "native")]
    pub mode: String,

    /// An FMU start value set before initialisation, e.g. mode=1 (repeatable).
    #[arg(long = "param", value_name = "NAME=VALUE", conflicts_with = "native")]
    pub params: Vec<String>,

    /// I/O backend: sim or udp:HOST:PORT.
    #[arg(long, default_value = "sim")]
    pub backend: String,

    /// sim: simulate this Hammerstein model.json instead of the virtual rig.
    #[arg(long, value_name = "MODEL_JSON")]
    pub plant_model: Option<PathBuf>,

    /// sim: start position in m (default 0.25, mid-stroke).
    #[arg(long, allow_hyphen_values = true)]
    pub y0: Option<f64>,

    /// sim: virtual-rig payload in kg (default 8.2).
    #[arg(long)]
    pub load_kg: Option<f64>,

    /// sim: virtual-rig sensor-noise seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,

    /// Reference profile file (lines `time_s position_m`).
    #[arg(long, value_name = "FILE", conflicts_with = "steps", required_unless_present = "steps")]
    pub profile: Option<PathBuf>,

    /// Reference steps position_m@time_s, comma separated.
    #[arg(long, value_name = "P@T,...", allow_hyphen_values = true)]
    pub steps: Option<String>,

    /// Run length in s (default: last breakpoint + 2 s).
    #[arg(long)]
    pub duration: Option<f64>,

    /// Sample period in s (default: the controller's Ts, which a controller requires; else 0.01).
    #[arg(long)]
    pub period: Option<f64>,

    /// Pace on the wall clock (the default).
    #[arg(long, conflicts_with = "fast")]
    pub realtime: bool,

    /// As fast as possible (no pacing).
    #[arg(long)]
    pub fast: bool,

    /// The recording (CSV), streamed as the run goes. An existing file is refused unless
    /// --overwrite is given: a run on the rig cannot be repeated.
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,

    /// Replace an existing --out recording (and its timing sidecar).
    #[arg(long)]
    pub overwrite: bool,

    /// After a fault: stop, or wait (hold null, keep recording).
    #[arg(long, default_value = "stop", value_parser = ["stop", "wait"])]
    pub on_fault: String,

    /// Command limit in V.
    #[arg(long, default_value_t = 5.0)]
    pub u_max: f64,

    /// Slew limit in V/s (default: off).
    #[arg(long)]
    pub slew: Option<f64>,

    /// Valid position range MIN,MAX in m.
    #[arg(long, default_value = "0,0.5", allow_hyphen_values = true)]
    pub stroke: String,

    /// A fault when no fresh sample came for N periods (2: one missed sample is held).
    #[arg(long, value_name = "N", default_value_t = 2)]
    pub max_stale: u32,

    /// Real time: a fault when a tick starts this many seconds after its deadline (the host
    /// cannot keep time).
    #[arg(long, value_name = "S", default_value_t = 0.1)]
    pub max_late: f64,

    /// Stuck-sensor time in s (0 = off).
    #[arg(long, default_value_t = 0.5)]
    pub stuck_time: f64,

    /// Stuck-sensor command threshold |u| in V, at most --u-max (default: half of --u-max, 2.5 V).
    #[arg(long)]
    pub stuck_u: Option<f64>,

    /// Print the run report as JSON on standard output.
    #[arg(long)]
    pub json: bool,
}

const SERVER_HELP: &str = "\
The virtual rig as a DAQ endpoint on UDP, speaking the EPA DAQ protocol (32-byte little-endian
frames: magic \"EPAD\", version 1, kind, length, seq, ack, status, period_us, value; see
src/daq/protocol.rs). Lockstep (default): each command is applied for one period and answered
with one sample. --streaming: one sample per period on the rig's own clock; null by itself when
commands stop for two periods. Prints `listening on ADDR` on standard output when ready.

Fault injection (--fault, repeatable; N counts sample frames, the probe's answer is 1, in
lockstep the answer to command s is s + 1):
  stop@N       no sample after the N-th      nan@N      sample N is NaN
  range@N      sample N is 0.1 m beyond the stroke
  dup@N        sample N is sent twice        reorder@N  sample N is sent after N + 1
  late@N:MS    samples from N on are MS ms late
  stuck@N      the position is frozen from sample N on

Example: epa rig-server --listen 127.0.0.1:5555 --fault late@500:25 --once";

#[derive(clap::Args)]
#[command(after_help = SERVER_HELP, allow_negative_numbers = true)]
pub struct ServerArgs {
    /// Address to listen on, e.g. 127.0.0.1:5555 (port 0: any free port).
    #[arg(long, value_name = "ADDR")]
    pub listen: String,

    /// Listen on a non-loopback address too.
    #[arg(long)]
    pub allow_remote: bool,

    /// Sample on the rig's own clock instead of answering each command.
    #[arg(long)]
    pub streaming: bool,

    /// Misbehave on purpose (see below).
    #[arg(long = "fault", value_name = "KIND@N")]
    pub faults: Vec<String>,

    /// Simulate this Hammerstein model.json instead of the virtual rig.
    #[arg(long, value_name = "MODEL_JSON")]
    pub plant_model: Option<PathBuf>,

    /// Start position in m (default 0.25).
    #[arg(long, allow_hyphen_values = true)]
    pub y0: Option<f64>,

    /// Virtual-rig payload in kg (default 8.2).
    #[arg(long)]
    pub load_kg: Option<f64>,

    /// Virtual-rig sensor-noise seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,

    /// The rig's sample period in s.
    #[arg(long, default_value_t = 0.01)]
    pub period: f64,

    /// Exit after the host's final command.
    #[arg(long)]
    pub once: bool,

    /// Exit after this many seconds without a datagram.
    #[arg(long, value_name = "S")]
    pub idle_exit: Option<f64>,

    /// Write every received command to this CSV (recv_s,seq,status,u).
    #[arg(long, value_name = "FILE")]
    pub log_commands: Option<PathBuf>,
}

fn daq_err(e: DaqError) -> CliError {
    match e {
        DaqError::Input(_) => CliError::input(e),
        _ => CliError::failure(e),
    }
}

/// The Ctrl-C / SIGTERM flag (the handler can be installed once per process).
fn stop_flag() -> Result<Arc<AtomicBool>, CliError> {
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    ctrlc::set_handler(move || s.store(true, Ordering::SeqCst))
        .map_err(|e| CliError::failure(anyhow!("cannot install the Ctrl-C/SIGTERM handler: {e}")))?;
    Ok(stop)
}

fn parse_stroke(s: &str) -> Result<(f64, f64), CliError> {
    let bad = || CliError::input(anyhow!("--stroke `{s}`: expected MIN,MAX in m with MIN < MAX"));
    let (a, b) = s.split_once(',').ok_or_else(bad)?;
    let (a, b): (f64, f64) = (a.trim().parse().map_err(|_| bad())?, b.trim().parse().map_err(|_| bad())?);
    if !(a.is_finite() && b.is_finite() && a < b) {
        return Err(bad());
    }
    Ok((a, b))
}

fn positive(name: &str, v: f64) -> Result<f64, CliError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(CliError::input(anyhow!("{name} must be a positive number of seconds (got {v})")))
    }
}

/// The controller and its own sample period (if it has one).
fn build_controller(args: &Args) -> Result<(Box<dyn LoopController>, Option<f64>), CliError> {
    if let Some(path) = &args.native {
        let mf = crate::cli::model_for_design(path)?;
        let mode: epa::control::Mode = args.mode.parse().map_err(CliError::input)?;
        let spec = epa::control::ControllerSpec { mode, u_max: args.u_max, ..Default::default() };
        let ts = args.period.unwrap_or(mf.ts);
        if ((ts - mf.ts) / mf.ts).abs() > 1e-9 {
            return Err(CliError::input(anyhow!(
                "{}: the model is sampled at Ts = {} s; --period {ts} would run the design at the wrong period",
                path.display(),
                mf.ts
            )));
        }
        let c = epa::control::Controller::new(&mf.hammerstein(), &spec, mf.ts).map_err(CliError::input)?;
        return Ok((Box::new(c), Some(mf.ts)));
    }
    if !args.fmu.exists() {
        return Err(CliError::input(anyhow!(
            "{}: no such FMU (build it with ./fmu-build/build.sh in the repository and give its path with --fmu, \
             or run the native controller with --native MODEL_JSON)",
            crate::cli::path_from_here(&args.fmu)
        )));
    }
    let c = daq::FmuController::load(&args.fmu, &args.params, args.period).map_err(daq_err)?;
    let ts = c.step_size();
    Ok((Box::new(c), Some(ts)))
}

pub fn run(args: Args) -> CliResult {
    crate::cli::output_file("--out", &args.out)?;
    // The recording is streamed into place (a fault or a kill keeps what was recorded), so unlike
    // the other verbs' outputs an existing one would be truncated at the start: refuse it. Only
    // regular files: /dev/stdout, a FIFO or a device is written through as before. This check fails
    // fast, before anything loads; `Recorder::create_new` below is the atomic one.
    if !args.overwrite && std::fs::metadata(&args.out).is_ok_and(|m| m.is_file()) {
        return Err(CliError::input(anyhow!(
            "--out {}: a recording is already there; give another file, or --overwrite to replace it",
            args.out.display()
        )));
    }
    let profile = match (&args.profile, &args.steps) {
        (Some(p), _) => Profile::read_file(p),
        (None, Some(s)) => Profile::parse_steps(s),
        (None, None) => Err(DaqError::Input("give --profile FILE or --steps P@T,...".into())),
    }
    .map_err(daq_err)?;
    let stroke = parse_stroke(&args.stroke)?;
    if let Some((i, &(_, p))) = profile.points().iter().enumerate().find(|(_, &(_, p))| p < stroke.0 || p > stroke.1) {
        return Err(CliError::input(anyhow!(
            "reference breakpoint {} at {p} m is outside the stroke [{}, {}] m",
            i + 1,
            stroke.0,
            stroke.1
        )));
    }
    let duration = match args.duration {
        Some(d) => positive("--duration", d)?,
        None => profile.last_time() + 2.0,
    };
    if let Some(p) = args.period {
        positive("--period", p)?;
    }
    if !(args.u_max.is_finite() && args.u_max > 0.0) {
        return Err(CliError::input(anyhow!("--u-max must be positive (got {})", args.u_max)));
    }
    let stuck_u = args.stuck_u.unwrap_or(0.5 * args.u_max);
    for (name, v) in [("--stuck-time", args.stuck_time), ("--stuck-u", stuck_u)] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(CliError::input(anyhow!(
                "{name} must be a number ≥ 0 (got {v}; --stuck-time 0 switches the check off)"
            )));
        }
    }
    if args.stuck_time > 0.0 && stuck_u > args.u_max {
        return Err(CliError::input(anyhow!(
            "--stuck-u {stuck_u} V is above --u-max {} V: the command never reaches it, so the stuck-sensor check \
             could never fire; give --stuck-u at most {} (or --stuck-time 0 to switch the check off)",
            args.u_max,
            args.u_max
        )));
    }
    if !(args.max_late.is_finite() && args.max_late > 0.0 && args.max_late <= 60.0) {
        return Err(CliError::input(anyhow!("--max-late must be between 0 and 60 s (got {})", args.max_late)));
    }
    let slew = args.slew.unwrap_or(f64::INFINITY);
    if slew.is_nan() || slew <= 0.0 {
        return Err(CliError::input(anyhow!("--slew must be positive (got {slew})")));
    }

    let (mut ctrl, ctrl_ts) = build_controller(&args)?;
    let ts = args.period.or(ctrl_ts).unwrap_or(0.01);
    let ticks = (duration / ts).round() as u64;
    if ticks < epa::recording::MIN_SAMPLES as u64 {
        return Err(CliError::input(anyhow!(
            "--duration {duration} s is only {ticks} periods; a recording needs at least {}",
            epa::recording::MIN_SAMPLES
        )));
    }

    let mut backend: Box<dyn Backend> = if args.backend == "sim" {
        let choice =
            PlantChoice { model: args.plant_model.clone(), y0: args.y0, load_kg: args.load_kg, seed: args.seed };
        let (plant, label, _) = daq::plant::build(&choice, ts).map_err(daq_err)?;
        Box::new(SimBackend::new(plant, label))
    } else if let Some(target) = args.backend.strip_prefix("udp:") {
        if args.plant_model.is_some() || args.y0.is_some() || args.load_kg.is_some() {
            return Err(CliError::input(anyhow!("--plant-model, --y0 and --load-kg are for --backend sim")));
        }
        Box::new(UdpBackend::connect(target).map_err(daq_err)?)
    } else {
        return Err(CliError::input(anyhow!("--backend `{}`: expected sim or udp:HOST:PORT", args.backend)));
    };

    let most_stale = daq::most_stale_periods(ts);
    if args.max_stale == 0 || args.max_stale > most_stale {
        return Err(CliError::input(anyhow!(
            "--max-stale {}: expected 1 to {most_stale} periods of {ts} s (the fault at most 1 s after the last fresh sample)",
            args.max_stale
        )));
    }

    let mut cfg = HostConfig::new(ts, ticks);
    cfg.realtime = !args.fast;
    cfg.max_late = Duration::from_secs_f64(args.max_late);
    cfg.on_fault = if args.on_fault == "wait" { OnFault::Wait } else { OnFault::Stop };
    cfg.safety = SafetyConfig {
        stroke,
        u_max: args.u_max,
        slew,
        stuck_time: args.stuck_time,
        stuck_u,
        max_stale_periods: args.max_stale,
        ..SafetyConfig::default()
    };

    let stop = stop_flag()?;
    let mut rec = if args.overwrite { Recorder::create(&args.out, ts) } else { Recorder::create_new(&args.out, ts) }
        .map_err(daq_err)?;
    // A timing file beside a new recording is an earlier run's: gone before this one starts, so
    // that a run killed before it writes its own leaves none that claims a complete run.
    let sidecar = daq::timing_path(&args.out);
    match std::fs::remove_file(&sidecar) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
            return Err(CliError::failure(anyhow!("{}: cannot remove the earlier timing file: {e}", sidecar.display())))
        }
        _ => {}
    }
    // While the valve is commanded, nothing about stderr may end the process: a reader of a pipe
    // that went away (`2>&1 | tee`, Ctrl-C kills tee too) would SIGPIPE it before the null goes
    // out, and a dead terminal makes eprintln! panic. So SIGPIPE is ignored for the run and the
    // log drops what it cannot write.
    let report = with_sigpipe_ignored(|| {
        daq::run(&cfg, ctrl.as_mut(), backend.as_mut(), &profile, Some(&mut rec), &stop, &mut |m| {
            use std::io::Write;
            let _ = writeln!(std::io::stderr(), "epa daq: {m}");
        })
    })
    .map_err(|e| {
        // Refused before the first tick (no endpoint answered, periods differ): the header-only
        // file just created is no recording, and would block a retry.
        if rec.rows() == 0 && std::fs::metadata(&args.out).is_ok_and(|m| m.is_file()) {
            let _ = std::fs::remove_file(&args.out);
        }
        daq_err(e)
    })?;
    drop(rec);

    let mut doc = serde_json::to_value(&report).map_err(CliError::failure)?;
    doc["recording"] = serde_json::Value::String(args.out.display().to_string());
    epa::fsio::write(&sidecar, serde_json::to_string_pretty(&doc).map_err(CliError::failure)? + "\n")
        .map_err(|e| CliError::failure(anyhow!("cannot write the timing file: {e}")))?;

    if args.json {
        println!("{}", serde_json::to_string_pretty(&doc).map_err(CliError::failure)?);
    } else {
        print_summary(&report, &args.out, &sidecar);
    }
    match &report.fault {
        None => Ok(()),
        Some(f) => {
            // Under --on-fault wait the run went on to its end with the valve at null.
            let (kind, t, out) = (&f.kind, f.time_s, args.out.display());
            Err(CliError::failure(
                if report.on_fault == daq::OnFault::Wait && report.ticks_run == report.ticks_planned {
                    anyhow!("a fault ({kind}) at t = {t:.3} s put the valve at null for the rest of the run; recording in {out}")
                } else {
                    anyhow!("run ended by a fault ({kind}) at t = {t:.3} s; the valve is at null; recording in {out}")
                },
            ))
        }
    }
}

/// Run `f` with SIGPIPE ignored (a write to a closed pipe then fails instead of killing the
/// process), restoring the disposition `main` set afterwards.
fn with_sigpipe_ignored<T>(f: impl FnOnce() -> T) -> T {
    #[cfg(unix)]
    // SAFETY: changing one signal's disposition; no handler runs Rust code.
    let previous = unsafe { libc::signal(libc::SIGPIPE, libc::SIG_IGN) };
    let out = f();
    #[cfg(unix)]
    // SAFETY: as above, putting back what was there.
    unsafe {
        libc::signal(libc::SIGPIPE, previous);
    }
    out
}

fn print_summary(r: &RunReport, out: &std::path::Path, sidecar: &std::path::Path) {
    let t = &r.timing;
    let q =
        |q: &daq::timing::Quantiles| format!("p50 {:.1} µs, p99 {:.1} µs, max {:.1} µs", q.p50_us, q.p99_us, q.max_us);
    println!(
        "epa daq: {} of {} ticks at {:.3} ms ({}), {} / {}",
        r.ticks_run,
        r.ticks_planned,
        t.period_s * 1e3,
        t.mode,
        r.backend,
        r.controller
    );
    if t.mode == "realtime" {
        println!("  jitter (tick start after its deadline): {}", q(&t.jitter));
        println!("  missed deadlines: {} ({:.2} %)", t.missed_deadlines, 100.0 * t.missed_fraction);
    }
    println!("  controller compute: {}", q(&t.compute));
    println!("  tick work: {}", q(&t.tick_work));
    println!(
        "  stale ticks {}, lost samples {}, malformed frames {}",
        r.stale_ticks, r.lost_samples, r.malformed_frames
    );
    println!("  recording {} (timing {})", out.display(), sidecar.display());
}

pub fn serve(args: ServerArgs) -> CliResult {
    if let Some(p) = &args.log_commands {
        crate::cli::output_file("--log-commands", p)?;
    }
    let listen: SocketAddr = args
        .listen
        .parse()
        .map_err(|_| CliError::input(anyhow!("--listen `{}`: expected IP:PORT, e.g. 127.0.0.1:5555", args.listen)))?;
    let ts = positive("--period", args.period)?;
    let injections =
        args.faults.iter().map(|s| s.parse::<Injection>()).collect::<Result<Vec<_>, _>>().map_err(daq_err)?;
    let choice = PlantChoice { model: args.plant_model.clone(), y0: args.y0, load_kg: args.load_kg, seed: args.seed };
    let (plant, label, stroke) = daq::plant::build(&choice, ts).map_err(daq_err)?;
    let mut cfg = ServerConfig::new(listen);
    cfg.mode = if args.streaming { ServerMode::Streaming } else { ServerMode::Lockstep };
    cfg.injections = injections;
    cfg.once = args.once;
    cfg.idle_exit = match args.idle_exit {
        Some(s) => Some(Duration::from_secs_f64(positive("--idle-exit", s)?)),
        None => None,
    };
    cfg.stroke = stroke;
    cfg.command_log = args.log_commands.clone();
    let server = RigServer::bind(cfg, plant, args.allow_remote).map_err(daq_err)?;
    let stop = stop_flag()?;
    {
        use std::io::Write;
        let mut out = std::io::stdout().lock();
        let _ = writeln!(out, "listening on {} ({label}, {} ms)", server.local_addr(), ts * 1e3);
        let _ = out.flush();
    }
    let report = server.run(&stop, &mut |m| eprintln!("epa rig-server: {m}")).map_err(daq_err)?;
    eprintln!(
        "epa rig-server: {} commands, {} samples sent, {} commands rejected, {} out of order (ignored), {} malformed datagrams",
        report.commands, report.samples_sent, report.rejected, report.out_of_order, report.malformed
    );
    Ok(())
}
