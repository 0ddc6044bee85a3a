//! Step-response figures with MATLAB `stepinfo` conventions (DESIGN.md §2), which the paper's
//! tables follow. Everything is normalised by the step's own amplitude `y_f − y₀`, so negative
//! steps work the same way as positive ones.

use serde::{Deserialize, Serialize};

use super::ControlError;

/// Step-response figures (MATLAB `stepinfo` conventions, DESIGN.md §2). Times are measured from
/// the step. A figure that is undefined (no movement, never reaches 90 %, not settled by the end of
/// the window) is NaN.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StepMetrics {
    /// 10 → 90 % of `y_f − y₀`, s (linear interpolation between samples).
    pub rise_s: f64,
    /// Time until `|y − y_f|` stays within 2 % of `|y_f − y₀|`, s.
    pub settling_s: f64,
    /// `|r − y_f|` in mm.
    pub sse_mm: f64,
    /// Peak beyond `y_f` in the direction of the step, % of `y_f − y₀` (0 if none).
    pub overshoot_pct: f64,
    /// The extreme value in the direction of the step (m), and when it occurs after the step (s).
    pub peak: f64,
    pub peak_s: f64,
    /// `y₀` (value at the step) and `y_f` (mean over the last 10 % of the window), m.
    pub y_initial: f64,
    pub y_final: f64,
}

/// Fraction of the window, at its end, averaged for the final value.
pub const FINAL_VALUE_FRACTION: f64 = 0.1;
/// Settling band, fraction of `|y_f − y₀|`.
pub const SETTLING_BAND: f64 = 0.02;

/// Figures of the step at `t_step` (s) towards `r_final` (m), from samples `time` (s), `y` (m).
/// y₀ is the sample at `t_step` (the last one at or before it: the plant has not responded yet);
/// the window is from there to the end.
pub fn step_metrics(time: &[f64], y: &[f64], r_final: f64, t_step: f64) -> Result<StepMetrics, ControlError> {
    let bad = |m: String| Err(ControlError::Spec(format!("step metrics: {m}")));
    if time.len() != y.len() {
        return bad(format!("time has {} samples but y has {}", time.len(), y.len()));
    }
    if time.iter().chain(y).chain([&r_final, &t_step]).any(|v| !v.is_finite()) {
        return bad("a time, output, reference or step time is not finite".into());
    }
    if time.windows(2).any(|w| w[1] <= w[0]) {
        return bad("time is not increasing".into());
    }
    let tol = if time.len() >= 2 { 1e-6 * (time[1] - time[0]) } else { 0.0 };
    let k0 = time.iter().rposition(|&t| t <= t_step + tol).unwrap_or(0);
    let n = time.len();
    if n < k0 + 3 {
        return bad(format!("only {} samples after the step at t = {t_step} s; need at least 3", n.saturating_sub(k0)));
    }
    let y0 = y[k0];
    let nw = n - k0;
    let tail = ((FINAL_VALUE_FRACTION * nw as f64).ceil() as usize).clamp(1, nw);
    let yf = y[n - tail..].iter().sum::<f64>() / tail as f64;
    let delta = yf - y0;
    let sse_mm = (r_final - yf).abs() * 1e3;
    let ts = &time[k0..];
    let ys = &y[k0..];

    // Peak in the direction of the step (for delta = 0: the largest excursion upwards).
    let dir = if delta < 0.0 { -1.0 } else { 1.0 };
    let (ipk, _) =
        ys.iter()
            .enumerate()
            .fold((0, f64::NEG_INFINITY), |(bi, bv), (i, &v)| if dir * v > bv { (i, dir * v) } else { (bi, bv) });
    let peak = ys[ipk];
    let peak_s = ts[ipk] - t_step;

    if delta == 0.0 {
        let nan = f64::NAN;
        return Ok(StepMetrics {
            rise_s: nan,
            settling_s: nan,
            sse_mm,
            overshoot_pct: 0.0,
            peak,
            peak_s,
            y_initial: y0,
            y_final: yf,
        });
    }
    let s: Vec<f64> = ys.iter().map(|v| (v - y0) / delta).collect();
    let overshoot_pct = ((peak - y0) / delta - 1.0).max(0.0) * 100.0;
    let rise_s = match (first_crossing(ts, &s, 0.1), first_crossing(ts, &s, 0.9)) {
        (Some(a), Some(b)) => b - a,
        _ => f64::NAN,
    };
    let band = SETTLING_BAND * delta.abs();
    let settling_s = match ys.iter().rposition(|v| (v - yf).abs() > band) {
        None => 0.0,
        Some(i) if i + 1 == ys.len() => f64::NAN,
        Some(i) => {
            // The output leaves the band for the last time between samples i and i+1: interpolate
            // where it crosses the band edge it was outside of.
            let edge = yf + band * (ys[i] - yf).signum();
            let frac = (edge - ys[i]) / (ys[i + 1] - ys[i]);
            ts[i] + frac.clamp(0.0, 1.0) * (ts[i + 1] - ts[i]) - t_step
        }
    };
    Ok(StepMetrics { rise_s, settling_s, sse_mm, overshoot_pct, peak, peak_s, y_initial: y0, y_final: yf })
}

/// First time the normalised response `s` reaches `level` (upwards), interpolated linearly.
fn first_crossing(t: &[f64], s: &[f64], level: f64) -> Option<f64> {
    let k = s.iter().position(|&v| v >= level)?;
    if k == 0 {
        return Some(t[0]);
    }
    let frac = (level - s[k - 1]) / (s[k] - s[k - 1]);
    Some(t[k - 1] + frac * (t[k] - t[k - 1]))
}
