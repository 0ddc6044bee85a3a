//! What a lower supply pressure does to the identified model, on the healthy virtual rig: the rig
//! identified at 600, 500 and 400 kPa (the richer pipeline of `tests/diagnose_support/rig.rs`),
//! and the 600 kPa model fitted to each pressure's closed-loop step test by softening its air
//! spring and scaling its gain. Backs the form of the `supply_pressure_drift` effect
//! (`SUPPLY_GAIN_EXPONENT` in `src/model/augmented.rs`): the spring's stiffness follows the supply,
//! the gain only weakly.
//!
//! `cargo run --release --example supply_physics -- [SEED]`
#[path = "../tests/diagnose_support/rig.rs"]
#[allow(dead_code)]
mod pipe;

use epa::control::{closed_loop, Controller};
use epa::model::mode::{spring_frequency, ModeShift};
use epa::model::Hammerstein;
use epa::rig::{Effects, Rig, RigConfig};
use rayon::prelude::*;

const K: usize = 50;
const SKIP: usize = 300;

fn identified(cfg: &RigConfig, seed: u64) -> Hammerstein {
    pipe::identify_rig(cfg, &Effects::none(), seed, &pipe::Pipeline::rich(cfg).ident).hammerstein()
}

fn main() {
    let seed: u64 = std::env::args().nth(1).map_or(1, |s| s.parse().expect("SEED: an integer"));
    let nominal = pipe::rig_config();
    let ts = nominal.ts;
    let m600 = identified(&nominal, seed);
    let shift = ModeShift::new(&m600.arx, ts).expect("the identified ARX has a mode");
    let w600 = spring_frequency(&m600.arx, ts).expect("an air spring");
    println!(
        "seed {seed}; the 600 kPa model's air spring {w600:.1} rad/s, 0.5 s-ahead RMS on each pressure's step test"
    );
    println!(
        "{:>8} {:>11} {:>9} {:>10} {:>12} {:>10} {:>24}",
        "supply", "own spring", "√(p/600)", "v(2.5 V)", "own model", "600 model", "600 softened (k, gain)"
    );
    for p in [6.0e5, 5.0e5, 4.0e5] {
        let cfg = RigConfig { supply_pa: p, ..nominal.clone() };
        let own = identified(&cfg, seed);
        let mut ctrl = Controller::new(&m600, &pipe::step_controller(&cfg), ts).expect("controller");
        let r = pipe::steps_sized(seed, ts, pipe::STEPS_S, 2.0, pipe::STEP_RANGE_M);
        let mut rig = Rig::new(&cfg, &Effects::none(), seed + 1000).expect("rig");
        rig.set_position(r[0]).expect("start position");
        let rec = closed_loop(&mut rig, &mut ctrl, &r);
        let grid: Vec<(f64, f64)> =
            (0..=12).flat_map(|i| (0..=16).map(move |j| (0.5 + 0.05 * i as f64, 0.7 + 0.025 * j as f64))).collect();
        let (best, k, g) = grid
            .par_iter()
            .map(|&(k, g)| {
                let mut m = m600.clone();
                m.arx = shift.arx(1.0, k);
                m.arx.b.iter_mut().for_each(|b| *b *= g);
                (pipe::rms_mm(&m, ts, &rec, K, SKIP), k, g)
            })
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .unwrap();
        println!(
            "{:>5.0} kPa {:>7.1} rad/s {:>9.3} {:>6.3} m/s {:>9.2} mm {:>7.2} mm {:>8.2} mm ({k:.2}, {g:.3})",
            p / 1e3,
            spring_frequency(&own.arx, ts).unwrap_or(f64::NAN),
            (p / 6.0e5).sqrt() * w600,
            pipe::steady_velocity(&own, ts),
            pipe::rms_mm(&own, ts, &rec, K, SKIP),
            pipe::rms_mm(&m600, ts, &rec, K, SKIP),
            best
        );
    }
}
