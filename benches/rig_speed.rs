//! Speed of the virtual rig (DESIGN.md §8: measured here, never asserted in a test).
//!
//! Needs in Cargo.toml: `[[bench]] name = "rig_speed" harness = false`.
//! - `rig/open_loop_60s`: 60 s at Ts = 0.01 s (6000 samples × 100 internal steps) of a
//!   piecewise-constant command — the brief's budget is well under 0.1 s;
//! - `rig/closed_loop_25x5s`: 25 closed-loop 5 s step runs (PD + dead-band offset), the size of
//!   `epa experiment`'s sweep (target < 5 s in total, most of it for other work);
//! - `rig/open_loop_60s_all_effects`: the 60 s run with every effect switched on.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use epa::model::Plant;
use epa::rig::{Effects, Rig, RigConfig};

fn command(k: usize) -> f64 {
    // Deterministic piecewise-constant levels across the whole ±u_max range.
    let level = ((k / 37) * 7919 % 101) as f64 / 100.0;
    10.0 * level - 5.0
}

fn open_loop(cfg: &RigConfig, e: &Effects) -> f64 {
    let mut rig = Rig::new(cfg, e, 1).unwrap();
    let u: Vec<f64> = (0..6000).map(command).collect();
    rig.run_open_loop(&u).iter().sum()
}

fn closed_loop_sweep() -> f64 {
    let mut acc = 0.0;
    for load in [3.1, 5.2, 8.2, 13.4, 23.5] {
        for step in [0.025, 0.05, 0.1, 0.2, 0.1] {
            let cfg = RigConfig { x0_m: 0.1, ..RigConfig::with_load(load) };
            let mut rig = Rig::new(&cfg, &Effects::none(), 2).unwrap();
            let r = 0.1 + step;
            let mut y_prev = rig.output();
            for _ in 0..500 {
                let y = rig.output();
                let e = r - y;
                let mut u = 30.0 * e - 2.0 * (y - y_prev) / 0.01;
                if e.abs() > 5e-4 {
                    u += if e > 0.0 { 0.8 } else { -1.0 };
                }
                y_prev = y;
                rig.step(u);
            }
            acc += rig.output();
        }
    }
    acc
}

fn bench(c: &mut Criterion) {
    let cfg = RigConfig::default();
    let mut all = Effects::none();
    for a in [
        "coulomb_friction=15",
        "dead_time=0.02",
        "valve_saturation=4",
        "backlash=0.001",
        "supply_pressure_drift=-2000",
        "load_change=5:6",
        "sensor_drift=1e-5",
        "direction_asymmetry=0.8",
        "air_compressibility=5e-5",
        "end_stop=0.45",
    ] {
        all.parse_assignment(a).unwrap();
    }
    let mut g = c.benchmark_group("rig");
    g.sample_size(20);
    g.bench_function("open_loop_60s", |b| b.iter(|| black_box(open_loop(black_box(&cfg), &Effects::none()))));
    g.bench_function("open_loop_60s_all_effects", |b| b.iter(|| black_box(open_loop(black_box(&cfg), &all))));
    g.bench_function("closed_loop_25x5s", |b| b.iter(|| black_box(closed_loop_sweep())));
    g.finish();
}

// No HTML plots: the crate's plotters build has no system font registered for criterion.
criterion_group! {
    name = benches;
    config = Criterion::default().without_plots();
    targets = bench
}
criterion_main!(benches);
