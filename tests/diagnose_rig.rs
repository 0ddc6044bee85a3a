//! Proof on the physics rig, as a user meets it (see `diagnose_support::rig`): the model was
//! identified on the healthy rig, the rig then changed, and a closed-loop step test of both signs
//! is diagnosed (a sine-tracking test or an identification recording in the tests that say so).
//! Diagnosis sees only the model file and the recording.
//!
//! What is asserted, over seeds 1–3 (1–5 for the clean rig and for the two effects that a seed in
//! three leaves silent): a clean rig gives no finding; with a concealed effect every finding,
//! whenever there is one, names that effect (never another), the top one's parameter lies within
//! the stated tolerance of the rig's truth, and the held-out 0.5 s-ahead fit improves; and the
//! effect is named on at least 3 seeds (4 where a test says so; the rest stay silent). One test
//! has two effects at once (dead time + direction asymmetry). Valve saturation is proven with the
//! richer model (`pipe::Pipeline::rich`, fifth-order ARX and a step-test warm-up), whose clean
//! rig and dead-time proof are checked as well, and so are Coulomb friction, a load change (a
//! heavier moving mass), a supply-pressure drift and extra dead volume (air compressibility); the
//! last three are told apart less well than the rest, so their tests allow what they are taken for
//! (stated at each test). One more test measures what the diagnosis sees of a play in the sensor's
//! coupling, the dead band it widens; that is not the backlash proof, which is still missing. And
//! one checks that a sine-tracking test names none of the dynamics one frequency cannot tell apart,
//! one that the healthy rig's identification recordings give no finding. Three run on models with
//! A(1) held at 0 (the identification's default): the selection's backward step, the friction
//! charge a healthy rig can show there (traced to the rig's dry friction), and how that charge
//! shrinks toward the stroke's ends on the healthy rig while a play's does not.
//! Effects not listed here are proven on synthetic data only (tests/diagnose_synthetic.rs): on the
//! rig the plain model's own 0.5 s-ahead error (about 8 mm RMS on a clean step test) hides them at
//! modest magnitudes.

mod diagnose_support;

use diagnose_support::rig as pipe;
use epa::rig::{Effects, RigConfig};
use rayon::prelude::*;

const SEEDS: [u64; 3] = [1, 2, 3];
/// Five seeds where one in three may stay silent, so that "named on 3 seeds" can be shown.
const SEEDS_5: [u64; 5] = [1, 2, 3, 4, 5];

/// The effect `spec` (CLI form, `name=value`) diagnosed on every seed, on the proofs' rig.
fn diagnose_each_seed(seeds: &[u64], spec: Option<&str>) -> Vec<(u64, epa::diagnose::Diagnosis)> {
    diagnose_each_seed_on(&pipe::rig_config(), seeds, spec)
}

fn diagnose_each_seed_on(cfg: &RigConfig, seeds: &[u64], spec: Option<&str>) -> Vec<(u64, epa::diagnose::Diagnosis)> {
    diagnose_each_seed_with(cfg, &pipe::Pipeline::proofs(cfg), seeds, spec)
}

fn diagnose_each_seed_with(
    cfg: &RigConfig,
    pipeline: &pipe::Pipeline,
    seeds: &[u64],
    spec: Option<&str>,
) -> Vec<(u64, epa::diagnose::Diagnosis)> {
    let mut effects = Effects::none();
    if let Some(s) = spec {
        effects.parse_assignment(s).unwrap();
    }
    seeds
        .par_iter()
        .map(|&seed| (seed, pipe::run(&pipe::record_with(cfg, &effects, seed, pipeline), seed).diagnosis))
        .collect()
}

/// A finding's parameter or derived number `name` (NaN when it has none).
fn number(f: &epa::diagnose::Finding, name: &str) -> f64 {
    f.parameters.iter().chain(&f.derived).find(|p| p.name == name).map_or(f64::NAN, |p| p.value)
}

/// The friction candidate's fitted breakaway charge (V·s), whether it was named or rejected.
fn friction_charge(d: &epa::diagnose::Diagnosis) -> f64 {
    let found = d.findings.iter().find(|f| f.effect == "coulomb_friction").map(|f| &f.parameters);
    let tried = d.rejected.iter().find(|r| r.effect == "coulomb_friction").map(|r| &r.parameters);
    let params = found.or(tried).expect("friction tried");
    params.iter().find(|p| p.name == "breakaway_charge_v_s").map_or(f64::NAN, |p| p.value)
}

/// `name` of the top finding when that is Coulomb friction (NaN otherwise).
fn top_friction(d: &epa::diagnose::Diagnosis, name: &str) -> f64 {
    d.findings.first().filter(|f| f.effect == "coulomb_friction").map_or(f64::NAN, |f| number(f, name))
}

/// Checks the claim above for one effect: right name or silence, parameter `param` in `truth`,
/// held-out fit improved, named on at least `min_named` of `seeds`; on the proofs' rig.
fn named_or_silent(
    seeds: &[u64],
    spec: &str,
    effect: &str,
    param: &str,
    truth: std::ops::RangeInclusive<f64>,
    min_named: usize,
) {
    named_or_silent_on(&pipe::rig_config(), seeds, spec, effect, param, truth, min_named)
}

fn named_or_silent_on(
    cfg: &RigConfig,
    seeds: &[u64],
    spec: &str,
    effect: &str,
    param: &str,
    truth: std::ops::RangeInclusive<f64>,
    min_named: usize,
) {
    named_or_silent_with(cfg, &pipe::Pipeline::proofs(cfg), seeds, spec, effect, param, truth, min_named)
}

#[allow(clippy::too_many_arguments)]
fn named_or_silent_with(
    cfg: &RigConfig,
    pipeline: &pipe::Pipeline,
    seeds: &[u64],
    spec: &str,
    effect: &str,
    param: &str,
    truth: std::ops::RangeInclusive<f64>,
    min_named: usize,
) {
    let mut named = 0;
    for (seed, d) in diagnose_each_seed_with(cfg, pipeline, seeds, Some(spec)) {
        let Some(top) = d.findings.first() else {
            eprintln!("{spec} seed {seed}: no finding");
            continue;
        };
        let value = number(top, param);
        let (before, after) = (top.fit_before[1].rms_m, top.fit_after[1].rms_m);
        eprintln!(
            "{spec} seed {seed}: top {} {param} = {value:.4} (truth {truth:?}); 0.5 s RMS {before:.4} → {after:.4} m",
            top.effect
        );
        let names: Vec<&str> = d.findings.iter().map(|f| f.effect.as_str()).collect();
        assert!(names.iter().all(|n| *n == effect), "{spec} seed {seed}: findings {names:?}, expected only {effect}");
        assert!(truth.contains(&value), "{spec} seed {seed}: {param} = {value}, truth {truth:?}");
        assert!(after < before, "{spec} seed {seed}: held-out fit did not improve ({before} → {after})");
        named += 1;
    }
    assert!(named >= min_named, "{spec}: named on {named} of {} seeds, expected at least {min_named}", seeds.len());
}

#[test]
fn clean_rig_gives_no_finding() {
    for (seed, d) in diagnose_each_seed(&SEEDS_5, None) {
        let f: Vec<String> = d.findings.iter().map(|f| format!("{} {:?}", f.effect, f.score)).collect();
        assert!(f.is_empty(), "seed {seed}: invented {f:?}");
    }
}

/// The recording a model was identified from, and another one like it from another excitation
/// seed, hold nothing the model lacks: the rig did not change. Both pipelines' models, seeds 1–3.
#[test]
fn identification_recordings_of_the_healthy_rig_give_no_finding() {
    let cfg = pipe::rig_config();
    let jobs: Vec<(bool, u64, u64)> = [false, true]
        .into_iter()
        .flat_map(|rich| SEEDS.iter().flat_map(move |&s| [(rich, s, s), (rich, s, s + 500)]))
        .collect();
    let none = Effects::none();
    let found: Vec<String> = jobs
        .par_iter()
        .filter_map(|&(rich, seed, rec_seed)| {
            let pipeline = if rich { pipe::Pipeline::rich(&cfg) } else { pipe::Pipeline::proofs(&cfg) };
            let model = pipe::identify_rig(&cfg, &none, seed, &pipeline.ident);
            let case = pipe::Case { model, steps: pipe::ident_recording(&cfg, &none, rec_seed) };
            let d = pipe::run(&case, seed).diagnosis;
            let names: Vec<&str> = d.findings.iter().map(|f| f.effect.as_str()).collect();
            (!names.is_empty()).then(|| format!("rich {rich}, model seed {seed}, recording seed {rec_seed}: {names:?}"))
        })
        .collect();
    assert!(found.is_empty(), "findings on identification recordings of the healthy rig: {found:?}");
}

/// The default rig (carriage friction, 350 N·s/m), where the dead-time and end-stop proofs are
/// re-established (see `pipe::rig_config`): a healthy default rig must give no finding.
#[test]
fn clean_default_rig_gives_no_finding() {
    for (seed, d) in diagnose_each_seed_on(&RigConfig::default(), &SEEDS, None) {
        let f: Vec<String> = d.findings.iter().map(|f| format!("{} {:?}", f.effect, f.score)).collect();
        assert!(f.is_empty(), "default rig, seed {seed}: invented {f:?}");
    }
}

/// The dead-time proof on the default rig (carriage friction, 350 N·s/m). The estimate is low by
/// 4–10 ms (20.0–25.9 ms on 4 of seeds 1–5, seed 2 silent), as if the identified model were that
/// much slower than the rig's step-test response. Asserted: named on at least 3 of 5, never above
/// 35 ms (+5 ms). The range's lower end, 20 ms, checks nothing: it is the candidate's two-sample
/// floor, below which it names no dead time at all. Before a
/// fractional dead time mixed the dead zone's outputs rather than the commands (it averaged the
/// loop's chatter away and so passed for a low-pass as well) it named 23.4–25.0 ms on 5 of 5.
/// Before the air-spring plausibility rule (a softer spring must resonate below the model's own
/// mode) seeds 1, 4 and 5 named a 36–43 rad/s series resonance here instead.
#[test]
fn default_rig_dead_time_is_named_and_measured() {
    named_or_silent_on(&RigConfig::default(), &SEEDS_5, "dead_time=0.03", "dead_time", "delay_s", 0.020..=0.035, 3);
}

#[test]
fn rig_dead_time_is_named_and_measured() {
    // 30 ms of extra transport delay (a fieldbus hop): ±5 ms, the model's nk already holds 10 ms.
    // Fitted 29.2 / 25.7 / 25.2 ms: seed 3 lies 0.2 ms inside the edge.
    named_or_silent(&SEEDS, "dead_time=0.03", "dead_time", "delay_s", 0.025..=0.035, 3);
}

#[test]
fn rig_direction_asymmetry_is_named_and_measured() {
    // The extension paths' conductance at 0.8: extension speed × 0.8, so asymmetry
    // (0.8 − 1)/(0.8 + 1) = −0.111 with the gain re-fitted; ±0.04.
    named_or_silent(&SEEDS_5, "direction_asymmetry=0.8", "direction_asymmetry", "asymmetry", -0.151..=-0.071, 3);
}

#[test]
fn rig_end_stop_is_named_with_its_position() {
    // An elastic buffer (1e5 N/m) at 0.33 m: the piston presses up to ~10 mm into it at full force.
    named_or_silent(&SEEDS_5, "end_stop=0.33", "end_stop", "y_max_m", 0.328..=0.345, 3);
}

/// The end-stop proof on the default rig: the same buffer at 0.33 m is named on 5 of 5 seeds at
/// 0.336–0.342 m; asserted on at least 4 of 5, same tolerance.
#[test]
fn default_rig_end_stop_is_named_with_its_position() {
    named_or_silent_on(&RigConfig::default(), &SEEDS_5, "end_stop=0.33", "end_stop", "y_max_m", 0.328..=0.345, 4);
}

/// The richer pipeline (`pipe::Pipeline::rich`: fifth-order ARX, 9 s of warm-up steps) must stay
/// silent on a healthy rig too: seeds 1–5 here. Of seeds 6–12, 6 and 12 name a small friction charge,
/// the rig's own seal friction, which the plain model lacks (docs/diagnosis-on-the-rig.md).
#[test]
fn rich_model_clean_rig_gives_no_finding() {
    let cfg = pipe::rig_config();
    for (seed, d) in diagnose_each_seed_with(&cfg, &pipe::Pipeline::rich(&cfg), &SEEDS_5, None) {
        let f: Vec<String> = d.findings.iter().map(|f| format!("{} {:?}", f.effect, f.score)).collect();
        assert!(f.is_empty(), "richer model, seed {seed}: invented {f:?}");
    }
}

/// The valve's driver clips at ±3 V instead of ±5 V (a worn driver, a wrong supply to the
/// amplifier). With the proofs' third-order model it is not found (docs/diagnosis-on-the-rig.md, "Not yet on the rig");
/// with the richer one it is named on 5 of 5 seeds at 2.70–3.21 V (7 of 8 on seeds 1–8, the
/// eighth silent). Tolerance ±0.4 V; at least 4 of 5.
#[test]
fn rich_model_valve_saturation_is_named_and_measured() {
    let cfg = pipe::rig_config();
    named_or_silent_with(
        &cfg,
        &pipe::Pipeline::rich(&cfg),
        &SEEDS_5,
        "valve_saturation=3",
        "valve_saturation",
        "u_sat_v",
        2.6..=3.4,
        4,
    );
}

/// The richer pipeline keeps the dead-time proof, and measures it with less of the third-order
/// model's low lean: 30 ms is named on 8 of 8 seeds at 23.3–29.1 ms (27.4–29.1 on seeds 1–5).
/// ±5 ms; at least 4 of 5.
#[test]
fn rich_model_dead_time_is_named_and_measured() {
    let cfg = pipe::rig_config();
    named_or_silent_with(
        &cfg,
        &pipe::Pipeline::rich(&cfg),
        &SEEDS_5,
        "dead_time=0.03",
        "dead_time",
        "delay_s",
        0.025..=0.035,
        4,
    );
}

/// A heavier load from 18 s into the step test on: +20 kg on the 9.2 kg moving mass (piston 1 kg +
/// load 8.2 kg), so the truth is at_s = 18 s and mass × (9.2 + 20)/9.2 = 3.17 — a change within the
/// paper's 3.1–23.5 kg loads. The rig's effect counts from the warm-up's start (9 s earlier). The
/// change only shows when the piston moves, so `at_s` is asserted within 1.5 step holds (±3.2 s), the
/// mass factor ±0.35. A heavier mass and a falling supply both slow the air spring: on seeds 3 and 4
/// of 1–6 the supply-drift candidate explains the slower moves a little better and is named first
/// (on seed 4 with the load change after it), so the load change is asserted top on 4 of 6 and any
/// other finding must be one of the two. Without the drift candidate it was named on 8 of 8 seeds
/// at 17.3–20.0 s and × 2.96–3.47. +10 kg is fitted at the right time and size (17.4–20.8 s,
/// × 2.22–2.41 on seeds 1–4) but stays below the acceptance thresholds; +15 kg is named on 1 of 4
/// (docs/diagnosis-on-the-rig.md, the richer model).
#[test]
fn rich_model_load_change_is_named_located_and_measured() {
    let cfg = pipe::rig_config();
    let truth_mu = (9.2 + 20.0) / 9.2;
    let mut named = 0;
    for (seed, d) in
        diagnose_each_seed_with(&cfg, &pipe::Pipeline::rich(&cfg), &[1, 2, 3, 4, 5, 6], Some("load_change=27:20"))
    {
        let names: Vec<&str> = d.findings.iter().map(|f| f.effect.as_str()).collect();
        assert!(
            names.iter().all(|n| *n == "load_change" || *n == "supply_pressure_drift"),
            "seed {seed}: findings {names:?}, expected only load_change (or the supply drift it resembles)"
        );
        let Some(top) = d.findings.first().filter(|f| f.effect == "load_change") else {
            eprintln!("load_change seed {seed}: findings {names:?}");
            continue;
        };
        let value = |name: &str| number(top, name);
        let (at, mu) = (value("at_s"), value("mass_factor"));
        let (before, after) = (top.fit_before[1].rms_m, top.fit_after[1].rms_m);
        eprintln!(
            "load_change seed {seed}: top {} at {at:.2} s, mass × {mu:.2}; 0.5 s RMS {before:.4} → {after:.4} m",
            top.effect
        );
        assert!((at - 18.0).abs() <= 3.2, "seed {seed}: at_s = {at}, truth 18 s ± 3.2 s");
        assert!((mu - truth_mu).abs() <= 0.35, "seed {seed}: mass_factor = {mu}, truth {truth_mu:.2} ± 0.35");
        assert!(after < before, "seed {seed}: held-out fit did not improve ({before} → {after})");
        named += 1;
    }
    assert!(named >= 4, "load_change: named first on {named} of 6 seeds, expected at least 4");
}

/// The selection's backward step, on a case where it matters: the load change of the test above,
/// seed 6, on a model identified with A(1) = 0 (the identification's default). A dead time, which
/// mimics part of the slower moves, is accepted first; once the load change is found beside it,
/// the joint re-fit shrinks the delay to nothing (0.0000 s, and before the backward step it was
/// still reported, with the ΔBIC of 44 it had had alone). It must be taken out, say so in its
/// rejection, and leave the load change the only finding. A one-seed pin of the case that showed
/// the need; the free-fit proofs above never take the step.
#[test]
fn a_finding_the_later_ones_explain_is_taken_out() {
    let cfg = pipe::rig_config();
    let mut pipeline = pipe::Pipeline::rich(&cfg);
    pipeline.ident.integrator = true;
    let (_, d) = diagnose_each_seed_with(&cfg, &pipeline, &[6], Some("load_change=27:20")).pop().expect("seed 6");
    let names: Vec<&str> = d.findings.iter().map(|f| f.effect.as_str()).collect();
    assert_eq!(names, ["load_change"], "findings");
    let dead_time = d.rejected.iter().find(|r| r.effect == "dead_time").expect("dead_time among the rejected");
    assert!(
        dead_time.reason.starts_with("accepted, then explained by load_change"),
        "dead_time rejected for: {}",
        dead_time.reason
    );
    let delay = dead_time.parameters.iter().find(|p| p.name == "delay_s").map_or(f64::NAN, |p| p.value);
    assert!(delay < 0.001, "the dead time taken out was fitted at {delay} s beside the load change");
    assert!(dead_time.score.delta_bic < 10.0, "dead_time put back is still worth ΔBIC {}", dead_time.score.delta_bic);
    // The chain after the drop: the one finding is judged against the model as given and gives
    // the final model.
    let top = &d.findings[0];
    assert_eq!(top.fit_before[1].rms_m, d.fit_given[1].rms_m, "rank 1 compared with the model as given");
    assert_eq!(top.fit_after[1].rms_m, d.fit_final[1].rms_m, "the only finding makes the final model");
    assert!((number(top, "at_s") - 18.0).abs() <= 3.2 && top.fit_after[1].rms_m < top.fit_before[1].rms_m);
}

/// What a healthy rig's friction charge is. On models identified with A(1) = 0 the richer pipeline
/// names a small friction charge on seeds 6 and 10 of the healthy rig's 1–10 (0.019 and 0.015 V·s,
/// 3.5 and 2.7 mm of travel at the model's velocity gain; the candidate has no kinetic level, and
/// its breakaway level is fitted at 0). That follows the rig's dry friction (20 N Coulomb, 26 N
/// stiction, the guides' 2 %), which the plain model lacks: on a flow-controlled cylinder a
/// reversal must first swing the chamber pressures by twice the friction force, and from the
/// command that lag looks like a charge. Checked on both seeds, the model identified on each rig:
/// without the rig's dry friction the candidate fits no charge (0.0000 V·s; under 0.002 asserted)
/// and nothing is named; with 20 N more Coulomb friction (about twice the kinetic friction) the
/// charge is 2.1–2.3 times the healthy one (1.5–3 asserted); and on the healthy rig the friction
/// charge, when named, is the only finding.
#[test]
fn a_healthy_rigs_friction_charge_follows_its_dry_friction() {
    let seals = pipe::rig_config();
    let dry_free = RigConfig { coulomb_n: 0.0, stiction_n: 0.0, guide_friction_coeff: 0.0, ..seals.clone() };
    let mut pipeline = pipe::Pipeline::rich(&seals);
    pipeline.ident.integrator = true;
    let seeds = [6, 10];
    let charge = friction_charge;
    let healthy = diagnose_each_seed_with(&seals, &pipeline, &seeds, None);
    let more = diagnose_each_seed_with(&seals, &pipeline, &seeds, Some("coulomb_friction=20"));
    let none = diagnose_each_seed_with(&dry_free, &pipeline, &seeds, None);
    for ((&seed, (_, h)), ((_, m), (_, z))) in seeds.iter().zip(&healthy).zip(more.iter().zip(&none)) {
        let (ch, cm, cz) = (charge(h), charge(m), charge(z));
        let names: Vec<&str> = h.findings.iter().map(|f| f.effect.as_str()).collect();
        eprintln!(
            "seed {seed}: charge {cz:.4} V·s without dry friction, {ch:.4} healthy {names:?}, {cm:.4} with +20 N"
        );
        assert!(names.iter().all(|n| *n == "coulomb_friction"), "seed {seed}, healthy: findings {names:?}");
        let f: Vec<String> = z.findings.iter().map(|f| format!("{} {:?}", f.effect, f.score)).collect();
        assert!(f.is_empty(), "seed {seed}, without dry friction: {f:?}");
        assert!(cz < 0.002, "seed {seed}, without dry friction: the candidate still fits a charge of {cz} V·s");
        assert!(ch > 0.005, "seed {seed}, healthy: charge {ch} V·s");
        assert!((1.5..=3.0).contains(&(cm / ch)), "seed {seed}: +20 N takes the charge from {ch} to {cm} V·s");
    }
}

/// The physics the supply-drift candidate rests on, checked on the rig itself: identified at a
/// constant 400 kPa instead of 600 kPa (the richer pipeline's ARX, healthy rig, same excitation),
/// the ARX's air spring sits lower by √(400/600) — its stiffness follows the supply pressure — while
/// the steady velocity at 2.5 V barely changes (flow-controlled: under 10 %).
#[test]
fn supply_pressure_sets_the_identified_air_spring() {
    use epa::model::mode::spring_frequency;
    let identified_at = |supply_pa: f64| {
        let cfg = RigConfig { supply_pa, ..pipe::rig_config() };
        pipe::identify_rig(&cfg, &Effects::none(), 1, &pipe::Pipeline::rich(&cfg).ident)
    };
    let (high, low) = (identified_at(6.0e5), identified_at(4.0e5));
    let w = |m: &epa::model::ModelFile| spring_frequency(&m.hammerstein().arx, m.ts).expect("an air spring");
    let ratio = w(&low) / w(&high);
    let expected = (4.0f64 / 6.0).sqrt();
    eprintln!("air spring {:.1} → {:.1} rad/s, ratio {ratio:.3} (√(400/600) = {expected:.3})", w(&high), w(&low));
    assert!((ratio - expected).abs() < 0.03 * expected, "spring ratio {ratio:.3}, expected {expected:.3} ± 3 %");
    let velocity = |m: &epa::model::ModelFile| {
        let y = epa::model::augmented::AugmentedModel::new(m.hammerstein(), m.ts, vec![])
            .unwrap()
            .simulate(&[2.5; 100], 0.0);
        (y[99] - y[69]) / (30.0 * m.ts)
    };
    let v = velocity(&low) / velocity(&high);
    assert!((0.9..=1.0).contains(&v), "steady velocity ratio {v:.3}, expected within 10 % below 1");
}

/// The supply sags by 7 kPa/s from 600 kPa (a compressor that cannot keep up): from 537 kPa at the
/// recorded step test's start (after the 9 s warm-up) to 285 kPa at its end. The truth in the
/// candidate's terms is the rate relative to the supply at the start, −7000/537 000 = −1.30 %/s;
/// asserted ±15 % (the candidate takes the start as the model's own supply, the model was
/// identified at 600 kPa). Given the start supply, the diagnosis reports it in Pa/s too (asserted
/// against −7000 ± 15 %). Named on 3 of seeds 1–6 at −1.32…−1.39 %/s (−7070…−7460 Pa/s). The
/// other three are read as a valve saturation (twice: the sagging supply starves the large
/// commands) or a 22 ms dead time (seed 6), which this test does not forbid: a weaker claim than
/// the other rig proofs'. Seed 6 read a softer air spring throughout before a fractional dead time
/// mixed the dead zone's outputs (537 kPa at the start is already softer than the model's spring).
/// At −5 kPa/s it is named on 1 of 6 (docs/diagnosis-on-the-rig.md).
#[test]
fn rich_model_supply_pressure_drift_is_named_and_measured_on_half_the_seeds() {
    let cfg = pipe::rig_config();
    let rate_pa_s = -7000.0;
    let start_pa = cfg.supply_pa + rate_pa_s * pipe::RICH_WARMUP_S;
    let truth = rate_pa_s / start_pa;
    let mut effects = Effects::none();
    effects.parse_assignment(&format!("supply_pressure_drift={rate_pa_s}")).unwrap();
    let pipeline = pipe::Pipeline::rich(&cfg);
    // The user gives the supply read at the recording's start: the drift is also reported in Pa/s.
    let opts = |seed| epa::diagnose::Options { seed, supply_pressure_pa: Some(start_pa), ..Default::default() };
    let runs: Vec<(u64, epa::diagnose::Diagnosis)> = [1, 2, 3, 4, 5, 6]
        .par_iter()
        .map(|&seed| {
            let case = pipe::record_with(&cfg, &effects, seed, &pipeline);
            (seed, epa::diagnose::diagnose(&case.model, &case.steps, &opts(seed), &|_| {}).unwrap().diagnosis)
        })
        .collect();
    let mut named = 0;
    for (seed, d) in runs {
        let Some(top) = d.findings.first() else {
            eprintln!("supply drift seed {seed}: no finding");
            continue;
        };
        if top.effect != "supply_pressure_drift" {
            eprintln!("supply drift seed {seed}: read as {}", top.effect);
            continue;
        }
        let rate = number(top, "pressure_rate_per_s");
        let pa_s = number(top, "supply_pressure_rate_pa_s");
        let (before, after) = (top.fit_before[1].rms_m, top.fit_after[1].rms_m);
        eprintln!("supply drift seed {seed}: {rate:.5} /s = {pa_s:.0} Pa/s (truth {truth:.5}, {rate_pa_s}); 0.5 s RMS {before:.4} → {after:.4} m");
        assert!((rate - truth).abs() <= 0.15 * truth.abs(), "seed {seed}: rate {rate:.5} /s, truth {truth:.5} ± 15 %");
        assert!(
            (pa_s - rate_pa_s).abs() <= 0.15 * rate_pa_s.abs(),
            "seed {seed}: {pa_s:.0} Pa/s, truth {rate_pa_s} ± 15 %"
        );
        assert!(after < before, "seed {seed}: held-out fit did not improve ({before} → {after})");
        named += 1;
    }
    assert!(named >= 3, "supply drift: named on {named} of 6 seeds, expected at least 3");
}

/// 0.3 L more dead volume on each chamber (longer or wider tubing; a chamber holds about 0.31 L at
/// mid-stroke): a softer air spring. The truth is the spring the rig shows when identified with
/// that volume (same seed, the richer pipeline on the healthy excitation): about 17 rad/s against
/// 26–27 rad/s without it (the mid-stroke stiffness, `air_spring_n_per_m`, gives ×0.71 in
/// frequency). The diagnosis fits the model's spring at 15.2–16.3 rad/s on seeds 1–6, asserted
/// ±15 % of that truth on at least 4. The test allows a dead time besides (and only that): seed 1
/// read the extra lag as a 37 ms one before a fractional dead time mixed the dead zone's outputs.
/// At 0.2 L it is named on 2 of 6 (docs/diagnosis-on-the-rig.md).
#[test]
fn rich_model_air_compressibility_is_named_and_measured() {
    use epa::model::mode::spring_frequency;
    let cfg = pipe::rig_config();
    let pipeline = pipe::Pipeline::rich(&cfg);
    let extra = 3.0e-4;
    let effects = Effects { air_compressibility: Some(extra), ..Effects::none() };
    let identified_spring = |seed: u64| {
        let m = pipe::identify_rig(&cfg, &effects, seed, &pipeline.ident);
        spring_frequency(&m.hammerstein().arx, m.ts).expect("an air spring")
    };
    let runs: Vec<(u64, f64, epa::diagnose::Diagnosis)> = [1, 2, 3, 4, 5, 6]
        .par_iter()
        .map(|&seed| {
            (
                seed,
                identified_spring(seed),
                pipe::run(&pipe::record_with(&cfg, &effects, seed, &pipeline), seed).diagnosis,
            )
        })
        .collect();
    let mut named = 0;
    for (seed, truth, d) in runs {
        let names: Vec<&str> = d.findings.iter().map(|f| f.effect.as_str()).collect();
        assert!(
            names.iter().all(|n| *n == "air_compressibility" || *n == "dead_time"),
            "seed {seed}: findings {names:?}, expected only air_compressibility (or the lag it resembles)"
        );
        let Some(top) = d.findings.first().filter(|f| f.effect == "air_compressibility") else {
            eprintln!("air_compressibility seed {seed}: findings {names:?}");
            continue;
        };
        let wn = number(top, "wn_rad_s");
        let (before, after) = (top.fit_before[1].rms_m, top.fit_after[1].rms_m);
        eprintln!("air_compressibility seed {seed}: spring {wn:.2} rad/s (identified with the volume: {truth:.2}); 0.5 s RMS {before:.4} → {after:.4} m");
        assert!((wn - truth).abs() <= 0.15 * truth, "seed {seed}: wn = {wn:.2} rad/s, truth {truth:.2} ± 15 %");
        assert!(after < before, "seed {seed}: held-out fit did not improve ({before} → {after})");
        named += 1;
    }
    assert!(named >= 4, "air_compressibility: named first on {named} of 6 seeds, expected at least 4");
}

/// The air spring's stiffness at mid-stroke with both chambers at the mean of supply and
/// atmosphere, N/m: κ·p·(A_a²/V_a + A_b²/V_b). The physics reference for a friction charge.
fn air_spring_n_per_m(cfg: &RigConfig) -> f64 {
    let a_a = std::f64::consts::PI * 0.25 * cfg.bore_m * cfg.bore_m;
    let a_b = a_a - std::f64::consts::PI * 0.25 * cfg.rod_m * cfg.rod_m;
    let half = 0.5 * cfg.stroke_m;
    let (v_a, v_b) = (cfg.dead_volume_a_m3 + a_a * half, cfg.dead_volume_b_m3 + a_b * half);
    let p = 0.5 * (cfg.supply_pa + cfg.atmosphere_pa);
    cfg.alpha * p * (a_a * a_a / v_a + a_b * a_b / v_b)
}

/// +40 N of Coulomb friction (and 1.3 × that of stiction) on the rig's 20 N. The pressure that
/// holds it must be swung at every reversal, so it is named as the charge on the integrated flow;
/// its travel equivalent (charge × the model's velocity gain) is compared with the physics: a
/// force change ΔF moves the held air spring by ΔF / k (k from the rig's geometry and mean
/// pressure, `air_spring_n_per_m`: 11 mm for 40 N), ±35 % for the chamber pressures and the
/// position in the stroke it does not know. With the richer model it is named on 4 of seeds 1–5;
/// a clean rig fits a charge of a quarter of it and is rejected. The third-order model does not
/// find it (docs/diagnosis-on-the-rig.md).
#[test]
fn rich_model_coulomb_friction_is_named_and_measured() {
    let cfg = pipe::rig_config();
    let truth = 40.0 / air_spring_n_per_m(&cfg);
    let mut named = 0;
    for (seed, d) in diagnose_each_seed_with(&cfg, &pipe::Pipeline::rich(&cfg), &SEEDS_5, Some("coulomb_friction=40")) {
        let Some(top) = d.findings.first() else {
            eprintln!("coulomb_friction seed {seed}: no finding");
            continue;
        };
        let travel = number(top, "charge_travel_equivalent_m");
        let (before, after) = (top.fit_before[1].rms_m, top.fit_after[1].rms_m);
        eprintln!(
            "coulomb_friction seed {seed}: top {} travel {:.2} mm (physics {:.2} mm); 0.5 s RMS {before:.4} → {after:.4} m",
            top.effect,
            1e3 * travel,
            1e3 * truth
        );
        let names: Vec<&str> = d.findings.iter().map(|f| f.effect.as_str()).collect();
        assert!(
            names.iter().all(|n| *n == "coulomb_friction"),
            "seed {seed}: findings {names:?}, expected only coulomb_friction"
        );
        assert!((travel / truth - 1.0).abs() <= 0.35, "seed {seed}: travel {travel} m, physics {truth} m ± 35 %");
        assert!(after < before, "seed {seed}: held-out fit did not improve ({before} → {after})");
        named += 1;
    }
    assert!(named >= 4, "coulomb_friction: named on {named} of 5 seeds, expected at least 4");
}

/// The friction's charge follows the force: on seeds 1 and 2, +20, +40 and +60 N are each named,
/// and the fitted charge grows with the force on both (0.042 / 0.062 / 0.085 and 0.034 / 0.052 /
/// 0.074 V·s today; about 0.001 V·s per N, two thirds of what the air-spring stiffness gives, on
/// top of an offset the clean rig's own 20 N leaves).
#[test]
fn rich_model_friction_charge_grows_with_the_force() {
    let cfg = pipe::rig_config();
    let pipeline = pipe::Pipeline::rich(&cfg);
    let jobs: Vec<(u64, f64)> = [1u64, 2].iter().flat_map(|&s| [20.0, 40.0, 60.0].map(|f| (s, f))).collect();
    let charges: Vec<(u64, f64, f64)> = jobs
        .par_iter()
        .map(|&(seed, force)| {
            let mut effects = Effects::none();
            effects.parse_assignment(&format!("coulomb_friction={force}")).unwrap();
            let d = pipe::run(&pipe::record_with(&cfg, &effects, seed, &pipeline), seed).diagnosis;
            let charge = top_friction(&d, "breakaway_charge_v_s");
            (seed, force, charge)
        })
        .collect();
    for seed in [1u64, 2] {
        let c: Vec<f64> = charges.iter().filter(|r| r.0 == seed).map(|r| r.2).collect();
        eprintln!("seed {seed}: charge at +20 / +40 / +60 N = {c:?} V·s");
        assert!(c.iter().all(|v| v.is_finite()), "seed {seed}: friction not named at every force: {c:?}");
        assert!(c[0] < c[1] && c[1] < c[2], "seed {seed}: charge does not grow with the force: {c:?}");
    }
}

/// On a sine-tracking test the motion is one frequency, where a dead time and a softer air spring
/// change only the gain and phase there, as the plain model's own small errors do. Before the
/// one-frequency rule (`diagnose::plausible`) the healthy rig's 1 Hz sine named a 33–36 ms dead
/// time on each of seeds 1–4, and the richer model's 0.3 Hz sine with +20 N of friction one of
/// 121–142 ms on each of seeds 1–3. Neither may be named, and each says why; nor may a load change
/// (still judged: a change shows at a time). Friction may be: the healthy rig's seals have 20 N,
/// which the plain model lacks and a sine's slow reversals show.
#[test]
fn a_sine_test_names_no_dynamics_it_cannot_tell_apart() {
    let cfg = pipe::rig_config();
    let fast = pipe::Pipeline { sine: Some((0.02, 1.0)), ..pipe::Pipeline::proofs(&cfg) };
    let slow = pipe::Pipeline { sine: Some((0.03, 0.3)), ..pipe::Pipeline::rich(&cfg) };
    let runs =
        [(&fast, &[1, 2, 3, 4][..], None, "1.00 Hz"), (&slow, &[1, 2, 3][..], Some("coulomb_friction=20"), "0.30 Hz")];
    for (pipeline, seeds, spec, hz) in runs {
        for (seed, d) in diagnose_each_seed_with(&cfg, pipeline, seeds, spec) {
            let names: Vec<&str> = d.findings.iter().map(|f| f.effect.as_str()).collect();
            eprintln!("{hz} sine, {spec:?}, seed {seed}: findings {names:?}");
            assert!(
                d.summary.contains(&format!("one sinusoid of {hz}")),
                "{hz}, seed {seed}: the summary does not say so"
            );
            assert!(!names.contains(&"load_change"), "{hz}, seed {seed}: a load change named ({names:?})");
            for effect in ["dead_time", "air_compressibility"] {
                assert!(
                    !names.contains(&effect),
                    "{hz}, seed {seed}: {effect} named on a one-frequency test ({names:?})"
                );
                let r = d.rejected.iter().find(|r| r.effect == effect).expect("every candidate is scored");
                let why = format!("one sinusoid of {hz}");
                assert!(r.reason.contains(&why), "{hz}, seed {seed}: {effect} rejected for {}", r.reason);
            }
        }
    }
}

/// A square-wave test holds the piston at two levels: no stop. Before the end-stop rule asked for
/// a hard push held 0.2 s at rest (`diagnose::plausible`), the ±40 mm, 0.2 Hz square wave named a
/// stop at its two levels on seed 1 (0.211 / 0.292 m), where the loop holds the piston by stiction
/// while its command ramps; of 24 such runs (0.1–0.25 Hz, seeds 1–6) that was the only one.
#[test]
fn a_square_wave_test_names_no_end_stop_at_its_levels() {
    let cfg = pipe::rig_config();
    let pipeline = pipe::Pipeline { sine: Some((0.04, 0.2)), square: true, ..pipe::Pipeline::proofs(&cfg) };
    for (seed, d) in diagnose_each_seed_with(&cfg, &pipeline, &SEEDS, None) {
        let names: Vec<&str> = d.findings.iter().map(|f| f.effect.as_str()).collect();
        eprintln!("square wave, seed {seed}: findings {names:?}");
        assert!(!names.contains(&"end_stop"), "seed {seed}: an end stop named at the square wave's levels");
        let r = d.rejected.iter().find(|r| r.effect == "end_stop").expect("every candidate is scored");
        assert!(r.reason.contains("s or more"), "seed {seed}: end stop rejected for {}", r.reason);
    }
}

/// The seals' band along the stroke, and a play's: the groundwork for telling the two apart
/// (docs/diagnosis-on-the-rig.md, "Where they part"). A friction charge is the flow that swings the
/// chambers' force by twice the friction, so it follows the chambers' compliance at the reversal,
/// 1/(A_a/V_a + A_b/V_b), which on the rig's geometry is 0.84 of mid-stroke's for reversals at
/// 0.12/0.18 m, 0.47 at 0.03/0.09 m and 0.49 at 0.41/0.47 m; a play is the same everywhere.
/// Checked on integrator models (the richer pipeline, a ±30 mm 0.3 Hz sine, the friction candidate
/// only). Healthy rig: the fitted charge falls as the sine moves from 250 to 150 to 60 mm, and about
/// 60 mm and about 440 mm it is under half of mid-stroke's on each of seeds 1–3 (0.21–0.35 and
/// 0.28–0.33 today; 0.78–0.83 about 150 mm): steeper than the compliance. With 3 mm of play, on the
/// load's side or in the sensor's coupling, the charge the play adds about 60 mm is at least 0.7 of
/// what it adds about 250 mm, on each seed (1.2–1.6 today: it does not shrink), so the charge about
/// 60 mm is a larger share of mid-stroke's than on the healthy rig (by 0.1 or more asserted;
/// 0.21–0.51 today). Here the shares do not overlap across seeds either (healthy 0.21–0.35, with a
/// play 0.49–0.75), but a blind diagnosis would need the seals' own fall to take a play's share
/// apart from theirs, and the compliance's (0.47 about 60 mm) is not that fall.
#[test]
fn the_seals_band_shrinks_toward_the_stroke_ends_and_a_plays_does_not() {
    let cfg = pipe::rig_config();
    let centres = [0.25, 0.15, 0.06, 0.44];
    let plays = ["none", "backlash=0.003", "sensor_backlash=0.003"];
    let mut jobs: Vec<(u64, &str, f64)> = SEEDS.iter().flat_map(|&s| centres.map(|c| (s, "none", c))).collect();
    for play in &plays[1..] {
        jobs.extend(SEEDS.iter().flat_map(|&s| [0.25, 0.06].map(|c| (s, *play, c))));
    }
    let charges: Vec<(u64, &str, f64, f64)> = jobs
        .par_iter()
        .map(|&(seed, play, centre_m)| {
            let mut pipeline = pipe::Pipeline { sine: Some((0.03, 0.3)), centre_m, ..pipe::Pipeline::rich(&cfg) };
            pipeline.ident.integrator = true;
            let mut effects = Effects::none();
            if play != "none" {
                effects.parse_assignment(play).unwrap();
            }
            let case = pipe::record_with(&cfg, &effects, seed, &pipeline);
            let opts =
                epa::diagnose::Options { seed, candidates: vec!["coulomb_friction".into()], ..Default::default() };
            let d = epa::diagnose::diagnose(&case.model, &case.steps, &opts, &|_| {}).expect("diagnosis").diagnosis;
            (seed, play, centre_m, friction_charge(&d))
        })
        .collect();
    for seed in SEEDS {
        let at = |play: &str, c: f64| {
            charges.iter().find(|x| x.0 == seed && x.1 == play && x.2 == c).map_or(f64::NAN, |x| x.3)
        };
        let (mid, off, end, rod_end) = (at("none", 0.25), at("none", 0.15), at("none", 0.06), at("none", 0.44));
        eprintln!(
            "seed {seed}: charge {mid:.4} V·s about 250 mm, {off:.4} about 150 mm, {end:.4} about 60 mm, \
             {rod_end:.4} about 440 mm"
        );
        assert!(mid > off && off > end, "seed {seed}: {mid} / {off} / {end} V·s do not fall toward the end");
        assert!(end < 0.5 * mid, "seed {seed}: {end} V·s about 60 mm against {mid} at mid-stroke");
        assert!(rod_end < 0.5 * mid, "seed {seed}: {rod_end} V·s about 440 mm against {mid} at mid-stroke");
        for play in &plays[1..] {
            let (p_mid, p_end) = (at(play, 0.25), at(play, 0.06));
            let (added_mid, added_end) = (p_mid - mid, p_end - end);
            eprintln!(
                "seed {seed}, {play}: charge {p_mid:.4} V·s about 250 mm (+{added_mid:.4}), {p_end:.4} about 60 mm \
                 (+{added_end:.4}); share about 60 mm {:.2} against {:.2} healthy",
                p_end / p_mid,
                end / mid
            );
            assert!(added_mid > 0.0, "seed {seed}, {play}: the play adds no charge at mid-stroke ({added_mid})");
            assert!(
                added_end >= 0.7 * added_mid,
                "seed {seed}, {play}: the play's charge shrinks toward the end: +{added_end} about 60 mm, \
                 +{added_mid} about 250 mm"
            );
            assert!(
                p_end / p_mid >= end / mid + 0.1,
                "seed {seed}, {play}: share about 60 mm {} against {} healthy",
                p_end / p_mid,
                end / mid
            );
        }
    }
}

/// Not the backlash proof (docs/diagnosis-on-the-rig.md, "Not yet on the rig"): what the diagnosis
/// does see of a play on the rig. To a flow-controlled cylinder a play and a friction charge are
/// one dead band (tests/diagnose_augmented.rs), the healthy rig has one of its own (its seals),
/// and dead bands in series add. So on a sine-tracking test (slow reversals; the richer pipeline,
/// `Pipeline::rich`, with the sine as its reference), with the friction candidate the only one, a
/// 3 mm play in the sensor's coupling must widen the measured band, as the play it equals
/// (`equivalent_play_m`), by about 3 mm: between 0.7 and 1.8 × the play on each of seeds 1–3
/// (1.0–1.5 × today, from 5.8–6.7 mm on the healthy rig).
#[test]
fn a_sensor_play_on_the_rig_widens_the_dead_band_by_about_the_play() {
    let cfg = pipe::rig_config();
    let pipeline = pipe::Pipeline { sine: Some((0.03, 0.3)), ..pipe::Pipeline::rich(&cfg) };
    let play = 0.003;
    let jobs: Vec<(u64, f64)> = SEEDS.iter().flat_map(|&s| [0.0, play].map(|w| (s, w))).collect();
    let bands: Vec<(u64, f64, f64)> = jobs
        .par_iter()
        .map(|&(seed, w)| {
            let effects = Effects { sensor_backlash: (w > 0.0).then_some(w), ..Effects::none() };
            let case = pipe::record_with(&cfg, &effects, seed, &pipeline);
            let opts =
                epa::diagnose::Options { seed, candidates: vec!["coulomb_friction".into()], ..Default::default() };
            let d = epa::diagnose::diagnose(&case.model, &case.steps, &opts, &|_| {}).expect("diagnosis").diagnosis;
            let band = top_friction(&d, "equivalent_play_m");
            (seed, w, band)
        })
        .collect();
    for seed in SEEDS {
        let band = |w: f64| bands.iter().find(|b| b.0 == seed && b.1 == w).map_or(f64::NAN, |b| b.2);
        let (healthy, with_play) = (band(0.0), band(play));
        assert!(healthy.is_finite(), "seed {seed}: no friction band found on the healthy rig");
        assert!(with_play.is_finite(), "seed {seed}: no friction band found with the play");
        let growth = (with_play - healthy) / play;
        eprintln!(
            "seed {seed}: band as a play {:.2} mm healthy, {:.2} mm with 3 mm of play: × {growth:.2}",
            1e3 * healthy,
            1e3 * with_play
        );
        assert!(
            (0.7..=1.8).contains(&growth),
            "seed {seed}: the band grew by {growth:.2} × the play, expected 0.7–1.8"
        );
    }
}

#[test]
fn rig_dead_time_and_direction_asymmetry_together_are_both_named() {
    // 40 ms of delay and a 30 % weaker extension side (conductance 0.7: asymmetry
    // (0.7 − 1)/(0.7 + 1) = −0.176) at once. On every seed: no finding names a third effect and each
    // finding improves the held-out fit; on at least 3 of 4 seeds both are named within tolerance
    // (4 of 4 today: 40 / 40 / 39 / 36 ms with −0.166 / −0.179 / −0.136 / −0.224): the delay ±5 ms,
    // the asymmetry ±36 % as in its own proof (±0.04 of −0.111), ±0.063. The asymmetry is found
    // first; a later finding must cut the residual by 20 %, which 30 ms of delay did on 2 of 8
    // seeds only (fitted at 23–30 ms, cutting 7–19 % on the others). Four seeds, so that one seed
    // drifting across a tolerance edge does not decide the test.
    let cfg = pipe::rig_config();
    let mut effects = Effects::none();
    effects.parse_assignment("dead_time=0.04").unwrap();
    effects.parse_assignment("direction_asymmetry=0.7").unwrap();
    let runs: Vec<(u64, epa::diagnose::Diagnosis)> = [1u64, 2, 3, 4]
        .par_iter()
        .map(|&seed| (seed, pipe::run(&pipe::record(&cfg, &effects, seed), seed).diagnosis))
        .collect();
    let mut both = 0;
    for (seed, d) in runs {
        let names: Vec<&str> = d.findings.iter().map(|f| f.effect.as_str()).collect();
        eprintln!("seed {seed}: findings {names:?}");
        assert!(
            names.iter().all(|n| *n == "dead_time" || *n == "direction_asymmetry"),
            "seed {seed}: findings {names:?} name an effect that is not there"
        );
        for f in &d.findings {
            assert!(f.fit_after[1].rms_m < f.fit_before[1].rms_m, "seed {seed}: {} did not improve the fit", f.effect);
        }
        let value = |effect: &str, param: &str| {
            d.findings.iter().find(|f| f.effect == effect)?.parameters.iter().find(|p| p.name == param).map(|p| p.value)
        };
        if let (Some(delay), Some(asym)) = (value("dead_time", "delay_s"), value("direction_asymmetry", "asymmetry")) {
            eprintln!("seed {seed}: delay {delay:.4} s, asymmetry {asym:.3}");
            assert!((0.035..=0.045).contains(&delay), "seed {seed}: delay {delay}");
            assert!((-0.239..=-0.113).contains(&asym), "seed {seed}: asymmetry {asym}");
            both += 1;
        }
    }
    assert!(both >= 3, "both effects named on {both} of 4 seeds, expected at least 3");
}
