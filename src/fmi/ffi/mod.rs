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

// The exported functions, by what they are about. `pub use` keeps them at `ffi::fmi2…`.
mod lifecycle;
mod state;
mod stepping;
mod values;

pub use lifecycle::*;
pub use state::*;
pub use stepping::*;
pub use values::*;
