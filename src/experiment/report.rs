//! What `epa experiment` writes and prints: tables in the paper's layout with the published numbers
//! beside ours, summary.json, CSV traces, PNG plots of the step responses (the paper's Figs. 5–9).

use std::fmt::Write as _;
use std::path::Path;

use super::paper::{self, PaperComparison, PaperRow};
use super::{ExperimentResult, StepRun};
use crate::control::Mode;
use crate::plot::Chart;

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map(|v| format!("{v:.digits$}")).unwrap_or_else(|| "—".into())
}

/// Section 4.1's comparison table: ours beside the paper's (derived paper figures marked *).
pub fn comparison_table(res: &ExperimentResult) -> String {
    let mut s = String::new();
    let d_mm = res.comparison.first().map(|r| r.distance_m * 1000.0).unwrap_or(100.0);
    let _ = writeln!(
        s,
        "Controller comparison, {d_mm:.0} mm step at {} kg (ours | paper)",
        res.comparison.first().map(|r| r.load_kg).unwrap_or(0.0)
    );
    let _ = writeln!(
        s,
        "{:<7} {:>15} {:>17} {:>19} {:>15}",
        "", "Rise time (s)", "Settling time (s)", "Steady-state (mm)", "Overshoot (%)"
    );
    for run in &res.comparison {
        let p: PaperComparison = match run.mode {
            Mode::Pp => paper::COMPARISON_PP,
            Mode::Ngidz => paper::COMPARISON_NGIDZ,
            Mode::Ffidz => paper::COMPARISON_FFIDZ,
        };
        let m = &run.metrics;
        let _ = writeln!(
            s,
            "{:<7} {:>6.2} | {:<6} {:>6.2} | {:<8} {:>8.2} | {:<8} {:>6.1} | {:<6}",
            run.mode.name(),
            m.rise_s,
            opt(p.rise_s, 2),
            m.settling_s,
            opt(p.settling_s, 2),
            m.sse_mm,
            opt(p.sse_mm, 2),
            m.overshoot_pct,
            "—"
        );
    }
    let by = |mode| res.comparison.iter().find(|r| r.mode == mode).map(|r| r.metrics.sse_mm);
    if let (Some(pp), Some(ng), Some(ff)) = (by(Mode::Pp), by(Mode::Ngidz), by(Mode::Ffidz)) {
        let red = |a: f64| if a > 0.0 { 100.0 * (1.0 - ff / a) } else { f64::NAN };
        let _ = writeln!(
            s,
            "FFIDZ steady-state error reduction: {:.1} % vs PP (paper 96.9 %), {:.1} % vs NGIDZ (paper 81.1 %)",
            red(pp),
            red(ng)
        );
    }
    s
}

/// One of Tables 1–4: FFIDZ at one distance over the loads, ours beside the paper's.
pub fn sweep_table(res: &ExperimentResult, distance_m: f64) -> String {
    let mut s = String::new();
    let d_mm = distance_m * 1000.0;
    let di = paper::DISTANCES_MM.iter().position(|&d| (d - d_mm).abs() < 1e-6);
    let _ = writeln!(s, "FFIDZ, {d_mm:.0} mm position distance at varying load (ours | paper)");
    let _ = writeln!(
        s,
        "{:<8} {:>15} {:>17} {:>19} {:>15}",
        "Criteria", "Rise time (s)", "Settling time (s)", "Steady-state (mm)", "Overshoot (%)"
    );
    for run in res.sweep.iter().filter(|r| (r.distance_m - distance_m).abs() < 1e-9) {
        let p: Option<PaperRow> = di.and_then(|di| {
            paper::LOADS_KG.iter().position(|&l| (l - run.load_kg).abs() < 1e-6).map(|li| paper::SWEEP[di][li])
        });
        let m = &run.metrics;
        let _ = writeln!(
            s,
            "{:<8} {:>6.2} | {:<6} {:>6.2} | {:<8} {:>8.2} | {:<8} {:>6.1} | {:<6}",
            format!("{} kg", run.load_kg),
            m.rise_s,
            opt(p.map(|p| p.rise_s), 2),
            m.settling_s,
            opt(p.map(|p| p.settling_s), 2),
            m.sse_mm,
            opt(p.map(|p| p.sse_mm), 2),
            m.overshoot_pct,
            opt(p.map(|p| p.overshoot_pct), 1)
        );
    }
    s
}

/// All tables, as printed on stdout.
pub fn tables(res: &ExperimentResult) -> String {
    let mut s = comparison_table(res);
    let mut distances: Vec<f64> = res.sweep.iter().map(|r| r.distance_m).collect();
    distances.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
    distances.sort_by(f64::total_cmp);
    distances.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
    for d in distances {
        s.push('\n');
        s.push_str(&sweep_table(res, d));
    }
    s
}

fn trace_name(run: &StepRun) -> String {
    format!("step_{}_{}kg_{}mm.csv", run.mode.name(), run.load_kg, (run.distance_m * 1000.0).round())
}

fn chart_of_runs(title: &str, runs: &[(&str, &StepRun)], path: &Path) -> Result<(), crate::plot::PlotError> {
    let mm: Vec<(String, Vec<f64>, Vec<f64>)> = runs
        .iter()
        .map(|(label, r)| {
            (label.to_string(), r.recording.time.clone(), r.recording.y.iter().map(|v| v * 1000.0).collect())
        })
        .collect();
    let mut chart = Chart::new(title, "time (s)", "position (mm)");
    let reference: Option<Vec<f64>> =
        runs.first().and_then(|(_, r)| r.recording.r.as_ref()).map(|r| r.iter().map(|v| v * 1000.0).collect());
    if let (Some(rr), Some((_, first))) = (reference.as_ref(), runs.first()) {
        chart = chart.line("reference", &first.recording.time, rr);
    }
    for (label, t, y) in &mm {
        chart = chart.line(label, t, y);
    }
    chart.save_png(path, 900, 520)
}

/// Write summary.json, model.json, the identification recording, step traces and plots into `dir`.
/// Returns the list of files written.
pub fn write(res: &ExperimentResult, dir: &Path) -> anyhow::Result<Vec<String>> {
    use anyhow::Context;
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let mut files = Vec::new();
    let mut put = |name: &str| files.push(dir.join(name).display().to_string());

    let summary = serde_json::to_string_pretty(&res.summary())?;
    crate::fsio::write(&dir.join("summary.json"), summary + "\n")?;
    put("summary.json");
    res.model.save(&dir.join("model.json"))?;
    put("model.json");
    res.ident_recording.write_csv(&dir.join("identification.csv"))?;
    put("identification.csv");
    crate::fsio::write(&dir.join("tables.txt"), tables(res))?;
    put("tables.txt");
    // The comparison's FFIDZ run is also a sweep case (same mode, load and distance, hence the
    // same run): one file.
    let mut traces = std::collections::BTreeSet::new();
    for run in res.comparison.iter().chain(&res.sweep) {
        let name = trace_name(run);
        if traces.insert(name.clone()) {
            run.recording.write_csv(&dir.join(&name))?;
            put(&name);
        }
    }
    let labelled: Vec<(&str, &StepRun)> = res.comparison.iter().map(|r| (r.mode.name(), r)).collect();
    chart_of_runs("Fig. 5: PP, NGIDZ and FFIDZ, 100 mm step", &labelled, &dir.join("fig5_comparison.png"))?;
    put("fig5_comparison.png");
    let mut distances: Vec<f64> = res.sweep.iter().map(|r| r.distance_m).collect();
    distances.sort_by(f64::total_cmp);
    distances.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
    for (i, d) in distances.iter().enumerate() {
        let runs: Vec<&StepRun> = res.sweep.iter().filter(|r| (r.distance_m - d).abs() < 1e-12).collect();
        let labels: Vec<String> = runs.iter().map(|r| format!("{} kg", r.load_kg)).collect();
        let labelled: Vec<(&str, &StepRun)> = labels.iter().map(String::as_str).zip(runs.iter().copied()).collect();
        let name = format!("fig{}_{:.0}mm_loads.png", 6 + i, d * 1000.0);
        chart_of_runs(
            &format!("Fig. {}: FFIDZ, {:.0} mm at varying load", 6 + i, d * 1000.0),
            &labelled,
            &dir.join(&name),
        )?;
        put(&name);
    }
    Ok(files)
}
