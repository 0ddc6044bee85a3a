//! Wall time of `epa experiment`'s work (identification on the virtual rig, design, the 3-mode
//! comparison and the 20-run sweep), without file output. Target: under 5 s in release on 2 cores.
//! Peer in the same run: one closed-loop step run alone, to show where the time goes.
//! Run: `cargo bench --bench experiment`.

use std::time::Instant;

use epa::control::{Controller, Mode};
use epa::experiment::{run, step_run, ExperimentConfig};

fn main() {
    let cfg = ExperimentConfig::default();
    let mut times = Vec::new();
    let mut last = None;
    for _ in 0..5 {
        let t0 = Instant::now();
        let res = run(&cfg, &|_, _, _| {}).expect("experiment runs");
        times.push(t0.elapsed().as_secs_f64());
        last = Some(res);
    }
    times.sort_by(f64::total_cmp);
    let res = last.expect("ran");
    let ctrl: Controller = res.controller.clone();
    let t0 = Instant::now();
    let n = 20;
    for _ in 0..n {
        step_run(&cfg, &ctrl, Mode::Ffidz, cfg.rig.load_kg, 0.1).expect("step run");
    }
    let one = t0.elapsed().as_secs_f64() / n as f64;
    println!(
        "epa experiment (no file output): best {:.3} s, median {:.3} s over {} runs (target < 5 s)",
        times[0],
        times[times.len() / 2],
        times.len()
    );
    println!(
        "one 3 s closed-loop step run on the rig: {:.2} ms ({:.0}× faster than real time)",
        one * 1e3,
        cfg.run_s / one
    );
    println!(
        "experiment / step run = {:.0} (the experiment makes 23 step runs + a 60 s identification)",
        times[0] / one
    );
}
