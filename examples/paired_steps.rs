//! What an effect does to the rig's own step responses, before any model is involved: the proofs'
//! step test run twice with the same model, controller, references and noise, once on the healthy
//! rig and once with the effect on, and each step's rise times compared (time to 5 %, 50 % and
//! 90 % of the step, error 2 s later). Backs the physical reading in "Not yet on the rig"
//! (docs/diagnosis-on-the-rig.md): a heavier load starts later but overshoots sooner; friction
//! delays the start.
//!
//! `cargo run --release --example paired_steps -- [SEED] [EFFECT]`, e.g. `1 load_change=0:10`.
#[path = "../tests/diagnose_support/rig.rs"]
#[allow(dead_code)]
mod pipe;

use epa::rig::Effects;

/// Time (ms) after sample `k0` at which `y` first passes `frac` of the step `d`, within 2 s.
fn time_to(y: &[f64], k0: usize, d: f64, frac: f64, ts: f64) -> Option<f64> {
    let end = (k0 + (2.0 / ts) as usize).min(y.len());
    (k0..end).find(|&k| (y[k] - y[k0]) * d.signum() > frac * d.abs()).map(|k| (k - k0) as f64 * ts * 1e3)
}

fn ms(t: Option<f64>) -> String {
    t.map_or("  —".into(), |v| format!("{v:>4.0}"))
}

fn main() {
    let mut args = std::env::args().skip(1);
    let seed: u64 = args.next().map_or(1, |s| s.parse().expect("SEED: an integer"));
    let spec = args.next().unwrap_or_else(|| "load_change=0:10".into());
    let mut effects = Effects::none();
    if let Err(e) = effects.parse_assignment(&spec) {
        eprintln!("EFFECT: {e}");
        std::process::exit(2);
    }
    let cfg = pipe::rig_config();
    let ts = cfg.ts;
    let healthy = pipe::record(&cfg, &Effects::none(), seed).steps;
    let changed = pipe::record(&cfg, &effects, seed).steps;
    let r = healthy.r.as_ref().expect("the step test records its reference");
    println!("seed {seed}, seals-only rig, healthy vs {spec}: ms to 5 / 50 / 90 % of each step, error after 2 s (mm)");
    println!(
        "{:>10} {:>7} {:>19} {:>19} {:>15}",
        "step (mm)", "from", "healthy 5/50/90", "changed 5/50/90", "error h / c"
    );
    for k0 in (1..r.len()).filter(|&k| (r[k] - r[k - 1]).abs() > 1e-9) {
        let d = r[k0] - r[k0 - 1];
        let end = (k0 + (2.0 / ts) as usize - 1).min(r.len() - 1);
        let t = |y: &[f64]| [0.05, 0.5, 0.9].map(|f| ms(time_to(y, k0, d, f, ts))).join(" ");
        println!(
            "{:>+10.0} {:>7.3} {:>19} {:>19} {:>+7.1} {:>+7.1}",
            1e3 * d,
            r[k0 - 1],
            t(&healthy.y),
            t(&changed.y),
            1e3 * (r[end] - healthy.y[end]) * d.signum(),
            1e3 * (r[end] - changed.y[end]) * d.signum()
        );
    }
}
