//! Each switchable effect changes the rig's behaviour in the physically expected direction, and
//! by the expected amount where an independent reference exists (hand statics, analytic speed,
//! time shift, air-spring frequency, an equivalent nominal rig).

use std::f64::consts::PI;

use approx::assert_relative_eq;
use epa::model::Plant;
use epa::rig::{Effects, LoadChange, Rig, RigConfig, RigError, RigState, SoftStop, StopSide};

const A_CAP: f64 = PI * 0.020 * 0.020;
const A_ROD: f64 = PI * 0.008 * 0.008;
const A_ANN: f64 = A_CAP - A_ROD;
const P_ATM: f64 = 1.013e5;
const P_S: f64 = 6.0e5;
const V0: f64 = 2.0e-5;
const G: f64 = 9.80665;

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

fn build(cfg: &RigConfig, e: &Effects) -> Rig {
    Rig::new(cfg, e, 3).expect("valid rig")
}

fn hold(r: &mut Rig, u: f64, n: usize) -> Vec<RigState> {
    (0..n)
        .map(|_| {
            r.step(u);
            r.state()
        })
        .collect()
}

/// Rig at rest with a given net pressure force (valve closed).
fn with_force(cfg: RigConfig, force: f64) -> RigConfig {
    let p_b = 3.5e5;
    RigConfig { p_a0_pa: Some((p_b * A_ANN + P_ATM * A_ROD + force) / A_CAP), p_b0_pa: Some(p_b), ..cfg }
}

/// Mean speed over [0.9, 1.15] m of a 1.2 m stroke at full command, exhaust pre-charged near its
/// steady pressure (see rig_physics.rs): the choked-exhaust steady speed.
fn steady_speed(e: &Effects, u: f64) -> f64 {
    let stroke = 1.2;
    let mut cfg =
        RigConfig { stroke_m: stroke, ts: 1e-3, x0_m: if u > 0.0 { 0.0 } else { stroke }, ..lightly_damped(3.1) };
    if u > 0.0 {
        cfg.p_b0_pa = Some(4.9e5);
    } else {
        cfg.p_a0_pa = Some(4.9e5);
    }
    let mut r = build(&cfg, e);
    let d = |s: &RigState| if u > 0.0 { s.x } else { stroke - s.x };
    let (mut t1, mut t2) = (None, None);
    while t2.is_none() {
        r.step(u);
        let s = r.state();
        assert!(s.t < 20.0);
        if t1.is_none() && d(&s) >= 0.9 {
            t1 = Some((s.t, d(&s)));
        }
        if d(&s) >= 1.15 {
            t2 = Some((s.t, d(&s)));
        }
    }
    let ((ta, xa), (tb, xb)) = (t1.unwrap(), t2.unwrap());
    (xb - xa) / (tb - ta)
}

fn nominal_choked_speed(area: f64) -> f64 {
    (1.0 / 1.2) * 9e-9 * 1.185 * (293.15f64 / 293.0).sqrt() * 287.05 * 293.0 / area
}

// ---------------------------------------------------------------------------------------------

#[test]
fn coulomb_friction_raises_breakaway_and_slows_motion() {
    let extra = 30.0;
    let e = Effects { coulomb_friction: Some(extra), ..Effects::none() };
    let load = 8.2;
    let nominal_breakaway = 26.0 + 0.02 * load * G;
    let r = build(&quiet(load), &e);
    assert_relative_eq!(r.breakaway_force(), nominal_breakaway + 1.3 * extra, max_relative = 1e-12);
    // A force between the two breakaway levels moves the nominal rig only.
    let f = nominal_breakaway + 0.5 * 1.3 * extra;
    let cfg = with_force(quiet(load), f);
    let mut nominal = build(&cfg, &Effects::none());
    let mut sticky = build(&cfg, &e);
    hold(&mut nominal, 0.0, 100);
    hold(&mut sticky, 0.0, 100);
    assert!(nominal.state().x > 0.25 + 1e-4);
    assert_eq!(sticky.state().x, 0.25);
    // Under a moderate command the extra friction slows the piston.
    let mut a = build(&quiet(load), &Effects::none());
    let mut b = build(&quiet(load), &e);
    let da = hold(&mut a, 1.6, 60).last().unwrap().x - 0.25;
    let db = hold(&mut b, 1.6, 60).last().unwrap().x - 0.25;
    assert!(db < da && db > 0.0, "{db} vs {da}");
}

#[test]
fn dead_time_shifts_the_response_by_exactly_that_delay() {
    let h = 1e-4; // explicit fine step: sample = internal step
    let cfg = RigConfig { ts: h, dt_internal_s: h, ..quiet(8.2) };
    let e = Effects { dead_time: Some(0.05), ..Effects::none() };
    let mut nominal = build(&cfg, &Effects::none());
    let mut delayed = build(&cfg, &e);
    assert_relative_eq!(delayed.effective_dead_time(), 0.05, epsilon = 1e-12);
    let xs_n: Vec<f64> = hold(&mut nominal, 3.0, 3000).iter().map(|s| s.x).collect();
    let xs_d: Vec<f64> = hold(&mut delayed, 3.0, 3000).iter().map(|s| s.x).collect();
    let first = |xs: &[f64]| xs.iter().position(|&x| x != 0.25).unwrap() as f64 * h;
    let shift = first(&xs_d) - first(&xs_n);
    assert!((shift - 0.05).abs() <= h + 1e-12, "first motion delayed by {shift} s");
    // The system is time-invariant from rest: the whole trajectory is the shifted nominal one.
    let n = 500;
    for k in 0..xs_n.len() - n {
        assert_relative_eq!(xs_d[k + n], xs_n[k], epsilon = 1e-12);
    }
    // A delay that is not a multiple of the internal step is rounded to the nearest one.
    let odd = Effects { dead_time: Some(0.012_34), ..Effects::none() };
    assert_relative_eq!(build(&cfg, &odd).effective_dead_time(), 0.0123, epsilon = 1e-12);
    let coarse = RigConfig { dt_internal_s: 2e-4, ..quiet(8.2) };
    assert_relative_eq!(build(&coarse, &odd).effective_dead_time(), 0.0124, epsilon = 1e-12);
}

#[test]
fn valve_saturation_caps_the_speed_at_the_metering_ratio() {
    let sat = 2.5;
    let e = Effects { valve_saturation: Some(sat), ..Effects::none() };
    // Linear metering beyond b_r: opening (2.5 − 0.8)/(5 − 0.8) of full, speed in proportion.
    let ratio = (sat - 0.8) / (5.0 - 0.8);
    let v = steady_speed(&e, 5.0);
    assert_relative_eq!(v, ratio * nominal_choked_speed(A_ANN), max_relative = 0.02);
    let mut r = build(&quiet(8.2), &e);
    for s in hold(&mut r, 5.0, 100) {
        assert!(s.spool <= sat + 1e-12);
    }
    // Commands below the saturation are untouched.
    let mut a = build(&quiet(8.2), &Effects::none());
    let mut b = build(&quiet(8.2), &e);
    assert_eq!(hold(&mut a, 2.0, 50), hold(&mut b, 2.0, 50));
}

#[test]
fn backlash_lets_the_piston_reverse_before_the_load_follows() {
    let w = 0.002;
    let h = RigConfig::default().dt_internal_s;
    let e = Effects { backlash: Some(w), ..Effects::none() };
    // Lightly damped: with the default carriage friction the extension ends with no play left on
    // the reversal side (gap_before = w/2, `needed` = 0), so there would be nothing to measure.
    let cfg = RigConfig { ts: h, ..lightly_damped(8.2) };
    let steps = |t: f64| (t / h).round() as usize;
    let mut r = build(&cfg, &e);
    // Extend, then settle with the valve closed, then reverse.
    let mut traj = hold(&mut r, 3.0, steps(0.3));
    traj.extend(hold(&mut r, 0.0, steps(0.5)));
    for s in &traj {
        assert!((s.x_load - s.x).abs() <= 0.5 * w + 1e-12);
        assert_eq!(r.output(), r.state().x_load); // the sensor reads the load (quiet sensor)
    }
    let rest = r.state();
    assert_eq!((rest.v, rest.v_load), (0.0, 0.0));
    let gap_before = rest.x_load - rest.x;
    let reverse = hold(&mut r, -3.0, steps(0.3));
    let k_load = reverse.iter().position(|s| (s.x_load - rest.x_load).abs() > 1e-12).expect("load never followed");
    // Until then the piston alone travelled back across the play …
    for s in &reverse[..k_load] {
        assert_relative_eq!(s.x_load, rest.x_load, epsilon = 1e-12);
        assert!(s.x_load - s.x < 0.5 * w + 1e-12);
    }
    let piston_travel = rest.x - reverse[k_load - 1].x;
    let needed = 0.5 * w - gap_before;
    assert!(needed > 0.0);
    assert!(
        (piston_travel - needed).abs() < 1e-3 * w + h * 1.0,
        "piston travelled {piston_travel} before the load moved; play left {needed}"
    );
    // … and the load then moves with the piston, the play taken up on the other side.
    assert_relative_eq!(reverse[k_load + 100].x_load - reverse[k_load + 100].x, 0.5 * w, epsilon = 1e-12);
    // Nominal rig: the sensed position reacts immediately.
    let mut n = build(&cfg, &Effects::none());
    hold(&mut n, 3.0, steps(0.3));
    hold(&mut n, 0.0, steps(0.5));
    let x_rest = n.state().x;
    let rev_n = hold(&mut n, -3.0, steps(0.3));
    let k_n = rev_n.iter().position(|s| s.x != x_rest).unwrap();
    assert!(k_n < k_load, "nominal load followed after {k_n} steps, with play after {k_load}");
}

/// A play in the sensor's coupling changes only what is read: the motion is the nominal rig's,
/// bit for bit, and the reading is the nominal load position passed through a play operator of
/// that width (written out here as the reference).
#[test]
fn sensor_backlash_delays_the_reading_and_leaves_the_motion_alone() {
    let w = 0.002;
    let cfg = RigConfig { ts: RigConfig::default().dt_internal_s, ..lightly_damped(8.2) };
    let e = Effects { sensor_backlash: Some(w), ..Effects::none() };
    let mut nominal = build(&cfg, &Effects::none());
    let mut played = build(&cfg, &e);
    assert_eq!(e.active(), vec!["backlash"]);
    // Back and forth with a rest in between: extend, stop, retract, extend.
    let u: Vec<f64> = [(3.0, 0.2), (0.0, 0.3), (-3.0, 0.2), (0.0, 0.3), (2.0, 0.2)]
        .iter()
        .flat_map(|&(v, t): &(f64, f64)| std::iter::repeat_n(v, (t / cfg.ts).round() as usize))
        .collect();
    let mut carrier = nominal.output();
    let (mut lagged, mut most) = (0usize, 0.0_f64);
    for &uk in &u {
        nominal.step(uk);
        played.step(uk);
        let (a, b) = (nominal.state(), played.state());
        assert_eq!((a.x, a.v, a.x_load, a.p_a), (b.x, b.v, b.x_load, b.p_a));
        carrier = carrier.clamp(a.x_load - 0.5 * w, a.x_load + 0.5 * w);
        assert_relative_eq!(played.output(), carrier, epsilon = 1e-12);
        if (played.output() - a.x_load).abs() > 1e-9 {
            lagged += 1;
        }
        most = most.max((played.output() - a.x_load).abs());
    }
    // The play was taken up fully and the reading sat behind the load on most samples.
    assert_relative_eq!(most, 0.5 * w, epsilon = 1e-9);
    assert!(lagged > u.len() / 2, "reading behind the load on {lagged} of {} samples", u.len());
    // Placing the rig anew puts the carrier with the load.
    played.set_position(0.2).unwrap();
    assert_eq!(played.output(), 0.2);

    // At the usual sampling (several internal steps per sample) the play still acts on every
    // internal step: the reading equals the one-step-per-sample rig's at the same instants, also
    // where the load reverses inside a sample.
    let per = 10;
    let coarse_cfg = RigConfig { ts: per as f64 * cfg.ts, ..cfg.clone() };
    let mut fine = build(&cfg, &e);
    let mut coarse = build(&coarse_cfg, &e);
    let mut reversals_inside = 0;
    for (k, &uk) in u.iter().step_by(per).enumerate() {
        let v0 = fine.state().v_load;
        let mut turned = false;
        for _ in 0..per {
            fine.step(uk);
            turned |= fine.state().v_load * v0 < 0.0;
        }
        coarse.step(uk);
        reversals_inside += usize::from(turned);
        assert_eq!(coarse.state().x_load, fine.state().x_load, "sample {k}");
        assert_relative_eq!(coarse.output(), fine.output(), epsilon = 1e-12);
    }
    assert!(reversals_inside > 0, "the check needs the load to reverse inside a sample");
}

#[test]
fn supply_pressure_drift_ramps_the_supply_and_weakens_the_drive() {
    let rate = -5000.0;
    let e = Effects { supply_pressure_drift: Some(rate), ..Effects::none() };
    let cfg = quiet(8.2);
    let mut r = build(&cfg, &e);
    // Parked on the extended stop with the supply path open, chamber A follows the supply.
    let parked = hold(&mut r, 5.0, 4000);
    for s in &parked {
        let p_ref = (P_S + rate * s.t).max(2.0e5);
        assert_relative_eq!(s.p_supply, p_ref, max_relative = 1e-5);
    }
    for k in [1500usize, 2500, 3999] {
        let s = parked[k];
        assert_eq!(s.x, 0.5);
        assert_relative_eq!(s.p_a, s.p_supply, max_relative = 5e-3);
    }
    // 40 s: supply 4 bar. Same stroke from rest takes longer than with the nominal 6 bar.
    let travel_time = |r: &mut Rig| {
        r.set_position(0.0).unwrap();
        let t0 = r.state().t;
        loop {
            r.step(5.0);
            let s = r.state();
            if s.x >= 0.4 {
                break s.t - t0;
            }
            assert!(s.t - t0 < 5.0);
        }
    };
    let t_drift = travel_time(&mut r);
    let t_nominal = travel_time(&mut build(&cfg, &Effects::none()));
    assert!(t_drift > 1.1 * t_nominal, "{t_drift} vs {t_nominal}");
    // The drop stops at the floor.
    hold(&mut r, 0.0, 10_000);
    assert_relative_eq!(r.state().p_supply, 2.0e5, max_relative = 1e-12);
}

#[test]
fn load_change_makes_the_rig_behave_like_the_heavier_rig() {
    let e = Effects { load_change: Some(LoadChange { at_s: 1.0, delta_kg: 15.0 }), ..Effects::none() };
    let mut changed = build(&quiet(8.2), &e);
    let mut light = build(&quiet(8.2), &Effects::none());
    let mut heavy = build(&quiet(23.2), &Effects::none());
    for r in [&mut changed, &mut light, &mut heavy] {
        hold(r, 0.0, 100); // at rest until t = 1 s
    }
    assert_relative_eq!(changed.state().load_kg, 8.2, epsilon = 1e-12);
    let c = hold(&mut changed, 4.0, 40);
    let l = hold(&mut light, 4.0, 40);
    let hv = hold(&mut heavy, 4.0, 40);
    assert_relative_eq!(c[0].load_kg, 23.2, epsilon = 1e-12);
    for k in 0..40 {
        // Picked up at rest: from then on exactly the 23.2 kg rig.
        assert_relative_eq!(c[k].x, hv[k].x, epsilon = 1e-12);
    }
    assert!(c[20].x < l[20].x, "heavier load should be behind: {} vs {}", c[20].x, l[20].x);
}

#[test]
fn load_picked_up_in_motion_conserves_momentum() {
    let h = RigConfig::default().dt_internal_s;
    let e = Effects { load_change: Some(LoadChange { at_s: 0.3, delta_kg: 15.0 }), ..Effects::none() };
    let cfg = RigConfig { ts: h, ..quiet(8.2) };
    let mut r = build(&cfg, &e);
    let traj = hold(&mut r, 4.0, (0.4 / h) as usize);
    let k = traj.iter().position(|s| s.load_kg > 8.2 + 1e-9).unwrap();
    let (before, after) = (traj[k - 1], traj[k]);
    assert!(before.v > 0.2);
    // m_before v_before = m_after v_after, up to one step of acceleration.
    assert_relative_eq!(after.v, before.v * 9.2 / 24.2, max_relative = 0.02);
}

#[test]
fn sensor_drift_offsets_the_reading_linearly_and_leaves_the_physics_alone() {
    let rate = 2e-4;
    let e = Effects { sensor_drift: Some(rate), ..Effects::none() };
    let cfg = RigConfig::with_load(8.2); // noisy: same seed, same noise draws
    let mut a = Rig::new(&cfg, &Effects::none(), 9).unwrap();
    let mut b = Rig::new(&cfg, &e, 9).unwrap();
    let u: Vec<f64> = (0..2000).map(|k| 2.5 * ((k as f64) * 0.01).sin()).collect();
    let ya = a.run_open_loop(&u);
    let yb = b.run_open_loop(&u);
    for (k, (ya, yb)) in ya.iter().zip(&yb).enumerate() {
        assert_relative_eq!(yb - ya, rate * k as f64 * 0.01, epsilon = 1e-12);
    }
    assert_eq!(a.state().x, b.state().x);
}

#[test]
fn direction_asymmetry_scales_one_direction_only() {
    let g = 0.6;
    let e = Effects { direction_asymmetry: Some(g), ..Effects::none() };
    assert_relative_eq!(steady_speed(&e, 5.0), g * nominal_choked_speed(A_ANN), max_relative = 0.02);
    assert_relative_eq!(steady_speed(&e, -5.0), nominal_choked_speed(A_CAP), max_relative = 0.01);
}

#[test]
fn air_compressibility_softens_the_air_spring() {
    // Frictionless sealed oscillation: ω² = α(p_a A_a²/V_a + p_b A_b²/V_b)/m with the extra volume.
    let frictionless = RigConfig {
        coulomb_n: 0.0,
        stiction_n: 0.0,
        viscous_n_s_per_m: 0.0,
        guide_friction_coeff: 0.0,
        ..with_force(quiet(8.2), 5.0)
    };
    let period = |extra: f64| {
        let e = Effects { air_compressibility: if extra > 0.0 { Some(extra) } else { None }, ..Effects::none() };
        let mut r = build(&frictionless, &e);
        let s0 = r.state();
        let traj = hold(&mut r, 0.0, 400);
        let x_eq = traj.iter().map(|s| s.x).sum::<f64>() / traj.len() as f64;
        let k = 1.2
            * (s0.p_a * A_CAP * A_CAP / (V0 + extra + A_CAP * x_eq)
                + s0.p_b * A_ANN * A_ANN / (V0 + extra + A_ANN * (0.5 - x_eq)));
        let ups: Vec<f64> = traj
            .windows(2)
            .filter(|w| w[0].v < 0.0 && w[1].v >= 0.0)
            .map(|w| w[0].t + 0.01 * (-w[0].v) / (w[1].v - w[0].v))
            .collect();
        let measured = (ups[ups.len() - 1] - ups[0]) / (ups.len() - 1) as f64;
        (measured, 2.0 * PI / (k / 9.2f64).sqrt())
    };
    let (p_nom, _) = period(0.0);
    let (p_soft, p_ref) = period(2e-4);
    assert_relative_eq!(p_soft, p_ref, max_relative = 0.02);
    assert!(p_soft > 1.1 * p_nom, "{p_soft} vs {p_nom}");
}

#[test]
fn soft_end_stop_holds_the_piston_at_its_static_deflection() {
    let k = 1.0e5;
    let friction = 26.0 + 0.02 * 8.2 * G;
    for (pos, side, x0, u, stall) in [
        (0.3, StopSide::Upper, 0.1, 5.0, (P_S - P_ATM) * A_CAP),
        (0.2, StopSide::Lower, 0.4, -5.0, -(P_S - P_ATM) * A_ANN),
    ] {
        let e = Effects { end_stop: Some(SoftStop::new(pos, side)), ..Effects::none() };
        let cfg = RigConfig { x0_m: x0, ..quiet(8.2) };
        let mut r = build(&cfg, &e);
        let s = *hold(&mut r, u, 300).last().unwrap();
        // Static balance on the buffer: stall force = k·deflection ± friction.
        let lo = pos + (stall - friction.copysign(stall)) / k;
        let hi = pos + (stall + friction.copysign(stall)) / k;
        let (lo, hi) = (lo.min(hi), lo.max(hi));
        assert!(s.v == 0.0 && (lo..=hi).contains(&s.x), "x = {} not in [{lo}, {hi}]", s.x);
    }
}

#[test]
fn out_of_range_effects_are_rejected_by_name() {
    let cases = [
        (Effects { valve_saturation: Some(7.0), ..Effects::none() }, "valve_saturation"),
        (Effects { backlash: Some(-1e-3), ..Effects::none() }, "backlash"),
        (Effects { sensor_backlash: Some(0.02), ..Effects::none() }, "sensor_backlash"),
        (Effects { dead_time: Some(f64::INFINITY), ..Effects::none() }, "dead_time"),
        (Effects { air_compressibility: Some(1.0), ..Effects::none() }, "air_compressibility"),
        (Effects { load_change: Some(LoadChange { at_s: -1.0, delta_kg: 1.0 }), ..Effects::none() }, "load_change"),
    ];
    for (e, name) in cases {
        match Rig::new(&RigConfig::default(), &e, 0) {
            Err(RigError::Effect { effect, .. }) => assert_eq!(effect, name),
            other => panic!("{name}: expected an effect error, got {other:?}"),
        }
    }
}

#[test]
fn all_effects_together_stay_physical() {
    let mut e = Effects::none();
    for a in [
        "coulomb_friction=15",
        "dead_time=0.02",
        "valve_saturation=4",
        "backlash=0.001",
        "sensor_backlash=0.0005",
        "supply_pressure_drift=-2000",
        "load_change=5:6",
        "sensor_drift=1e-5",
        "direction_asymmetry=0.8",
        "air_compressibility=5e-5",
        "end_stop=0.45",
    ] {
        e.parse_assignment(a).unwrap();
    }
    // Both plays are `backlash` in the vocabulary.
    assert_eq!(e.active().len(), 10);
    let mut r = Rig::new(&RigConfig::with_load(13.4), &e, 1).unwrap();
    let u: Vec<f64> = (0..3000).map(|k| 4.0 * ((k as f64) * 0.013).sin() + ((k / 97) % 3) as f64 - 1.0).collect();
    for &uk in &u {
        r.step(uk);
        let s = r.state();
        assert!(s.x.is_finite() && s.p_a.is_finite() && s.p_b.is_finite() && r.output().is_finite());
        assert!((0.0..=0.5).contains(&s.x));
        assert!(s.p_a >= P_ATM * 0.999 && s.p_b >= P_ATM * 0.999);
    }
}
