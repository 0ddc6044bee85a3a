//! Unit tests of the generic layer on a small test model whose behaviour is known by hand:
//! an accumulator `s(t_k) = acc_k + k·x(t_k)`, `acc_{k+1} = acc_k + k·x(t_k)`.

use std::cell::RefCell;
use std::rc::Rc;

use approx::assert_relative_eq;
use fmi_rs::fmi2::types::fmi2Status;
use serde::{Deserialize, Serialize};

use super::*;

const X: u32 = 0;
const S: u32 = 1;
const K: u32 = 2;
const TS: u32 = 3;
const K2: u32 = 4;
const N: u32 = 5;
const KIND: u32 = 6;

#[derive(Clone, Debug, Serialize, Deserialize)]
struct Acc {
    k: f64,
    ts: f64,
    acc: f64,
}

impl FmuModel for Acc {
    fn info() -> ModelInfo {
        ModelInfo {
            identifier: "Acc",
            description: "test accumulator".into(),
            variables: vec![
                Variable::input(X, "x", 0.0, Some("V"), "input"),
                Variable::output(S, "s", Some("V"), Deps::All, "output"),
                Variable::parameter(K, "k", 1.0, None, "gain").range(Some(0.0), Some(10.0)),
                Variable::parameter(TS, "Ts", 0.1, Some("s"), "period"),
                Variable::calculated(K2, "k2", None, Deps::Only(vec![K]), "twice k"),
                Variable::integer_parameter(N, "n", 0, 0, 5, "an integer"),
                Variable::enum_parameter(KIND, "kind", "Kind", 2, "an enumeration"),
            ],
            enum_types: vec![EnumType {
                name: "Kind",
                description: "test",
                items: vec![
                    EnumItem { name: "One", value: 1, description: "1" },
                    EnumItem { name: "Two", value: 2, description: "2" },
                ],
            }],
            default_experiment: DefaultExperiment { start_time: 0.0, stop_time: 1.0, step_size: 0.1 },
            documentation: String::new(),
        }
    }

    fn initialize(values: &mut Values) -> Result<Self, ModelError> {
        let k = values.real(K);
        if k == 7.0 {
            return Err(ModelError::parameter("k", "seven is not allowed"));
        }
        values.set_real(K2, 2.0 * k);
        Ok(Acc { k, ts: values.real(TS), acc: 0.0 })
    }

    fn sample_period(&self) -> f64 {
        self.ts
    }

    fn outputs(&mut self, values: &mut Values) -> Result<(), ModelError> {
        values.set_real(S, self.acc + self.k * values.real(X));
        Ok(())
    }

    fn step(&mut self, values: &mut Values) -> Result<(), ModelError> {
        self.acc += self.k * values.real(X);
        Ok(())
    }
}

type Sink = Rc<RefCell<Vec<(fmi2Status, String, String)>>>;

fn new() -> (Instance<Acc>, Sink) {
    let sink: Sink = Rc::default();
    let mut log = Logger::silent();
    log.sink = Some(sink.clone());
    (Instance::<Acc>::new(log), sink)
}

fn running() -> (Instance<Acc>, Sink) {
    running_from(0.0)
}

/// Initialised (stepComplete) with the experiment starting at `start`.
fn running_from(start: f64) -> (Instance<Acc>, Sink) {
    let (mut i, s) = new();
    assert_eq!(i.setup_experiment(None, start, None), fmi2Status::Ok);
    assert_eq!(i.enter_initialization_mode(), fmi2Status::Ok);
    assert_eq!(i.exit_initialization_mode(), fmi2Status::Ok);
    (i, s)
}

/// The last logged error message (asserting there is one).
fn last_error(s: &Sink) -> String {
    let v = s.borrow();
    let e = v.iter().rev().find(|(st, _, _)| *st == fmi2Status::Error).expect("an error was logged");
    assert_eq!(e.1, "logStatusError");
    e.2.clone()
}

fn get(i: &mut Instance<Acc>, vr: u32) -> f64 {
    let mut out = [f64::NAN];
    assert_eq!(i.get_real(&[vr], &mut out), fmi2Status::Ok);
    out[0]
}

#[test]
fn test_model_table_is_valid() {
    check_model(&Acc::info()).unwrap();
}

#[test]
fn malformed_bounds_and_tunable_parameters_are_refused_by_name() {
    let with = |f: &dyn Fn(&mut Variable)| {
        let mut info = Acc::info();
        let v = info.variables.iter_mut().find(|v| v.vr == K).unwrap();
        f(v);
        check_model(&info)
    };
    let e = with(&|v| *v = v.clone().range(Some(2.0), Some(1.0))).unwrap_err();
    assert!(e.contains("min 2 > max 1"), "{e}");
    let e = with(&|v| *v = v.clone().range(None, Some(f64::NAN))).unwrap_err();
    assert!(e.contains("NaN"), "{e}");
    let e = with(&|v| v.variability = Variability::Tunable).unwrap_err();
    assert!(e.contains("tunable"), "{e}");
    // Equal bounds are well-formed.
    with(&|v| *v = v.clone().range(Some(1.0), Some(1.0))).unwrap_or_else(|e| panic!("{e}"));
}

#[test]
fn direct_feedthrough_is_lazy_and_does_not_advance_the_state() {
    let (mut i, _) = running();
    assert_eq!(i.set_real(&[X], &[2.0]), fmi2Status::Ok);
    assert_eq!(get(&mut i, S), 2.0);
    // Reading again, or changing the input and reading, must not commit anything.
    assert_eq!(get(&mut i, S), 2.0);
    assert_eq!(i.set_real(&[X], &[3.0]), fmi2Status::Ok);
    assert_eq!(get(&mut i, S), 3.0);
    assert_eq!(i.do_step(0.0, 0.1), fmi2Status::Ok);
    // acc = 3 now; s = 3 + x.
    assert_eq!(i.set_real(&[X], &[1.0]), fmi2Status::Ok);
    assert_eq!(get(&mut i, S), 4.0);
}

#[test]
fn a_multiple_of_ts_runs_sub_steps_with_inputs_held() {
    let (mut i, _) = running();
    i.set_real(&[X], &[1.5]);
    assert_eq!(i.do_step(0.0, 0.4), fmi2Status::Ok);
    assert_relative_eq!(i.time(), 0.4);
    i.set_real(&[X], &[0.0]);
    assert_eq!(get(&mut i, S), 4.0 * 1.5);
}

#[test]
fn accumulated_rounding_of_communication_points_is_tolerated() {
    let (mut i, _) = running();
    let mut t = 0.0;
    for _ in 0..1000 {
        assert_eq!(i.do_step(t, 0.1), fmi2Status::Ok);
        t += 0.1; // accumulates rounding error, as masters do
    }
    assert!((t - 100.0).abs() > 0.0, "the accumulated time is not exact");
    assert_relative_eq!(i.time(), 100.0);
}

/// The tolerance on the communication point is TIME_TOLERANCE_TS·Ts + 1e-12·|t| (its relative
/// part matters at large times): a point that only the relative part admits is still accepted,
/// one beyond both parts is refused. Ts = 0.1 s, t ≈ 1e9 s: tolerance 1e-4 + 1e-3 s.
#[test]
fn the_relative_time_tolerance_still_applies_at_large_times() {
    let (mut i, s) = running_from(1e9);
    assert_eq!(i.do_step(1e9 + 5e-4, 0.1), fmi2Status::Ok, "within 1e-12·|t|, beyond 1e-3·Ts");
    assert_eq!(i.do_step(1e9 + 0.1 - 5e-4, 0.1), fmi2Status::Ok);
    assert_eq!(i.do_step(1e9 + 0.2 + 2e-3, 0.1), fmi2Status::Error);
    assert!(last_error(&s).contains("communication point mismatch"));
}

#[test]
fn step_that_is_not_a_multiple_of_ts_is_refused() {
    let (mut i, s) = running();
    assert_eq!(i.do_step(0.0, 0.15), fmi2Status::Error);
    let m = last_error(&s);
    assert!(m.starts_with("fmi2DoStep:") && m.contains("not a whole multiple"), "{m}");
    assert_eq!(i.model_state(), ModelState::Error);
}

/// A step of 1e9 s is 1e10 samples of 0.1 s: refused at once, not computed for an hour. A step
/// of exactly MAX_SAMPLES_PER_STEP samples is still taken (a fraction of a second on this model).
#[test]
fn a_step_of_more_samples_than_the_cap_is_refused_at_once() {
    let cap = instance::MAX_SAMPLES_PER_STEP;
    let (mut i, s) = running();
    assert_eq!(i.do_step(0.0, (cap + 1) as f64 * 0.1), fmi2Status::Error);
    let m = last_error(&s);
    assert!(m.contains(&format!("is {} samples", cap + 1)) && m.contains("step in parts"), "{m}");
    let (mut i, s) = running();
    assert_eq!(i.do_step(0.0, 1e9), fmi2Status::Error);
    let m = last_error(&s);
    assert!(m.starts_with("fmi2DoStep:") && m.contains("10000000000 samples"), "{m}");
    let (mut i, _) = running();
    assert_eq!(i.do_step(0.0, cap as f64 * 0.1), fmi2Status::Ok);
    assert_relative_eq!(i.time(), cap as f64 * 0.1);
}

#[test]
fn zero_negative_and_nan_steps_are_refused() {
    for (t, h) in [(0.0, 0.0), (0.0, -0.1), (f64::NAN, 0.1), (0.0, f64::INFINITY)] {
        let (mut i, s) = running();
        assert_eq!(i.do_step(t, h), fmi2Status::Error);
        assert!(last_error(&s).starts_with("fmi2DoStep:"));
    }
}

#[test]
fn communication_point_mismatch_is_refused() {
    let (mut i, s) = running();
    assert_eq!(i.do_step(0.0, 0.1), fmi2Status::Ok);
    assert_eq!(i.do_step(0.2, 0.1), fmi2Status::Error);
    assert!(last_error(&s).contains("communication point mismatch"));
}

#[test]
fn stop_time_is_enforced_only_when_defined() {
    let (mut i, s) = new();
    i.setup_experiment(None, 0.0, Some(0.2));
    i.enter_initialization_mode();
    i.exit_initialization_mode();
    assert_eq!(i.do_step(0.0, 0.2), fmi2Status::Ok);
    assert_eq!(i.do_step(0.2, 0.1), fmi2Status::Error);
    assert!(last_error(&s).contains("stop time"));
    let (mut j, _) = running(); // no stop time: any number of steps
    assert_eq!(j.do_step(0.0, 10.0), fmi2Status::Ok);
}

#[test]
fn start_time_shifts_communication_points() {
    let (mut i, _) = running_from(5.0);
    assert_eq!(i.do_step(5.0, 0.1), fmi2Status::Ok);
    assert_relative_eq!(i.time(), 5.1);
}

#[test]
fn wrong_call_order_is_refused_with_a_reason() {
    let (mut i, s) = new();
    assert_eq!(i.do_step(0.0, 0.1), fmi2Status::Error);
    assert!(last_error(&s).contains("not allowed in state instantiated"));
    // After an error only getters, reset, set FMU state and free are allowed.
    assert_eq!(i.enter_initialization_mode(), fmi2Status::Error);
    assert!(last_error(&s).contains("state error"));
    assert_eq!(i.reset(), fmi2Status::Ok);
    assert_eq!(i.model_state(), ModelState::Instantiated);
    assert_eq!(i.exit_initialization_mode(), fmi2Status::Error);
    i.reset();
    let mut out = [0.0];
    assert_eq!(i.get_real(&[S], &mut out), fmi2Status::Error, "no getter before initialisation mode");
    i.reset();
    assert_eq!(i.terminate(), fmi2Status::Error);
}

#[test]
fn setting_a_fixed_parameter_after_initialisation_is_refused() {
    let (mut i, s) = running();
    assert_eq!(i.set_real(&[K], &[2.0]), fmi2Status::Error);
    assert!(last_error(&s).contains("k (vr 2) is a fixed parameter"));
}

#[test]
fn calculated_and_output_variables_cannot_be_set() {
    let (mut i, s) = new();
    assert_eq!(i.set_real(&[K2], &[1.0]), fmi2Status::Error);
    assert!(last_error(&s).contains("calculatedParameter"));
    i.reset();
    assert_eq!(i.set_real(&[S], &[1.0]), fmi2Status::Error);
    assert!(last_error(&s).contains("an output"));
}

#[test]
fn unknown_vr_and_wrong_type_are_refused() {
    let (mut i, s) = running();
    let mut out = [0.0];
    assert_eq!(i.get_real(&[99], &mut out), fmi2Status::Error);
    assert!(last_error(&s).contains("value reference 99 is not a variable of Acc"));
    i.reset();
    let (mut i, s) = running();
    assert_eq!(i.get_real(&[N], &mut out), fmi2Status::Error);
    assert!(last_error(&s).contains("n (Integer), not Real"));
    let (mut i, s) = running();
    let mut iout = [0];
    assert_eq!(i.get_integer(&[K], &mut iout), fmi2Status::Error);
    assert!(last_error(&s).contains("k (Real), not Integer"));
    let (mut i, s) = running();
    assert_eq!(i.get_boolean(&[K], &mut iout), fmi2Status::Error);
    assert!(last_error(&s).contains("not Boolean"));
    let (mut i, s) = running();
    assert_eq!(i.no_strings("fmi2GetString", state::Call::Get, &[K]), fmi2Status::Error);
    assert!(last_error(&s).contains("not String"));
    let (mut i, _) = running();
    assert_eq!(i.no_strings("fmi2GetString", state::Call::Get, &[]), fmi2Status::Ok);
}

#[test]
fn non_finite_and_out_of_range_values_are_refused_atomically() {
    let (mut i, s) = running();
    assert_eq!(i.set_real(&[X], &[f64::NAN]), fmi2Status::Error);
    assert!(last_error(&s).contains("x must be finite"));
    let (mut i, s) = new();
    // The first value is fine, the second is not: nothing is applied.
    assert_eq!(i.set_real(&[X, K], &[5.0, 11.0]), fmi2Status::Error);
    assert!(last_error(&s).contains("k = 11 is above its maximum 10"));
    i.reset();
    i.enter_initialization_mode();
    assert_eq!(get(&mut i, X), 0.0);
    assert_eq!(i.set_integer(&[N], &[6]), fmi2Status::Error);
    assert!(last_error(&s).contains("above its maximum 5"));
    i.reset();
    assert_eq!(i.set_integer(&[KIND], &[3]), fmi2Status::Error);
    assert!(last_error(&s).contains("not an item of enumeration Kind"));
    i.reset();
    assert_eq!(i.set_integer(&[KIND], &[1]), fmi2Status::Ok);
}

#[test]
fn calculated_parameters_are_available_during_initialisation() {
    let (mut i, _) = new();
    i.enter_initialization_mode();
    i.set_real(&[K], &[3.0]);
    assert_eq!(get(&mut i, K2), 6.0);
    i.set_real(&[K], &[4.0]); // changing a parameter again redoes the design
    assert_eq!(get(&mut i, K2), 8.0);
    assert_eq!(i.exit_initialization_mode(), fmi2Status::Ok);
    assert_eq!(get(&mut i, K2), 8.0);
}

#[test]
fn invalid_parameters_fail_exit_initialization_with_the_model_reason() {
    let (mut i, s) = new();
    i.enter_initialization_mode();
    i.set_real(&[K], &[7.0]);
    assert_eq!(i.exit_initialization_mode(), fmi2Status::Error);
    assert_eq!(last_error(&s), "fmi2ExitInitializationMode: parameter k: seven is not allowed");
}

#[test]
fn reset_restores_start_values() {
    let (mut i, _) = new();
    i.set_real(&[K], &[2.0]);
    i.enter_initialization_mode();
    i.exit_initialization_mode();
    i.set_real(&[X], &[1.0]);
    i.do_step(0.0, 0.1);
    assert_eq!(i.reset(), fmi2Status::Ok);
    i.enter_initialization_mode();
    assert_eq!(get(&mut i, K), 1.0);
    i.exit_initialization_mode();
    assert_eq!(get(&mut i, S), 0.0);
}

/// After fmi2Error the getters stay allowed: an output whose input changed before the error is
/// computed from it, s = acc + k·x = 1.0 + 1·2.5 after one step at x = 1, not the 2.0 read before
/// (a stored slot would give that); the calculated parameter k2 = 2k stays readable.
#[test]
fn an_output_read_after_an_error_is_computed_not_stale() {
    let (mut i, s) = running();
    assert_eq!(i.set_real(&[X], &[1.0]), fmi2Status::Ok);
    assert_eq!(i.do_step(0.0, 0.1), fmi2Status::Ok);
    assert_eq!(get(&mut i, S), 2.0);
    assert_eq!(i.set_real(&[X], &[2.5]), fmi2Status::Ok);
    assert_eq!(i.do_step(123.0, 0.1), fmi2Status::Error);
    assert!(last_error(&s).contains("communication point mismatch"));
    assert_eq!(i.model_state(), ModelState::Error);
    assert_eq!(get(&mut i, S), 3.5);
    assert_eq!(get(&mut i, X), 2.5);
    assert_eq!(get(&mut i, K2), 2.0);
}

/// Without a model of the present parameters (its build refused: k = 7) nothing computed is
/// given after the error, where the stored start value would pass for it.
#[test]
fn after_a_refused_model_nothing_computed_is_read() {
    let (mut i, s) = new();
    assert_eq!(i.setup_experiment(None, 0.0, None), fmi2Status::Ok);
    assert_eq!(i.set_real(&[K], &[7.0]), fmi2Status::Ok);
    assert_eq!(i.enter_initialization_mode(), fmi2Status::Ok);
    assert_eq!(i.exit_initialization_mode(), fmi2Status::Error);
    assert!(last_error(&s).contains("seven is not allowed"));
    for vr in [S, K2] {
        let mut out = [f64::NAN];
        assert_eq!(i.get_real(&[vr], &mut out), fmi2Status::Error, "vr {vr}");
        assert!(last_error(&s).contains("no model of the present parameters"), "{}", last_error(&s));
    }
    assert_eq!(get(&mut i, K), 7.0, "what was set stays readable");
}

#[test]
fn fmu_state_rolls_back_and_recovers_from_error() {
    let (mut i, _) = running();
    i.set_real(&[X], &[1.0]);
    i.do_step(0.0, 0.1);
    let snap = i.get_fmu_state().unwrap();
    let mut first = Vec::new();
    for k in 1..5 {
        i.set_real(&[X], &[k as f64]);
        first.push(get(&mut i, S));
        i.do_step(0.1 * k as f64, 0.1);
    }
    // Provoke the error state, then restore.
    assert_eq!(i.do_step(123.0, 0.1), fmi2Status::Error);
    assert_eq!(i.model_state(), ModelState::Error);
    assert_eq!(i.set_fmu_state(snap.as_ref()), fmi2Status::Ok);
    assert_eq!(i.model_state(), ModelState::StepComplete);
    // Round trip through bytes too.
    let bytes = i.serialize_fmu_state("fmi2SerializeFMUstate", snap.as_ref()).unwrap();
    let back = i.deserialize_fmu_state(&bytes).unwrap();
    assert_eq!(i.set_fmu_state(back.as_ref()), fmi2Status::Ok);
    let mut second = Vec::new();
    for k in 1..5 {
        i.set_real(&[X], &[k as f64]);
        second.push(get(&mut i, S));
        assert_eq!(i.do_step(0.1 * k as f64, 0.1), fmi2Status::Ok);
    }
    assert_eq!(first, second);
}

#[test]
fn foreign_or_corrupt_states_are_refused() {
    let (mut i, s) = running();
    let foreign: Box<dyn std::any::Any> = Box::new(42u32);
    assert_eq!(i.set_fmu_state(foreign.as_ref()), fmi2Status::Error);
    assert!(last_error(&s).contains("not made by a Acc instance"));
    let (mut i, s) = running();
    assert!(i.deserialize_fmu_state(b"junk").is_err());
    assert!(last_error(&s).contains("not a serialised EPA FMU state"));
}

#[test]
fn debug_logging_follows_set_debug_logging_and_errors_always_log() {
    let (mut i, s) = new();
    assert!(!i.logger().debug_enabled());
    assert_eq!(i.set_debug_logging(true, &["logAll".into()]), fmi2Status::Ok);
    i.enter_initialization_mode();
    i.exit_initialization_mode();
    assert!(s.borrow().iter().any(|(st, cat, m)| *st == fmi2Status::Ok && cat == "logAll" && m.contains("Ts = 0.1")));
    assert_eq!(i.set_debug_logging(false, &[]), fmi2Status::Ok);
    let n = s.borrow().len();
    i.do_step(0.0, 0.1);
    assert_eq!(s.borrow().len(), n, "no debug output when logging is off");
    i.do_step(5.0, 0.1);
    assert_eq!(s.borrow().len(), n + 1, "errors are logged even with logging off");
    let (mut j, s) = new();
    assert_eq!(j.set_debug_logging(true, &["logNonsense".into()]), fmi2Status::Error);
    assert!(last_error(&s).contains("unknown log category \"logNonsense\""));
}

#[test]
fn terminated_allows_getters_and_reset_only() {
    let (mut i, _) = running();
    assert_eq!(i.terminate(), fmi2Status::Ok);
    assert_eq!(get(&mut i, S), 0.0);
    assert_eq!(i.do_step(0.0, 0.1), fmi2Status::Error);
    assert_eq!(i.reset(), fmi2Status::Ok);
}

#[test]
fn xml_lists_every_variable_and_the_model_structure() {
    let x = xml::model_description(&Acc::info());
    assert!(x.contains(r#"fmiVersion="2.0""#));
    assert_eq!(x.matches("<ScalarVariable ").count(), 7);
    // s (index 2) depends on the input x (index 1); k2 (index 5) on k (index 3).
    assert!(x.contains(
        r#"<Outputs>
      <Unknown index="2" dependencies="1"/>"#
    ));
    assert!(x.contains(r#"<Unknown index="5" dependencies="3"/>"#));
    assert!(x.contains(r#"<Unknown index="2"/>"#), "initial unknown s depends on everything");
    assert!(x.contains(r#"stepSize="0.1""#));
    // The GUID is a hash of the content: a different table gives a different GUID.
    let mut other = Acc::info();
    other.variables[2].start = Some(Value::Real(2.0));
    assert_ne!(xml::guid(&other), xml::guid(&Acc::info()));
}

/// A model whose step panics: the C boundary must turn the panic into fmi2Error + a logged reason.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct Panicky(Acc);

impl FmuModel for Panicky {
    fn info() -> ModelInfo {
        ModelInfo { identifier: "Panicky", ..Acc::info() }
    }
    fn initialize(values: &mut Values) -> Result<Self, ModelError> {
        Acc::initialize(values).map(Panicky)
    }
    fn sample_period(&self) -> f64 {
        self.0.ts
    }
    fn outputs(&mut self, values: &mut Values) -> Result<(), ModelError> {
        self.0.outputs(values)
    }
    fn step(&mut self, _values: &mut Values) -> Result<(), ModelError> {
        panic!("deliberate test panic")
    }
}

#[test]
fn a_panic_in_a_model_becomes_fmi2error_at_the_c_boundary() {
    let sink: Sink = Rc::default();
    let mut log = Logger::silent();
    log.sink = Some(sink.clone());
    let c = ffi::register_for_test(Box::new(Instance::<Panicky>::new(log)));
    unsafe {
        assert_eq!(ffi::fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), fmi2Status::Ok);
        assert_eq!(ffi::fmi2EnterInitializationMode(c), fmi2Status::Ok);
        assert_eq!(ffi::fmi2ExitInitializationMode(c), fmi2Status::Ok);
        assert_eq!(ffi::fmi2DoStep(c, 0.0, 0.1, 1), fmi2Status::Error);
        let m = last_error(&sink);
        assert!(m.starts_with("fmi2DoStep: internal error (panic: deliberate test panic)"), "{m}");
        // The instance is in the error state and can be reset.
        assert_eq!(ffi::fmi2Reset(c), fmi2Status::Ok);
        ffi::fmi2FreeInstance(c);
        assert_eq!(ffi::fmi2Reset(c), fmi2Status::Error, "freed: refused, not dereferenced");
    }
}
