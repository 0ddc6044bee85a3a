//! Why the loop designed at 8.2 kg limit-cycles at light loads: the margins of the RST loop against
//! ARX models identified on the rig at other loads (same excitation as `epa experiment`), and the
//! 200 mm step at 3.1 / 23.5 kg with the controller variants that isolate one cause each.
//!
//! `cargo run --release --example limit_cycle -- SEED [AUX_POLE [rig_field=json ...]]`: plain rig
//! fields change the rig of the step runs only (the identification and design stay nominal);
//! `base.<field>=json` changes the rig everywhere, `spec.<path>=json` the controller spec,
//! `ident.integrator=false` fits A freely. README's figures for the seals-only rig and the earlier
//! design (measured on the free fit): `-- 1 0 base.viscous_n_s_per_m=100 spec.poles.wn=10
//! spec.comp.lc=0.6 spec.comp.e_se=0.03 ident.integrator=false`.
//!
//! What it showed on the free fit with the earlier design (ωn = 9.5; README, "Against the paper";
//! with today's defaults every closed-loop pole above lies inside the unit circle and the margin
//! against ARX(5,3,1) at 3.1 kg is 0.056): the limit cycle is the linear loop's instability
//! against dynamics the ARX(3,1,1) misses (ARX(4,2,1)/(5,3,1) of the same recordings put a closed-
//! loop pole at |z| ≈ 1.6 near 16 Hz at 3.1 kg, 1.3 at 8.2 kg, none at 23.5 kg), bounded by the
//! ±5 V clip: it persists on a slow ramp (no large error), in PP mode, with zero noise or a faster
//! spool, and it is not windup — with T's extra poles at the origin and nb = nk = 1 the design
//! gives F = 1 exactly (a_na·f₁ = t_{na+1} = 0), so the controller has no command memory at all.
use epa::control::{compensator, poly, step_reference, Controller, Mode, RstDesign};
use epa::experiment::{record_identification, ExperimentConfig};
use epa::ident::identify;
use epa::model::{Hammerstein, HammersteinSim, Plant};
use epa::rig::{Effects, Rig, RigConfig};
use nalgebra::Complex;

/// The largest closed-loop pole modulus of the RST loop on the model `p` (m = mean slope).
fn max_cl_pole(d: &RstDesign, p: &Hammerstein) -> String {
    let m = 0.5 * (p.deadzone.m_l + p.deadzone.m_r);
    let bg: Vec<f64> = poly::mul(&p.arx.b_poly_delayed(), &d.g).iter().map(|v| v * m).collect();
    let cl = poly::roots(&poly::add(&poly::mul(&p.arx.a_poly(), &d.f), &bg)).unwrap();
    let z = cl.iter().copied().max_by(|a, b| a.norm().total_cmp(&b.norm())).unwrap();
    format!("{:.3} at {:.1} Hz", z.norm(), z.arg().abs() / (2.0 * std::f64::consts::PI * 0.01))
}

/// Modulus margin, gain margin (×, including the Nyquist frequency), phase margin (deg), delay
/// margin (s), the frequency (rad/s) of the modulus margin and the gain crossover frequency
/// (rad/s), for the loop L = m·B_p·G / (A_p·F).
fn margins(d: &RstDesign, p: &Hammerstein, ts: f64) -> (f64, f64, f64, f64, f64, f64) {
    let a = p.arx.a_poly();
    let b = p.arx.b_poly_delayed();
    let m = 0.5 * (p.deadzone.m_l + p.deadzone.m_r);
    let n = 20000;
    let (mut mm, mut w_mm, mut gm, mut pm, mut dm, mut wc) =
        (f64::INFINITY, 0.0, f64::INFINITY, f64::INFINITY, f64::INFINITY, f64::NAN);
    let mut prev: Option<Complex<f64>> = None;
    for k in 1..=n {
        let w = std::f64::consts::PI / ts * k as f64 / n as f64;
        let z = Complex::from_polar(1.0, w * ts);
        let l = poly::eval_z(&b, z) * poly::eval_z(&d.g, z) * m / (poly::eval_z(&a, z) * poly::eval_z(&d.f, z));
        let s = (l + 1.0).norm();
        if s < mm {
            mm = s;
            w_mm = w;
        }
        if let Some(lp) = prev {
            // phase crossover: Im L changes sign with Re L < 0
            if lp.im.signum() != l.im.signum() && l.re < 0.0 {
                gm = gm.min(1.0 / l.norm());
            }
            if (lp.norm() - 1.0).signum() != (l.norm() - 1.0).signum() {
                let ph = l.arg().to_degrees();
                let margin = 180.0 + ph; // arg in (-180,180]
                let margin = if margin > 180.0 { margin - 360.0 } else { margin };
                if margin < pm {
                    wc = w;
                }
                pm = pm.min(margin);
                dm = dm.min(margin.to_radians().rem_euclid(2.0 * std::f64::consts::PI) / w);
            }
        }
        if k == n && l.re < 0.0 {
            gm = gm.min(1.0 / l.norm()); // L is real at the Nyquist frequency
        }
        prev = Some(l);
    }
    (mm, gm, pm, dm, w_mm, wc)
}

fn describe(name: &str, p: &Hammerstein, ts: f64) {
    let r = poly::roots(&p.arx.a_poly()).unwrap();
    let s: Vec<String> = r
        .iter()
        .map(|z| {
            let s = z.ln() / ts;
            format!("z {:.3}{:+.3}i (|s| {:.1} rad/s, ζ {:.2})", z.re, z.im, s.norm(), -s.re / s.norm())
        })
        .collect();
    let dz = p.deadzone;
    println!(
        "{name}: a {:.4?} b {:.3e} | dz bl {:.2} br {:.2} ml {:.2} mr {:.2} | poles {s:?}",
        p.arx.a, p.arx.b[0], dz.b_l, dz.b_r, dz.m_l, dz.m_r
    );
}

/// The RST law of src/control with two switches: `clipped` memory (anti-windup, as the crate
/// does) or the unclipped u_pp (windup), and the FFIDZ compensator from the crate.
struct Rst {
    d: RstDesign,
    model: Hammerstein,
    mode: Mode,
    clipped: bool,
    u_mem: Vec<f64>,
    y_mem: Vec<f64>,
}

impl Rst {
    fn step(&mut self, r: f64, y: f64) -> f64 {
        let d = &self.d;
        let mut u_pp = d.h * r - d.g[0] * y;
        for (gi, yi) in d.g[1..].iter().zip(&self.y_mem) {
            u_pp -= gi * yi;
        }
        for (fi, ui) in d.f[1..].iter().zip(&self.u_mem) {
            u_pp -= fi * ui;
        }
        let comp = epa::control::CompensatorParams::default();
        let br = compensator::branch(self.mode, &self.model.deadzone, &comp, u_pp, r - y);
        let raw = br.apply(u_pp);
        let u = raw.clamp(-5.0, 5.0);
        let rem = if self.clipped && u != raw { br.invert(u) } else { u_pp };
        // F of degree 0 keeps no command memory (an empty history).
        if !self.u_mem.is_empty() {
            self.u_mem.rotate_right(1);
            self.u_mem[0] = rem;
        }
        self.y_mem.rotate_right(1);
        self.y_mem[0] = y;
        u
    }
}

struct Stats {
    sat: usize,
    neg_sat: usize,
    rev: usize,
    travel_05: f64,
    rise: f64,
    settle: f64,
}

fn run(plant: &mut dyn Plant, ctrl: &mut dyn FnMut(f64, f64) -> f64, y0: f64, d: f64) -> Stats {
    let r = step_reference(0.01, y0, d, 0.5, 3.0);
    let (mut u, mut y) = (vec![], vec![]);
    for &rk in &r {
        let yk = plant.output();
        let uk = ctrl(rk, yk);
        u.push(uk);
        y.push(yk);
        plant.step(uk);
    }
    let mv = &u[50..150];
    let sat = mv.iter().filter(|v| v.abs() >= 4.999).count();
    let neg_sat = mv.iter().filter(|&&v| v <= -4.999).count();
    let rev = mv.windows(2).filter(|w| w[0].signum() != w[1].signum()).count();
    let t: Vec<f64> = (0..r.len()).map(|k| k as f64 * 0.01).collect();
    let m = epa::control::step_metrics(&t, &y, y0 + d, 0.5).unwrap();
    Stats { sat, neg_sat, rev, travel_05: (y[100] - y0) * 1e3, rise: m.rise_s, settle: m.settling_s }
}

fn show(what: &str, s: &Stats) {
    println!(
        "  {what:<44} sat {:>3} (−5 V {:>3}) reversals {:>3} travel@0.5s {:>6.1} mm rise {:.2} settle {:.2}",
        s.sat, s.neg_sat, s.rev, s.travel_05, s.rise, s.settle
    );
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let seed: u64 = args.get(1).map(|s| s.parse()).transpose()?.unwrap_or(1);
    let aux: f64 = args.get(2).map(|s| s.parse()).transpose()?.unwrap_or(0.0);
    // `base.<field>=v` changes the rig everywhere (identification, design and steps), `spec.<path>=v`
    // the controller spec; plain `<field>=v` only the rig of the step runs (below).
    let mut base = ExperimentConfig { seed, ..ExperimentConfig::default() };
    let (mut rig_json, mut spec_json) = (serde_json::to_value(&base.rig)?, serde_json::to_value(base.spec)?);
    let mut step_only = vec![];
    for kv in args.iter().skip(3) {
        let (k, v) = kv.split_once('=').ok_or_else(|| anyhow::anyhow!("{kv:?}: expected field=value"))?;
        let v: serde_json::Value = serde_json::from_str(v)?;
        if k == "ident.integrator" {
            base.ident.integrator = v.as_bool().ok_or_else(|| anyhow::anyhow!("{kv:?}: expected true or false"))?;
        } else if let Some(f) = k.strip_prefix("base.") {
            rig_json[f] = v;
        } else if let Some(path) = k.strip_prefix("spec.") {
            let slot = path.split('.').try_fold(&mut spec_json, |j, f| j.get_mut(f));
            *slot.ok_or_else(|| anyhow::anyhow!("{kv:?}: no such controller spec field"))? = v;
        } else {
            step_only.push((k, v));
        }
    }
    base.rig = serde_json::from_value(rig_json)?;
    base.spec = serde_json::from_value(spec_json)?;
    let ts = base.rig.ts;
    let mut models = vec![];
    for load in [3.1, 8.2, 23.5] {
        let cfg = ExperimentConfig { rig: RigConfig { load_kg: load, ..base.rig.clone() }, ..base.clone() };
        let rec = record_identification(&cfg)?;
        let id = identify(&rec, &base.ident)?;
        describe(&format!("{load} kg"), &id.model, ts);
        models.push((load, id.model));
    }
    let nominal = models[1].1.clone();
    let ctrl = Controller::new(&nominal, &base.spec, ts)?;
    let mut design = ctrl.design().clone();
    if aux != 0.0 {
        // Auxiliary (observer) pole at `aux` instead of the origin.
        let mut t = poly::from_roots(&base.spec.poles.dominant_poles(ts));
        let deg = nominal.arx.na() + nominal.arx.nb() + nominal.arx.nk - 1;
        for _ in 2..deg {
            t = poly::mul(&t, &[1.0, -aux]);
        }
        let sol = epa::control::diophantine::solve(&nominal.arx.a_poly(), &nominal.arx.b_poly_delayed(), &t)?;
        let b1 = poly::eval_at_one(&nominal.arx.b_poly_delayed());
        design = RstDesign { f: sol.f, g: sol.g, h: poly::eval_at_one(&t) / b1, t };
    }
    println!("design (aux {aux}): F {:.4?} G {:.2?} H {:.2} T {:.4?}", design.f, design.g, design.h, design.t);
    for (load, m) in &models {
        let (mm, gm, pm, dm, w, wc) = margins(&design, m, ts);
        let cl = poly::roots(&poly::add(
            &poly::mul(&m.arx.a_poly(), &design.f),
            &poly::mul(
                &m.arx.b_poly_delayed(),
                &design.g.iter().map(|g| g * 0.5 * (m.deadzone.m_l + m.deadzone.m_r)).collect::<Vec<_>>(),
            ),
        ))
        .unwrap();
        let maxr = cl.iter().map(|z| z.norm()).fold(0.0, f64::max);
        println!(
            "  vs {load} kg: modulus margin {mm:.3} at {w:.1} rad/s | gain margin {gm:.2} ({:.1} dB) | phase margin {pm:.1}° at {wc:.0} rad/s ({:.1} Hz) | delay margin {:.1} ms | max |CL pole| {maxr:.3}",
            20.0 * gm.log10(),
            wc / (2.0 * std::f64::consts::PI),
            dm * 1e3
        );
    }
    // Richer models of the same recordings: does a higher order see less margin?
    for (na, nb) in [(4, 2), (5, 3)] {
        let icfg = epa::ident::IdentConfig { na, nb, ..base.ident.clone() };
        for load in [3.1, 8.2, 23.5] {
            let cfg = ExperimentConfig { rig: RigConfig { load_kg: load, ..base.rig.clone() }, ..base.clone() };
            let id = identify(&record_identification(&cfg)?, &icfg)?;
            let (mm, gm, pm, dm, w, wc) = margins(&design, &id.model, ts);
            println!(
                "  vs ARX({na},{nb},1) at {load} kg (50-step fit {:.1} %): modulus margin {mm:.3} at {w:.0} rad/s | gain margin {gm:.2} | phase margin {pm:.1}° at {wc:.0} rad/s | delay margin {:.1} ms | max |CL pole| {}",
                id.fit.k_step_fit_pct, dm * 1e3, max_cl_pole(&design, &id.model)
            );
        }
    }
    let mut step_rig = serde_json::to_value(&base.rig)?;
    for (k, v) in step_only {
        step_rig[k] = v;
    }
    let step_rig: RigConfig = serde_json::from_value(step_rig)?;
    for load in [3.1, 8.2, 23.5] {
        println!("200 mm step at {load} kg (seed {seed}):");
        let rig_cfg = RigConfig { load_kg: load, ..step_rig.clone() };
        let mk_rig = || -> anyhow::Result<Rig> {
            let mut rig = Rig::new(&rig_cfg, &Effects::none(), seed.wrapping_add(1000))?;
            rig.set_position(base.y_start)?;
            Ok(rig)
        };
        for (mode, clipped) in [(Mode::Ffidz, true), (Mode::Pp, true), (Mode::Ffidz, false)] {
            let mut c = Rst {
                d: design.clone(),
                model: nominal.clone(),
                mode,
                clipped,
                u_mem: vec![0.0; design.f.len() - 1],
                y_mem: vec![base.y_start; design.g.len() - 1],
            };
            let mut rig = mk_rig()?;
            let s = run(&mut rig, &mut |r, y| c.step(r, y), base.y_start, 0.2);
            show(&format!("rig, {mode}, {}", if clipped { "clipped memory" } else { "unclipped memory (windup)" }), &s);
        }
        if aux == 0.0 {
            let mut c = ctrl.clone();
            let mut rig = mk_rig()?;
            let s = run(&mut rig, &mut |r, y| c.step(r, y), base.y_start, 0.2);
            show("rig, crate Controller (check)", &s);
        }
        for v in [0.05, 0.1, 0.2, 0.3] {
            // A ramp reference at v m/s (then held): is the oscillation there without saturation?
            let mut c = Rst {
                d: design.clone(),
                model: nominal.clone(),
                mode: Mode::Ffidz,
                clipped: true,
                u_mem: vec![0.0; design.f.len() - 1],
                y_mem: vec![base.y_start; design.g.len() - 1],
            };
            let mut rig = mk_rig()?;
            let (mut u, mut n_sat, mut rev) = (vec![], 0, 0);
            for k in 0..300 {
                let t = k as f64 * ts;
                let r = base.y_start + (v * (t - 0.5).max(0.0)).min(0.2);
                let y = rig.output();
                let uk = c.step(r, y);
                if t >= 0.6 && t < 0.5 + 0.2 / v {
                    if uk.abs() >= 4.999 {
                        n_sat += 1;
                    }
                    if let Some(&p) = u.last() {
                        if f64::signum(p) != uk.signum() {
                            rev += 1;
                        }
                    }
                    u.push(uk);
                }
                rig.step(uk);
            }
            let mean = u.iter().sum::<f64>() / u.len() as f64;
            let sd = (u.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / u.len() as f64).sqrt();
            println!("  rig, ramp {v} m/s: {} samples on the ramp, {n_sat} saturated, {rev} reversals, u mean {mean:.2} sd {sd:.2} V", u.len());
        }
        let m = &models.iter().find(|(l, _)| *l == load).unwrap().1;
        let mut c = Rst {
            d: design.clone(),
            model: nominal.clone(),
            mode: Mode::Ffidz,
            clipped: true,
            u_mem: vec![0.0; design.f.len() - 1],
            y_mem: vec![base.y_start; design.g.len() - 1],
        };
        let mut sim = HammersteinSim::new(m.clone(), ts, base.y_start);
        let s = run(&mut sim, &mut |r, y| c.step(r, y), base.y_start, 0.2);
        show(&format!("identified {load} kg model (no noise), FFIDZ"), &s);
    }
    Ok(())
}
