//! Bad FMUs and bad configurations give errors that name what is wrong (and carry the FMU's
//! own log message when an FMI call fails). Uses the C FMUs of benches/c_fmu.

#[path = "../benches/c_fmu/mod.rs"]
mod c_fmu;

use epa::cosim::{CosimError, Fmu, Master, MasterConfig, Phase, Scheme, Signal, Status};

fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

fn expect_err<T>(r: Result<T, CosimError>) -> CosimError {
    match r {
        Ok(_) => panic!("expected an error"),
        Err(e) => e,
    }
}

fn loop_config() -> MasterConfig {
    MasterConfig {
        connections: vec!["CPlant.y -> CController.y".parse().unwrap(), "CController.u -> CPlant.u".parse().unwrap()],
        inputs: vec![("CController.r".parse().unwrap(), Signal::constant(0.1))],
        stop: Some(0.1),
        ..Default::default()
    }
}

fn master(dir: &std::path::Path, cfg: &MasterConfig) -> Result<Master, CosimError> {
    let (c, p) = c_fmu::build_pair(dir).unwrap();
    let c = Fmu::load(c)?;
    let p = Fmu::load(p)?;
    Master::new(vec![c.instantiate("CController")?, p.instantiate("CPlant")?], cfg)
}

#[test]
fn missing_file() {
    let e = expect_err(Fmu::load("/nonexistent/dir/Nope.fmu"));
    assert!(matches!(e, CosimError::Io { .. }), "{e:?}");
    assert!(e.to_string().contains("/nonexistent/dir/Nope.fmu"), "{e}");
    assert!(e.is_input_error());
}

#[test]
fn not_a_zip() {
    let d = tmp();
    let f = d.path().join("text.fmu");
    std::fs::write(&f, "this is not a zip archive").unwrap();
    let e = expect_err(Fmu::load(&f));
    assert!(matches!(e, CosimError::NotZip { .. }), "{e:?}");
    assert!(e.to_string().contains("not a zip"), "{e}");
}

#[test]
fn missing_model_description() {
    let d = tmp();
    let f = d.path().join("empty.fmu");
    c_fmu::pack(&f, &[("binaries/linux64/CPlant.so".into(), b"x".to_vec())]).unwrap();
    let e = expect_err(Fmu::load(&f));
    assert!(matches!(e, CosimError::NoModelDescription { .. }), "{e:?}");
    assert!(e.to_string().contains("no modelDescription.xml"), "{e}");
}

#[test]
fn invalid_model_description_and_missing_binary() {
    let d = tmp();
    let f = d.path().join("bad.fmu");
    c_fmu::pack(&f, &[("modelDescription.xml".into(), b"<fmiModelDescription fmiVersion=\"2.0\">".to_vec())]).unwrap();
    let e = expect_err(Fmu::load(&f));
    assert!(matches!(e, CosimError::BadModelDescription { .. }), "{e:?}");

    let xml = std::fs::read(c_fmu::source_dir().join("CPlant.xml")).unwrap();
    c_fmu::pack(&f, &[("modelDescription.xml".into(), xml), ("binaries/win64/CPlant.dll".into(), b"x".to_vec())])
        .unwrap();
    let e = expect_err(Fmu::load(&f));
    assert!(matches!(e, CosimError::MissingBinary { .. }), "{e:?}");
    let msg = e.to_string();
    assert!(msg.contains("binaries/linux64/CPlant.so") && msg.contains("binaries/win64/CPlant.dll"), "{msg}");

    // A modelIdentifier that is no C identifier would name a library outside the FMU.
    let xml = std::fs::read_to_string(c_fmu::source_dir().join("CPlant.xml")).unwrap();
    for id in ["../../../tmp/evil", "/tmp/evil", "C Plant"] {
        let bad_id = xml.replace("modelIdentifier=\"CPlant\"", &format!("modelIdentifier=\"{id}\""));
        assert_ne!(bad_id, xml);
        c_fmu::pack(&f, &[("modelDescription.xml".into(), bad_id.into_bytes())]).unwrap();
        let e = expect_err(Fmu::load(&f));
        assert!(e.to_string().contains("is not a C identifier"), "{id}: {e}");
    }
}

#[test]
fn wrong_guid_fails_instantiation_with_the_fmus_reason() {
    let d = tmp();
    let f = c_fmu::build_fmu_with(d.path(), c_fmu::PLANT, |x| x.replace("{c0a1e5b0-0001", "{deadbeef-0001")).unwrap();
    let fmu = Fmu::load(&f).unwrap();
    let e = expect_err(fmu.instantiate("p"));
    assert!(matches!(e, CosimError::Instantiate { .. }), "{e:?}");
    let msg = e.to_string();
    // The C FMU formats this with "%s" varargs: the proxy must have expanded them.
    assert!(msg.contains("wrong GUID \"{deadbeef-0001-4c1a-9e00-000000000001}\""), "{msg}");
    assert!(msg.contains("expected \"{c0a1e5b0-0001-4c1a-9e00-000000000001}\""), "{msg}");
    assert!(!e.is_input_error());
}

#[test]
fn fmi2error_names_the_call_and_carries_the_log() {
    let d = tmp();
    // A communication step that is not a multiple of Ts: fmi2DoStep returns fmi2Error.
    let mut cfg = loop_config();
    cfg.step = Some(0.015);
    let mut m = master(d.path(), &cfg).unwrap();
    let e = expect_err(m.run(|_| {}));
    let CosimError::AtTime { t, cause } = &e else { panic!("{e:?}") };
    assert_eq!(*t, 0.0);
    let CosimError::Call { call, status, log, instance, .. } = cause.as_ref() else { panic!("{e:?}") };
    assert_eq!((*call, *status), ("fmi2DoStep", Status::Error));
    assert_eq!(instance, "CController");
    assert_eq!(log.len(), 1);
    // %g of doubles went through the varargs proxy.
    assert!(log[0].message.contains("communication step size 0.015 is not a multiple of Ts = 0.01"), "{log:?}");
    let msg = e.to_string();
    assert!(msg.contains("fmi2DoStep") && msg.contains("fmi2Error") && msg.contains("0.015"), "{msg}");
    assert!(!e.is_input_error());
}

/// After fmi2Error FMI 2.0 allows only fmi2Reset or fmi2FreeInstance: `finish` does not call
/// fmi2Terminate on the failed instance (refused by the importer, naming why), and still
/// terminates the other one.
#[test]
fn finish_after_an_error_terminates_only_what_may_be_terminated() {
    let d = tmp();
    let mut cfg = loop_config();
    cfg.step = Some(0.015);
    let mut m = master(d.path(), &cfg).unwrap();
    expect_err(m.run(|_| {}));
    let e = expect_err(m.finish());
    let CosimError::Usage { call, reason, instance, .. } = &e else { panic!("{e:?}") };
    assert_eq!((*call, instance.as_str()), ("fmi2Terminate", "CController"));
    assert!(reason.contains("only fmi2Reset or freeing"), "{reason}");
    let phases: Vec<Phase> = m.instances().iter().map(|i| i.phase()).collect();
    assert_eq!(phases, [Phase::Failed, Phase::Terminated], "the plant was terminated all the same");
}

/// fmi2SetFMUstate is FMI 2.0's way back from fmi2Error: afterwards the instance steps and
/// terminates again.
#[test]
fn a_restored_state_recovers_from_an_error() {
    let d = tmp();
    let f = c_fmu::build_fmu(d.path(), c_fmu::CONTROLLER).unwrap();
    let fmu = Fmu::load(&f).unwrap();
    let mut c = fmu.instantiate("c").unwrap();
    c.initialize(0.0, None).unwrap();
    let saved = c.get_state().unwrap();
    expect_err(c.do_step(0.0, 0.015));
    assert_eq!(c.phase(), Phase::Failed);
    assert!(matches!(c.terminate(), Err(CosimError::Usage { .. })), "no fmi2Terminate after fmi2Error");
    c.set_state(saved).unwrap();
    assert_eq!(c.phase(), Phase::Stepping);
    c.do_step(0.0, 0.01).unwrap();
    c.terminate().unwrap();
    assert_eq!(c.phase(), Phase::Terminated);
}

#[test]
fn failing_initialization_is_reported() {
    let d = tmp();
    let mut cfg = loop_config();
    cfg.parameters = vec![("CController.mode".parse().unwrap(), "3".into())];
    let e = expect_err(master(d.path(), &cfg));
    let msg = e.to_string();
    assert!(
        msg.contains("fmi2ExitInitializationMode") && msg.contains("mode must be 1 (P) or 2 (P clipped), got 3"),
        "{msg}"
    );
}

#[test]
fn non_finite_input_is_refused_by_the_fmu() {
    let d = tmp();
    let f = c_fmu::build_fmu(d.path(), c_fmu::PLANT).unwrap();
    let fmu = Fmu::load(&f).unwrap();
    let mut p = fmu.instantiate("p").unwrap();
    p.initialize(0.0, None).unwrap();
    let e = expect_err(p.set_real(&[0], &[f64::NAN]));
    assert!(e.to_string().contains("fmi2SetReal") && e.to_string().contains("not finite"), "{e}");
    let e = expect_err(p.set_real(&[0, 1], &[1.0]));
    assert!(matches!(e, CosimError::Usage { .. }), "{e:?}");
    let e = expect_err(p.get_real(&[99], &mut [0.0]));
    assert!(e.to_string().contains("unknown value reference 99"), "{e}");
}

#[test]
fn a_fixed_parameter_set_while_stepping_is_refused_by_the_fmu() {
    // FMI 2.0's Co-Simulation state machine: after fmi2ExitInitializationMode only inputs and tunable
    // parameters may be set. The C controller's r, y are inputs; Kp (real 3), mode and enabled fixed.
    let d = tmp();
    let f = c_fmu::build_fmu(d.path(), c_fmu::CONTROLLER).unwrap();
    let fmu = Fmu::load(&f).unwrap();
    let mut c = fmu.instantiate("c").unwrap();
    c.set_real(&[3], &[0.7]).expect("a fixed parameter is settable before initialization");
    c.initialize(0.0, None).unwrap();
    c.set_real(&[0, 1], &[0.1, 0.05]).expect("inputs are settable while stepping");
    let refusals = [
        ("fmi2SetReal", expect_err(c.set_real(&[3], &[1.0])), 3),
        ("fmi2SetInteger", expect_err(c.set_integer(&[0], &[2])), 0),
        ("fmi2SetBoolean", expect_err(c.set_boolean(&[0], &[false])), 0),
    ];
    for (call, e, vr) in refusals {
        let msg = e.to_string();
        assert!(msg.contains(call) && msg.contains(&format!("vr {vr} is not an input")), "{msg}");
    }
    // The refused Kp and enabled did not land: u = 0.7 (r − y), not 1.0 (r − y) or 0. (Getters are
    // allowed after fmi2Error; u is direct feedthrough, so no step is needed. The refused mode 2
    // would only clip at u_max = 10 V: its refusal is checked by the message alone.)
    let mut u = [0.0];
    c.get_real(&[2], &mut u).unwrap();
    approx::assert_relative_eq!(u[0], 0.7 * 0.05, epsilon = 1e-12);
}

#[test]
fn unknown_names_in_connections() {
    let d = tmp();
    let mut cfg = loop_config();
    cfg.connections[0] = "CPlant.yy -> CController.y".parse().unwrap();
    let e = expect_err(master(d.path(), &cfg));
    assert!(matches!(e, CosimError::UnknownVariable { .. }), "{e:?}");
    let msg = e.to_string();
    assert!(msg.contains("'yy'") && msg.contains("outputs: y, n_steps"), "{msg}");
    assert!(e.is_input_error());

    let mut cfg = loop_config();
    cfg.connections[1] = "Ctrl.u -> CPlant.u".parse().unwrap();
    let e = expect_err(master(d.path(), &cfg));
    assert!(matches!(e, CosimError::UnknownInstance { .. }), "{e:?}");
    assert!(e.to_string().contains("CController, CPlant"), "{e}");
}

#[test]
fn ill_typed_or_misdirected_connections() {
    let d = tmp();
    let cases = [
        ("CPlant.n_steps -> CController.y", "Integer"),
        ("CController.y -> CPlant.u", "causality Input"),
        ("CPlant.y -> CController.u", "causality Output"),
    ];
    for (conn, needle) in cases {
        let mut cfg = loop_config();
        cfg.connections[0] = conn.parse().unwrap();
        let e = expect_err(master(d.path(), &cfg));
        assert!(matches!(e, CosimError::BadConnection { .. }), "{conn}: {e:?}");
        assert!(e.to_string().contains(needle), "{conn}: {e}");
    }
    let mut cfg = loop_config();
    cfg.inputs.push(("CController.y".parse().unwrap(), Signal::constant(0.0)));
    let e = expect_err(master(d.path(), &cfg));
    assert!(matches!(e, CosimError::BadInput { .. }), "{e:?}");
}

#[test]
fn bad_parameter_values_and_time_grid() {
    let d = tmp();
    let mut cfg = loop_config();
    cfg.parameters = vec![("CController.mode".parse().unwrap(), "abc".into())];
    let e = expect_err(master(d.path(), &cfg));
    assert!(matches!(e, CosimError::BadParameter { .. }), "{e:?}");
    assert!(e.to_string().contains("not an integer"), "{e}");

    let mut cfg = loop_config();
    cfg.step = Some(-0.01);
    let e = expect_err(master(d.path(), &cfg));
    assert!(matches!(e, CosimError::Config(_)) && e.is_input_error(), "{e:?}");
}

/// Two P controllers in a ring: both outputs feed through, Gauss-Seidel cannot order them;
/// Jacobi can (each sees the other's previous value).
#[test]
fn algebraic_loop_is_refused_by_gauss_seidel_only() {
    let d = tmp();
    let f = c_fmu::build_fmu(d.path(), c_fmu::CONTROLLER).unwrap();
    let fmu = Fmu::load(&f).unwrap();
    let mut cfg = MasterConfig {
        connections: vec!["A.u -> B.y".parse().unwrap(), "B.u -> A.y".parse().unwrap()],
        inputs: vec![("A.r".parse().unwrap(), Signal::constant(1.0)), ("B.r".parse().unwrap(), Signal::constant(0.0))],
        stop: Some(0.05),
        ..Default::default()
    };
    let e = expect_err(Master::new(vec![fmu.instantiate("A").unwrap(), fmu.instantiate("B").unwrap()], &cfg));
    assert!(matches!(e, CosimError::AlgebraicLoop { .. }), "{e:?}");
    assert!(e.to_string().contains("A.u -> B.y") && e.to_string().contains("B.u -> A.y"), "{e}");

    cfg.scheme = Scheme::Jacobi;
    let mut m = Master::new(vec![fmu.instantiate("A").unwrap(), fmu.instantiate("B").unwrap()], &cfg).unwrap();
    // Kp = 1: uA(k) = 1 − uB(k−1), uB(k) = −uA(k−1) (inputs start at 0).
    let mut rows = Vec::new();
    m.run(|r| rows.push(r.to_vec())).unwrap();
    let col = |name: &str| m.columns().iter().position(|c| c == name).unwrap();
    let (ua, ub) = (col("A.u"), col("B.u"));
    for k in 1..rows.len() {
        assert_eq!(rows[k][ua], 1.0 - rows[k - 1][ub]);
        assert_eq!(rows[k][ub], -rows[k - 1][ua]);
    }
}

#[test]
fn duplicate_instance_names_are_refused() {
    let d = tmp();
    let f = c_fmu::build_fmu(d.path(), c_fmu::PLANT).unwrap();
    let fmu = Fmu::load(&f).unwrap();
    let cfg = MasterConfig { stop: Some(0.1), ..Default::default() };
    let e = expect_err(Master::new(vec![fmu.instantiate("P").unwrap(), fmu.instantiate("P").unwrap()], &cfg));
    assert!(e.to_string().contains("two instances are named 'P'"), "{e}");
}

/// A CPlant whose fmi2DoStep returns fmi2Fatal from its `fatal_at`-th step on, and which appends
/// each freed instance's name to `dir/freed.txt`.
fn fatal_plant(dir: &std::path::Path, fatal_at: u32) -> (Fmu, std::path::PathBuf) {
    let marker = dir.join("freed.txt");
    let extra = [format!("-DFATAL_AT_STEP={fatal_at}"), format!("-DFREE_MARKER=\"{}\"", marker.display())];
    let path = c_fmu::build_fmu_full(dir, c_fmu::PLANT, |x| x, &extra).unwrap();
    (Fmu::load(path).unwrap(), marker)
}

fn freed(marker: &std::path::Path) -> Vec<String> {
    std::fs::read_to_string(marker).unwrap_or_default().lines().map(str::to_owned).collect()
}

/// FMI 2.0 (2.1.3): after fmi2Fatal "it is not possible to call any other function for any of the
/// FMU instances". The importer then refuses every call on every instance of that FMU, and a new
/// instance, by name, and frees none of them (fmi2FreeInstance is a call too); the FMU's version is
/// the one read at load (the build logs a later fmi2GetVersion to the marker). The same build,
/// stepped short of the fault, is freed as usual: the marker works.
#[test]
fn after_fmi2_fatal_no_instance_of_that_fmu_is_called_again() {
    let d = tmp();
    let (fmu, marker) = fatal_plant(d.path(), 3);
    {
        let (mut a, mut b) = (fmu.instantiate("a").unwrap(), fmu.instantiate("b").unwrap());
        for i in [&mut a, &mut b] {
            i.initialize(0.0, None).unwrap();
        }
        let h = 0.01;
        for k in 0..3 {
            a.do_step(k as f64 * h, h).unwrap();
        }
        let e = expect_err(a.do_step(3.0 * h, h));
        assert!(matches!(e, CosimError::Call { status: Status::Fatal, .. }), "{e:?}");
        assert!(e.to_string().contains("corrupted"), "the FMU's own message is carried: {e}");
        for e in [
            expect_err(a.terminate()),
            expect_err(a.reset()),
            expect_err(b.do_step(0.0, h)),
            expect_err(b.get_real(&[0], &mut [0.0])),
            expect_err(fmu.instantiate("c")),
        ] {
            assert!(matches!(e, CosimError::FmuFatal { .. }), "{e:?}");
            assert!(e.to_string().contains("returned fmi2Fatal"), "{e}");
            assert!(!e.is_input_error(), "a runtime failure: {e}");
        }
        // Read at load, not asked again.
        assert_eq!(fmu.fmi_version(), "2.0");
    }
    drop(fmu);
    assert_eq!(freed(&marker), Vec::<String>::new(), "no fmi2FreeInstance (nor fmi2GetVersion) after fmi2Fatal");

    let d = tmp();
    let (fmu, marker) = fatal_plant(d.path(), 3);
    {
        let mut a = fmu.instantiate("a").unwrap();
        a.initialize(0.0, None).unwrap();
        a.do_step(0.0, 0.01).unwrap();
    }
    assert_eq!(freed(&marker), vec!["a".to_owned()], "a healthy instance is freed when dropped");
}

/// The master stops at fmi2Fatal: a further step makes no call, and `finish` terminates the
/// other FMU's instance but not the fatal one, and reports that.
#[test]
fn the_master_makes_no_call_after_fmi2_fatal() {
    let d = tmp();
    let (plant, marker) = fatal_plant(d.path(), 4);
    let ctrl = Fmu::load(c_fmu::build_fmu(d.path(), c_fmu::CONTROLLER).unwrap()).unwrap();
    let mut m = Master::new(
        vec![ctrl.instantiate("CController").unwrap(), plant.instantiate("CPlant").unwrap()],
        &loop_config(),
    )
    .unwrap();
    let mut rows = 0;
    let e = loop {
        match m.step() {
            Ok(Some(_)) => rows += 1,
            Ok(None) => panic!("the run ended without the fault"),
            Err(e) => break e,
        }
    };
    assert_eq!(rows, 4, "rows at t0 … t3, then the 5th step's fmi2Fatal");
    assert!(e.to_string().contains("fmi2Fatal"), "{e}");
    let again = expect_err(m.step());
    assert!(matches!(again, CosimError::FmuFatal { .. }), "{again:?}");
    let fin = expect_err(m.finish());
    assert!(matches!(fin, CosimError::FmuFatal { .. }), "{fin:?}");
    let instances = m.into_instances();
    assert_eq!(instances[0].phase(), Phase::Terminated, "the controller is terminated");
    drop(instances);
    assert_eq!(freed(&marker), Vec::<String>::new(), "the fatal plant is not freed");
}

/// A fatal reached through one master stops another master's loop on the same FMU before any
/// call: the flag is the FMU's, not the master's.
#[test]
fn a_fatal_seen_by_one_master_stops_another_on_the_same_fmu() {
    let d = tmp();
    let (plant, marker) = fatal_plant(d.path(), 2);
    let ctrl = Fmu::load(c_fmu::build_fmu(d.path(), c_fmu::CONTROLLER).unwrap()).unwrap();
    let new_master = || {
        Master::new(
            vec![ctrl.instantiate("CController").unwrap(), plant.instantiate("CPlant").unwrap()],
            &loop_config(),
        )
        .unwrap()
    };
    let (mut first, mut second) = (new_master(), new_master());
    let e = loop {
        if let Err(e) = first.step() {
            break e;
        }
    };
    assert!(e.to_string().contains("fmi2Fatal"), "{e}");
    let e = expect_err(second.step());
    assert!(matches!(e, CosimError::FmuFatal { .. }), "the second master calls nothing: {e:?}");
    drop((first, second));
    assert_eq!(freed(&marker), Vec::<String>::new(), "neither plant instance is freed");
}

/// After a failed call the master refuses to go on: the instances may no longer share one
/// communication point (here the plant refused a fixed parameter between two steps).
#[test]
fn the_master_refuses_to_step_after_a_failed_call() {
    let d = tmp();
    let mut m = master(d.path(), &loop_config()).unwrap();
    m.step().unwrap();
    m.step().unwrap();
    let e = expect_err(m.instance_mut("CPlant").unwrap().set_real_by_name("b", 1.0));
    assert!(matches!(e, CosimError::Call { status: Status::Error, .. }), "{e:?}");
    let again = expect_err(m.step());
    assert!(again.to_string().contains("no longer at one communication point"), "{again}");
}
