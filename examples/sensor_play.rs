//! Why even a play the `backlash` candidate describes exactly stays hidden on the rig: the
//! closed-loop step test of the richer pipeline (`tests/diagnose_support/rig.rs`) on the rig with
//! `sensor_backlash = W` (a loose sensor coupling: the reading lags the load by up to W/2, the
//! motion is untouched). Then the k-step-ahead RMS of the plain model and of the model with a play
//! of each width (`epa simulate --horizon K`), on the reading; and of the plain model on the true,
//! noise-free load position, a bound no observer of the noisy reading reaches. Last, where the exact play's
//! k-step squared error sits against the plain model's: the coupling in contact at both ends of
//! the prediction window (`in contact`), or crossing the play somewhere in it. Backs README's
//! "Not yet on the rig".
//!
//! `cargo run --release --example sensor_play -- [SEED] [W_M]`
#[path = "../tests/diagnose_support/rig.rs"]
#[allow(dead_code)]
mod pipe;

use epa::control::Controller;
use epa::model::augmented::{AugmentedModel, Effect};
use epa::model::Plant;
use epa::rig::{Effects, Rig};

/// Samples left out at the start (the predictors' history).
const SKIP: usize = 100;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let seed: u64 = args.first().map_or(1, |s| s.parse().expect("SEED: an integer"));
    let w: f64 = args.get(1).map_or(0.002, |s| s.parse().expect("W_M: the play in m"));
    let cfg = pipe::rig_config();
    let pipeline = pipe::Pipeline::rich(&cfg);
    let model = pipe::record_with(&cfg, &Effects::none(), seed, &pipeline).model.hammerstein();
    let ts = cfg.ts;
    let mut ctrl = Controller::new(&model, &pipeline.step_controller, ts).expect("controller");
    let r = pipe::steps_sized(seed, ts, pipe::STEPS_S + pipeline.warmup_s, 2.0, pipeline.step_range_m);
    let effects = Effects { sensor_backlash: (w > 0.0).then_some(w), ..Effects::none() };
    let mut rig = Rig::new(&cfg, &effects, seed + 1000).expect("rig");
    rig.set_position(r[0]).expect("start position");
    let (mut u, mut y, mut load, mut reading) = (vec![], vec![], vec![], vec![]);
    for &rk in &r {
        let (yk, s) = (rig.output(), rig.state());
        let uk = ctrl.step(rk, yk);
        u.push(uk);
        y.push(yk);
        load.push(s.x_load);
        reading.push(s.y_clean);
        rig.step(uk);
    }
    let k0 = (pipeline.warmup_s / ts).round() as usize;
    let (u, y, load, reading) = (&u[k0..], &y[k0..], &load[k0..], &reading[k0..]);
    let n = y.len();
    let with_play = |play: f64| AugmentedModel {
        base: model.clone(),
        ts,
        effects: if play > 0.0 { vec![Effect::Backlash { play_m: play }] } else { vec![] },
    };
    let rms = |target: &[f64], p: &[f64]| 1e3 * ((SKIP..n).map(|t| (target[t] - p[t]).powi(2)).sum::<f64>() / (n - SKIP) as f64).sqrt();
    println!("seed {seed}, sensor play {:.1} mm: k-step-ahead RMS (mm) on the reading", 1e3 * w);
    let plays = [0.0, 0.5e-3, 1e-3, 2e-3, 3e-3];
    for k in [1usize, 5, 10, 20, 50] {
        let mut line = format!("  k = {k:>2}:");
        for &play in &plays {
            line += &format!("  play {:.1} mm {:.3}", 1e3 * play, rms(y, &with_play(play).predict(u, y, k)));
        }
        line += &format!("  | plain on the true load {:.3}", rms(load, &with_play(0.0).predict(u, load, k)));
        println!("{line}");
    }
    let h = 0.5 * w;
    let in_contact = |t: usize| (reading[t] - load[t]).abs() > h - 1e-6;
    for k in [1usize, 5] {
        let plain = with_play(0.0).predict(u, y, k);
        let exact = with_play(w).predict(u, y, k);
        // (samples, plain, exact) in contact at both ends of the window, and crossing.
        let mut sums = [(0usize, 0.0, 0.0); 2];
        for t in SKIP..n {
            let s = &mut sums[usize::from(!(in_contact(t - k) && in_contact(t)))];
            s.0 += 1;
            s.1 += (y[t] - plain[t]).powi(2);
            s.2 += (y[t] - exact[t]).powi(2);
        }
        for (name, (c, a, b)) in ["in contact", "crossing"].iter().zip(sums) {
            println!("  k = {k}, {name}: {c} samples, squared error plain {:.2} mm², with the exact play {:.2} mm²", 1e6 * a, 1e6 * b);
        }
    }
}
