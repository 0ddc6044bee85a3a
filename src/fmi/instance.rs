//! One FMU instance, generic over its model: the state machine, every argument check, the
//! communication-point and step-size rules, lazy output evaluation and the FMU state. Pure Rust
//! (no raw pointers), so it is unit-tested directly; `ffi` only converts C arguments.
//!
//! Every failure is logged as `"<function>: <reason>"` through the host's logger, returns
//! fmi2Error and moves the instance to the `error` state (standard §2.1.3: after fmi2Error the
//! host may only read values, restore an FMU state, reset or free the instance).

use std::any::Any;

use fmi_rs::fmi2::types::fmi2Status;
use serde::{Deserialize, Serialize};

use super::fmu_state;
use super::logger::Logger;
use super::model::{FmuModel, ModelInfo};
use super::state::{Call, ModelState};
use super::variables::{Access, Causality, Value, Values, Variability, Variable};
use super::vr_table::{is_computed, Tables};
use super::xml;

/// Relative tolerance (in sample periods) for comparing a communication point with the
/// instance's time: masters accumulate t += h and the last step of a run is often off by rounding.
pub const TIME_TOLERANCE_TS: f64 = 1e-3;

/// The most samples one fmi2DoStep takes (11.6 days at Ts = 10 ms, about a second of compute): a
/// longer step is refused at once rather than leaving the host waiting for hours on a call it
/// cannot cancel (a step of 1e9 s would be 1e11 samples).
pub const MAX_SAMPLES_PER_STEP: u64 = 100_000_000;

/// A reason to refuse a call (logged, then fmi2Error).
type Fail = String;

/// The part of an instance that an FMU state captures.
#[derive(Clone, Serialize, Deserialize)]
#[serde(bound = "M: FmuModel")]
struct Core<M> {
    state: ModelState,
    values: Values,
    model: Option<M>,
    start_time: f64,
    stop_time: Option<f64>,
    /// Samples done since the start time: t = start_time + steps·Ts (no accumulated rounding).
    steps: u64,
    /// Outputs in `values` are those of the current inputs and state.
    outputs_valid: bool,
    /// A parameter changed since `model` was built.
    params_dirty: bool,
}

impl<M: FmuModel> Core<M> {
    fn fresh(info: &ModelInfo) -> Self {
        Core {
            state: ModelState::Instantiated,
            values: Values::from_table(&info.variables),
            model: None,
            start_time: 0.0,
            stop_time: None,
            steps: 0,
            outputs_valid: false,
            params_dirty: true,
        }
    }
}

/// The object-safe face of an instance that the C functions call. All methods log their own
/// failures; `Err(status)` means "return this status to the host".
pub trait Fmu {
    fn logger(&self) -> &Logger;
    fn guid(&self) -> &str;
    fn model_state(&self) -> ModelState;
    /// Current time (start time + samples · Ts).
    fn time(&self) -> f64;
    /// Refuse a call with a reason (used by the C layer for NULL pointers and unsupported features).
    fn fail(&mut self, func: &str, reason: &str) -> fmi2Status;
    /// A panic escaped the model: log it and go to the error state.
    fn on_panic(&mut self, func: &str, what: &str) -> fmi2Status;
    /// The state-machine check alone (for calls the C layer answers itself).
    fn check(&mut self, func: &str, call: Call) -> Result<(), fmi2Status>;
    fn set_debug_logging(&mut self, on: bool, categories: &[String]) -> fmi2Status;
    fn setup_experiment(&mut self, tolerance: Option<f64>, start: f64, stop: Option<f64>) -> fmi2Status;
    fn enter_initialization_mode(&mut self) -> fmi2Status;
    fn exit_initialization_mode(&mut self) -> fmi2Status;
    fn terminate(&mut self) -> fmi2Status;
    fn reset(&mut self) -> fmi2Status;
    fn get_real(&mut self, vr: &[u32], out: &mut [f64]) -> fmi2Status;
    fn get_integer(&mut self, vr: &[u32], out: &mut [i32]) -> fmi2Status;
    fn get_boolean(&mut self, vr: &[u32], out: &mut [i32]) -> fmi2Status;
    fn set_real(&mut self, vr: &[u32], values: &[f64]) -> fmi2Status;
    fn set_integer(&mut self, vr: &[u32], values: &[i32]) -> fmi2Status;
    fn set_boolean(&mut self, vr: &[u32], values: &[i32]) -> fmi2Status;
    /// fmi2Get/SetString: the models have no String variable, so any VR is refused.
    fn no_strings(&mut self, func: &str, call: Call, vr: &[u32]) -> fmi2Status;
    fn do_step(&mut self, t: f64, h: f64) -> fmi2Status;
    fn get_fmu_state(&mut self) -> Result<Box<dyn Any>, fmi2Status>;
    fn set_fmu_state(&mut self, state: &dyn Any) -> fmi2Status;
    fn serialize_fmu_state(&mut self, func: &str, state: &dyn Any) -> Result<Vec<u8>, fmi2Status>;
    fn deserialize_fmu_state(&mut self, bytes: &[u8]) -> Result<Box<dyn Any>, fmi2Status>;
}

/// One instance of model `M`.
pub struct Instance<M: FmuModel> {
    info: ModelInfo,
    guid: String,
    log: Logger,
    core: Core<M>,
    /// Lookup tables built once at instantiation, so that the per-step calls neither search the
    /// variable table nor allocate.
    tables: Tables,
}

impl<M: FmuModel> Instance<M> {
    pub fn new(log: Logger) -> Self {
        let info = M::info();
        let guid = xml::guid(&info);
        let core = Core::fresh(&info);
        let tables = Tables::new(&info);
        let inst = Instance { info, guid, log, core, tables };
        inst.log.debug(|| format!("instantiated {} (GUID {})", inst.info.identifier, inst.guid));
        inst
    }

    pub fn info(&self) -> &ModelInfo {
        &self.info
    }

    /// Log a failure, enter the error state, and produce fmi2Error.
    fn refuse(&mut self, func: &str, reason: &str) -> fmi2Status {
        self.log.error(&format!("{func}: {reason}"));
        if self.core.state != ModelState::Fatal {
            self.core.state = ModelState::Error;
        }
        fmi2Status::Error
    }

    fn finish(&mut self, func: &str, r: Result<(), Fail>) -> fmi2Status {
        match r {
            Ok(()) => fmi2Status::Ok,
            Err(reason) => self.refuse(func, &reason),
        }
    }

    fn guard(&self, _func: &str, call: Call) -> Result<(), Fail> {
        if self.core.state.allows(call) {
            Ok(())
        } else {
            let hint = match (self.core.state, call) {
                (ModelState::Instantiated, Call::DoStep | Call::Get) => {
                    " (call fmi2EnterInitializationMode and fmi2ExitInitializationMode first)"
                }
                (ModelState::Error, _) => {
                    " (after fmi2Error only getters, fmi2SetFMUstate, fmi2Reset and fmi2FreeInstance are allowed)"
                }
                (ModelState::Fatal, _) => " (only fmi2FreeInstance is allowed)",
                _ => "",
            };
            Err(format!("illegal call sequence: not allowed in state {}{hint}", self.core.state.name()))
        }
    }

    fn ts(&self) -> Option<f64> {
        self.core.model.as_ref().map(|m| m.sample_period())
    }

    fn now(&self) -> f64 {
        // Via i64: a single conversion instruction (a sample count never reaches 2^63).
        self.core.start_time + self.core.steps as i64 as f64 * self.ts().unwrap_or(0.0)
    }

    /// The variable at `vr` and its position in the table, if it is accessed with `access`.
    fn lookup(&self, vr: u32, access: Access) -> Result<(usize, &Variable), Fail> {
        let Some(i) = self.tables.index(vr) else {
            return Err(format!("value reference {vr} is not a variable of {}", self.info.identifier));
        };
        let v = &self.info.variables[i];
        if v.kind.access() != access {
            return Err(format!(
                "value reference {vr} is {} ({}), not {}: use fmi2Get/Set{}",
                v.name,
                v.kind.element(),
                access.name(),
                v.kind.access().name()
            ));
        }
        Ok((i, v))
    }

    /// (Re)build the model from the parameters if they changed.
    fn ensure_model(&mut self) -> Result<(), Fail> {
        if self.core.model.is_none() || self.core.params_dirty {
            let model = M::initialize(&mut self.core.values).map_err(|e| e.to_string())?;
            let ts = model.sample_period();
            if !(ts.is_finite() && ts > 0.0) {
                return Err(format!("the sample period must be positive (got {ts})"));
            }
            self.core.model = Some(model);
            self.core.params_dirty = false;
            self.core.outputs_valid = false;
            let summary = self.calculated_summary();
            self.log.debug(|| format!("initialised with Ts = {ts} s{summary}"));
        }
        Ok(())
    }

    fn calculated_summary(&self) -> String {
        let mut s = String::new();
        for v in self.info.variables.iter().filter(|v| v.causality == Causality::CalculatedParameter) {
            if let Some(Value::Real(x)) = self.core.values.get(v.vr) {
                s.push_str(&format!(", {} = {x}", v.name));
            }
        }
        s
    }

    /// Inlined: it runs on every read of an output (the per-step fmi2GetReal); what only a
    /// failure needs is out of line.
    #[inline(always)]
    fn ensure_outputs(&mut self) -> Result<(), Fail> {
        if self.core.outputs_valid {
            return Ok(());
        }
        let Some(model) = self.core.model.as_mut() else {
            return Err(no_model());
        };
        if let Err(e) = model.outputs(&mut self.core.values) {
            return Err(model_failed(e));
        }
        for &vr in &self.tables.outputs {
            if let Some(x) = self.core.values.real_at(vr) {
                if !x.is_finite() {
                    return Err(self.non_finite_output(vr, x));
                }
            }
        }
        self.core.outputs_valid = true;
        Ok(())
    }

    #[cold]
    #[inline(never)]
    fn non_finite_output(&self, vr: u32, x: f64) -> Fail {
        let name = self.tables.index(vr).map_or("?", |i| self.info.variables[i].name.as_str());
        format!("the model produced a non-finite output {name} = {x}")
    }

    /// Make a computed value current before it is read.
    fn prepare_get(&mut self, causality: Causality) -> Result<(), Fail> {
        if !is_computed(causality) {
            return Ok(());
        }
        match self.core.state {
            ModelState::InitializationMode => {
                self.ensure_model()?;
                self.ensure_outputs()
            }
            ModelState::StepComplete | ModelState::Terminated => self.ensure_outputs(),
            // In the error state getters stay allowed, for diagnostics: a computed value is given
            // only when it is current. An output not computed since its inputs changed is computed
            // now; without a model of the present parameters (none built, or parameters changed
            // since) nothing computed is, and a stored start value or a stale one would pass for it.
            ModelState::Error => {
                if self.core.model.is_none() || self.core.params_dirty {
                    return Err("after the error there is no model of the present parameters to compute it from".into());
                }
                if causality == Causality::CalculatedParameter {
                    return Ok(()); // computed with the model, which is current
                }
                self.ensure_outputs().map_err(|e| format!("after the error the output cannot be computed: {e}"))
            }
            _ => Ok(()),
        }
    }

    fn get_values(
        &mut self,
        func: &str,
        access: Access,
        vrs: &[u32],
        mut write: impl FnMut(usize, Value),
    ) -> fmi2Status {
        let r = (|| {
            self.guard(func, Call::Get)?;
            for (i, &vr) in vrs.iter().enumerate() {
                let causality = match self.tables.slot(vr) {
                    Some(s) if s.access == access => s.causality,
                    _ => self.lookup(vr, access)?.1.causality,
                };
                self.prepare_get(causality)?;
                let value = self.core.values.get(vr).ok_or_else(|| format!("internal: no slot for vr {vr}"))?;
                write(i, value);
            }
            Ok(())
        })();
        self.finish(func, r)
    }

    /// May variable `v` be set in the current state?
    fn settable_now(&self, v: &Variable) -> Result<(), Fail> {
        if !v.is_settable() {
            return Err(format!("{} (vr {}) is {}: it cannot be set", v.name, v.vr, causality_name(v.causality)));
        }
        match self.core.state {
            ModelState::Instantiated | ModelState::InitializationMode => Ok(()),
            ModelState::StepComplete if v.causality == Causality::Input || v.variability == Variability::Tunable => {
                Ok(())
            }
            ModelState::StepComplete => Err(format!(
                "{} (vr {}) is a fixed parameter: it can only be set before fmi2ExitInitializationMode",
                v.name, v.vr
            )),
            s => Err(format!("{} cannot be set in state {}", v.name, s.name())),
        }
    }

    fn set_values(&mut self, func: &str, access: Access, vrs: &[u32], value: impl Fn(usize) -> Value) -> fmi2Status {
        let r = (|| {
            self.guard(func, Call::Set)?;
            // Check everything first: a refused call changes nothing.
            let state = self.core.state;
            for (i, &vr) in vrs.iter().enumerate() {
                let x = value(i);
                let quick = match (self.tables.slot(vr), x) {
                    (Some(s), Value::Real(x)) => s.accepts_real(state, x),
                    _ => false,
                };
                if !quick {
                    let (index, v) = self.lookup(vr, access)?;
                    self.settable_now(v)?;
                    v.check_value(x, &self.tables.enum_values[index])?;
                }
            }
            for (i, &vr) in vrs.iter().enumerate() {
                let causality = self.tables.slot(vr).map(|s| s.causality);
                self.core.values.put(vr, value(i));
                self.core.outputs_valid = false;
                if causality == Some(Causality::Parameter) {
                    self.core.params_dirty = true;
                }
            }
            Ok(())
        })();
        self.finish(func, r)
    }

    /// fmi2GetReal in stepComplete when every VR is a Real variable (the per-step case): one
    /// state compare, then per VR a table load and a type compare. `false` = nothing decided, run
    /// the full checks (which also produce the message). Outputs are evaluated at most once.
    #[inline(always)]
    fn get_real_fast(&mut self, vrs: &[u32], out: &mut [f64]) -> bool {
        if self.core.state != ModelState::StepComplete {
            return false;
        }
        for (o, &vr) in out.iter_mut().zip(vrs) {
            let Some(slot) = self.tables.by_vr.get(vr as usize) else { return false };
            if slot.access != Access::Real {
                return false; // not a variable (EMPTY is String), or not a Real
            }
            if slot.computed && !self.core.outputs_valid && self.ensure_outputs().is_err() {
                return false;
            }
            match self.core.values.real_at(vr) {
                Some(x) => *o = x,
                None => return false,
            }
        }
        true
    }

    /// fmi2SetReal in stepComplete when every value is surely acceptable (an input or tunable
    /// Real, finite, within its bounds): all checked before anything is stored. `false` = nothing
    /// changed, run the full checks.
    #[inline(always)]
    fn set_real_fast(&mut self, vrs: &[u32], xs: &[f64]) -> bool {
        if self.core.state != ModelState::StepComplete {
            return false;
        }
        let mut params = false;
        for (&vr, &x) in vrs.iter().zip(xs) {
            match self.tables.by_vr.get(vr as usize) {
                Some(s) if s.accepts_real(ModelState::StepComplete, x) => params |= s.parameter,
                _ => return false,
            }
        }
        for (&vr, &x) in vrs.iter().zip(xs) {
            self.core.values.set_real(vr, x);
        }
        self.core.outputs_valid = false;
        self.core.params_dirty |= params;
        true
    }

    /// fmi2DoStep of exactly one sample from the instance's own time (the per-step case), when
    /// the arguments surely pass [`Self::step_checks`]: steps and returns `Some(status)`. `None` =
    /// nothing done, run the full checks (which also produce the message).
    #[inline(always)]
    fn do_one_sample(&mut self, t: f64, h: f64) -> Option<fmi2Status> {
        if self.core.state != ModelState::StepComplete {
            return None;
        }
        let core = &mut self.core;
        let model = core.model.as_mut()?;
        let ts = model.sample_period();
        if h != ts {
            return None;
        }
        let now = core.start_time + core.steps as i64 as f64 * ts;
        // The tolerance of `step_checks` without its `1e-12·|now|` term: never larger, so what
        // passes here passes there too; a point only that term admits takes the full checks.
        let tol_t = TIME_TOLERANCE_TS * ts;
        // Also false for a NaN or infinite t (no separate finiteness test needed).
        let in_time = (t - now).abs() <= tol_t;
        if !(in_time && core.stop_time.is_none_or(|stop| now + ts <= stop + tol_t)) {
            return None;
        }
        core.outputs_valid = false;
        Some(match model.step(&mut core.values) {
            Ok(()) => {
                core.steps += 1;
                fmi2Status::Ok
            }
            Err(e) => self.step_failed(now, e),
        })
    }

    #[cold]
    #[inline(never)]
    fn step_failed(&mut self, now: f64, e: super::model::ModelError) -> fmi2Status {
        self.refuse("fmi2DoStep", &format!("step at t = {now} s: {e}"))
    }

    /// fmi2GetReal with every check (and its message); out of line, off the per-step path.
    #[cold]
    #[inline(never)]
    fn get_real_slow(&mut self, vr: &[u32], out: &mut [f64]) -> fmi2Status {
        self.get_values("fmi2GetReal", Access::Real, vr, |i, v| {
            if let Value::Real(x) = v {
                out[i] = x;
            }
        })
    }

    /// fmi2SetReal with every check (and its message); out of line, off the per-step path.
    #[cold]
    #[inline(never)]
    fn set_real_slow(&mut self, vr: &[u32], values: &[f64]) -> fmi2Status {
        self.set_values("fmi2SetReal", Access::Real, vr, |i| Value::Real(values[i]))
    }

    /// fmi2DoStep with every check (and its message); out of line, off the per-step path.
    #[cold]
    #[inline(never)]
    fn do_step_slow(&mut self, t: f64, h: f64) -> fmi2Status {
        let func = "fmi2DoStep";
        let r = (|| {
            self.guard(func, Call::DoStep)?;
            let n = self.step_checks(t, h)?;
            let ts = self.ts().ok_or("internal: no model")?;
            let core = &mut self.core;
            let model = core.model.as_mut().ok_or("internal: no model")?;
            // Before the samples: a sample that fails part-way leaves no output of before the step.
            core.outputs_valid = false;
            for _ in 0..n {
                let (start, k) = (core.start_time, core.steps);
                model.step(&mut core.values).map_err(|e| format!("step at t = {} s: {e}", start + k as f64 * ts))?;
                core.steps += 1;
            }
            self.core.outputs_valid = false;
            Ok(())
        })();
        self.finish(func, r)
    }

    fn step_checks(&self, t: f64, h: f64) -> Result<u64, Fail> {
        let ts = self.ts().ok_or("internal: no model")?;
        if !t.is_finite() || !h.is_finite() {
            return Err(format!("non-finite arguments (currentCommunicationPoint = {t}, communicationStepSize = {h})"));
        }
        if h <= 0.0 {
            return Err(format!("communicationStepSize must be positive (got {h})"));
        }
        let now = self.now();
        let tol_t = TIME_TOLERANCE_TS * ts + 1e-12 * now.abs();
        if (t - now).abs() > tol_t {
            return Err(format!(
                "communication point mismatch: currentCommunicationPoint = {t} s but the instance is at t = {now} s \
                 (start {} s + {} samples of Ts = {ts} s)",
                self.core.start_time, self.core.steps
            ));
        }
        // Nearest whole number of samples (a cast, not libm's round: this runs on every step;
        // h > 0 here, and a huge ratio saturates and fails the check below).
        let n = if h == ts { 1.0 } else { ((h / ts + 0.5) as u64) as f64 };
        if n < 1.0 || (h - n * ts).abs() > 1e-6 * h + 1e-12 * now.abs() {
            return Err(format!(
                "communicationStepSize = {h} s is not a whole multiple of the sample period Ts = {ts} s \
                 (this is a discrete block: use Ts or k·Ts)"
            ));
        }
        if n > MAX_SAMPLES_PER_STEP as f64 {
            return Err(format!(
                "communicationStepSize = {h} s is {} samples of Ts = {ts} s; one step takes at most \
                 {MAX_SAMPLES_PER_STEP} (step in parts)",
                n as u64
            ));
        }
        if let Some(stop) = self.core.stop_time {
            if now + n * ts > stop + tol_t {
                return Err(format!(
                    "the step to t = {} s would pass the stop time {stop} s set by fmi2SetupExperiment",
                    now + n * ts
                ));
            }
        }
        Ok(n as u64)
    }

    fn snapshot(&self, state: &dyn Any) -> Result<Core<M>, Fail> {
        state
            .downcast_ref::<Core<M>>()
            .cloned()
            .ok_or_else(|| format!("the FMU state was not made by a {} instance", self.info.identifier))
    }
}

#[cold]
#[inline(never)]
fn model_failed(e: super::model::ModelError) -> Fail {
    e.to_string()
}

#[cold]
#[inline(never)]
fn no_model() -> Fail {
    "internal: no model to compute outputs".into()
}

fn causality_name(c: Causality) -> &'static str {
    match c {
        Causality::Parameter => "a parameter",
        Causality::CalculatedParameter => "a calculatedParameter",
        Causality::Input => "an input",
        Causality::Output => "an output",
        Causality::Local => "a local variable",
    }
}

impl<M: FmuModel> Fmu for Instance<M> {
    fn logger(&self) -> &Logger {
        &self.log
    }

    fn guid(&self) -> &str {
        &self.guid
    }

    fn model_state(&self) -> ModelState {
        self.core.state
    }

    fn time(&self) -> f64 {
        self.now()
    }

    fn fail(&mut self, func: &str, reason: &str) -> fmi2Status {
        self.refuse(func, reason)
    }

    fn on_panic(&mut self, func: &str, what: &str) -> fmi2Status {
        self.refuse(func, &format!("internal error (panic: {what}); the instance must be reset or restored"))
    }

    fn check(&mut self, func: &str, call: Call) -> Result<(), fmi2Status> {
        match self.guard(func, call) {
            Ok(()) => Ok(()),
            Err(reason) => Err(self.refuse(func, &reason)),
        }
    }

    fn set_debug_logging(&mut self, on: bool, categories: &[String]) -> fmi2Status {
        let func = "fmi2SetDebugLogging";
        let r = self.guard(func, Call::SetDebugLogging).and_then(|_| self.log.set_debug_logging(on, categories));
        self.finish(func, r)
    }

    fn setup_experiment(&mut self, tolerance: Option<f64>, start: f64, stop: Option<f64>) -> fmi2Status {
        let func = "fmi2SetupExperiment";
        let r = (|| {
            self.guard(func, Call::SetupExperiment)?;
            if !start.is_finite() {
                return Err(format!("startTime must be finite (got {start})"));
            }
            if let Some(stop) = stop {
                if !stop.is_finite() || stop < start {
                    return Err(format!("stopTime = {stop} must be finite and not before startTime = {start}"));
                }
            }
            self.core.start_time = start;
            self.core.stop_time = stop;
            self.log.debug(|| {
                let stop = stop.map_or("none".to_string(), |t| format!("{t} s"));
                let tolerance = tolerance.map_or("none".to_string(), |t| format!("{t} (unused by a discrete block)"));
                format!("setup: start {start} s, stop {stop}, tolerance {tolerance}")
            });
            Ok(())
        })();
        self.finish(func, r)
    }

    fn enter_initialization_mode(&mut self) -> fmi2Status {
        let func = "fmi2EnterInitializationMode";
        let r =
            self.guard(func, Call::EnterInitializationMode).map(|_| self.core.state = ModelState::InitializationMode);
        self.finish(func, r)
    }

    fn exit_initialization_mode(&mut self) -> fmi2Status {
        let func = "fmi2ExitInitializationMode";
        let r = (|| {
            self.guard(func, Call::ExitInitializationMode)?;
            self.ensure_model()?;
            self.core.steps = 0;
            self.core.state = ModelState::StepComplete;
            Ok(())
        })();
        self.finish(func, r)
    }

    fn terminate(&mut self) -> fmi2Status {
        let func = "fmi2Terminate";
        let r = self.guard(func, Call::Terminate).map(|_| self.core.state = ModelState::Terminated);
        self.finish(func, r)
    }

    fn reset(&mut self) -> fmi2Status {
        let func = "fmi2Reset";
        let r = self.guard(func, Call::Reset).map(|_| self.core = Core::fresh(&self.info));
        self.finish(func, r)
    }

    #[inline(always)]
    fn get_real(&mut self, vr: &[u32], out: &mut [f64]) -> fmi2Status {
        if self.get_real_fast(vr, out) {
            return fmi2Status::Ok;
        }
        self.get_real_slow(vr, out)
    }

    fn get_integer(&mut self, vr: &[u32], out: &mut [i32]) -> fmi2Status {
        self.get_values("fmi2GetInteger", Access::Integer, vr, |i, v| {
            if let Value::Integer(x) = v {
                out[i] = x;
            }
        })
    }

    fn get_boolean(&mut self, vr: &[u32], out: &mut [i32]) -> fmi2Status {
        self.get_values("fmi2GetBoolean", Access::Boolean, vr, |i, v| {
            if let Value::Boolean(b) = v {
                out[i] = b as i32;
            }
        })
    }

    #[inline(always)]
    fn set_real(&mut self, vr: &[u32], values: &[f64]) -> fmi2Status {
        if self.set_real_fast(vr, values) {
            return fmi2Status::Ok;
        }
        self.set_real_slow(vr, values)
    }

    fn set_integer(&mut self, vr: &[u32], values: &[i32]) -> fmi2Status {
        self.set_values("fmi2SetInteger", Access::Integer, vr, |i| Value::Integer(values[i]))
    }

    fn set_boolean(&mut self, vr: &[u32], values: &[i32]) -> fmi2Status {
        self.set_values("fmi2SetBoolean", Access::Boolean, vr, |i| Value::Boolean(values[i] != 0))
    }

    fn no_strings(&mut self, func: &str, call: Call, vr: &[u32]) -> fmi2Status {
        let r = self.guard(func, call).and_then(|_| match vr.first() {
            None => Ok(()),
            Some(&v) => Err(match self.lookup(v, Access::String) {
                Err(e) => e,
                Ok(_) => format!("{} has no String variable", self.info.identifier),
            }),
        });
        self.finish(func, r)
    }

    #[inline(always)]
    fn do_step(&mut self, t: f64, h: f64) -> fmi2Status {
        if let Some(status) = self.do_one_sample(t, h) {
            return status;
        }
        self.do_step_slow(t, h)
    }

    fn get_fmu_state(&mut self) -> Result<Box<dyn Any>, fmi2Status> {
        self.check("fmi2GetFMUstate", Call::GetFmuState)?;
        Ok(Box::new(self.core.clone()))
    }

    fn set_fmu_state(&mut self, state: &dyn Any) -> fmi2Status {
        let func = "fmi2SetFMUstate";
        let r = self.guard(func, Call::SetFmuState).and_then(|_| self.snapshot(state)).map(|core| self.core = core);
        self.finish(func, r)
    }

    fn serialize_fmu_state(&mut self, func: &str, state: &dyn Any) -> Result<Vec<u8>, fmi2Status> {
        let r = self.guard(func, Call::SerializeFmuState).and_then(|_| {
            let core = state
                .downcast_ref::<Core<M>>()
                .ok_or_else(|| format!("the FMU state was not made by a {} instance", self.info.identifier))?;
            fmu_state::serialize(&self.guid, core)
        });
        r.map_err(|reason| self.refuse(func, &reason))
    }

    fn deserialize_fmu_state(&mut self, bytes: &[u8]) -> Result<Box<dyn Any>, fmi2Status> {
        let func = "fmi2DeSerializeFMUstate";
        let r = self
            .guard(func, Call::SerializeFmuState)
            .and_then(|_| fmu_state::deserialize::<Core<M>>(&self.guid, bytes))
            .and_then(|core| {
                if core.values.layout_matches(&Values::from_table(&self.info.variables)) {
                    Ok(core)
                } else {
                    Err("the FMU state does not fit this model's variable table".into())
                }
            });
        match r {
            Ok(core) => Ok(Box::new(core)),
            Err(reason) => Err(self.refuse(func, &reason)),
        }
    }
}
