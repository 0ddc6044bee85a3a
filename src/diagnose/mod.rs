//! Diagnosis (DESIGN.md §7): where a recording and a model disagree, which physics the model left
//! out, the model with it added, and the fit before/after on data not used to fit it.
//!
//! The procedure, blind to any rig configuration (it sees the model file and the CSV only):
//! 1. **Locate** ([`locate`]): k-step-ahead residuals of the model at a short and a long horizon
//!    (0.1 s and 0.5 s by default: the plant is nearly an integrator, so free run is shown but not
//!    judged), and where their energy concentrates — time windows, regimes, drift, lag structure.
//! 2. **Fit** ([`problem`], [`select`]): every effect of the library ([`candidates`], the §7 vocabulary) is fitted
//!    by PSO on the fit segment (alternate blocks of the recording), together with the ARX gain;
//!    the null hypothesis is the model with only its gain re-fitted.
//! 3. **Judge** on the validation blocks: ΔBIC with the effective number of independent residuals,
//!    and a minimum relative RMS improvement; the fitted effect must also be the physics it names
//!    ([`plausible`]). Greedy forward selection: accept the best passing candidate, re-fit the
//!    others on top of it, repeat; after each acceptance, an earlier finding that the later ones
//!    now explain (put back, it fails the thresholds it cleared at its rank) is taken out again.
//! 4. **Explain** ([`evidence`], [`report`]): parameters in SI units, evidence in words and numbers,
//!    `diagnosis.json`, the augmented model file, `report.html`, and a plain-language summary.

pub mod candidates;
pub mod document;
pub mod evidence;
pub mod locate;
pub mod plausible;
pub mod problem;
pub mod report;
pub mod search;
pub mod select;
pub mod signals;

use crate::model::augmented::{AugmentedModel, Effect, EFFECT_NAMES};
use crate::model::{ModelError, ModelFile};
use crate::recording::Recording;

use candidates::{library, Context};
pub use document::{
    Criterion, Diagnosis, Evidence, Finding, GainRefit, HeldOutFit, Localisation, Parameter, Rejected, Score,
    DIAGNOSIS_FORMAT, DIAGNOSIS_VERSION,
};
use problem::{Problem, Stage};
use select::Chosen;
pub use select::Thresholds;

/// Shortest recording that can be judged, s (fit and validation blocks need several steps).
pub const MIN_DURATION_S: f64 = 8.0;

/// Half-width (samples) of the smoothing of y the criterion's observer sees.
pub const SMOOTHING_HALF_WIDTH: usize = 4;

#[derive(Debug, thiserror::Error)]
pub enum DiagnoseError {
    /// The input cannot be diagnosed (exit code 2 in the CLI).
    #[error("{0}")]
    Input(String),
    #[error(transparent)]
    Model(#[from] ModelError),
}

/// Settings of a diagnosis.
#[derive(Clone, Debug)]
pub struct Options {
    /// Short horizon (localisation), s.
    pub short_horizon_s: f64,
    /// Long horizon (fitting and the criterion), s.
    pub long_horizon_s: f64,
    /// Candidates to try (§7 names); empty = all.
    pub candidates: Vec<String>,
    pub thresholds: Thresholds,
    pub seed: u64,
    /// Supply pressure in Pa at the recording's start, if the user knows it: reports a supply drift
    /// also in Pa/s.
    pub supply_pressure_pa: Option<f64>,
    /// Allow re-fitting the ARX by least squares with each candidate's effect in place, when the
    /// re-fitted plain model predicts the fit blocks better than the given one. Off by default:
    /// one-step least squares on a closed-loop step test is rarely the better k-step predictor, and
    /// it can absorb part of an effect (an end stop) into the ARX.
    pub refit_arx: bool,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            short_horizon_s: 0.1,
            long_horizon_s: 0.5,
            candidates: vec![],
            thresholds: Thresholds::default(),
            seed: 1,
            supply_pressure_pa: None,
            refit_arx: false,
        }
    }
}

/// Everything a diagnosis produces: the document, the augmented model, and the series for plots.
pub struct Outcome {
    pub diagnosis: Diagnosis,
    pub augmented: ModelFile,
    pub series: report::Series,
}

/// Run a diagnosis. `progress` receives short status lines (may be a no-op).
pub fn diagnose(
    model: &ModelFile,
    rec: &Recording,
    opts: &Options,
    progress: &(dyn Fn(&str) + Sync),
) -> Result<Outcome, DiagnoseError> {
    let given = AugmentedModel::from_file(model)?;
    let ts = check_input(model, rec)?;
    let (u, y) = (&rec.u[..], &rec.y[..]);
    let n = y.len();
    let k_short = ((opts.short_horizon_s / ts).round() as usize).max(1);
    let k_long = ((opts.long_horizon_s / ts).round() as usize).max(k_short);
    let duration = (n - 1) as f64 * ts;
    if duration < MIN_DURATION_S.max(12.0 * k_long as f64 * ts) {
        return Err(DiagnoseError::Input(format!(
            "recording too short to judge: {duration:.2} s; at least {:.1} s needed (fit and validation \
             blocks at the {:.2} s horizon)",
            MIN_DURATION_S.max(12.0 * k_long as f64 * ts),
            k_long as f64 * ts
        )));
    }
    let noise = signals::noise_std(y);
    let (y_min, y_max) = y.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
    if y_max - y_min < 20.0 * noise.max(1e-7) {
        return Err(DiagnoseError::Input(format!(
            "the piston hardly moves in the recording (range of y {:.3} mm, noise {:.3} mm): nothing to judge",
            (y_max - y_min) * 1e3,
            noise * 1e3
        )));
    }
    let ctx = Context {
        ts,
        duration,
        u_absmax: u.iter().fold(0.0f64, |a, v| a.max(v.abs())),
        y_min,
        y_max,
        noise,
        v_rest: locate::rest_velocity(noise, ts),
        spring: crate::model::mode::ModeShift::new(&given.base.arx, ts).and_then(|m| m.spring()),
        position_sinusoid: signals::dominant_sinusoid(y, ts),
    };

    // Split: alternate blocks, every third one held out.
    let block_s = (2.0 * k_long as f64 * ts).max(1.0);
    let block = (block_s / ts).round() as usize;
    let start = given.base.arx.na().max(given.base.arx.input_memory()) + 3 + k_long + SMOOTHING_HALF_WIDTH + 20;
    let is_val = |t: usize| (t / block) % 3 == 1;
    let stride = (k_long / 4).max(1);
    let fit_rows: Vec<usize> = (start..n).filter(|&t| !is_val(t)).collect();
    let fit_idx: Vec<usize> = fit_rows.iter().copied().step_by(stride).collect();
    let val_idx: Vec<usize> = (start..n).filter(|&t| is_val(t)).collect();
    let all_idx: Vec<usize> = (start..n).collect();
    if val_idx.len() < 2 * k_long || fit_idx.is_empty() {
        return Err(DiagnoseError::Input("recording too short to split into fit and validation blocks".into()));
    }

    let wanted: Vec<&str> = if opts.candidates.is_empty() {
        EFFECT_NAMES.to_vec()
    } else {
        for c in &opts.candidates {
            if !EFFECT_NAMES.contains(&c.as_str()) {
                return Err(DiagnoseError::Input(format!("unknown effect `{c}` (known: {})", EFFECT_NAMES.join(", "))));
            }
        }
        opts.candidates.iter().map(|s| s.as_str()).collect()
    };
    let lag = SMOOTHING_HALF_WIDTH;
    let mut problem = Problem {
        u,
        y,
        y_obs: signals::savgol(y, lag),
        lag,
        ts,
        base: given.base.clone(),
        k: k_long,
        fit_idx,
        fit_rows,
        val_idx: val_idx.clone(),
        ctx: ctx.clone(),
        seed: opts.seed,
        initial: given.effects.clone(),
        refit: false,
    };
    if opts.refit_arx {
        progress("checking the model's parameters on this recording");
        problem.choose_refit();
    }
    let refit = problem.refit;
    if refit {
        // The air spring a candidate softens is the one of the model it is fitted on.
        let refitted = problem.base_for(&problem.initial);
        problem.ctx.spring = crate::model::mode::ModeShift::new(&refitted.arx, ts).and_then(|m| m.spring());
    }
    let present: Vec<&str> = given.effects.iter().map(Effect::name).collect();
    let cands: Vec<_> =
        library(&problem.ctx).into_iter().filter(|c| wanted.contains(&c.name) && !present.contains(&c.name)).collect();

    // 1. Locate, on the model as given.
    progress("locating the residual");
    let given_stage = Stage::given(given.base.clone(), given.effects.clone());
    let gm = given.clone();
    let pred = |m: &AugmentedModel, k: usize| m.predict(u, y, k);
    let res = |p: &[f64]| -> Vec<f64> { y.iter().zip(p).map(|(a, b)| a - b).collect() };
    let e_short = res(&pred(&gm, k_short));
    let e_long = res(&pred(&gm, k_long));
    let e_one = res(&pred(&gm, 1));
    if e_short.iter().chain(&e_long).any(|v| !v.is_finite()) {
        return Err(DiagnoseError::Input(format!(
            "the model's {:.2} s-ahead prediction of this recording is not finite: its coefficients, or the \
             recording's u for it, are far out of range",
            k_long as f64 * ts
        )));
    }
    let ud: Vec<f64> = u.iter().map(|&v| given.base.deadzone.apply(v)).collect();
    let labels = locate::labels(y, ts, noise);
    let regs = locate::regimes(&labels, u, y, ts);
    let localisation = localise(&e_short, &e_long, &e_one, &ud, &regs, &all_idx, ts, rec.time[0], k_short, &given);
    let free_run = gm.simulate(u, y[0]);
    let free_run_fit_pct = signals::nrmse_fit(y, &free_run, &all_idx);

    // 2–3. Fit and select.
    let sel = select::select(&problem, &cands, &opts.thresholds, progress);
    progress("explaining");

    let fits = |s: &Stage| held_out(&problem, s, k_short, k_long);
    let fit_given = fits(&given_stage);
    let null = sel.stages[0].clone();
    let gain_refit = GainRefit { factor: null.gain, fit: fits(&null) };
    let final_stage = sel.stages.last().cloned().unwrap_or_else(|| null.clone());

    let mut findings = vec![];
    for (i, s) in sel.chosen.iter().enumerate() {
        // Rank 1 is compared with the model as given; later ones with the stage before them.
        let before = if i == 0 { given_stage.clone() } else { sel.stages[i].clone() };
        let after = &sel.stages[i + 1];
        // Parameters from the final, jointly re-fitted model.
        let effect = final_stage.effects.iter().find(|e| e.name() == s.name).expect("a finding's effect").clone();
        let ev = evidence::explain(&evidence::Inputs {
            problem: &problem,
            before: &before,
            after,
            effect: &effect,
            k_short,
            labels: &labels,
            regimes: &regs,
            idx: &all_idx,
            t0: rec.time[0],
            supply_pressure_pa: opts.supply_pressure_pa,
        });
        findings.push(Finding {
            rank: i + 1,
            effect: s.name.to_string(),
            parameters: params_of(&effect),
            derived: ev.derived,
            evidence: ev.evidence,
            fit_before: fits(&before),
            fit_after: fits(after),
            gain_factor: after.gain,
            score: Score::of(s),
            summary: ev.summary,
        });
    }
    let rejected: Vec<Rejected> = cands
        .iter()
        .filter(|c| !findings.iter().any(|f| f.effect == c.name))
        .filter_map(|c| {
            if let Some(s) = sel.superseded.iter().find(|s| s.name == c.name) {
                return Some(Rejected {
                    effect: s.name.into(),
                    parameters: params_of(&s.effect),
                    score: Score::of(&s.score),
                    reason: s.reason.clone(),
                });
            }
            // The candidate's score in the last round it was tried.
            let (r, s) =
                sel.rounds.iter().rev().find_map(|r| r.scored.iter().find(|s| s.name == c.name).map(|s| (r, s)))?;
            Some(Rejected {
                effect: s.name.into(),
                parameters: params_of(&s.effect),
                score: Score {
                    delta_bic: s.delta_bic,
                    rel_improvement: s.rel_improvement,
                    n_params: s.n_params,
                    n_eff: r.n_eff,
                },
                reason: if s.passes {
                    "passed, but the limit of findings was reached".into()
                } else {
                    s.reason.clone()
                },
            })
        })
        .collect();

    let final_stage = if findings.is_empty() { given_stage.clone() } else { final_stage };
    let final_model = problem.stage_model(&final_stage);
    let fit_final = fits(&final_stage);
    let mut augmented = final_model.to_file(model);
    augmented.source = Some(format!(
        "epa diagnose: {} with {}",
        model.source.clone().unwrap_or_else(|| "model".into()),
        if findings.is_empty() {
            "no effect added".to_string()
        } else {
            findings.iter().map(|f| f.effect.clone()).collect::<Vec<_>>().join(", ")
        }
    ));
    augmented.fit = None;

    // Said when the one-frequency rule turned a candidate away, not when it was not a candidate.
    let one_frequency = Some(problem.ctx.position_sinusoid).filter(|s| {
        plausible::is_one_frequency(s)
            && rejected.iter().any(|r| plausible::NOT_JUDGED_AT_ONE_FREQUENCY.contains(&r.effect.as_str()))
    });
    let summary =
        evidence::overall_summary(&findings, &fit_given, &fit_final, &localisation, &gain_refit, one_frequency);
    let series = report::Series::new(
        &problem,
        &given_stage,
        &final_stage,
        &findings,
        &labels,
        k_short,
        k_long,
        &localisation,
        rec.time[0],
    );
    let diagnosis = Diagnosis {
        format: DIAGNOSIS_FORMAT.into(),
        version: DIAGNOSIS_VERSION,
        recording_samples: n,
        ts,
        duration_s: duration,
        noise_m: noise,
        findings,
        rejected,
        augmented_model: String::new(),
        fit_given,
        free_run_fit_pct,
        gain_refit,
        fit_final,
        localisation,
        criterion: Criterion {
            description: format!(
                "Each candidate's parameters and the ARX gain are fitted by PSO to the {:.2} s-ahead prediction \
                 error on the fit blocks; it is judged on the validation blocks against the stage before it: \
                 ΔBIC = n_eff·ln(SSE_before/SSE_after) − p·ln(n_eff), n_eff = validation samples / integrated \
                 autocorrelation time of the residual, p = the effect's fitted parameters. A finding needs \
                 ΔBIC ≥ {} and a residual RMS reduction ≥ {:.0} % ({:.0} % for every later finding, {:.0} % once the \
                 residual RMS is below {}× the measurement noise estimated from the recording, noise_m); greedy forward selection, earlier effects \
                 re-fitted jointly with each new candidate; an earlier finding that, put back on the others \
                 (re-fitted without it), fails the thresholds it cleared at its rank, or was re-fitted to no effect, is \
                 taken out again and listed as rejected.{}",
                k_long as f64 * ts,
                opts.thresholds.min_delta_bic,
                100.0 * opts.thresholds.min_rel_improvement,
                100.0 * opts.thresholds.min_rel_improvement_later,
                100.0 * opts.thresholds.min_rel_improvement_near_noise,
                opts.thresholds.near_noise_factor,
                if refit {
                    " The given ARX predicts this recording worse than one re-fitted by least squares on the fit \
                     blocks, so every stage (null included) re-fits the ARX with its effects in place."
                } else {
                    ""
                }
            ),
            arx_refit: refit,
            thresholds: opts.thresholds,
            fit_horizon_s: k_long as f64 * ts,
            split: format!("blocks of {block_s:.2} s, every third block held out for validation"),
            fit_samples: problem.fit_idx.len() * stride,
            validation_samples: val_idx.len(),
        },
        summary,
    };
    Ok(Outcome { diagnosis, augmented, series })
}

/// Largest |u| a recording may hold, V: a proportional valve takes ±10 V (or 4–20 mA).
const PLAUSIBLE_U_V: f64 = 100.0;
/// Largest |y| a recording may hold, m.
const PLAUSIBLE_Y_M: f64 = 100.0;

/// Input checks beyond the recording's own validation: values in the units the diagnosis reads,
/// sampling that agrees with the model.
fn check_input(model: &ModelFile, rec: &Recording) -> Result<f64, DiagnoseError> {
    if rec.len() < crate::recording::MIN_SAMPLES {
        return Err(DiagnoseError::Input(format!("recording too short: {} samples", rec.len())));
    }
    if let Some((i, _)) = rec.u.iter().chain(&rec.y).enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(DiagnoseError::Input(format!("recording has a non-finite value (sample {})", i % rec.len())));
    }
    // Beyond these a column is in other units or garbage: every physical reading of a finding
    // (N, mm of travel, V) would be off by the factor.
    let peak = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    if peak(&rec.u) > PLAUSIBLE_U_V {
        return Err(DiagnoseError::Input(format!(
            "u reaches {:e} V, beyond any valve command (±{PLAUSIBLE_U_V} V): is it in mV? The diagnosis reads V",
            peak(&rec.u)
        )));
    }
    if peak(&rec.y) > PLAUSIBLE_Y_M {
        return Err(DiagnoseError::Input(format!(
            "y reaches {:e} m, beyond any cylinder's stroke (±{PLAUSIBLE_Y_M} m): is it in mm? The diagnosis reads m",
            peak(&rec.y)
        )));
    }
    let ts = rec.ts();
    if ((ts - model.ts) / model.ts).abs() > 0.01 {
        return Err(DiagnoseError::Input(format!(
            "the recording is sampled at {ts} s but the model at {} s: resample or use a model identified at this rate",
            model.ts
        )));
    }
    Ok(model.ts)
}

impl Score {
    fn of(c: &Chosen) -> Self {
        Score { delta_bic: c.delta_bic, rel_improvement: c.rel_improvement, n_params: c.n_params, n_eff: c.n_eff }
    }
}

fn params_of(e: &Effect) -> Vec<Parameter> {
    e.parameters().into_iter().map(|(n, v, u)| Parameter { name: n.into(), value: v, unit: u.into() }).collect()
}

/// Fit of a stage on the validation samples: the standard k-step predictor (what `epa simulate
/// --horizon` gives) at both horizons, and the criterion's (smoothed initial state) at the long one.
fn held_out(p: &Problem, s: &Stage, k_short: usize, k_long: usize) -> Vec<HeldOutFit> {
    let m = p.stage_model(s);
    let fit = |yhat: Vec<f64>, k: usize, predictor: &str| {
        let e: Vec<f64> = p.y.iter().zip(&yhat).map(|(a, b)| a - b).collect();
        HeldOutFit {
            horizon_s: k as f64 * p.ts,
            predictor: predictor.into(),
            nrmse_fit_pct: signals::nrmse_fit(p.y, &yhat, &p.val_idx),
            rms_m: signals::rms(&e, &p.val_idx),
        }
    };
    let mut crit = p.y.to_vec();
    for (&i, v) in p.val_idx.iter().zip(p.predict_at(&m, &p.val_idx)) {
        crit[i] = v;
    }
    vec![
        fit(m.predict(p.u, p.y, k_short), k_short, "k_step"),
        fit(m.predict(p.u, p.y, k_long), k_long, "k_step"),
        fit(crit, k_long, "k_step_smoothed_state"),
    ]
}

#[allow(clippy::too_many_arguments)]
fn localise(
    e_short: &[f64],
    e_long: &[f64],
    e_one: &[f64],
    ud: &[f64],
    regs: &[locate::Regime],
    idx: &[usize],
    ts: f64,
    t0: f64,
    k_short: usize,
    m: &AugmentedModel,
) -> Localisation {
    let energy: Vec<f64> = e_short.iter().map(|v| v * v).collect();
    let regimes = locate::regime_stats(regs, &energy, idx);
    let windows = locate::windows(&energy, idx, ts, t0);
    let window_energy_share: f64 = windows.iter().map(|w| w.energy_share).sum();
    let window_time_share: f64 =
        windows.iter().map(|w| w.end_s - w.start_s).sum::<f64>() / (idx.len().max(1) as f64 * ts);
    let drift = locate::drift(e_long, idx, ts);
    let lag = locate::lag_structure(e_one, ud, idx, ts, m.base.arx.nk);
    let rms = signals::rms(e_short, idx);
    let h = k_short as f64 * ts;
    let mut text = vec![if windows.is_empty() {
        format!(
            "The {h:.2} s-ahead residual of the model (RMS {:.3} mm) is spread over the recording: no time window \
             stands out.",
            rms * 1e3
        )
    } else {
        format!(
            "The {h:.2} s-ahead residual of the model (RMS {:.3} mm) concentrates in {} time window{} covering {} of \
             the time but {} of its energy; the largest: {}.",
            rms * 1e3,
            windows.len(),
            if windows.len() == 1 { "" } else { "s" },
            locate::pct(window_time_share),
            locate::pct(window_energy_share),
            windows
                .iter()
                .take(3)
                .map(|w| format!("{:.2}–{:.2} s ({})", w.start_s, w.end_s, locate::pct(w.energy_share)))
                .collect::<Vec<_>>()
                .join(", ")
        )
    }];
    for s in locate::concentrated(&regimes, 1.5).into_iter().take(3) {
        text.push(format!("{}.", capitalise(&locate::regime_sentence("residual energy", s))));
    }
    if drift.r2 > 0.2 {
        text.push(format!(
            "The 0.5 s-ahead residual drifts by {:.2} mm over the recording ({:.4} mm/s, R² = {:.2}).",
            drift.change_m * 1e3,
            drift.slope_m_s * 1e3,
            drift.r2
        ));
    }
    text.push(format!(
        "The one-step residual correlates most with command changes {:.0} ms earlier (ρ = {:.2}); the model's own \
         input delay is {:.0} ms.",
        lag.peak_lag_s * 1e3,
        lag.peak_rho,
        lag.model_delay_s * 1e3
    ));
    Localisation {
        horizon_s: h,
        residual_rms_m: rms,
        windows,
        window_energy_share,
        window_time_share,
        regimes,
        drift,
        lag,
        text,
    }
}

pub(crate) fn capitalise(s: &str) -> String {
    let mut c = s.chars();
    match c.next() {
        Some(f) => f.to_uppercase().collect::<String>() + c.as_str(),
        None => String::new(),
    }
}

/// Write `diagnosis.json`, the augmented model and `report.html` into `dir`; returns the diagnosis
/// with `augmented_model` set.
pub fn write_outputs(out: &Outcome, dir: &std::path::Path) -> anyhow::Result<Diagnosis> {
    std::fs::create_dir_all(dir).map_err(|e| anyhow::anyhow!("cannot create {}: {e}", dir.display()))?;
    let name = "augmented_model.json";
    out.augmented.save(&dir.join(name))?;
    let mut d = out.diagnosis.clone();
    d.augmented_model = name.into();
    let json = serde_json::to_string_pretty(&d)?;
    crate::fsio::write(&dir.join("diagnosis.json"), json + "\n")?;
    let html = report::html(&d, &out.series)?;
    crate::fsio::write(&dir.join("report.html"), html)?;
    Ok(d)
}
