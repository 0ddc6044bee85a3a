//! The master's per-step loop does not allocate (DESIGN.md §8 asks speed to be measured in
//! benches; this checks the property that makes it fast, with a counting allocator).

#[path = "../benches/c_fmu/mod.rs"]
mod c_fmu;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

struct Counting;

static COUNTING: AtomicBool = AtomicBool::new(false);
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn stepping_the_loop_does_not_allocate() {
    use epa::cosim::{Fmu, Master, MasterConfig, Scheme, Signal};
    // The counter works: one Box is one allocation.
    COUNTING.store(true, Ordering::SeqCst);
    let b = std::hint::black_box(Box::new(1u64));
    COUNTING.store(false, Ordering::SeqCst);
    drop(b);
    assert_eq!(ALLOCS.swap(0, Ordering::SeqCst), 1);
    let dir = tempfile::tempdir().unwrap();
    let (c, p) = c_fmu::build_pair(dir.path()).unwrap();
    let (c, p) = (Fmu::load(c).unwrap(), Fmu::load(p).unwrap());
    for scheme in [Scheme::GaussSeidel, Scheme::Jacobi] {
        let cfg = MasterConfig {
            connections: vec![
                "CPlant.y -> CController.y".parse().unwrap(),
                "CController.u -> CPlant.u".parse().unwrap(),
            ],
            inputs: vec![("CController.r".parse().unwrap(), "steps:0.1@0.5,0.05@1".parse::<Signal>().unwrap())],
            stop: Some(2.0),
            scheme,
            ..Default::default()
        };
        let mut m =
            Master::new(vec![c.instantiate("CController").unwrap(), p.instantiate("CPlant").unwrap()], &cfg).unwrap();
        let mut last_y = 0.0;
        let mut rows = 0;
        COUNTING.store(true, Ordering::SeqCst);
        while let Some(row) = m.step().unwrap() {
            last_y = row[3];
            rows += 1;
        }
        COUNTING.store(false, Ordering::SeqCst);
        assert_eq!(ALLOCS.load(Ordering::SeqCst), 0, "{scheme:?}: allocations while stepping");
        assert_eq!(rows, 201);
        // The loop did run: y settles at the last reference (gain 1, error shrinks by 0.5/step).
        approx::assert_relative_eq!(last_y, 0.05, epsilon = 1e-12);
    }
}
