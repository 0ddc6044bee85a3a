//! How far the plain Hammerstein model's static characteristic is from the healthy virtual rig's:
//! the rig held at a constant command (open loop) against the model identified the way the
//! diagnosis rig proofs identify it (tests/diagnose_support/rig.rs), and the command distribution
//! of the proofs' closed-loop step test. Backs "One cause of the floor, measured" in
//! docs/diagnosis-on-the-rig.md (the plain model's floor on the rig).
//!
//! `cargo run --release --example valve_characteristic -- [SEED]`
#[path = "../tests/diagnose_support/rig.rs"]
#[allow(dead_code)]
mod pipe;

use epa::control::{closed_loop, Controller};
use epa::ident::fit::free_run_from;
use epa::rig::{Effects, Rig};

/// Mean velocity over 0.3–0.6 s (m/s), shortened if the piston nears a stroke end.
fn velocity(y: &[f64], ts: f64) -> f64 {
    let k1 = 30;
    let mut k2 = 60;
    while k2 > k1 + 5 && (y[k2] > 0.45 || y[k2] < 0.05) {
        k2 -= 1;
    }
    (y[k2] - y[k1]) / ((k2 - k1) as f64 * ts)
}

fn main() {
    let seed: u64 = std::env::args().nth(1).map_or(1, |s| s.parse().expect("SEED: an integer"));
    let cfg = pipe::rig_config();
    let case = pipe::record(&cfg, &Effects::none(), seed);
    let model = case.model.hammerstein();
    let dz = &model.deadzone;
    println!(
        "seed {seed}: identified dead zone b_l {:.2} V, b_r {:.2} V (rig overlap {:.2} / {:.2} V)",
        dz.b_l, dz.b_r, cfg.b_l, cfg.b_r
    );
    println!("{:>6} {:>12} {:>12} {:>7}", "u (V)", "rig (m/s)", "model (m/s)", "ratio");
    for &u in &[-5.0, -4.0, -3.0, -2.0, -1.5, 1.5, 2.0, 3.0, 4.0, 5.0] {
        let y0 = if u > 0.0 { 0.05 } else { 0.45 };
        let mut rig = Rig::new(&cfg, &Effects::none(), seed).expect("rig");
        rig.set_position(y0).expect("start position");
        let y_rig = rig.run_open_loop(&vec![u; 200]);
        let y_model = free_run_from(&model, &vec![u; 200], &vec![y0; 200], y0, 5, 200);
        let (vr, vm) = (velocity(&y_rig, cfg.ts), velocity(&y_model, cfg.ts));
        println!("{u:>+6.1} {vr:>+12.3} {vm:>+12.3} {:>7.2}", vr / vm);
    }
    // The proofs' step test on the healthy rig: where its command spends its time.
    let mut ctrl = Controller::new(&model, &pipe::step_controller(&cfg), case.model.ts).expect("controller");
    let r = pipe::steps(seed, cfg.ts, pipe::STEPS_S, 2.0);
    let mut rig = Rig::new(&cfg, &Effects::none(), seed + 1000).expect("rig");
    rig.set_position(r[0]).expect("start position");
    let rec = closed_loop(&mut rig, &mut ctrl, &r);
    let mut a: Vec<f64> = rec.u.iter().map(|u| u.abs()).collect();
    a.sort_by(f64::total_cmp);
    let q = |p: f64| a[((a.len() - 1) as f64 * p) as usize];
    println!("step test |u|: median {:.2} V, 80 % below {:.2} V, 95 % below {:.2} V", q(0.5), q(0.8), q(0.95));
}
