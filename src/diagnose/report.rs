//! `report.html`: the plain-language summary, the findings with their evidence, and inline SVG plots
//! (recording vs model before/after; residual over time with the located windows shaded; the
//! residual against the regime that gave each effect away).

use super::locate::{self, Labels};
use super::problem::{Problem, Stage};
use super::{Diagnosis, Finding, Localisation};
use crate::model::augmented::AugmentedModel;
use crate::plot::Chart;

/// Plot data, computed once by [`super::diagnose`].
pub struct Series {
    pub time: Vec<f64>,
    pub y: Vec<f64>,
    pub pred_before: Vec<f64>,
    pub pred_after: Vec<f64>,
    pub res_before: Vec<f64>,
    pub res_after: Vec<f64>,
    pub windows: Vec<(f64, f64)>,
    pub long_horizon_s: f64,
    pub short_horizon_s: f64,
    /// Per finding: (title, x label, x, before, after).
    pub regime_plots: Vec<RegimePlot>,
}

pub struct RegimePlot {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub x: Vec<f64>,
    pub before: Vec<f64>,
    pub after: Vec<f64>,
}

impl Series {
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        p: &Problem,
        given: &Stage,
        fin: &Stage,
        findings: &[Finding],
        labels: &Labels,
        k_short: usize,
        k_long: usize,
        loc: &Localisation,
        t0: f64,
    ) -> Self {
        let mb = p.stage_model(given);
        let ma = p.stage_model(fin);
        let time: Vec<f64> = (0..p.y.len()).map(|k| t0 + k as f64 * p.ts).collect();
        let pred_before = mb.predict(p.u, p.y, k_long);
        let pred_after = ma.predict(p.u, p.y, k_long);
        let res = |m: &AugmentedModel| -> Vec<f64> {
            let q = m.predict(p.u, p.y, k_short);
            p.y.iter().zip(&q).map(|(a, b)| a - b).collect()
        };
        let res_before = res(&mb);
        let res_after = res(&ma);
        let mut regime_plots = vec![];
        for f in findings {
            regime_plots.push(regime_plot(p, f, labels, (&mb, &ma), (&res_before, &res_after), k_short, &time));
        }
        Series {
            time,
            y: p.y.to_vec(),
            pred_before,
            pred_after,
            res_before,
            res_after,
            windows: loc.windows.iter().map(|w| (w.start_s, w.end_s)).collect(),
            long_horizon_s: k_long as f64 * p.ts,
            short_horizon_s: k_short as f64 * p.ts,
            regime_plots,
        }
    }
}

/// RMS of `e` in bins of `x` (edges); bins with fewer than 5 samples are skipped.
fn binned_rms(x: &[f64], e: &[f64], edges: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let mut c = vec![];
    let mut r = vec![];
    for w in edges.windows(2) {
        let (s, n) = x
            .iter()
            .zip(e)
            .filter(|(v, _)| **v >= w[0] && **v < w[1])
            .fold((0.0, 0usize), |(s, n), (_, e)| (s + e * e, n + 1));
        if n >= 5 {
            c.push(0.5 * (w[0] + w[1]));
            r.push((s / n as f64).sqrt());
        }
    }
    (c, r)
}

fn linspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    (0..=n).map(|i| a + (b - a) * i as f64 / n as f64).collect()
}

fn regime_plot(
    p: &Problem,
    f: &Finding,
    l: &Labels,
    models: (&AugmentedModel, &AugmentedModel),
    (eb, ea): (&[f64], &[f64]),
    k_short: usize,
    time: &[f64],
) -> RegimePlot {
    let mm = |v: Vec<f64>| v.into_iter().map(|x| x * 1e3).collect::<Vec<_>>();
    let rms_label = format!("RMS of the {:.1} s-ahead residual (mm)", k_short as f64 * p.ts);
    let by = |x: &[f64], edges: &[f64], title: &str, xl: &str| {
        let (c, b) = binned_rms(x, eb, edges);
        let (c2, a) = binned_rms(x, ea, edges);
        // Align bins that exist in both.
        let (mut xs, mut bs, mut as_) = (vec![], vec![], vec![]);
        for (i, v) in c.iter().enumerate() {
            if let Some(j) = c2.iter().position(|w| w == v) {
                xs.push(*v);
                bs.push(b[i]);
                as_.push(a[j]);
            }
        }
        RegimePlot {
            title: title.into(),
            x_label: xl.into(),
            y_label: rms_label.clone(),
            x: xs,
            before: mm(bs),
            after: mm(as_),
        }
    };
    match f.effect.as_str() {
        "dead_time" => {
            let ud: Vec<f64> = p.u.iter().map(|&v| p.base.deadzone.apply(v)).collect();
            let idx: Vec<usize> = (50..p.y.len()).collect();
            let one = |m: &AugmentedModel| {
                let q = m.predict(p.u, p.y, 1);
                let e: Vec<f64> = p.y.iter().zip(&q).map(|(a, b)| a - b).collect();
                locate::lag_structure(&e, &ud, &idx, p.ts, p.base.arx.nk)
            };
            let before = one(models.0);
            let after = one(models.1);
            RegimePlot {
                title: "Lag structure: one-step residual vs earlier command changes".into(),
                x_label: "lag (ms)".into(),
                y_label: "correlation ρ".into(),
                x: before.rho.iter().map(|r| r.0 * 1e3).collect(),
                before: before.rho.iter().map(|r| r.1).collect(),
                after: after.rho.iter().map(|r| r.1).collect(),
            }
        }
        "valve_saturation" => {
            let umax = p.ctx.u_absmax.max(0.1);
            by(
                &p.u.iter().map(|v| v.abs()).collect::<Vec<_>>(),
                &linspace(0.0, umax * 1.0001, 12),
                "Residual against command magnitude",
                "|u| (V)",
            )
        }
        "air_compressibility" => {
            let x: Vec<f64> = l.since_start.iter().map(|v| v.min(10.0)).collect();
            by(&x, &linspace(0.0, 1.0, 20), "Residual against time since a start from rest", "time since start (s)")
        }
        // Friction: a reversal must first swing the pressure that holds it.
        "coulomb_friction" | "backlash" => {
            let x: Vec<f64> = l.since_reversal.iter().map(|v| v.min(10.0)).collect();
            by(
                &x,
                &linspace(0.0, 1.0, 20),
                "Residual against time since a velocity reversal",
                "time since reversal (s)",
            )
        }
        "direction_asymmetry" => {
            let vmax = l.vel.iter().fold(0.0f64, |a, v| a.max(v.abs())).max(1e-3);
            let x: Vec<f64> = l.vel.iter().map(|v| v * 1e3).collect();
            by(&x, &linspace(-vmax * 1e3, vmax * 1e3, 16), "Residual against velocity", "velocity (mm/s)")
        }
        "end_stop" => {
            let x: Vec<f64> = p.y.iter().map(|v| v * 1e3).collect();
            by(
                &x,
                &linspace(p.ctx.y_min * 1e3, p.ctx.y_max * 1e3 + 1e-6, 16),
                "Residual against position in the stroke",
                "y (mm)",
            )
        }
        _ => {
            // Time-varying effects: residual RMS in 2 s slices over the recording.
            let t_end = time.last().copied().unwrap_or(0.0) + p.ts;
            by(
                time,
                &linspace(time[0], t_end, ((t_end - time[0]) / 2.0).ceil().max(2.0) as usize),
                "Residual over the recording",
                "time (s)",
            )
        }
    }
}

/// Keep at most `n` points (every k-th) so the inline SVGs stay small.
fn thin(x: &[f64], n: usize) -> Vec<f64> {
    let k = x.len().div_ceil(n).max(1);
    x.iter().step_by(k).copied().collect()
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

/// One colour per role in every chart of the report: the recording, the model as given, the model
/// with the effects found.
const MEASURED: (u8, u8, u8) = (40, 40, 40);
const GIVEN: (u8, u8, u8) = (220, 50, 47);
const AUGMENTED: (u8, u8, u8) = (38, 139, 210);

pub fn html(d: &Diagnosis, s: &Series) -> anyhow::Result<String> {
    let w = 960;
    let h = 360;
    let mm = |v: &[f64]| thin(&v.iter().map(|x| x * 1e3).collect::<Vec<_>>(), 2500);
    let t = thin(&s.time, 2500);
    let (y, pb, pa) = (mm(&s.y), mm(&s.pred_before), mm(&s.pred_after));
    let (rb, ra) = (mm(&s.res_before), mm(&s.res_after));
    let lh = format!("{:.1} s-ahead prediction", s.long_horizon_s);
    let svg1 = Chart::new(&format!("Recording vs model ({lh})"), "time (s)", "y (mm)")
        .line_coloured("measured", &t, &y, MEASURED)
        .line_coloured("model as given", &t, &pb, GIVEN)
        .line_coloured("augmented model", &t, &pa, AUGMENTED)
        .to_svg(w, h)?;
    let svg2 = Chart::new(
        &format!("{:.1} s-ahead residual (located windows shaded)", s.short_horizon_s),
        "time (s)",
        "residual (mm)",
    )
    .line_coloured("model as given", &t, &rb, GIVEN)
    .line_coloured("augmented model", &t, &ra, AUGMENTED)
    .shade(&s.windows)
    .to_svg(w, h)?;
    let mut out = String::new();
    out += "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>EPA diagnosis</title>\n<style>\
body{font-family:sans-serif;max-width:1000px;margin:2em auto;color:#222}table{border-collapse:collapse}\
td,th{border:1px solid #ccc;padding:3px 8px;text-align:right}th{background:#eee}td.l{text-align:left}\
pre{background:#f6f6f6;padding:1em;white-space:pre-wrap}</style></head><body>\n";
    out += "<h1>EPA diagnosis</h1>\n";
    out += &format!(
        "<p>{} samples at Ts = {} s ({:.1} s); measurement noise ≈ {:.3} mm. Augmented model: <code>{}</code>.</p>\n",
        d.recording_samples,
        d.ts,
        d.duration_s,
        d.noise_m * 1e3,
        esc(&d.augmented_model)
    );
    out += &format!("<h2>Summary</h2><pre>{}</pre>\n", esc(&d.summary));
    out += "<h2>Findings</h2>\n";
    if d.findings.is_empty() {
        out += "<p>None: the model explains the recording.</p>\n";
    }
    for (f, rp) in d.findings.iter().zip(&s.regime_plots) {
        out += &format!("<h3>{}. <code>{}</code></h3>\n<p>{}</p>\n<ul>\n", f.rank, f.effect, esc(&f.summary));
        for t in &f.evidence.text {
            out += &format!("<li>{}</li>\n", esc(t));
        }
        out += "</ul>\n<table><tr><th>parameter</th><th>value</th><th>unit</th></tr>\n";
        for p in f.parameters.iter().chain(&f.derived) {
            out += &format!("<tr><td class=l>{}</td><td>{:.6}</td><td class=l>{}</td></tr>\n", p.name, p.value, p.unit);
        }
        out += "</table>\n<p>Held-out fit before → after: ";
        out += &f
            .fit_before
            .iter()
            .zip(&f.fit_after)
            .map(|(b, a)| {
                format!(
                    "{:.1} s ahead {:.1} % → {:.1} % (RMS {:.3} → {:.3} mm)",
                    b.horizon_s,
                    b.nrmse_fit_pct,
                    a.nrmse_fit_pct,
                    b.rms_m * 1e3,
                    a.rms_m * 1e3
                )
            })
            .collect::<Vec<_>>()
            .join("; ");
        out += &format!(
            "; ΔBIC = {:.1}, RMS reduction {:.1} %.</p>\n",
            f.score.delta_bic,
            100.0 * f.score.rel_improvement
        );
        if !rp.x.is_empty() {
            out += &Chart::new(&rp.title, &rp.x_label, &rp.y_label)
                .line_coloured("model as given", &rp.x, &rp.before, GIVEN)
                .line_coloured("with the effect", &rp.x, &rp.after, AUGMENTED)
                .to_svg(w, 320)?;
        }
    }
    out += "<h2>Recording and residual</h2>\n";
    out += &svg1;
    out += &svg2;
    out += "<h2>Where the residual of the given model lies</h2>\n<ul>\n";
    for t in &d.localisation.text {
        out += &format!("<li>{}</li>\n", esc(t));
    }
    out += "</ul>\n<table><tr><th>regime</th><th>samples</th><th>residual energy</th><th>concentration</th></tr>\n";
    for r in &d.localisation.regimes {
        out += &format!(
            "<tr><td class=l>{}</td><td>{:.1} %</td><td>{:.1} %</td><td>{:.2}</td></tr>\n",
            esc(&r.description),
            100.0 * r.sample_share,
            100.0 * r.energy_share,
            r.concentration
        );
    }
    out += "</table>\n<h2>Candidates rejected</h2>\n<table><tr><th>effect</th><th>ΔBIC</th><th>RMS reduction</th><th>reason</th></tr>\n";
    for r in &d.rejected {
        out += &format!(
            "<tr><td class=l>{}</td><td>{:.1}</td><td>{:.1} %</td><td class=l>{}</td></tr>\n",
            r.effect,
            r.score.delta_bic,
            100.0 * r.score.rel_improvement,
            esc(&r.reason)
        );
    }
    out += &format!(
        "</table>\n<h2>Criterion</h2><p>{}</p><p>Split: {}.</p>\n",
        esc(&d.criterion.description),
        esc(&d.criterion.split)
    );
    out += "</body></html>\n";
    Ok(out)
}
