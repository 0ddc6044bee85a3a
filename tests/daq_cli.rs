//! `epa daq` and `epa rig-server` as processes on loopback: the in-process loop reproduced
//! exactly, real time over UDP against the simulation, faults, signals, usage errors.

mod daq_support;

use std::path::Path;
use std::process::{Command, Output};

use daq_support::*;
use epa::control::{closed_loop, step_metrics, Controller, ControllerSpec, Mode};
use epa::daq::protocol::cmd;
use epa::daq::Profile;
use epa::recording::Recording;
use epa::rig::{Effects, Rig, RigConfig};

fn daq(args: &[&str]) -> Output {
    Command::new(EPA).arg("daq").args(args).output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn timing_json(out: &Path) -> serde_json::Value {
    let p = epa::daq::timing_path(out);
    serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap()
}

const STEPS: &str = "0.25@0,0.35@1,0.25@5";

#[test]
fn sim_fast_reproduces_the_native_closed_loop_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let model = write_rig_model(dir.path());
    let out = dir.path().join("rec.csv");
    let o = daq(&[
        "--native",
        model.to_str().unwrap(),
        "--mode",
        "FFIDZ",
        "--backend",
        "sim",
        "--seed",
        "7",
        "--steps",
        STEPS,
        "--duration",
        "6",
        "--fast",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let rec = Recording::read_csv(&out).unwrap();

    // The same loop through epa::control::closed_loop.
    let spec = ControllerSpec { mode: Mode::Ffidz, ..Default::default() };
    let mut ctrl = Controller::new(&rig_model(), &spec, TS).unwrap();
    let mut rig = Rig::new(&RigConfig::default(), &Effects::none(), 7).unwrap();
    let r = Profile::parse_steps(STEPS).unwrap().sample(TS, 600);
    let reference = closed_loop(&mut rig, &mut ctrl, &r);
    assert_eq!(rec.len(), reference.len());
    assert_eq!(rec.time, reference.time);
    assert_eq!(rec.r, reference.r);
    assert_eq!(rec.u, reference.u);
    assert_eq!(rec.y, reference.y);
    assert!(status_col(&rec).iter().all(|s| s == "ok"));
    let j = timing_json(&out);
    assert_eq!(j["completed"], true);
    assert_eq!(j["timing"]["mode"], "fast");
    assert_eq!(j["recording_error"], serde_json::Value::Null, "the recording is complete");
    assert_eq!((&j["safety"]["u_max"], &j["safety"]["stuck_u"]), (&5.0.into(), &2.5.into()));

    // A lower --u-max takes the stuck-sensor threshold down with it (half of it), so that check
    // stays on; an explicit --stuck-u above --u-max is refused (usage_errors_exit_2).
    let low = dir.path().join("low.csv");
    let (m, l) = (model.to_str().unwrap(), low.to_str().unwrap());
    let o = daq(&["--native", m, "--backend", "sim", "--steps", STEPS, "--fast", "--u-max", "2", "--out", l]);
    assert!(o.status.success(), "{}", stderr(&o));
    let j = timing_json(&low);
    assert_eq!((&j["safety"]["u_max"], &j["safety"]["stuck_u"]), (&2.0.into(), &1.0.into()));
}

#[test]
fn udp_in_real_time_matches_the_simulation() {
    let dir = tempfile::tempdir().unwrap();
    let model = write_rig_model(dir.path());
    let (sim, net) = (dir.path().join("sim.csv"), dir.path().join("udp.csv"));
    let common = ["--native", model.to_str().unwrap(), "--steps", STEPS, "--duration", "10"];
    let o = daq(&[&common[..], &["--backend", "sim", "--fast", "--out", sim.to_str().unwrap()]].concat());
    assert!(o.status.success(), "{}", stderr(&o));

    let server = start_rig_server(dir.path(), "rt", &[]);
    let backend = format!("udp:{}", server.addr);
    // A shared CI machine can deschedule the endpoint or the host itself (160 ms seen): hold up to
    // 9 ticks without a sample (the 10th faults) and catch up to 1 s of lateness rather than
    // fault. The comparison below is exact up to the first stale tick and within tolerance after
    // it; a hold of several ticks during a step may exceed that tolerance, a louder failure
    // than a fault would have been, but a rarer one.
    let rt = ["--period", "0.01", "--realtime", "--max-stale", "10", "--max-late", "1", "--out", net.to_str().unwrap()];
    let o = daq(&[&common[..], &["--backend", &backend], &rt[..]].concat());
    let log = server.finish();
    assert!(o.status.success(), "{}", stderr(&o));
    println!("{}", String::from_utf8_lossy(&o.stdout));

    let (a, b) = (Recording::read_csv(&sim).unwrap(), Recording::read_csv(&net).unwrap());
    assert_eq!((a.len(), b.len()), (1000, 1000));
    let same = assert_identical_until_first_stale(&a, &b);
    println!("identical to the simulation for {same} of 1000 samples (then a stale tick)");
    // After a stale tick (the previous position held for a tick or a few, on a loaded machine)
    // the two part a little: both steps' figures within 2 periods / 0.2 mm / 1 % of the simulation.
    for (t_step, r_final, end) in [(1.0, 0.35, 500), (5.0, 0.25, 1000)] {
        let k0 = (t_step / TS) as usize - 1;
        let ma = step_metrics(&a.time[k0..end], &a.y[k0..end], r_final, t_step).unwrap();
        let mb = step_metrics(&b.time[k0..end], &b.y[k0..end], r_final, t_step).unwrap();
        println!("step at {t_step} s: sim {ma:?}\n                 udp {mb:?}");
        // The loop moves (how well is the controller's business, not the DAQ host's).
        assert!(ma.rise_s.is_finite() && ma.rise_s < 1.0, "{ma:?}");
        // NaN (e.g. not settled in the window) must be NaN on both sides.
        let close = |x: f64, y: f64, tol: f64| (x.is_nan() && y.is_nan()) || (x - y).abs() <= tol;
        assert!(close(ma.rise_s, mb.rise_s, 2.0 * TS), "rise {} vs {}", ma.rise_s, mb.rise_s);
        assert!(close(ma.settling_s, mb.settling_s, 2.0 * TS), "settling {} vs {}", ma.settling_s, mb.settling_s);
        assert!(close(ma.sse_mm, mb.sse_mm, 0.2), "sse {} vs {}", ma.sse_mm, mb.sse_mm);
        assert!(
            close(ma.overshoot_pct, mb.overshoot_pct, 1.0),
            "overshoot {} vs {}",
            ma.overshoot_pct,
            mb.overshoot_pct
        );
    }
    let j = timing_json(&net);
    let t = &j["timing"];
    let f = |k: &str, q: &str| t[k][q].as_f64().unwrap();
    println!(
        "jitter p50 {} µs p99 {} µs max {} µs; compute p50 {} µs p99 {} µs max {} µs; missed {}",
        f("jitter", "p50_us"),
        f("jitter", "p99_us"),
        f("jitter", "max_us"),
        f("compute", "p50_us"),
        f("compute", "p99_us"),
        f("compute", "max_us"),
        t["missed_deadlines"]
    );
    // The timing figures are reported, not judged: a test shares 2 cores with the rest of the
    // suite, and speed belongs in `benches/`. Their quantiles are tested in src/daq/timing.rs.
    assert_eq!(t["ticks"], 1000);
    // The relaxed limits are on record beside the recording; the others are the defaults.
    assert_eq!((&j["safety"]["max_stale_periods"], &j["max_late_s"]), (&10.into(), &1.0.into()));
    assert_eq!((&j["safety"]["u_max"], &j["safety"]["slew"]), (&5.0.into(), &serde_json::Value::Null));
    // The endpoint got the probe, 1000 commands and the final null.
    assert_eq!(log.len(), 1002);
    assert!(log[1..=1000].iter().all(|c| c.status & cmd::ENABLE != 0));
    assert_ne!(log[1001].status & cmd::FINAL, 0);
}

#[test]
fn rig_server_faults_stop_the_valve_with_exit_code_1() {
    let dir = tempfile::tempdir().unwrap();
    let model = write_rig_model(dir.path());
    // Tick k reads sample k + 1 (the probe's answer is sample 1): after stop@80 tick 80 holds
    // the position and tick 81 faults, or with --max-stale 5, ticks 80–83 hold and 84 faults.
    // Only the late fault needs the wall clock; --fast waits up to 500 ms for each sample, so a
    // loaded machine cannot turn the others into an earlier stale fault.
    for (fault, kind, tick, max_stale, pace) in [
        ("stop@80", "stale", 81, "2", "--fast"),
        ("stop@80", "stale", 84, "5", "--fast"),
        ("nan@81", "not_finite", 80, "2", "--fast"),
        ("late@81:30", "stale", 81, "2", "--realtime"),
    ] {
        let name = format!("{kind}{max_stale}");
        let out = dir.path().join(format!("{name}.csv"));
        let run = || {
            let server = start_rig_server(dir.path(), &name, &["--fault", fault]);
            let backend = format!("udp:{}", server.addr);
            let o = daq(&[
                "--native",
                model.to_str().unwrap(),
                "--backend",
                &backend,
                "--steps",
                "0.25@0,0.35@0.2",
                "--max-stale",
                max_stale,
                "--max-late", // a late host makes no sample stale in lockstep: catch up, not fault
                "1",
                pace,
                "--out",
                out.to_str().unwrap(),
                "--overwrite", // a stalled machine's run is repeated into the same file
            ]);
            let log = server.finish();
            let stale_at = Recording::read_csv(&out)
                .ok()
                .filter(|rec| status_col(rec).last().is_some_and(|s| s == "fault:stale"))
                .map(|rec| rec.len() as u64 - 1);
            ((o, log), stale_at)
        };
        // The expected tick of a stale fault is the first the injection can fault at. Only a
        // real-time run can meet a machine's stall first; in --fast an early fault is the host's.
        let stall_possible = kind == "stale" && pace == "--realtime";
        let (o, log) = if stall_possible { rerun_while_stalled(&name, tick as u64, run) } else { run().0 };
        assert_eq!(o.status.code(), Some(1), "{fault}: {}", stderr(&o));
        let err = stderr(&o);
        let line =
            err.lines().find(|l| l.contains("FAULT")).unwrap_or_else(|| panic!("{fault}: no fault line in {err}"));
        assert!(line.contains("valve set to null"), "{line}");
        let rec = Recording::read_csv(&out).expect("recording readable after a fault");
        let st = status_col(&rec);
        assert_eq!(rec.len(), tick + 1, "{fault}: {err}");
        assert_eq!(st[tick], format!("fault:{kind}"));
        assert_eq!(rec.u[tick], 0.0);
        let c = log.iter().find(|c| c.seq == tick as u32 + 1).unwrap();
        assert!(c.u == 0.0 && c.status & cmd::ENABLE == 0, "{fault}: {c:?}");
        let j = timing_json(&out);
        assert_eq!(j["fault"]["kind"], kind);
        assert_eq!(j["safety"]["max_stale_periods"].to_string(), max_stale, "the limit is on record");
        let late_limit = if pace == "--fast" { serde_json::Value::Null } else { 1.0.into() };
        assert_eq!(j["max_late_s"], late_limit, "{pace}: a lateness limit applies in real time only");
    }
}

/// `epa daq … 2>&1 | tee log`, and tee dies (Ctrl-C reaches it too): the host's stderr is a pipe
/// with no reader. Its fault line must not end the process (SIGPIPE) before the valve is at null:
/// the fault row, the final null and the timing file are all there.
#[cfg(unix)]
#[test]
fn a_closed_stderr_does_not_stop_the_null() {
    let dir = tempfile::tempdir().unwrap();
    let model = write_rig_model(dir.path());
    let out = dir.path().join("closed.csv");
    let server = start_rig_server(dir.path(), "closed", &["--fault", "stop@80"]);
    let backend = format!("udp:{}", server.addr);
    let mut child = Command::new(EPA)
        .args(["daq", "--native", model.to_str().unwrap(), "--backend", &backend, "--steps", "0.25@0,0.35@0.1"])
        .args(["--fast", "--out", out.to_str().unwrap()])
        .stderr(std::process::Stdio::piped())
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    drop(child.stderr.take()); // the reader is gone before the host writes a line
    let status = child.wait().unwrap();
    let log = server.finish();
    let rec = Recording::read_csv(&out).expect("the recording is complete");
    let k = rec.len() - 1;
    assert_eq!((status_col(&rec)[k].as_str(), rec.u[k]), ("fault:stale", 0.0), "{status:?}");
    assert_ne!(log.last().unwrap().status & cmd::FINAL, 0, "the final null went out: {status:?}");
    assert_eq!(timing_json(&out)["fault"]["kind"], "stale");
}

#[cfg(unix)]
#[test]
fn sigterm_sends_null_and_sigkill_loses_at_most_100_ms() {
    let dir = tempfile::tempdir().unwrap();
    let model = write_rig_model(dir.path());
    for signal in ["TERM", "KILL"] {
        let out = dir.path().join(format!("{signal}.csv"));
        let server = start_rig_server(dir.path(), signal, &["--idle-exit", "1"]);
        let backend = format!("udp:{}", server.addr);
        let child = Command::new(EPA)
            .args([
                "daq",
                "--native",
                model.to_str().unwrap(),
                "--backend",
                &backend,
                "--steps",
                "0.25@0,0.35@0.2",
                "--duration",
                "30",
                "--max-stale",
                "10",
                "--max-late",
                "1",
                "--out",
                out.to_str().unwrap(),
            ])
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        std::thread::sleep(std::time::Duration::from_millis(1500));
        let st = Command::new("kill").args([&format!("-{signal}"), &child.id().to_string()]).status().unwrap();
        assert!(st.success());
        let o = child.wait_with_output().unwrap();
        let rec = Recording::read_csv(&out).expect("recording readable after a signal");
        let mut server = server;
        let _ = server.child.wait();
        let log = read_command_log(&server.log);
        let last_tick_cmd = log.iter().filter(|c| c.status & cmd::FINAL == 0).map(|c| c.seq).max().unwrap();
        if signal == "TERM" {
            assert_eq!(o.status.code(), Some(1));
            assert!(stderr(&o).contains("interrupted"), "{}", stderr(&o));
            let k = rec.len() - 1;
            assert_eq!(status_col(&rec)[k], "fault:interrupted");
            assert_eq!(rec.u[k], 0.0);
            assert_ne!(log.last().unwrap().status & cmd::FINAL, 0, "final null sent");
            assert_eq!(log.iter().filter(|c| c.seq == k as u32 + 1).map(|c| c.u).next(), Some(0.0));
        } else {
            // Rows for ticks up to last_tick_cmd - 1 were computed; at most 10 (100 ms) unflushed.
            let computed = last_tick_cmd as usize;
            assert!(rec.len() + 10 >= computed && rec.len() <= computed, "{} rows, {computed} ticks", rec.len());
        }
    }
}

/// A recording is streamed into place, so an existing one would be truncated as the run starts:
/// it is refused, empty or not (exit 2, before the rig moves), the file and its sidecar left as
/// they were; `--overwrite` replaces both.
#[test]
fn an_existing_recording_is_kept_unless_overwrite_is_given() {
    let dir = tempfile::tempdir().unwrap();
    let model = write_rig_model(dir.path());
    let out = dir.path().join("rec.csv");
    let sidecar = epa::daq::timing_path(&out);
    let (m, o) = (model.to_str().unwrap(), out.to_str().unwrap());
    let args =
        ["--native", m, "--backend", "sim", "--steps", "0.25@0,0.3@0.2", "--duration", "1", "--fast", "--out", o];
    for old in ["yesterday's run on the rig\n", ""] {
        std::fs::write(&out, old).unwrap();
        std::fs::write(&sidecar, "{\"yesterday\": true}\n").unwrap();
        let r = daq(&args);
        assert_eq!(r.status.code(), Some(2), "{old:?}: {}", stderr(&r));
        assert!(stderr(&r).contains("rec.csv") && stderr(&r).contains("--overwrite"), "{}", stderr(&r));
        assert_eq!(std::fs::read_to_string(&out).unwrap(), old, "the old recording is kept");
        assert_eq!(std::fs::read_to_string(&sidecar).unwrap(), "{\"yesterday\": true}\n", "and its sidecar");
    }
    let r = daq(&[&args[..], &["--overwrite"]].concat());
    assert!(r.status.success(), "{}", stderr(&r));
    assert_eq!(Recording::read_csv(&out).unwrap().len(), 100, "1 s at Ts = 0.01 s");
    assert_eq!(timing_json(&out)["completed"], true, "the sidecar is the new run's");
}

#[test]
fn usage_errors_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let model = write_rig_model(dir.path());
    let out = dir.path().join("x.csv");
    let m = model.to_str().unwrap();
    let o = out.to_str().unwrap();
    for (args, words) in [
        (vec!["--native", m, "--steps", "0.25@zero", "--out", o], "time is not a number"),
        (vec!["--native", m, "--steps", "0.25@0", "--backend", "tcp:1", "--out", o], "expected sim or udp"),
        (vec!["--native", m, "--steps", "0.9@0", "--out", o], "outside the stroke"),
        (vec!["--native", m, "--steps", "0.25@0", "--period", "0.001", "--out", o], "sampled at Ts = 0.01"),
        (vec!["--native", m, "--out", o], "--profile"),
        (vec!["--native", m, "--steps", "0.25@0", "--stuck-time", "NaN", "--out", o], "--stuck-time"),
        (vec!["--native", m, "--steps", "0.25@0", "--stuck-time", "-1", "--out", o], "--stuck-time"),
        (vec!["--native", m, "--steps", "0.25@0", "--stuck-u", "NaN", "--out", o], "--stuck-u"),
        (vec!["--native", m, "--steps", "0.25@0", "--max-stale", "0", "--out", o], "expected 1 to 100 periods"),
        (vec!["--native", m, "--steps", "0.25@0", "--max-stale", "101", "--out", o], "at most 1 s"),
        (vec!["--native", m, "--steps", "0.25@0", "--max-late", "0", "--out", o], "--max-late"),
        (
            vec!["--native", m, "--steps", "0.25@0", "--u-max", "2", "--stuck-u", "2.5", "--out", o],
            "--stuck-u 2.5 V is above --u-max 2 V",
        ),
        (vec!["--native", m, "--steps", "0.25@0", "--max-late", "NaN", "--out", o], "--max-late"),
        (vec!["--native", m, "--steps", "0.25@0", "--out", dir.path().to_str().unwrap()], "is a directory"),
    ] {
        let r = daq(&args);
        assert_eq!(r.status.code(), Some(2), "{args:?}: {}", stderr(&r));
        assert!(stderr(&r).contains(words), "{args:?}: {}", stderr(&r));
    }
    let bad = dir.path().join("bad.txt");
    std::fs::write(&bad, "0 0.25\n1 0.3 extra\n").unwrap();
    let r = daq(&["--native", m, "--profile", bad.to_str().unwrap(), "--out", o]);
    assert_eq!(r.status.code(), Some(2));
    assert!(stderr(&r).contains("line 2"), "{}", stderr(&r));
    // The default FMU path resolves from the repository's root: from elsewhere the message says so.
    let r = Command::new(EPA).current_dir(dir.path()).args(["daq", "--steps", "0.25@0", "--out", o]).output().unwrap();
    assert_eq!(r.status.code(), Some(2));
    let here = format!("target/fmu/EpaController.fmu (relative to {})", dir.path().display());
    assert!(stderr(&r).contains(&here) && stderr(&r).contains("--fmu"), "{}", stderr(&r));
    let r = Command::new(EPA).args(["rig-server", "--listen", "10.1.2.3:5555"]).output().unwrap();
    assert_eq!(r.status.code(), Some(2));
    assert!(stderr(&r).contains("loopback"), "{}", stderr(&r));
    let r = Command::new(EPA).args(["rig-server", "--listen", "127.0.0.1:0", "--fault", "boom@3"]).output().unwrap();
    assert_eq!(r.status.code(), Some(2));
}

#[test]
fn period_mismatch_with_the_endpoint_is_refused_before_anything_moves() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("m1.json");
    epa::model::ModelFile::new(&rig_model(), 0.001).save(&model).unwrap();
    let server = start_rig_server(dir.path(), "mismatch", &["--idle-exit", "1"]);
    let out = dir.path().join("x.csv");
    // An earlier run's timing file beside the new recording's name: it must not outlive this run.
    let earlier = epa::daq::timing_path(&out);
    std::fs::write(&earlier, "{\"completed\": true}\n").unwrap();
    let backend = format!("udp:{}", server.addr);
    let o = daq(&[
        "--native",
        model.to_str().unwrap(),
        "--backend",
        &backend,
        "--steps",
        "0.25@0",
        "--out",
        out.to_str().unwrap(),
    ]);
    let mut server = server;
    let _ = server.child.wait();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("10000 µs but the host period is 1000 µs"), "{}", stderr(&o));
    let log = read_command_log(&server.log);
    assert!(log.iter().all(|c| c.status & cmd::ENABLE == 0), "no enabled command was sent: {log:?}");
    // Refused before the first tick: no header-only recording is left to block a retry, and the
    // earlier timing file is gone.
    assert!(!out.exists(), "a recording without a row was left");
    assert!(!earlier.exists(), "the earlier run's timing file was left beside the new recording's name");
}
