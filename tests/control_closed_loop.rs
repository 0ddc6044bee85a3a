//! The native closed loop with a *linear* plant (dead-zone identity), against the closed-loop
//! transfer function B H / T simulated independently as a difference equation; plus the
//! controller's state behaviour: anti-windup when clipped, NaN, reset, Clone/serde state.

use approx::assert_relative_eq;
use epa::control::{closed_loop, step_reference, Controller, ControllerSpec, Mode, PoleSpec};
use epa::model::{Arx, DeadZone, Hammerstein, HammersteinSim, Plant};

const TS: f64 = 0.01;

fn linear(a: Vec<f64>, b: Vec<f64>, nk: usize) -> Hammerstein {
    Hammerstein::new(DeadZone::identity(), Arx::new(a, b, nk).unwrap()).unwrap()
}

/// A fast design (the algebra under test does not depend on the defaults, which are tuned on the
/// rig and slower: the windows below are sized for this one).
fn fast() -> ControllerSpec {
    ControllerSpec { poles: PoleSpec { zeta: 2.0, wn: 35.0 }, ..ControllerSpec::default() }
}

fn pp() -> ControllerSpec {
    ControllerSpec { mode: Mode::Pp, u_max: 1e9, ..fast() }
}

/// `T(q) y(t) = H B(q) r(t)` from rest, written out (y in deviation from `y0`).
fn transfer_response(t: &[f64], b_delayed: &[f64], h: f64, r: &[f64], y0: f64) -> Vec<f64> {
    let mut y = vec![0.0; r.len()];
    for k in 0..r.len() {
        let mut v = 0.0;
        for (i, ti) in t.iter().enumerate().skip(1) {
            if k >= i {
                v -= ti * y[k - i];
            }
        }
        for (j, bj) in b_delayed.iter().enumerate() {
            if k >= j {
                v += h * bj * (r[k - j] - y0);
            }
        }
        y[k] = v;
    }
    y.iter().map(|v| v + y0).collect()
}

#[test]
fn linear_loop_matches_bh_over_t_and_has_unit_static_gain() {
    let cases = [
        (vec![-1.6, 0.6], vec![0.002], 1, 0.0), // integrating, the EPA-like model
        (vec![-1.6, 0.6], vec![0.0007, 0.0004], 2, 0.25), // integrating, nb = 2, nk = 2, y0 = 0.25 m
        (vec![-1.2, 0.35], vec![0.05, 0.02], 1, 0.0), // stable, non-integrating
        (vec![-2.2, 1.6, -0.38], vec![0.01, 0.004, 0.001], 3, 0.0), // third order, unstable open loop
    ];
    for (a, b, nk, y0) in cases {
        let m = linear(a.clone(), b.clone(), nk);
        let mut ctrl = Controller::new(&m, &pp(), TS).unwrap();
        let mut plant = HammersteinSim::new(m.clone(), TS, y0);
        let r = step_reference(TS, y0, 0.1, 0.3, 6.0);
        let rec = closed_loop(&mut plant, &mut ctrl, &r);
        let d = ctrl.design();
        let want = transfer_response(&d.t, &m.arx.b_poly_delayed(), d.h, &r, y0);
        for (k, (got, want)) in rec.y.iter().zip(&want).enumerate() {
            assert!((got - want).abs() < 1e-10, "a {a:?} sample {k}: {got} vs {want}");
        }
        // Static gain exactly one: the final value is the reference.
        assert_relative_eq!(*rec.y.last().unwrap(), y0 + 0.1, epsilon = 1e-10);
        // Recording layout: time = k·Ts, r as given.
        assert_relative_eq!(rec.time[250], 2.5, epsilon = 1e-12);
        assert_eq!(rec.r.as_deref(), Some(&r[..]));
    }
}

#[test]
fn gauss_seidel_timing_u_k_uses_y_k() {
    // u(t_k) is computed from y(t_k): stepping the controller by hand on the recorded y reproduces u.
    let m = linear(vec![-1.6, 0.6], vec![0.002], 1);
    let mut ctrl = Controller::new(&m, &pp(), TS).unwrap();
    let mut plant = HammersteinSim::new(m.clone(), TS, 0.0);
    let r = step_reference(TS, 0.0, 0.05, 0.0, 1.0);
    let rec = closed_loop(&mut plant, &mut ctrl, &r);
    let mut again = Controller::new(&m, &pp(), TS).unwrap();
    for ((&rk, &yk), &uk) in r.iter().zip(&rec.y).zip(&rec.u) {
        assert_eq!(again.step(rk, yk), uk);
    }
    // The first sample: y(t_0) = 0, so u(t_0) = H r(t_0) (no history yet).
    assert_relative_eq!(rec.u[0], ctrl.design().h * 0.05, max_relative = 1e-12);
}

#[test]
fn clipped_command_is_remembered_as_applied_anti_windup() {
    // nk = 2, nb = 2 gives F of degree 3, so the F recursion matters.
    let m = linear(vec![-1.6, 0.6], vec![0.0007, 0.0004], 2);
    let spec = ControllerSpec { mode: Mode::Pp, u_max: 2.0, ..fast() };
    let mut ctrl = Controller::new(&m, &spec, TS).unwrap();
    let d = ctrl.design().clone();
    // Reference: the RST law written out, remembering the clipped command.
    let (mut um, mut ym) = (vec![0.0; d.f.len() - 1], vec![0.0; d.g.len() - 1]);
    let mut plant = HammersteinSim::new(m.clone(), TS, 0.0);
    let mut clipped = 0;
    for k in 0..400 {
        let (r, y) = (if k >= 10 { 0.3 } else { 0.0 }, plant.output());
        let mut v = d.h * r - d.g[0] * y;
        for i in 1..d.g.len() {
            v -= d.g[i] * ym[i - 1];
        }
        for i in 1..d.f.len() {
            v -= d.f[i] * um[i - 1];
        }
        let want = v.clamp(-2.0, 2.0);
        clipped += (want != v) as usize;
        let got = ctrl.step(r, y);
        assert!((got - want).abs() < 1e-9, "sample {k}: {got} vs {want}");
        um.rotate_right(1);
        um[0] = want;
        if !ym.is_empty() {
            ym.rotate_right(1);
            ym[0] = y;
        }
        plant.step(got);
    }
    assert!(clipped > 10, "the test must exercise clipping ({clipped} samples clipped)");
    assert_relative_eq!(plant.output(), 0.3, epsilon = 1e-6);
}

/// A non-finite input is a dropped sample: the controller outputs 0 and remembers it as if the
/// reading had stayed at the last good one. Against the RST law written out with that rule, sample
/// for sample, through a burst that falls inside the step's transient.
#[test]
fn nan_input_is_held_as_the_last_reading_with_a_null_command() {
    let m = linear(vec![-1.6, 0.6], vec![0.0007, 0.0004], 2);
    let mut ctrl = Controller::new(&m, &pp(), TS).unwrap();
    let d = ctrl.design().clone();
    assert!(d.g.len() > 1 && d.f.len() > 1, "the test needs both recursions");
    let (mut um, mut ym) = (vec![0.0; d.f.len() - 1], vec![0.0; d.g.len() - 1]);
    let mut plant = HammersteinSim::new(m.clone(), TS, 0.0);
    let bad = 13..=15;
    for k in 0..400 {
        let y = plant.output();
        let r = if k >= 10 { 0.3 } else { 0.0 };
        let (r_in, y_in) = match k {
            13 => (f64::NAN, y),
            14 => (r, f64::NAN),
            15 => (f64::INFINITY, f64::NEG_INFINITY),
            _ => (r, y),
        };
        let (want, y_kept) = if bad.contains(&k) {
            (0.0, ym[0])
        } else {
            let mut v = d.h * r - d.g[0] * y;
            for i in 1..d.g.len() {
                v -= d.g[i] * ym[i - 1];
            }
            for i in 1..d.f.len() {
                v -= d.f[i] * um[i - 1];
            }
            (v, y)
        };
        let got = ctrl.step(r_in, y_in);
        assert!((got - want).abs() < 1e-9, "sample {k}: {got} vs {want}");
        um.rotate_right(1);
        um[0] = want;
        ym.rotate_right(1);
        ym[0] = y_kept;
        plant.step(got);
    }
    // The burst cost time, not the target: the integrating loop still settles on it.
    assert_relative_eq!(plant.output(), 0.3, epsilon = 1e-6);
}

/// The same burst in every mode, at rest before a step. At rest every mode's linear law gives 0 (to
/// rounding; NGIDZ then sits on the dead zone's edge), so a burst held as described leaves the run as
/// it was without it. A poisoned state (null
/// commands for good, or a NaN kept in the history) would leave the plant where it started.
#[test]
fn nan_input_does_not_poison_any_mode() {
    let m = Hammerstein::new(
        DeadZone::new(-1.0, 0.8, 1.0, 1.0).unwrap(),
        Arx::new(vec![-1.6, 0.6], vec![0.002], 1).unwrap(),
    )
    .unwrap();
    let burst = 20..=22;
    for mode in Mode::ALL {
        let spec = ControllerSpec { mode, ..fast() };
        let run = |with_burst: bool| {
            let mut ctrl = Controller::new(&m, &spec, TS).unwrap();
            let mut plant = HammersteinSim::new(m.clone(), TS, 0.1);
            let mut trace = Vec::new();
            for k in 0..300 {
                let y = plant.output();
                let r = if k >= 50 { 0.2 } else { 0.1 };
                let (r_in, y_in) = match k {
                    20 if with_burst => (f64::NAN, y),
                    21 if with_burst => (r, f64::NAN),
                    22 if with_burst => (f64::INFINITY, f64::NEG_INFINITY),
                    _ => (r, y),
                };
                let u = ctrl.step(r_in, y_in);
                plant.step(u);
                trace.push((u, y));
            }
            // Huge finite inputs that overflow the recursion are handled the same way.
            assert_eq!(ctrl.step(1e308, -1e308), 0.0, "{mode}");
            trace
        };
        let (clean, burst_run) = (run(false), run(true));
        for k in burst.clone() {
            assert_eq!(burst_run[k].0, 0.0, "{mode}: a non-finite input gives the null command");
        }
        for (k, (a, b)) in clean.iter().zip(&burst_run).enumerate() {
            let same_u = burst.contains(&k) || (a.0 - b.0).abs() < 1e-9;
            assert!(same_u && (a.1 - b.1).abs() < 1e-12, "{mode} sample {k}: {a:?} vs {b:?}");
        }
        let moved = clean.last().unwrap().1 - 0.1;
        assert!(moved > 0.05, "{mode}: the step must move the plant (moved {moved} m)");
    }
}

#[test]
fn reset_restores_the_fresh_state_and_clone_serde_carry_the_state() {
    let m = Hammerstein::new(
        DeadZone::new(-1.0, 0.8, 1.1, 0.9).unwrap(),
        Arx::new(vec![-1.6, 0.6], vec![0.0007, 0.0003], 2).unwrap(),
    )
    .unwrap();
    let spec = ControllerSpec { poles: PoleSpec { zeta: 1.2, wn: 25.0 }, ..fast() };
    let inputs: Vec<(f64, f64)> = (0..200).map(|k| (0.3, 0.2 + 0.0005 * k as f64 + 0.001 * (k as f64).sin())).collect();
    let fresh = |ins: &[(f64, f64)]| {
        let mut c = Controller::new(&m, &spec, TS).unwrap();
        ins.iter().map(|&(r, y)| c.step(r, y)).collect::<Vec<_>>()
    };
    let want = fresh(&inputs);
    // Deterministic.
    assert_eq!(fresh(&inputs), want);
    // Reset after a run = new.
    let mut c = Controller::new(&m, &spec, TS).unwrap();
    for &(r, y) in &inputs[..120] {
        c.step(r, y);
    }
    let mut snapshot = c.clone();
    let json = serde_json::to_string(&c).unwrap();
    let mut restored: Controller = serde_json::from_str(&json).unwrap();
    for &(r, y) in &inputs[120..] {
        let u = c.step(r, y);
        assert_eq!(snapshot.step(r, y), u);
        // serde_json without its `float_roundtrip` feature may parse a float one ULP off.
        assert_relative_eq!(restored.step(r, y), u, max_relative = 1e-12);
    }
    c.reset();
    let again: Vec<f64> = inputs.iter().map(|&(r, y)| c.step(r, y)).collect();
    assert_eq!(again, want);
}

#[test]
fn step_reference_layout() {
    let r = step_reference(0.01, 0.2, -0.05, 0.5, 2.0);
    assert_eq!(r.len(), 200);
    assert_eq!(r[49], 0.2);
    assert_eq!(r[50], 0.2 - 0.05);
    assert_eq!(r[199], 0.2 - 0.05);
    assert!(step_reference(0.01, 0.0, 1.0, 0.0, 0.0).is_empty());
}

#[test]
fn plant_trait_object_works_in_the_loop() {
    // closed_loop takes any Plant; a plant that just integrates u (y(t+1) = y(t) + 0.001 u) with
    // the matching model: A = 1 − q⁻¹, B = 0.001 q⁻¹.
    struct Integrator(f64);
    impl Plant for Integrator {
        fn output(&self) -> f64 {
            self.0
        }
        fn step(&mut self, u: f64) {
            self.0 += 0.001 * u;
        }
        fn ts(&self) -> f64 {
            TS
        }
    }
    let m = linear(vec![-1.0], vec![0.001], 1);
    let mut ctrl = Controller::new(&m, &pp(), TS).unwrap();
    let r = step_reference(TS, 0.0, 0.1, 0.0, 3.0);
    let rec = closed_loop(&mut Integrator(0.0), &mut ctrl, &r);
    let want = transfer_response(&ctrl.design().t, &m.arx.b_poly_delayed(), ctrl.design().h, &r, 0.0);
    for (got, want) in rec.y.iter().zip(&want) {
        assert!((got - want).abs() < 1e-12);
    }
}
