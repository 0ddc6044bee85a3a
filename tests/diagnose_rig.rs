//! Proof on concealed effects of the physics rig.

mod diagnose_support;

use diagnose_support::rig as pipe;
use epa::rig::{Effects, LoadChange, RigConfig, SoftStop, StopSide};
use rayon::prelude::*;

#[test]
fn explore_rig() {
    let cfg = RigConfig::default();
    let mut cases: Vec<(&str, Effects)> = vec![("clean", Effects::none())];
    let e = |f: &dyn Fn(&mut Effects)| {
        let mut x = Effects::none();
        f(&mut x);
        x
    };
    cases.push(("coulomb_friction", e(&|x| x.coulomb_friction = Some(40.0))));
    cases.push(("dead_time", e(&|x| x.dead_time = Some(0.03))));
    cases.push(("valve_saturation", e(&|x| x.valve_saturation = Some(3.0))));
    cases.push(("backlash", e(&|x| x.backlash = Some(0.001))));
    cases.push(("supply_pressure_drift", e(&|x| x.supply_pressure_drift = Some(-2500.0))));
    cases.push(("load_change", e(&|x| x.load_change = Some(LoadChange { at_s: 18.0, delta_kg: 10.0 }))));
    cases.push(("sensor_drift", e(&|x| x.sensor_drift = Some(2e-4))));
    cases.push(("direction_asymmetry", e(&|x| x.direction_asymmetry = Some(0.7))));
    cases.push(("air_compressibility", e(&|x| x.air_compressibility = Some(1e-4))));
    cases.push(("end_stop", e(&|x| x.end_stop = Some(SoftStop::new(0.33, StopSide::Upper)))));
    let only = std::env::var("EPA_ONLY").ok();
    let cases: Vec<_> = cases.into_iter().filter(|(n, _)| only.as_deref().is_none_or(|o| o.split(',').any(|x| x == *n))).collect();
    let out: Vec<String> = cases
        .par_iter()
        .map(|(name, eff)| {
            let t = std::time::Instant::now();
            let case = pipe::record(&cfg, eff, 1);
            let t_rec = t.elapsed().as_secs_f64();
            let o = pipe::run(&case, 1);
            let d = &o.diagnosis;
            let mut s = format!("=== {name} (record {t_rec:.1} s, diagnose {:.1} s) \n", t.elapsed().as_secs_f64() - t_rec);
            s += &format!("   given fit {:?}\n", d.fit_given.iter().map(|f| (f.nrmse_fit_pct, f.rms_m * 1e3)).collect::<Vec<_>>());
            for f in &d.findings {
                s += &format!("  FOUND {} {:?} dBIC {:.1} rel {:.3} g {:.3}\n", f.effect, f.parameters.iter().map(|p| (p.name.clone(), p.value)).collect::<Vec<_>>(), f.score.delta_bic, f.score.rel_improvement, f.gain_factor);
            }
            for r in d.rejected.iter().filter(|_| std::env::var("EPA_REJ").is_ok()) {
                s += &format!("  rej {} dBIC {:.1} rel {:.3} {:?}\n", r.effect, r.score.delta_bic, r.score.rel_improvement, r.parameters.iter().map(|p| (p.name.clone(), (p.value * 1e4).round() / 1e4)).collect::<Vec<_>>());
            }
            s
        })
        .collect();
    for s in out {
        eprint!("{s}");
    }
}

#[test]
fn dump_clean() {
    let cfg = RigConfig::default();
    let case = pipe::record(&cfg, &Effects::none(), 1);
    case.steps.write_csv(std::path::Path::new("/tmp/diag_clean_steps.csv")).unwrap();
    case.model.save(std::path::Path::new("/tmp/diag_clean_model.json")).unwrap();
    let p = case.model.hammerstein().predict(&case.steps.u, &case.steps.y, 50);
    let s: String = p.iter().map(|v| format!("{v}\n")).collect();
    std::fs::write("/tmp/diag_clean_pred50.txt", s).unwrap();
}

#[test]
fn loop_quality() {
    use epa::control::{closed_loop, Controller, ControllerSpec, Mode};
    use epa::ident::{identify, record_closed_loop, Excitation, IdentConfig, PositionHold};
    use epa::rig::Rig;
    let cfg = RigConfig::default();
    for ident_s in [40.0, 60.0] {
        for seed in [1u64, 2] {
            let n = (ident_s / cfg.ts) as usize;
            let mut rig = Rig::new(&cfg, &Effects::none(), seed).unwrap();
            let hold = PositionHold { u_max: cfg.u_max, y_ref: 0.25, ..PositionHold::default() };
            rig.set_position(0.25).unwrap();
            let ex = Excitation::rich(seed).samples(n, cfg.ts).unwrap();
            let rec = record_closed_loop(&mut rig, &ex, &hold);
            let id = identify(&rec, &IdentConfig::default()).unwrap();
            for mode in [Mode::Pp, Mode::Ngidz, Mode::Ffidz] {
                let spec = ControllerSpec { mode, ..ControllerSpec::default() };
                let mut ctrl = Controller::new(&id.model, &spec, cfg.ts).unwrap();
                let r = pipe::steps(seed, cfg.ts, 36.0, 2.0);
                let mut rig = Rig::new(&cfg, &Effects::none(), seed + 1000).unwrap();
                rig.set_position(r[0]).unwrap();
                let st = closed_loop(&mut rig, &mut ctrl, &r);
                // tracking error RMS in the second half of each hold, and command switching
                let mut se = 0.0; let mut c = 0; let mut sat = 0;
                for k in 0..st.len() { if k % 200 >= 100 { se += (st.r.as_ref().unwrap()[k] - st.y[k]).powi(2); c += 1; } if st.u[k].abs() >= 4.99 { sat += 1; } }
                let p = id.model.predict(&st.u, &st.y, 50);
                let e: f64 = p.iter().zip(&st.y).map(|(a, b)| (a - b).powi(2)).sum::<f64>() / st.len() as f64;
                eprintln!("ident {ident_s} seed {seed} {mode:?}: settled err rms {:.2} mm, sat {:.0}%, pred50 rms {:.2} mm; dz {:?} ident fit {:.1}", (se / c as f64).sqrt() * 1e3, 100.0 * sat as f64 / st.len() as f64, e.sqrt() * 1e3, id.model.deadzone, id.fit.k_step_fit_pct);
            }
        }
    }
}

#[test]
fn dump_pp() {
    use epa::control::{closed_loop, Controller, ControllerSpec, Mode};
    use epa::rig::Rig;
    let cfg = RigConfig::default();
    let case = pipe::record(&cfg, &Effects::none(), 1);
    let spec = ControllerSpec { mode: Mode::Pp, ..ControllerSpec::default() };
    let mut ctrl = Controller::new(&case.model.hammerstein(), &spec, cfg.ts).unwrap();
    let r = pipe::steps(1, cfg.ts, 36.0, 2.0);
    let mut rig = Rig::new(&cfg, &Effects::none(), 1001).unwrap();
    rig.set_position(r[0]).unwrap();
    let st = closed_loop(&mut rig, &mut ctrl, &r);
    st.write_csv(std::path::Path::new("/tmp/diag_pp_steps.csv")).unwrap();
    let p = case.model.hammerstein().predict(&st.u, &st.y, 50);
    let p10 = case.model.hammerstein().predict(&st.u, &st.y, 10);
    let s: String = p.iter().zip(&p10).map(|(v, w)| format!("{v},{w}\n")).collect();
    std::fs::write("/tmp/diag_pp_pred.txt", s).unwrap();
}

#[test]
fn spec_scan() {
    use epa::control::{closed_loop, Controller, ControllerSpec, Mode, PoleSpec};
    use epa::rig::Rig;
    let cfg = RigConfig::default();
    let case = pipe::record(&cfg, &Effects::none(), 1);
    for mode in [Mode::Pp, Mode::Ngidz, Mode::Ffidz] {
        for (zeta, wn) in [(1.0, 8.0), (1.0, 12.0), (2.0, 20.0), (2.0, 35.0)] {
            let spec = ControllerSpec { mode, poles: PoleSpec { zeta, wn }, ..ControllerSpec::default() };
            let Ok(mut ctrl) = Controller::new(&case.model.hammerstein(), &spec, cfg.ts) else { eprintln!("{mode:?} {zeta} {wn}: design failed"); continue };
            let r = pipe::steps(1, cfg.ts, 36.0, 2.0);
            let mut rig = Rig::new(&cfg, &Effects::none(), 1001).unwrap();
            rig.set_position(r[0]).unwrap();
            let st = closed_loop(&mut rig, &mut ctrl, &r);
            let mut se = 0.0; let mut c = 0; let mut sat = 0;
            for k in 0..st.len() { if k % 200 >= 100 { se += (st.r.as_ref().unwrap()[k] - st.y[k]).powi(2); c += 1; } if st.u[k].abs() >= 4.99 { sat += 1; } }
            let m = case.model.hammerstein();
            let p = m.predict(&st.u, &st.y, 50);
            let fit = epa::ident::nrmse_fit_all(&st.y, &p).unwrap();
            let e: f64 = p.iter().zip(&st.y).map(|(a, b)| (a - b).powi(2)).sum::<f64>() / st.len() as f64;
            eprintln!("{mode:?} zeta {zeta} wn {wn}: settled err {:.2} mm, sat {:.0}%, pred50 rms {:.2} mm fit {:.1}", (se / c as f64).sqrt() * 1e3, 100.0 * sat as f64 / st.len() as f64, e.sqrt() * 1e3, fit);
        }
    }
}

#[test]
fn ident_scan() {
    use epa::control::{closed_loop, Controller, ControllerSpec, Mode, PoleSpec};
    use epa::ident::{identify, record_closed_loop, Excitation, IdentConfig, PositionHold, PredictionCost};
    use epa::rig::Rig;
    let cfg = RigConfig::default();
    let n = (40.0 / cfg.ts) as usize;
    let mut rig = Rig::new(&cfg, &Effects::none(), 1).unwrap();
    let hold = PositionHold { u_max: cfg.u_max, y_ref: 0.25, ..PositionHold::default() };
    rig.set_position(0.25).unwrap();
    let ex = Excitation::rich(1).samples(n, cfg.ts).unwrap();
    let rec = record_closed_loop(&mut rig, &ex, &hold);
    for (na, nb, cost) in [(2, 2, PredictionCost::OneStep), (2, 2, PredictionCost::KStep(20)), (3, 3, PredictionCost::OneStep), (3, 3, PredictionCost::KStep(20)), (4, 3, PredictionCost::KStep(20))] {
        let ic = IdentConfig { na, nb, cost, ..IdentConfig::default() };
        let t = std::time::Instant::now();
        let Ok(id) = identify(&rec, &ic) else { eprintln!("{na} {nb} {cost:?} failed"); continue };
        let ti = t.elapsed().as_secs_f64();
        for (zeta, wn) in [(1.0, 12.0), (2.0, 35.0)] {
            let spec = ControllerSpec { mode: Mode::Ffidz, poles: PoleSpec { zeta, wn }, ..ControllerSpec::default() };
            let Ok(mut ctrl) = Controller::new(&id.model, &spec, cfg.ts) else { eprintln!("design failed"); continue };
            let r = pipe::steps(1, cfg.ts, 36.0, 2.0);
            let mut rig = Rig::new(&cfg, &Effects::none(), 1001).unwrap();
            rig.set_position(r[0]).unwrap();
            let st = closed_loop(&mut rig, &mut ctrl, &r);
            let mut se = 0.0; let mut c = 0; let mut sat = 0;
            for k in 0..st.len() { if k % 200 >= 100 { se += (st.r.as_ref().unwrap()[k] - st.y[k]).powi(2); c += 1; } if st.u[k].abs() >= 4.99 { sat += 1; } }
            let p = id.model.predict(&st.u, &st.y, 50);
            let fit = epa::ident::nrmse_fit_all(&st.y, &p).unwrap();
            let p10 = id.model.predict(&st.u, &st.y, 10);
            let fit10 = epa::ident::nrmse_fit_all(&st.y, &p10).unwrap();
            eprintln!("na {na} nb {nb} {cost:?} ({ti:.1} s; ident fit {:.1}) zeta {zeta} wn {wn}: settled {:.2} mm, sat {:.0}%, fit50 {:.1} fit10 {:.1}", id.fit.k_step_fit_pct, (se / c as f64).sqrt() * 1e3, 100.0 * sat as f64 / st.len() as f64, fit, fit10);
        }
    }
}

fn nelder_mead(f: &dyn Fn(&[f64]) -> f64, x0: &[f64], scale: &[f64], iters: usize) -> (Vec<f64>, f64) {
    let n = x0.len();
    let mut s: Vec<Vec<f64>> = vec![x0.to_vec()];
    for i in 0..n { let mut x = x0.to_vec(); x[i] += scale[i]; s.push(x); }
    let mut fs: Vec<f64> = s.iter().map(|x| f(x)).collect();
    for _ in 0..iters {
        let mut idx: Vec<usize> = (0..=n).collect();
        idx.sort_by(|&a, &b| fs[a].total_cmp(&fs[b]));
        s = idx.iter().map(|&i| s[i].clone()).collect(); fs = idx.iter().map(|&i| fs[i]).collect();
        let c: Vec<f64> = (0..n).map(|j| s[..n].iter().map(|x| x[j]).sum::<f64>() / n as f64).collect();
        let pt = |t: f64| -> Vec<f64> { (0..n).map(|j| c[j] + t * (s[n][j] - c[j])).collect() };
        let xr = pt(-1.0); let fr = f(&xr);
        if fr < fs[0] { let xe = pt(-2.0); let fe = f(&xe); if fe < fr { s[n] = xe; fs[n] = fe } else { s[n] = xr; fs[n] = fr } }
        else if fr < fs[n - 1] { s[n] = xr; fs[n] = fr }
        else { let xc = pt(0.5); let fc = f(&xc); if fc < fs[n] { s[n] = xc; fs[n] = fc } else { for i in 1..=n { for j in 0..n { s[i][j] = s[0][j] + 0.5 * (s[i][j] - s[0][j]); } fs[i] = f(&s[i]); } } }
    }
    (s[0].clone(), fs[0])
}

#[test]
fn refit_null() {
    use epa::model::Hammerstein;
    let cfg = RigConfig::default();
    let case = pipe::record(&cfg, &Effects::none(), 1);
    let base = case.model.hammerstein();
    let (u, y) = (&case.steps.u, &case.steps.y);
    let ys = epa::diagnose::signals::savgol(y, 4);
    let n = y.len();
    let fit_idx: Vec<usize> = (100..n).filter(|t| (t / 100) % 3 != 1).step_by(8).collect();
    let val_idx: Vec<usize> = (100..n).filter(|t| (t / 100) % 3 == 1).collect();
    let na = base.arx.na();
    let build = |x: &[f64]| { let mut m = base.clone(); for i in 0..na { m.arx.a[i] = x[i]; } for j in 0..m.arx.nb() { m.arx.b[j] = x[na + j] * 1e-4; } m };
    let sse = |m: &Hammerstein, idx: &[usize]| { let p = m.predict(u, &ys, 54); idx.iter().map(|&i| (y[i] - p[i]).powi(2)).sum::<f64>() / idx.len() as f64 };
    let x0: Vec<f64> = base.arx.a.iter().copied().chain(base.arx.b.iter().map(|b| b * 1e4)).collect();
    let scale: Vec<f64> = x0.iter().map(|v| 0.002 * v.abs().max(0.1)).collect();
    eprintln!("given: fit rms {:.3} val rms {:.3}", sse(&base, &fit_idx).sqrt() * 1e3, sse(&base, &val_idx).sqrt() * 1e3);
    let f = |x: &[f64]| sse(&build(x), &fit_idx);
    let t = std::time::Instant::now();
    let (x, _) = nelder_mead(&f, &x0, &scale, 600);
    let m = build(&x);
    eprintln!("refit ({:.1} s): fit rms {:.3} val rms {:.3}; a {:?} b {:?}", t.elapsed().as_secs_f64(), sse(&m, &fit_idx).sqrt() * 1e3, sse(&m, &val_idx).sqrt() * 1e3, m.arx.a, m.arx.b);
}

#[test]
fn dump_friction() {
    let cfg = RigConfig::default();
    let mut e = Effects::none();
    e.coulomb_friction = Some(40.0);
    let case = pipe::record(&cfg, &e, 1);
    case.steps.write_csv(std::path::Path::new("/tmp/diag_fr_steps.csv")).unwrap();
    let m = case.model.hammerstein();
    let p = m.predict(&case.steps.u, &case.steps.y, 50);
    let p10 = m.predict(&case.steps.u, &case.steps.y, 10);
    let s: String = p.iter().zip(&p10).map(|(v, w)| format!("{v},{w}\n")).collect();
    std::fs::write("/tmp/diag_fr_pred.txt", s).unwrap();
}
