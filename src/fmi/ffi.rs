//! The exported FMI 2.0 Co-Simulation functions (common + CS; no Model Exchange).
//!
//! Only pointer handling lives here: every function checks that `c` is a live instance of this
//! library (so NULL, freed or foreign pointers are refused instead of dereferenced), turns C
//! arrays into slices (refusing NULL arrays with a non-zero length), and runs the call inside
//! `catch_unwind`, so no panic ever unwinds into the host. The logic is in [`super::instance`].
//!
//! The one mutable global is the registry of live instance addresses (addresses only; no instance
//! data is shared). It is emptied and its memory released when the last instance is freed, and
//! nothing here creates threads or thread-local destructors, so the host may dlclose the library.
//!
//! Hot path (fmi2Get/Set*, fmi2DoStep): no heap allocation and no lock. The liveness check reads
//! a few atomics (`is_live`); messages are only formatted when a call fails or logAll is on.
#![allow(non_snake_case, clippy::missing_safety_doc)]

use std::any::{Any, TypeId};
use std::ffi::{c_char, CStr};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use fmi_rs::fmi2::types::{
    fmi2Boolean, fmi2Byte, fmi2CallbackFunctions, fmi2Component, fmi2FMUstate, fmi2Integer, fmi2Real, fmi2Status,
    fmi2String, fmi2ValueReference,
};

use super::instance::{Fmu, Instance};
use super::logger::{Logger, VariadicLogger};
use super::state::Call;
use crate::fmus::{EpaController, EpaPlant};

/// `fmi2Type` as received from C: an int that may hold any value (a Rust enum must not).
#[repr(transparent)]
#[derive(Clone, Copy, Debug)]
pub struct FmuTypeArg(pub i32);

/// `fmi2StatusKind` as received from C (see [`FmuTypeArg`]).
#[repr(transparent)]
#[derive(Clone, Copy, Debug)]
pub struct StatusKindArg(pub i32);

/// One instance as the host holds it.
struct Component {
    fmu: Box<dyn Fmu>,
    /// Which concrete `Instance<M>` `fmu` is, for [`hot!`].
    model: Concrete,
    /// FMU states made by this instance and not yet freed (freed with the instance).
    states: Vec<*mut StateBox>,
}

/// The models of this binary whose fmi2GetReal/SetReal/DoStep are called without dynamic
/// dispatch (so the instance's fast path is inlined into the entry point); `Other` (test
/// models) goes through the vtable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Concrete {
    Controller,
    Plant,
    Other,
}

impl Concrete {
    fn of(type_id: TypeId) -> Concrete {
        if type_id == TypeId::of::<EpaController>() {
            Concrete::Controller
        } else if type_id == TypeId::of::<EpaPlant>() {
            Concrete::Plant
        } else {
            Concrete::Other
        }
    }
}

/// `$body` with `$f` bound to the instance behind `$comp`, as its concrete type when known.
macro_rules! hot {
    ($comp:expr, |$f:ident| $body:expr) => {
        match $comp.model {
            // SAFETY: `model` was set from the TypeId of the model that `create` instantiated, so
            // the box holds exactly an `Instance<EpaController>` (resp. `Instance<EpaPlant>`);
            // dropping the vtable of the fat pointer leaves the address of that instance.
            Concrete::Controller => {
                let $f = unsafe { &mut *(&mut *$comp.fmu as *mut dyn Fmu as *mut Instance<EpaController>) };
                $body
            }
            Concrete::Plant => {
                let $f = unsafe { &mut *(&mut *$comp.fmu as *mut dyn Fmu as *mut Instance<EpaPlant>) };
                $body
            }
            Concrete::Other => {
                let $f = &mut *$comp.fmu;
                $body
            }
        }
    };
}

struct StateBox {
    snapshot: Box<dyn Any>,
}

/// Registry slots read without a lock: a host rarely has more than a few instances of one FMU.
const SLOTS: usize = 32;
/// Live instance addresses (0 = free slot).
static SLOT: [AtomicUsize; SLOTS] = [const { AtomicUsize::new(0) }; SLOTS];
/// 1 + the highest slot in use: [`is_live`] scans only `SLOT[..HIGH]`.
static HIGH: AtomicUsize = AtomicUsize::new(0);
/// Number of instances in [`OVERFLOW`] (read without the lock).
static OVERFLOW_LEN: AtomicUsize = AtomicUsize::new(0);
/// Instances beyond the slots. Its lock also serialises every change of the registry.
static OVERFLOW: Mutex<Vec<usize>> = Mutex::new(Vec::new());

fn registry() -> std::sync::MutexGuard<'static, Vec<usize>> {
    OVERFLOW.lock().unwrap_or_else(|e| e.into_inner())
}

fn register(c: fmi2Component) {
    let p = c as usize;
    let mut overflow = registry();
    match SLOT.iter().position(|s| s.load(Ordering::Relaxed) == 0) {
        Some(i) => {
            SLOT[i].store(p, Ordering::Release);
            if i + 1 > HIGH.load(Ordering::Relaxed) {
                HIGH.store(i + 1, Ordering::Release);
            }
        }
        None => {
            overflow.push(p);
            OVERFLOW_LEN.store(overflow.len(), Ordering::Release);
        }
    }
}

/// Remove `c` from the registry; false if it was not there.
fn unregister(c: fmi2Component) -> bool {
    let p = c as usize;
    let mut overflow = registry();
    let high = HIGH.load(Ordering::Relaxed);
    if let Some(i) = SLOT[..high].iter().position(|s| s.load(Ordering::Relaxed) == p) {
        SLOT[i].store(0, Ordering::Release);
        let mut h = high;
        while h > 0 && SLOT[h - 1].load(Ordering::Relaxed) == 0 {
            h -= 1;
        }
        HIGH.store(h, Ordering::Release);
        return true;
    }
    let Some(i) = overflow.iter().position(|&q| q == p) else { return false };
    overflow.swap_remove(i);
    if overflow.is_empty() {
        overflow.shrink_to_fit();
    }
    OVERFLOW_LEN.store(overflow.len(), Ordering::Release);
    true
}

/// Whether `c` is a live instance of this library: a scan of the used slots (no lock; the
/// standard forbids concurrent calls on one instance, so a racing fmi2FreeInstance of `c` itself
/// is the host's bug), and the locked overflow list only when more than [`SLOTS`] instances live.
#[inline(always)]
fn is_live(c: fmi2Component) -> bool {
    let p = c as usize;
    let high = HIGH.load(Ordering::Acquire);
    if SLOT[..high.min(SLOTS)].iter().any(|s| s.load(Ordering::Acquire) == p) {
        return true;
    }
    OVERFLOW_LEN.load(Ordering::Acquire) != 0 && in_overflow(p)
}

#[cold]
#[inline(never)]
fn in_overflow(p: usize) -> bool {
    registry().contains(&p)
}

/// A line on stderr for the host's developer when there is no logger to reach (no instance, or
/// no callbacks). `writeln!` rather than `eprintln!`: a closed stderr must not panic inside an
/// `extern "C"` function.
#[cold]
fn stderr_line(args: std::fmt::Arguments) {
    use std::io::Write;
    let _ = writeln!(std::io::stderr(), "{args}");
}

fn panic_text(p: &(dyn Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic".into()
    }
}

/// Run `f` on the live instance `c`, catching panics. Inlined into every entry point; what
/// only failures need (messages, the panic report) is out of line, so the hot path stays short.
#[inline(always)]
fn with(c: fmi2Component, func: &str, f: impl FnOnce(&mut Component) -> fmi2Status) -> fmi2Status {
    if c.is_null() {
        return fmi2Status::Error;
    }
    if !is_live(c) {
        return not_live(func, c);
    }
    let ptr = c as *mut Component;
    // SAFETY: `c` came from fmi2Instantiate (it is in the registry) and has not been freed.
    match catch_unwind(AssertUnwindSafe(|| f(unsafe { &mut *ptr }))) {
        Ok(s) => s,
        Err(p) => panicked(ptr, func, p),
    }
}

#[cold]
#[inline(never)]
fn not_live(func: &str, c: fmi2Component) -> fmi2Status {
    stderr_line(format_args!(
        "{func}: {c:p} is not a live instance of this FMU (never instantiated, or already freed)"
    ));
    fmi2Status::Error
}

#[cold]
#[inline(never)]
fn panicked(ptr: *mut Component, func: &str, p: Box<dyn Any + Send>) -> fmi2Status {
    let text = panic_text(p.as_ref());
    // SAFETY: `ptr` is live (checked by `with`); the closure holding the first borrow has ended.
    catch_unwind(AssertUnwindSafe(|| unsafe { &mut *ptr }.fmu.on_panic(func, &text))).unwrap_or(fmi2Status::Error)
}

/// A C array as a slice; `None` when it is NULL with a non-zero length.
unsafe fn slice<'a, T>(p: *const T, n: usize) -> Option<&'a [T]> {
    if n == 0 {
        Some(&[])
    } else if p.is_null() {
        None
    } else {
        Some(std::slice::from_raw_parts(p, n))
    }
}

unsafe fn slice_mut<'a, T>(p: *mut T, n: usize) -> Option<&'a mut [T]> {
    if n == 0 {
        Some(&mut [])
    } else if p.is_null() {
        None
    } else {
        Some(std::slice::from_raw_parts_mut(p, n))
    }
}

unsafe fn text(s: fmi2String) -> Option<String> {
    if s.is_null() {
        None
    } else {
        Some(CStr::from_ptr(s).to_string_lossy().into_owned())
    }
}

#[cold]
#[inline(never)]
fn null_arg(comp: &mut Component, func: &str, arg: &str, n: usize) -> fmi2Status {
    comp.fmu.fail(func, &format!("argument {arg} is NULL (with {n} element(s) expected)"))
}

// ---------------------------------------------------------------- inquiry, logging, lifecycle

#[no_mangle]
pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    c"default".as_ptr()
}

#[no_mangle]
pub extern "C" fn fmi2GetVersion() -> *const c_char {
    c"2.0".as_ptr()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: fmi2Component,
    loggingOn: fmi2Boolean,
    nCategories: usize,
    categories: *const fmi2String,
) -> fmi2Status {
    let func = "fmi2SetDebugLogging";
    with(c, func, |comp| {
        let Some(cats) = slice(categories, nCategories) else { return null_arg(comp, func, "categories", nCategories) };
        let mut names = Vec::with_capacity(cats.len());
        for &p in cats {
            match text(p) {
                Some(s) => names.push(s),
                None => return comp.fmu.fail(func, "a category name is NULL"),
            }
        }
        comp.fmu.set_debug_logging(loggingOn != 0, &names)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2Instantiate(
    instanceName: fmi2String,
    fmuType: FmuTypeArg,
    fmuGUID: fmi2String,
    fmuResourceLocation: fmi2String,
    functions: *const fmi2CallbackFunctions,
    visible: fmi2Boolean,
    loggingOn: fmi2Boolean,
) -> fmi2Component {
    let _ = (fmuResourceLocation, visible); // no resources; NULL is accepted (libcosim passes NULL)
    let r = catch_unwind(AssertUnwindSafe(|| {
        if functions.is_null() {
            stderr_line(format_args!("fmi2Instantiate: the callback functions pointer is NULL"));
            return std::ptr::null_mut();
        }
        // Read the logger as a nullable pointer of the header's (variadic) type: a host may pass NULL.
        let callback: Option<VariadicLogger> =
            std::ptr::read((&raw const (*functions).logger) as *const Option<VariadicLogger>);
        let env = (*functions).componentEnvironment;
        let name = text(instanceName).unwrap_or_default();
        let log = Logger::new(callback, env, if name.is_empty() { "?" } else { &name }, loggingOn != 0);
        if name.is_empty() {
            log.error("fmi2Instantiate: instanceName is NULL or empty");
            return std::ptr::null_mut();
        }
        if fmuType.0 != 1 {
            log.error(&format!(
                "fmi2Instantiate: fmuType = {} ({}) but this FMU supports Co-Simulation only (fmi2CoSimulation = 1)",
                fmuType.0,
                if fmuType.0 == 0 { "fmi2ModelExchange" } else { "not an fmi2Type" }
            ));
            return std::ptr::null_mut();
        }
        let Some(guid) = text(fmuGUID).filter(|g| !g.is_empty()) else {
            log.error("fmi2Instantiate: fmuGUID is NULL or empty");
            return std::ptr::null_mut();
        };
        let Some(entry) = crate::fmus::MODELS.iter().find(|m| (m.guid)() == guid) else {
            let known: Vec<String> =
                crate::fmus::MODELS.iter().map(|m| format!("{} {}", (m.info)().identifier, (m.guid)())).collect();
            log.error(&format!(
                "fmi2Instantiate: GUID {guid} matches none of the models in this binary ({}): the modelDescription.xml does not belong to this binary",
                known.join(", ")
            ));
            return std::ptr::null_mut();
        };
        let comp = Box::new(Component {
            fmu: (entry.create)(log),
            model: Concrete::of((entry.type_id)()),
            states: Vec::new(),
        });
        let ptr = Box::into_raw(comp) as fmi2Component;
        register(ptr);
        ptr
    }));
    r.unwrap_or_else(|p| {
        stderr_line(format_args!("fmi2Instantiate: internal error (panic: {})", panic_text(p.as_ref())));
        std::ptr::null_mut()
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2FreeInstance(c: fmi2Component) {
    if c.is_null() {
        return; // the standard: a NULL instance is ignored
    }
    let removed = unregister(c);
    if !removed {
        stderr_line(format_args!(
            "fmi2FreeInstance: {c:p} is not a live instance of this FMU (already freed?); ignored"
        ));
        return;
    }
    let _ = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: `c` was live and is now out of the registry: we own it.
        let comp = Box::from_raw(c as *mut Component);
        comp.fmu.logger().debug(|| "fmi2FreeInstance".into());
        for s in &comp.states {
            drop(Box::from_raw(*s));
        }
        drop(comp);
    }));
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: fmi2Component,
    toleranceDefined: fmi2Boolean,
    tolerance: fmi2Real,
    startTime: fmi2Real,
    stopTimeDefined: fmi2Boolean,
    stopTime: fmi2Real,
) -> fmi2Status {
    with(c, "fmi2SetupExperiment", |comp| {
        comp.fmu.setup_experiment(
            (toleranceDefined != 0).then_some(tolerance),
            startTime,
            (stopTimeDefined != 0).then_some(stopTime),
        )
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: fmi2Component) -> fmi2Status {
    with(c, "fmi2EnterInitializationMode", |comp| comp.fmu.enter_initialization_mode())
}

#[no_mangle]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: fmi2Component) -> fmi2Status {
    with(c, "fmi2ExitInitializationMode", |comp| comp.fmu.exit_initialization_mode())
}

#[no_mangle]
pub unsafe extern "C" fn fmi2Terminate(c: fmi2Component) -> fmi2Status {
    with(c, "fmi2Terminate", |comp| comp.fmu.terminate())
}

#[no_mangle]
pub unsafe extern "C" fn fmi2Reset(c: fmi2Component) -> fmi2Status {
    with(c, "fmi2Reset", |comp| comp.fmu.reset())
}

// ---------------------------------------------------------------- values

// Written out (no macro) so that cbindgen sees every exported function.

#[inline(always)]
unsafe fn getter<T>(
    c: fmi2Component,
    func: &str,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut T,
    get: impl FnOnce(&mut Component, &[u32], &mut [T]) -> fmi2Status,
) -> fmi2Status {
    with(c, func, |comp| {
        let Some(vr) = slice(vr, nvr) else { return null_arg(comp, func, "vr", nvr) };
        let Some(out) = slice_mut(value, nvr) else { return null_arg(comp, func, "value", nvr) };
        get(comp, vr, out)
    })
}

#[inline(always)]
unsafe fn setter<T>(
    c: fmi2Component,
    func: &str,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const T,
    set: impl FnOnce(&mut Component, &[u32], &[T]) -> fmi2Status,
) -> fmi2Status {
    with(c, func, |comp| {
        let Some(vr) = slice(vr, nvr) else { return null_arg(comp, func, "vr", nvr) };
        let Some(vals) = slice(value, nvr) else { return null_arg(comp, func, "value", nvr) };
        set(comp, vr, vals)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetReal(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Real,
) -> fmi2Status {
    getter(c, "fmi2GetReal", vr, nvr, value, |c, v, o| hot!(c, |f| f.get_real(v, o)))
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetInteger(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Integer,
) -> fmi2Status {
    getter(c, "fmi2GetInteger", vr, nvr, value, |c, v, o| c.fmu.get_integer(v, o))
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetBoolean(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    getter(c, "fmi2GetBoolean", vr, nvr, value, |c, v, o| c.fmu.get_boolean(v, o))
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetReal(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Real,
) -> fmi2Status {
    setter(c, "fmi2SetReal", vr, nvr, value, |c, v, x| hot!(c, |f| f.set_real(v, x)))
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetInteger(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Integer,
) -> fmi2Status {
    setter(c, "fmi2SetInteger", vr, nvr, value, |c, v, x| c.fmu.set_integer(v, x))
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetBoolean(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Boolean,
) -> fmi2Status {
    setter(c, "fmi2SetBoolean", vr, nvr, value, |c, v, x| c.fmu.set_boolean(v, x))
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetString(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2String,
) -> fmi2Status {
    let func = "fmi2GetString";
    with(c, func, |comp| {
        let Some(vr) = slice(vr, nvr) else { return null_arg(comp, func, "vr", nvr) };
        if slice_mut(value, nvr).is_none() {
            return null_arg(comp, func, "value", nvr);
        }
        comp.fmu.no_strings(func, Call::Get, vr)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetString(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2String,
) -> fmi2Status {
    let func = "fmi2SetString";
    with(c, func, |comp| {
        let Some(vr) = slice(vr, nvr) else { return null_arg(comp, func, "vr", nvr) };
        if slice(value, nvr).is_none() {
            return null_arg(comp, func, "value", nvr);
        }
        comp.fmu.no_strings(func, Call::Set, vr)
    })
}

// ---------------------------------------------------------------- FMU state

fn known_state(comp: &Component, s: fmi2FMUstate) -> bool {
    comp.states.contains(&(s as *mut StateBox))
}

/// Puts `snapshot` into the host's `*FMUstate`: into the state object it names (reused, as the
/// standard suggests) or, when that is NULL, into a new one this instance owns until it is freed.
/// The caller has checked that a non-NULL `*FMUstate` is [`known_state`].
unsafe fn store_state(comp: &mut Component, FMUstate: *mut fmi2FMUstate, snapshot: Box<dyn Any>) {
    let existing = *FMUstate;
    if existing.is_null() {
        let b = Box::into_raw(Box::new(StateBox { snapshot }));
        comp.states.push(b);
        *FMUstate = b as fmi2FMUstate;
    } else {
        (*(existing as *mut StateBox)).snapshot = snapshot;
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetFMUstate(c: fmi2Component, FMUstate: *mut fmi2FMUstate) -> fmi2Status {
    let func = "fmi2GetFMUstate";
    with(c, func, |comp| {
        if FMUstate.is_null() {
            return null_arg(comp, func, "FMUstate", 1);
        }
        let existing = *FMUstate;
        if !existing.is_null() && !known_state(comp, existing) {
            return comp.fmu.fail(func, "*FMUstate is neither NULL nor an FMU state of this instance");
        }
        let snapshot = match comp.fmu.get_fmu_state() {
            Ok(s) => s,
            Err(status) => return status,
        };
        store_state(comp, FMUstate, snapshot);
        fmi2Status::Ok
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetFMUstate(c: fmi2Component, FMUstate: fmi2FMUstate) -> fmi2Status {
    let func = "fmi2SetFMUstate";
    with(c, func, |comp| {
        if FMUstate.is_null() {
            return null_arg(comp, func, "FMUstate", 1);
        }
        if !known_state(comp, FMUstate) {
            return comp
                .fmu
                .fail(func, "FMUstate is not an FMU state of this instance (freed, or from another instance)");
        }
        let snap: &dyn Any = (*(FMUstate as *mut StateBox)).snapshot.as_ref();
        comp.fmu.set_fmu_state(snap)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2FreeFMUstate(c: fmi2Component, FMUstate: *mut fmi2FMUstate) -> fmi2Status {
    let func = "fmi2FreeFMUstate";
    with(c, func, |comp| {
        if let Err(s) = comp.fmu.check(func, Call::FreeFmuState) {
            return s;
        }
        if FMUstate.is_null() {
            return null_arg(comp, func, "FMUstate", 1);
        }
        let s = *FMUstate;
        if s.is_null() {
            return fmi2Status::Ok; // nothing to free
        }
        let Some(i) = comp.states.iter().position(|&p| p == s as *mut StateBox) else {
            return comp.fmu.fail(func, "*FMUstate is not an FMU state of this instance (already freed?)");
        };
        drop(Box::from_raw(comp.states.swap_remove(i)));
        *FMUstate = std::ptr::null_mut();
        fmi2Status::Ok
    })
}

unsafe fn serialized(comp: &mut Component, func: &str, s: fmi2FMUstate) -> Result<Vec<u8>, fmi2Status> {
    if s.is_null() {
        return Err(null_arg(comp, func, "FMUstate", 1));
    }
    if !known_state(comp, s) {
        return Err(comp.fmu.fail(func, "FMUstate is not an FMU state of this instance"));
    }
    let snap: &dyn Any = (*(s as *mut StateBox)).snapshot.as_ref();
    comp.fmu.serialize_fmu_state(func, snap)
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
    c: fmi2Component,
    FMUstate: fmi2FMUstate,
    size: *mut usize,
) -> fmi2Status {
    let func = "fmi2SerializedFMUstateSize";
    with(c, func, |comp| {
        if size.is_null() {
            return null_arg(comp, func, "size", 1);
        }
        match serialized(comp, func, FMUstate) {
            Ok(bytes) => {
                *size = bytes.len();
                fmi2Status::Ok
            }
            Err(s) => s,
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SerializeFMUstate(
    c: fmi2Component,
    FMUstate: fmi2FMUstate,
    serializedState: *mut fmi2Byte,
    size: usize,
) -> fmi2Status {
    let func = "fmi2SerializeFMUstate";
    with(c, func, |comp| {
        let bytes = match serialized(comp, func, FMUstate) {
            Ok(b) => b,
            Err(s) => return s,
        };
        if size < bytes.len() {
            return comp.fmu.fail(func, &format!("buffer of {size} bytes is too small ({} needed)", bytes.len()));
        }
        let Some(buf) = slice_mut(serializedState, size) else { return null_arg(comp, func, "serializedState", size) };
        buf[..bytes.len()].copy_from_slice(&bytes);
        buf[bytes.len()..].fill(b' '); // trailing JSON whitespace: a larger buffer still deserialises
        fmi2Status::Ok
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
    c: fmi2Component,
    serializedState: *const fmi2Byte,
    size: usize,
    FMUstate: *mut fmi2FMUstate,
) -> fmi2Status {
    let func = "fmi2DeSerializeFMUstate";
    with(c, func, |comp| {
        if FMUstate.is_null() {
            return null_arg(comp, func, "FMUstate", 1);
        }
        let Some(bytes) = slice(serializedState, size) else { return null_arg(comp, func, "serializedState", size) };
        let existing = *FMUstate;
        if !existing.is_null() && !known_state(comp, existing) {
            return comp.fmu.fail(func, "*FMUstate is neither NULL nor an FMU state of this instance");
        }
        let snapshot = match comp.fmu.deserialize_fmu_state(bytes) {
            Ok(s) => s,
            Err(status) => return status,
        };
        store_state(comp, FMUstate, snapshot);
        fmi2Status::Ok
    })
}

// ---------------------------------------------------------------- capabilities we do not have

#[no_mangle]
pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
    c: fmi2Component,
    vUnknown_ref: *const fmi2ValueReference,
    nUnknown: usize,
    vKnown_ref: *const fmi2ValueReference,
    nKnown: usize,
    dvKnown: *const fmi2Real,
    dvUnknown: *mut fmi2Real,
) -> fmi2Status {
    let func = "fmi2GetDirectionalDerivative";
    let _ = (vUnknown_ref, nUnknown, vKnown_ref, nKnown, dvKnown, dvUnknown);
    with(c, func, |comp| match comp.fmu.check(func, Call::DirectionalDerivative) {
        Err(s) => s,
        Ok(()) => comp.fmu.fail(func, "not provided (providesDirectionalDerivative = false)"),
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    order: *const fmi2Integer,
    value: *const fmi2Real,
) -> fmi2Status {
    let func = "fmi2SetRealInputDerivatives";
    let _ = (vr, order, value);
    with(c, func, |comp| match comp.fmu.check(func, Call::SetRealInputDerivatives) {
        Err(s) => s,
        Ok(()) if nvr == 0 => fmi2Status::Ok,
        Ok(()) => comp.fmu.fail(func, "inputs are held constant over a step (canInterpolateInputs = false)"),
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    order: *const fmi2Integer,
    value: *mut fmi2Real,
) -> fmi2Status {
    let func = "fmi2GetRealOutputDerivatives";
    let _ = (vr, order, value);
    with(c, func, |comp| match comp.fmu.check(func, Call::GetRealOutputDerivatives) {
        Err(s) => s,
        Ok(()) if nvr == 0 => fmi2Status::Ok,
        Ok(()) => comp.fmu.fail(func, "no output derivatives (maxOutputDerivativeOrder = 0)"),
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2CancelStep(c: fmi2Component) -> fmi2Status {
    let func = "fmi2CancelStep";
    with(c, func, |comp| match comp.fmu.check(func, Call::CancelStep) {
        Err(s) => s,
        Ok(()) => comp.fmu.fail(func, "no asynchronous step is in progress"),
    })
}

// ---------------------------------------------------------------- stepping and status

#[no_mangle]
pub unsafe extern "C" fn fmi2DoStep(
    c: fmi2Component,
    currentCommunicationPoint: fmi2Real,
    communicationStepSize: fmi2Real,
    noSetFMUStatePriorToCurrentPoint: fmi2Boolean,
) -> fmi2Status {
    let _ = noSetFMUStatePriorToCurrentPoint; // states are cheap: nothing to release
    with(c, "fmi2DoStep", |comp| hot!(comp, |f| f.do_step(currentCommunicationPoint, communicationStepSize)))
}

const DO_STEP_STATUS: i32 = 0;
const PENDING_STATUS: i32 = 1;
const LAST_SUCCESSFUL_TIME: i32 = 2;
const TERMINATED: i32 = 3;

/// Common part of the fmi2Get*Status functions: state check, NULL check, kind check.
unsafe fn status_query<T>(
    c: fmi2Component,
    func: &str,
    kind: StatusKindArg,
    value: *mut T,
    answer: impl FnOnce(&mut Component, i32) -> Option<T>,
) -> fmi2Status {
    with(c, func, |comp| {
        if let Err(s) = comp.fmu.check(func, Call::GetStatus) {
            return s;
        }
        if value.is_null() {
            return null_arg(comp, func, "value", 1);
        }
        if !(0..=3).contains(&kind.0) {
            return comp.fmu.fail(func, &format!("{} is not an fmi2StatusKind", kind.0));
        }
        match answer(comp, kind.0) {
            Some(v) => {
                *value = v;
                fmi2Status::Ok
            }
            // The standard's answer for status information the slave does not provide.
            None => fmi2Status::Discard,
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetStatus(c: fmi2Component, s: StatusKindArg, value: *mut fmi2Status) -> fmi2Status {
    // Steps are synchronous and never fail softly: the last step's status is fmi2OK.
    status_query(c, "fmi2GetStatus", s, value, |_, k| (k == DO_STEP_STATUS).then_some(fmi2Status::Ok))
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealStatus(c: fmi2Component, s: StatusKindArg, value: *mut fmi2Real) -> fmi2Status {
    status_query(c, "fmi2GetRealStatus", s, value, |comp, k| (k == LAST_SUCCESSFUL_TIME).then(|| comp.fmu.time()))
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetIntegerStatus(
    c: fmi2Component,
    s: StatusKindArg,
    value: *mut fmi2Integer,
) -> fmi2Status {
    status_query(c, "fmi2GetIntegerStatus", s, value, |_, _| None)
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetBooleanStatus(
    c: fmi2Component,
    s: StatusKindArg,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    // The slave never asks to end the simulation.
    status_query(c, "fmi2GetBooleanStatus", s, value, |_, k| (k == TERMINATED).then_some(0))
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetStringStatus(c: fmi2Component, s: StatusKindArg, value: *mut fmi2String) -> fmi2Status {
    let _ = PENDING_STATUS; // no asynchronous steps, so no pending-status text either
    status_query(c, "fmi2GetStringStatus", s, value, |_, _| None)
}

/// Register an instance as fmi2Instantiate would (unit tests of the C boundary with test models).
#[cfg(test)]
pub(crate) fn register_for_test(fmu: Box<dyn Fmu>) -> fmi2Component {
    let ptr = Box::into_raw(Box::new(Component { fmu, model: Concrete::Other, states: Vec::new() })) as fmi2Component;
    register(ptr);
    ptr
}

/// Whether any instance of this library is alive (tests check that freeing leaves nothing).
pub fn live_instances() -> usize {
    let overflow = registry();
    SLOT.iter().filter(|s| s.load(Ordering::Relaxed) != 0).count() + overflow.len()
}
