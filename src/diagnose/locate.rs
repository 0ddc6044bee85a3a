//! Where the residual concentrates: time windows, operating regimes (rest/motion, direction,
//! reversals, breakaway, command magnitude, stroke position, early/late), slow drift, lag structure.

use serde::Serialize;

use super::signals::{trend, velocity};

/// Time after a velocity reversal or a start from rest that counts as "just after" it, s.
pub const EVENT_WINDOW_S: f64 = 0.15;

/// Per-sample operating-regime labels derived from the measured position.
#[derive(Clone, Debug)]
pub struct Labels {
    pub vel: Vec<f64>,
    pub v_rest: f64,
    pub moving: Vec<bool>,
    /// Direction of motion: +1 extending, −1 retracting, 0 at rest.
    pub dir: Vec<i8>,
    /// Time since the last velocity reversal (motion in the direction opposite to the previous motion), s.
    pub since_reversal: Vec<f64>,
    /// Time since motion started from rest, s.
    pub since_start: Vec<f64>,
}

/// Velocity threshold for "at rest": above the velocity noise of the central difference.
pub fn rest_velocity(noise: f64, ts: f64) -> f64 {
    let m = super::signals::VELOCITY_HALF_WIDTH as f64;
    let v_noise = noise * std::f64::consts::SQRT_2 / (2.0 * m * ts);
    (5.0 * v_noise).max(0.003)
}

pub fn labels(y: &[f64], ts: f64, noise: f64) -> Labels {
    let vel = velocity(y, ts);
    let v_rest = rest_velocity(noise, ts);
    let moving: Vec<bool> = vel.iter().map(|v| v.abs() > v_rest).collect();
    let dir: Vec<i8> = vel
        .iter()
        .zip(&moving)
        .map(|(v, &m)| {
            if !m {
                0
            } else if *v > 0.0 {
                1
            } else {
                -1
            }
        })
        .collect();
    let n = y.len();
    let mut since_reversal = vec![f64::INFINITY; n];
    let mut since_start = vec![f64::INFINITY; n];
    let (mut last_dir, mut t_rev, mut t_start) = (0i8, f64::NEG_INFINITY, f64::NEG_INFINITY);
    let mut rest_run = usize::MAX / 2;
    for t in 0..n {
        let tt = t as f64 * ts;
        if dir[t] != 0 {
            if last_dir != 0 && dir[t] != last_dir {
                t_rev = tt;
            }
            // A start: motion after at least 50 ms at rest.
            if rest_run as f64 * ts >= 0.05 {
                t_start = tt;
            }
            last_dir = dir[t];
            rest_run = 0;
        } else {
            rest_run += 1;
        }
        since_reversal[t] = tt - t_rev;
        since_start[t] = tt - t_start;
    }
    Labels { vel, v_rest, moving, dir, since_reversal, since_start }
}

/// One operating regime as a sample mask.
pub struct Regime {
    pub name: &'static str,
    pub description: String,
    pub mask: Vec<bool>,
}

pub fn regimes(l: &Labels, u: &[f64], y: &[f64], ts: f64) -> Vec<Regime> {
    let n = y.len();
    let umax = u.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let (ymin, ymax) = y.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
    let span = (ymax - ymin).max(1e-9);
    let ms = EVENT_WINDOW_S * 1e3;
    let third = n as f64 * ts / 3.0;
    let mk = |name, description: String, f: &dyn Fn(usize) -> bool| Regime {
        name,
        description,
        mask: (0..n).map(f).collect(),
    };
    vec![
        mk("rest", format!("at rest (|velocity| ≤ {:.1} mm/s)", l.v_rest * 1e3), &|t| !l.moving[t]),
        mk("motion", "in motion".into(), &|t| l.moving[t]),
        mk("extending", "extending (velocity > 0)".into(), &|t| l.dir[t] > 0),
        mk("retracting", "retracting (velocity < 0)".into(), &|t| l.dir[t] < 0),
        mk("after_reversal", format!("within {ms:.0} ms after velocity reversals"), &|t| {
            l.since_reversal[t] <= EVENT_WINDOW_S
        }),
        mk("after_start", format!("within {ms:.0} ms after starts from rest (breakaway)"), &|t| {
            l.since_start[t] <= EVENT_WINDOW_S
        }),
        mk("high_command", format!("at high command (|u| ≥ {:.2} V, 80 % of the largest)", 0.8 * umax), &|t| {
            u[t].abs() >= 0.8 * umax && umax > 0.0
        }),
        mk(
            "stroke_ends",
            format!("near the stroke ends (outer 10 % of {:.1}–{:.1} mm)", ymin * 1e3, ymax * 1e3),
            &|t| y[t] <= ymin + 0.1 * span || y[t] >= ymax - 0.1 * span,
        ),
        mk("first_third", format!("in the first third (t < {third:.1} s)"), &|t| (t as f64 * ts) < third),
        mk("last_third", format!("in the last third (t ≥ {:.1} s)", 2.0 * third), &|t| {
            (t as f64 * ts) >= 2.0 * third
        }),
    ]
}

/// Share of samples and of energy of a regime.
#[derive(Clone, Debug, Serialize)]
pub struct RegimeStat {
    pub name: String,
    pub description: String,
    pub sample_share: f64,
    pub energy_share: f64,
    /// energy_share / sample_share: > 1 means the residual concentrates there.
    pub concentration: f64,
}

/// Statistics of `energy` (per-sample, ≥ 0) over regimes, on the samples `idx`.
pub fn regime_stats(regs: &[Regime], energy: &[f64], idx: &[usize]) -> Vec<RegimeStat> {
    let total: f64 = idx.iter().map(|&i| energy[i]).sum();
    regs.iter()
        .map(|r| {
            let ns = idx.iter().filter(|&&i| r.mask[i]).count();
            let es: f64 = idx.iter().filter(|&&i| r.mask[i]).map(|&i| energy[i]).sum();
            let sample_share = ns as f64 / idx.len().max(1) as f64;
            let energy_share = if total > 0.0 { es / total } else { 0.0 };
            RegimeStat {
                name: r.name.into(),
                description: r.description.clone(),
                sample_share,
                energy_share,
                concentration: if sample_share > 0.0 { energy_share / sample_share } else { 0.0 },
            }
        })
        .collect()
}

#[derive(Clone, Debug, Serialize)]
pub struct Window {
    pub start_s: f64,
    pub end_s: f64,
    pub energy_share: f64,
}

/// Time windows where the (0.2 s-smoothed) residual energy exceeds twice its mean; the largest
/// first. `t0` is the recording's first time stamp.
pub fn windows(energy: &[f64], idx: &[usize], ts: f64, t0: f64) -> Vec<Window> {
    let n = energy.len();
    let mut e = vec![0.0; n];
    for &i in idx {
        e[i] = energy[i];
    }
    let total: f64 = e.iter().sum();
    if total <= 0.0 || n == 0 {
        return vec![];
    }
    let half = ((0.1 / ts).round() as usize).max(1);
    let mut csum = vec![0.0; n + 1];
    for i in 0..n {
        csum[i + 1] = csum[i] + e[i];
    }
    let smooth: Vec<f64> = (0..n)
        .map(|i| {
            let a = i.saturating_sub(half);
            let b = (i + half + 1).min(n);
            (csum[b] - csum[a]) / (b - a) as f64
        })
        .collect();
    let thr = 2.0 * total / idx.len().max(1) as f64;
    let mut spans: Vec<(usize, usize)> = vec![];
    let mut i = 0;
    while i < n {
        if smooth[i] > thr {
            let s = i;
            while i < n && smooth[i] > thr {
                i += 1;
            }
            match spans.last_mut() {
                Some(last) if (s - last.1) as f64 * ts < 0.1 => last.1 = i,
                _ => spans.push((s, i)),
            }
        } else {
            i += 1;
        }
    }
    let mut w: Vec<Window> = spans
        .into_iter()
        .map(|(a, b)| Window {
            start_s: t0 + a as f64 * ts,
            end_s: t0 + b as f64 * ts,
            energy_share: (csum[b] - csum[a]) / total,
        })
        .collect();
    w.sort_by(|a, b| b.energy_share.total_cmp(&a.energy_share));
    w
}

/// Slow drift of the residual over the recording.
#[derive(Clone, Debug, Serialize)]
pub struct Drift {
    /// Slope of the residual against time, m/s.
    pub slope_m_s: f64,
    pub r2: f64,
    /// Change of the fitted line over the recording, m.
    pub change_m: f64,
}

pub fn drift(e: &[f64], idx: &[usize], ts: f64) -> Drift {
    let t: Vec<f64> = (0..e.len()).map(|k| k as f64 * ts).collect();
    let (_, b, r2) = trend(&t, e, idx);
    let span = idx.last().zip(idx.first()).map_or(0.0, |(l, f)| (l - f) as f64 * ts);
    Drift { slope_m_s: b, r2, change_m: b * span }
}

/// Cross-correlation of the one-step residual with earlier changes of the model's dead-zone output.
#[derive(Clone, Debug, Serialize)]
pub struct LagStructure {
    /// The model's own input delay nk·Ts, s.
    pub model_delay_s: f64,
    /// Lag (s) of the largest |ρ|.
    pub peak_lag_s: f64,
    pub peak_rho: f64,
    /// (lag s, ρ) for lags 0 … 0.3 s.
    pub rho: Vec<(f64, f64)>,
}

pub fn lag_structure(e1: &[f64], ud: &[f64], idx: &[usize], ts: f64, nk: usize) -> LagStructure {
    let du: Vec<f64> = std::iter::once(0.0).chain(ud.windows(2).map(|w| w[1] - w[0])).collect();
    let max_lag = ((0.3 / ts).round() as usize).max(2);
    let idx: Vec<usize> = idx.iter().copied().filter(|&i| i >= max_lag).collect();
    let me = idx.iter().map(|&i| e1[i]).sum::<f64>() / idx.len().max(1) as f64;
    let se = idx.iter().map(|&i| (e1[i] - me).powi(2)).sum::<f64>().sqrt();
    let mut rho = vec![];
    for l in 0..=max_lag {
        let md = idx.iter().map(|&i| du[i - l]).sum::<f64>() / idx.len().max(1) as f64;
        let sd = idx.iter().map(|&i| (du[i - l] - md).powi(2)).sum::<f64>().sqrt();
        let c: f64 = idx.iter().map(|&i| (e1[i] - me) * (du[i - l] - md)).sum();
        rho.push((l as f64 * ts, if se > 0.0 && sd > 0.0 { c / (se * sd) } else { 0.0 }));
    }
    let &(peak_lag_s, peak_rho) = rho.iter().max_by(|a, b| a.1.abs().total_cmp(&b.1.abs())).unwrap_or(&(0.0, 0.0));
    LagStructure { model_delay_s: nk as f64 * ts, peak_lag_s, peak_rho, rho }
}

/// Plain-words percentage.
pub fn pct(x: f64) -> String {
    format!("{:.0} %", 100.0 * x)
}

/// The sentence for a regime: "62 % of the residual energy lies within 150 ms after velocity
/// reversals, which are 8 % of the samples".
pub fn regime_sentence(what: &str, s: &RegimeStat) -> String {
    format!(
        "{} of the {what} lies {}, which are {} of the samples",
        pct(s.energy_share),
        s.description,
        pct(s.sample_share)
    )
}

/// The regimes where `stats` concentrate most (concentration ≥ `min_conc`, at least 10 % of energy).
pub fn concentrated(stats: &[RegimeStat], min_conc: f64) -> Vec<&RegimeStat> {
    let mut v: Vec<&RegimeStat> = stats
        .iter()
        .filter(|s| {
            s.concentration >= min_conc && s.energy_share >= 0.1 && s.sample_share > 0.0 && s.sample_share < 0.9
        })
        .collect();
    v.sort_by(|a, b| b.concentration.total_cmp(&a.concentration));
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_find_reversals_and_starts() {
        let ts = 0.01;
        // rest 1 s, up 1 s, down 1 s, rest 1 s, up 1 s.
        let mut y = vec![0.0; 100];
        let mut v = 0.0;
        for k in 0..400 {
            let vel = match k / 100 {
                0 => 0.1,
                1 => -0.1,
                2 => 0.0,
                _ => 0.1,
            };
            v += vel * ts;
            y.push(v);
        }
        let l = labels(&y, ts, 1e-6);
        assert!(!l.moving[50] && l.moving[150] && l.dir[150] == 1 && l.dir[250] == -1);
        // Reversal at ≈ 2.0 s (k = 200), start at ≈ 1.0 s and ≈ 4.0 s.
        assert!(l.since_reversal[210] < 0.15 && l.since_reversal[190] > 0.5);
        assert!(l.since_start[105] < 0.15 && l.since_start[405] < 0.15 && l.since_start[250] > 1.0);
    }

    #[test]
    fn windows_find_the_burst() {
        let ts = 0.01;
        let mut e = vec![1e-8; 1000];
        for v in e.iter_mut().skip(300).take(30) {
            *v = 1e-4;
        }
        let idx: Vec<usize> = (0..1000).collect();
        let w = windows(&e, &idx, ts, 10.0);
        assert!(!w.is_empty());
        assert!(w[0].start_s <= 13.0 && w[0].end_s >= 13.3 && w[0].energy_share > 0.95, "{:?}", w[0]);
    }

    #[test]
    fn lag_structure_finds_a_delay() {
        let ts = 0.01;
        // Residual = change of ud 5 samples ago.
        let ud: Vec<f64> = (0..2000).map(|k| ((k * 7919) % 101) as f64 / 101.0).collect();
        let mut e1 = vec![0.0; 2000];
        for k in 6..2000 {
            e1[k] = ud[k - 5] - ud[k - 6];
        }
        let idx: Vec<usize> = (0..2000).collect();
        let l = lag_structure(&e1, &ud, &idx, ts, 1);
        assert!((l.peak_lag_s - 0.05).abs() < 1e-12 && l.peak_rho > 0.99, "{l:?}");
    }
}
