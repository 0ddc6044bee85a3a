//! Fault injection on loopback, in real time at 10 ms: the virtual-rig endpoint misbehaves and the
//! host must put the valve to null within one period of the evidence, say why in one line, and
//! leave a readable recording.

mod daq_support;

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use daq_support::*;
use epa::daq::protocol::cmd;
use epa::daq::{
    self, FnController, HostConfig, Injection, OnFault, Profile, Recorder, RunReport, ServerMode, UdpBackend,
};
use epa::recording::Recording;

struct Outcome {
    report: RunReport,
    rec: Recording,
    status: Vec<String>,
    logs: Vec<String>,
    commands: Vec<Received>,
}

impl Outcome {
    /// The outcome with the tick of its stale fault, if it had one (for `rerun_while_stalled`).
    fn with_stale_tick(self) -> (Self, Option<u64>) {
        let tick = self.report.fault.as_ref().filter(|f| f.kind == "stale").map(|f| f.tick);
        (self, tick)
    }
}

fn run_with(
    name: &str,
    steps: &str,
    inj: Vec<Injection>,
    ticks: u64,
    on_fault: OnFault,
    tweak: impl FnOnce(&mut HostConfig),
    stop: Arc<AtomicBool>,
) -> Outcome {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join(format!("{name}.csv"));
    let server = spawn_server(dir.path(), name, 0.1, ServerMode::Lockstep, inj);
    let mut cfg = HostConfig::new(TS, ticks);
    cfg.on_fault = on_fault;
    tweak(&mut cfg);
    let mut backend = UdpBackend::connect(&server.addr.to_string()).unwrap();
    let mut ctrl = FnController::new("P + inverse dead-zone", p_control);
    let mut rec = Recorder::create(&out, TS).unwrap();
    let profile = Profile::parse_steps(steps).unwrap();
    let mut logs = Vec::new();
    let report = daq::run(&cfg, &mut ctrl, &mut backend, &profile, Some(&mut rec), &stop, &mut |m| {
        eprintln!("{name}: {m}");
        logs.push(m.to_string())
    })
    .unwrap();
    drop(rec);
    server.handle.join().unwrap();
    let rec = Recording::read_csv(&out).expect("the recording stays readable");
    let status = rec.extra.iter().find(|(n, _)| n == "status").unwrap().1.clone();
    let commands = read_command_log(&server.log);
    Outcome { report, rec, status, logs, commands }
}

/// Catch up to 1 s of host lateness and, for faults other than staleness, hold through up to 9
/// ticks without a sample (the 10th faults): a loaded machine descheduling the host or the endpoint must not
/// pre-empt the fault under test with an overrun or stale one. (In lockstep a late host makes
/// no sample stale: each command is answered, and the receive window counts from the send.)
fn tolerate_stalls(c: &mut HostConfig) {
    c.safety.max_stale_periods = 10;
    c.max_late = std::time::Duration::from_secs(1);
}

fn run_fault(name: &str, inj: Injection) -> Outcome {
    let first_stale_fault = match inj {
        // Sample n is tick n - 1's: with none after sample `after`, tick `after` holds and the next faults.
        Injection::Stop { after } => Some(after as u64 + 1),
        // Tick `from` - 1 misses sample `from` and holds, tick `from` is the second period without one.
        Injection::Late { from, .. } => Some(from as u64),
        _ => None,
    };
    let run = || {
        let tweak = |c: &mut HostConfig| match first_stale_fault {
            Some(_) => c.max_late = std::time::Duration::from_secs(1),
            None => tolerate_stalls(c),
        };
        run_with(name, "0.25@0", vec![inj], 200, OnFault::Stop, tweak, Arc::new(AtomicBool::new(false)))
    };
    match first_stale_fault {
        Some(first) => rerun_while_stalled(name, first, || run().with_stale_tick()),
        None => run(),
    }
}

/// The valve went to null at the fault tick and stayed there; everything before was enabled.
fn assert_nulled(o: &Outcome, kind: &str, ticks: std::ops::RangeInclusive<u64>, words: &str) {
    let f = o.report.fault.as_ref().unwrap_or_else(|| panic!("expected a {kind} fault: {:?}", o.report));
    assert_eq!(f.kind, kind, "{:?}", o.report);
    assert!(ticks.contains(&f.tick), "fault at tick {} not in {ticks:?}", f.tick);
    let k = f.tick as usize;
    // Recording: every row up to the fault, the fault row with u = 0 and its status.
    assert_eq!(o.rec.len(), k + 1, "stop mode ends at the fault tick");
    assert_eq!(o.rec.u[k], 0.0);
    assert_eq!(o.status[k], format!("fault:{kind}"));
    assert!(o.status[..k].iter().all(|s| s == "ok" || s == "stale"));
    assert!(o.rec.u[..k].iter().any(|&u| u != 0.0), "the loop was moving the valve before");
    // The endpoint: command seq k + 1 (sent at tick k) is null and not enabled; so is all after.
    let c = o.commands.iter().find(|c| c.seq == k as u32 + 1).expect("the fault tick's command arrived");
    assert_eq!(c.u, 0.0);
    assert_eq!(c.status & cmd::ENABLE, 0);
    assert!(o.commands.iter().filter(|c| c.seq > k as u32).all(|c| c.u == 0.0));
    assert!(o.commands.iter().filter(|c| c.seq >= 1 && c.seq <= k as u32).all(|c| c.status & cmd::ENABLE != 0));
    assert_ne!(o.commands.last().unwrap().status & cmd::FINAL, 0, "the last command is the final null");
    // One clear line.
    let lines: Vec<&String> = o.logs.iter().filter(|l| l.contains("FAULT")).collect();
    assert_eq!(lines.len(), 1, "{:?}", o.logs);
    assert!(lines[0].contains(words) && lines[0].contains("null"), "{}", lines[0]);
}

// In lockstep the sample with seq n is y(t_{n-1}): the endpoint's sample 51 is the host's tick 50.

#[test]
fn endpoint_stops_answering() {
    let o = run_fault("stop", Injection::Stop { after: 50 });
    // Tick 50 holds the previous position, tick 51 is two periods without a fresh sample.
    assert_nulled(&o, "stale", 51..=51, "no fresh sample for 2 periods");
    assert_eq!(o.status[50], "stale");
}

#[test]
fn endpoint_sends_nan() {
    let o = run_fault("nan", Injection::Nan { at: 51 });
    assert_nulled(&o, "not_finite", 50..=50, "NaN");
    assert!(o.rec.y[50].is_finite(), "the recording holds the last valid position");
}

#[test]
fn endpoint_sends_an_impossible_position() {
    let o = run_fault("range", Injection::OutOfRange { at: 51 });
    assert_nulled(&o, "out_of_stroke", 50..=50, "outside the stroke");
}

#[test]
fn endpoint_duplicates_a_frame() {
    let o = run_fault("dup", Injection::Duplicate { at: 51 });
    // Tick 50 normally sees both copies; on a loaded machine the second may arrive after tick 50
    // read its sample: then tick 51 is the first to hold the evidence.
    assert_nulled(&o, "duplicate", 50..=51, "duplicate sample sequence number 51");
}

#[test]
fn endpoint_reorders_frames() {
    let o = run_fault("reorder", Injection::Reorder { at: 51 });
    // Tick 50 misses sample 51 (held back); it arrives right after 52, normally before tick 51
    // (on a loaded machine possibly after tick 51 took 52: then tick 52 holds the evidence).
    assert_nulled(&o, "out_of_order", 51..=52, "sequence number 51 after 52");
}

#[test]
fn endpoint_answers_past_the_deadline() {
    let o = run_fault("late", Injection::Late { from: 51, ms: 25.0 });
    // Two periods without a fresh sample end at tick 51; on a loaded machine the host's own
    // wake-up can slip by one tick (the null still goes out on the tick the fault is seen).
    assert_nulled(&o, "stale", 51..=52, "no fresh sample");
}

#[test]
fn stuck_sensor_while_commanding_motion() {
    // Frozen from sample 56 (tick 55) while the controller drives the valve at 5 V towards 0.4 m.
    let o = run_with(
        "stuck",
        "0.1@0,0.4@0.5",
        vec![Injection::Stuck { from: 56 }],
        200,
        OnFault::Stop,
        |c| {
            c.safety.stuck_time = 0.2;
            tolerate_stalls(c);
        },
        Arc::new(AtomicBool::new(false)),
    );
    assert_nulled(&o, "stuck_sensor", 75..=75, "unchanged for 0.200 s");
}

#[test]
fn wait_mode_holds_null_and_keeps_recording() {
    let o = rerun_while_stalled("wait", 51, || {
        run_with(
            "wait",
            "0.25@0",
            vec![Injection::Stop { after: 50 }],
            100,
            OnFault::Wait,
            |c| c.max_late = std::time::Duration::from_secs(1),
            Arc::new(AtomicBool::new(false)),
        )
        .with_stale_tick()
    });
    let f = o.report.fault.as_ref().unwrap();
    assert_eq!((f.kind, f.tick), ("stale", 51));
    assert_eq!(o.report.ticks_run, 100);
    assert!(!o.report.completed);
    assert_eq!(o.rec.len(), 100);
    assert!(o.rec.u[51..].iter().all(|&u| u == 0.0));
    assert!(o.status[51..].iter().all(|s| s == "fault:stale"));
    let after: Vec<&Received> = o.commands.iter().filter(|c| c.seq > 51).collect();
    assert!(after.len() >= 49, "null was sent every period: {}", after.len());
    assert!(after.iter().all(|c| c.u == 0.0 && c.status & cmd::ENABLE == 0));
}

#[test]
fn interrupt_sends_null_and_stops() {
    let stop = Arc::new(AtomicBool::new(false));
    let s2 = stop.clone();
    let t = std::thread::spawn(move || {
        std::thread::sleep(std::time::Duration::from_millis(800));
        s2.store(true, Ordering::SeqCst);
    });
    let o = run_with("interrupt", "0.25@0", vec![], 1000, OnFault::Wait, tolerate_stalls, stop);
    t.join().unwrap();
    let f = o.report.fault.as_ref().unwrap();
    assert_eq!(f.kind, "interrupted");
    let k = f.tick as usize;
    assert_eq!(o.rec.len(), k + 1);
    assert_eq!(o.rec.u[k], 0.0);
    assert!(o.commands.iter().filter(|c| c.seq > k as u32).all(|c| c.u == 0.0));
}
