//! The exported fmi2Get/Set*/fmi2DoStep of both FMUs do not allocate on the per-step path
//! (that is what makes a closed-loop step through FMI cheap; speed itself is measured in
//! benches/fmi_step.rs). The extern "C" functions are called in-process through the rlib, with a
//! counting global allocator watching this thread; a refused call (which formats its reason)
//! shows the counter does see allocations made inside the export layer.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::ffi::{c_void, CString};

use epa::fmi::ffi::*;
use epa::fmi::{xml, FmuModel};
use epa::fmus::{EpaController, EpaPlant};
use fmi_rs::fmi2::types::{fmi2CallbackFunctions, fmi2Component, fmi2Status};

struct Counting;

thread_local! {
    static WATCH: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<usize> = const { Cell::new(0) };
}

fn note() {
    // try_with: the allocator may run while thread-locals are being torn down.
    let _ = WATCH.try_with(|w| {
        if w.get() {
            COUNT.with(|c| c.set(c.get() + 1));
        }
    });
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations made by `f` on this thread.
fn allocations(f: impl FnOnce()) -> usize {
    COUNT.with(|c| c.set(0));
    WATCH.with(|w| w.set(true));
    f();
    WATCH.with(|w| w.set(false));
    COUNT.with(|c| c.get())
}

/// `fmi2CallbackFunctions` with a NULL logger (the library accepts it: nothing is logged).
#[repr(C)]
struct Callbacks {
    logger: Option<unsafe extern "C" fn()>,
    allocate: Option<unsafe extern "C" fn()>,
    free: Option<unsafe extern "C" fn()>,
    step_finished: Option<unsafe extern "C" fn()>,
    env: *mut c_void,
}

const OK: fmi2Status = fmi2Status::Ok;

fn vr<M: FmuModel>(name: &str) -> u32 {
    M::info().variable_by_name(name).unwrap_or_else(|| panic!("no variable {name}")).vr
}

/// Instantiate model `M` from the rlib's exported functions and bring it to stepComplete.
unsafe fn running<M: FmuModel>(cb: &Callbacks, name: &str) -> fmi2Component {
    let name = CString::new(name).unwrap();
    let guid = CString::new(xml::guid(&M::info())).unwrap();
    let c = unsafe {
        fmi2Instantiate(
            name.as_ptr(),
            FmuTypeArg(1),
            guid.as_ptr(),
            std::ptr::null(),
            cb as *const Callbacks as *const fmi2CallbackFunctions,
            0,
            0,
        )
    };
    assert!(!c.is_null());
    unsafe {
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!(fmi2EnterInitializationMode(c), OK);
    }
    c
}

#[test]
fn get_set_and_do_step_do_not_allocate() {
    // The counter works: one Box is one allocation.
    assert_eq!(allocations(|| drop(std::hint::black_box(Box::new(1u64)))), 1);

    let cb = Callbacks { logger: None, allocate: None, free: None, step_finished: None, env: std::ptr::null_mut() };
    let (cr, cy, cu, ch) =
        (vr::<EpaController>("r"), vr::<EpaController>("y"), vr::<EpaController>("u"), vr::<EpaController>("H"));
    let cmode = vr::<EpaController>("mode");
    let (pu, py, pnk) = (vr::<EpaPlant>("u"), vr::<EpaPlant>("y"), vr::<EpaPlant>("nk"));
    let ts = match EpaPlant::info().variable_by_name("Ts").and_then(|v| v.start) {
        Some(epa::fmi::Value::Real(ts)) => ts,
        other => panic!("Ts start {other:?}"),
    };
    unsafe {
        let ctrl = running::<EpaController>(&cb, "ctrl");
        let plant = running::<EpaPlant>(&cb, "plant");
        // Setting parameters (Integer/Enumeration and Real) during initialisation: no allocation
        // in the set itself (the design that follows, in fmi2ExitInitializationMode, may allocate).
        let (mut mode, mut nk) = ([0i32], [0i32]);
        assert_eq!(fmi2GetInteger(ctrl, &cmode, 1, mode.as_mut_ptr()), OK);
        assert_eq!(fmi2GetInteger(plant, &pnk, 1, nk.as_mut_ptr()), OK);
        let n = allocations(|| {
            assert_eq!(fmi2SetInteger(ctrl, &cmode, 1, mode.as_ptr()), OK);
            assert_eq!(fmi2SetInteger(plant, &pnk, 1, nk.as_ptr()), OK);
            assert_eq!(fmi2SetBoolean(ctrl, std::ptr::null(), 0, std::ptr::null()), OK);
        });
        assert_eq!(n, 0, "fmi2SetInteger/fmi2SetBoolean allocated");
        assert_eq!(fmi2ExitInitializationMode(ctrl), OK);
        assert_eq!(fmi2ExitInitializationMode(plant), OK);

        // The Gauss-Seidel closed loop of DESIGN.md §4, and the other getters, watched.
        let cin = [cr, cy];
        let (mut y, mut u, mut h) = ([0.0], [0.0], [0.0]);
        let (mut t, mut steps) = (0.0, 0u64);
        let n = allocations(|| {
            for k in 0..2000 {
                let r = if k < 1000 { 0.1 } else { 0.05 };
                assert_eq!(fmi2GetReal(plant, &py, 1, y.as_mut_ptr()), OK);
                assert_eq!(fmi2SetReal(ctrl, cin.as_ptr(), 2, [r, y[0]].as_ptr()), OK);
                assert_eq!(fmi2GetReal(ctrl, &cu, 1, u.as_mut_ptr()), OK);
                // Reading again with unchanged inputs returns the same command.
                let mut u2 = [0.0];
                assert_eq!(fmi2GetReal(ctrl, &cu, 1, u2.as_mut_ptr()), OK);
                assert_eq!(u2[0].to_bits(), u[0].to_bits());
                assert_eq!(fmi2SetReal(plant, &pu, 1, u.as_ptr()), OK);
                assert_eq!(fmi2GetReal(ctrl, &ch, 1, h.as_mut_ptr()), OK);
                assert_eq!(fmi2GetInteger(ctrl, &cmode, 1, mode.as_mut_ptr()), OK);
                assert_eq!(fmi2GetInteger(plant, &pnk, 1, nk.as_mut_ptr()), OK);
                assert_eq!(fmi2GetBoolean(plant, std::ptr::null(), 0, std::ptr::null_mut()), OK);
                // Every 10th step is a two-sample communication step (a whole multiple of Ts).
                let m = if k % 10 == 9 { 2 } else { 1 };
                assert_eq!(fmi2DoStep(ctrl, t, m as f64 * ts, 1), OK);
                assert_eq!(fmi2DoStep(plant, t, m as f64 * ts, 1), OK);
                steps += m;
                t = steps as f64 * ts;
            }
        });
        assert_eq!(n, 0, "the closed-loop step through FMI allocated {n} times in 2000 steps");
        assert!(h[0] > 0.0 && y[0].is_finite());
        assert!((y[0] - 0.05).abs() < 0.01, "the loop did not settle near the reference: y = {}", y[0]);

        // Negative control: a refused call formats its reason, and the counter sees it.
        let bad = [9999u32];
        let n = allocations(|| assert_eq!(fmi2GetReal(plant, bad.as_ptr(), 1, y.as_mut_ptr()), fmi2Status::Error));
        assert!(n > 0, "a refused call should allocate its message");

        fmi2FreeInstance(ctrl);
        fmi2FreeInstance(plant);
    }
    assert_eq!(live_instances(), 0);
}
