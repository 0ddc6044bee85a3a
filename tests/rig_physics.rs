//! The virtual rig (nominal, or lightly damped where a reference needs it) against independent
//! references: hand-computed ISO 6358 flows,
//! static force balance, the polytropic law of a sealed chamber, the analytic choked-exhaust
//! speed, the pneumatic-spring frequency, and physical bounds over long random runs.

use std::f64::consts::PI;

use approx::assert_relative_eq;
use epa::model::Plant;
use epa::rig::orifice::Iso6358;
use epa::rig::{Effects, Rig, RigConfig, RigError, RigState};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const PAPER_LOADS: [f64; 5] = [3.1, 5.2, 8.2, 13.4, 23.5];

// Geometry of the nominal rig by hand (40 mm bore, 16 mm rod), not through the config helpers.
const A_CAP: f64 = PI * 0.020 * 0.020;
const A_ROD: f64 = PI * 0.008 * 0.008;
const A_ANN: f64 = A_CAP - A_ROD;
const P_ATM: f64 = 1.013e5;
const P_S: f64 = 6.0e5;
const V0: f64 = 2.0e-5;

fn quiet(load: f64) -> RigConfig {
    RigConfig { noise_std_m: 0.0, ..RigConfig::with_load(load) }
}

/// `quiet` with the seals' viscous friction only (100 N·s/m, not the default's 350 that also
/// counts the load carriage), for the references that need a lightly damped cylinder: with 350
/// the full-opening exhaust is no longer choked (the choked-speed formula does not apply), and
/// the air spring no longer rings.
fn lightly_damped(load: f64) -> RigConfig {
    RigConfig { viscous_n_s_per_m: 100.0, ..quiet(load) }
}

fn rig(cfg: &RigConfig) -> Rig {
    Rig::new(cfg, &Effects::none(), 7).expect("valid config")
}

/// Hold `u` for `n` samples, collecting the state after each.
fn hold(r: &mut Rig, u: f64, n: usize) -> Vec<RigState> {
    (0..n)
        .map(|_| {
            r.step(u);
            r.state()
        })
        .collect()
}

fn breakaway(load: f64) -> f64 {
    26.0 + 0.02 * load * 9.80665
}

// ---------------------------------------------------------------------------------------------
// ISO 6358 against hand-computed values

#[test]
fn orifice_choked_flow_matches_hand_value() {
    let f = Iso6358::new(0.3, 0.999, 293.15);
    // q = C p1 ρ0 = 1e-8 · 6e5 · 1.185 (T = T_ANR, ratio 1/6 < b).
    assert_relative_eq!(f.mass_flow(1e-8, 6e5, 1e5), 7.11e-3, max_relative = 1e-12);
    // Any downstream pressure below b·p1 gives the same flow.
    assert_relative_eq!(f.mass_flow(1e-8, 6e5, 1.8e5), 7.11e-3, max_relative = 1e-12);
    // Hotter upstream air: × sqrt(293.15 / 333.15) = 0.938048...
    let hot = Iso6358::new(0.3, 0.999, 333.15);
    assert_relative_eq!(hot.mass_flow(1e-8, 6e5, 1e5), 7.11e-3 * 0.938_047_7, max_relative = 1e-6);
}

#[test]
fn orifice_subsonic_flow_matches_hand_value() {
    let f = Iso6358::new(0.3, 0.999, 293.15);
    // r = 0.75: ((0.75 − 0.3)/0.7)² = 0.413265306; φ = sqrt(0.586734694) = 0.765986...
    assert_relative_eq!(f.mass_flow(1e-8, 6e5, 4.5e5), 7.11e-3 * 0.765_986_1, max_relative = 1e-6);
    // r = 0.5 with b = 0.2: ((0.3)/0.8)² = 0.140625; φ = sqrt(0.859375) = 0.927025...
    let g = Iso6358::new(0.2, 0.999, 293.15);
    assert_relative_eq!(g.mass_flow(2e-8, 3e5, 1.5e5), 2e-8 * 3e5 * 1.185 * 0.927_024_8, max_relative = 1e-6);
    // Reverse flow: same law with the roles swapped.
    assert_relative_eq!(f.mass_flow(1e-8, 4.5e5, 6e5), -7.11e-3 * 0.765_986_1, max_relative = 1e-6);
    // Laminar segment: linear from φ(0.999) = sqrt(1 − (0.699/0.7)²) = 0.0534331 to 0 at r = 1.
    assert_relative_eq!(f.mass_flow(1e-8, 6e5, 6e5 * 0.9995), 7.11e-3 * 0.053_433_1 * 0.5, max_relative = 1e-5);
}

// ---------------------------------------------------------------------------------------------
// Statics

#[test]
fn nominal_start_is_balanced_and_inside_the_pressure_range() {
    let r = rig(&quiet(8.2));
    let s = r.state();
    assert_eq!((s.x, s.v), (0.25, 0.0));
    // p_b = (p_s + p_atm)/2, p_a from p_a A_a = p_b A_b + p_atm A_rod.
    assert_relative_eq!(s.p_b, 0.5 * (P_S + P_ATM), max_relative = 1e-12);
    assert_relative_eq!(s.p_a, (s.p_b * A_ANN + P_ATM * A_ROD) / A_CAP, max_relative = 1e-12);
    assert!(r.pressure_force().abs() < 1e-9);
}

#[test]
fn valve_inside_its_dead_band_does_not_move_the_piston() {
    let cfg = RigConfig::with_load(8.2); // with sensor noise (20 µm)
    let mut r = rig(&cfg);
    let mut ys = Vec::new();
    for u in [0.0, 0.5, -0.7, 0.79, -0.99, 0.3] {
        for _ in 0..500 {
            ys.push(r.output());
            r.step(u);
            assert_eq!(r.state().x, 0.25, "piston moved with u = {u} inside [b_l, b_r] = [-1, 0.8]");
        }
    }
    let max_dev = ys.iter().map(|y| (y - 0.25).abs()).fold(0.0, f64::max);
    assert!(max_dev < 6.0 * 20e-6, "sensor deviation {max_dev} beyond noise");
}

#[test]
fn after_a_move_the_closed_valve_brings_the_piston_to_rest_and_holds_it() {
    let mut r = rig(&quiet(8.2));
    hold(&mut r, 3.0, 20); // moving at a few dm/s
    assert!(r.state().v > 0.1);
    let settle = hold(&mut r, 0.4, 300);
    let last = settle[100].x;
    for s in &settle[100..] {
        assert_eq!(s.x, last, "piston still moving with the valve closed");
        assert_eq!(s.v, 0.0);
    }
    // At rest with sealed chambers the pressure force is held by friction.
    assert!(r.pressure_force().abs() <= breakaway(8.2) + 1e-9);
}

#[test]
fn static_force_balance_below_and_above_breakaway() {
    let load = 8.2;
    let p_b = 3.5e5;
    for (factor, moves) in [(0.9, false), (-0.9, false), (1.1, true), (-1.1, true)] {
        let f = factor * breakaway(load);
        let p_a = (p_b * A_ANN + P_ATM * A_ROD + f) / A_CAP;
        let cfg = RigConfig { p_a0_pa: Some(p_a), p_b0_pa: Some(p_b), ..quiet(load) };
        let mut r = rig(&cfg);
        assert_relative_eq!(r.pressure_force(), f, max_relative = 1e-9);
        let traj = hold(&mut r, 0.0, 100);
        let x_end = traj.last().unwrap().x;
        if moves {
            assert!((x_end - 0.25) * factor > 1e-4, "force {f:.1} N did not break away (x = {x_end})");
        } else {
            assert_eq!(x_end, 0.25, "force {f:.1} N below breakaway moved the piston");
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Thermodynamics of sealed chambers

/// Release the piston with a force imbalance and the valve closed; return the trajectory.
fn sealed_oscillation(cfg: RigConfig, force: f64, samples: usize) -> Vec<RigState> {
    let p_b = 3.5e5;
    let p_a = (p_b * A_ANN + P_ATM * A_ROD + force) / A_CAP;
    let cfg = RigConfig { p_a0_pa: Some(p_a), p_b0_pa: Some(p_b), ..cfg };
    let mut r = rig(&cfg);
    hold(&mut r, 0.0, samples)
}

#[test]
fn sealed_chambers_follow_the_polytropic_law() {
    let cfg = quiet(8.2);
    let alpha = cfg.alpha;
    let traj = sealed_oscillation(cfg, 150.0, 300);
    let va = |x: f64| V0 + A_CAP * x;
    let vb = |x: f64| V0 + A_ANN * (0.5 - x);
    let ka = traj[0].p_a * va(traj[0].x).powf(alpha);
    let kb = traj[0].p_b * vb(traj[0].x).powf(alpha);
    let mut x_range = (f64::MAX, f64::MIN);
    for s in &traj {
        assert_relative_eq!(s.p_a * va(s.x).powf(alpha), ka, max_relative = 1e-5);
        assert_relative_eq!(s.p_b * vb(s.x).powf(alpha), kb, max_relative = 1e-5);
        x_range = (x_range.0.min(s.x), x_range.1.max(s.x));
    }
    assert!(x_range.1 - x_range.0 > 0.01, "compression too small to test: {x_range:?}");
}

#[test]
fn isothermal_sealed_chambers_conserve_mass() {
    // With all exponents 1, p V = m R T: the air mass in each chamber stays constant.
    let cfg = RigConfig { alpha_in: 1.0, alpha_out: 1.0, alpha: 1.0, ..quiet(8.2) };
    let traj = sealed_oscillation(cfg, 150.0, 300);
    let rt = 287.05 * 293.0;
    let m_a0 = traj[0].p_a * (V0 + A_CAP * traj[0].x) / rt;
    let m_b0 = traj[0].p_b * (V0 + A_ANN * (0.5 - traj[0].x)) / rt;
    for s in &traj {
        assert_relative_eq!(s.p_a * (V0 + A_CAP * s.x) / rt, m_a0, max_relative = 1e-6);
        assert_relative_eq!(s.p_b * (V0 + A_ANN * (0.5 - s.x)) / rt, m_b0, max_relative = 1e-6);
    }
}

#[test]
fn air_spring_frequency_matches_the_linearised_stiffness() {
    // Frictionless, sealed: small oscillation about equilibrium at ω² = α(p_a A_a²/V_a + p_b A_b²/V_b)/m.
    let cfg =
        RigConfig { coulomb_n: 0.0, stiction_n: 0.0, viscous_n_s_per_m: 0.0, guide_friction_coeff: 0.0, ..quiet(8.2) };
    let ts = cfg.ts;
    let traj = sealed_oscillation(cfg, 5.0, 400);
    // Equilibrium ≈ the mean position; pressures there from the polytropic law ≈ initial ones.
    let x_eq = traj.iter().map(|s| s.x).sum::<f64>() / traj.len() as f64;
    let s0 = traj[0];
    let k = 1.2 * (s0.p_a * A_CAP * A_CAP / (V0 + A_CAP * x_eq) + s0.p_b * A_ANN * A_ANN / (V0 + A_ANN * (0.5 - x_eq)));
    let period_ref = 2.0 * PI / (k / 9.2f64).sqrt();
    // Upward zero crossings of the velocity.
    let ups: Vec<f64> = traj
        .windows(2)
        .filter(|w| w[0].v < 0.0 && w[1].v >= 0.0)
        .map(|w| w[0].t + ts * (-w[0].v) / (w[1].v - w[0].v))
        .collect();
    assert!(ups.len() >= 5);
    let period = (ups[ups.len() - 1] - ups[0]) / (ups.len() - 1) as f64;
    assert_relative_eq!(period, period_ref, max_relative = 0.02);
}

// ---------------------------------------------------------------------------------------------
// Dynamics at full opening

/// Average velocity over the travel [x1, x2] (from the start stop) at the full command `u`,
/// on `cfg`; also the state half-way. Sampled at 1 ms for resolution.
fn mean_speed(cfg: RigConfig, u: f64, x1: f64, x2: f64) -> (f64, RigState) {
    let stroke = cfg.stroke_m;
    let cfg = RigConfig { x0_m: if u > 0.0 { 0.0 } else { stroke }, ts: 1e-3, ..cfg };
    let mut r = rig(&cfg);
    let (mut t1, mut t2, mut mid) = (None, None, None);
    let mut prev = r.state();
    while t2.is_none() {
        r.step(u);
        let s = r.state();
        assert!(s.t < 10.0, "never reached {x2}");
        let d = |s: &RigState| if u > 0.0 { s.x } else { stroke - s.x };
        // linear interpolation of the crossing times
        let cross = |x: f64| prev.t + (s.t - prev.t) * (x - d(&prev)) / (d(&s) - d(&prev));
        if t1.is_none() && d(&s) >= x1 {
            t1 = Some(cross(x1));
        }
        if mid.is_none() && d(&s) >= 0.5 * (x1 + x2) {
            mid = Some(s);
        }
        if t2.is_none() && d(&s) >= x2 {
            t2 = Some(cross(x2));
        }
        prev = s;
    }
    ((x2 - x1) / (t2.unwrap() - t1.unwrap()), mid.unwrap())
}

#[test]
fn full_opening_speed_matches_the_choked_exhaust_formula() {
    // Steady motion with a choked exhaust: ṗ = 0 ⇒ v = (α_out/α)·C·ρ0·sqrt(T0/T)·R·T / A_exhaust,
    // independent of load and supply. A long stroke and an exhaust chamber pre-charged near its
    // steady pressure let the slow exhaust-chamber mode settle before the measurement window.
    let per_area = (1.0 / 1.2) * 9e-9 * 1.185 * (293.15f64 / 293.0).sqrt() * 287.05 * 293.0;
    for load in [3.1, 23.5] {
        let long = RigConfig { stroke_m: 1.2, ..lightly_damped(load) };
        let ext = RigConfig { p_b0_pa: Some(4.9e5), ..long.clone() };
        let (v_ext, mid) = mean_speed(ext, 5.0, 0.9, 1.15);
        assert!(mid.p_b > P_ATM / 0.3, "exhaust not choked, formula does not apply");
        assert_relative_eq!(v_ext, per_area / A_ANN, max_relative = 0.01);
        let ret = RigConfig { p_a0_pa: Some(4.9e5), ..long };
        let (v_ret, mid) = mean_speed(ret, -5.0, 0.9, 1.15);
        assert!(mid.p_a > P_ATM / 0.3);
        assert_relative_eq!(v_ret, per_area / A_CAP, max_relative = 0.01);
    }
}

#[test]
fn full_opening_speed_is_in_the_stated_range_at_nominal_load() {
    for u in [5.0, -5.0] {
        let (v, _) = mean_speed(quiet(8.2), u, 0.25, 0.45);
        assert!((0.5..=1.0).contains(&v), "speed {v} m/s at u = {u}");
    }
    // Positive command extends.
    let mut r = rig(&quiet(8.2));
    hold(&mut r, 2.0, 10);
    assert!(r.state().x > 0.25);
}

#[test]
fn heavier_loads_accelerate_slower() {
    // Time to cover the first 50 mm and 200 mm from rest at the stop, full opening (1 ms samples).
    let mut last = (0.0, 0.0);
    for load in PAPER_LOADS {
        let cfg = RigConfig { x0_m: 0.0, ts: 1e-3, ..quiet(load) };
        let mut r = rig(&cfg);
        let (mut t50, mut t200) = (None, None);
        while t200.is_none() {
            r.step(5.0);
            let s = r.state();
            if t50.is_none() && s.x >= 0.05 {
                t50 = Some(s.t);
            }
            if s.x >= 0.2 {
                t200 = Some(s.t);
            }
        }
        let t = (t50.unwrap(), t200.unwrap());
        assert!(t.0 > last.0 && t.1 > last.1, "load {load} kg not slower: {t:?} vs {last:?}");
        last = t;
    }
}

#[test]
fn end_stops_hold_against_full_drive() {
    for (u, x_stop) in [(5.0, 0.5), (-5.0, 0.0)] {
        let mut r = rig(&quiet(23.5));
        let traj = hold(&mut r, u, 300);
        for s in &traj {
            assert!((0.0..=0.5).contains(&s.x));
        }
        let s = traj.last().unwrap();
        assert_eq!((s.x, s.v), (x_stop, 0.0));
        // Stalled on the stop: the driven chamber reaches supply, the other atmosphere.
        let (p_hi, p_lo) = if u > 0.0 { (s.p_a, s.p_b) } else { (s.p_b, s.p_a) };
        assert_relative_eq!(p_hi, P_S, max_relative = 1e-3);
        assert_relative_eq!(p_lo, P_ATM, max_relative = 1e-3);
    }
}

// ---------------------------------------------------------------------------------------------
// Long random runs

#[test]
fn long_random_runs_stay_physical() {
    for load in PAPER_LOADS {
        for seed in 0..3u64 {
            // One internal step per sample, so every internal step is checked.
            let cfg = RigConfig { ts: RigConfig::default().dt_internal_s, ..RigConfig::with_load(load) };
            let mut r = Rig::new(&cfg, &Effects::none(), seed).unwrap();
            let mut rng = ChaCha8Rng::seed_from_u64(1000 + seed);
            let m = 1.0 + load;
            let mut prev = r.state();
            let mut above = 0usize;
            let mut n = 0usize;
            while (n as f64) * cfg.ts < 60.0 {
                let u: f64 = rng.gen_range(-6.0..6.0); // beyond ±u_max: clipping exercised
                let len = (rng.gen_range(0.05..0.6) / cfg.ts) as usize;
                for _ in 0..len {
                    r.step(u);
                    let s = r.state();
                    let y = r.output();
                    for v in [s.x, s.v, s.p_a, s.p_b, s.spool, y] {
                        assert!(v.is_finite(), "non-finite state at t = {}", s.t);
                    }
                    assert!((0.0..=0.5).contains(&s.x), "end stop penetrated: x = {}", s.x);
                    assert!(s.v.abs() < 3.0 && 0.5 * m * s.v * s.v < 0.5 * m * 9.0);
                    assert!(s.spool.abs() <= 5.0);
                    let va = |x: f64| V0 + A_CAP * x;
                    let vb = |x: f64| V0 + A_ANN * (0.5 - x);
                    for (p0, p1, v0, v1) in
                        [(prev.p_a, s.p_a, va(prev.x), va(s.x)), (prev.p_b, s.p_b, vb(prev.x), vb(s.x))]
                    {
                        // No chamber leaves [p_atm, p_s] except by being compressed/expanded:
                        // valve flows alone always pull back into the range.
                        if p1 > P_S * (1.0 + 1e-9) && p1 > p0 {
                            assert!(v1 < v0, "pressure rose above supply without compression at t = {}", s.t);
                        }
                        if p1 < P_ATM * (1.0 - 1e-9) && p1 < p0 {
                            assert!(v1 > v0, "pressure fell below atmosphere without expansion at t = {}", s.t);
                        }
                        assert!(p1 >= P_ATM * (1.0 - 1e-3), "p = {p1} below atmosphere at t = {}", s.t);
                        assert!(p1 <= 2.0 * P_S, "p = {p1} implausibly high at t = {}", s.t);
                    }
                    if s.p_a.max(s.p_b) > P_S * 1.01 {
                        above += 1;
                    }
                    prev = s;
                    n += 1;
                }
            }
            // Cushioning peaks above supply are brief transients.
            assert!(above * 20 < n, "load {load} seed {seed}: {above}/{n} steps above supply");
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Closed loop: a decent controller meets the stated time scales

/// PD with a dead-band offset, 100 mm step from 0.15 m; returns (rise 10–90 %, overshoot %, settle 2 %).
fn pd_step(load: f64) -> (f64, f64, f64) {
    // Seals-only friction, as `quiet` (the ringing of heavy loads is the point here).
    let cfg = RigConfig { x0_m: 0.15, viscous_n_s_per_m: 100.0, ..RigConfig::with_load(load) };
    let mut r = Rig::new(&cfg, &Effects::none(), 11).unwrap();
    let (r_ref, ts) = (0.25, cfg.ts);
    let mut ys = Vec::new();
    let mut y_prev = r.output();
    for _ in 0..300 {
        let y = r.output();
        ys.push(y);
        let e = r_ref - y;
        let mut u = 30.0 * e - 2.0 * (y - y_prev) / ts;
        if e.abs() > 0.5e-3 {
            u += if e > 0.0 { 0.8 } else { -1.0 };
        }
        y_prev = y;
        r.step(u);
    }
    let (y0, yf) = (0.15, ys[270..].iter().sum::<f64>() / 30.0);
    let first = |frac: f64| ys.iter().position(|&y| y >= y0 + frac * (yf - y0)).unwrap() as f64 * ts;
    let over = 100.0 * (ys.iter().cloned().fold(f64::MIN, f64::max) - yf) / (yf - y0);
    let last_out = ys.iter().rposition(|&y| (y - yf).abs() > 0.02 * (yf - y0)).map_or(0, |i| i + 1);
    (first(0.9) - first(0.1), over.max(0.0), last_out as f64 * ts)
}

#[test]
fn a_decent_controller_rises_in_the_stated_time_and_heavy_loads_ring() {
    let (rise, over, _) = pd_step(8.2);
    assert!((0.2..=0.5).contains(&rise), "rise {rise} s at the nominal load");
    assert!(over < 5.0, "overshoot {over} % at the nominal load");
    let (_, over_light, settle_light) = pd_step(3.1);
    let (_, over_heavy, settle_heavy) = pd_step(23.5);
    // The paper's trend: the heaviest load overshoots and settles later.
    assert!(over_heavy > over_light + 3.0, "{over_heavy} vs {over_light}");
    assert!(settle_heavy > settle_light, "{settle_heavy} vs {settle_light}");
}

// ---------------------------------------------------------------------------------------------
// Plant contract, reproducibility, sensor

#[test]
fn plant_timing_and_open_loop_helper_agree() {
    let cfg = RigConfig::with_load(8.2);
    let mut a = Rig::new(&cfg, &Effects::none(), 5).unwrap();
    let mut b = a.clone();
    assert_eq!(a.ts(), 0.01);
    let u: Vec<f64> = (0..200).map(|k| 3.0 * ((k as f64) * 0.05).sin()).collect();
    let y = a.run_open_loop(&u);
    let mut y_manual = Vec::new();
    for &uk in &u {
        let y1 = b.output();
        assert_eq!(y1, b.output(), "output() must not redraw noise");
        y_manual.push(y1);
        b.step(uk);
    }
    assert_eq!(y, y_manual);
    assert_relative_eq!(a.time(), 2.0, epsilon = 1e-12);
    // y_0 is read before any command acts: the start position plus noise.
    assert!((y[0] - 0.25).abs() < 1e-4);
}

#[test]
fn same_seed_same_bits_other_seed_other_noise() {
    let cfg = RigConfig::with_load(13.4);
    let u: Vec<f64> = (0..500).map(|k| if (k / 50) % 2 == 0 { 2.5 } else { -2.5 }).collect();
    let y1 = Rig::new(&cfg, &Effects::none(), 42).unwrap().run_open_loop(&u);
    let y2 = Rig::new(&cfg, &Effects::none(), 42).unwrap().run_open_loop(&u);
    let y3 = Rig::new(&cfg, &Effects::none(), 43).unwrap().run_open_loop(&u);
    assert!(y1.iter().zip(&y2).all(|(a, b)| a.to_bits() == b.to_bits()));
    assert!(y1.iter().zip(&y3).any(|(a, b)| a != b));
    // The physics does not depend on the seed: differences are noise-sized.
    assert!(y1.iter().zip(&y3).all(|(a, b)| (a - b).abs() < 2e-4));
}

#[test]
fn sensor_noise_has_the_configured_statistics_and_quantisation_works() {
    let cfg = RigConfig::with_load(8.2);
    let mut r = rig(&cfg);
    let y = r.run_open_loop(&vec![0.0; 5000]);
    let n = y.len() as f64;
    let mean = y.iter().map(|v| v - 0.25).sum::<f64>() / n;
    let std = (y.iter().map(|v| (v - 0.25 - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    assert!(mean.abs() < 4.0 * 20e-6 / n.sqrt());
    assert_relative_eq!(std, 20e-6, max_relative = 0.06);

    let q = 1e-4;
    let cfg = RigConfig { quantization_m: q, ..RigConfig::with_load(8.2) };
    let mut r = rig(&cfg);
    let u: Vec<f64> = (0..300).map(|k| if k < 100 { 2.0 } else { 0.0 }).collect();
    for y in r.run_open_loop(&u) {
        assert_relative_eq!((y / q).round() * q, y, epsilon = 1e-12);
    }
}

#[test]
fn non_finite_commands_centre_the_valve() {
    let mut r = rig(&quiet(8.2));
    hold(&mut r, f64::NAN, 50);
    hold(&mut r, f64::INFINITY, 50);
    assert_eq!(r.state().x, 0.25);
    assert!(r.state().spool.abs() < 1e-12);
}

#[test]
fn set_position_restarts_at_rest() {
    let mut r = rig(&quiet(8.2));
    hold(&mut r, 4.0, 30);
    r.set_position(0.1).unwrap();
    let s = r.state();
    assert_eq!((s.x, s.v, s.spool), (0.1, 0.0, 0.0));
    hold(&mut r, 0.0, 100);
    assert_eq!(r.state().x, 0.1);
    assert!(matches!(r.set_position(0.6), Err(RigError::Argument { what: "x0", .. })));
    assert!(r.set_position(f64::NAN).is_err());
}

// ---------------------------------------------------------------------------------------------
// Configuration

#[test]
fn bad_configs_are_rejected_by_field_name() {
    let field_of = |cfg: RigConfig| match Rig::new(&cfg, &Effects::none(), 0) {
        Err(RigError::Config { field, .. }) => field,
        other => panic!("expected a config error, got {other:?}"),
    };
    let d = RigConfig::default;
    assert_eq!(field_of(RigConfig { b_l: 0.2, ..d() }), "b_l");
    assert_eq!(field_of(RigConfig { b_r: -0.1, ..d() }), "b_r");
    assert_eq!(field_of(RigConfig { piston_mass_kg: 0.0, ..d() }), "piston_mass_kg");
    assert_eq!(field_of(RigConfig { load_kg: -1.0, ..d() }), "load_kg");
    assert_eq!(field_of(RigConfig { rod_m: 0.05, ..d() }), "rod_m");
    assert_eq!(field_of(RigConfig { supply_pa: 0.9e5, ..d() }), "supply_pa");
    assert_eq!(field_of(RigConfig { stiction_n: 10.0, ..d() }), "stiction_n");
    assert_eq!(field_of(RigConfig { alpha: 1.6, ..d() }), "alpha");
    assert_eq!(field_of(RigConfig { bore_m: f64::NAN, ..d() }), "bore_m");
    assert_eq!(field_of(RigConfig { x0_m: 0.7, ..d() }), "x0_m");
    assert_eq!(field_of(RigConfig { dt_internal_s: 3e-4, ..d() }), "dt_internal_s"); // does not divide Ts
    assert_eq!(field_of(RigConfig { dt_internal_s: 1e-3, ..d() }), "dt_internal_s"); // too coarse
    assert_eq!(field_of(RigConfig { p_b0_pa: Some(7e5), ..d() }), "p_b0_pa");
    let msg = Rig::new(&RigConfig { b_l: 0.2, ..d() }, &Effects::none(), 0).unwrap_err().to_string();
    assert!(msg.contains("b_l") && msg.contains("0.2"), "{msg}");
}

#[test]
fn config_serde_round_trip_partial_documents_and_typos() {
    let cfg = RigConfig::with_load(13.4);
    let json = serde_json::to_string(&cfg).unwrap();
    assert_eq!(serde_json::from_str::<RigConfig>(&json).unwrap(), cfg);
    let toml_text = toml::to_string(&cfg).unwrap();
    assert_eq!(toml::from_str::<RigConfig>(&toml_text).unwrap(), cfg);
    let partial: RigConfig = toml::from_str("load_kg = 23.5\nnoise_std_m = 0.0\n").unwrap();
    assert_eq!(partial, RigConfig { load_kg: 23.5, noise_std_m: 0.0, ..RigConfig::default() });
    assert!(toml::from_str::<RigConfig>("load = 23.5\n").is_err());
}
