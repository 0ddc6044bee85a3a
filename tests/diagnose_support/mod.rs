//! Synthetic closed-loop step tests from augmented Hammerstein "truth" models, for the diagnosis
//! tests (stand-in until the physics rig, identification and control land on main).
#![allow(dead_code)]

use epa::model::augmented::{AugmentedModel, AugmentedSim, Effect};
use epa::model::Plant;
use epa::model::{Arx, DeadZone, Hammerstein};
use epa::recording::Recording;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

pub const TS: f64 = 0.01;
pub const U_MAX: f64 = 5.0;
pub const NOISE: f64 = 2e-5;

/// The steady velocity of [`truth_base`] per unit of dead-zone output (m/s per V).
pub const TRUTH_VELOCITY_GAIN: f64 = 0.06;

/// A pneumatic-like plant: dead-zone, velocity lag 60 ms, 0.06 m/s per V.
pub fn truth_base() -> Hammerstein {
    let p: f64 = (-TS / 0.06).exp();
    let k = TRUTH_VELOCITY_GAIN;
    let g = (1.0 - p) * k * TS;
    Hammerstein::new(
        DeadZone::new(-0.9, 0.7, 0.95, 1.05).unwrap(),
        Arx::new(vec![-(1.0 + p), p], vec![0.6 * g, 0.4 * g], 1).unwrap(),
    )
    .unwrap()
}

/// Step levels (m) of both signs, each held `hold` s, drawn from the seed.
pub fn step_reference(seed: u64, duration: f64, hold: f64) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n = (duration / TS).round() as usize;
    let per = (hold / TS).round() as usize;
    let mut level = 0.10;
    let mut r = Vec::with_capacity(n);
    for k in 0..n {
        if k % per == 0 && k > 0 {
            let mag = rng.gen_range(0.02..0.08);
            let up = if level > 0.16 {
                false
            } else if level < 0.04 {
                true
            } else {
                rng.gen_bool(0.5)
            };
            level += if up { mag } else { -mag };
        }
        r.push(level);
    }
    r
}

/// Closed loop: P control with a dead-zone-offset feed-forward (outside a 0.3 mm band), |u| ≤ U_MAX,
/// Gauss-Seidel timing, white sensor noise.
pub fn closed_loop(truth: &AugmentedModel, r: &[f64], seed: u64) -> Recording {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed);
    let noise = Normal::new(0.0, NOISE).unwrap();
    let n = r.len();
    let mut u = Vec::with_capacity(n);
    let mut y = Vec::with_capacity(n);
    let kp = 8.0 / TRUTH_VELOCITY_GAIN;
    let dz = truth.base.deadzone;
    let y0 = r[0];
    let mut sim = AugmentedSim::new(truth, y0);
    for &rk in r {
        let ym = sim.output() + noise.sample(&mut rng);
        let e = rk - ym;
        let mut uk = kp * e;
        if e.abs() > 3e-4 {
            uk += if e > 0.0 { dz.b_r } else { dz.b_l };
        }
        let uk = uk.clamp(-U_MAX, U_MAX);
        u.push(uk);
        y.push(ym);
        sim.step(uk);
    }
    Recording::from_samples(TS, Some(r.to_vec()), u, y)
}

pub fn truth(effects: Vec<Effect>) -> AugmentedModel {
    AugmentedModel::new(truth_base(), TS, effects).unwrap()
}

pub mod rig;
