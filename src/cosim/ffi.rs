//! The raw FMI 2.0 function table of one loaded binary, and the logger plumbing.
//!
//! Types come from `fmi_rs::fmi2::types`; the function pointers are declared here with a raw
//! `i32` status so that a broken FMU returning an out-of-range status cannot cause undefined
//! behaviour in Rust. FMI loggers are C variadic functions (`message` is a printf format):
//! stable Rust cannot define one, so we use fmi-rs's C logger proxy (`add_logger_proxy`), which
//! formats with `vsnprintf` and forwards the finished text to `fmi_rs::fmi2::fmi2_logger_callback`,
//! which in turn calls the `fmi_rs::fmi2::log::Logger` whose address is the component environment.
//! We use fmi-rs's own callback (not one of ours) because the proxy keeps a single global
//! forward target: mixing targets in one process would misroute messages.

use std::collections::VecDeque;
use std::ffi::{c_char, c_void};
use std::path::Path;
use std::sync::{Arc, Mutex};

use fmi_rs::fmi2::log::Logger;
use fmi_rs::fmi2::types::{
    fmi2Boolean, fmi2Byte, fmi2CallbackFunctions, fmi2Component, fmi2FMUstate, fmi2Integer, fmi2Real, fmi2Status,
    fmi2String, fmi2ValueReference,
};
use libloading::Library;

use super::error::{CosimError, LogMessage, Status};

pub(crate) type Comp = fmi2Component;
type Vr = fmi2ValueReference;

/// The FMI 2.0 CS entry points the importer calls. `Copy`, so an instance keeps its own copy
/// next to its component pointer (one indirection per call in the hot loop).
#[derive(Clone, Copy)]
pub(crate) struct Api {
    pub get_version: unsafe extern "C" fn() -> *const c_char,
    pub set_debug_logging: unsafe extern "C" fn(Comp, fmi2Boolean, usize, *const fmi2String) -> i32,
    pub instantiate: unsafe extern "C" fn(
        fmi2String,
        i32,
        fmi2String,
        fmi2String,
        *const fmi2CallbackFunctions,
        fmi2Boolean,
        fmi2Boolean,
    ) -> Comp,
    pub free_instance: unsafe extern "C" fn(Comp),
    pub setup_experiment: unsafe extern "C" fn(Comp, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean, fmi2Real) -> i32,
    pub enter_initialization_mode: unsafe extern "C" fn(Comp) -> i32,
    pub exit_initialization_mode: unsafe extern "C" fn(Comp) -> i32,
    pub terminate: unsafe extern "C" fn(Comp) -> i32,
    pub reset: unsafe extern "C" fn(Comp) -> i32,
    pub get_real: unsafe extern "C" fn(Comp, *const Vr, usize, *mut fmi2Real) -> i32,
    pub get_integer: unsafe extern "C" fn(Comp, *const Vr, usize, *mut fmi2Integer) -> i32,
    pub get_boolean: unsafe extern "C" fn(Comp, *const Vr, usize, *mut fmi2Boolean) -> i32,
    pub get_string: unsafe extern "C" fn(Comp, *const Vr, usize, *mut fmi2String) -> i32,
    pub set_real: unsafe extern "C" fn(Comp, *const Vr, usize, *const fmi2Real) -> i32,
    pub set_integer: unsafe extern "C" fn(Comp, *const Vr, usize, *const fmi2Integer) -> i32,
    pub set_boolean: unsafe extern "C" fn(Comp, *const Vr, usize, *const fmi2Boolean) -> i32,
    pub set_string: unsafe extern "C" fn(Comp, *const Vr, usize, *const fmi2String) -> i32,
    pub do_step: unsafe extern "C" fn(Comp, fmi2Real, fmi2Real, fmi2Boolean) -> i32,
    pub get_fmu_state: Option<unsafe extern "C" fn(Comp, *mut fmi2FMUstate) -> i32>,
    pub set_fmu_state: Option<unsafe extern "C" fn(Comp, fmi2FMUstate) -> i32>,
    pub free_fmu_state: Option<unsafe extern "C" fn(Comp, *mut fmi2FMUstate) -> i32>,
    pub serialized_fmu_state_size: Option<unsafe extern "C" fn(Comp, fmi2FMUstate, *mut usize) -> i32>,
    pub serialize_fmu_state: Option<unsafe extern "C" fn(Comp, fmi2FMUstate, *mut fmi2Byte, usize) -> i32>,
    pub deserialize_fmu_state: Option<unsafe extern "C" fn(Comp, *const fmi2Byte, usize, *mut fmi2FMUstate) -> i32>,
}

/// Loads `path` with RTLD_NOW (unresolved symbols fail here, not in the middle of a run) and
/// RTLD_LOCAL (two FMUs exporting the same `fmi2*` names do not interpose each other).
pub(crate) fn load_library(fmu: &str, path: &Path) -> Result<Library, CosimError> {
    use libloading::os::unix::{Library as UnixLibrary, RTLD_LOCAL, RTLD_NOW};
    // SAFETY: loading runs the library's initialisers; an FMU binary is trusted code by nature.
    let lib = unsafe { UnixLibrary::open(Some(path), RTLD_NOW | RTLD_LOCAL) }.map_err(|e| CosimError::Load {
        fmu: fmu.to_owned(),
        path: path.to_owned(),
        cause: e,
    })?;
    Ok(Library::from(lib))
}

impl Api {
    /// Resolves every entry point; the FMU-state functions are optional (capability flags).
    pub(crate) fn resolve(fmu: &str, lib: &Library) -> Result<Api, CosimError> {
        // SAFETY (both): each symbol is declared by FMI 2.0 with the field's exact signature;
        // the pointers are used only while the library is loaded (the FmuShared owns both).
        fn req<T: Copy>(lib: &Library, fmu: &str, name: &'static str) -> Result<T, CosimError> {
            unsafe { lib.get::<T>(name.as_bytes()) }
                .map(|s| *s)
                .map_err(|_| CosimError::MissingSymbol { fmu: fmu.to_owned(), symbol: name })
        }
        fn opt<T: Copy>(lib: &Library, name: &'static str) -> Option<T> {
            unsafe { lib.get::<T>(name.as_bytes()) }.ok().map(|s| *s)
        }
        macro_rules! req {
            ($name:literal) => {
                req(lib, fmu, $name)?
            };
        }
        macro_rules! opt {
            ($name:literal) => {
                opt(lib, $name)
            };
        }
        Ok(Api {
            get_version: req!("fmi2GetVersion"),
            set_debug_logging: req!("fmi2SetDebugLogging"),
            instantiate: req!("fmi2Instantiate"),
            free_instance: req!("fmi2FreeInstance"),
            setup_experiment: req!("fmi2SetupExperiment"),
            enter_initialization_mode: req!("fmi2EnterInitializationMode"),
            exit_initialization_mode: req!("fmi2ExitInitializationMode"),
            terminate: req!("fmi2Terminate"),
            reset: req!("fmi2Reset"),
            get_real: req!("fmi2GetReal"),
            get_integer: req!("fmi2GetInteger"),
            get_boolean: req!("fmi2GetBoolean"),
            get_string: req!("fmi2GetString"),
            set_real: req!("fmi2SetReal"),
            set_integer: req!("fmi2SetInteger"),
            set_boolean: req!("fmi2SetBoolean"),
            set_string: req!("fmi2SetString"),
            do_step: req!("fmi2DoStep"),
            get_fmu_state: opt!("fmi2GetFMUstate"),
            set_fmu_state: opt!("fmi2SetFMUstate"),
            free_fmu_state: opt!("fmi2FreeFMUstate"),
            serialized_fmu_state_size: opt!("fmi2SerializedFMUstateSize"),
            serialize_fmu_state: opt!("fmi2SerializeFMUstate"),
            deserialize_fmu_state: opt!("fmi2DeSerializeFMUstate"),
        })
    }
}

/// How many logged messages an instance keeps (oldest dropped first): enough to explain an
/// error, bounded so a chatty FMU with logging on cannot grow memory without limit.
const LOG_CAPACITY: usize = 64;

/// Collects what one instance logs. Shared with the C side through the component environment.
pub(crate) struct MessageLog {
    messages: Mutex<VecDeque<LogMessage>>,
    /// Echo each message to stderr, prefixed with this instance name (the C logger proxy does not
    /// pass the FMU's instanceName on, and two instances log alike).
    echo: Option<String>,
}

impl MessageLog {
    pub(crate) fn new(echo: Option<String>) -> Self {
        MessageLog { messages: Mutex::new(VecDeque::with_capacity(8)), echo }
    }

    /// Removes and returns everything logged so far.
    pub(crate) fn take(&self) -> Vec<LogMessage> {
        let mut q = self.messages.lock().unwrap_or_else(|e| e.into_inner());
        q.drain(..).collect()
    }

    /// A copy of everything logged and not yet taken.
    pub(crate) fn snapshot(&self) -> Vec<LogMessage> {
        let q = self.messages.lock().unwrap_or_else(|e| e.into_inner());
        q.iter().cloned().collect()
    }
}

impl Logger for MessageLog {
    fn log_call(&self, _status: fmi2Status, _message: &str) {}

    fn log_message(&self, status: fmi2Status, category: &str, message: &str) {
        let msg = LogMessage {
            status: Status::from_raw(status as i32),
            category: category.to_owned(),
            message: message.to_owned(),
        };
        if let Some(instance) = &self.echo {
            // Called from C: never panic here (eprintln! would on a closed stderr).
            use std::io::Write;
            let _ = writeln!(std::io::stderr(), "{instance}: {msg}");
        }
        let mut q = self.messages.lock().unwrap_or_else(|e| e.into_inner());
        if q.len() == LOG_CAPACITY {
            q.pop_front();
        }
        q.push_back(msg);
    }
}

unsafe extern "C" {
    /// From fmi-rs's C logger proxy (compiled by its build script into the final link).
    fn add_logger_proxy(functions: *mut fmi2CallbackFunctions);
    fn calloc(n: usize, size: usize) -> *mut c_void;
    fn free(p: *mut c_void);
}

/// The callback struct of one instance, and the logger it points to. Both are boxed so their
/// addresses stay fixed for the instance's lifetime: FMI 2.0 lets an FMU keep the pointer to
/// the struct (and many do), so it must outlive `fmi2FreeInstance`.
pub(crate) struct Callbacks {
    pub functions: Box<fmi2CallbackFunctions>,
    _env: Box<Arc<dyn Logger>>,
}

impl Callbacks {
    pub(crate) fn new(log: Arc<MessageLog>) -> Callbacks {
        let env: Box<Arc<dyn Logger>> = Box::new(log);
        let env_ptr = (&*env as *const Arc<dyn Logger>) as *mut c_void;
        let mut functions = Box::new(fmi2CallbackFunctions {
            logger: fmi_rs::fmi2::fmi2_logger_callback,
            allocateMemory: Some(calloc_cb),
            freeMemory: Some(free_cb),
            stepFinished: None,
            componentEnvironment: env_ptr,
        });
        // SAFETY: `functions` is a valid, exclusively owned struct; the proxy only swaps the
        // logger field for its variadic trampoline.
        unsafe { add_logger_proxy(&mut *functions) };
        Callbacks { functions, _env: env }
    }
}

unsafe extern "C" fn calloc_cb(n: usize, size: usize) -> *mut c_void {
    unsafe { calloc(n, size) }
}

unsafe extern "C" fn free_cb(p: *mut c_void) {
    unsafe { free(p) }
}
