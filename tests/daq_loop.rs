//! The DAQ host's loop against a plant in process and against the virtual-rig endpoint over UDP
//! (loopback), compared with a plain closed loop written out here.

mod daq_support;

use std::sync::atomic::AtomicBool;

use approx::assert_relative_eq;
use daq_support::*;
use epa::daq::{self, FnController, HostConfig, Profile, Recorder, ServerMode, SimBackend, UdpBackend};
use epa::model::Plant;
use epa::recording::Recording;

fn profile() -> Profile {
    Profile::parse_steps("0.10@0,0.25@0.2,0.15@1.5").unwrap()
}

/// The closed loop with Gauss-Seidel timing, independent of the DAQ code: (r, u, y) per sample.
fn reference(n: usize) -> Vec<(f64, f64, f64)> {
    let prof = profile();
    let mut p = plant(0.1);
    (0..n)
        .map(|k| {
            let t = k as f64 * TS;
            let r = prof.at(t);
            let y = p.output();
            let u = p_control(t, r, y);
            p.step(u);
            (r, u, y)
        })
        .collect()
}

fn assert_same_loop(rec: &Recording, reference: &[(f64, f64, f64)]) {
    assert_eq!(rec.len(), reference.len());
    let r = rec.r.as_ref().expect("r column");
    for (k, &(rr, uu, yy)) in reference.iter().enumerate() {
        assert_eq!(rec.time[k], k as f64 * TS);
        assert_eq!((r[k], rec.u[k], rec.y[k]), (rr, uu, yy), "sample {k} differs");
    }
    let status = &rec.extra.iter().find(|(n, _)| n == "status").expect("status column").1;
    assert!(status.iter().all(|s| s == "ok"), "all samples fresh and valid");
}

/// The host loop against the Hammerstein plant in process, recorded: its report and recording.
fn run_on_sim(cfg: &HostConfig, ctrl: &mut dyn daq::LoopController) -> (daq::RunReport, Recording) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("rec.csv");
    let mut backend = SimBackend::new(Box::new(plant(0.1)), "Hammerstein");
    let mut rec = Recorder::create(&out, TS).unwrap();
    let report = daq::run(cfg, ctrl, &mut backend, &profile(), Some(&mut rec), &AtomicBool::new(false), &mut |m| {
        eprintln!("{m}")
    })
    .unwrap();
    drop(rec);
    (report, Recording::read_csv(&out).unwrap())
}

#[test]
fn sim_backend_as_fast_as_possible_reproduces_the_closed_loop_exactly() {
    let n = 300;
    let mut cfg = HostConfig::new(TS, n as u64);
    cfg.realtime = false;
    let mut ctrl = FnController::new("P + inverse dead-zone", p_control);
    let (report, rec) = run_on_sim(&cfg, &mut ctrl);
    assert!(report.completed, "{report:?}");
    assert_eq!(report.ticks_run, n as u64);
    let reference = reference(n);
    assert_same_loop(&rec, &reference);
    // The loop did something: it reached the first target.
    assert_relative_eq!(reference[140].2, 0.25, epsilon = 0.005);
}

#[test]
fn udp_endpoint_in_lockstep_reproduces_the_closed_loop_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("rec.csv");
    let n = 300;
    let server = spawn_server(dir.path(), "lockstep", 0.1, ServerMode::Lockstep, vec![]);
    let mut cfg = HostConfig::new(TS, n as u64);
    cfg.realtime = false;
    let mut backend = UdpBackend::connect(&server.addr.to_string()).unwrap();
    let mut ctrl = FnController::new("P + inverse dead-zone", p_control);
    let mut rec = Recorder::create(&out, TS).unwrap();
    let report =
        daq::run(&cfg, &mut ctrl, &mut backend, &profile(), Some(&mut rec), &AtomicBool::new(false), &mut |m| {
            eprintln!("{m}")
        })
        .unwrap();
    drop(rec);
    let sr = server.handle.join().unwrap();
    assert!(report.completed, "{report:?}");
    assert_eq!((report.stale_ticks, report.lost_samples, report.malformed_frames), (0, 0, 0));
    assert_same_loop(&Recording::read_csv(&out).unwrap(), &reference(n));
    // The endpoint saw the probe, one command per tick and the final null (sent three times; it
    // exits on the first).
    assert_eq!(sr.commands, n as u64 + 2);
    let log = read_command_log(&server.log);
    assert_eq!(log.len(), n + 2);
    assert_eq!(log[0].seq, 0);
    for (k, c) in log[1..=n].iter().enumerate() {
        assert_eq!(c.seq, k as u32 + 1);
    }
    assert_eq!(log[n + 1].u, 0.0);
}

#[test]
fn one_millisecond_period_in_real_time_and_over_udp() {
    // The toy plant resampled at 1 ms is a different plant, but the loop only has to run: every
    // tick taken and recorded (how close to its deadline is reported, and measured in `benches/`).
    let ts = 0.001;
    let n = 1000u64;
    let m = model();
    let profile = Profile::parse_steps("0.10@0,0.12@0.1").unwrap();
    let stop = AtomicBool::new(false);

    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("rt1ms.csv");
    let mut cfg = HostConfig::new(ts, n);
    cfg.realtime = true;
    cfg.max_late = std::time::Duration::from_secs(1); // a loaded machine's stall is caught up
    let mut backend = SimBackend::new(Box::new(epa::model::HammersteinSim::new(m.clone(), ts, 0.1)), "toy at 1 ms");
    let mut ctrl = FnController::new("P", p_control);
    let mut rec = Recorder::create(&out, ts).unwrap();
    let rt =
        daq::run(&cfg, &mut ctrl, &mut backend, &profile, Some(&mut rec), &stop, &mut |m| eprintln!("{m}")).unwrap();
    drop(rec);
    assert!(rt.completed, "{rt:?}");
    let t = &rt.timing;
    println!(
        "1 ms sim, real time: jitter p50 {:.1} µs p99 {:.1} µs max {:.1} µs, missed {} of {}",
        t.jitter.p50_us, t.jitter.p99_us, t.jitter.max_us, t.missed_deadlines, t.ticks
    );
    assert_eq!(t.ticks, n);
    let rec = Recording::read_csv(&out).unwrap();
    assert_eq!(rec.len(), n as usize);
    assert_relative_eq!(rec.ts(), ts, epsilon = 1e-12);

    // Over UDP, as fast as possible: the same numbers as in process.
    let mut cfg = HostConfig::new(ts, n);
    cfg.realtime = false;
    let mut s_cfg = epa::daq::ServerConfig::new("127.0.0.1:0".parse().unwrap());
    s_cfg.once = true;
    s_cfg.idle_exit = Some(std::time::Duration::from_secs(10));
    let server =
        epa::daq::RigServer::bind(s_cfg, Box::new(epa::model::HammersteinSim::new(m, ts, 0.1)), false).unwrap();
    let addr = server.local_addr().to_string();
    let h = std::thread::spawn(move || server.run(&AtomicBool::new(false), &mut |m| eprintln!("{m}")).unwrap());
    let mut backend = UdpBackend::connect(&addr).unwrap();
    let out2 = dir.path().join("udp1ms.csv");
    let mut rec2 = Recorder::create(&out2, ts).unwrap();
    let r2 =
        daq::run(&cfg, &mut ctrl, &mut backend, &profile, Some(&mut rec2), &stop, &mut |m| eprintln!("{m}")).unwrap();
    drop(rec2);
    h.join().unwrap();
    assert!(r2.completed, "{r2:?}");
    let rec2 = Recording::read_csv(&out2).unwrap();
    assert_eq!((rec2.u.clone(), rec2.y.clone()), (rec.u, rec.y));
}

#[test]
fn streaming_endpoint_in_real_time() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("stream.csv");
    let server = spawn_server(dir.path(), "stream", 0.1, ServerMode::Streaming, vec![]);
    let mut cfg = HostConfig::new(TS, 150);
    cfg.realtime = true;
    // Host and rig clocks are not synchronised, and either can be descheduled on a loaded
    // machine: hold up to 4 ticks (the 5th faults) and catch up to 1 s rather than fault.
    cfg.safety.max_stale_periods = 5;
    cfg.max_late = std::time::Duration::from_secs(1);
    let mut backend = UdpBackend::connect(&server.addr.to_string()).unwrap();
    let mut ctrl = FnController::new("P + inverse dead-zone", p_control);
    let mut rec = Recorder::create(&out, TS).unwrap();
    let profile = Profile::parse_steps("0.10@0,0.20@0.1").unwrap();
    let report = daq::run(&cfg, &mut ctrl, &mut backend, &profile, Some(&mut rec), &AtomicBool::new(false), &mut |m| {
        eprintln!("{m}")
    })
    .unwrap();
    drop(rec);
    server.handle.join().unwrap();
    assert!(report.completed, "{report:?}");
    // A sample delayed past the receive window makes a tick stale (held), counted here.
    println!("streaming: {} stale ticks of 150, {} lost", report.stale_ticks, report.lost_samples);
    let rec = Recording::read_csv(&out).unwrap();
    // The loop closes through the rig's own clock: the piston gets to the target.
    assert_relative_eq!(*rec.y.last().unwrap(), 0.20, epsilon = 0.003);
}

/// A controller that stalls the host for 600 ms at tick 50: the next tick starts ~590 ms late,
/// an overrun fault under a 300 ms limit (not the default 100 ms, which a loaded machine's own
/// stall could meet first). Under a 2 s limit the host catches the missed ticks up, and with a
/// plant in process the numbers are those of the plain closed loop.
#[test]
fn a_stalled_host_is_an_overrun_unless_the_limit_allows_it() {
    use std::time::Duration;
    assert_eq!(HostConfig::new(TS, 1).max_late, Duration::from_millis(100), "the default limit");
    let n = 100;
    let run_stalled = |max_late: Duration| {
        let mut cfg = HostConfig::new(TS, n as u64);
        cfg.realtime = true;
        cfg.max_late = max_late;
        let mut calls = 0u32;
        let mut ctrl = FnController::new("P, stalling once", move |t, r, y| {
            calls += 1;
            if calls == 51 {
                std::thread::sleep(Duration::from_millis(600));
            }
            p_control(t, r, y)
        });
        run_on_sim(&cfg, &mut ctrl)
    };

    let (report, rec) = run_stalled(Duration::from_millis(300));
    let f = report.fault.as_ref().expect("an overrun fault");
    assert_eq!((f.kind, f.tick), ("overrun", 51), "{report:?}");
    assert!(f.message.contains("after its deadline"), "{}", f.message);
    assert_eq!(rec.len(), 52);
    assert_eq!(rec.u[51], 0.0, "the valve went to null in the tick the lateness was seen");

    let (report, rec) = run_stalled(Duration::from_secs(2));
    assert!(report.completed, "{report:?}");
    assert!(report.timing.missed_deadlines >= 1, "{:?}", report.timing);
    assert!(report.timing.jitter.max_us > 500e3, "tick 51 started late: {:?}", report.timing.jitter);
    assert_same_loop(&rec, &reference(n));
}

/// Records every command on its way to the plant in process.
struct Logged {
    inner: SimBackend,
    sent: std::rc::Rc<std::cell::RefCell<Vec<daq::Command>>>,
}

impl daq::Backend for Logged {
    fn describe(&self) -> String {
        self.inner.describe()
    }
    fn start(&mut self, ts: f64) -> Result<daq::Sample, daq::DaqError> {
        self.inner.start(ts)
    }
    fn send(&mut self, cmd: &daq::Command) -> Result<(), daq::DaqError> {
        self.sent.borrow_mut().push(*cmd);
        self.inner.send(cmd)
    }
    fn receive(
        &mut self,
        wait: Option<daq::backend::WaitFor>,
        out: &mut Vec<daq::backend::Received>,
    ) -> Result<(), daq::DaqError> {
        self.inner.receive(wait, out)
    }
}

/// A panic inside the loop, from the controller (a bug) or from the log (eprintln! to a terminal
/// that is gone), still leaves the valve at null: the final null commands go out, numbered after
/// the last command sent, before the panic continues to the caller.
#[test]
fn a_panic_in_the_loop_still_sends_the_final_null() {
    type Ctrl = Box<dyn Fn(f64, f64, f64) -> f64>;
    let cases: [(&str, Ctrl, bool); 2] = [
        ("controller", Box::new(|t, r, y| if t >= 0.3 - 1e-9 { panic!("a bug") } else { p_control(t, r, y) }), false),
        ("log", Box::new(|t, r, y| if t >= 0.2 - 1e-9 { f64::NAN } else { p_control(t, r, y) }), true),
    ];
    for (what, law, log_panics) in cases {
        let sent = std::rc::Rc::new(std::cell::RefCell::new(Vec::new()));
        let mut backend = Logged { inner: SimBackend::new(Box::new(plant(0.1)), "Hammerstein"), sent: sent.clone() };
        let mut ctrl = FnController::new("P", law);
        let cfg = HostConfig::new(TS, 100);
        let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            daq::run(&cfg, &mut ctrl, &mut backend, &profile(), None, &AtomicBool::new(false), &mut |m| {
                if log_panics {
                    panic!("failed printing to stderr: {m}");
                }
            })
        }));
        assert!(outcome.is_err(), "{what}: the panic reaches the caller");
        let sent = sent.borrow();
        let last_enabled = sent.iter().rposition(|c| c.status & daq::protocol::cmd::ENABLE != 0).unwrap();
        let tail = &sent[last_enabled + 1..];
        assert_eq!(tail.len(), 3, "{what}: three final commands after the last enabled one: {tail:?}");
        for c in tail {
            assert!(c.status & daq::protocol::cmd::FINAL != 0 && c.u == 0.0, "{what}: {c:?}");
            assert_eq!(c.seq, sent[last_enabled].seq + 1, "{what}: numbered after the last command sent");
        }
        // The controller panicked at tick 30 (t = 0.3 s); the NaN came at tick 20, and its fault's
        // log line panicked before that tick's command went out.
        assert_eq!(sent[last_enabled].seq, if log_panics { 20 } else { 30 }, "{what}");
    }
}
