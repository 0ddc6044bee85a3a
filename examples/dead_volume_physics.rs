//! What extra dead volume (longer or wider tubing, `air_compressibility` on the rig) does to the
//! identified model, on the virtual rig: the rig identified with 0 … 3·10⁻⁴ m³ more on each chamber
//! (the richer pipeline of `tests/diagnose_support/rig.rs`), and the healthy model fitted to each
//! volume's closed-loop step test by moving its air spring — to a frequency ωn with its own damping
//! ratio kept (the `air_compressibility` candidate's one parameter), or freely in (ωn, ζ). Backs
//! that form: the spring softens, its damping ratio stays, the velocity gain stays.
//!
//! `cargo run --release --example dead_volume_physics -- [SEED]`
#[path = "../tests/diagnose_support/rig.rs"]
#[allow(dead_code)]
mod pipe;

use epa::control::{closed_loop, Controller};
use epa::model::mode::ModeShift;
use epa::model::Hammerstein;
use epa::rig::{Effects, Rig, RigConfig};
use rayon::prelude::*;

const K: usize = 50;
const SKIP: usize = 300;

fn identified(cfg: &RigConfig, fx: &Effects, seed: u64) -> Hammerstein {
    pipe::identify_rig(cfg, fx, seed, &pipe::Pipeline::rich(cfg).ident).hammerstein()
}

/// The stiffness ratio at mid-stroke, κ·p·(A_a²/V_a + A_b²/V_b) with `extra` m³ on each chamber
/// over none (pressures and κ cancel).
fn mid_stroke_stiffness_ratio(cfg: &RigConfig, extra: f64) -> f64 {
    let a_a = std::f64::consts::PI * 0.25 * cfg.bore_m * cfg.bore_m;
    let a_b = a_a - std::f64::consts::PI * 0.25 * cfg.rod_m * cfg.rod_m;
    let half = 0.5 * cfg.stroke_m;
    let k = |e: f64| {
        a_a * a_a / (cfg.dead_volume_a_m3 + e + a_a * half) + a_b * a_b / (cfg.dead_volume_b_m3 + e + a_b * half)
    };
    k(extra) / k(0.0)
}

fn main() {
    let seed: u64 = std::env::args().nth(1).map_or(1, |s| s.parse().expect("SEED: an integer"));
    let cfg = pipe::rig_config();
    let ts = cfg.ts;
    let healthy = identified(&cfg, &Effects::none(), seed);
    let shift = ModeShift::new(&healthy.arx, ts).expect("the identified ARX has a mode");
    let (w0, z0) = shift.spring().expect("an air spring");
    println!("seed {seed}; the healthy model's air spring {w0:.1} rad/s, ζ = {z0:.2}; 0.5 s-ahead RMS on each volume's step test");
    println!(
        "{:>9} {:>19} {:>13} {:>10} {:>10} {:>10} {:>22} {:>22}",
        "extra m³",
        "own spring (ζ)",
        "mid-stroke",
        "v(2.5 V)",
        "own model",
        "healthy",
        "spring at ωn, ζ kept",
        "spring at (ωn, ζ)"
    );
    for extra in [0.0, 1e-4, 2e-4, 3e-4] {
        let fx = Effects { air_compressibility: (extra > 0.0).then_some(extra), ..Effects::none() };
        let own = identified(&cfg, &fx, seed);
        let own_spring = ModeShift::new(&own.arx, ts).and_then(|s| s.spring()).unwrap_or((f64::NAN, f64::NAN));
        let mut ctrl = Controller::new(&healthy, &pipe::step_controller(&cfg), ts).expect("controller");
        let r = pipe::steps_sized(seed, ts, pipe::STEPS_S, 2.0, pipe::STEP_RANGE_M);
        let mut rig = Rig::new(&cfg, &fx, seed + 1000).expect("rig");
        rig.set_position(r[0]).expect("start position");
        let rec = closed_loop(&mut rig, &mut ctrl, &r);
        let moved = |wn: f64, zeta: f64| {
            let mut m = healthy.clone();
            m.arx = shift.with_spring(wn, zeta).expect("a spring to move");
            (pipe::rms_mm(&m, ts, &rec, K, SKIP), wn, zeta)
        };
        let best = |grid: Vec<(f64, f64)>| {
            grid.par_iter().map(|&(w, z)| moved(w, z)).min_by(|a, b| a.0.total_cmp(&b.0)).unwrap()
        };
        let kept = best((0..=30).map(|i| ((0.4 + 0.02 * i as f64) * w0, z0)).collect());
        let free = best(
            (0..=30)
                .flat_map(|i| (0..=12).map(move |j| ((0.4 + 0.02 * i as f64) * w0, z0 * (0.5 + 0.1 * j as f64))))
                .collect(),
        );
        println!(
            "{:>9.0e} {:>9.1} rad/s ({:.2}) {:>7.1} rad/s {:>6.3} m/s {:>7.2} mm {:>7.2} mm {:>7.2} mm at {:>4.1} rad/s {:>7.2} mm at ({:.1}, {:.2})",
            extra,
            own_spring.0,
            own_spring.1,
            w0 * mid_stroke_stiffness_ratio(&cfg, extra).sqrt(),
            pipe::steady_velocity(&own, ts),
            pipe::rms_mm(&own, ts, &rec, K, SKIP),
            pipe::rms_mm(&healthy, ts, &rec, K, SKIP),
            kept.0,
            kept.1,
            free.0,
            free.1,
            free.2
        );
    }
}
