//! The native closed loop and step references.

use super::Controller;
use crate::model::Plant;
use crate::recording::Recording;

/// Run the native closed loop over the reference samples `r` (Gauss-Seidel timing, DESIGN.md §4):
/// at each k: `y = plant.output()` (y(t_k)); `u = ctrl.step(r[k], y)` (u(t_k), direct
/// feedthrough); record `(t_k = k·Ts, r[k], u, y)`; `plant.step(u)` (u held over [t_k, t_k+Ts)).
/// A Gauss-Seidel FMU master (get plant y → set controller y → get controller u → set plant u →
/// doStep both) reproduces this sample for sample. Ts is the controller's; the plant is expected
/// to run at the same period.
pub fn closed_loop(plant: &mut dyn Plant, ctrl: &mut Controller, r: &[f64]) -> Recording {
    let mut u = Vec::with_capacity(r.len());
    let mut y = Vec::with_capacity(r.len());
    for &rk in r {
        let yk = plant.output();
        let uk = ctrl.step(rk, yk);
        u.push(uk);
        y.push(yk);
        plant.step(uk);
    }
    Recording::from_samples(ctrl.ts(), Some(r.to_vec()), u, y)
}

/// A step reference sampled at `ts`: `y0` for t < t_step, `y0 + d` from the sample at t_step on,
/// `round(duration/ts)` samples in all (times k·ts). All in s and m.
pub fn step_reference(ts: f64, y0: f64, d: f64, t_step: f64, duration: f64) -> Vec<f64> {
    let n = (duration / ts).round().max(0.0) as usize;
    let k_step = (t_step / ts).round().max(0.0) as usize;
    (0..n).map(|k| if k < k_step { y0 } else { y0 + d }).collect()
}

/// Random steps for a diagnosis step test: from mid-stroke, every `hold` s a step of a size drawn
/// from `sizes` (m), up or down at random, turned back towards the middle once the level leaves
/// the central 36 % of the stroke, so levels stay inside mid ± (18 % of the stroke + the largest
/// size). Many moves of both directions and several sizes are what a diagnosis needs (a few
/// steps and long holds excite too little to tell the candidates apart). Reproducible per `seed`.
/// The diagnosis proofs' reference (30–120 mm every 2 s on the 0.5 m stroke, `tests/diagnose_rig.rs`).
pub fn random_steps(seed: u64, ts: f64, duration: f64, hold: f64, sizes: (f64, f64), stroke: f64) -> Vec<f64> {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed.wrapping_mul(7919) ^ 0xabc);
    let n = (duration / ts).round().max(0.0) as usize;
    let per = ((hold / ts).round() as usize).max(1);
    let mid = 0.5 * stroke;
    let (lo, hi) = (mid - 0.18 * stroke, mid + 0.18 * stroke);
    let mut level = mid;
    let mut r = Vec::with_capacity(n);
    for k in 0..n {
        if k % per == 0 && k > 0 {
            // One size when the range is empty (`gen_range` would panic on it).
            let size = if sizes.1 > sizes.0 { rng.gen_range(sizes.0..sizes.1) } else { sizes.0 };
            let up = if level > hi {
                false
            } else if level < lo {
                true
            } else {
                rng.gen_bool(0.5)
            };
            level += if up { size } else { -size };
        }
        r.push(level);
    }
    r
}
