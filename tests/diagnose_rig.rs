//! Proof on the physics rig, as a user would run it: identification recording from the rig (any
//! effect present), identification (third-order ARX, see `diagnose_support::rig`), a controller
//! designed from the model, a closed-loop step test of both signs, diagnosis of the step test.
//!
//! What is asserted here is what the diagnosis achieves on the rig (the final report lists the
//! effects it does not yet name on the rig, and why): a clean rig gives no finding, and an elastic
//! end stop inside the stroke is named with its position.

mod diagnose_support;

use diagnose_support::rig as pipe;
use epa::rig::{Effects, RigConfig, SoftStop, StopSide};
use rayon::prelude::*;

#[test]
fn clean_rig_gives_no_finding() {
    let cfg = RigConfig::default();
    let found: Vec<(u64, Vec<String>)> = (1..=3u64)
        .into_par_iter()
        .map(|seed| {
            let o = pipe::run(&pipe::record(&cfg, &Effects::none(), seed), seed);
            (seed, o.diagnosis.findings.iter().map(|f| format!("{} {:?}", f.effect, f.score)).collect())
        })
        .collect();
    for (seed, f) in &found {
        assert!(f.is_empty(), "seed {seed}: invented {f:?}");
    }
}

#[test]
fn rig_end_stop_is_named_with_its_position() {
    let cfg = RigConfig::default();
    let stop = 0.33;
    let effects = Effects { end_stop: Some(SoftStop::new(stop, StopSide::Upper)), ..Effects::none() };
    let rows: Vec<(u64, String, f64, f64, f64)> = (1..=3u64)
        .into_par_iter()
        .map(|seed| {
            let o = pipe::run(&pipe::record(&cfg, &effects, seed), seed);
            let Some(f) = o.diagnosis.findings.first() else {
                let r = o.diagnosis.rejected.iter().find(|r| r.effect == "end_stop").map(|r| (r.reason.clone(), r.parameters.iter().map(|p| p.value).collect::<Vec<_>>()));
                return (seed, format!("no finding ({r:?})"), f64::NAN, 0.0, 0.0);
            };
            let y_max = f.parameters.iter().find(|p| p.name == "y_max_m").map_or(f64::NAN, |p| p.value);
            (seed, f.effect.clone(), y_max, f.fit_before[1].rms_m, f.fit_after[1].rms_m)
        })
        .collect();
    for (seed, effect, y_max, before, after) in &rows {
        eprintln!("end_stop seed {seed}: top {effect}, y_max {y_max:.4} m (truth {stop} m + buffer), RMS {before:.4} → {after:.4} m");
        assert_eq!(effect, "end_stop", "seed {seed}");
        // The buffer is elastic (1e5 N/m): the piston presses up to ~6 mm into it at full force.
        assert!((stop - 0.002..=stop + 0.012).contains(y_max), "seed {seed}: y_max {y_max}");
        assert!(after < before, "seed {seed}: held-out fit did not improve");
    }
}
