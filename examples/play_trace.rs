//! Why backlash stays hidden on the rig: what the play does to the sensed load, and how much a
//! model that knew the play exactly could gain. The closed-loop step test of the richer pipeline
//! (`tests/diagnose_support/rig.rs`) on the rig with `backlash = W`, recording the rig's true gap
//! (load − piston). Then the plain model's 0.5 s-ahead RMS (`epa simulate --horizon 50`) on the
//! measured load and on the piston itself: if the piston were as predictable as the clean rig, a
//! play candidate (piston model + gap) could win back the difference. `W_M = 0` gives the clean rig.
//! Backs "Not yet on the rig" in docs/diagnosis-on-the-rig.md.
//!
//! `cargo run --release --example play_trace -- [SEED] [W_M]`
#[path = "../tests/diagnose_support/rig.rs"]
#[allow(dead_code)]
mod pipe;

use epa::model::augmented::AugmentedModel;
use epa::rig::Effects;

const K: usize = 50;
const SKIP: usize = 100;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let seed: u64 = args.first().map_or(1, |s| s.parse().expect("SEED: an integer"));
    let w: f64 = args.get(1).map_or(0.006, |s| s.parse().expect("W_M: the play in m"));
    let cfg = pipe::rig_config();
    let pipeline = pipe::Pipeline::rich(&cfg);
    let effects = Effects { backlash: (w > 0.0).then_some(w), ..Effects::none() };
    let pipe::Trace { model, u, y, states } = pipe::trace_with(&cfg, &effects, seed, &pipeline);
    let ts = cfg.ts;
    let (u, y) = (&u[..], &y[..]);
    let piston: Vec<f64> = states.iter().map(|s| s.x).collect();
    let gap: Vec<f64> = states.iter().map(|s| s.x_load - s.x).collect();
    let v: Vec<f64> = states.iter().map(|s| s.v).collect();
    let n = y.len();
    let h = 0.5 * w;
    let share = |f: &dyn Fn(f64) -> bool| 100.0 * gap.iter().filter(|&&g| f(g)).count() as f64 / n as f64;
    println!(
        "seed {seed}, play {:.1} mm: the load rests on the front face {:.0} % of the time, on the back face {:.0} %, \
         inside the gap {:.0} %",
        1e3 * w,
        share(&|g| g > h - 1e-5),
        share(&|g| g < -h + 1e-5),
        share(&|g| g.abs() <= h - 1e-5)
    );
    // While the piston accelerates or brakes hard, which face carries the load?
    let (mut hard, mut braked_by_the_far_face) = (0, 0);
    for k in 1..n {
        let a = (v[k] - v[k - 1]) / ts;
        if a.abs() > 1.0 && gap[k].abs() > h - 1e-5 {
            hard += 1;
            braked_by_the_far_face += usize::from(gap[k].signum() == -a.signum());
        }
    }
    println!(
        "in contact at |piston acceleration| > 1 m/s²: the load sits on the face that pushes it along the \
         acceleration {:.0} % of the time ({hard} samples)",
        100.0 * braked_by_the_far_face as f64 / hard.max(1) as f64
    );
    let plain = AugmentedModel { base: model, ts, effects: vec![] };
    let rms = |target: &[f64]| {
        let p = plain.predict(u, target, K);
        1e3 * ((SKIP..n).map(|k| (target[k] - p[k]).powi(2)).sum::<f64>() / (n - SKIP) as f64).sqrt()
    };
    println!("plain model, 0.5 s-ahead RMS: the measured load {:.2} mm, the piston {:.2} mm", rms(y), rms(&piston));
}
