//! The rig's extend/retract velocity ratio at steady speed, against the valve command, beside the
//! ratio of the given models. A dead zone with two slopes tends to one ratio as the valve opens;
//! the rig's falls. This is the physics behind the direction asymmetry that a step test driven
//! harder than the identification names (README, "When the rig disagrees with the model"). The
//! velocity is taken mid-stroke at steady speed; `valve_characteristic` takes it 0.3–0.6 s after
//! the start, where the slow commands are still in their start transient.
//!
//! `cargo run --release --example direction_ratio -- [--seals] [MODEL.json …]`
//! (`--seals`: the proofs' seals-only rig, 100 N·s/m, instead of the default rig)
use std::path::Path;

use epa::model::augmented::AugmentedModel;
use epa::model::ModelFile;
use epa::rig::{Effects, Rig, RigConfig};

/// Open loop at a constant command from near the far end: the mean velocity over the middle 20 %
/// of the stroke (reached at steady speed), m/s.
fn rig_velocity(cfg: &RigConfig, u: f64) -> f64 {
    let mut rig = Rig::new(cfg, &Effects::none(), 7).expect("the default rig");
    rig.set_position(0.5 * cfg.stroke_m - u.signum() * 0.4 * cfg.stroke_m).expect("start position");
    let y = rig.run_open_loop(&[u; 400]);
    let mid: Vec<usize> = (1..y.len()).filter(|&k| (y[k] - 0.5 * cfg.stroke_m).abs() < 0.1 * cfg.stroke_m).collect();
    let (a, b) = (mid[0], mid[mid.len() - 1]);
    (y[b] - y[a]) / ((b - a) as f64 * cfg.ts)
}

/// The model's steady velocity at a constant command, m/s.
fn model_velocity(m: &ModelFile, u: f64) -> f64 {
    let y = AugmentedModel { base: m.hammerstein(), ts: m.ts, effects: vec![] }.simulate(&[u; 200], 0.0);
    (y[199] - y[139]) / (60.0 * m.ts)
}

fn main() {
    let mut files: Vec<String> = std::env::args().skip(1).collect();
    let seals = files.first().is_some_and(|a| a == "--seals");
    if seals {
        files.remove(0);
    }
    let cfg = if seals { RigConfig { viscous_n_s_per_m: 100.0, ..RigConfig::default() } } else { RigConfig::default() };
    let models: Vec<ModelFile> =
        files.iter().map(|f| ModelFile::load(Path::new(f)).unwrap_or_else(|e| panic!("{f}: {e}"))).collect();
    print!("{:>7} {:>22}", "u", "rig extend/retract");
    for f in &files {
        print!(" {:>30}", f);
    }
    println!();
    for u in [1.5, 2.0, 2.5, 3.0, 4.0] {
        let (ext, ret) = (rig_velocity(&cfg, u), -rig_velocity(&cfg, -u));
        print!("±{u:>4.1} V {ext:>6.3}/{ret:.3} m/s {:>5.2}", ext / ret);
        for m in &models {
            let (me, mr) = (model_velocity(m, u), -model_velocity(m, -u));
            print!("   {me:>6.3}/{mr:.3} m/s ratio {:>5.2}", me / mr);
        }
        println!();
    }
}
