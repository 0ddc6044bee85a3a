//! Why even a play the `backlash` candidate describes exactly stays hidden on the rig: the
//! closed-loop step test of the richer pipeline (`tests/diagnose_support/rig.rs`) on the rig with
//! `sensor_backlash = W` (a loose sensor coupling: the reading lags the load by up to W/2, the
//! motion is untouched). Then the k-step-ahead RMS of the plain model and of the model with a play
//! of each width (`epa simulate --horizon K`), on the reading; and of the plain model on the true,
//! noise-free load position, a bound no observer of the noisy reading reaches. Last, where the exact play's
//! k-step squared error sits against the plain model's: the coupling in contact at both ends of
//! the prediction window (`in contact`), or crossing the play somewhere in it. And what the exact
//! play predicts when the prediction starts from a given offset of the load behind the reading
//! (its own predictor, written out here): the rig's true offset (an oracle), and two causal
//! estimates of it — "on the face" (the reading moves more than 0.1 mm in a sample: the load
//! is on the face that drags it; otherwise the offset stays) and "…, and moving where the model
//! moves fast" (inside the gap the offset follows the model's own step where that exceeds
//! 20 mm/s); and two that move the offset by the model's noise-free free-run steps instead, as a
//! friction charge's state moves. Backs "Not yet on the rig" in docs/diagnosis-on-the-rig.md.
//!
//! `cargo run --release --example sensor_play -- [SEED] [W_M]`
#[path = "../tests/diagnose_support/rig.rs"]
#[allow(dead_code)]
mod pipe;

use epa::model::augmented::{AugmentedModel, Effect};
use epa::rig::Effects;

/// Samples left out at the start (the predictors' history).
const SKIP: usize = 100;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let seed: u64 = args.first().map_or(1, |s| s.parse().expect("SEED: an integer"));
    let w: f64 = args.get(1).map_or(0.002, |s| s.parse().expect("W_M: the play in m"));
    let cfg = pipe::rig_config();
    let pipeline = pipe::Pipeline::rich(&cfg);
    let effects = Effects { sensor_backlash: (w > 0.0).then_some(w), ..Effects::none() };
    let pipe::Trace { model, u, y, states } = pipe::trace_with(&cfg, &effects, seed, &pipeline);
    let ts = cfg.ts;
    let (u, y) = (&u[..], &y[..]);
    let load: Vec<f64> = states.iter().map(|s| s.x_load).collect();
    let reading: Vec<f64> = states.iter().map(|s| s.y_clean).collect();
    let (load, reading) = (&load[..], &reading[..]);
    let n = y.len();
    let with_play = |play: f64| AugmentedModel {
        base: model.clone(),
        ts,
        effects: if play > 0.0 { vec![Effect::Backlash { play_m: play }] } else { vec![] },
    };
    let rms = |target: &[f64], p: &[f64]| {
        1e3 * ((SKIP..n).map(|t| (target[t] - p[t]).powi(2)).sum::<f64>() / (n - SKIP) as f64).sqrt()
    };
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
            println!(
                "  k = {k}, {name}: {c} samples, squared error plain {:.2} mm², with the exact play {:.2} mm²",
                1e6 * a,
                1e6 * b
            );
        }
    }

    // Predictions from a given offset (load − reading) at the origin's history.
    let y0 = y[0];
    let (na, mem) = (model.arx.na(), model.arx.input_memory());
    let ud: Vec<f64> = u.iter().map(|&v| model.deadzone.apply(v)).collect();
    // The model's step from the piston history ending at t − 1 (the piston = reading + offset).
    let model_step = |off: &[f64], t: usize| {
        let xh: Vec<f64> = (0..na).map(|i| y[t - 1 - i] + off[t - 1 - i] - y0).collect();
        let up: Vec<f64> = (0..mem).map(|i| ud[t - 1 - i]).collect();
        model.arx.next_output(&xh, &up) - xh[0]
    };
    let truth: Vec<f64> = (0..n).map(|t| load[t] - reading[t]).collect();
    let (mut on_face, mut with_model) = (vec![0.0; n], vec![0.0; n]);
    for t in 1..n {
        let d = y[t] - y[t - 1];
        let face = if d > 1e-4 {
            Some(h)
        } else if d < -1e-4 {
            Some(-h)
        } else {
            None
        };
        on_face[t] = face.unwrap_or(on_face[t - 1]);
        with_model[t] = face.unwrap_or_else(|| {
            let step = if t > na + mem { model_step(&with_model, t) } else { 0.0 };
            let moved = if step.abs() > 0.02 * ts { with_model[t - 1] + step } else { with_model[t - 1] };
            moved.clamp(-h, h)
        });
    }
    // The offset moved by the model's own free-run steps (noise-free, like the state of a friction
    // charge), and the same snapped to the face whenever the reading moves.
    let free = with_play(0.0).simulate(u, y[0]);
    let (mut by_free, mut by_free_snap) = (vec![0.0; n], vec![0.0; n]);
    for t in 1..n {
        let step = free[t] - free[t - 1];
        by_free[t] = (by_free[t - 1] + step).clamp(-h, h);
        let d = y[t] - y[t - 1];
        by_free_snap[t] = if d > 1e-4 {
            h
        } else if d < -1e-4 {
            -h
        } else {
            (by_free_snap[t - 1] + step).clamp(-h, h)
        };
    }
    let from_offset = |off: &[f64], k: usize| -> f64 {
        let se: f64 = (SKIP..n)
            .map(|t| {
                let origin = t - k;
                let mut xh: Vec<f64> = (0..na).map(|i| y[origin - i] + off[origin - i] - y0).collect();
                let mut b = y[origin] - y0;
                for s in 0..k {
                    let up: Vec<f64> = (0..mem).map(|i| ud[origin - i + s]).collect();
                    let xn = model.arx.next_output(&xh, &up);
                    xh.insert(0, xn);
                    xh.truncate(na);
                    b = b.clamp(xn - h, xn + h);
                }
                (y[t] - y0 - b).powi(2)
            })
            .sum();
        1e3 * (se / (n - SKIP) as f64).sqrt()
    };
    let off_err =
        |off: &[f64]| 1e3 * ((SKIP..n).map(|t| (off[t] - truth[t]).powi(2)).sum::<f64>() / (n - SKIP) as f64).sqrt();
    for (name, off) in [
        ("the true offset", &truth),
        ("on the face", &on_face),
        ("on the face, and moving where the model moves fast", &with_model),
        ("the free run's steps", &by_free),
        ("the free run's steps, on the face when the reading moves", &by_free_snap),
    ] {
        let mut line = format!("  from {name} (its RMS error {:.3} mm):", off_err(off));
        for k in [1usize, 5, 10, 20, 50] {
            line += &format!("  k = {k} {:.3}", from_offset(off, k));
        }
        println!("{line}");
    }
}
