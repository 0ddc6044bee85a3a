//! Closed loop through FMI with the minimal C FMUs (benches/c_fmu, built here with gcc):
//! a discrete integrator plant y(k+1) = y(k) + b u(k) and a P controller u = Kp (r − y).
//! References are closed forms of the discrete loop, not the code's own output.

#[path = "../benches/c_fmu/mod.rs"]
mod c_fmu;

use approx::assert_relative_eq;
use epa::cosim::{Fmu, Master, MasterConfig, Scheme, Signal, Value, VarPath};

struct Built {
    _dir: tempfile::TempDir,
    controller: std::path::PathBuf,
    plant: std::path::PathBuf,
}

fn build() -> Built {
    let dir = tempfile::tempdir().unwrap();
    let (controller, plant) = c_fmu::build_pair(dir.path()).unwrap();
    Built { _dir: dir, controller, plant }
}

fn loop_config(inputs: Vec<(VarPath, Signal)>, params: &[(&str, &str)], stop: f64, scheme: Scheme) -> MasterConfig {
    MasterConfig {
        connections: vec!["CPlant.y -> CController.y".parse().unwrap(), "CController.u=CPlant.u".parse().unwrap()],
        inputs,
        parameters: params.iter().map(|(p, v)| (p.parse().unwrap(), v.to_string())).collect(),
        stop: Some(stop),
        scheme,
        ..Default::default()
    }
}

fn run_loop(b: &Built, config: &MasterConfig) -> (Vec<String>, Vec<Vec<f64>>) {
    let c = Fmu::load(&b.controller).unwrap();
    let p = Fmu::load(&b.plant).unwrap();
    let mut m =
        Master::new(vec![c.instantiate("CController").unwrap(), p.instantiate("CPlant").unwrap()], config).unwrap();
    let mut rows = Vec::new();
    m.run(|row| rows.push(row.to_vec())).unwrap();
    (m.columns().to_vec(), rows)
}

fn r_step() -> Vec<(VarPath, Signal)> {
    vec![("CController.r".parse().unwrap(), "step:0.1@0.5".parse().unwrap())]
}

#[test]
fn model_description_is_parsed() {
    let b = build();
    let fmu = Fmu::load(&b.controller).unwrap();
    let info = fmu.info();
    assert_eq!(info.model_identifier, "CController");
    assert_eq!(info.guid, "{c0a1e5b0-0002-4c1a-9e00-000000000002}");
    assert_eq!(info.default_experiment.step_size, Some(0.01));
    assert_eq!(info.default_experiment.stop_time, Some(1.0));
    assert!(info.capabilities.can_get_and_set_fmu_state);
    let kp = info.variable("Kp").unwrap();
    assert_eq!((kp.vr, kp.start.clone()), (3, Some(Value::Real(1.0))));
    assert_eq!(info.variable("mode").unwrap().start, Some(Value::Integer(1)));
    assert_eq!(info.variable("enabled").unwrap().start, Some(Value::Boolean(true)));
    let (u, r, kp_i) = (info.index_of("u").unwrap(), info.index_of("r").unwrap(), info.index_of("Kp").unwrap());
    assert!(info.output_depends_on(u, r));
    assert!(!info.output_depends_on(u, kp_i));
    assert_eq!(fmu.fmi_version(), "2.0");
    assert!(fmu.resource_uri().starts_with("file:///"));
}

/// Gauss-Seidel: e(k+1) = (1 − b Kp) e(k) after each reference switch, no delay.
#[test]
fn gauss_seidel_loop_matches_the_geometric_closed_form() {
    let b = build();
    let (kp, gain, y0) = (0.6, 0.5, 0.2);
    let cfg = loop_config(r_step(), &[("CController.Kp", "0.6"), ("CPlant.y0", "0.2")], 3.0, Scheme::GaussSeidel);
    let (cols, rows) = run_loop(&b, &cfg);
    assert_eq!(cols, ["time", "r", "u", "y"]);
    assert_eq!(rows.len(), 301);
    let q: f64 = 1.0 - gain * kp;
    let ks = 50; // the step at 0.5 s is first seen at k = 50
    let y_at_switch = y0 * q.powi(ks);
    for (k, row) in rows.iter().enumerate() {
        let (r, y) = if k < ks as usize {
            (0.0, y0 * q.powi(k as i32))
        } else {
            (0.1, 0.1 + (y_at_switch - 0.1) * q.powi(k as i32 - ks))
        };
        assert_relative_eq!(row[0], k as f64 * 0.01, epsilon = 1e-12);
        assert_eq!(row[1], r, "r at k = {k}");
        assert_relative_eq!(row[3], y, epsilon = 1e-13);
        assert_relative_eq!(row[2], kp * (r - y), epsilon = 1e-13);
    }
}

/// Jacobi: u(k) = Kp (r − y(k−1)), so e(k+1) = e(k) − b Kp e(k−1); with b Kp = 0.16 the
/// characteristic roots are 0.8 and 0.2. The controller's y input starts at its start value 0.
#[test]
fn jacobi_loop_has_one_sample_of_delay() {
    let b = build();
    let (kp, gain, y0, r) = (0.32, 0.5, 0.05, 1.0);
    let inputs = vec![("CController.r".parse().unwrap(), Signal::constant(r))];
    let cfg = loop_config(inputs, &[("CController.Kp", "0.32"), ("CPlant.y0", "0.05")], 1.0, Scheme::Jacobi);
    let (_, rows) = run_loop(&b, &cfg);
    let e0 = y0 - r;
    let e1 = (y0 + gain * kp * (r - 0.0)) - r;
    let a = (e1 - 0.2 * e0) / 0.6;
    let bb = e0 - a;
    for (k, row) in rows.iter().enumerate() {
        let e = a * 0.8f64.powi(k as i32) + bb * 0.2f64.powi(k as i32);
        assert_relative_eq!(row[3], r + e, epsilon = 1e-13);
        if k > 0 {
            assert_relative_eq!(row[2], kp * (r - rows[k - 1][3]), epsilon = 1e-13);
        }
    }
    // The same loop with Gauss-Seidel has no delay: u(k) = Kp (r − y(k)).
    let mut gs = cfg.clone();
    gs.scheme = Scheme::GaussSeidel;
    let (_, rows) = run_loop(&b, &gs);
    for row in &rows {
        assert_relative_eq!(row[2], kp * (r - row[3]), epsilon = 1e-13);
    }
}

/// Integer and Boolean parameters by name: mode 2 clips u to ±u_max (y ramps by b·u_max per
/// sample until the error is small), enabled = false silences the controller.
#[test]
fn integer_and_boolean_parameters_take_effect() {
    let b = build();
    let inputs = vec![("CController.r".parse().unwrap(), Signal::constant(1.0))];
    let cfg = loop_config(
        inputs.clone(),
        &[("CController.mode", "2"), ("CController.u_max", "0.2"), ("CController.Kp", "1")],
        0.3,
        Scheme::GaussSeidel,
    );
    let (_, rows) = run_loop(&b, &cfg);
    for (k, row) in rows.iter().enumerate() {
        let y = if k <= 9 { 0.1 * k as f64 } else { 1.0 - 0.1 * 0.5f64.powi(k as i32 - 9) };
        assert_relative_eq!(row[3], y, epsilon = 1e-12);
        assert!(row[2] <= 0.2 + 1e-15);
    }
    let cfg = loop_config(inputs, &[("CController.enabled", "false"), ("CPlant.y0", "0.3")], 0.2, Scheme::GaussSeidel);
    let (_, rows) = run_loop(&b, &cfg);
    assert!(rows.iter().all(|row| row[2] == 0.0 && row[3] == 0.3));
}

#[test]
fn recorded_columns_and_integer_outputs() {
    let b = build();
    let mut cfg = loop_config(r_step(), &[], 0.5, Scheme::GaussSeidel);
    cfg.record =
        Some(vec!["CPlant.y".parse().unwrap(), "CController.y".parse().unwrap(), "CController.Kp".parse().unwrap()]);
    let c = Fmu::load(&b.controller).unwrap();
    let p = Fmu::load(&b.plant).unwrap();
    let mut m =
        Master::new(vec![c.instantiate("CController").unwrap(), p.instantiate("CPlant").unwrap()], &cfg).unwrap();
    assert_eq!(m.columns(), ["time", "CPlant.y", "CController.y", "CController.Kp"]);
    assert_eq!(m.evaluation_order(), ["CPlant", "CController"]);
    let mut rows = Vec::new();
    m.run(|r| rows.push(r.to_vec())).unwrap();
    assert_eq!(rows.len(), 51);
    assert!(rows.iter().all(|r| r[1] == r[2] && r[3] == 1.0));
    let mut insts = m.into_instances();
    assert_eq!(insts[1].get("n_steps").unwrap(), Value::Integer(50));
}

#[test]
fn csv_output_has_the_recording_header() {
    let b = build();
    let cfg = loop_config(r_step(), &[], 0.05, Scheme::GaussSeidel);
    let c = Fmu::load(&b.controller).unwrap();
    let p = Fmu::load(&b.plant).unwrap();
    let mut m =
        Master::new(vec![c.instantiate("CController").unwrap(), p.instantiate("CPlant").unwrap()], &cfg).unwrap();
    let mut out = Vec::new();
    let s = m.run_csv(&mut out).unwrap();
    assert_eq!(s.steps, 5);
    let text = String::from_utf8(out).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], "time,r,u,y");
    assert_eq!(lines.len(), 7);
    assert_eq!(lines[1], "0,0,0,0");
}

/// Two instances of one FMU and two loads of one file are independent.
#[test]
fn several_instances_are_independent() {
    let b = build();
    let fmu = Fmu::load(&b.plant).unwrap();
    let again = Fmu::load(&b.plant).unwrap();
    assert_ne!(fmu.unpacked_dir(), again.unpacked_dir());
    let mut a = fmu.instantiate("a").unwrap();
    let mut c = fmu.instantiate("c").unwrap();
    let mut d = again.instantiate("d").unwrap();
    a.set_real_by_name("b", 1.0).unwrap();
    c.set_real_by_name("b", 2.0).unwrap();
    d.set_real_by_name("b", 3.0).unwrap();
    for i in [&mut a, &mut c, &mut d] {
        i.initialize(0.0, None).unwrap();
        i.set_real_by_name("u", 1.0).unwrap();
    }
    for k in 0..10 {
        let t = k as f64 * 0.01;
        a.do_step(t, 0.01).unwrap();
        c.do_step(t, 0.01).unwrap();
        d.do_step(t, 0.01).unwrap();
    }
    assert_relative_eq!(a.get_real_by_name("y").unwrap(), 10.0, epsilon = 1e-12);
    assert_relative_eq!(c.get_real_by_name("y").unwrap(), 20.0, epsilon = 1e-12);
    assert_relative_eq!(d.get_real_by_name("y").unwrap(), 30.0, epsilon = 1e-12);
}

#[test]
fn fmu_state_round_trips() {
    let b = build();
    let fmu = Fmu::load(&b.plant).unwrap();
    let mut p = fmu.instantiate("p").unwrap();
    p.initialize(0.0, None).unwrap();
    p.set_real_by_name("u", 0.2).unwrap();
    let mut t = 0.0;
    for _ in 0..10 {
        p.do_step(t, 0.01).unwrap();
        t += 0.01;
    }
    let saved = p.get_state().unwrap();
    let bytes = p.serialize_state(saved).unwrap();
    let t_saved = t;
    for _ in 0..5 {
        p.do_step(t, 0.01).unwrap();
        t += 0.01;
    }
    // y = 10·b·u then 15·b·u with b = 0.5.
    assert_relative_eq!(p.get_real_by_name("y").unwrap(), 1.5, epsilon = 1e-12);
    p.set_state(saved).unwrap();
    assert_relative_eq!(p.get_real_by_name("y").unwrap(), 1.0, epsilon = 1e-12);
    p.do_step(t_saved, 0.01).unwrap(); // the FMU's time was restored too
    assert_relative_eq!(p.get_real_by_name("y").unwrap(), 1.1, epsilon = 1e-12);
    let restored = p.deserialize_state(&bytes).unwrap();
    p.set_state(restored).unwrap();
    assert_relative_eq!(p.get_real_by_name("y").unwrap(), 1.0, epsilon = 1e-12);
}

#[test]
fn unpacked_directory_is_removed_with_the_last_user() {
    let b = build();
    let fmu = Fmu::load(&b.plant).unwrap();
    let dir = fmu.unpacked_dir().to_owned();
    assert!(dir.join("modelDescription.xml").is_file());
    let inst = fmu.instantiate("p").unwrap();
    drop(fmu);
    assert!(dir.exists(), "an instance still uses the library");
    drop(inst);
    assert!(!dir.exists());
}
