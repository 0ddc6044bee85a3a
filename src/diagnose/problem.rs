//! The fitting problem of a diagnosis: the recording split into fit and validation samples, the
//! k-step-ahead criterion, and the model stages (the given model plus effects, with the ARX gain,
//! or with the whole ARX, re-fitted for them).

use super::candidates::{Candidate, Context};
use super::search::polish;
use crate::ident::{minimise, PsoConfig};
use crate::model::augmented::{AugmentedModel, Effect};
use crate::model::Hammerstein;

/// The ARX gain is re-fitted within this factor of the stage's gain.
const GAIN_RANGE: f64 = 1.5;

/// The data and the split the fitting works on.
pub struct Problem<'a> {
    pub u: &'a [f64],
    pub y: &'a [f64],
    /// What the criterion's observer sees: `y` smoothed (centred, ±`lag` samples), so that no
    /// candidate can win by filtering measurement noise out of the prediction's initial state.
    pub y_obs: Vec<f64>,
    /// The smoothing half-width; the criterion predicts `k + lag` ahead from the smoothed state, so
    /// it uses no sample after t − k.
    pub lag: usize,
    pub ts: f64,
    /// The model as given.
    pub base: Hammerstein,
    /// Criterion horizon in samples.
    pub k: usize,
    /// Fit-segment samples (sub-sampled: neighbouring k-step residuals are nearly equal).
    pub fit_idx: Vec<usize>,
    /// All fit-segment samples (the rows of the ARX re-fit).
    pub fit_rows: Vec<usize>,
    /// Validation-segment samples (all).
    pub val_idx: Vec<usize>,
    pub ctx: Context,
    pub seed: u64,
    /// Effects the given model already has (kept; not candidates again).
    pub initial: Vec<Effect>,
    /// Re-fit the ARX by least squares on the fit blocks for every candidate (with the effect in
    /// place) instead of keeping the given ARX; decided by [`Problem::choose_refit`].
    pub refit: bool,
}

/// Split a flat parameter vector back into the fitted effects' vectors.
fn unflatten(fitted: &[(Candidate, Vec<f64>)], x: &[f64]) -> Vec<(Candidate, Vec<f64>)> {
    let mut at = 0;
    fitted
        .iter()
        .map(|(c, _)| {
            let n = c.params.len();
            at += n;
            (c.clone(), x[at - n..at].to_vec())
        })
        .collect()
}

/// Whether the k-step prediction is affine in the ARX gain with this effect: true when the effect
/// acts on the input side or adds to the output, false when it depends on the simulated motion.
fn affine_in_gain(e: &Effect) -> bool {
    !matches!(e, Effect::CoulombFriction { .. } | Effect::Backlash { .. } | Effect::EndStop { .. })
}

/// A model stage: the effects so far and the ARX gain factor re-fitted with them.
#[derive(Clone, Debug)]
pub struct Stage {
    pub effects: Vec<Effect>,
    pub gain: f64,
    /// The effects found so far, as (candidate, parameter vector); `effects` = initial ++ these.
    pub fitted: Vec<(Candidate, Vec<f64>)>,
    /// A fixed Hammerstein part (the model as given), overriding the re-fit.
    pub fixed_base: Option<Hammerstein>,
}

impl Stage {
    pub fn plain(effects: Vec<Effect>, gain: f64) -> Self {
        Stage { effects, gain, fitted: vec![], fixed_base: None }
    }

    /// The model exactly as given (no re-fit, gain 1).
    pub fn given(base: Hammerstein, effects: Vec<Effect>) -> Self {
        Stage { effects, gain: 1.0, fitted: vec![], fixed_base: Some(base) }
    }
}

impl Problem<'_> {
    /// The Hammerstein part for `effects`: the given model, or with `refit` its ARX re-fitted by
    /// least squares on the fit blocks with the effects in place (separable: the effect's few
    /// parameters by PSO, the ARX in closed form). Falls back to the given ARX if the regression is
    /// degenerate. A given integrator (A(1) = 0, the identification's default) stays one: a free
    /// A(1) would fit a weak spring the cylinder does not have (`crate::ident::separable`).
    pub fn base_for(&self, effects: &[Effect]) -> Hammerstein {
        if !self.refit {
            return self.base.clone();
        }
        let probe = AugmentedModel { base: self.base.clone(), ts: self.ts, effects: effects.to_vec() };
        let (x, ud) = probe.arx_data(self.u, self.y);
        let arx = &self.base.arx;
        let (na, nb, nk) = (arx.na(), arx.nb(), arx.nk);
        let start = na.max(nk + nb - 1);
        let rows: Vec<usize> = self.fit_rows.iter().copied().filter(|&t| t >= start).collect();
        if rows.len() < 4 * (na + nb) {
            return self.base.clone();
        }
        // With A(1) = 0, a_na = −1 − Σ a_j (j < na), so x(t) − x(t−na) regresses on
        // −(x(t−j) − x(t−na)) for j < na and the B columns.
        // 1e-9: a model file rounded by hand stays an integrator.
        let integrator = (1.0 + arx.a.iter().sum::<f64>()).abs() < 1e-9;
        let free_a = if integrator { na - 1 } else { na };
        let anchor = |t: usize| if integrator { x[t - na] } else { 0.0 };
        let phi = nalgebra::DMatrix::from_fn(rows.len(), free_a + nb, |r, j| {
            let t = rows[r];
            if j < free_a {
                -(x[t - 1 - j] - anchor(t))
            } else {
                ud[t - nk - (j - free_a)]
            }
        });
        let target = nalgebra::DVector::from_iterator(rows.len(), rows.iter().map(|&t| x[t] - anchor(t)));
        match crate::ident::lstsq(&phi, &target) {
            Ok(theta) if theta.iter().all(|v| v.is_finite()) => {
                let mut m = self.base.clone();
                m.arx.a = theta.iter().take(free_a).copied().collect();
                if integrator {
                    m.arx.a.push(-1.0 - m.arx.a.iter().sum::<f64>());
                }
                m.arx.b = theta.iter().skip(free_a).copied().collect();
                if m.arx.validate().is_ok() {
                    m
                } else {
                    self.base.clone()
                }
            }
            _ => self.base.clone(),
        }
    }

    /// The augmented model on `base` (gain applied to B). Bounds keep effects valid, so no
    /// validation here: this runs inside the optimiser.
    pub fn model_on(&self, base: &Hammerstein, gain: f64, effects: &[Effect]) -> AugmentedModel {
        let mut base = base.clone();
        base.arx.b.iter_mut().for_each(|b| *b *= gain);
        AugmentedModel { base, ts: self.ts, effects: effects.to_vec() }
    }

    /// The augmented model of `effects` with `gain` on the base they imply.
    pub fn model(&self, gain: f64, effects: &[Effect]) -> AugmentedModel {
        self.model_on(&self.base_for(effects), gain, effects)
    }

    pub fn stage_model(&self, s: &Stage) -> AugmentedModel {
        match &s.fixed_base {
            Some(b) => self.model_on(b, s.gain, &s.effects),
            None => self.model(s.gain, &s.effects),
        }
    }

    /// Whether to re-fit the ARX for every candidate: yes when the re-fitted model (no effect)
    /// predicts the fit blocks better than the given one (the model's parameters are off for this
    /// recording; then an effect must beat the re-fitted model, not a stale one).
    pub fn choose_refit(&mut self) {
        self.refit = false;
        let (_, keep) = self.best_gain(&self.initial.clone(), 1.0, &self.fit_idx);
        self.refit = true;
        let (_, refit) = self.best_gain(&self.initial.clone(), 1.0, &self.fit_idx);
        self.refit = refit < keep;
    }

    /// The criterion's prediction at `idx` (see `y_obs`).
    pub fn predict_at(&self, m: &AugmentedModel, idx: &[usize]) -> Vec<f64> {
        m.predict_at(self.u, &self.y_obs, self.k + self.lag, idx)
    }

    /// Sum of squared criterion residuals at `idx`.
    pub fn sse(&self, m: &AugmentedModel, idx: &[usize]) -> f64 {
        let p = self.predict_at(m, idx);
        idx.iter().zip(p).map(|(&i, v)| (self.y[i] - v).powi(2)).sum()
    }

    /// The best ARX gain factor for `effects` on `idx`, near `g0`, and its SSE. The k-step prediction
    /// is affine in the gain when the effects act on the input side (exactly) and nearly so otherwise:
    /// two predictions give the least-squares gain in closed form, a third the honest SSE there.
    pub fn best_gain(&self, effects: &[Effect], g0: f64, idx: &[usize]) -> (f64, f64) {
        let base = self.base_for(effects);
        let affine = effects.iter().all(affine_in_gain);
        // One secant (Gauss-Newton) step from g: the least-squares gain if the prediction were
        // affine in it, plus the SSE at g.
        let step = |g: f64| {
            let h = 0.05 * g;
            let ya = self.predict_at(&self.model_on(&base, g, effects), idx);
            let yb = self.predict_at(&self.model_on(&base, g + h, effects), idx);
            let (mut num, mut den) = (0.0, 0.0);
            for ((&i, a), b) in idx.iter().zip(&ya).zip(&yb) {
                let d = b - a;
                num += (self.y[i] - a) * d;
                den += d * d;
            }
            let next = if den > 0.0 { (g + h * num / den).clamp(g0 / GAIN_RANGE, g0 * GAIN_RANGE) } else { g };
            let sse_g: f64 = idx.iter().zip(&ya).map(|(&i, a)| (self.y[i] - a).powi(2)).sum();
            let t = (next - g) / h;
            let sse_affine: f64 =
                idx.iter().zip(&ya).zip(&yb).map(|((&i, a), b)| (self.y[i] - a - t * (b - a)).powi(2)).sum();
            (next, sse_g, sse_affine)
        };
        let (g1, sse0, sse1_affine) = step(g0);
        if affine {
            // Exact: the prediction at g1 is the affine combination of the two.
            return if sse1_affine <= sse0 { (g1, sse1_affine) } else { (g0, sse0) };
        }
        // Depends on the motion (friction, play, stops): a second step from g1, then the best seen.
        let (g2, sse1, _) = step(g1);
        let sse2 = self.sse(&self.model_on(&base, g2, effects), idx);
        [(g0, sse0), (g1, sse1), (g2, sse2)].into_iter().min_by(|a, b| a.1.total_cmp(&b.1)).unwrap()
    }

    /// The model as given with only its gain re-fitted (the null hypothesis: no missing physics).
    pub fn null_stage(&self) -> Stage {
        // Two passes of the affine gain step (the second polishes a non-affine remainder).
        let (g1, _) = self.best_gain(&self.initial, 1.0, &self.fit_idx);
        let (g, _) = self.best_gain(&self.initial, g1, &self.fit_idx);
        Stage::plain(self.initial.clone(), g)
    }

    /// The given model's effects followed by the fitted ones, built from their vectors.
    pub(super) fn effects_of(&self, fitted: &[(Candidate, Vec<f64>)]) -> Vec<Effect> {
        self.initial.iter().cloned().chain(fitted.iter().map(|(c, x)| c.build(x, &self.ctx))).collect()
    }

    /// Re-fit all found effects of `s` jointly: PSO over all their parameters (seeded with the
    /// current values), then the coordinate polish; the gain in closed form inside. Correlated
    /// parameters (a dead time that absorbed part of a backlash) need the joint search.
    pub fn refit_jointly(&self, s: &Stage, seed: u64) -> Stage {
        let bounds: Vec<(f64, f64)> =
            s.fitted.iter().flat_map(|(c, _)| c.params.iter().map(|q| (q.lo, q.hi))).collect();
        let x0: Vec<f64> = s.fitted.iter().flat_map(|(_, v)| v.iter().copied()).collect();
        let unflat = |x: &[f64]| unflatten(&s.fitted, x);
        let f = |x: &[f64]| self.best_gain(&self.effects_of(&unflat(x)), s.gain, &self.fit_idx).1;
        let cfg = pso_config(bounds.len(), seed);
        let mut x = minimise(f, &bounds, std::slice::from_ref(&x0), &cfg).map(|r| r.best).unwrap_or(x0);
        polish(&bounds, &mut x, 8, &f);
        let fitted = unflat(&x);
        let effects = self.effects_of(&fitted);
        let (gain, _) = self.best_gain(&effects, s.gain, &self.fit_idx);
        Stage { effects, gain, fitted, fixed_base: None }
    }
}

pub(super) fn pso_config(dims: usize, seed: u64) -> PsoConfig {
    // Small swarms: one to three parameters, and the polish afterwards. Candidates already run in
    // parallel, so the swarm is evaluated serially.
    PsoConfig { particles: 5 + 3 * dims, iterations: 6 + 3 * dims, seed, parallel: false, ..Default::default() }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diagnose::candidates::Context;
    use crate::model::{Arx, DeadZone};

    /// A 15 s problem at Ts = 0.01 s on `u`, `y`: 30-step criterion, fitted on samples 100–1499.
    fn problem<'a>(u: &'a [f64], y: &'a [f64], base: Hammerstein, refit: bool) -> Problem<'a> {
        let ctx = Context {
            ts: 0.01,
            duration: 15.0,
            u_absmax: 4.0,
            y_min: -0.1,
            y_max: 0.1,
            noise: 1e-5,
            v_rest: 0.003,
            spring: None,
            position_sinusoid: crate::diagnose::signals::Sinusoid::NONE,
        };
        Problem {
            u,
            y,
            y_obs: y.to_vec(),
            lag: 0,
            ts: 0.01,
            base,
            k: 30,
            fit_idx: (100..1500).step_by(3).collect(),
            fit_rows: (100..1500).collect(),
            val_idx: vec![],
            ctx,
            seed: 1,
            initial: vec![],
            refit,
        }
    }

    /// A re-fit keeps a given integrator one (A(1) = 0 to rounding) and recovers an integrating
    /// truth's other pole; a given free A is re-fitted freely and recovers a truth with A(1) ≠ 0.
    /// White equation noise keeps least squares unbiased, and a free fit of the integrating truth
    /// would put A(1) off 0 by the noise (what the refit did before it held A(1)).
    #[test]
    fn a_refit_keeps_an_integrator_an_integrator() {
        let dz = DeadZone::new(-0.5, 0.4, 1.0, 1.0).unwrap();
        let u: Vec<f64> = (0..1500).map(|k| 3.0 * (0.013 * k as f64).sin() + (0.11 * k as f64).cos()).collect();
        // Given (1 − q⁻¹)(1 − 0.8q⁻¹) for the truth (1 − q⁻¹)(1 − 0.7q⁻¹); given a free A for a
        // truth with A(1) = 5e-3.
        let cases = [(vec![-1.8, 0.8], vec![-1.7, 0.7], true), (vec![-1.8, 0.805], vec![-1.7, 0.705], false)];
        for (a, truth_a, integrator) in cases {
            // x(t) = −a₁x(t−1) − a₂x(t−2) + b₁u_d(t−1) + b₂u_d(t−2) + e(t), e white (a hash).
            let ud: Vec<f64> = u.iter().map(|&v| dz.apply(v)).collect();
            let mut y = vec![0.0; u.len()];
            for t in 2..u.len() {
                let e = 1e-6 * (((t as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15) >> 40) as f64 / 8388608.0 - 1.0);
                y[t] = -truth_a[0] * y[t - 1] - truth_a[1] * y[t - 2] + 4e-4 * ud[t - 1] + 2e-4 * ud[t - 2] + e;
            }
            let base = Hammerstein::new(dz, Arx::new(a, vec![4e-4, 2e-4], 1).unwrap()).unwrap();
            let p = problem(&u, &y, base, true);
            let refitted = p.base_for(&[]).arx;
            let a_at_1 = 1.0 + refitted.a.iter().sum::<f64>();
            for (x, t) in refitted.a.iter().zip(&truth_a) {
                assert!((x - t).abs() < 2e-3, "integrator {integrator}: a = {:?}, truth {truth_a:?}", refitted.a);
            }
            if integrator {
                assert!(a_at_1.abs() < 1e-12, "A(1) = {a_at_1:e}: {:?}", refitted.a);
            } else {
                assert!((a_at_1 - 5e-3).abs() < 5e-4, "a free A is not pinned: A(1) = {a_at_1:e}");
            }
        }
    }

    /// The closed-form gain of an affine case equals the gain found by a fine scan.
    #[test]
    fn best_gain_matches_a_scan() {
        let base = Hammerstein::new(
            DeadZone::new(-0.5, 0.4, 1.0, 1.0).unwrap(),
            Arx::new(vec![-1.8, 0.8], vec![4e-4, 2e-4], 1).unwrap(),
        )
        .unwrap();
        let u: Vec<f64> = (0..1500).map(|k| 3.0 * (0.013 * k as f64).sin() + (0.11 * k as f64).cos()).collect();
        let mut truth = base.clone();
        truth.arx.b.iter_mut().for_each(|b| *b *= 1.13);
        let truth = AugmentedModel { base: truth, ts: 0.01, effects: vec![Effect::DeadTime { delay_s: 0.02 }] };
        let y: Vec<f64> =
            truth.simulate(&u, 0.0).iter().enumerate().map(|(i, v)| v + 1e-4 * ((i * 37) % 11) as f64).collect();
        let p = problem(&u, &y, base, false);
        let eff = vec![Effect::DeadTime { delay_s: 0.02 }];
        let (g, sse) = p.best_gain(&eff, 1.0, &p.fit_idx);
        let scan = (0..=400).map(|i| 0.9 + i as f64 * 0.001).map(|g| (g, p.sse(&p.model(g, &eff), &p.fit_idx)));
        let (gs, ss) = scan.min_by(|a, b| a.1.total_cmp(&b.1)).unwrap();
        assert!((g - gs).abs() < 1.5e-3 && (g - 1.13).abs() < 0.01, "{g} vs scan {gs}");
        assert!(
            (sse - p.sse(&p.model(g, &eff), &p.fit_idx)).abs() <= 1e-9 * sse.max(1e-300) + 1e-18
                && sse <= ss * (1.0 + 1e-6)
        );
    }
}
