//! `epa experiment` reproduces the paper's qualitative findings on the virtual rig (issue: backbone):
//! steady-state error FFIDZ < NGIDZ < PP on the 100 mm step; FFIDZ without (significant) overshoot
//! below 23.5 kg; transient times growing with the step distance. The paper's own numbers are the
//! reference for the trends, not values to match.

use epa::control::Mode;
use epa::experiment::trend::spearman;
use epa::experiment::{run, ExperimentConfig, ExperimentResult};

fn experiment(seed: u64) -> ExperimentResult {
    run(&ExperimentConfig { seed, ..ExperimentConfig::default() }, &|_, _, _| {}).expect("experiment runs")
}

fn sse(res: &ExperimentResult, mode: Mode) -> f64 {
    res.comparison.iter().find(|r| r.mode == mode).expect("mode compared").metrics.sse_mm
}

#[test]
fn steady_state_error_ffidz_below_ngidz_below_pp_on_every_seed() {
    for seed in 1..=4 {
        let res = experiment(seed);
        let (pp, ng, ff) = (sse(&res, Mode::Pp), sse(&res, Mode::Ngidz), sse(&res, Mode::Ffidz));
        println!("seed {seed}: sse PP {pp:.2} mm, NGIDZ {ng:.2} mm, FFIDZ {ff:.2} mm");
        assert!(ff < ng && ng < pp, "seed {seed}: expected FFIDZ < NGIDZ < PP, got {ff:.3} / {ng:.3} / {pp:.3} mm");
        // The paper's FFIDZ improvement over PP is 96.9 %: ours must be large too (> 70 %).
        assert!(ff < 0.3 * pp, "seed {seed}: FFIDZ {ff:.3} mm is not a large improvement over PP {pp:.3} mm");
    }
}

#[test]
fn ffidz_sweep_no_overshoot_below_the_heaviest_load_and_times_grow_with_distance() {
    let res = experiment(1);
    assert_eq!(res.sweep.len(), 20, "5 loads × 4 distances");
    for run in &res.sweep {
        let m = &run.metrics;
        assert!(
            m.rise_s.is_finite() && m.settling_s.is_finite(),
            "{} kg {} m: did not settle: {m:?}",
            run.load_kg,
            run.distance_m
        );
        if run.load_kg < 23.5 {
            // "No overshoot": the peak stays within 1 mm of the final value, the size of the
            // residual hunting in the dead band (the paper's 23.5 kg runs overshoot by 3–17 %).
            let over_mm = m.overshoot_pct / 100.0 * run.distance_m * 1000.0;
            assert!(
                over_mm < 1.0,
                "{} kg, {} mm: overshoot {:.2} mm ({:.1} %)",
                run.load_kg,
                run.distance_m * 1e3,
                over_mm,
                m.overshoot_pct
            );
        }
    }
    // Transient time grows with the distance, at every load (rise 25 → 200 mm at every load; settling 50 → 200 mm).
    for &load in &epa::experiment::paper::LOADS_KG {
        let runs: Vec<_> = res.sweep.iter().filter(|r| r.load_kg == load).collect();
        let rise: Vec<f64> = runs.iter().map(|r| r.metrics.rise_s).collect();
        assert!(rise.windows(2).all(|w| w[1] > w[0]), "{load} kg: rise times not growing with distance: {rise:?}");
        // Settling at the heaviest load is dominated by hunting in the dead band (as the paper's
        // 23.5 kg rows are the exceptions to its trends), so it is checked below that load.
        if load < 23.5 {
            assert!(runs[3].metrics.settling_s > runs[1].metrics.settling_s, "{load} kg: settling 200 mm vs 50 mm");
        }
    }
}

#[test]
fn spearman_reference_values() {
    // Hand-computed: monotone → ±1; ranks (1,2,3,4,5) vs (2,1,4,3,5): 1 − 6·4/(5·24) = 0.8.
    approx::assert_relative_eq!(spearman(&[1.0, 2.0, 3.0], &[10.0, 20.0, 90.0]), 1.0, epsilon = 1e-12);
    approx::assert_relative_eq!(spearman(&[1.0, 2.0, 3.0], &[3.0, 2.0, 1.0]), -1.0, epsilon = 1e-12);
    approx::assert_relative_eq!(spearman(&[1.0, 2.0, 3.0, 4.0, 5.0], &[2.0, 1.0, 4.0, 3.0, 5.0]), 0.8, epsilon = 1e-12);
}

/// The paper's load trend where its own tables show it: settling time grows with the load at 100 mm
/// and 200 mm (the paper's Spearman ρ(load, settling) = 0.89 and 0.82 there) and the rise time at
/// 200 mm (ρ = 0.97); at 25 and 50 mm the paper itself reports faster or no trend.
///
/// It holds on the default rig because its viscous friction (350 N·s/m, seals and load carriage)
/// damps the air spring at light loads: with 100 N·s/m the fixed loop limit-cycles at 3.1 kg and
/// the light load comes out slowest (README, "Against the paper"). Seeds 1–4 are among the seeds
/// the rig friction (1–4) and the design defaults (1–16) were tuned on, so this test is in-sample;
/// `findings_hold_on_seeds_5_to_40` below checks seeds 5–40 (17–40 unseen by the tuning).
#[test]
fn ffidz_transient_times_grow_with_load_at_the_long_distances() {
    let loads = epa::experiment::paper::LOADS_KG;
    for seed in 1..=4 {
        let res = experiment(seed);
        let at = |d_mm: f64, f: &dyn Fn(&epa::control::StepMetrics) -> f64| -> Vec<f64> {
            loads
                .iter()
                .map(|&l| {
                    let run = res
                        .sweep
                        .iter()
                        .find(|r| r.load_kg == l && (r.distance_m * 1e3 - d_mm).abs() < 1e-6)
                        .expect("swept");
                    f(&run.metrics)
                })
                .collect()
        };
        for d_mm in [100.0, 200.0] {
            let settling = at(d_mm, &|m| m.settling_s);
            let rho = spearman(&loads, &settling);
            println!("seed {seed}, {d_mm} mm: settling {settling:.2?} s, rho {rho:.2}");
            assert!(
                settling[4] > settling[0] && rho >= 0.6,
                "seed {seed}, {d_mm} mm: settling not growing with load: {settling:.2?} (rho {rho:.2})"
            );
        }
        let rise = at(200.0, &|m| m.rise_s);
        let rho = spearman(&loads, &rise);
        assert!(
            rise[4] > rise[0] && rho >= 0.6,
            "seed {seed}, 200 mm: rise not growing with load: {rise:.2?} (rho {rho:.2})"
        );
    }
}

/// Which of the findings above one seed's experiment shows (the same criteria as the tests above,
/// with the sweep checks on every seed rather than seed 1 only).
fn findings(res: &ExperimentResult) -> [(&'static str, bool); 4] {
    let (pp, ng, ff) = (sse(res, Mode::Pp), sse(res, Mode::Ngidz), sse(res, Mode::Ffidz));
    let ordering = ff < ng && ng < pp && ff < 0.3 * pp;
    let settled_no_overshoot = res.sweep.iter().all(|r| {
        let m = &r.metrics;
        m.rise_s.is_finite()
            && m.settling_s.is_finite()
            && (r.load_kg >= 23.5 || m.overshoot_pct / 100.0 * r.distance_m * 1e3 < 1.0)
    });
    let loads = epa::experiment::paper::LOADS_KG;
    let by_load = |l: f64| -> Vec<&epa::control::StepMetrics> {
        res.sweep.iter().filter(|r| r.load_kg == l).map(|r| &r.metrics).collect()
    };
    let distance = loads.iter().all(|&l| {
        let m = by_load(l);
        m.windows(2).all(|w| w[1].rise_s > w[0].rise_s) && (l >= 23.5 || m[3].settling_s > m[1].settling_s)
    });
    let at = |d_mm: f64, f: fn(&epa::control::StepMetrics) -> f64| -> Vec<f64> {
        loads
            .iter()
            .map(|&l| {
                f(&res
                    .sweep
                    .iter()
                    .find(|r| r.load_kg == l && (r.distance_m * 1e3 - d_mm).abs() < 1e-6)
                    .unwrap()
                    .metrics)
            })
            .collect()
    };
    let grows = |v: Vec<f64>| v[4] > v[0] && spearman(&loads, &v) >= 0.6;
    let load =
        grows(at(100.0, |m| m.settling_s)) && grows(at(200.0, |m| m.settling_s)) && grows(at(200.0, |m| m.rise_s));
    [
        ("error ordering", ordering),
        ("settled, no overshoot", settled_no_overshoot),
        ("distance trend", distance),
        ("load trend", load),
    ]
}

/// The defaults were chosen on seeds 1–16 (with seeds 1–4 for the in-sample tests above); 17–40
/// were first run after the choice (seeds change sensor noise and excitation, not the rig's
/// physics). Measured: the error ordering on 36 of 36, every finding on 27 of 36 (18 of the 24
/// unseen; most misses are a 25 mm step at 23.5 kg still hunting after 3 s). Asserted with a little
/// room: the ordering on all, every finding on ≥ 25.
#[test]
fn findings_hold_on_seeds_5_to_40() {
    let (mut ordering, mut all) = (0, 0);
    let mut misses = vec![];
    for seed in 5..=40 {
        let f = findings(&experiment(seed));
        ordering += f[0].1 as usize;
        if f.iter().all(|(_, ok)| *ok) {
            all += 1;
        } else {
            misses.push((seed, f.iter().filter(|(_, ok)| !ok).map(|(n, _)| *n).collect::<Vec<_>>()));
        }
    }
    println!("seeds 5–40: ordering {ordering}/36, every finding {all}/36; misses {misses:?}");
    assert_eq!(ordering, 36, "error ordering broken on seeds 5–40: {misses:?}");
    assert!(all >= 25, "every finding on only {all} of seeds 5–40: {misses:?}");
}

#[test]
fn written_files_are_the_output_directory_and_the_shared_trace_is_one_run() {
    let res = experiment(1);
    // The comparison's FFIDZ step is a sweep case too: written once, because it is the same run.
    let ffidz = res.comparison.iter().find(|r| r.mode == Mode::Ffidz).unwrap();
    let same = res.sweep.iter().find(|r| r.load_kg == ffidz.load_kg && r.distance_m == ffidz.distance_m).unwrap();
    assert_eq!((&same.recording.u, &same.recording.y), (&ffidz.recording.u, &ffidz.recording.y));

    let dir = tempfile::tempdir().unwrap();
    let listed = epa::experiment::report::write(&res, dir.path()).unwrap();
    let mut on_disk: Vec<String> =
        std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().path().display().to_string()).collect();
    on_disk.sort();
    let mut sorted = listed.clone();
    sorted.sort();
    assert_eq!(sorted, on_disk, "the list of files written is what the directory holds, each once");
    // summary, model, identification, tables; 3 comparison traces + 20 sweep traces − 1 shared; 5 plots.
    assert_eq!(listed.len(), 4 + 3 + 20 - 1 + 5);
}
