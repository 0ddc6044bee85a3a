//! Identification on the physics-based virtual rig (src/rig) with the default orders: the dead-zone
//! found must sit at the valve's configured spool overlap (widened a little by friction, which the
//! Hammerstein model can only express as dead band), the model must predict held-out data, and its
//! steady velocities must match the rig's documented full-opening speeds.

use epa::ident::{identify, record_closed_loop, Excitation, IdentConfig, PositionHold};
use epa::rig::{Effects, Rig, RigConfig};

/// Steady velocity (m/s) of the identified model for a constant command u: the delta form's
/// increment obeys v = c₁ v + c₂ v + b u_d once A(1) ≈ 0, with c₁ = a₂ + a₃, c₂ = a₃ (na = 3).
fn steady_velocity(m: &epa::model::Hammerstein, u: f64, ts: f64) -> f64 {
    let a = &m.arx.a;
    let b: f64 = m.arx.b.iter().sum();
    b * m.deadzone.apply(u) / (1.0 - a[1] - 2.0 * a[2]) / ts
}

#[test]
fn identifies_the_virtual_rig() {
    let cfg = RigConfig::default();
    assert_eq!((cfg.b_l, cfg.b_r), (-1.0, 0.8), "the rig's nominal spool overlap this test refers to");
    for seed in 1..=3 {
        let mut rig = Rig::new(&cfg, &Effects::none(), seed).unwrap();
        let hold = PositionHold { u_max: cfg.u_max, y_ref: 0.5 * cfg.stroke_m, ..PositionHold::default() };
        rig.set_position(hold.y_ref).unwrap();
        let n = (60.0 / cfg.ts).round() as usize;
        let rec = record_closed_loop(&mut rig, &Excitation::rich(seed).samples(n, cfg.ts).unwrap(), &hold);
        let id = identify(&rec, &IdentConfig::default()).unwrap();
        let (dz, f) = (&id.model.deadzone, &id.fit);
        let (v_ext, v_ret) = (steady_velocity(&id.model, 5.0, cfg.ts), steady_velocity(&id.model, -5.0, cfg.ts));
        println!(
            "seed {seed}: b_l {:.3} b_r {:.3} m_l {:.3} m_r {:.3}; fit 1-step {:.2} 50-step {:.2} free {:.2}; v(±5 V) {v_ext:.3} / {v_ret:.3} m/s",
            dz.b_l, dz.b_r, dz.m_l, dz.m_r, f.one_step_fit_pct, f.k_step_fit_pct, f.free_run_fit_pct
        );
        assert!((dz.b_l - cfg.b_l).abs() <= 0.2, "seed {seed}: b_l {}", dz.b_l);
        assert!(dz.b_r - cfg.b_r >= -0.1 && dz.b_r - cfg.b_r <= 0.35, "seed {seed}: b_r {}", dz.b_r);
        assert!(f.k_step_fit_pct > 85.0 && f.one_step_fit_pct > 99.5, "seed {seed}: {f:?}");
        // src/rig documents ≈ 0.71 m/s extending and ≈ 0.60 m/s retracting at full opening (8.2 kg).
        assert!((v_ext - 0.71).abs() < 0.2 * 0.71, "seed {seed}: extending {v_ext} m/s");
        assert!((v_ret + 0.60).abs() < 0.2 * 0.60, "seed {seed}: retracting {v_ret} m/s");
    }
}

/// The rig is an integrator, so a model with A(1) ≠ 0 misplaces where its loop settles. A free fit
/// gives A(1) ≈ −2e-5; H = T(1)/B(1) then differs from G(1) (= (T(1) − A(1)F(1))/B(1)), and on the
/// rig the linear loop rests where H·r = G(1)·y: off target by (H/G(1) − 1)·r, about −3 mm per metre
/// of absolute position. Measured under NGIDZ at two holds, each approached from below (the dead
/// band's share of the error is then the same at both): their difference must be the analytic
/// (H/G(1) − 1)·Δr for the free fit, and nothing for the identified integrator (the default).
/// The poles are fixed at (ζ, ωn) = (2, 9.5), where this was measured: the dead band's share is
/// then equal at both holds to 0.2 mm. At the default ωn = 9 it differs by 0.4 mm (the integrator
/// shifts −0.39 mm), too close to the free fit's 1 mm to tell the two apart reliably.
#[test]
fn an_identified_integrator_settles_on_target_at_any_position() {
    use epa::control::{closed_loop, Controller, ControllerSpec, Mode};
    let cfg = RigConfig::default();
    let mut rig = Rig::new(&cfg, &Effects::none(), 1).unwrap();
    let hold = PositionHold { u_max: cfg.u_max, y_ref: 0.5 * cfg.stroke_m, ..PositionHold::default() };
    rig.set_position(hold.y_ref).unwrap();
    let n = (60.0 / cfg.ts).round() as usize;
    let rec = record_closed_loop(&mut rig, &Excitation::rich(1).samples(n, cfg.ts).unwrap(), &hold);
    // Holds of 4 s: 0.06 → 0.12 m (from below), down to 0.06, then → 0.42 m (from below).
    let levels = [0.06, 0.12, 0.06, 0.42];
    let per = (4.0 / cfg.ts) as usize;
    let r: Vec<f64> = levels.iter().flat_map(|&l| std::iter::repeat_n(l, per)).collect();
    let (low, high) = (2 * per - 1, 4 * per - 1);
    let mut shifts = Vec::new();
    for integrator in [false, true] {
        let id = identify(&rec, &IdentConfig { integrator, ..IdentConfig::default() }).unwrap();
        let poles = epa::control::PoleSpec { zeta: 2.0, wn: 9.5 };
        let spec = ControllerSpec { mode: Mode::Ngidz, poles, ..ControllerSpec::default() };
        let mut ctrl = Controller::new(&id.model, &spec, cfg.ts).unwrap();
        let d = ctrl.design().clone();
        let bias = d.h / d.static_feedback_gain() - 1.0;
        let mut plant = Rig::new(&cfg, &Effects::none(), 1).unwrap();
        plant.set_position(levels[0]).unwrap();
        let run = closed_loop(&mut plant, &mut ctrl, &r);
        let err = |k: usize| run.y[k] - r[k];
        let (shift, expected) = (err(high) - err(low), bias * (levels[3] - levels[1]));
        println!(
            "integrator {integrator}: A(1) = {:.2e}, H/G(1) − 1 = {bias:.2e}; errors {:.3} mm at {} m, {:.3} mm at {} m: \
             shift {:.3} mm, analytic {:.3} mm",
            1.0 + id.model.arx.a.iter().sum::<f64>(),
            err(low) * 1e3,
            levels[1],
            err(high) * 1e3,
            levels[3],
            shift * 1e3,
            expected * 1e3
        );
        if integrator {
            assert!(bias.abs() < 1e-9, "an integrator's H is its G(1): {bias:e}");
        } else {
            assert!(expected < -0.5e-3, "the free fit's bias over 0.3 m is −0.5 mm or more: {expected:e}");
        }
        assert!((shift - expected).abs() < 0.3e-3, "shift {shift:e} m vs analytic {expected:e} m");
        shifts.push(shift);
    }
    assert!(
        shifts[1].abs() < 0.3 * shifts[0].abs(),
        "the integrator's shift is small beside the free fit's: {shifts:?}"
    );
}
