//! The default rig's extend/retract velocity ratio against the valve command, beside the ratio of
//! the given models: a dead zone with two slopes holds one ratio at every opening, the rig's falls
//! as the valve opens. Behind README's note on the direction asymmetry a step test driven harder
//! than the identification names ("When the rig disagrees with the model").
//!
//! `cargo run --release --example direction_ratio -- [MODEL.json …]`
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
    let cfg = RigConfig::default();
    let files: Vec<String> = std::env::args().skip(1).collect();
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
