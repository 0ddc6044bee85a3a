//! The Epa FMUs through the Rust master reproduce the native closed loop sample for sample
//! (DESIGN.md §4 timing). Needs the FMUs: run `./fmu-build/build.sh`, then
//! `cargo test --test cosim_epa -- --ignored` (EPA_FMU_DIR overrides target/fmu).

#[path = "../benches/c_fmu/mod.rs"]
mod c_fmu;
#[path = "../benches/c_fmu/epa_native.rs"]
mod epa_native;

use std::path::PathBuf;

use approx::assert_abs_diff_eq;
use epa::control::{closed_loop, step_reference};
use epa::cosim::{Fmu, Master, MasterConfig, Scheme, Signal};
use epa::model::Plant;

fn fmu_dir() -> PathBuf {
    std::env::var_os("EPA_FMU_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target").join("fmu"))
}

/// The controller + plant loop through the Rust master: a step of `d` m at `t_step` s, until
/// `stop` s, communication step `ts`; the rows `time, r, u, y`.
fn run_epa_loop(ctrl: &Fmu, plant: &Fmu, scheme: Scheme, ts: f64, (d, t_step, stop): (f64, f64, f64)) -> Vec<Vec<f64>> {
    let cfg = MasterConfig {
        connections: vec![
            "EpaPlant.y -> EpaController.y".parse().unwrap(),
            "EpaController.u -> EpaPlant.u".parse().unwrap(),
        ],
        inputs: vec![("EpaController.r".parse().unwrap(), Signal::step(0.0, d, t_step))],
        stop: Some(stop),
        step: Some(ts),
        scheme,
        ..Default::default()
    };
    let mut m =
        Master::new(vec![ctrl.instantiate("EpaController").unwrap(), plant.instantiate("EpaPlant").unwrap()], &cfg)
            .unwrap();
    assert_eq!(m.columns(), ["time", "r", "u", "y"]);
    let mut rows = Vec::new();
    m.run(|r| rows.push(r.to_vec())).unwrap();
    rows
}

#[test]
#[ignore = "needs target/fmu/EpaController.fmu and EpaPlant.fmu from ./fmu-build/build.sh"]
fn epa_loop_through_fmi_matches_the_native_loop() {
    let dir = fmu_dir();
    let ctrl = Fmu::load(dir.join("EpaController.fmu")).unwrap();
    let plant = Fmu::load(dir.join("EpaPlant.fmu")).unwrap();
    let (mut native_ctrl, mut native_plant) = epa_native::native_pair(ctrl.info(), plant.info()).unwrap();
    let ts = native_ctrl.ts();

    let (d, t_step, stop) = (0.1, 0.5, 3.0);
    let rows = run_epa_loop(&ctrl, &plant, Scheme::GaussSeidel, ts, (d, t_step, stop));

    let r = step_reference(ts, 0.0, d, t_step, stop);
    let native = closed_loop(&mut native_plant, &mut native_ctrl, &r);
    assert_eq!(rows.len(), r.len() + 1);
    let (nu, ny) = (native.u.clone(), native.y.clone());
    for k in 0..r.len() {
        assert_eq!(rows[k][1], r[k], "r at k = {k}");
        assert_abs_diff_eq!(rows[k][3], ny[k], epsilon = 1e-12);
        assert_abs_diff_eq!(rows[k][2], nu[k], epsilon = 1e-9);
    }
    // The loop is live: y moved towards the reference (how close it gets is the design's
    // business, checked where the controller is tested, not here).
    assert!(rows[r.len() - 1][3] > 0.25 * d, "y(end) = {}", rows[r.len() - 1][3]);
}

/// The native plant behind a valve spool lag τ u̇ = u_cmd − u, discretised exactly for a command
/// held over Ts: the plant is driven by the spool's value at t_k, then the spool moves towards
/// the new command (the valve's output is a state, no feedthrough).
struct BehindSpoolLag<P> {
    plant: P,
    spool: f64,
    decay: f64,
}

impl<P: Plant> Plant for BehindSpoolLag<P> {
    fn output(&self) -> f64 {
        self.plant.output()
    }
    fn step(&mut self, u_cmd: f64) {
        self.plant.step(self.spool);
        self.spool = u_cmd + (self.spool - u_cmd) * self.decay;
    }
    fn ts(&self) -> f64 {
        self.plant.ts()
    }
}

/// Where `y` first reaches `level`, in samples (linear interpolation between samples).
fn crossing(y: &[f64], level: f64) -> f64 {
    let k = y.iter().position(|&v| v >= level).expect("y reaches the level");
    k as f64 - 1.0 + (level - y[k - 1]) / (y[k] - y[k - 1])
}

/// A valve FMU from another toolchain between the Epa FMUs (how a vendor's valve model joins
/// the loop): EpaController.u → CValve.u_cmd, CValve.u → EpaPlant.u, CValve on its own 1 ms
/// step. The FMI loop must equal the native loop with the exactly discretised lag.
#[test]
#[ignore = "needs target/fmu/EpaController.fmu and EpaPlant.fmu from ./fmu-build/build.sh"]
fn a_vendor_valve_fmu_between_the_epa_fmus_matches_the_native_loop_with_the_lag() {
    let dir = fmu_dir();
    let tmp = tempfile::tempdir().unwrap();
    let valve = Fmu::load(c_fmu::build_fmu(tmp.path(), c_fmu::VALVE).unwrap()).unwrap();
    let ctrl = Fmu::load(dir.join("EpaController.fmu")).unwrap();
    let plant = Fmu::load(dir.join("EpaPlant.fmu")).unwrap();
    let (d, t_step, stop) = (0.1, 0.5, 3.0);
    let mut crossings = Vec::new();
    for tau in [0.0, 0.005, 0.02] {
        let (mut native_ctrl, native_plant) = epa_native::native_pair(ctrl.info(), plant.info()).unwrap();
        let ts = native_ctrl.ts();
        let cfg = MasterConfig {
            connections: vec![
                "EpaPlant.y -> EpaController.y".parse().unwrap(),
                "EpaController.u -> CValve.u_cmd".parse().unwrap(),
                "CValve.u -> EpaPlant.u".parse().unwrap(),
            ],
            inputs: vec![("EpaController.r".parse().unwrap(), Signal::step(0.0, d, t_step))],
            parameters: vec![("CValve.tau".parse().unwrap(), tau.to_string())],
            stop: Some(stop),
            step: Some(ts),
            scheme: Scheme::GaussSeidel,
            ..Default::default()
        };
        let instances = vec![
            ctrl.instantiate("EpaController").unwrap(),
            valve.instantiate("CValve").unwrap(),
            plant.instantiate("EpaPlant").unwrap(),
        ];
        let mut m = Master::new(instances, &cfg).unwrap();
        assert_eq!(m.evaluation_order(), ["CValve", "EpaPlant", "EpaController"]);
        let mut rows = Vec::new();
        m.run(|r| rows.push(r.to_vec())).unwrap();
        let cols = m.columns();
        let col = |name: &str| cols.iter().position(|c| c == name).unwrap_or_else(|| panic!("{name} in {cols:?}"));
        let (cu, cy) = (col("EpaController.u"), col("y"));

        let r = step_reference(ts, 0.0, d, t_step, stop);
        let decay = if tau > 0.0 { (-ts / tau).exp() } else { 0.0 };
        let mut lagged = BehindSpoolLag { plant: native_plant, spool: 0.0, decay };
        let native = closed_loop(&mut lagged, &mut native_ctrl, &r);
        for (k, row) in rows.iter().take(r.len()).enumerate() {
            assert_abs_diff_eq!(row[cy], native.y[k], epsilon = 1e-12);
            assert_abs_diff_eq!(row[cu], native.u[k], epsilon = 1e-9);
        }
        assert_eq!(rows.len(), r.len() + 1);
        crossings.push(crossing(&native.y, d / 2.0) * ts);
    }
    // A slower spool delays the response, but by less than its time constant: at low
    // frequency a lag is a delay of τ, and the feedback makes up part of it.
    for (tau, t) in [(0.005, crossings[1]), (0.02, crossings[2])] {
        let shift = t - crossings[0];
        assert!(shift > 0.0 && shift < tau, "tau {tau}: 50 % crossing {t} s, {shift} s after tau = 0");
    }
}

/// A Jacobi master (libcosim's fixed-step algorithm is one) reads every output before it sets
/// the new inputs, so the controller's `u` at t_k comes from the inputs of t_(k−1). The FMU keeps
/// the command it was read for, so the loop is the native loop with one sample of sensor delay
/// (the controller sees r and y of the sample before, its history holds the commands the plant
/// got). Before, the history took a command evaluated afresh from the new inputs, g₀·Δy away
/// from the one applied: the 100 mm step ran to 0.68 m, bang-bang at ±5 V.
#[test]
#[ignore = "needs target/fmu/EpaController.fmu and EpaPlant.fmu from ./fmu-build/build.sh"]
fn a_jacobi_master_gets_the_native_loop_with_one_sample_of_sensor_delay() {
    let dir = fmu_dir();
    let ctrl = Fmu::load(dir.join("EpaController.fmu")).unwrap();
    let plant = Fmu::load(dir.join("EpaPlant.fmu")).unwrap();
    let (mut native_ctrl, mut native_plant) = epa_native::native_pair(ctrl.info(), plant.info()).unwrap();
    let ts = native_ctrl.ts();
    let (d, t_step, stop) = (0.1, 0.5, 3.0);
    let rows = run_epa_loop(&ctrl, &plant, Scheme::Jacobi, ts, (d, t_step, stop));

    // The controller's inputs start at their start values (r = 0, y = 0 = the plant's y0).
    let r = step_reference(ts, 0.0, d, t_step, stop);
    let (mut r_seen, mut y_seen) = (0.0, 0.0);
    for (k, row) in rows.iter().take(r.len()).enumerate() {
        let y = native_plant.output();
        let u = native_ctrl.step(r_seen, y_seen);
        assert_abs_diff_eq!(row[3], y, epsilon = 1e-12);
        assert_abs_diff_eq!(row[2], u, epsilon = 1e-9);
        native_plant.step(u);
        (r_seen, y_seen) = (r[k], y);
    }
    let y_end = rows[r.len() - 1][3];
    let peak = rows.iter().map(|row| row[3]).fold(f64::MIN, f64::max);
    assert!((y_end - d).abs() < 0.005 && peak < 1.05 * d, "y(end) = {y_end}, peak {peak}");
}

/// `epa cosim --loop` on the Epa FMUs: a `--step` that is no whole multiple of Ts is refused before
/// anything runs (exit 2), one of several Ts runs with a warning, the controller's mode is set by
/// its item name as well as by its number (the same loop, sample for sample), and `--log` lines
/// name their instance.
#[test]
#[ignore = "needs target/fmu/EpaController.fmu and EpaPlant.fmu from ./fmu-build/build.sh"]
fn the_loop_checks_its_step_against_ts_and_takes_mode_names() {
    let dir = fmu_dir();
    let out = tempfile::tempdir().unwrap();
    let run = |extra: &[&str]| {
        let mut args = vec!["cosim", "--loop", "--fmu-dir", dir.to_str().unwrap(), "--stop", "1"];
        args.extend_from_slice(extra);
        std::process::Command::new(env!("CARGO_BIN_EXE_epa")).args(&args).output().unwrap()
    };
    let err = |o: &std::process::Output| String::from_utf8_lossy(&o.stderr).into_owned();

    let o = run(&["--step", "0.015"]);
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    assert!(err(&o).contains(
        "the communication step 0.015 s is not a whole multiple of EpaController's sample period Ts = 0.01 s"
    ));
    // The Ts set up is the one checked, the plant's as well as the controller's, with the default
    // step (the FMUs' 0.01 s) as well as a given one.
    let o = run(&["--param", "EpaController.Ts=0.02"]);
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    assert!(err(&o).contains("step 0.01 s is not a whole multiple of EpaController's"), "{}", err(&o));
    let o = run(&["--step", "0.03", "--param", "EpaController.Ts=0.02"]);
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    assert!(err(&o).contains("EpaController's sample period Ts = 0.02 s"), "{}", err(&o));
    let o = run(&["--step", "0.01", "--param", "EpaPlant.Ts=0.02"]);
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    assert!(err(&o).contains("EpaPlant's sample period Ts = 0.02 s"), "{}", err(&o));

    let o = run(&["--step", "0.02"]);
    assert_eq!(o.status.code(), Some(0), "{}", err(&o));
    assert!(err(&o).contains("warning: the communication step 0.02 s is 2 × Ts"), "{}", err(&o));
    assert!(!err(&run(&["--step", "0.01"])).contains("warning"));

    let csv = |name: &str, mode: &str| {
        let path = out.path().join(name);
        let o = run(&["--param", &format!("EpaController.mode={mode}"), "--out", path.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(0), "mode={mode}: {}", err(&o));
        std::fs::read_to_string(path).unwrap()
    };
    let (by_name, by_number, default) = (csv("pp.csv", "PP"), csv("1.csv", "1"), csv("ffidz.csv", "FFIDZ"));
    assert_eq!(by_name, by_number);
    assert_ne!(by_name, default, "PP and FFIDZ differ, so the name was applied");
    // With --log every FMU line names its instance: both log "setup: …" alike.
    let log = err(&run(&["--log"]));
    for who in ["EpaController", "EpaPlant"] {
        assert!(log.lines().any(|l| l.starts_with(&format!("{who}: [fmi2OK] [logAll] setup:"))), "{log}");
    }
    let o = run(&["--param", "EpaController.mode=pp"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(err(&o).contains("neither an integer nor an item (PP = 1, NGIDZ = 2, FFIDZ = 3)"), "{}", err(&o));
}
