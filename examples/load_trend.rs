//! Run `epa experiment` on a modified virtual rig and print every paper finding the tests check
//! (tests/experiment_paper.rs: sse FFIDZ < NGIDZ < PP, overshoot < 1 mm below 23.5 kg, times
//! growing with distance, Spearman ρ(load, settling/rise) per distance): the tool for asking
//! whether a rig change (e.g. load-proportional guide friction) brings the paper's load trend.
//!
//! `cargo run --release --example load_trend -- SEEDS [rig_field=json_value ...]` (SEEDS: N or A-B), e.g.
//! `-- 4 guide_friction_coeff=0.2 guide_stiction_ratio=1.3 spec.poles.wn=8`; `ident.integrator=false`
//! identifies with A free (README's free-fit rows: `-- 5-40 ident.integrator=false spec.poles.wn=9.5
//! spec.comp.lc=0.5`). `DUMP=1` writes the 200 mm runs at
//! 3.1 and 23.5 kg to /tmp/load_trend_<load>_<seed>.csv (t,u,y).
use epa::control::{ControllerSpec, Mode};
use epa::experiment::trend::spearman;
use epa::experiment::{run, ExperimentConfig};
use epa::rig::RigConfig;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    // SEEDS: `N` (seeds 1..=N) or `A-B` (seeds A..=B, e.g. held out from a search on 1-4).
    let seeds: std::ops::RangeInclusive<u64> = match args.get(1) {
        Some(s) => {
            let bad = |e: std::num::ParseIntError| anyhow::anyhow!("SEEDS {s:?}: {e}");
            match s.split_once('-') {
                Some((a, b)) => a.parse().map_err(bad)?..=b.parse().map_err(bad)?,
                None => 1..=s.parse().map_err(bad)?,
            }
        }
        None => 1..=1,
    };
    // Rig fields are merged into the default's JSON, so a typo is refused (deny_unknown_fields).
    // `spec.<path>=value` (e.g. spec.poles.wn=8) goes into the controller spec the same way, and
    // `ident.integrator=false` fits A freely (README's free-fit rows).
    let mut rig_json = serde_json::to_value(RigConfig::default())?;
    let mut spec_json = serde_json::to_value(ControllerSpec::default())?;
    let mut ident = epa::ident::IdentConfig::default();
    for kv in args.iter().skip(2) {
        let (k, v) = kv.split_once('=').ok_or_else(|| anyhow::anyhow!("{kv:?}: expected field=value"))?;
        let v: serde_json::Value = serde_json::from_str(v).map_err(|e| anyhow::anyhow!("{kv:?}: {e}"))?;
        if k == "ident.integrator" {
            ident.integrator = v.as_bool().ok_or_else(|| anyhow::anyhow!("{kv:?}: expected true or false"))?;
            continue;
        }
        match k.strip_prefix("spec.") {
            Some(path) => {
                let slot = path.split('.').try_fold(&mut spec_json, |j, f| j.get_mut(f));
                *slot.ok_or_else(|| anyhow::anyhow!("{kv:?}: no such controller spec field"))? = v;
            }
            None => rig_json[k] = v,
        }
    }
    let rig: RigConfig = serde_json::from_value(rig_json)?;
    let spec: ControllerSpec = serde_json::from_value(spec_json)?;
    let loads = epa::experiment::paper::LOADS_KG;
    // Seeds passing: error ordering, the other sweep findings, settling 100 / 200 mm and rise
    // 200 mm growing with load (the test's criterion: heaviest > lightest and ρ ≥ 0.6), all.
    let mut totals = [0usize; 6];
    for seed in seeds.clone() {
        let cfg =
            ExperimentConfig { seed, rig: rig.clone(), spec, ident: ident.clone(), ..ExperimentConfig::default() };
        let res = run(&cfg, &|_, _, _| {})?;
        let sse = |m: Mode| res.comparison.iter().find(|r| r.mode == m).unwrap().metrics.sse_mm;
        let (pp, ng, ff) = (sse(Mode::Pp), sse(Mode::Ngidz), sse(Mode::Ffidz));
        let dz = res.model.deadzone;
        let ordering = ff < ng && ng < pp && ff < 0.3 * pp;
        println!(
            "seed {seed}: dz bl {:.2} br {:.2} | sse PP {pp:.2} NG {ng:.2} FF {ff:.2} {}",
            dz.b_l,
            dz.b_r,
            if ordering { "OK" } else { "FAIL-sse" }
        );
        let mut over_fail = vec![];
        let mut unsettled = vec![];
        for r in &res.sweep {
            let m = &r.metrics;
            if !(m.rise_s.is_finite() && m.settling_s.is_finite()) {
                unsettled.push((r.load_kg, r.distance_m));
            }
            let over_mm = m.overshoot_pct / 100.0 * r.distance_m * 1000.0;
            if r.load_kg < 23.5 && over_mm >= 1.0 {
                over_fail.push((r.load_kg, r.distance_m * 1e3, over_mm));
            }
        }
        let mut dist_fail = vec![];
        for &l in &loads {
            let runs: Vec<_> = res.sweep.iter().filter(|r| r.load_kg == l).collect();
            let rise: Vec<f64> = runs.iter().map(|r| r.metrics.rise_s).collect();
            if !rise.windows(2).all(|w| w[1] > w[0]) {
                dist_fail.push(format!("{l}kg rise {rise:.2?}"));
            }
            // As in the test: a NaN (unsettled) run counts as not growing.
            let grew = runs[3].metrics.settling_s > runs[1].metrics.settling_s;
            if l < 23.5 && !grew {
                dist_fail.push(format!("{l}kg settle"));
            }
        }
        println!("  overshoot fails {over_fail:.2?}  unsettled {unsettled:?}  distance fails {dist_fail:?}");
        let at = |d: f64, f: fn(&epa::control::StepMetrics) -> f64| -> Vec<f64> {
            loads
                .iter()
                .map(|&l| {
                    f(&res
                        .sweep
                        .iter()
                        .find(|r| r.load_kg == l && (r.distance_m * 1e3 - d).abs() < 1e-6)
                        .unwrap()
                        .metrics)
                })
                .collect()
        };
        let grows = |v: Vec<f64>| v[4] > v[0] && spearman(&loads, &v) >= 0.6;
        let other = over_fail.is_empty() && unsettled.is_empty() && dist_fail.is_empty();
        let trend =
            [grows(at(100.0, |m| m.settling_s)), grows(at(200.0, |m| m.settling_s)), grows(at(200.0, |m| m.rise_s))];
        for (t, ok) in totals.iter_mut().zip([
            ordering,
            other,
            trend[0],
            trend[1],
            trend[2],
            ordering && other && trend.iter().all(|&x| x),
        ]) {
            *t += ok as usize;
        }
        if std::env::var("DUMP").is_ok() {
            for r in &res.sweep {
                if r.distance_m > 0.15 && (r.load_kg == 3.1 || r.load_kg == 23.5) {
                    let mut out = String::from("t,u,y\n");
                    for i in 0..r.recording.time.len() {
                        out += &format!("{},{},{}\n", r.recording.time[i], r.recording.u[i], r.recording.y[i]);
                    }
                    std::fs::write(format!("/tmp/load_trend_{}_{}.csv", r.load_kg, seed), out)?;
                }
            }
        }
        for d in [25.0, 50.0, 100.0, 200.0] {
            let s = at(d, |m| m.settling_s);
            let ri = at(d, |m| m.rise_s);
            let ov = at(d, |m| m.overshoot_pct);
            let ss = at(d, |m| m.sse_mm);
            println!(
                "  {d:>3} mm: settle {s:.2?} rho {:.2} | rise {ri:.2?} rho {:.2} | over% {ov:.1?} | sse {ss:.2?}",
                spearman(&loads, &s),
                spearman(&loads, &ri)
            );
        }
    }
    let n = seeds.count();
    println!(
        "passing seeds of {n}: error ordering {}, other findings {}, load trend settling 100 mm {}, settling 200 mm {}, rise 200 mm {}; every finding {}",
        totals[0], totals[1], totals[2], totals[3], totals[4], totals[5]
    );
    Ok(())
}
