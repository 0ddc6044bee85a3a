//! `Controller::step` does not allocate (it runs in the FMU's doStep and the DAQ's real-time loop):
//! a counting global allocator watches this thread while the controller steps.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use epa::control::{Controller, ControllerSpec, Mode};
use epa::model::{Arx, DeadZone, Hammerstein};

struct Counting;

thread_local! {
    static WATCH: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if WATCH.with(|w| w.get()) {
            COUNT.with(|c| c.set(c.get() + 1));
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn step_is_allocation_free_in_every_mode() {
    let m = Hammerstein::new(
        DeadZone::new(-1.0, 0.8, 0.9, 1.1).unwrap(),
        Arx::new(vec![-1.6, 0.6, 0.01], vec![0.0007, 0.0003], 2).unwrap(),
    )
    .unwrap();
    for mode in Mode::ALL {
        let mut c =
            Controller::new(&m, &ControllerSpec { mode, u_max: 2.0, ..ControllerSpec::default() }, 0.01).unwrap();
        WATCH.with(|w| w.set(true));
        let mut acc = 0.0;
        for k in 0..5000 {
            let y = if k == 100 { f64::NAN } else { 0.1 + 0.00002 * k as f64 };
            acc += c.step(0.2, y);
        }
        c.reset();
        acc += c.step(0.2, 0.1);
        WATCH.with(|w| w.set(false));
        assert!(acc.is_finite());
        assert_eq!(COUNT.with(|c| c.get()), 0, "{mode}: step allocated");
    }
    // The counter works: an allocation while watching is seen.
    WATCH.with(|w| w.set(true));
    let v: Box<[u8; 16]> = std::hint::black_box(Box::new([1u8; 16]));
    WATCH.with(|w| w.set(false));
    assert_eq!(v.len(), 16);
    assert_eq!(COUNT.with(|c| c.get()), 1);
}
