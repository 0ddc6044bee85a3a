//! `epa daq` running the controller FMU (its default controller), against `epa cosim`'s loop of
//! the same FMU with the plant FMU. Needs the FMUs: run `./fmu-build/build.sh`, then
//! `cargo test --test daq_fmu -- --ignored` (EPA_FMU_DIR overrides target/fmu).

mod daq_support;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use daq_support::*;
use epa::control::step_metrics;
use epa::daq::protocol::cmd;
use epa::recording::Recording;

const NEEDS: &str = "needs target/fmu/EpaController.fmu and EpaPlant.fmu from ./fmu-build/build.sh";

fn fmu_dir() -> PathBuf {
    std::env::var_os("EPA_FMU_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target").join("fmu"))
}

fn controller_fmu() -> String {
    fmu_dir().join("EpaController.fmu").display().to_string()
}

/// The plant FMU's defaults as a `sim` plant: the same Hammerstein model, the same start.
fn plant_args() -> Vec<String> {
    let model = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("modelDescription").join("default_model.json");
    vec![
        "--plant-model".into(),
        model.display().to_string(),
        "--y0".into(),
        epa::fmus::defaults::default_y0().to_string(),
    ]
}

fn run(cmd: &mut Command) -> Output {
    let o = cmd.output().unwrap();
    assert!(o.status.success(), "{:?}: {}", cmd, String::from_utf8_lossy(&o.stderr));
    o
}

/// `epa cosim --loop` with the reference as steps, `stop` s.
fn cosim(dir: &Path, name: &str, steps: &str, stop: f64, extra: &[&str]) -> Recording {
    let out = dir.join(format!("{name}.cosim.csv"));
    run(Command::new(EPA)
        .args(["cosim", "--loop", "--fmu-dir", fmu_dir().to_str().unwrap()])
        .args([
            "--input",
            &format!("EpaController.r=steps:{steps}"),
            "--stop",
            &stop.to_string(),
            "--out",
            out.to_str().unwrap(),
        ])
        .args(extra));
    Recording::read_csv(&out).unwrap()
}

fn assert_same_samples(a: &Recording, b: &Recording, n: usize) {
    assert!(a.len() >= n && b.len() >= n, "{} / {} rows", a.len(), b.len());
    for k in 0..n {
        assert_eq!(a.time[k], b.time[k]);
        assert_eq!(a.r.as_ref().unwrap()[k], b.r.as_ref().unwrap()[k], "r at sample {k}");
        assert_eq!(a.u[k], b.u[k], "u at sample {k}");
        assert_eq!(a.y[k], b.y[k], "y at sample {k}");
    }
}

#[test]
#[ignore = "needs target/fmu/EpaController.fmu and EpaPlant.fmu from ./fmu-build/build.sh"]
fn sim_fast_reproduces_epa_cosim_sample_for_sample() {
    let _ = NEEDS;
    let dir = tempfile::tempdir().unwrap();
    let steps = "0.0@0,0.1@0.5,0.05@2";
    let reference = cosim(dir.path(), "default", steps, 3.0, &[]);
    let out = dir.path().join("daq.csv");
    let o = run(Command::new(EPA)
        .args(["daq", "--fmu", &controller_fmu(), "--backend", "sim"])
        .args(plant_args())
        .args(["--steps", steps, "--duration", "3", "--fast", "--out", out.to_str().unwrap()]));
    assert!(String::from_utf8_lossy(&o.stdout).contains("FMU EpaController"));
    let rec = Recording::read_csv(&out).unwrap();
    // cosim writes t_0 … t_N (301 rows), the DAQ host N periods (300 rows).
    assert_eq!((reference.len(), rec.len()), (301, 300));
    assert_same_samples(&reference, &rec, 300);
    assert!(rec.u.iter().any(|&u| u.abs() > 1.0), "the controller drove the valve");

    // A parameter reaches the FMU: PP instead of FFIDZ, still equal to cosim with the same setting.
    let pp_ref = cosim(dir.path(), "pp", steps, 3.0, &["--param", "EpaController.mode=1"]);
    let out = dir.path().join("daq_pp.csv");
    run(Command::new(EPA)
        .args(["daq", "--fmu", &controller_fmu(), "--param", "mode=1", "--backend", "sim"])
        .args(plant_args())
        .args(["--steps", steps, "--duration", "3", "--fast", "--out", out.to_str().unwrap()]));
    let pp = Recording::read_csv(&out).unwrap();
    assert_same_samples(&pp_ref, &pp, 300);
    assert_ne!(pp.u, rec.u, "mode=1 changed the commands");
}

#[test]
#[ignore = "needs target/fmu/EpaController.fmu and EpaPlant.fmu from ./fmu-build/build.sh"]
fn udp_in_real_time_for_10_s_matches_the_cosimulation() {
    let dir = tempfile::tempdir().unwrap();
    let steps = "0.0@0,0.1@1,0.05@5";
    let reference = cosim(dir.path(), "rt", steps, 10.0, &[]);
    let mut srv_args: Vec<String> = plant_args();
    srv_args.insert(0, "--idle-exit".into());
    srv_args.insert(1, "20".into());
    let srv_refs: Vec<&str> = srv_args.iter().map(String::as_str).collect();
    let server = start_rig_server(dir.path(), "rt", &srv_refs);
    let out = dir.path().join("udp.csv");
    let o = run(Command::new(EPA).args([
        "daq",
        "--fmu",
        &controller_fmu(),
        "--backend",
        &format!("udp:{}", server.addr),
        "--steps",
        steps,
        "--duration",
        "10",
        "--period",
        "0.01",
        "--realtime",
        // A loaded machine can deschedule the endpoint or the host (160 ms seen): hold and catch
        // up, not fault.
        "--max-stale",
        "10",
        "--max-late",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]));
    let log = server.finish();
    println!("{}", String::from_utf8_lossy(&o.stdout));
    let rec = Recording::read_csv(&out).unwrap();
    assert_eq!(rec.len(), 1000);
    let same = assert_identical_until_first_stale(&reference, &rec);
    println!("identical to the co-simulation for {same} of 1000 samples (then a stale tick)");
    // After a stale tick (the previous position held for a tick or a few, on a loaded machine)
    // the two part a little: 2 periods on rise and settling time, 0.2 mm on the steady-state error, 1 % on overshoot.
    for (t_step, r_final, end) in [(1.0, 0.1, 500), (5.0, 0.05, 1000)] {
        let k0 = (t_step / TS) as usize - 1;
        let ma = step_metrics(&reference.time[k0..end], &reference.y[k0..end], r_final, t_step).unwrap();
        let mb = step_metrics(&rec.time[k0..end], &rec.y[k0..end], r_final, t_step).unwrap();
        println!("step at {t_step} s: cosim {ma:?}\n               daq/udp {mb:?}");
        let close = |x: f64, y: f64, tol: f64| (x.is_nan() && y.is_nan()) || (x - y).abs() <= tol;
        assert!(ma.rise_s.is_finite(), "{ma:?}");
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
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(epa::daq::timing_path(&out)).unwrap()).unwrap();
    let t = &j["timing"];
    // Reported, not judged (speed belongs in `benches/`).
    println!("jitter {} | compute {} | missed {}", t["jitter"], t["compute"], t["missed_deadlines"]);
    assert_eq!(t["ticks"], 1000);
    assert_eq!(log.len(), 1002);
    assert_ne!(log[1001].status & cmd::FINAL, 0);
}

#[test]
#[ignore = "needs target/fmu/EpaController.fmu and EpaPlant.fmu from ./fmu-build/build.sh"]
fn fmu_setting_errors_are_usage_errors() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.csv");
    // The last two are refused by the FMU itself, while it is set up: still the user's values.
    for (extra, words) in [
        (vec!["--period", "0.015"], "and the host must too"),
        // A whole multiple too: two samples per tick on held inputs is not the designed loop.
        (vec!["--period", "0.02"], "2.000 samples per tick"),
        (vec!["--param", "nosuch=1"], "nosuch"),
        (vec!["--param", "mode=7"], "mode = 7 is not an item"),
        (vec!["--param", "lc=5"], "lc = 5 is above its maximum 1"),
    ] {
        let o = Command::new(EPA)
            .args(["daq", "--fmu", &controller_fmu(), "--steps", "0.1@0", "--fast", "--out", out.to_str().unwrap()])
            .args(&extra)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {err}");
        assert!(err.contains(words), "{extra:?}: {err}");
    }
    let o = Command::new(EPA)
        .args(["daq", "--fmu", "/nonexistent/C.fmu", "--steps", "0.1@0", "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("build it with ./fmu-build/build.sh"));
    // The same for `epa cosim`: a parameter the plant FMU refuses is a usage error.
    let o = Command::new(EPA)
        .args(["cosim", "--loop", "--fmu-dir", fmu_dir().to_str().unwrap(), "--param", "EpaPlant.nk=100000"])
        .args(["--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("nk = 100000 is above its maximum"), "{err}");
}
