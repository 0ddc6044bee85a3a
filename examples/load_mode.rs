//! What a load change looks like to the plain model, and which candidate form fits it. A heavier
//! load in a pneumatic cylinder hardly changes the velocity gain (the valve's flow sets the
//! velocity): it lowers and under-damps the air-spring mode. Mass × μ divides both continuous
//! coefficients of the ARX's non-integrator pole pair, `s² + c₁s + c₀`, by μ; the DC velocity gain
//! stays. This compares, by exhaustive grids on the proofs' step test with the standard 0.5 s-ahead
//! predictor, how much each form cuts the gain-re-fitted residual, on a recording with the load
//! change and on a clean one:
//! - the library's present `load_change` form (from `at`, the gain × a factor; its lag left at 0);
//! - the mode form (from `at`, mass × μ).
//!
//! Backs README's "Not yet on the rig" and the note on rebuilding the candidate. Prints the mode
//! form's best `at` and μ: the rig's truth for `load_change=18:10` is 18 s and (9.2 + 10)/9.2 = 2.09
//! (piston 1 kg + load 8.2 kg).
//!
//! `cargo run --release --example load_mode -- [SEED] [EFFECT]`
#[path = "../tests/diagnose_support/rig.rs"]
#[allow(dead_code)]
mod pipe;

use epa::model::Hammerstein;
use epa::recording::Recording;
use epa::rig::Effects;
use nalgebra::{Complex, DMatrix};
use rayon::prelude::*;

const K: usize = 50;
const SKIP: usize = 100;

fn grid(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    (0..n).map(|i| lo + (hi - lo) * i as f64 / (n - 1) as f64).collect()
}

/// An ARX in the library's convention: `y(t) = −Σ aᵢ y(t−i) + Σ bⱼ u_d(t−nk−j)`.
#[derive(Clone)]
struct Lin {
    a: Vec<f64>,
    b: Vec<f64>,
    nk: usize,
}

impl Lin {
    fn scaled(&self, g: f64) -> Lin {
        Lin { b: self.b.iter().map(|b| b * g).collect(), ..self.clone() }
    }
}

fn one() -> Complex<f64> {
    Complex::new(1.0, 0.0)
}

/// Monic polynomial (descending powers) with these roots; real part (roots come in pairs).
fn poly_from_roots(roots: &[Complex<f64>]) -> Vec<f64> {
    let mut p = vec![one()];
    for &z in roots {
        let mut q = vec![Complex::new(0.0, 0.0); p.len() + 1];
        for (i, &c) in p.iter().enumerate() {
            q[i] += c;
            q[i + 1] -= c * z;
        }
        p = q;
    }
    p.iter().map(|c| c.re).collect()
}

/// `m` with its moving mass × `mu`: the two poles besides the integrator (the one nearest 1)
/// mapped to continuous time, both coefficients of their polynomial divided by `mu`, mapped back;
/// B re-scaled so that the DC velocity gain `B(1) / Π(1 − zᵢ)` is unchanged.
fn heavier(m: &Lin, mu: f64, ts: f64) -> Lin {
    let na = m.a.len();
    let mut companion = DMatrix::<f64>::zeros(na, na);
    for j in 0..na {
        companion[(0, j)] = -m.a[j];
    }
    for i in 1..na {
        companion[(i, i - 1)] = 1.0;
    }
    let mut roots: Vec<Complex<f64>> = companion.complex_eigenvalues().iter().copied().collect();
    roots.sort_by(|x, y| (x - one()).norm().total_cmp(&(y - one()).norm()));
    let rest = roots[1..].to_vec();
    let mut moved = rest.clone();
    if rest.len() >= 2 {
        let (s1, s2) = (rest[0].ln() / ts, rest[1].ln() / ts);
        let c1 = -(s1 + s2) / mu;
        let c0 = s1 * s2 / mu;
        let d = (c1 * c1 - 4.0 * c0).sqrt();
        moved[0] = ((-c1 + d) / 2.0 * ts).exp();
        moved[1] = ((-c1 - d) / 2.0 * ts).exp();
    }
    let all: Vec<Complex<f64>> = std::iter::once(roots[0]).chain(moved.iter().copied()).collect();
    let a = poly_from_roots(&all)[1..].to_vec();
    let dc = |r: &[Complex<f64>]| r.iter().fold(one(), |acc, z| acc * (one() - z)).re;
    Lin { a, b: m.b.iter().map(|b| b * dc(&moved) / dc(&rest)).collect(), nk: m.nk }
}

/// K-step-ahead prediction of `y` (deviations) with `before` up to sample `at`, `after` from it.
fn predict(before: &Lin, after: &Lin, at: usize, ud: &[f64], y: &[f64]) -> Vec<f64> {
    let n = y.len();
    let na = before.a.len();
    let start = na.max(before.nk + before.b.len()) + K;
    let mut out = y.to_vec();
    let mut w = y.to_vec();
    for t in start..n {
        let origin = t + 1 - K;
        w[origin - na..origin].copy_from_slice(&y[origin - na..origin]);
        for s in origin..=t {
            let m = if s >= at { after } else { before };
            let mut v = 0.0;
            for (i, ai) in m.a.iter().enumerate() {
                v -= ai * w[s - 1 - i];
            }
            for (j, bj) in m.b.iter().enumerate() {
                v += bj * ud[s - m.nk - j];
            }
            w[s] = v;
        }
        out[t] = w[t];
    }
    out
}

fn rms_mm(y: &[f64], p: &[f64]) -> f64 {
    let n = y.len() - SKIP;
    1e3 * (y[SKIP..].iter().zip(&p[SKIP..]).map(|(a, b)| (a - b).powi(2)).sum::<f64>() / n as f64).sqrt()
}

struct Cuts {
    null_mm: f64,
    gain_form_pct: f64,
    mode_form_pct: f64,
    mode_at_s: f64,
    mode_mu: f64,
}

fn cuts(h: &Hammerstein, rec: &Recording, ts: f64) -> Cuts {
    let y: Vec<f64> = rec.y.iter().map(|v| v - rec.y[0]).collect();
    let ud: Vec<f64> = rec.u.iter().map(|&u| h.deadzone.apply(u)).collect();
    let base = Lin { a: h.arx.a.clone(), b: h.arx.b.clone(), nk: h.arx.nk };
    let n = y.len();
    let gains = grid(0.6, 1.2, 13);
    let null_mm = gains
        .par_iter()
        .map(|&g| rms_mm(&y, &predict(&base.scaled(g), &base.scaled(g), n, &ud, &y)))
        .reduce(|| f64::INFINITY, f64::min);
    let dur = n as f64 * ts;
    let ats = grid(0.1 * dur, 0.9 * dur, 17);
    let mut gain_grid = vec![];
    let mut mode_grid = vec![];
    for &at in &ats {
        for &g in &gains {
            gain_grid.extend(grid(0.7, 1.2, 6).into_iter().map(|f| (at, g, f)));
            mode_grid.extend(grid(1.0, 3.0, 9).into_iter().map(|mu| (at, g, mu)));
        }
    }
    let at_k = |at: f64| (at / ts).round() as usize;
    let gain_best = gain_grid
        .into_par_iter()
        .map(|(at, g, f)| rms_mm(&y, &predict(&base.scaled(g), &base.scaled(g * f), at_k(at), &ud, &y)))
        .reduce(|| f64::INFINITY, f64::min);
    let (mode_best, mode_at_s, mode_mu) = mode_grid
        .into_par_iter()
        .map(|(at, g, mu)| {
            let b = base.scaled(g);
            (rms_mm(&y, &predict(&b, &heavier(&b, mu, ts), at_k(at), &ud, &y)), at, mu)
        })
        .reduce(|| (f64::INFINITY, 0.0, 1.0), |a, b| if a.0 <= b.0 { a } else { b });
    Cuts {
        null_mm,
        gain_form_pct: 100.0 * (1.0 - gain_best / null_mm),
        mode_form_pct: 100.0 * (1.0 - mode_best / null_mm),
        mode_at_s,
        mode_mu,
    }
}

fn main() {
    let mut args = std::env::args().skip(1);
    let seed: u64 = args.next().map_or(1, |s| s.parse().expect("SEED: an integer"));
    let spec = args.next().unwrap_or_else(|| "load_change=18:10".into());
    let mut effects = Effects::none();
    if let Err(e) = effects.parse_assignment(&spec) {
        eprintln!("EFFECT: {e}");
        std::process::exit(2);
    }
    let cfg = pipe::rig_config();
    println!("seed {seed}, seals-only rig, 0.5 s-ahead RMS with the gain re-fitted, and what each form cuts off it");
    for (name, e) in [("clean", Effects::none()), (spec.as_str(), effects)] {
        let case = pipe::record(&cfg, &e, seed);
        let c = cuts(&case.model.hammerstein(), &case.steps, cfg.ts);
        println!(
            "{name:<20} {:>6.2} mm | gain form cuts {:>3.0} % | mode form cuts {:>3.0} % (at {:.1} s, mass × {:.2})",
            c.null_mm, c.gain_form_pct, c.mode_form_pct, c.mode_at_s, c.mode_mu
        );
    }
}
