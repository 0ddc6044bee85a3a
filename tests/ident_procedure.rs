//! The identification procedure recovers a known Hammerstein model from synthetic noisy closed-loop
//! data (tests/ident_support: truth b_l = −1.1 V, b_r = 0.8 V, m_l = 0.85, m_r = 1.15,
//! a = [−1.85, 0.8505], b = [1e-4, 0.6e-4], nk = 1), and refuses data it cannot use.

mod ident_support;

use approx::assert_relative_eq;
use epa::ident::{identify, identify_signals, EndStops, IdentConfig, IdentError, PredictionCost, PsoConfig};
use epa::model::{Arx, Hammerstein, ModelFile};
use ident_support::*;

/// Steady velocity per volt of u_d in m/s: for A = (1 − q⁻¹)(…) the increment v obeys
/// v(t) = c₁ v(t−1) + B u_d with c₁ = a₂ (na = 2) once A(1) ≈ 0, so v_ss = B(1)/(1 − a₂) per sample.
fn velocity_gain(arx: &Arx) -> f64 {
    arx.b.iter().sum::<f64>() / (1.0 - arx.a[1]) / TS
}

struct Tol {
    breakpoint: f64,
    slope: f64,
    a: f64,
    b_rel: f64,
    gain_rel: f64,
}

fn check(id_model: &Hammerstein, truth: &Hammerstein, tol: &Tol, what: &str) {
    let (d, t) = (&id_model.deadzone, &truth.deadzone);
    assert!((d.b_l - t.b_l).abs() <= tol.breakpoint, "{what}: b_l {} vs {}", d.b_l, t.b_l);
    assert!((d.b_r - t.b_r).abs() <= tol.breakpoint, "{what}: b_r {} vs {}", d.b_r, t.b_r);
    assert!((d.m_l - t.m_l).abs() <= tol.slope, "{what}: m_l {} vs {}", d.m_l, t.m_l);
    assert!((d.m_r - t.m_r).abs() <= tol.slope, "{what}: m_r {} vs {}", d.m_r, t.m_r);
    assert_relative_eq!(0.5 * (d.m_l + d.m_r), 1.0, epsilon = 1e-12);
    for (i, (x, r)) in id_model.arx.a.iter().zip(&truth.arx.a).enumerate() {
        assert!((x - r).abs() <= tol.a, "{what}: a[{}] {x} vs {r}", i + 1);
    }
    for (i, (x, r)) in id_model.arx.b.iter().zip(&truth.arx.b).enumerate() {
        assert!(((x - r) / r).abs() <= tol.b_rel, "{what}: b[{}] {x} vs {r}", i + 1);
    }
    let (g, gt) = (velocity_gain(&id_model.arx), velocity_gain(&truth.arx));
    assert!(((g - gt) / gt).abs() <= tol.gain_rel, "{what}: velocity gain {g} vs {gt} m/s/V");
}

#[test]
fn recovers_the_truth_from_equation_error_noise_across_seeds() {
    // ARX noise structure: least squares is consistent, tight tolerances.
    let tol = Tol { breakpoint: 0.03, slope: 0.01, a: 2e-3, b_rel: 0.08, gain_rel: 0.02 };
    for seed in 1..=5 {
        let rec = equation_noise_recording(60.0, 2e-5, seed);
        let id =
            identify(&rec, &IdentConfig { pso: PsoConfig { seed, ..Default::default() }, ..truth_orders() }).unwrap();
        println!(
            "seed {seed}: dz ({:.4}, {:.4}, {:.4}, {:.4}) a {:?} b {:?} fits 1-step {:.3} {}-step {:.3} free {:.3}; rls/ls {:.1e}",
            id.model.deadzone.b_l, id.model.deadzone.b_r, id.model.deadzone.m_l, id.model.deadzone.m_r,
            id.model.arx.a, id.model.arx.b, id.fit.one_step_fit_pct, id.fit.k_step_horizon, id.fit.k_step_fit_pct,
            id.fit.free_run_fit_pct, id.rls_ls_rel_diff
        );
        check(&id.model, &truth(), &tol, &format!("seed {seed}"));
        assert!(id.fit.on_validation_data);
        assert_eq!(id.fit.samples_rejected, 0);
        assert_eq!(id.fit.k_step_horizon, 50);
        assert!(
            id.fit.one_step_fit_pct > 99.9 && id.fit.k_step_fit_pct > 95.0 && id.fit.free_run_fit_pct > 90.0,
            "{:?}",
            id.fit
        );
        assert!(id.rls_ls_rel_diff < 1e-8, "final RLS vs LS {}", id.rls_ls_rel_diff);
        // The fitting part is 70 % of the recording, minus the first rows needing a full history.
        assert_eq!(id.fit_end, 4200);
        assert_eq!(id.fit.samples_used, 4200 - 2);
    }
}

#[test]
fn noise_free_data_give_the_truth_to_pso_precision() {
    // No noise: the separable cost is zero only at the true dead-zone, so what is left is the PSO's
    // convergence (30 × 100) and rounding.
    let tol = Tol { breakpoint: 5e-4, slope: 5e-4, a: 1e-5, b_rel: 1e-3, gain_rel: 1e-4 };
    for seed in 1..=3 {
        let rec = equation_noise_recording(60.0, 0.0, seed);
        let id = identify(&rec, &truth_orders()).unwrap();
        check(&id.model, &truth(), &tol, &format!("noise-free seed {seed}"));
        assert!(id.fit.k_step_fit_pct > 99.9, "{:?}", id.fit);
    }
}

/// `integrator: true` holds A(1) at 0. An integrating truth (poles 1 and 0.85) is recovered with
/// A(1) = 0 to rounding, and at least as well as by the free fit; on the near-integrator truth
/// (A(1) = 5e-4) the constraint is a real one: it costs one-step fit.
#[test]
fn an_integrator_is_identified_with_a_root_exactly_at_one() {
    let mut t = truth();
    t.arx.a = vec![-1.85, 0.85];
    let tol = Tol { breakpoint: 0.03, slope: 0.01, a: 2e-3, b_rel: 0.08, gain_rel: 0.02 };
    for seed in 1..=3 {
        let mut plant = EquationNoisePlant::new(t.clone(), Y0, 2e-5, seed ^ 0x5eed);
        let rec = epa::ident::record_closed_loop(&mut plant, &excitation(60.0, seed), &Default::default());
        let fixed = identify(&rec, &IdentConfig { integrator: true, ..truth_orders() }).unwrap();
        let free = identify(&rec, &truth_orders()).unwrap();
        let a_at_1 = 1.0 + fixed.model.arx.a.iter().sum::<f64>();
        assert!(a_at_1.abs() < 1e-12, "seed {seed}: A(1) = {a_at_1:e}");
        assert!(fixed.rls_ls_rel_diff <= 1e-6, "seed {seed}: RLS agrees with least squares on the free parameters");
        check(&fixed.model, &t, &tol, &format!("integrator, seed {seed}"));
        let err = |m: &Hammerstein| m.arx.a.iter().zip(&t.arx.a).map(|(x, r)| (x - r).abs()).fold(0.0, f64::max);
        assert!(err(&fixed.model) <= err(&free.model) + 1e-4, "seed {seed}: the constraint holds the truth");
    }
    let rec = equation_noise_recording(60.0, 2e-5, 1);
    let fixed = identify(&rec, &IdentConfig { integrator: true, ..truth_orders() }).unwrap();
    let free = identify(&rec, &truth_orders()).unwrap();
    assert!(
        fixed.fit.one_step_fit_pct < free.fit.one_step_fit_pct,
        "a truth with A(1) = 5e-4 fits worse as an integrator: {} vs {} %",
        fixed.fit.one_step_fit_pct,
        free.fit.one_step_fit_pct
    );
}

/// The truth's ARX (noise-free) with its valve gain B stepped by `gain` from sample `switch` on:
/// a rig that changed during the recording. Written out here, like `EquationNoisePlant`.
struct GainStep {
    m: Hammerstein,
    dev: Vec<f64>,
    ud: Vec<f64>,
    switch: usize,
    gain: f64,
}

impl epa::model::Plant for GainStep {
    fn output(&self) -> f64 {
        self.dev.last().unwrap() + Y0
    }
    fn step(&mut self, u: f64) {
        self.ud.push(self.m.deadzone.apply(u));
        let t = self.dev.len();
        let g = if t >= self.switch { self.gain } else { 1.0 };
        let mut v = 0.0;
        for (i, ai) in self.m.arx.a.iter().enumerate() {
            if let Some(j) = t.checked_sub(1 + i) {
                v -= ai * self.dev[j];
            }
        }
        for (i, bi) in self.m.arx.b.iter().enumerate() {
            if let Some(j) = t.checked_sub(self.m.arx.nk + i) {
                v += g * bi * self.ud[j];
            }
        }
        self.dev.push(v);
    }
    fn ts(&self) -> f64 {
        TS
    }
}

/// λ < 1 (DESIGN.md §2's forgetting factor): the valve gain rises by half at 20 s of a 60 s
/// recording (fitted on its first 42 s). With λ = 0.998, a memory of ≈ 500 samples, the ARX has the
/// gain the rig ended with; with λ = 1 it averages the two. Each final RLS pass agrees with least
/// squares under its own weights, and the λ model predicts the held-out tail (after the change) better.
#[test]
fn a_forgetting_factor_identifies_the_rig_as_it_ended() {
    let mut plant = GainStep { m: truth(), dev: vec![0.0], ud: Vec::new(), switch: 2000, gain: 1.5 };
    let rec = epa::ident::record_closed_loop(&mut plant, &excitation(60.0, 2), &Default::default());
    let plain = identify(&rec, &truth_orders()).unwrap();
    let forgetting = identify(&rec, &IdentConfig { rls_lambda: 0.998, ..truth_orders() }).unwrap();
    // Steady speed at a command of ±3 V (the dead-zone search is unweighted, so break points and
    // B trade off: compare what the model does with a command, not B alone).
    let speed = |m: &Hammerstein, u: f64, gain: f64| gain * velocity_gain(&m.arx) * m.deadzone.apply(u);
    for u in [3.0, -3.0] {
        let late = speed(&truth(), u, 1.5);
        let (vp, vf) = (speed(&plain.model, u, 1.0), speed(&forgetting.model, u, 1.0));
        println!("speed at {u} V: λ = 1 {vp:.4}, λ = 0.998 {vf:.4}, the rig after the change {late:.4} m/s");
        // Within 5 %: the unweighted dead-zone, fitted across both gains, leaves 0.3–3.2 % today.
        assert!(((vf - late) / late).abs() < 0.05, "λ = 0.998 at {u} V: {vf} vs {late}");
        assert!(((vp - late) / late).abs() > 0.1, "λ = 1 averages before and after at {u} V: {vp} vs {late}");
    }
    for id in [&plain, &forgetting] {
        assert!(id.rls_ls_rel_diff <= 1e-6, "RLS vs weighted least squares: {:e}", id.rls_ls_rel_diff);
    }
    assert!(forgetting.notes.iter().any(|n| n.contains("λ = 0.998")), "{:?}", forgetting.notes);
    assert!(forgetting.fit.k_step_fit_pct > plain.fit.k_step_fit_pct, "{:?} vs {:?}", forgetting.fit, plain.fit);
    let e = identify(&rec, &IdentConfig { rls_lambda: 1.5, ..truth_orders() }).unwrap_err().to_string();
    assert!(e.contains("forgetting factor λ must be in (0, 1]"), "{e}");
}

#[test]
fn recovers_the_truth_from_measurement_noise_across_seeds() {
    // White noise on y is not the ARX noise structure: least squares is slightly biased on A.
    let tol = Tol { breakpoint: 0.03, slope: 0.01, a: 1e-2, b_rel: 0.2, gain_rel: 0.05 };
    for seed in 1..=4 {
        let rec = measurement_noise_recording(60.0, 2e-5, seed);
        let id = identify(&rec, &truth_orders()).unwrap();
        check(&id.model, &truth(), &tol, &format!("seed {seed}"));
        assert!(id.fit.k_step_fit_pct > 95.0, "{:?}", id.fit);
    }
}

#[test]
fn recovers_a_two_sample_delay() {
    let mut t = truth();
    t.arx.nk = 2;
    let mut plant = EquationNoisePlant::new(t.clone(), Y0, 2e-5, 11);
    let rec = epa::ident::record_closed_loop(&mut plant, &excitation(60.0, 11), &epa::ident::PositionHold::default());
    let id = identify(&rec, &IdentConfig { nk: 2, ..truth_orders() }).unwrap();
    assert_eq!(id.model.arx.nk, 2);
    check(&id.model, &t, &Tol { breakpoint: 0.03, slope: 0.01, a: 2e-3, b_rel: 0.08, gain_rel: 0.02 }, "nk = 2");
}

#[test]
fn end_stop_samples_are_rejected_and_that_matters() {
    let tol = Tol { breakpoint: 0.03, slope: 0.01, a: 2e-3, b_rel: 0.1, gain_rel: 0.03 };
    for seed in 1..=3 {
        let rec = end_stop_recording(60.0, 2e-5, seed);
        assert!(rec.y.iter().filter(|&&v| v >= 0.5 - 1e-12).count() > 50, "the recording must hit the stop");
        let id = identify(&rec, &truth_orders()).unwrap();
        assert!(id.rejected_samples > 100 && id.fit.samples_rejected == id.rejected_samples);
        assert!(id.notes.iter().any(|n| n.contains("rejected")), "{:?}", id.notes);
        check(&id.model, &truth(), &tol, &format!("seed {seed} with rejection"));
        // Without rejection the stops corrupt the model: on the validation windows clear of the
        // stops (where the model should hold), its 50-step prediction is clearly worse.
        let naive = identify(&rec, &IdentConfig { end_stops: None, ..truth_orders() }).unwrap();
        let clear: Vec<usize> =
            (4200..rec.len()).filter(|&t| rec.y[t - 52..=t].iter().all(|&v| v > 0.005 && v < 0.495)).collect();
        assert!(clear.len() > 500);
        let fit = |m: &Hammerstein| epa::ident::nrmse_fit(&rec.y, &m.predict(&rec.u, &rec.y, 50), &clear).unwrap();
        let (good, bad) = (fit(&id.model), fit(&naive.model));
        println!("seed {seed}: 50-step fit on clear windows, with rejection {good:.2} %, without {bad:.2} %");
        assert!(good > 95.0 && good > bad + 0.5, "seed {seed}: with rejection {good:.2} %, without {bad:.2} %");
        let a_err = |m: &Hammerstein| (m.arx.a[0] - truth().arx.a[0]).abs();
        assert!(a_err(&naive.model) > a_err(&id.model), "seed {seed}");
    }
}

#[test]
fn k_step_cost_also_recovers_the_truth() {
    let rec = equation_noise_recording(40.0, 2e-5, 3);
    let cfg = IdentConfig {
        cost: PredictionCost::KStep(10),
        pso: PsoConfig { particles: 20, iterations: 40, ..Default::default() },
        ..truth_orders()
    };
    let id = identify(&rec, &cfg).unwrap();
    check(
        &id.model,
        &truth(),
        &Tol { breakpoint: 0.05, slope: 0.02, a: 3e-3, b_rel: 0.1, gain_rel: 0.03 },
        "k-step cost",
    );
}

#[test]
fn same_seed_same_model_and_thread_count_does_not_matter() {
    let rec = equation_noise_recording(30.0, 2e-5, 2);
    let cfg = truth_orders();
    let a = identify(&rec, &cfg).unwrap();
    let b = identify(&rec, &cfg).unwrap();
    assert_eq!(a.model, b.model);
    let par = IdentConfig { pso: PsoConfig { parallel: true, ..cfg.pso.clone() }, ..cfg.clone() };
    assert_eq!(a.model, identify(&rec, &par).unwrap().model);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    assert_eq!(a.model, pool.install(|| identify(&rec, &par).unwrap()).model);
    let other = IdentConfig { pso: PsoConfig { seed: 99, ..cfg.pso.clone() }, ..cfg };
    assert_ne!(a.pso.history, identify(&rec, &other).unwrap().pso.history);
}

#[test]
fn model_file_reproduces_its_fit_figures() {
    let rec = equation_noise_recording(60.0, 2e-5, 4);
    let id = identify(&rec, &truth_orders()).unwrap();
    let mf = ModelFile::from_json(&id.model_file("synthetic").to_json()).unwrap();
    // JSON text → f64 is exact to within an ulp or so (serde_json without `float_roundtrip`).
    let close = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| (x - y).abs() <= 4.0 * f64::EPSILON * y.abs());
    let (m, t) = (mf.hammerstein(), &id.model);
    assert!(close(&m.arx.a, &t.arx.a) && close(&m.arx.b, &t.arx.b), "{m:?} vs {t:?}");
    let (d, e) = (m.deadzone, t.deadzone);
    assert!(close(&[d.b_l, d.b_r, d.m_l, d.m_r], &[e.b_l, e.b_r, e.m_l, e.m_r]));
    let f = mf.fit.as_ref().unwrap();
    assert!(close(
        &[f.k_step_fit_pct, f.one_step_fit_pct, f.free_run_fit_pct],
        &[id.fit.k_step_fit_pct, id.fit.one_step_fit_pct, id.fit.free_run_fit_pct]
    ));
    assert_eq!((f.samples_used, f.samples_rejected, f.on_validation_data), (id.fit.samples_used, 0, true));
    assert!(mf.source.as_deref().unwrap().contains("held-out tail 4200..6000"));
    // The k-step figure is what `Hammerstein::predict` gives on the recording (operating point y[0]):
    // recompute the NRMSE by hand over the tail.
    let p = mf.hammerstein().predict(&rec.u, &rec.y, 50);
    let tail = &rec.y[4200..];
    let mean = tail.iter().sum::<f64>() / tail.len() as f64;
    let num: f64 = tail.iter().zip(&p[4200..]).map(|(a, b)| (a - b).powi(2)).sum();
    let den: f64 = tail.iter().map(|a| (a - mean).powi(2)).sum();
    assert_relative_eq!(100.0 * (1.0 - (num / den).sqrt()), id.fit.k_step_fit_pct, epsilon = 1e-9);
}

fn data_error(r: Result<epa::ident::Identification, IdentError>) -> String {
    match r {
        Err(e @ IdentError::Data(_)) => e.to_string(),
        Err(e) => panic!("expected a data error, got {e}"),
        Ok(_) => panic!("expected a data error, got a model"),
    }
}

#[test]
fn unusable_data_is_refused_with_a_reason() {
    let cfg = truth_orders();
    let rec = equation_noise_recording(20.0, 2e-5, 1);
    let n = rec.len();
    let e = data_error(identify_signals(&vec![0.7; n], &rec.y, TS, &cfg));
    assert!(e.contains("no excitation") && e.contains("constant"), "{e}");
    let e = data_error(identify_signals(&rec.u, &vec![0.25; n], TS, &cfg));
    assert!(e.contains("no motion"), "{e}");
    let pos: Vec<f64> = rec.u.iter().map(|v| v.abs() + 0.1).collect();
    let e = data_error(identify_signals(&pos, &rec.y, TS, &cfg));
    assert!(e.contains("one side of zero"), "{e}");
    let e = data_error(identify_signals(&rec.u[..150], &rec.y[..150], TS, &cfg));
    assert!(e.contains("too short"), "{e}");
    // Everything beyond the stroke (a recording in other coordinates): all rejected.
    let shifted: Vec<f64> = rec.y.iter().map(|v| v + 1.0).collect();
    let e = data_error(identify_signals(&rec.u, &shifted, TS, &cfg));
    assert!(e.contains("too short") && e.contains("end stops"), "{e}");
    let ok = identify_signals(&rec.u, &shifted, TS, &IdentConfig { end_stops: None, ..truth_orders() });
    assert!(ok.is_ok());
    let mut nan = rec.y.clone();
    nan[77] = f64::NAN;
    assert!(data_error(identify_signals(&rec.u, &nan, TS, &cfg)).contains("sample 77"));
}

#[test]
fn bad_settings_are_refused() {
    let rec = equation_noise_recording(20.0, 2e-5, 1);
    let bad = [
        IdentConfig { na: 0, ..Default::default() },
        IdentConfig { nk: 0, ..Default::default() },
        IdentConfig { fit_fraction: 1.0, ..Default::default() },
        IdentConfig { k_step_horizon: 0, ..Default::default() },
        IdentConfig { cost: PredictionCost::KStep(0), ..Default::default() },
        IdentConfig { end_stops: Some(EndStops { lower: 0.5, upper: 0.0, margin: 0.0 }), ..Default::default() },
        IdentConfig { rls_delta: 0.0, ..Default::default() },
    ];
    for cfg in bad {
        assert!(matches!(identify(&rec, &cfg), Err(IdentError::Config(_))), "{cfg:?}");
    }
}
