//! Why most effects stay hidden on the rig: how much each adds to the plain model's own 0.5 s-ahead
//! error on the proofs' step test, once that model's dead zone and gain are re-fitted to the step
//! test (the best the plain structure can do there), and how much the effect's own candidate then
//! cuts — on the recording that has the effect and on a clean one. Backs "Not yet on the rig" in
//! docs/diagnosis-on-the-rig.md. Exhaustive grids with the standard k-step predictor (`epa simulate --horizon 50`), not the
//! diagnosis' criterion: a measurement of the data, independent of the search.
//!
//! Then where the clean floor sits: its share by time since the last reference step, and what a
//! dead zone with curved slopes (fitted the same way) would take off it.
//!
//! `cargo run --release --example concealment -- [SEED] [proofs|rich] [STEP_MIN_MM,STEP_MAX_MM]`
//! (the pipeline of `tests/diagnose_support/rig.rs`, and the step test's step sizes).
#[path = "../tests/diagnose_support/rig.rs"]
#[allow(dead_code)]
mod pipe;

use epa::model::augmented::{AugmentedModel, Effect};
use epa::model::Hammerstein;
use epa::recording::Recording;
use epa::rig::Effects;
use rayon::prelude::*;

const K: usize = 50;
const SKIP: usize = 100;

fn rms_mm(m: &AugmentedModel, rec: &Recording) -> f64 {
    rms_mm_on(m, &rec.u, &rec.y)
}

/// The 0.5 s-ahead RMS (mm) of `m` predicting `y` from the command `u`, after `SKIP` samples.
fn rms_mm_on(m: &AugmentedModel, u: &[f64], y: &[f64]) -> f64 {
    let p = m.predict(u, y, K);
    let n = y.len() - SKIP;
    1e3 * (y[SKIP..].iter().zip(&p[SKIP..]).map(|(a, b)| (a - b).powi(2)).sum::<f64>() / n as f64).sqrt()
}

/// `base` with break points `b_l`, `b_r` and the ARX gain scaled by `g`.
fn variant(base: &Hammerstein, b_l: f64, b_r: f64, g: f64) -> Hammerstein {
    let mut m = base.clone();
    m.deadzone.b_l = b_l;
    m.deadzone.b_r = b_r;
    m.arx.b.iter_mut().for_each(|b| *b *= g);
    m
}

fn grid(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    (0..n).map(|i| lo + (hi - lo) * i as f64 / (n - 1) as f64).collect()
}

/// The plain model re-fitted to `rec` (break points ±0.3 V, gain 0.6–1.1) and its RMS.
fn refit(base: &Hammerstein, ts: f64, rec: &Recording) -> (Hammerstein, f64) {
    let dz = base.deadzone;
    let mut cands = vec![];
    for bl in grid(dz.b_l - 0.3, dz.b_l + 0.3, 5) {
        for br in grid(dz.b_r - 0.3, dz.b_r + 0.3, 5) {
            for g in grid(0.6, 1.1, 6) {
                cands.push(variant(base, bl, br, g));
            }
        }
    }
    cands
        .into_par_iter()
        .map(|h| {
            let r = rms_mm(&AugmentedModel { base: h.clone(), ts, effects: vec![] }, rec);
            (h, r)
        })
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap()
}

/// `u` pre-distorted so that the straight dead zone `b_l`/`b_r` acts as one with slopes that
/// flatten by `c` per volt beyond each break point (`c < 0`: steepen): `(u − b) / (1 + c·|u − b|)`.
fn curved(u: &[f64], b_l: f64, b_r: f64, c: f64) -> Vec<f64> {
    let bend = |d: f64| d / (1.0 + c * d.abs()).max(0.05);
    u.iter()
        .map(|&u| {
            if u > b_r {
                b_r + bend(u - b_r)
            } else if u < b_l {
                b_l + bend(u - b_l)
            } else {
                u
            }
        })
        .collect()
}

/// The plain model re-fitted with curved slopes (break points ±0.3 V, gain 0.6–1.6, curvature
/// −0.15…1.5 /V): RMS and curvature of the best.
fn curved_refit(base: &Hammerstein, ts: f64, rec: &Recording) -> (f64, f64) {
    let dz = base.deadzone;
    let mut cands = vec![];
    for bl in grid(dz.b_l - 0.3, dz.b_l + 0.3, 5) {
        for br in grid(dz.b_r - 0.3, dz.b_r + 0.3, 5) {
            for g in grid(0.6, 1.6, 11) {
                for c in grid(-0.15, 1.5, 12) {
                    cands.push((bl, br, g, c));
                }
            }
        }
    }
    cands
        .into_par_iter()
        .map(|(bl, br, g, c)| {
            let m = AugmentedModel { base: variant(base, bl, br, g), ts, effects: vec![] };
            (rms_mm_on(&m, &curved(&rec.u, bl, br, c), &rec.y), c)
        })
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .unwrap()
}

/// Shares of `m`'s squared 0.5 s-ahead error on `rec` by time since the last reference step, and
/// the mean error in the middle window, positive along the step (> 0: the rig runs ahead of the model).
fn shares_since_step(m: &Hammerstein, ts: f64, rec: &Recording, edges: &[f64; 2]) -> (Vec<f64>, f64) {
    let p = AugmentedModel { base: m.clone(), ts, effects: vec![] }.predict(&rec.u, &rec.y, K);
    let r = rec.r.as_ref().expect("the step test records its reference");
    let mut bins = vec![0.0; edges.len() + 1];
    let (mut last, mut dir) = (0, 0.0);
    let (mut ahead, mut n) = (0.0, 0);
    for k in SKIP..rec.y.len() {
        if (r[k] - r[k - 1]).abs() > 1e-9 {
            last = k;
            dir = (r[k] - r[k - 1]).signum();
        }
        let t = (k - last) as f64 * ts;
        let bin = edges.iter().take_while(|&&e| t >= e).count();
        bins[bin] += (rec.y[k] - p[k]).powi(2);
        if bin == 1 && dir != 0.0 {
            ahead += dir * (rec.y[k] - p[k]);
            n += 1;
        }
    }
    let total: f64 = bins.iter().sum();
    (bins.iter().map(|b| 100.0 * b / total).collect(), 1e3 * ahead / n.max(1) as f64)
}

/// The best RMS of `refitted` (RMS `without`) with one of `effects` added, the gain re-fitted
/// within ±15 %; never above `without` (no effect is always a choice).
fn with_candidate(refitted: &Hammerstein, without: f64, ts: f64, rec: &Recording, effects: &[Effect]) -> f64 {
    let dz = refitted.deadzone;
    effects
        .par_iter()
        .flat_map_iter(|e| grid(0.85, 1.15, 5).into_iter().map(move |g| (e.clone(), g)))
        .map(|(e, g)| rms_mm(&AugmentedModel { base: variant(refitted, dz.b_l, dz.b_r, g), ts, effects: vec![e] }, rec))
        .reduce(|| without, f64::min)
}

/// The candidate grid for the effect named `name`, in the augmented model's parameters.
fn candidates(name: &str, duration: f64) -> Vec<Effect> {
    match name {
        "coulomb_friction" => {
            let mut v = vec![];
            for k in grid(0.0, 0.4, 5) {
                for x in grid(0.0, 0.6, 3) {
                    for c in grid(0.0, 0.12, 4) {
                        v.push(Effect::CoulombFriction {
                            kinetic_v: k,
                            breakaway_v: k + x,
                            breakaway_charge_v_s: c,
                            stick_velocity_m_s: 0.003,
                        });
                    }
                }
            }
            v
        }
        "backlash" => grid(0.0005, 0.005, 10).into_iter().map(|p| Effect::Backlash { play_m: p }).collect(),
        "load_change" => {
            let mut v = vec![];
            for at in grid(0.1 * duration, 0.9 * duration, 9) {
                for mu in grid(1.0, 3.0, 9) {
                    v.push(Effect::LoadChange { at_s: at, mass_factor: mu });
                }
            }
            v
        }
        "supply_pressure_drift" => grid(-0.015, 0.005, 11)
            .into_iter()
            .map(|r| Effect::SupplyPressureDrift { pressure_rate_per_s: r })
            .collect(),
        "valve_saturation" => grid(2.0, 5.0, 13).into_iter().map(|u| Effect::ValveSaturation { u_sat_v: u }).collect(),
        "dead_time" => grid(0.0, 0.05, 11).into_iter().map(|d| Effect::DeadTime { delay_s: d }).collect(),
        _ => unreachable!("no grid for {name}"),
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let seed: u64 = args.first().map_or(1, |s| s.parse().expect("SEED: an integer"));
    let cfg = pipe::rig_config();
    let mut pipeline = match args.get(1).map(String::as_str) {
        None | Some("proofs") => pipe::Pipeline::proofs(&cfg),
        Some("rich") => pipe::Pipeline::rich(&cfg),
        Some(other) => panic!("pipeline: `proofs` or `rich`, not `{other}`"),
    };
    if let Some(sizes) = args.get(2) {
        let v: Vec<f64> =
            sizes.split(',').map(|x| x.parse::<f64>().expect("step sizes: MIN,MAX in mm") * 1e-3).collect();
        assert!(v.len() == 2 && 0.0 < v[0] && v[0] < v[1], "step sizes: MIN,MAX in mm with 0 < MIN < MAX");
        pipeline.step_range_m = (v[0], v[1]);
    }
    let record = |effects: &Effects| pipe::record_with(&cfg, effects, seed, &pipeline);
    let cases = [
        ("dead_time", "dead_time=0.03"),
        ("coulomb_friction", "coulomb_friction=40"),
        ("load_change", "load_change=18:10"),
        ("backlash", "backlash=0.003"),
        ("supply_pressure_drift", "supply_pressure_drift=-5000"),
        ("valve_saturation", "valve_saturation=3"),
    ];
    let clean = record(&Effects::none());
    let ts = clean.model.ts;
    let base = clean.model.hammerstein();
    let (clean_refit, clean_rms) = refit(&base, ts, &clean.steps);
    let given_clean = rms_mm(&AugmentedModel { base: base.clone(), ts, effects: vec![] }, &clean.steps);
    println!(
        "seed {seed}, seals-only rig, ARX na = {} nb = {}, {} s warm-up, steps of {:.0}–{:.0} mm; 0.5 s-ahead RMS (mm)",
        pipeline.ident.na,
        pipeline.ident.nb,
        pipeline.warmup_s,
        1e3 * pipeline.step_range_m.0,
        1e3 * pipeline.step_range_m.1
    );
    println!("clean: model as identified {given_clean:.2}, dead zone + gain re-fitted {clean_rms:.2}");
    let edges = [0.1, 0.8];
    let (sh, ahead) = shares_since_step(&clean_refit, ts, &clean.steps, &edges);
    println!(
        "where it sits: {:.0} % of its square in the first 0.1 s after a reference step, {:.0} % in 0.1–0.8 s \
         (mean error there {ahead:+.1} mm, positive along the step), {:.0} % later",
        sh[0], sh[1], sh[2]
    );
    let (curved_rms, c) = curved_refit(&base, ts, &clean.steps);
    println!("with curved slopes re-fitted the same way: {curved_rms:.2} (best curvature {c:+.2} /V)\n");
    println!(
        "{:<36} {:>9} {:>9} {:>7} {:>13} {:>13}",
        "effect on the rig", "as ident.", "re-fitted", "added", "cand. cut", "cut on clean"
    );
    for (name, spec) in cases {
        let mut effects = Effects::none();
        effects.parse_assignment(spec).expect("effect");
        let case = record(&effects);
        let given = rms_mm(&AugmentedModel { base: case.model.hammerstein(), ts, effects: vec![] }, &case.steps);
        let (refitted, r) = refit(&case.model.hammerstein(), ts, &case.steps);
        let duration = case.steps.y.len() as f64 * ts;
        let grid = candidates(name, duration);
        let with = with_candidate(&refitted, r, ts, &case.steps, &grid);
        let with_clean = with_candidate(&clean_refit, clean_rms, ts, &clean.steps, &grid);
        println!(
            "{spec:<36} {given:>9.2} {r:>9.2} {:>+7.2} {:>12.0} % {:>12.0} %",
            r - clean_rms,
            100.0 * (1.0 - with / r),
            100.0 * (1.0 - with_clean / clean_rms)
        );
    }
}
