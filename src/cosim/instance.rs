//! One FMU instance (`fmi2Component`): the FMI 2.0 CS calling sequence with status checks.
//!
//! Calls by value reference are the hot path: a length check, one indirect call, one compare;
//! no allocation, no lookup. Only a failing call builds an error (naming the call, the status
//! and the FMU's logged messages). Calls by name resolve the name first (setup, not loops).

use std::ffi::CString;
use std::mem::ManuallyDrop;
use std::ptr;
use std::sync::atomic::Ordering;
use std::sync::Arc;

use fmi_rs::fmi2::types::{fmi2Component, fmi2FMUstate};

use super::description::{Value, VarType, Variable};
use super::error::{CosimError, LogMessage, Status};
use super::ffi::{Api, Callbacks, MessageLog};
use super::fmu::FmuShared;

/// Options of `fmi2Instantiate`.
#[derive(Debug, Clone, Default)]
pub struct InstanceOptions {
    /// `loggingOn`: ask the FMU for debug messages (they are collected; see [`Instance::messages`]).
    pub logging_on: bool,
    /// Also print every logged message to stderr as it arrives.
    pub echo_log: bool,
}

/// Where an instance is in the FMI 2.0 CS state machine (as far as the importer drove it).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    Instantiated,
    Initialization,
    Stepping,
    Terminated,
    /// A call returned fmi2Error or fmi2Fatal; only reset or drop are sensible now.
    Failed,
}

/// A saved FMU state (`fmi2GetFMUstate`), owned by the instance that made it and freed with it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StateId(usize);

/// An instance of an FMU. Dropping it calls `fmi2FreeInstance` (after freeing saved states), unless
/// an instance of the FMU returned fmi2Fatal: then it calls nothing and leaks.
pub struct Instance {
    comp: fmi2Component,
    api: Api,
    phase: Phase,
    name: String,
    states: Vec<fmi2FMUstate>,
    log: Arc<MessageLog>,
    // Kept alive until fmi2FreeInstance (FMUs may keep these pointers); leaked after fmi2Fatal.
    callbacks: ManuallyDrop<Callbacks>,
    strings: ManuallyDrop<[CString; 3]>,
    shared: Arc<FmuShared>,
}

// SAFETY: FMI 2.0 lets an importer call an instance from any thread as long as calls to one
// instance are not concurrent, which `&mut self` on every call guarantees. The logger state is
// behind a mutex.
unsafe impl Send for Instance {}

impl std::fmt::Debug for Instance {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Instance")
            .field("fmu", &self.fmu_name())
            .field("name", &self.name)
            .field("phase", &self.phase)
            .finish()
    }
}

fn cstring(what: &str, s: &str) -> Result<CString, String> {
    CString::new(s).map_err(|_| format!("{what} contains a NUL byte"))
}

impl Instance {
    pub(crate) fn new(shared: Arc<FmuShared>, name: &str, options: &InstanceOptions) -> Result<Instance, CosimError> {
        let fmu = shared.info.model_identifier.clone();
        let usage = |reason: String| CosimError::Usage {
            fmu: fmu.clone(),
            instance: name.to_owned(),
            call: "fmi2Instantiate",
            reason,
        };
        if name.trim().is_empty() {
            return Err(usage("the instance name must not be empty".into()));
        }
        if shared.fatal.load(Ordering::Relaxed) {
            return Err(CosimError::FmuFatal { fmu, instance: name.to_owned() });
        }
        let c_name = cstring("instance name", name).map_err(usage)?;
        let c_guid = cstring("GUID", &shared.info.guid).map_err(usage)?;
        let c_uri = cstring("resource URI", &shared.resource_uri).map_err(usage)?;
        let log = Arc::new(MessageLog::new(options.echo_log.then(|| name.to_owned())));
        let callbacks = Callbacks::new(log.clone());
        let api = shared.api;
        // SAFETY: every pointer is valid and outlives the component (owned by the Instance).
        let comp = unsafe {
            (api.instantiate)(
                c_name.as_ptr(),
                1, // fmi2CoSimulation
                c_guid.as_ptr(),
                c_uri.as_ptr(),
                &*callbacks.functions,
                0,
                options.logging_on as i32,
            )
        };
        if comp.is_null() {
            return Err(CosimError::Instantiate { fmu, instance: name.to_owned(), log: log.take() });
        }
        Ok(Instance {
            comp,
            api,
            phase: Phase::Instantiated,
            name: name.to_owned(),
            states: Vec::new(),
            log,
            callbacks: ManuallyDrop::new(callbacks),
            strings: ManuallyDrop::new([c_name, c_guid, c_uri]),
            shared,
        })
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    pub fn fmu_name(&self) -> &str {
        &self.shared.info.model_identifier
    }

    pub fn info(&self) -> &super::description::ModelInfo {
        &self.shared.info
    }

    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// Messages the FMU logged that no error has carried away yet.
    pub fn messages(&self) -> Vec<LogMessage> {
        self.log.snapshot()
    }

    /// Removes and returns the messages logged so far.
    pub fn take_messages(&self) -> Vec<LogMessage> {
        self.log.take()
    }

    /// The component and entry points, for the master's flattened hot loop. The component
    /// stays valid for the instance's lifetime (it does not depend on the instance's address).
    pub(crate) fn raw(&self) -> (fmi2Component, Api) {
        (self.comp, self.api)
    }

    /// Builds the error for a failed call (status `raw`) and marks the instance failed.
    #[cold]
    #[inline(never)]
    pub(crate) fn fail(&mut self, call: &'static str, raw: i32) -> CosimError {
        let status = Status::from_raw(raw);
        if matches!(status, Status::Error | Status::Fatal | Status::Invalid(_)) {
            self.phase = Phase::Failed;
        }
        if status == Status::Fatal {
            self.shared.fatal.store(true, Ordering::Relaxed);
        }
        CosimError::Call {
            fmu: self.shared.info.model_identifier.clone(),
            instance: self.name.clone(),
            call,
            status,
            log: self.log.take(),
        }
    }

    /// OK and Warning pass (a warning's message stays in the log); anything else is an error.
    #[inline(always)]
    fn check(&mut self, call: &'static str, raw: i32) -> Result<(), CosimError> {
        if raw == 0 || raw == 1 {
            Ok(())
        } else {
            Err(self.fail(call, raw))
        }
    }

    /// Whether an instance of this FMU returned fmi2Fatal (then nothing may be called on any).
    pub fn fmu_fatal(&self) -> bool {
        self.shared.fatal.load(Ordering::Relaxed)
    }

    /// Refuses any call once an instance of this FMU returned fmi2Fatal (FMI 2.0, 2.1.3: "it is
    /// not possible to call any other function for any of the FMU instances").
    #[inline(always)]
    fn alive(&self) -> Result<(), CosimError> {
        if self.fmu_fatal() {
            Err(self.after_fatal())
        } else {
            Ok(())
        }
    }

    #[cold]
    pub(crate) fn after_fatal(&self) -> CosimError {
        CosimError::FmuFatal { fmu: self.fmu_name().to_owned(), instance: self.name.clone() }
    }

    #[cold]
    fn usage(&self, call: &'static str, reason: impl Into<String>) -> CosimError {
        CosimError::Usage { fmu: self.fmu_name().to_owned(), instance: self.name.clone(), call, reason: reason.into() }
    }

    #[inline(always)]
    fn check_len(&self, call: &'static str, n_vr: usize, n_val: usize) -> Result<(), CosimError> {
        if n_vr == n_val {
            Ok(())
        } else {
            Err(self.usage(call, format!("{n_vr} value references but {n_val} values")))
        }
    }

    /// `fmi2SetDebugLogging(loggingOn, all categories)`.
    pub fn set_debug_logging(&mut self, on: bool) -> Result<(), CosimError> {
        self.alive()?;
        let s = unsafe { (self.api.set_debug_logging)(self.comp, on as i32, 0, ptr::null()) };
        self.check("fmi2SetDebugLogging", s)
    }

    /// `fmi2SetupExperiment`. `stop`: `Some` sets stopTimeDefined.
    pub fn setup_experiment(
        &mut self,
        tolerance: Option<f64>,
        start: f64,
        stop: Option<f64>,
    ) -> Result<(), CosimError> {
        self.alive()?;
        let s = unsafe {
            (self.api.setup_experiment)(
                self.comp,
                tolerance.is_some() as i32,
                tolerance.unwrap_or(0.0),
                start,
                stop.is_some() as i32,
                stop.unwrap_or(0.0),
            )
        };
        self.check("fmi2SetupExperiment", s)
    }

    pub fn enter_initialization_mode(&mut self) -> Result<(), CosimError> {
        self.alive()?;
        let s = unsafe { (self.api.enter_initialization_mode)(self.comp) };
        self.check("fmi2EnterInitializationMode", s)?;
        self.phase = Phase::Initialization;
        Ok(())
    }

    pub fn exit_initialization_mode(&mut self) -> Result<(), CosimError> {
        self.alive()?;
        let s = unsafe { (self.api.exit_initialization_mode)(self.comp) };
        self.check("fmi2ExitInitializationMode", s)?;
        self.phase = Phase::Stepping;
        Ok(())
    }

    /// setup (no tolerance) + enter + exit initialization mode: ready to step from `start`.
    pub fn initialize(&mut self, start: f64, stop: Option<f64>) -> Result<(), CosimError> {
        self.setup_experiment(None, start, stop)?;
        self.enter_initialization_mode()?;
        self.exit_initialization_mode()
    }

    /// `fmi2Terminate`, allowed from stepComplete only: after a failed call FMI 2.0 allows just
    /// fmi2Reset or fmi2FreeInstance, so it is refused here instead of called.
    pub fn terminate(&mut self) -> Result<(), CosimError> {
        self.alive()?;
        if self.phase == Phase::Failed {
            return Err(
                self.usage("fmi2Terminate", "a call failed before: only fmi2Reset or freeing the instance is allowed")
            );
        }
        let s = unsafe { (self.api.terminate)(self.comp) };
        self.check("fmi2Terminate", s)?;
        self.phase = Phase::Terminated;
        Ok(())
    }

    /// `fmi2Reset`: back to the instantiated state with start values.
    pub fn reset(&mut self) -> Result<(), CosimError> {
        self.alive()?;
        let s = unsafe { (self.api.reset)(self.comp) };
        self.check("fmi2Reset", s)?;
        self.phase = Phase::Instantiated;
        Ok(())
    }

    /// `fmi2DoStep(t, h, noSetFMUStatePriorToCurrentPoint = true)`.
    #[inline]
    pub fn do_step(&mut self, t: f64, h: f64) -> Result<(), CosimError> {
        self.alive()?;
        let s = unsafe { (self.api.do_step)(self.comp, t, h, 1) };
        self.check("fmi2DoStep", s)
    }

    #[inline]
    pub fn get_real(&mut self, vrs: &[u32], values: &mut [f64]) -> Result<(), CosimError> {
        self.check_len("fmi2GetReal", vrs.len(), values.len())?;
        self.alive()?;
        let s = unsafe { (self.api.get_real)(self.comp, vrs.as_ptr(), vrs.len(), values.as_mut_ptr()) };
        self.check("fmi2GetReal", s)
    }

    #[inline]
    pub fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Result<(), CosimError> {
        self.check_len("fmi2SetReal", vrs.len(), values.len())?;
        self.alive()?;
        let s = unsafe { (self.api.set_real)(self.comp, vrs.as_ptr(), vrs.len(), values.as_ptr()) };
        self.check("fmi2SetReal", s)
    }

    #[inline]
    pub fn get_integer(&mut self, vrs: &[u32], values: &mut [i32]) -> Result<(), CosimError> {
        self.check_len("fmi2GetInteger", vrs.len(), values.len())?;
        self.alive()?;
        let s = unsafe { (self.api.get_integer)(self.comp, vrs.as_ptr(), vrs.len(), values.as_mut_ptr()) };
        self.check("fmi2GetInteger", s)
    }

    #[inline]
    pub fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> Result<(), CosimError> {
        self.check_len("fmi2SetInteger", vrs.len(), values.len())?;
        self.alive()?;
        let s = unsafe { (self.api.set_integer)(self.comp, vrs.as_ptr(), vrs.len(), values.as_ptr()) };
        self.check("fmi2SetInteger", s)
    }

    /// Booleans as Rust `bool` (FMI's fmi2Boolean is an int: any non-zero is true).
    pub fn get_boolean(&mut self, vrs: &[u32], values: &mut [bool]) -> Result<(), CosimError> {
        self.check_len("fmi2GetBoolean", vrs.len(), values.len())?;
        let mut raw = vec![0i32; vrs.len()];
        self.alive()?;
        let s = unsafe { (self.api.get_boolean)(self.comp, vrs.as_ptr(), vrs.len(), raw.as_mut_ptr()) };
        self.check("fmi2GetBoolean", s)?;
        for (v, r) in values.iter_mut().zip(raw) {
            *v = r != 0;
        }
        Ok(())
    }

    pub fn set_boolean(&mut self, vrs: &[u32], values: &[bool]) -> Result<(), CosimError> {
        self.check_len("fmi2SetBoolean", vrs.len(), values.len())?;
        let raw: Vec<i32> = values.iter().map(|&b| b as i32).collect();
        self.alive()?;
        let s = unsafe { (self.api.set_boolean)(self.comp, vrs.as_ptr(), vrs.len(), raw.as_ptr()) };
        self.check("fmi2SetBoolean", s)
    }

    pub fn get_string(&mut self, vr: u32) -> Result<String, CosimError> {
        let mut p: *const std::ffi::c_char = ptr::null();
        self.alive()?;
        let s = unsafe { (self.api.get_string)(self.comp, &vr, 1, &mut p) };
        self.check("fmi2GetString", s)?;
        if p.is_null() {
            return Err(self.usage("fmi2GetString", format!("returned a NULL string for vr {vr}")));
        }
        Ok(unsafe { std::ffi::CStr::from_ptr(p) }.to_string_lossy().into_owned())
    }

    pub fn set_string(&mut self, vr: u32, value: &str) -> Result<(), CosimError> {
        let c = CString::new(value).map_err(|_| self.usage("fmi2SetString", "the value contains a NUL byte"))?;
        let p = c.as_ptr();
        self.alive()?;
        let s = unsafe { (self.api.set_string)(self.comp, &vr, 1, &p) };
        self.check("fmi2SetString", s)
    }

    /// The variable called `name`, or an error listing the FMU's variables.
    pub fn variable(&self, name: &str) -> Result<&Variable, CosimError> {
        self.shared.info.find(name)
    }

    /// Sets a variable by name with a typed value (Integer values also set Enumerations).
    pub fn set(&mut self, name: &str, value: &Value) -> Result<(), CosimError> {
        let v = self.variable(name)?.clone();
        if let Some(what) = v.never_settable() {
            return Err(CosimError::BadVariable {
                fmu: self.fmu_name().to_owned(),
                name: name.to_owned(),
                reason: format!("is {what}: it cannot be set"),
            });
        }
        let mismatch = |want: &str| CosimError::BadVariable {
            fmu: self.fmu_name().to_owned(),
            name: name.to_owned(),
            reason: format!("is {}, cannot set a {want} value", v.ty.name()),
        };
        match (v.ty, value) {
            (VarType::Real, Value::Real(x)) => self.set_real(&[v.vr], &[*x]),
            (VarType::Integer | VarType::Enumeration, Value::Integer(x)) => self.set_integer(&[v.vr], &[*x]),
            (VarType::Boolean, Value::Boolean(x)) => self.set_boolean(&[v.vr], &[*x]),
            (VarType::String, Value::String(x)) => self.set_string(v.vr, x),
            (_, Value::Real(_)) => Err(mismatch("Real")),
            (_, Value::Integer(_)) => Err(mismatch("Integer")),
            (_, Value::Boolean(_)) => Err(mismatch("Boolean")),
            (_, Value::String(_)) => Err(mismatch("String")),
        }
    }

    /// Parses `text` as the variable's type and sets it (what `--param NAME=VALUE` does).
    pub fn set_from_str(&mut self, name: &str, text: &str) -> Result<(), CosimError> {
        let v = self.variable(name)?;
        let value = v.parse_value(text).map_err(|reason| CosimError::BadVariable {
            fmu: self.fmu_name().to_owned(),
            name: name.to_owned(),
            reason: format!("{} value expected: {reason}", v.ty.name()),
        })?;
        self.set(name, &value)
    }

    /// Reads a variable by name, typed.
    pub fn get(&mut self, name: &str) -> Result<Value, CosimError> {
        let v = self.variable(name)?.clone();
        Ok(match v.ty {
            VarType::Real => {
                let mut x = [0.0];
                self.get_real(&[v.vr], &mut x)?;
                Value::Real(x[0])
            }
            VarType::Integer | VarType::Enumeration => {
                let mut x = [0];
                self.get_integer(&[v.vr], &mut x)?;
                Value::Integer(x[0])
            }
            VarType::Boolean => {
                let mut x = [false];
                self.get_boolean(&[v.vr], &mut x)?;
                Value::Boolean(x[0])
            }
            VarType::String => Value::String(self.get_string(v.vr)?),
        })
    }

    /// A Real variable by name.
    pub fn get_real_by_name(&mut self, name: &str) -> Result<f64, CosimError> {
        match self.get(name)? {
            Value::Real(x) => Ok(x),
            other => Err(CosimError::BadVariable {
                fmu: self.fmu_name().to_owned(),
                name: name.to_owned(),
                reason: format!("is not Real (got {other:?})"),
            }),
        }
    }

    pub fn set_real_by_name(&mut self, name: &str, value: f64) -> Result<(), CosimError> {
        self.set(name, &Value::Real(value))
    }

    /// `fmi2GetFMUstate` into a new saved state.
    pub fn get_state(&mut self) -> Result<StateId, CosimError> {
        let Some(f) = self.api.get_fmu_state else {
            return Err(self.usage("fmi2GetFMUstate", "the FMU does not export it (canGetAndSetFMUstate)"));
        };
        let mut st: fmi2FMUstate = ptr::null_mut();
        self.alive()?;
        let s = unsafe { f(self.comp, &mut st) };
        self.check("fmi2GetFMUstate", s)?;
        self.states.push(st);
        Ok(StateId(self.states.len() - 1))
    }

    /// `fmi2GetFMUstate` into an existing saved state (overwrites it).
    pub fn update_state(&mut self, id: StateId) -> Result<(), CosimError> {
        let Some(f) = self.api.get_fmu_state else {
            return Err(self.usage("fmi2GetFMUstate", "the FMU does not export it (canGetAndSetFMUstate)"));
        };
        let mut st = self.state_ptr(id, "fmi2GetFMUstate")?;
        self.alive()?;
        let s = unsafe { f(self.comp, &mut st) };
        self.states[id.0] = st;
        self.check("fmi2GetFMUstate", s)
    }

    /// `fmi2SetFMUstate` from a saved state.
    pub fn set_state(&mut self, id: StateId) -> Result<(), CosimError> {
        let Some(f) = self.api.set_fmu_state else {
            return Err(self.usage("fmi2SetFMUstate", "the FMU does not export it (canGetAndSetFMUstate)"));
        };
        let st = self.state_ptr(id, "fmi2SetFMUstate")?;
        self.alive()?;
        let s = unsafe { f(self.comp, st) };
        self.check("fmi2SetFMUstate", s)?;
        // FMI 2.0's way back from fmi2Error: the instance is where the state was saved, which
        // this importer does only while stepping.
        if self.phase == Phase::Failed {
            self.phase = Phase::Stepping;
        }
        Ok(())
    }

    /// Serializes a saved state to bytes (`fmi2SerializedFMUstateSize` + `fmi2SerializeFMUstate`).
    pub fn serialize_state(&mut self, id: StateId) -> Result<Vec<u8>, CosimError> {
        let (Some(size_f), Some(ser_f)) = (self.api.serialized_fmu_state_size, self.api.serialize_fmu_state) else {
            return Err(self.usage("fmi2SerializeFMUstate", "the FMU does not export it (canSerializeFMUstate)"));
        };
        let st = self.state_ptr(id, "fmi2SerializeFMUstate")?;
        let mut n = 0usize;
        self.alive()?;
        let s = unsafe { size_f(self.comp, st, &mut n) };
        self.check("fmi2SerializedFMUstateSize", s)?;
        let mut buf = vec![0u8; n];
        let s = unsafe { ser_f(self.comp, st, buf.as_mut_ptr(), n) };
        self.check("fmi2SerializeFMUstate", s)?;
        Ok(buf)
    }

    /// Restores serialized bytes into a new saved state.
    pub fn deserialize_state(&mut self, bytes: &[u8]) -> Result<StateId, CosimError> {
        let Some(f) = self.api.deserialize_fmu_state else {
            return Err(self.usage("fmi2DeSerializeFMUstate", "the FMU does not export it (canSerializeFMUstate)"));
        };
        let mut st: fmi2FMUstate = ptr::null_mut();
        self.alive()?;
        let s = unsafe { f(self.comp, bytes.as_ptr(), bytes.len(), &mut st) };
        self.check("fmi2DeSerializeFMUstate", s)?;
        self.states.push(st);
        Ok(StateId(self.states.len() - 1))
    }

    fn state_ptr(&self, id: StateId, call: &'static str) -> Result<fmi2FMUstate, CosimError> {
        match self.states.get(id.0) {
            Some(p) if !p.is_null() => Ok(*p),
            _ => Err(self.usage(call, "unknown or freed FMU state")),
        }
    }
}

impl Drop for Instance {
    fn drop(&mut self) {
        // After fmi2Fatal not even fmi2FreeInstance may be called: the component, its states and
        // what it may point to (callbacks, strings) are leaked, the price of not calling into an
        // FMU that said it is corrupted.
        if self.fmu_fatal() {
            return;
        }
        // SAFETY: the component is valid until here; the states belong to it.
        unsafe {
            if let Some(f) = self.api.free_fmu_state {
                for st in self.states.iter_mut() {
                    if !st.is_null() {
                        f(self.comp, st);
                    }
                }
            }
            (self.api.free_instance)(self.comp);
            // SAFETY: the component is gone, and these are not used again.
            ManuallyDrop::drop(&mut self.callbacks);
            ManuallyDrop::drop(&mut self.strings);
        }
    }
}
