//! `epa cosim` end to end on the minimal C FMUs, through the built binary.

#[path = "../benches/c_fmu/mod.rs"]
mod c_fmu;

use approx::assert_relative_eq;
use std::process::{Command, Output};

fn epa(args: &[&str], cwd: &std::path::Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_epa")).args(args).current_dir(cwd).output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

const LOOP: [&str; 8] =
    ["cosim", "--fmu", "CController.fmu", "--fmu", "CPlant.fmu", "--connect", "CPlant.y=CController.y", "--connect"];

fn loop_args<'a>(extra: &[&'a str]) -> Vec<&'a str> {
    let mut v: Vec<&str> = LOOP.to_vec();
    v.push("CController.u -> CPlant.u");
    v.extend_from_slice(extra);
    v
}

#[test]
fn closed_loop_to_csv_matches_the_closed_form() {
    let d = tempfile::tempdir().unwrap();
    c_fmu::build_pair(d.path()).unwrap();
    let o = epa(
        &loop_args(&[
            "--input",
            "CController.r=step:0.1@0.5",
            "--param",
            "CController.Kp=0.6",
            "--stop",
            "3",
            "--out",
            "loop.csv",
        ]),
        d.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("300 steps"), "{}", stderr(&o));
    let mut rd = csv::Reader::from_path(d.path().join("loop.csv")).unwrap();
    assert_eq!(rd.headers().unwrap().iter().collect::<Vec<_>>(), ["time", "r", "u", "y"]);
    let rows: Vec<Vec<f64>> = rd.records().map(|r| r.unwrap().iter().map(|x| x.parse().unwrap()).collect()).collect();
    assert_eq!(rows.len(), 301);
    // y(k) = 0.1 (1 − 0.7^(k−50)) after the step at k = 50 (b = 0.5, Kp = 0.6, y0 = 0).
    for (k, row) in rows.iter().enumerate() {
        let y = if k < 50 { 0.0 } else { 0.1 * (1.0 - 0.7f64.powi(k as i32 - 50)) };
        assert_relative_eq!(row[0], k as f64 * 0.01, epsilon = 1e-12);
        assert_relative_eq!(row[3], y, epsilon = 1e-13);
    }
}

#[test]
fn jacobi_scheme_and_json_summary() {
    let d = tempfile::tempdir().unwrap();
    c_fmu::build_pair(d.path()).unwrap();
    let o = epa(
        &loop_args(&["--input", "CController.r=1", "--scheme", "jacobi", "--stop", "0.1", "--out", "j.csv", "--json"]),
        d.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let doc: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(doc["steps"], 10);
    assert_eq!(doc["scheme"], "Jacobi");
    assert_eq!(doc["columns"], serde_json::json!(["time", "r", "u", "y"]));
    // One sample of delay: u(k) = Kp (r − y(k−1)) with Kp = 1.
    let text = std::fs::read_to_string(d.path().join("j.csv")).unwrap();
    let rows: Vec<Vec<f64>> =
        text.lines().skip(1).map(|l| l.split(',').map(|x| x.parse().unwrap()).collect()).collect();
    for k in 1..rows.len() {
        assert_relative_eq!(rows[k][2], 1.0 - rows[k - 1][3], epsilon = 1e-14);
    }
}

#[test]
fn record_selects_columns_and_csv_goes_to_stdout() {
    let d = tempfile::tempdir().unwrap();
    c_fmu::build_pair(d.path()).unwrap();
    let o = epa(&loop_args(&["--stop", "0.02", "--record", "CPlant.n_steps"]), d.path());
    // n_steps is an Integer: recording is Real-only, a usage error.
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("only Real variables are recorded"), "{}", stderr(&o));
    let o = epa(&loop_args(&["--stop", "0.02", "--record", "CPlant.y", "--record", "CController.Kp"]), d.path());
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8(o.stdout).unwrap();
    assert_eq!(text.lines().next(), Some("time,CPlant.y,CController.Kp"));
    assert_eq!(text.lines().count(), 4);
}

#[test]
fn exit_codes_name_the_problem() {
    let d = tempfile::tempdir().unwrap();
    c_fmu::build_pair(d.path()).unwrap();
    let cases: Vec<(Vec<&str>, i32, &str)> = vec![
        (vec!["cosim", "--fmu", "missing.fmu"], 2, "missing.fmu: cannot read FMU"),
        (loop_args(&["--connect", "CPlant.yy=CController.y", "--stop", "1"]), 2, "no variable named 'yy'"),
        (loop_args(&["--input", "CController.r=step:x@1"]), 2, "'x' is not a finite number"),
        (loop_args(&["--param", "CController.mode=abc"]), 2, "CController.mode=abc"),
        // An output the FMU computes: refused by the importer, by FMI 2.0's rules, before any call.
        (
            loop_args(&["--param", "CController.u=1"]),
            2,
            "'CController.u=1': is an output computed by the FMU (initial=\"calculated\")",
        ),
        (loop_args(&["--scheme", "newton"]), 2, "unknown scheme"),
        (
            loop_args(&["--step", "0.015", "--stop", "1"]),
            1,
            "communication step size 0.015 is not a multiple of Ts = 0.01",
        ),
        (vec!["cosim", "--loop", "--fmu-dir", "nowhere"], 2, "nowhere/EpaController.fmu (relative to"),
        (vec!["cosim"], 2, "no FMU given"),
    ];
    for (args, code, needle) in cases {
        let o = epa(&args, d.path());
        assert_eq!(o.status.code(), Some(code), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(needle), "{args:?}: {}", stderr(&o));
    }
}

/// `--fmu NAME=PATH` names instances, so one FMU can be used twice (a Jacobi ring of two
/// P controllers: uA(k) = 1 − uB(k−1), uB(k) = −uA(k−1)).
#[test]
fn named_instances_of_one_fmu() {
    let d = tempfile::tempdir().unwrap();
    c_fmu::build_pair(d.path()).unwrap();
    let args = [
        "cosim",
        "--fmu",
        "A=CController.fmu",
        "--fmu",
        "B=CController.fmu",
        "--connect",
        "A.u=B.y",
        "--connect",
        "B.u=A.y",
        "--input",
        "A.r=1",
        "--input",
        "B.r=0",
        "--scheme",
        "jacobi",
        "--stop",
        "0.05",
    ];
    let o = epa(&args, d.path());
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8(o.stdout).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("time,A.r,B.r,A.u,B.u"));
    let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|x| x.parse().unwrap()).collect()).collect();
    assert_eq!(rows.len(), 6);
    for k in 1..rows.len() {
        assert_eq!(rows[k][3], 1.0 - rows[k - 1][4]);
        assert_eq!(rows[k][4], -rows[k - 1][3]);
    }
    // Gauss-Seidel refuses the same ring: an algebraic loop (exit 2, names the cycle).
    let gs: Vec<&str> = args.iter().copied().filter(|a| *a != "--scheme" && *a != "jacobi").collect();
    let o = epa(&gs, d.path());
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("algebraic loop"), "{}", stderr(&o));
}

/// A run that fails halfway (here at its first step) leaves an existing output file as it was:
/// the CSV goes to a temporary file that only replaces the output once the run is complete.
#[test]
fn a_failed_run_leaves_the_existing_output_as_it_was() {
    let d = tempfile::tempdir().unwrap();
    c_fmu::build_pair(d.path()).unwrap();
    let ok = epa(&loop_args(&["--stop", "1", "--out", "loop.csv"]), d.path());
    assert_eq!(ok.status.code(), Some(0), "{}", stderr(&ok));
    let before = std::fs::read(d.path().join("loop.csv")).unwrap();
    assert!(before.len() > 1000);
    let failed = epa(&loop_args(&["--step", "0.015", "--stop", "1", "--out", "loop.csv"]), d.path());
    assert_eq!(failed.status.code(), Some(1), "{}", stderr(&failed));
    assert_eq!(std::fs::read(d.path().join("loop.csv")).unwrap(), before, "the earlier output is intact");
    let left: Vec<_> = std::fs::read_dir(d.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp"))
        .collect();
    assert!(left.is_empty(), "temporary files left: {left:?}");
}

/// A third FMU from another toolchain in the loop, the way a vendor's valve model joins a
/// co-simulation: CValve (a spool lag τ u̇ = u_cmd − u on its own 1 ms step, output a state)
/// between the P controller and the integrator. Its default step differs from the others', so
/// the master asks for `--step`; with it, the loop follows the recurrence of the exact
/// zero-order-hold discretisation: x(k+1) = u(k) + (x(k) − u(k)) e^(−Ts/τ), y(k+1) = y(k) + b x(k)
/// (τ = 0: the valve passes the command on one sample later). A negative τ is refused.
#[test]
fn a_valve_fmu_with_its_own_step_joins_the_loop() {
    let d = tempfile::tempdir().unwrap();
    c_fmu::build_pair(d.path()).unwrap();
    c_fmu::build_fmu(d.path(), c_fmu::VALVE).unwrap();
    let args = |tau: &'static str, extra: &[&'static str]| {
        let mut v = vec![
            "cosim",
            "--fmu",
            "CController.fmu",
            "--fmu",
            "CValve.fmu",
            "--fmu",
            "CPlant.fmu",
            "--connect",
            "CPlant.y=CController.y",
            "--connect",
            "CController.u=CValve.u_cmd",
            "--connect",
            "CValve.u=CPlant.u",
            "--input",
            "CController.r=step:0.1@0.5",
            "--param",
            "CController.Kp=0.6",
            "--param",
            tau,
            "--stop",
            "3",
        ];
        v.extend_from_slice(extra);
        v
    };
    let o = epa(&args("CValve.tau=0.02", &[]), d.path());
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("CValve has 0.001 s): give --step"), "{}", stderr(&o));
    let o = epa(&args("CValve.tau=-0.01", &["--step", "0.01", "--out", "bad.csv"]), d.path());
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o)); // a parameter the FMU refuses: input error
    assert!(stderr(&o).contains("tau must be >= 0, got -0.01"), "{}", stderr(&o));

    let mut peaks = Vec::new();
    for (param, tau) in [("CValve.tau=0.02", 0.02), ("CValve.tau=0", 0.0)] {
        let o = epa(&args(param, &["--step", "0.01", "--out", "loop.csv"]), d.path());
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(stderr(&o).contains("order CValve -> CPlant -> CController"), "{}", stderr(&o));
        let mut rd = csv::Reader::from_path(d.path().join("loop.csv")).unwrap();
        assert_eq!(rd.headers().unwrap().iter().collect::<Vec<_>>(), ["time", "r", "CController.u", "CValve.u", "y"]);
        let rows: Vec<Vec<f64>> =
            rd.records().map(|r| r.unwrap().iter().map(|x| x.parse().unwrap()).collect()).collect();
        assert_eq!(rows.len(), 301);

        let (kp, b) = (0.6, 0.5);
        let decay = if tau > 0.0 { (-0.01f64 / tau).exp() } else { 0.0 };
        let (mut x, mut y) = (0.0, 0.0);
        for (k, row) in rows.iter().enumerate() {
            let r = if k < 50 { 0.0 } else { 0.1 };
            let u = kp * (r - y);
            assert_relative_eq!(row[2], u, epsilon = 1e-12);
            assert_relative_eq!(row[3], x, epsilon = 1e-12);
            assert_relative_eq!(row[4], y, epsilon = 1e-12);
            (x, y) = (u + (x - u) * decay, y + b * x);
        }
        assert_relative_eq!(rows[300][4], 0.1, epsilon = 1e-3);
        peaks.push(rows.iter().map(|r| r[4]).fold(f64::MIN, f64::max));
    }
    // The lag is real: the loop overshoots, which P on a pure integrator (pole 0.7) never does;
    // a valve of τ = 0 is a one-sample delay (poles 0.5 ± 0.22i), which overshoots less.
    assert!(peaks[0] > 0.1 * 1.1 && peaks[1] > 0.1 && peaks[1] < peaks[0], "peaks {peaks:?}");
}

/// Ctrl-C (or SIGTERM) in the middle of writing: `epa` exits 130 at once, the earlier output is
/// as it was, no half-written `.partial` is left beside it, and the FMUs' unpacked directories
/// are gone from the temporary directory (a signal runs no destructors: the handler removes the
/// temporary paths the run had made).
#[cfg(unix)]
#[test]
fn an_interrupted_run_leaves_the_earlier_output_and_no_partial_file() {
    let d = tempfile::tempdir().unwrap();
    let tmp = d.path().join("tmp"); // the run's own temporary directory, to see what it leaves
    std::fs::create_dir(&tmp).unwrap();
    let in_tmp = || -> Vec<String> {
        std::fs::read_dir(&tmp).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect()
    };
    c_fmu::build_pair(d.path()).unwrap();
    std::fs::write(d.path().join("loop.csv"), "the earlier output\n").unwrap();
    let partials = || -> Vec<String> {
        std::fs::read_dir(d.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.contains(".partial"))
            .collect()
    };
    for signal in [libc::SIGINT, libc::SIGTERM] {
        // 10⁷ steps: minutes of writing, far longer than the wait below.
        let child = Command::new(env!("CARGO_BIN_EXE_epa"))
            .args(loop_args(&["--stop", "100000", "--out", "loop.csv"]))
            .current_dir(d.path())
            .env("TMPDIR", &tmp)
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let t0 = std::time::Instant::now();
        while partials().is_empty() {
            assert!(t0.elapsed().as_secs() < 30, "no temporary output appeared");
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        assert_eq!(in_tmp().len(), 2, "both FMUs unpacked in the run's TMPDIR: {:?}", in_tmp());
        // SAFETY: kill(2) on our own child's pid.
        assert_eq!(unsafe { libc::kill(child.id() as libc::pid_t, signal) }, 0);
        let out = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(130), "signal {signal}: {err}");
        assert!(err.contains("interrupted"), "{err}");
        assert_eq!(partials(), Vec::<String>::new(), "signal {signal}");
        assert_eq!(in_tmp(), Vec::<String>::new(), "signal {signal}: left in the temporary directory");
        assert_eq!(std::fs::read_to_string(d.path().join("loop.csv")).unwrap(), "the earlier output\n");
    }
}

/// An FMU that returns fmi2Fatal mid-run: exit 1 (the FMU failed, not the input), its own message
/// and the time on stderr.
#[test]
fn a_fatal_fmu_is_a_runtime_failure_with_its_message() {
    let d = tempfile::tempdir().unwrap();
    c_fmu::build_fmu(d.path(), c_fmu::CONTROLLER).unwrap();
    c_fmu::build_fmu_full(d.path(), c_fmu::PLANT, |x| x, &["-DFATAL_AT_STEP=5".to_owned()]).unwrap();
    let o = epa(&loop_args(&["--stop", "1", "--out", "loop.csv"]), d.path());
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(err.contains("fmi2Fatal") && err.contains("corrupted"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}
