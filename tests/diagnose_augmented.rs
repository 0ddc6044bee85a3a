//! The augmented-model simulator against independent references: the plain Hammerstein model,
//! hand-written operators (play, clip, delay) and analytic responses of an integrator plant.

use approx::assert_relative_eq;
use epa::model::augmented::{self, AugmentedModel, Effect};
use epa::model::{Arx, DeadZone, Hammerstein, ModelFile};

const TS: f64 = 0.01;

fn plant() -> Hammerstein {
    // A near-integrator with a velocity lag (p = 0.8) and an asymmetric dead-zone.
    Hammerstein::new(
        DeadZone::new(-0.6, 0.4, 0.9, 1.1).unwrap(),
        Arx::new(vec![-1.8, 0.8], vec![0.0004, 0.0002], 1).unwrap(),
    )
    .unwrap()
}

/// A pure integrator: velocity = K · u exactly one sample after the command, no dead-zone.
fn integrator(k: f64) -> Hammerstein {
    Hammerstein::new(DeadZone::identity(), Arx::new(vec![-1.0], vec![k * TS], 1).unwrap()).unwrap()
}

fn aug(base: Hammerstein, effects: Vec<Effect>) -> AugmentedModel {
    AugmentedModel::new(base, TS, effects).unwrap()
}

fn input(n: usize) -> Vec<f64> {
    (0..n)
        .map(|k| {
            let t = k as f64 * TS;
            3.0 * (2.0 * std::f64::consts::PI * 0.3 * t).sin() + 1.2 * (2.0 * std::f64::consts::PI * 1.7 * t).cos()
        })
        .collect()
}

fn assert_all_close(a: &[f64], b: &[f64], eps: f64) {
    assert_eq!(a.len(), b.len());
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert!((x - y).abs() <= eps, "sample {i}: {x} vs {y}");
    }
}

/// Integrator × an air spring `s² + 2ζω s + ω²`, its poles sampled exactly (z = e^{s·Ts}), B = 1e-3.
fn sprung(w: f64, zeta: f64) -> Hammerstein {
    let s = nalgebra::Complex::new(-zeta * w, w * (1.0f64 - zeta * zeta).sqrt());
    let z = (s * TS).exp();
    let a_poly = epa::control::poly::from_roots(&[nalgebra::Complex::new(1.0, 0.0), z, z.conj()]);
    Hammerstein::new(DeadZone::identity(), Arx::new(a_poly[1..].to_vec(), vec![1e-3], 1).unwrap()).unwrap()
}

/// The ringing period (s) of `v` about `axis`, from its first and last zero crossings.
fn ringing_period(v: &[f64], axis: f64) -> f64 {
    let crossings: Vec<usize> =
        (1..v.len()).filter(|&i| (v[i] - axis).signum() != (v[i - 1] - axis).signum()).collect();
    2.0 * (crossings[crossings.len() - 1] - crossings[0]) as f64 * TS / (crossings.len() - 1) as f64
}

#[test]
fn without_effects_it_is_the_plain_hammerstein_model() {
    let m = plant();
    let a = aug(m.clone(), vec![]);
    let u = input(600);
    let mut y = m.simulate(&u, 0.12);
    // Add a deterministic "measurement error" so predictions differ from the data.
    for (i, v) in y.iter_mut().enumerate() {
        *v += 1e-4 * ((i * 7919) % 13) as f64 / 13.0;
    }
    assert_all_close(&a.simulate(&u, 0.12), &m.simulate(&u, 0.12), 1e-13);
    for k in [1, 3, 10, 50] {
        assert_all_close(&a.predict(&u, &y, k), &m.predict(&u, &y, k), 1e-12);
    }
}

#[test]
fn integer_dead_time_equals_a_longer_nk() {
    let m = plant();
    let mut longer = m.clone();
    longer.arx.nk += 4;
    let a = aug(m, vec![Effect::DeadTime { delay_s: 4.0 * TS }]);
    let u = input(500);
    assert_all_close(&a.simulate(&u, 0.0), &longer.simulate(&u, 0.0), 1e-13);
    let y = longer.simulate(&u, 0.0);
    for k in [1, 10, 50] {
        let p = a.predict(&u, &y, k);
        let r = longer.predict(&u, &y, k);
        // Both exact on noise-free data after their (different) start-up windows.
        assert_all_close(&p[60..], &r[60..], 1e-12);
    }
}

/// A held command delayed by 2.25 samples holds the older command for the first quarter of each
/// sample: the flow mixes the two commands' dead-zone outputs (the dead zone acts on what the valve
/// sees at each instant).
#[test]
fn fractional_dead_time_mixes_the_dead_zone_outputs() {
    let m = plant();
    let a = aug(m.clone(), vec![Effect::DeadTime { delay_s: 2.25 * TS }]);
    let linear = Hammerstein::new(DeadZone::identity(), m.arx.clone()).unwrap();
    // A slow sine with sample-to-sample chatter on it, which mixing the commands themselves would
    // halve before the dead zone.
    let u: Vec<f64> = input(400).iter().enumerate().map(|(t, v)| v + if t % 2 == 0 { 1.0 } else { -1.0 }).collect();
    let flow: Vec<f64> = (0..u.len())
        .map(|t| {
            let at = |i: isize| if i < 0 { 0.0 } else { m.deadzone.apply(u[i as usize]) };
            0.75 * at(t as isize - 2) + 0.25 * at(t as isize - 3)
        })
        .collect();
    let y = a.simulate(&u, 0.0);
    assert_all_close(&y, &linear.simulate(&flow, 0.0), 1e-13);
    // The commands mixed before the dead zone give another response: the reference tells them apart.
    let mixed_commands: Vec<f64> = (0..u.len())
        .map(|t| {
            let at = |i: isize| if i < 0 { 0.0 } else { u[i as usize] };
            m.deadzone.apply(0.75 * at(t as isize - 2) + 0.25 * at(t as isize - 3))
        })
        .collect();
    let other = linear.simulate(&mixed_commands, 0.0);
    let gap = y.iter().zip(&other).map(|(p, q)| (p - q).abs()).fold(0.0, f64::max);
    assert!(gap > 1e-4, "mixing the commands differs by only {gap} m");
}

#[test]
fn valve_saturation_clips_before_the_dead_zone() {
    let m = plant();
    let a = aug(m.clone(), vec![Effect::ValveSaturation { u_sat_v: 2.0 }]);
    let u = input(400);
    let clipped: Vec<f64> = u.iter().map(|v| v.clamp(-2.0, 2.0)).collect();
    assert_all_close(&a.simulate(&u, 0.05), &m.simulate(&clipped, 0.05), 1e-13);
}

#[test]
fn sensor_drift_adds_a_ramp_and_prediction_removes_it() {
    let m = plant();
    let rate = 2e-4;
    let a = aug(m.clone(), vec![Effect::SensorDrift { rate_m_s: rate }]);
    let u = input(400);
    let plain = m.simulate(&u, 0.1);
    let sim = a.simulate(&u, 0.1);
    for (t, (s, p)) in sim.iter().zip(&plain).enumerate() {
        assert_relative_eq!(*s, p + rate * t as f64 * TS, epsilon = 1e-13);
    }
    // The drifting recording is predicted exactly by the augmented model, not by the plain one.
    let pa = a.predict(&u, &sim, 50);
    assert_all_close(&pa, &sim, 1e-12);
    let pp = m.predict(&u, &sim, 50);
    let worst = pp.iter().zip(&sim).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    assert!(worst > 0.5 * rate * 50.0 * TS, "plain model should miss the drift: {worst}");
}

/// Independent play operator (total width `w`), starting centred.
fn play(x: &[f64], w: f64) -> Vec<f64> {
    let mut b = x[0];
    x.iter()
        .map(|&v| {
            if v > b + w / 2.0 {
                b = v - w / 2.0;
            } else if v < b - w / 2.0 {
                b = v + w / 2.0;
            }
            b
        })
        .collect()
}

#[test]
fn backlash_is_a_play_operator_and_the_observer_tracks_it() {
    let m = plant();
    let w = 0.002;
    let a = aug(m.clone(), vec![Effect::Backlash { play_m: w }]);
    let u = input(800);
    let x = m.simulate(&u, 0.2);
    let y = play(&x, w);
    assert_all_close(&a.simulate(&u, 0.2), &y, 1e-13);
    // On noise-free data the observer recovers the hidden piston position: predictions are exact.
    for k in [1, 10, 50] {
        let p = a.predict(&u, &y, k);
        assert_all_close(&p[100..], &y[100..], 1e-10);
    }
}

#[test]
fn supply_pressure_drift_scales_the_gain_by_its_power_of_the_supply() {
    // A pure integrator has no air spring to soften: only the gain follows p(t)/p(0) = 1 + r t.
    let k = 0.05;
    let rate = -0.01;
    let a = aug(integrator(k), vec![Effect::SupplyPressureDrift { pressure_rate_per_s: rate }]);
    let u = vec![2.0; 3000];
    let y = a.simulate(&u, 0.0);
    let gamma = epa::model::augmented::SUPPLY_GAIN_EXPONENT;
    // y(t) = Σ_{j<t} K u Ts (1 + r j Ts)^γ (one sample of delay).
    let mut expect = 0.0;
    for (t, yt) in y.iter().enumerate() {
        assert_relative_eq!(*yt, expect, max_relative = 1e-10, epsilon = 1e-15);
        expect += k * 2.0 * TS * (1.0 + rate * t as f64 * TS).powf(gamma);
    }
    assert!(y[2999] < k * 2.0 * 2999.0 * TS, "a falling supply slows the piston");
}

#[test]
fn supply_pressure_drift_softens_the_air_spring_as_the_supply_falls() {
    // Integrator × an air spring at 40 rad/s; the supply falls to 64 % of its start over 36 s, so
    // the spring ends near 0.8 × 40 = 32 rad/s. Reference: the ringing period of the velocity after
    // a short pulse, early and late, from its zero crossings.
    let w = 40.0;
    let zeta = 0.05;
    let rate = -0.36 / 36.0;
    let m = aug(sprung(w, zeta), vec![Effect::SupplyPressureDrift { pressure_rate_per_s: rate }]);
    let period_at = |t0: f64| {
        let n0 = (t0 / TS) as usize;
        let mut u = vec![0.0; n0 + 200];
        u[n0] = 1.0;
        let y = m.simulate(&u, 0.0);
        let v: Vec<f64> = y.windows(2).map(|p| p[1] - p[0]).collect();
        ringing_period(&v[n0 + 1..n0 + 150], v[n0 + 150])
    };
    // The damped frequency √(ω² − (c₁/2)²) with ω = 40 √(p/p0) at the window's middle (0.75 s
    // after the pulse) and c₁ = 2ζ·40 kept: 39.8 rad/s early, 32.0 rad/s late.
    let expected = |t0: f64| {
        let wt = w * (1.0 + rate * (t0 + 0.75)).sqrt();
        (wt * wt - (zeta * w).powi(2)).sqrt()
    };
    for t0 in [0.0, 35.0] {
        let ringing = 2.0 * std::f64::consts::PI / period_at(t0);
        let e = expected(t0);
        assert!((ringing - e).abs() < 0.02 * e, "ringing at {ringing:.2} rad/s from {t0} s, expected {e:.2} ± 2 %");
    }
}

#[test]
fn air_compressibility_moves_a_model_s_own_air_spring() {
    // Integrator × an air spring at 40 rad/s, ζ = 0.2. The effect puts the spring at 25 rad/s with
    // ζ = 0.08 (not a second one in series): the velocity after a short pulse rings at the damped
    // frequency 25·√(1 − 0.08²) (zero crossings, ±2 %), decays at ζωn = 2/s (envelope over ten
    // periods, ±5 %; the model's own spring decays at 8/s), the steady velocity under a constant
    // command is the model's own, and the whole response is that of an ARX built here from the
    // moved poles, B scaled by Π(1 − z) over the spring's poles new / old.
    let (w, zeta) = (40.0, 0.2);
    let base = sprung(w, zeta);
    let z = (nalgebra::Complex::new(-zeta * w, w * (1.0f64 - zeta * zeta).sqrt()) * TS).exp();
    let (wn, zn) = (25.0, 0.08);
    let m = aug(base.clone(), vec![Effect::AirCompressibility { wn_rad_s: wn, zeta: zn }]);
    let mut u = vec![0.0; 800];
    u[0] = 1.0;
    let y = m.simulate(&u, 0.0);
    let v: Vec<f64> = y.windows(2).map(|p| p[1] - p[0]).collect();
    let base_v = v[790];
    let period = ringing_period(&v[1..700], base_v);
    let wd = wn * (1.0f64 - zn * zn).sqrt();
    let ringing = 2.0 * std::f64::consts::PI / period;
    assert!((ringing - wd).abs() < 0.02 * wd, "rings at {ringing:.2} rad/s, expected {wd:.2} ± 2 %");
    // Envelope: the largest swing in the first and the eleventh period.
    let p = (2.0 * std::f64::consts::PI / wd / TS).round() as usize;
    let swing = |from: usize| v[from..from + p].iter().fold(0.0f64, |a, x| a.max((x - base_v).abs()));
    let decay = (swing(5) / swing(5 + 10 * p)).ln() / (10.0 * p as f64 * TS);
    assert!((decay - zn * wn).abs() < 0.05 * zn * wn, "decays at {decay:.3} /s, expected {:.3} ± 5 %", zn * wn);
    let steady = |m: &AugmentedModel| {
        let y = m.simulate(&[1.0; 1500], 0.0);
        y[1499] - y[1498]
    };
    assert_relative_eq!(steady(&m), steady(&aug(base.clone(), vec![])), max_relative = 1e-6);
    let s2 = nalgebra::Complex::new(-zn * wn, wn * (1.0f64 - zn * zn).sqrt());
    let z2 = (s2 * TS).exp();
    let one = nalgebra::Complex::new(1.0, 0.0);
    let a2 = epa::control::poly::from_roots(&[one, z2, z2.conj()]);
    let scale = ((one - z2) * (one - z2.conj())).re / ((one - z) * (one - z.conj())).re;
    let reference =
        Hammerstein::new(DeadZone::identity(), Arx::new(a2[1..].to_vec(), vec![1e-3 * scale], 1).unwrap()).unwrap();
    let u = input(600);
    assert_all_close(&m.simulate(&u, 0.0), &aug(reference, vec![]).simulate(&u, 0.0), 1e-9);
    // Beyond a quarter of the sampling frequency the moved spring would leave the right half of
    // the z-plane (where a load change could no longer find it): refused, by name.
    let e = AugmentedModel::new(base, TS, vec![Effect::AirCompressibility { wn_rad_s: 200.0, zeta: 0.1 }])
        .unwrap_err()
        .to_string();
    assert!(e.contains("air_compressibility") && e.contains("quarter of the sampling frequency"), "{e}");
}

#[test]
fn a_load_change_acts_on_the_moved_air_spring() {
    // The spring moved from 40 to 30 rad/s (ζ = 0.05 kept); from 20 s on the mass is × 4, which
    // halves the moved spring's frequency (and its damping ratio): 15 rad/s. Reference: the
    // ringing after a pulse late in the recording against the exact damped frequency of
    // s² + (2·0.05·30/4) s + 30²/4, ±2 %.
    let zeta = 0.05;
    let m = aug(
        sprung(40.0, zeta),
        vec![Effect::LoadChange { at_s: 20.0, mass_factor: 4.0 }, Effect::AirCompressibility { wn_rad_s: 30.0, zeta }],
    );
    let n0 = 2500;
    let mut u = vec![0.0; n0 + 400];
    u[n0] = 1.0;
    let y = m.simulate(&u, 0.0);
    let v: Vec<f64> = y.windows(2).map(|p| p[1] - p[0]).collect();
    // The ringing decays slowly (0.19 /s): its axis is the mean over whole periods, not a late sample.
    let base_v = v[n0 + 2..n0 + 338].iter().sum::<f64>() / 336.0;
    let period = ringing_period(&v[n0 + 1..n0 + 338], base_v);
    let (c1, c0) = (2.0 * zeta * 30.0 / 4.0, 30.0f64 * 30.0 / 4.0);
    let expected = (c0 - c1 * c1 / 4.0).sqrt();
    let ringing = 2.0 * std::f64::consts::PI / period;
    assert!((ringing - expected).abs() < 0.02 * expected, "rings at {ringing:.2} rad/s, expected {expected:.2} ± 2 %");
}

#[test]
fn load_change_slows_the_velocity_lag_and_keeps_the_gain() {
    // Integrator × a first-order velocity lag τ = 50 ms; from 1 s on the mass is ×2, so τ = 100 ms
    // (m dv/dt + c v = force). Analytic reference: the velocity's exact ZOH step response.
    let (k, tau) = (0.05, 0.05);
    let p: f64 = (-TS / tau).exp();
    let base =
        Hammerstein::new(DeadZone::identity(), Arx::new(vec![-(1.0 + p), p], vec![k * TS * (1.0 - p)], 1).unwrap())
            .unwrap();
    let a = aug(base, vec![Effect::LoadChange { at_s: 1.0, mass_factor: 2.0 }]);
    // At rest until 1 s, then a unit command: the heavier mass's response from rest.
    let u: Vec<f64> = (0..400).map(|t| if t >= 100 { 1.0 } else { 0.0 }).collect();
    let y = a.simulate(&u, 0.0);
    let vel = |t: usize| (y[t + 1] - y[t]) / TS;
    for j in [5usize, 10, 20, 50, 200] {
        let expect = k * (1.0 - (-((j + 1) as f64) * TS / (2.0 * tau)).exp());
        assert_relative_eq!(vel(100 + j), expect, max_relative = 1e-9);
    }
    // The velocity gain is unchanged: the same steady velocity as before the change.
    assert_relative_eq!(vel(398), k, max_relative = 1e-6);
}

#[test]
fn direction_asymmetry_changes_the_gain_per_direction() {
    let k = 0.05;
    let a = aug(integrator(k), vec![Effect::DirectionAsymmetry { asymmetry: 0.2 }]);
    let up = a.simulate(&[1.0; 10], 0.0);
    let down = a.simulate(&[-1.0; 10], 0.0);
    assert_relative_eq!(up[9], 9.0 * k * TS * 1.2, max_relative = 1e-12);
    assert_relative_eq!(down[9], -9.0 * k * TS * 0.8, max_relative = 1e-12);
}

#[test]
fn air_compressibility_is_a_second_order_velocity_lag() {
    let k = 0.05;
    let (wn, zeta) = (2.0 * std::f64::consts::PI * 4.0, 0.3);
    let a = aug(integrator(k), vec![Effect::AirCompressibility { wn_rad_s: wn, zeta }]);
    let n = 300;
    let y = a.simulate(&vec![1.0; n], 0.0);
    let wd = wn * (1.0 - zeta * zeta).sqrt();
    let phi = zeta / (1.0 - zeta * zeta).sqrt();
    // Velocity response = K × analytic step response of the 2nd-order lag (Tustin: small error).
    let mut max_err: f64 = 0.0;
    let mut peak: f64 = 0.0;
    for t in 1..n - 1 {
        let v = (y[t + 1] - y[t]) / TS / k;
        // Tustin sees the input step as a ramp over the sample before it: half a sample earlier.
        let tt = (t as f64 + 0.5) * TS;
        let s = 1.0 - (-zeta * wn * tt).exp() * ((wd * tt).cos() + phi * (wd * tt).sin());
        max_err = max_err.max((v - s).abs());
        peak = peak.max(v);
    }
    assert!(max_err < 0.01, "max deviation from the analytic step response {max_err}");
    let os = (-zeta * std::f64::consts::PI / (1.0 - zeta * zeta).sqrt()).exp();
    assert_relative_eq!(peak, 1.0 + os, max_relative = 0.03);
    let v_end = (y[n - 1] - y[n - 2]) / TS / k;
    assert_relative_eq!(v_end, 1.0, max_relative = 1e-3);
}

#[test]
fn end_stop_holds_the_piston_and_releases_it() {
    let k = 0.1;
    let a = aug(integrator(k), vec![Effect::EndStop { y_min_m: -0.01, y_max_m: 0.02 }]);
    let mut u = vec![1.0; 400];
    u.extend(vec![-1.0; 100]);
    let y = a.simulate(&u, 0.0);
    assert_relative_eq!(y[399], 0.02, epsilon = 1e-15);
    assert!(y.iter().all(|&v| (-0.01..=0.02).contains(&v)));
    // Leaves the stop at once when the command reverses.
    assert_relative_eq!(y[410], 0.02 - 10.0 * k * TS, epsilon = 1e-12);
}

#[test]
fn coulomb_friction_needs_breakaway_then_runs_with_the_kinetic_offset() {
    let k = 0.05;
    let f = Effect::CoulombFriction {
        kinetic_v: 0.3,
        breakaway_v: 0.8,
        breakaway_charge_v_s: 0.0,
        stick_velocity_m_s: 0.002,
    };
    let a = aug(integrator(k), vec![f]);
    // Below breakaway: stuck.
    let y = a.simulate(&vec![0.7; 200], 0.0);
    assert!(y.iter().all(|&v| v == 0.0));
    // Above breakaway: first sample with u − breakaway (0.2 V), then u − kinetic (0.7 V): the slip.
    let y = a.simulate(&vec![1.0; 200], 0.0);
    assert_relative_eq!(y[1], k * TS * 0.2, max_relative = 1e-12);
    let v_run = (y[199] - y[198]) / TS;
    assert_relative_eq!(v_run, k * 0.7, max_relative = 1e-12);
    // The observer-based prediction reproduces the noise-free response exactly.
    let u = input(600);
    let y = a.simulate(&u, 0.0);
    assert_all_close(&a.predict(&u, &y, 20)[30..], &y[30..], 1e-12);
}

#[test]
fn breakaway_charge_is_play_on_the_integrated_flow() {
    let k = 0.05;
    // Charge 0.05 V·s, no command offsets, identity dead zone: the held state starts at 0, so the
    // first move spends 0.05 V·s of flow before the piston moves; at 1 V that is 5 samples, and
    // the flow from the 6th sample on moves it.
    let f = Effect::CoulombFriction {
        kinetic_v: 0.0,
        breakaway_v: 0.0,
        breakaway_charge_v_s: 0.05,
        stick_velocity_m_s: 0.002,
    };
    let a = aug(integrator(k), vec![f]);
    let y = a.simulate(&vec![1.0; 100], 0.0);
    assert!(y[..6].iter().all(|&v| v == 0.0), "{:?}", &y[..7]);
    assert_relative_eq!(y[6], k * TS, max_relative = 1e-9);
    // Half the flow, twice the samples.
    let y = a.simulate(&vec![0.5; 100], 0.0);
    assert!(y[..11].iter().all(|&v| v == 0.0) && y[11] > 0.0, "{:?}", &y[..12]);
    // After moving up, a pause and a second move up starts at once; a move down first swings the
    // held state across the whole play, 2 × 0.05 V·s (10 samples at −1 V).
    let mut u = vec![1.0; 30];
    u.extend(vec![0.0; 20]);
    let mut up = u.clone();
    up.extend(vec![1.0; 30]);
    let y = a.simulate(&up, 0.0);
    assert_relative_eq!(y[51] - y[50], k * TS, max_relative = 1e-9);
    let mut down = u;
    down.extend(vec![-1.0; 30]);
    let y = a.simulate(&down, 0.0);
    assert!(y[50..61].windows(2).all(|w| w[1] == w[0]), "{:?}", &y[49..63]);
    assert_relative_eq!(y[61] - y[60], -k * TS, max_relative = 1e-9);
}

/// Why a play and a friction charge are hard to tell apart on a flow-controlled cylinder: on an
/// integrator (velocity = K · flow), a play of width W on the travel and a charge of W / (2K) on
/// the integrated flow are one operator (the play of X = ∫flow, scaled by K), whatever the input.
/// A velocity lag parts them: the charge's excess flow still has to pass the lag, while behind a
/// play the piston has been moving all along.
#[test]
fn a_play_on_the_travel_is_a_charge_on_the_flow_of_an_integrator() {
    let (k, w) = (0.08, 0.002);
    let charge = |c: f64| Effect::CoulombFriction {
        kinetic_v: 0.0,
        breakaway_v: 0.0,
        breakaway_charge_v_s: c,
        stick_velocity_m_s: 0.002,
    };
    let u = input(3000);
    let by_play = aug(integrator(k), vec![Effect::Backlash { play_m: w }]).simulate(&u, 0.1);
    let by_charge = aug(integrator(k), vec![charge(w / (2.0 * k))]).simulate(&u, 0.1);
    let travel = integrator(k).simulate(&u, 0.1);
    let reversals = travel.windows(3).filter(|s| (s[1] - s[0]) * (s[2] - s[1]) < 0.0).count();
    assert!(reversals >= 10, "the input must reverse the motion often: {reversals}");
    assert_all_close(&by_charge, &by_play, 1e-12);
    // Against a hand-written play of the plain integrator's travel, too.
    assert_all_close(&by_play, &play(&travel, w), 1e-12);
    // With a velocity lag the two differ by a good part of the play.
    let lagged =
        Hammerstein::new(DeadZone::identity(), Arx::new(vec![-1.8, 0.8], vec![0.2 * k * TS], 1).unwrap()).unwrap();
    let a = aug(lagged.clone(), vec![Effect::Backlash { play_m: w }]).simulate(&u, 0.1);
    let b = aug(lagged, vec![charge(w / (2.0 * k))]).simulate(&u, 0.1);
    let worst = a.iter().zip(&b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    assert!(worst > 0.2 * w, "a velocity lag should part play and charge: {worst}");
}

#[test]
fn every_effect_is_predicted_exactly_on_its_own_noise_free_data() {
    let all = vec![
        Effect::ValveSaturation { u_sat_v: 2.5 },
        Effect::DeadTime { delay_s: 0.033 },
        Effect::CoulombFriction {
            kinetic_v: 0.2,
            breakaway_v: 0.5,
            breakaway_charge_v_s: 0.02,
            stick_velocity_m_s: 0.003,
        },
        Effect::DirectionAsymmetry { asymmetry: 0.1 },
        Effect::SupplyPressureDrift { pressure_rate_per_s: -0.01 },
        Effect::LoadChange { at_s: 2.0, mass_factor: 1.6 },
        Effect::AirCompressibility { wn_rad_s: 40.0, zeta: 0.4 },
        Effect::EndStop { y_min_m: -0.05, y_max_m: 0.06 },
        Effect::Backlash { play_m: 0.001 },
        Effect::SensorDrift { rate_m_s: 1e-4 },
    ];
    let u = input(600);
    let a = aug(plant(), all);
    let y = a.simulate(&u, 0.01);
    for k in [1, 10, 50] {
        assert_all_close(&a.predict(&u, &y, k)[60..], &y[60..], 1e-10);
    }
}

#[test]
fn model_file_round_trip_and_the_simulate_entry_points() {
    let base = plant();
    let a = aug(base.clone(), vec![Effect::DeadTime { delay_s: 0.02 }, Effect::Backlash { play_m: 5e-4 }]);
    let file = a.to_file(&ModelFile::new(&base, TS));
    let text = file.to_json();
    assert!(text.contains("\"effect\": \"dead_time\"") && text.contains("\"play_m\""), "{text}");
    let back = ModelFile::from_json(&text).unwrap();
    assert_eq!(AugmentedModel::from_file(&back).unwrap(), a);
    let u = input(300);
    let y = a.simulate(&u, 0.0);
    assert_all_close(&augmented::predict(&back, &u, &y, None).unwrap(), &y, 1e-14);
    assert_all_close(&augmented::predict(&back, &u, &y, Some(10)).unwrap(), &a.predict(&u, &y, 10), 0.0);
    assert_all_close(&augmented::simulate(&back, &u, 0.0).unwrap(), &y, 0.0);
}

#[test]
fn bad_effects_are_named() {
    let base = plant();
    let mut file = ModelFile::new(&base, TS);
    file.effects = vec![serde_json::json!({"effect": "warp_drive", "c": 1.0})];
    let e = AugmentedModel::from_file(&file).unwrap_err().to_string();
    assert!(e.contains("effects[0]") && e.contains("warp_drive"), "{e}");
    file.effects = vec![serde_json::json!({"effect": "backlash", "play_m": -1.0})];
    let e = AugmentedModel::from_file(&file).unwrap_err().to_string();
    assert!(e.contains("backlash") && e.contains("play_m"), "{e}");
    file.effects = vec![
        serde_json::json!({"effect": "dead_time", "delay_s": 0.01}),
        serde_json::json!({"effect": "dead_time", "delay_s": 0.02}),
    ];
    let e = AugmentedModel::from_file(&file).unwrap_err().to_string();
    assert!(e.contains("more than once"), "{e}");
    let e = augmented::predict(&ModelFile::new(&base, TS), &[0.0; 3], &[0.0; 4], Some(1)).unwrap_err().to_string();
    assert!(e.contains("different lengths"), "{e}");
}

#[test]
fn stepping_simulator_matches_the_batch_simulation() {
    use epa::model::augmented::AugmentedSim;
    use epa::model::Plant;
    let a = aug(
        plant(),
        vec![
            Effect::DeadTime { delay_s: 0.027 },
            Effect::ValveSaturation { u_sat_v: 2.2 },
            Effect::CoulombFriction {
                kinetic_v: 0.2,
                breakaway_v: 0.5,
                breakaway_charge_v_s: 0.02,
                stick_velocity_m_s: 0.003,
            },
            Effect::Backlash { play_m: 0.001 },
            Effect::SensorDrift { rate_m_s: 1e-4 },
        ],
    );
    let u = input(500);
    let batch = a.simulate(&u, 0.03);
    let mut s = AugmentedSim::new(&a, 0.03);
    let stepped: Vec<f64> = u
        .iter()
        .map(|&v| {
            let y = s.output();
            s.step(v);
            y
        })
        .collect();
    assert_all_close(&stepped, &batch, 1e-14);
}
