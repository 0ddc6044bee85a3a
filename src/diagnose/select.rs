//! Fitting candidates and choosing among them: each candidate's few parameters (plus the ARX gain)
//! are fitted by PSO on the fit segment's k-step-ahead error; candidates are judged on the held-out
//! validation segment by a BIC-like score and a minimum relative improvement; greedy forward
//! selection adds the best passing candidate and re-tries the others on top of it, and a backward
//! step takes out an earlier finding that the later ones have made redundant.

use rayon::prelude::*;
use serde::Serialize;

use super::candidates::{Candidate, Context};
use super::plausible;
use super::search::polish;
use crate::ident::{minimise, PsoConfig};

/// The ARX gain is re-fitted within this factor of the stage's gain.
const GAIN_RANGE: f64 = 1.5;
use super::signals::effective_samples;
use crate::model::augmented::{AugmentedModel, Effect};
use crate::model::Hammerstein;

/// When a candidate counts as a finding.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Thresholds {
    /// Least BIC improvement on validation data (10 = "very strong" evidence, Kass & Raftery).
    pub min_delta_bic: f64,
    /// Least relative reduction of the validation residual RMS, for the first finding.
    pub min_rel_improvement: f64,
    /// The same for every later finding while the residual is still far above the measurement
    /// noise (a real rig: the plain model's own error stays large after the main effect). Higher
    /// than the first because a candidate can bend to that remaining model error: on clean and
    /// single-effect rig recordings the wrong candidates cut up to ~18 % of it.
    pub min_rel_improvement_later: f64,
    /// The same for a later finding once the residual is near the noise floor (RMS below
    /// [`Self::near_noise_factor`] × the measurement noise): there the criterion's own artefacts
    /// (the smoothed initial state, optimiser scatter) are worth 10–40 % of what is left.
    pub min_rel_improvement_near_noise: f64,
    /// "Near the noise floor" = validation residual RMS below this many times the measurement
    /// noise. The criterion's floor for a perfect model is ~8× the noise (0.5 s ahead from a
    /// smoothed state); 50× keeps a margin on both sides (on the rig the plain model, even with
    /// its main effect found, stays ≥ 150×: 3 mm against 20 µm).
    pub near_noise_factor: f64,
    /// At most this many findings.
    pub max_findings: usize,
}

impl Default for Thresholds {
    fn default() -> Self {
        Thresholds {
            min_delta_bic: 10.0,
            min_rel_improvement: 0.10,
            min_rel_improvement_later: 0.20,
            min_rel_improvement_near_noise: 0.40,
            near_noise_factor: 50.0,
            max_findings: 4,
        }
    }
}

impl Thresholds {
    /// Least relative improvement for the finding of round `round` (0 = first) on a stage whose
    /// validation residual RMS is `base_rms`, with measurement noise `noise` (both m).
    /// A noise estimate of 0 or NaN (a noise-free or quantised recording) counts as near: the
    /// stricter threshold is the safe side when the floor is unknown.
    pub fn min_rel_for(&self, round: usize, base_rms: f64, noise: f64) -> f64 {
        let far = noise > 0.0 && base_rms >= self.near_noise_factor * noise;
        let near = !far;
        if round == 0 {
            self.min_rel_improvement
        } else if near {
            self.min_rel_improvement_near_noise
        } else {
            self.min_rel_improvement_later
        }
    }
}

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

    fn effects_of(&self, fitted: &[(Candidate, Vec<f64>)]) -> Vec<Effect> {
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

/// A candidate fitted on top of a stage and scored on validation data.
#[derive(Clone, Debug)]
pub struct Scored {
    pub name: &'static str,
    /// The stage with this candidate (earlier effects jointly re-fitted with it).
    pub joint: Stage,
    pub x: Vec<f64>,
    pub effect: Effect,
    pub gain: f64,
    pub n_params: usize,
    pub val_sse: f64,
    pub delta_bic: f64,
    pub rel_improvement: f64,
    pub passes: bool,
    /// Why it does not pass (empty if it does).
    pub reason: String,
}

/// One round of forward selection.
#[derive(Clone, Debug)]
pub struct Round {
    pub base: Stage,
    pub base_val_sse: f64,
    pub n_eff: f64,
    pub scored: Vec<Scored>,
    /// Index into `scored` of the accepted candidate.
    pub accepted: Option<usize>,
}

fn pso_config(dims: usize, seed: u64) -> PsoConfig {
    // Small swarms: one to three parameters, and the polish afterwards. Candidates already run in
    // parallel, so the swarm is evaluated serially.
    PsoConfig { particles: 5 + 3 * dims, iterations: 6 + 3 * dims, seed, parallel: false, ..Default::default() }
}

fn seed_for(seed: u64, name: &str, round: usize) -> u64 {
    // FNV-1a of the name, mixed with the round: independent, reproducible streams per candidate.
    let mut h: u64 = 0xcbf29ce484222325;
    for b in name.bytes() {
        h = (h ^ b as u64).wrapping_mul(0x100000001b3);
    }
    h ^ seed.wrapping_mul(0x9E3779B97F4A7C15) ^ (round as u64).wrapping_mul(0xD1B54A32D192ED03)
}

/// Fit one candidate on top of `stage`: PSO over its parameters (the gain in closed form inside),
/// then a joint polish of its parameters with those of the effects found before, so that the pair
/// is credited with what they explain together. Returns the joint stage and the candidate's vector.
pub fn fit_candidate(p: &Problem, stage: &Stage, c: &Candidate, round: usize) -> (Stage, Vec<f64>) {
    let bounds: Vec<(f64, f64)> = c.params.iter().map(|s| (s.lo, s.hi)).collect();
    let with = |x: &[f64]| {
        let mut eff = stage.effects.clone();
        eff.push(c.build(x, &p.ctx));
        eff
    };
    let f = |x: &[f64]| p.best_gain(&with(x), stage.gain, &p.fit_idx).1;
    let cfg = pso_config(bounds.len(), seed_for(p.seed, c.name, round));
    let mut x = minimise(f, &bounds, std::slice::from_ref(&c.neutral), &cfg)
        .map(|r| r.best)
        .unwrap_or_else(|_| c.neutral.clone());
    polish(&bounds, &mut x, 8, &f);
    let (g, _) = p.best_gain(&with(&x), stage.gain, &p.fit_idx);
    let mut joint = stage.clone();
    joint.effects = with(&x);
    joint.gain = g;
    joint.fitted.push((c.clone(), x));
    if joint.fitted.len() > 1 {
        joint = p.refit_jointly(&joint, seed_for(p.seed, c.name, round + 100));
    }
    let x = joint.fitted.last().map(|(_, v)| v.clone()).unwrap_or_default();
    (joint, x)
}

/// The result of forward selection: the rounds, the stages (0 = null, i = after the i-th
/// finding, each jointly re-fitted), the findings in their order (`chosen[i]` took stage i to
/// i + 1), and the effects taken out again.
pub struct Selection {
    pub rounds: Vec<Round>,
    pub stages: Vec<Stage>,
    pub chosen: Vec<Chosen>,
    pub superseded: Vec<Superseded>,
}

/// Greedy forward selection over `cands`.
pub fn select(p: &Problem, cands: &[Candidate], th: &Thresholds, progress: &(dyn Fn(&str) + Sync)) -> Selection {
    let mut stage = p.null_stage();
    let mut stages = vec![stage.clone()];
    let mut rounds = vec![];
    let (mut chosen, mut superseded) = (vec![], vec![]);
    let mut left: Vec<&Candidate> = cands.iter().collect();
    while !left.is_empty() && stages.len() - 1 < th.max_findings {
        let r = rounds.len();
        if r > 0 {
            // The stage as well re-fitted as it can be on its own: a candidate is credited only with
            // what the effects found so far cannot explain when re-fitted together.
            progress("re-fitting the effects found so far jointly");
            let again = p.refit_jointly(&stage, seed_for(p.seed, "stage", r));
            if p.sse(&p.stage_model(&again), &p.fit_idx) < p.sse(&p.stage_model(&stage), &p.fit_idx) {
                stage = again;
                if let Some(last) = stages.last_mut() {
                    *last = stage.clone();
                }
            }
        }
        let Baseline { val_sse: base_val_sse, n_eff, rms: base_rms } = baseline(p, &stage);
        let scored: Vec<Scored> = left
            .par_iter()
            .map(|c| {
                progress(&format!("round {}: fitting {}", r + 1, c.name));
                let (joint, x) = fit_candidate(p, &stage, c, r);
                let effect = joint.effects.last().cloned().expect("candidate effect");
                let gain = joint.gain;
                let val_sse = p.sse(&p.stage_model(&joint), &p.val_idx);
                let k = c.params.len();
                let (delta_bic, rel_improvement) = worth(base_val_sse, val_sse, n_eff, k);
                let mut reasons = short_of(th, r, base_rms, p.ctx.noise, delta_bic, rel_improvement);
                if let Some(why) = plausible::implausible(p, &joint, &effect) {
                    reasons.push(why);
                }
                if let Err(e) = effect.validate(p.ts) {
                    reasons.push(e.to_string());
                }
                if effect == c.build(&c.neutral, &p.ctx) {
                    reasons.push("fitted to no effect".into());
                }
                Scored {
                    name: c.name,
                    joint,
                    x,
                    effect,
                    gain,
                    n_params: k,
                    val_sse,
                    delta_bic,
                    rel_improvement,
                    passes: reasons.is_empty(),
                    reason: reasons.join("; "),
                }
            })
            .collect();
        let accepted = scored
            .iter()
            .enumerate()
            .filter(|(_, s)| s.passes)
            .max_by(|a, b| a.1.delta_bic.total_cmp(&b.1.delta_bic))
            .map(|(i, _)| i);
        rounds.push(Round { base: stage.clone(), base_val_sse, n_eff, scored, accepted });
        let Some(i) = accepted else { break };
        let s = &rounds[r].scored[i];
        // Already jointly re-fitted inside `fit_candidate`.
        stage = s.joint.clone();
        stages.push(stage.clone());
        chosen.push(Chosen {
            name: s.name,
            n_params: s.n_params,
            delta_bic: s.delta_bic,
            rel_improvement: s.rel_improvement,
            n_eff: rounds[r].n_eff,
        });
        let name = s.name;
        left.retain(|c| c.name != name);
        // Backward step: an earlier finding that the new one made redundant is taken out (and not
        // tried again), and the findings that stay are scored again in order.
        while let Some((gone, without)) = weakest_superseded(p, &stage, th, r) {
            progress(&format!("{} is explained by the later findings: taken out", gone.name));
            stage = without;
            superseded.push(gone);
            (stages, chosen) = rescore_chain(p, &stages[0], &stage, r);
        }
    }
    Selection { rounds, stages, chosen, superseded }
}

/// A stage's validation residual: its SSE, effective sample count and RMS.
struct Baseline {
    val_sse: f64,
    n_eff: f64,
    rms: f64,
}

fn baseline(p: &Problem, s: &Stage) -> Baseline {
    let m = p.stage_model(s);
    let val_sse = p.sse(&m, &p.val_idx);
    let mut e = vec![0.0; p.y.len()];
    for (&i, v) in p.val_idx.iter().zip(p.predict_at(&m, &p.val_idx)) {
        e[i] = p.y[i] - v;
    }
    let n_eff = effective_samples(&e, &p.val_idx);
    let rms = (val_sse / p.val_idx.len().max(1) as f64).sqrt();
    Baseline { val_sse, n_eff, rms }
}

/// What `k` added parameters that take the validation SSE from `base_val_sse` to `val_sse` are
/// worth: (ΔBIC over `n_eff` effective samples, relative reduction of the residual RMS).
fn worth(base_val_sse: f64, val_sse: f64, n_eff: f64, k: usize) -> (f64, f64) {
    let ratio = if val_sse > 0.0 { base_val_sse / val_sse } else { f64::INFINITY };
    (n_eff * ratio.ln() - k as f64 * n_eff.ln(), 1.0 - (1.0 / ratio).sqrt())
}

/// The thresholds a score of round `round` falls short of (empty when it passes).
fn short_of(th: &Thresholds, round: usize, base_rms: f64, noise: f64, delta_bic: f64, rel: f64) -> Vec<String> {
    let mut reasons = vec![];
    if delta_bic < th.min_delta_bic {
        reasons.push(format!("ΔBIC {delta_bic:.1} < {}", th.min_delta_bic));
    }
    let min_rel = th.min_rel_for(round, base_rms, noise);
    if rel < min_rel {
        reasons.push(format!("residual RMS reduced by {:.1} % < {:.0} %", 100.0 * rel, 100.0 * min_rel));
    }
    reasons
}

/// A finding of the selection, scored against the stage before it.
#[derive(Clone, Debug)]
pub struct Chosen {
    pub name: &'static str,
    pub n_params: usize,
    pub delta_bic: f64,
    pub rel_improvement: f64,
    pub n_eff: f64,
}

/// An effect accepted in an earlier round and taken out once later findings explained it.
#[derive(Clone, Debug)]
pub struct Superseded {
    pub name: &'static str,
    /// Its effect as last fitted, in the stage it was taken out of.
    pub effect: Effect,
    /// What putting it back on the stage without it would be worth.
    pub score: Chosen,
    pub reason: String,
}

/// The effect of `stage` (all but the newest are tried) that no longer earns its place: taken out,
/// the rest re-fitted jointly, putting it back must pass the thresholds it passed when accepted at
/// its rank (rank 1: ΔBIC and the first finding's improvement), or it was re-fitted to no effect.
/// The bar is the one it cleared, not a later finding's higher one, so that of two real effects the
/// first is not lost to the second's overlap. A dead time accepted first can be the part of a load
/// change that a dead time can mimic; once the load change is found, the joint re-fit may shrink
/// the delay to nothing. Of those that fail, the one worth least, with the stage without it. The
/// plausibility rules are not asked again: the effect goes, it is not added.
fn weakest_superseded(p: &Problem, stage: &Stage, th: &Thresholds, round: usize) -> Option<(Superseded, Stage)> {
    let newest = stage.fitted.len().checked_sub(1)?;
    let full_val_sse = p.sse(&p.stage_model(stage), &p.val_idx);
    (0..newest)
        .into_par_iter()
        .filter_map(|j| {
            let mut fitted = stage.fitted.clone();
            let (c, x) = fitted.remove(j);
            let reduced = Stage { effects: p.effects_of(&fitted), gain: stage.gain, fitted, fixed_base: None };
            let reduced = p.refit_jointly(&reduced, seed_for(p.seed, c.name, round + 200));
            let b = baseline(p, &reduced);
            let k = c.params.len();
            let (delta_bic, rel_improvement) = worth(b.val_sse, full_val_sse, b.n_eff, k);
            let effect = c.build(&x, &p.ctx);
            let mut reasons = short_of(th, j, b.rms, p.ctx.noise, delta_bic, rel_improvement);
            if effect == c.build(&c.neutral, &p.ctx) {
                reasons.push("re-fitted to no effect".into());
            }
            if reasons.is_empty() {
                return None;
            }
            let score = Chosen { name: c.name, n_params: k, delta_bic, rel_improvement, n_eff: b.n_eff };
            let later: Vec<&str> = stage.fitted[j + 1..].iter().map(|(c, _)| c.name).collect();
            let reason = format!(
                "accepted, then explained by {}: put back on the model without it, {}",
                later.join(" and "),
                reasons.join("; ")
            );
            Some((Superseded { name: c.name, effect, score, reason }, reduced))
        })
        .min_by(|a, b| a.0.score.delta_bic.total_cmp(&b.0.score.delta_bic))
}

/// The stages and scores of `full`'s findings in their order after one was taken out: stage i has
/// the first i (jointly re-fitted; the last is `full`), each finding scored against the one before.
fn rescore_chain(p: &Problem, null: &Stage, full: &Stage, round: usize) -> (Vec<Stage>, Vec<Chosen>) {
    let mut stages = vec![null.clone()];
    let mut chosen = vec![];
    for m in 1..=full.fitted.len() {
        let stage = if m == full.fitted.len() {
            full.clone()
        } else {
            let fitted = full.fitted[..m].to_vec();
            let s = Stage { effects: p.effects_of(&fitted), gain: full.gain, fitted, fixed_base: None };
            p.refit_jointly(&s, seed_for(p.seed, "chain", round + 300 + m))
        };
        let b = baseline(p, stages.last().expect("null stage"));
        let k = full.fitted[m - 1].0.params.len();
        let (delta_bic, rel_improvement) = worth(b.val_sse, p.sse(&p.stage_model(&stage), &p.val_idx), b.n_eff, k);
        chosen.push(Chosen {
            name: full.fitted[m - 1].0.name,
            n_params: k,
            delta_bic,
            rel_improvement,
            n_eff: b.n_eff,
        });
        stages.push(stage);
    }
    (stages, chosen)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diagnose::candidates::Context;
    use crate::model::{Arx, DeadZone};

    #[test]
    fn later_findings_need_more_and_most_near_the_noise_floor() {
        let th = Thresholds::default();
        let noise = 2e-5;
        // First round: the base threshold wherever the residual is.
        assert_eq!(th.min_rel_for(0, 1e-6, noise), th.min_rel_improvement);
        assert_eq!(th.min_rel_for(0, 1e-2, noise), th.min_rel_improvement);
        // Later rounds: 0.17 mm (a perfect model's floor, ~8x the noise) is near it, 5 mm is far.
        assert_eq!(th.min_rel_for(1, 1.7e-4, noise), th.min_rel_improvement_near_noise);
        assert_eq!(th.min_rel_for(2, 5e-3, noise), th.min_rel_improvement_later);
        // The boundary, 50x the noise (1 mm at 20 um).
        assert_eq!(th.min_rel_for(1, 0.99e-3, noise), th.min_rel_improvement_near_noise);
        assert_eq!(th.min_rel_for(1, 1.01e-3, noise), th.min_rel_improvement_later);
        // Unknown floor (noise 0 or NaN) or nothing to judge: the stricter threshold.
        for (rms, n) in [(5e-3, 0.0), (5e-3, f64::NAN), (0.0, noise), (f64::NAN, noise)] {
            assert_eq!(th.min_rel_for(1, rms, n), th.min_rel_improvement_near_noise, "rms {rms}, noise {n}");
        }
        assert!(th.min_rel_improvement < th.min_rel_improvement_later);
        assert!(th.min_rel_improvement_later < th.min_rel_improvement_near_noise);
    }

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
