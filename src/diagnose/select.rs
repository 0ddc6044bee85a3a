//! Choosing among the candidates: each candidate's few parameters (plus the ARX gain) are fitted
//! by PSO on the fit segment's k-step-ahead error ([`super::problem`]); candidates are judged on
//! the held-out validation segment by a BIC-like score and a minimum relative improvement; greedy
//! forward selection adds the best passing candidate and re-tries the others on top of it, and a
//! backward step takes out an earlier finding that the later ones have made redundant.

use rayon::prelude::*;
use serde::Serialize;

use super::candidates::Candidate;
use super::plausible;
use super::problem::{pso_config, Problem, Stage};
use super::search::polish;
use super::signals::effective_samples;
use crate::ident::minimise;
use crate::model::augmented::Effect;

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
}
