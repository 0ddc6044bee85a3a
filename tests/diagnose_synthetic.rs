//! Proof on concealed effects, synthetic: the "plant" is an augmented Hammerstein model with one
//! effect at a modest magnitude, run in closed loop on steps of both signs with sensor noise; the
//! diagnosis gets the plain model and the recording only. For every effect and three seeds: the top
//! finding names the effect, its parameter is within the stated tolerance of the truth, and the
//! held-out fit improves. Clean recordings give no finding; two effects at once are both found.

mod diagnose_support;

use diagnose_support as s;
use epa::diagnose::{diagnose, Options, Outcome};
use epa::model::augmented::Effect;
use epa::model::ModelFile;
use rayon::prelude::*;

const SECONDS: f64 = 20.0;

fn run(effects: Vec<Effect>, seed: u64) -> Outcome {
    run_for(effects, seed, SECONDS)
}

fn run_for(effects: Vec<Effect>, seed: u64, seconds: f64) -> Outcome {
    let truth = s::truth(effects);
    let r = s::step_reference(seed, seconds, 2.0);
    let rec = s::closed_loop(&truth, &r, seed);
    let model = ModelFile::new(&s::truth_base(), s::TS);
    diagnose(&model, &rec, &Options { seed, ..Default::default() }, &|_| {}).unwrap()
}

fn param(o: &Outcome, rank: usize, name: &str) -> f64 {
    o.diagnosis.findings[rank].parameters.iter().find(|p| p.name == name).unwrap_or_else(|| panic!("no {name}")).value
}

/// (effect, truth, compared parameter, its true value, tolerance).
fn cases() -> Vec<(Effect, &'static str, f64, f64)> {
    vec![
        (Effect::DeadTime { delay_s: 0.03 }, "delay_s", 0.03, 0.005),
        (Effect::ValveSaturation { u_sat_v: 3.5 }, "u_sat_v", 3.5, 0.2),
        (
            Effect::CoulombFriction {
                kinetic_v: 0.0,
                breakaway_v: 0.0,
                breakaway_charge_v_s: 0.03,
                stick_velocity_m_s: 0.005,
            },
            "breakaway_charge_v_s",
            0.03,
            0.006,
        ),
        (Effect::Backlash { play_m: 0.001 }, "play_m", 0.001, 0.0003),
        // The plant's velocity lag has no spring: only the gain follows, ∝ p^0.25 (6 % over 20 s).
        (Effect::SupplyPressureDrift { pressure_rate_per_s: -0.012 }, "pressure_rate_per_s", -0.012, 0.003),
        // Located to within one step hold (the change is only visible when the piston moves).
        (Effect::LoadChange { at_s: 14.0, mass_factor: 1.5 }, "mass_factor", 1.5, 0.1),
        (Effect::SensorDrift { rate_m_s: 2e-4 }, "rate_m_s", 2e-4, 5e-5),
        (Effect::DirectionAsymmetry { asymmetry: 0.15 }, "asymmetry", 0.15, 0.03),
        (Effect::AirCompressibility { wn_rad_s: 40.0, zeta: 0.3 }, "wn_rad_s", 40.0, 6.0),
        (Effect::EndStop { y_min_m: -1.0, y_max_m: 0.165 }, "y_max_m", 0.165, 0.001),
    ]
}

#[test]
fn each_concealed_effect_is_named_and_measured_on_three_seeds() {
    let jobs: Vec<(usize, u64)> = (0..cases().len()).flat_map(|i| (1..=3).map(move |s| (i, s))).collect();
    let rows: Vec<(String, bool)> = jobs
        .par_iter()
        .map(|&(i, seed)| {
            let (effect, pname, truth, tol) = cases()[i].clone();
            let name = effect.name();
            let o = run(vec![effect], seed);
            let d = &o.diagnosis;
            let Some(f) = d.findings.first() else {
                return (format!("{name:>22} seed {seed}: NO FINDING"), false);
            };
            let fitted = if f.effect == name { param(&o, 0, pname) } else { f64::NAN };
            let (b, a) = (&f.fit_before[1], &f.fit_after[1]);
            let ok = f.effect == name && (fitted - truth).abs() <= tol && a.rms_m < b.rms_m && a.nrmse_fit_pct > b.nrmse_fit_pct;
            // The dead band read the other way (play ↔ friction charge), against the truth's own
            // velocity gain, within the parameter's own relative tolerance.
            let other = match name {
                "coulomb_friction" => Some(("equivalent_play_m", 2.0 * truth * s::TRUTH_VELOCITY_GAIN)),
                "backlash" => Some(("equivalent_breakaway_charge_v_s", 0.5 * truth / s::TRUTH_VELOCITY_GAIN)),
                _ => None,
            };
            let (mut equivalent, mut equivalent_ok) = (String::new(), true);
            if let Some((dname, dtruth)) = other {
                let got = f.derived.iter().find(|p| p.name == dname).map_or(f64::NAN, |p| p.value);
                equivalent_ok = (got / dtruth - 1.0).abs() <= tol / truth;
                equivalent = format!("; {dname} = {got:.5} (from the truth {dtruth:.5})");
            }
            // The truth has an upper stop only: the summary names that one, not the lower bound the
            // candidate also fits (at the recording's extreme, where it stops nothing).
            let wording_ok = name != "end_stop" || (f.summary.contains("(upper)") && !f.summary.contains("lower"));
            let ok = ok && equivalent_ok && wording_ok;
            let row = format!(
                "{name:>22} seed {seed}: top {} {pname} = {fitted:.5} (truth {truth}, ±{tol}); 0.5 s fit {:.2} → {:.2} % \
                 (RMS {:.3} → {:.3} mm){equivalent}; findings {:?}; \"{}\"",
                f.effect,
                b.nrmse_fit_pct,
                a.nrmse_fit_pct,
                b.rms_m * 1e3,
                a.rms_m * 1e3,
                d.findings.iter().map(|f| format!("{} {:.1}/{:.2}", f.effect, f.score.delta_bic, f.score.rel_improvement)).collect::<Vec<_>>(),
                f.summary
            );
            (row, ok)
        })
        .collect();
    for (r, ok) in &rows {
        eprintln!("{} {r}", if *ok { "ok  " } else { "FAIL" });
    }
    assert!(rows.iter().all(|r| r.1), "some concealed effects were not found (see the table above)");
}

#[test]
fn clean_recordings_give_no_finding() {
    let found: Vec<(u64, Vec<String>)> = (1..=3u64)
        .into_par_iter()
        .map(|seed| (seed, run(vec![], seed).diagnosis.findings.iter().map(|f| f.effect.clone()).collect()))
        .collect();
    for (seed, f) in &found {
        assert!(f.is_empty(), "seed {seed}: invented {f:?}");
    }
}

#[test]
fn two_effects_at_once_are_both_found() {
    let o = run_for(vec![Effect::DeadTime { delay_s: 0.03 }, Effect::Backlash { play_m: 0.001 }], 5, 36.0);
    let d = &o.diagnosis;
    let names: Vec<&str> = d.findings.iter().map(|f| f.effect.as_str()).collect();
    for f in &d.findings {
        eprintln!("found {} {:?} {:?}", f.effect, f.parameters.iter().map(|p| p.value).collect::<Vec<_>>(), f.score);
    }
    for r in &d.rejected {
        eprintln!(
            "rejected {} {:?} {:?} {}",
            r.effect,
            r.parameters.iter().map(|p| p.value).collect::<Vec<_>>(),
            r.score,
            r.reason
        );
    }
    assert!(names.contains(&"dead_time") && names.contains(&"backlash"), "{names:?}");
    assert_eq!(d.findings.len(), 2, "{names:?}");
    let get = |effect: &str, p: &str| {
        d.findings.iter().find(|f| f.effect == effect).unwrap().parameters.iter().find(|q| q.name == p).unwrap().value
    };
    assert!((get("dead_time", "delay_s") - 0.03).abs() < 0.005);
    assert!((get("backlash", "play_m") - 0.001).abs() < 0.0003);
    // Held-out fit improves at every stage; the final model is better than the given one.
    for f in &d.findings {
        assert!(f.fit_after[1].rms_m < f.fit_before[1].rms_m, "{}", f.effect);
    }
    assert!(d.fit_final[1].rms_m < 0.5 * d.fit_given[1].rms_m);
    eprintln!("{}", d.summary);
}

/// A model whose mode is off for the whole recording (the plant's mass × 1.5 from the start) is
/// no load change: before any fitted change time the recording either agrees with the heavier mass
/// as well or holds too little motion to tell, so the load-change candidate must not be named
/// (`diagnose::plausible`). Today the diagnosis names an extra second-order lag instead (76 rad/s,
/// ζ = 1), which is what a slower velocity mode throughout looks like.
#[test]
fn a_mode_off_throughout_is_not_named_a_load_change() {
    let found: Vec<(u64, Vec<String>, Vec<String>)> = (1..=3u64)
        .into_par_iter()
        .map(|seed| {
            let d = run(vec![Effect::LoadChange { at_s: 0.0, mass_factor: 1.5 }], seed).diagnosis;
            let reasons = d.rejected.iter().filter(|r| r.effect == "load_change").map(|r| r.reason.clone()).collect();
            (
                seed,
                d.findings
                    .iter()
                    .map(|f| format!("{} {:?}", f.effect, f.parameters.iter().map(|p| p.value).collect::<Vec<_>>()))
                    .collect(),
                reasons,
            )
        })
        .collect();
    for (seed, names, reasons) in &found {
        eprintln!("seed {seed}: findings {names:?}; load_change rejected because {reasons:?}");
        assert!(!names.iter().any(|n| n.starts_with("load_change")), "seed {seed}: named a load change in {names:?}");
    }
    // The rule, not the thresholds, is what stops it on at least one seed.
    assert!(
        found.iter().any(|(_, _, r)| r.iter().any(|x| x.contains("off throughout"))),
        "the plausibility rule never fired: {found:?}"
    );
}
