//! Excitation signals by hand, the position hold keeping the piston in its stroke, fit measures.

mod ident_support;

use approx::assert_relative_eq;
use epa::ident::{
    free_run_from, nrmse_fit, nrmse_fit_all, record_closed_loop, Excitation, Multisine, PositionHold, RandomSteps,
};
use epa::model::{HammersteinSim, Plant};
use ident_support::*;

#[test]
fn paper_multisine_values_by_hand() {
    let m = Multisine::paper_eq1();
    // u(t) = 3 cos(2π·0.05t) + 0.8 cos(2π·0.5t) + 0.5 cos(2π·0.2t)
    assert_relative_eq!(m.value(0.0), 4.3, epsilon = 1e-12);
    assert_relative_eq!(m.value(10.0), -3.0 + 0.8 + 0.5, epsilon = 1e-12);
    assert_relative_eq!(
        m.value(1.25),
        3.0 * (0.125 * std::f64::consts::PI).cos()
            + 0.8 * (1.25 * std::f64::consts::PI).cos()
            + 0.5 * (0.5 * std::f64::consts::PI).cos(),
        epsilon = 1e-12
    );
    let s = Excitation::paper().samples(2001, 0.01).unwrap();
    assert_relative_eq!(s[1000], m.value(10.0), epsilon = 1e-12);
}

#[test]
fn schroeder_multisine_has_its_rms_and_a_low_crest_factor() {
    let m = Multisine::schroeder(0.2, 25, 1.0).unwrap();
    assert_eq!(m.tones.len(), 25);
    assert_relative_eq!(m.tones[0].frequency, 0.2, epsilon = 1e-12);
    assert_relative_eq!(m.tones[24].frequency, 5.0, epsilon = 1e-12);
    // One period (5 s) sampled finely: the rms of harmonics over a period is exact.
    let x: Vec<f64> = (0..5000).map(|k| m.value(k as f64 * 0.001)).collect();
    let rms = (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt();
    assert_relative_eq!(rms, 1.0, epsilon = 1e-9);
    let peak = x.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    // Equal phases would peak at √(2·25) ≈ 7.1 × rms: Schroeder stays far below.
    assert!(peak / rms < 2.2, "crest factor {}", peak / rms);
    let flat = Multisine { tones: m.tones.iter().map(|t| epa::ident::Tone { phase: 0.0, ..*t }).collect() };
    assert_relative_eq!(flat.value(0.0), 50f64.sqrt(), epsilon = 1e-9);
    assert!(Multisine::schroeder(0.0, 3, 1.0).is_err());
    assert!(Multisine::schroeder(1.0, 0, 1.0).is_err());
}

#[test]
fn random_steps_hold_levels_within_limits() {
    let rs = RandomSteps { amplitude: 3.0, min_hold: 0.15, max_hold: 0.6, seed: 5 };
    let s = rs.samples(10_000, 0.01).unwrap();
    assert_eq!(s.len(), 10_000);
    assert!(s.iter().all(|v| v.abs() <= 3.0));
    let mut runs = vec![];
    let mut len = 1;
    for w in s.windows(2) {
        if w[1] == w[0] {
            len += 1;
        } else {
            runs.push(len);
            len = 1;
        }
    }
    assert!(runs.len() > 20);
    assert!(runs.iter().all(|&r| (15..=60).contains(&r)), "{runs:?}");
    assert_eq!(s, rs.samples(10_000, 0.01).unwrap());
    assert_ne!(s, RandomSteps { seed: 6, ..rs }.samples(10_000, 0.01).unwrap());
    assert!(RandomSteps { min_hold: 0.0, ..rs }.samples(10, 0.01).is_err());
}

#[test]
fn position_hold_keeps_the_piston_in_the_stroke_where_open_loop_leaves_it() {
    for seed in 1..=4 {
        let e = excitation(120.0, seed);
        let mut held = HammersteinSim::new(truth(), TS, Y0);
        let rec = record_closed_loop(&mut held, &e, &PositionHold::default());
        let (lo, hi) = rec.y.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
        assert!(lo > 0.05 && hi < 0.45, "seed {seed}: held piston wandered to {lo}..{hi} m");
        // The valve still sees the excitation: it spans most of the ±5 V range.
        let umax = rec.u.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        assert!(umax > 4.0 && umax <= 5.0);
        let mut open = HammersteinSim::new(truth(), TS, Y0);
        let rec = record_closed_loop(&mut open, &e, &PositionHold { kp: 0.0, ..Default::default() });
        assert!(rec.y.iter().any(|&v| !(0.0..=0.5).contains(&v)), "seed {seed}: open loop stayed in the stroke");
    }
}

#[test]
fn closed_loop_recording_has_the_plant_timing() {
    // y[k] is the output before u[k] acts: re-simulating the recorded u reproduces y exactly.
    let mut sim = HammersteinSim::new(truth(), TS, Y0);
    let rec = record_closed_loop(&mut sim, &excitation(10.0, 1), &PositionHold::default());
    let y = truth().simulate(&rec.u, Y0);
    for (a, b) in y.iter().zip(&rec.y) {
        assert_relative_eq!(*a, *b, epsilon = 1e-15);
    }
    assert_eq!(rec.r.as_ref().unwrap()[0], 0.25);
    assert_relative_eq!(rec.ts(), TS, epsilon = 1e-12);
    let hold = PositionHold::default();
    assert_eq!(hold.command(9.0, 0.25), 5.0);
    assert_relative_eq!(hold.command(0.0, 0.35), -1.0, epsilon = 1e-12);
}

#[test]
fn nrmse_fit_by_hand() {
    let y = [1.0, 2.0, 3.0, 4.0];
    assert_relative_eq!(nrmse_fit_all(&y, &y).unwrap(), 100.0);
    assert_relative_eq!(nrmse_fit_all(&y, &[2.5; 4]).unwrap(), 0.0, epsilon = 1e-12);
    // ‖y − ŷ‖ = 1 (one sample off by 1), ‖y − ȳ‖ = √5.
    assert_relative_eq!(
        nrmse_fit_all(&y, &[1.0, 2.0, 3.0, 5.0]).unwrap(),
        100.0 * (1.0 - 1.0 / 5f64.sqrt()),
        epsilon = 1e-12
    );
    assert_relative_eq!(nrmse_fit(&y, &[0.0, 2.0, 3.0, 0.0], &[1, 2]).unwrap(), 100.0);
    assert!(nrmse_fit(&y, &y, &[]).is_none());
    assert!(nrmse_fit_all(&[1.0; 3], &[1.0; 3]).is_none());
}

#[test]
fn free_run_from_measured_initial_conditions_is_exact_on_noise_free_data() {
    let mut sim = HammersteinSim::new(truth(), TS, Y0);
    let rec = record_closed_loop(&mut sim, &excitation(20.0, 2), &PositionHold::default());
    for start in [2, 500, 1500] {
        let f = free_run_from(&truth(), &rec.u, &rec.y, Y0, start, 2000);
        for (a, b) in f[start..2000].iter().zip(&rec.y[start..2000]) {
            assert_relative_eq!(*a, *b, epsilon = 1e-12);
        }
        assert_eq!(&f[..start], &rec.y[..start]);
    }
    // And it truly runs free: with a wrong model it departs from the data.
    let mut wrong = truth();
    wrong.arx.b[0] *= 1.2;
    let f = free_run_from(&wrong, &rec.u, &rec.y, Y0, 500, 2000);
    assert!((f[1999] - rec.y[1999]).abs() > 1e-3);
    let _ = sim.output();
}
