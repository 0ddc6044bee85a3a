//! Particle swarm optimisation (global-best topology), seeded and reproducible.
//!
//! Reproducibility: every random number is drawn from one ChaCha8 stream in a fixed order
//! (initialisation, then per iteration: particle by particle, dimension by dimension). Only the cost
//! evaluations run in parallel (rayon, order-preserving collect), and the personal/global bests are
//! updated sequentially afterwards, so the result is bit-identical for any thread count.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use super::IdentError;

/// What happens to a particle that leaves the box.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Boundary {
    /// Put it on the wall and zero that velocity component (absorbing wall).
    Clamp,
    /// Mirror it back inside and reverse that velocity component.
    Reflect,
}

/// Largest swarm [`PsoConfig`] accepts.
pub const MAX_PARTICLES: usize = 100_000;
/// Most iterations [`PsoConfig`] accepts.
pub const MAX_ITERATIONS: usize = 1_000_000;

/// PSO settings. Defaults: 30 particles × 100 iterations, w = 0.7298, c1 = c2 = 1.49618 (Clerc and
/// Kennedy's constriction coefficients, a well-tested standard), velocity limited to 20 % of each
/// range, reflecting walls.
#[derive(Clone, Debug)]
pub struct PsoConfig {
    pub particles: usize,
    pub iterations: usize,
    /// Inertia weight w.
    pub inertia: f64,
    /// Cognitive (personal-best) coefficient c1.
    pub c1: f64,
    /// Social (global-best) coefficient c2.
    pub c2: f64,
    /// Velocity limit as a fraction of each dimension's range.
    pub max_velocity_fraction: f64,
    pub boundary: Boundary,
    pub seed: u64,
    /// Evaluate the swarm's costs on the rayon pool (results do not depend on it).
    pub parallel: bool,
}

impl Default for PsoConfig {
    fn default() -> Self {
        PsoConfig {
            particles: 30,
            iterations: 100,
            inertia: 0.7298,
            c1: 1.49618,
            c2: 1.49618,
            max_velocity_fraction: 0.2,
            boundary: Boundary::Reflect,
            seed: 1,
            parallel: true,
        }
    }
}

/// Outcome of a PSO run.
#[derive(Clone, Debug, PartialEq)]
pub struct PsoResult {
    /// Best position found.
    pub best: Vec<f64>,
    /// Its cost.
    pub best_cost: f64,
    /// Best cost after initialisation and after each iteration (`iterations + 1` entries).
    pub history: Vec<f64>,
    /// Number of cost evaluations.
    pub evaluations: usize,
}

impl PsoConfig {
    fn validate(&self, bounds: &[(f64, f64)]) -> Result<(), IdentError> {
        if bounds.is_empty() {
            return Err(IdentError::Config("PSO needs at least one dimension".into()));
        }
        for (i, &(lo, hi)) in bounds.iter().enumerate() {
            // The width too must be finite: velocities and the random draws are taken over it.
            if !(lo.is_finite() && hi.is_finite() && lo < hi && (hi - lo).is_finite()) {
                return Err(IdentError::Config(format!(
                    "PSO bounds of dimension {i} are not a finite interval lo < hi of finite width: [{lo}, {hi}]"
                )));
            }
        }
        if self.particles < 2 {
            return Err(IdentError::Config(format!("PSO needs at least 2 particles (got {})", self.particles)));
        }
        // A swarm or a run this large is a typo, not a search: refuse it before allocating it.
        if self.particles > MAX_PARTICLES || self.iterations > MAX_ITERATIONS {
            return Err(IdentError::Config(format!(
                "PSO size {} particles × {} iterations exceeds {MAX_PARTICLES} × {MAX_ITERATIONS}",
                self.particles, self.iterations
            )));
        }
        let coef = [("inertia w", self.inertia), ("c1", self.c1), ("c2", self.c2)];
        for (name, v) in coef {
            if !(v.is_finite() && v >= 0.0) {
                return Err(IdentError::Config(format!("PSO {name} must be finite and ≥ 0 (got {v})")));
            }
        }
        if !(self.max_velocity_fraction > 0.0 && self.max_velocity_fraction.is_finite()) {
            return Err(IdentError::Config(format!(
                "PSO velocity limit fraction must be positive (got {})",
                self.max_velocity_fraction
            )));
        }
        // Initial velocities are drawn over ±fraction·width: that range must be finite too.
        for (i, &(lo, hi)) in bounds.iter().enumerate() {
            if !(2.0 * self.max_velocity_fraction * (hi - lo)).is_finite() {
                return Err(IdentError::Config(format!(
                    "PSO velocity limit {} × the width of dimension {i} ([{lo}, {hi}]) overflows",
                    self.max_velocity_fraction
                )));
            }
        }
        Ok(())
    }
}

/// Minimise `cost` over the box `bounds` (`(lo, hi)` per dimension). A cost of NaN counts as +∞.
/// `initial` positions (clamped into the box) replace the first random particles, e.g. a guess.
pub fn minimise<F>(
    cost: F,
    bounds: &[(f64, f64)],
    initial: &[Vec<f64>],
    cfg: &PsoConfig,
) -> Result<PsoResult, IdentError>
where
    F: Fn(&[f64]) -> f64 + Sync,
{
    cfg.validate(bounds)?;
    let d = bounds.len();
    let np = cfg.particles;
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let vmax: Vec<f64> = bounds.iter().map(|(lo, hi)| cfg.max_velocity_fraction * (hi - lo)).collect();

    let mut x: Vec<Vec<f64>> =
        (0..np).map(|_| bounds.iter().map(|&(lo, hi)| rng.gen_range(lo..=hi)).collect()).collect();
    let mut v: Vec<Vec<f64>> = (0..np).map(|_| vmax.iter().map(|&vm| rng.gen_range(-vm..=vm)).collect()).collect();
    for (xi, guess) in x.iter_mut().zip(initial) {
        if guess.len() != d {
            return Err(IdentError::Config(format!("PSO initial guess has {} entries, expected {d}", guess.len())));
        }
        for ((xj, &gj), &(lo, hi)) in xi.iter_mut().zip(guess).zip(bounds) {
            *xj = gj.clamp(lo, hi);
        }
    }

    let eval = |xs: &[Vec<f64>]| -> Vec<f64> {
        let f = |p: &Vec<f64>| {
            let c = cost(p);
            if c.is_nan() {
                f64::INFINITY
            } else {
                c
            }
        };
        if cfg.parallel {
            xs.par_iter().map(f).collect()
        } else {
            xs.iter().map(f).collect()
        }
    };

    let mut pbest = x.clone();
    let mut pcost = eval(&x);
    let mut evaluations = np;
    let mut g = argmin(&pcost);
    let mut history = Vec::with_capacity(cfg.iterations + 1);
    history.push(pcost[g]);

    for _ in 0..cfg.iterations {
        let gbest = pbest[g].clone();
        for i in 0..np {
            for j in 0..d {
                let r1: f64 = rng.gen();
                let r2: f64 = rng.gen();
                let mut vj =
                    cfg.inertia * v[i][j] + cfg.c1 * r1 * (pbest[i][j] - x[i][j]) + cfg.c2 * r2 * (gbest[j] - x[i][j]);
                vj = vj.clamp(-vmax[j], vmax[j]);
                let (xj, vj) = keep_inside(x[i][j] + vj, vj, bounds[j], cfg.boundary);
                x[i][j] = xj;
                v[i][j] = vj;
            }
        }
        let c = eval(&x);
        evaluations += np;
        for i in 0..np {
            if c[i] < pcost[i] {
                pcost[i] = c[i];
                pbest[i].clone_from(&x[i]);
            }
        }
        g = argmin(&pcost);
        history.push(pcost[g]);
    }
    Ok(PsoResult { best: pbest[g].clone(), best_cost: pcost[g], history, evaluations })
}

/// Index of the smallest cost; ties go to the lowest index (deterministic).
fn argmin(c: &[f64]) -> usize {
    let mut k = 0;
    for (i, &ci) in c.iter().enumerate() {
        if ci < c[k] {
            k = i;
        }
    }
    k
}

fn keep_inside(x: f64, v: f64, (lo, hi): (f64, f64), b: Boundary) -> (f64, f64) {
    if (lo..=hi).contains(&x) {
        return (x, v);
    }
    match b {
        Boundary::Clamp => (x.clamp(lo, hi), 0.0),
        Boundary::Reflect => {
            // The velocity limit keeps |v| below the range, so one mirror brings x back inside;
            // the clamp guards against rounding.
            let xr = if x < lo { 2.0 * lo - x } else { 2.0 * hi - x };
            (xr.clamp(lo, hi), -v)
        }
    }
}
