//! Exploratory diagnosis runs on the virtual rig, through the proofs' pipeline: the plain model is
//! identified on the healthy rig, the closed-loop PP step test (or, with `--sine`, a sine-tracking
//! test) is recorded with the effects on, and `epa::diagnose` reads only the two. The options turn
//! the knobs docs/diagnosis-on-the-rig.md reports on (rig variant, ARX orders, step-test
//! controller, reference, warm-up, selection horizon). Not a test: it prints what the diagnosis
//! finds, so a claim about an exploratory run can be re-run.
//!
//! `cargo run --release --example diagnose_explore -- --effects "none;coulomb_friction=40" --na 5 --nb 5`
#[path = "../tests/diagnose_support/rig.rs"]
#[allow(dead_code)]
mod pipe;

use clap::{Parser, ValueEnum};
use epa::control::PoleSpec;
use epa::diagnose::{diagnose, Diagnosis, Options, Parameter};
use epa::ident::IdentConfig;
use epa::rig::{Effects, RigConfig};
use rayon::prelude::*;

#[derive(Clone, Copy, Debug, ValueEnum)]
enum RigKind {
    /// The proofs' rig: seals-only viscous friction (100 N·s/m).
    Seals,
    /// The default rig (350 N·s/m).
    Default,
    /// The proofs' rig without its own Coulomb friction, stiction and guide friction.
    NoDry,
}

#[derive(Parser, Debug)]
struct Args {
    /// Cases separated by `;`, effects within a case joined by `+` (`epa rig --effect` syntax);
    /// `none` is the clean rig.
    #[arg(long, default_value = "none")]
    effects: String,
    #[arg(long, value_delimiter = ',', default_value = "1,2,3")]
    seeds: Vec<u64>,
    #[arg(long, value_enum, default_value_t = RigKind::Seals)]
    rig: RigKind,
    /// ARX orders of the identification (the proofs use 3 and 3).
    #[arg(long, default_value_t = 3)]
    na: usize,
    #[arg(long, default_value_t = 3)]
    nb: usize,
    /// Identify with A(1) held at 0 (the identification's default) instead of the proofs' free fit.
    #[arg(long)]
    integrator: bool,
    /// Natural frequency of the step-test PP controller, rad/s (the proofs use 20).
    #[arg(long, default_value_t = 20.0)]
    wn: f64,
    /// The diagnosis' long (selection) horizon, s.
    #[arg(long, default_value_t = 0.5)]
    horizon: f64,
    /// Seconds of the reference (steps or sine) run as warm-up before the recorded 36 s; rig
    /// effects that act at a time (`load_change=T:…`, drifts) count from the warm-up's start.
    #[arg(long, default_value_t = 0.0)]
    warmup: f64,
    /// Step sizes of the step test, mm (the proofs use 30,120).
    #[arg(long, value_delimiter = ',', default_value = "30,120")]
    steps_mm: Vec<f64>,
    /// A sine reference instead of the steps: AMPLITUDE_MM,FREQUENCY_HZ about --centre-mm (slow
    /// reversals, which a play needs and a step test lacks; not what the proofs use).
    #[arg(long, value_delimiter = ',', conflicts_with = "steps_mm")]
    sine: Vec<f64>,
    /// With `--sine`: a square wave of that amplitude and frequency instead.
    #[arg(long, requires = "sine")]
    square: bool,
    /// With `--sine`: its centre in mm (default mid-stroke, 250).
    #[arg(long, requires = "sine", default_value_t = 250.0)]
    centre_mm: f64,
    /// Only these candidates (§7 names, comma-separated); all when empty.
    #[arg(long, value_delimiter = ',')]
    candidates: Vec<String>,
    /// Also print the rejected candidates and why.
    #[arg(long)]
    rejected: bool,
    /// Also print each finding's score and derived numbers (travel equivalents, gains).
    #[arg(long)]
    derived: bool,
    /// Also print the diagnosis' plain-language summary (what `epa diagnose` prints).
    #[arg(long)]
    summary: bool,
}

fn rig(kind: RigKind) -> RigConfig {
    match kind {
        RigKind::Seals => pipe::rig_config(),
        RigKind::Default => RigConfig::default(),
        RigKind::NoDry => {
            RigConfig { coulomb_n: 0.0, stiction_n: 0.0, guide_friction_coeff: 0.0, ..pipe::rig_config() }
        }
    }
}

fn params(p: &[Parameter]) -> String {
    p.iter().map(|q| format!("{} = {:.4} {}", q.name, q.value, q.unit)).collect::<Vec<_>>().join(", ")
}

fn report(case: &str, seed: u64, d: &Diagnosis, a: &Args) -> String {
    // [1] is the standard k-step predictor at the long horizon, on held-out data.
    let given = &d.fit_given[1];
    let mut s = format!(
        "{case} · seed {seed}: {:.1} s-ahead RMS {:.2} mm as given, {:.2} mm with the gain re-fitted (×{:.3})\n",
        given.horizon_s,
        1e3 * given.rms_m,
        1e3 * d.gain_refit.fit[1].rms_m,
        d.gain_refit.factor
    );
    if d.findings.is_empty() {
        s += "  no finding\n";
    }
    for f in &d.findings {
        s += &format!(
            "  FOUND {} ({}): fit {:.1} % → {:.1} %\n",
            f.effect,
            params(&f.parameters),
            f.fit_before[1].nrmse_fit_pct,
            f.fit_after[1].nrmse_fit_pct
        );
        if a.derived {
            s += &format!(
                "    ΔBIC {:.1}, residual RMS −{:.1} %; derived: {}\n",
                f.score.delta_bic,
                100.0 * f.score.rel_improvement,
                params(&f.derived)
            );
        }
    }
    if a.rejected {
        for r in &d.rejected {
            s += &format!("  rejected {} ({}): {}\n", r.effect, params(&r.parameters), r.reason);
        }
    }
    if a.summary {
        s += &format!("  summary: {}\n", d.summary.replace('\n', "\n  "));
    }
    s
}

fn main() {
    let a = Args::parse();
    let cfg = rig(a.rig);
    let mut pipeline = pipe::Pipeline::proofs(&cfg);
    pipeline.ident = IdentConfig { na: a.na, nb: a.nb, integrator: a.integrator, ..pipeline.ident };
    pipeline.step_controller.poles = PoleSpec { wn: a.wn, ..pipeline.step_controller.poles };
    pipeline.warmup_s = a.warmup;
    if a.steps_mm.len() != 2 || !(0.0 < a.steps_mm[0] && a.steps_mm[0] < a.steps_mm[1]) {
        eprintln!("--steps-mm: expected MIN,MAX with 0 < MIN < MAX (got {:?})", a.steps_mm);
        std::process::exit(2);
    }
    pipeline.step_range_m = (1e-3 * a.steps_mm[0], 1e-3 * a.steps_mm[1]);
    match a.sine[..] {
        [] => {}
        // Up to a tenth of the sampling rate: a sine the sampled reference still draws.
        [amp, hz]
            if amp > 0.0
                && a.centre_mm - amp > 0.0
                && a.centre_mm + amp < 1e3 * cfg.stroke_m
                && hz > 0.0
                && hz <= 0.1 / cfg.ts =>
        {
            pipeline.sine = Some((1e-3 * amp, hz));
            pipeline.square = a.square;
            pipeline.centre_m = 1e-3 * a.centre_mm;
        }
        _ => {
            eprintln!(
                "--sine: expected AMPLITUDE_MM,FREQUENCY_HZ with the sine inside the stroke (0 < --centre-mm ± \
                 AMPLITUDE_MM < {} mm) and 0 < FREQUENCY_HZ <= {} (got {:?} about {} mm)",
                1e3 * cfg.stroke_m,
                0.1 / cfg.ts,
                a.sine,
                a.centre_mm
            );
            std::process::exit(2);
        }
    }
    let mut jobs = vec![];
    for case in a.effects.split(';').map(str::trim) {
        let mut effects = Effects::none();
        if case != "none" {
            for spec in case.split('+') {
                if let Err(e) = effects.parse_assignment(spec.trim()) {
                    eprintln!("--effects: {e}");
                    std::process::exit(2);
                }
            }
        }
        jobs.extend(a.seeds.iter().map(|&seed| (case.to_string(), effects.clone(), seed)));
    }
    let test = match pipeline.sine {
        None => "step test".to_string(),
        Some((amp, hz)) => {
            format!("{} ±{:.0} mm at {hz} Hz", if pipeline.square { "square wave" } else { "sine" }, 1e3 * amp)
        }
    };
    println!(
        "rig {:?}, ARX na = {} nb = {}{}, {test} PP ζ = 1 ωn = {} rad/s after {} s of warm-up, horizon {} s",
        a.rig,
        a.na,
        a.nb,
        if a.integrator { " with A(1) = 0" } else { "" },
        a.wn,
        a.warmup,
        a.horizon
    );
    let rows: Vec<String> = jobs
        .par_iter()
        .map(|(case, effects, seed)| {
            let c = pipe::record_with(&cfg, effects, *seed, &pipeline);
            let opts = Options {
                seed: *seed,
                long_horizon_s: a.horizon,
                candidates: a.candidates.clone(),
                ..Options::default()
            };
            match diagnose(&c.model, &c.steps, &opts, &|_| {}) {
                Ok(o) => report(case, *seed, &o.diagnosis, &a),
                Err(e) => format!("{case} · seed {seed}: diagnosis failed: {e}\n"),
            }
        })
        .collect();
    for r in rows {
        print!("{r}");
    }
}
