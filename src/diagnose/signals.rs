//! Signal helpers for diagnosis: fit measures, noise level, velocity, effective sample size.

/// NRMSE fit in % (MATLAB `compare`): `100 (1 − ‖y − ŷ‖ / ‖y − ȳ‖)` over the samples `idx`.
pub fn nrmse_fit(y: &[f64], yhat: &[f64], idx: &[usize]) -> f64 {
    if idx.is_empty() {
        return f64::NAN;
    }
    let mean = idx.iter().map(|&i| y[i]).sum::<f64>() / idx.len() as f64;
    let num: f64 = idx.iter().map(|&i| (y[i] - yhat[i]).powi(2)).sum();
    let den: f64 = idx.iter().map(|&i| (y[i] - mean).powi(2)).sum();
    if den <= 0.0 {
        return f64::NAN;
    }
    100.0 * (1.0 - (num / den).sqrt())
}

/// Root mean square of `e` over `idx`.
pub fn rms(e: &[f64], idx: &[usize]) -> f64 {
    if idx.is_empty() {
        return f64::NAN;
    }
    (idx.iter().map(|&i| e[i] * e[i]).sum::<f64>() / idx.len() as f64).sqrt()
}

/// Robust standard deviation of white measurement noise on `y`, from the median absolute second
/// difference (smooth motion contributes little to second differences at small Ts).
pub fn noise_std(y: &[f64]) -> f64 {
    if y.len() < 3 {
        return 0.0;
    }
    let mut d: Vec<f64> = y.windows(3).map(|w| (w[2] - 2.0 * w[1] + w[0]).abs()).collect();
    d.sort_by(f64::total_cmp);
    1.4826 * d[d.len() / 2] / 6f64.sqrt()
}

/// Centred quadratic Savitzky–Golay smoothing over ±`m` samples (unbiased for locally quadratic
/// motion; the ends are left raw).
pub fn savgol(y: &[f64], m: usize) -> Vec<f64> {
    let n = y.len();
    let (mf, den) = (m as f64, ((2 * m + 1) * (4 * m * m + 4 * m - 3)) as f64);
    let w: Vec<f64> = (-(m as isize)..=m as isize)
        .map(|j| (3.0 * (3.0 * mf * mf + 3.0 * mf - 1.0) - 15.0 * (j * j) as f64) / den)
        .collect();
    (0..n)
        .map(|t| if t < m || t + m >= n { y[t] } else { w.iter().enumerate().map(|(i, wi)| wi * y[t + i - m]).sum() })
        .collect()
}

/// Half-width (samples) of the central difference used for the measured velocity.
pub const VELOCITY_HALF_WIDTH: usize = 3;

/// Velocity from position by a central difference over ±`VELOCITY_HALF_WIDTH` samples (one-sided at
/// the ends), m/s.
pub fn velocity(y: &[f64], ts: f64) -> Vec<f64> {
    let n = y.len();
    let m = VELOCITY_HALF_WIDTH;
    (0..n)
        .map(|t| {
            let a = t.saturating_sub(m);
            let b = (t + m).min(n - 1);
            if b > a {
                (y[b] - y[a]) / ((b - a) as f64 * ts)
            } else {
                0.0
            }
        })
        .collect()
}

/// Effective number of independent samples of a residual sequence over `idx` (Kish/Bartlett:
/// `n / (1 + 2 Σ ρ_l)`, the sum truncated at the first non-positive autocorrelation). k-step-ahead
/// residuals overlap, so counting every sample would overstate the evidence.
pub fn effective_samples(e: &[f64], idx: &[usize]) -> f64 {
    let n = idx.len();
    if n < 4 {
        return n as f64;
    }
    // Autocorrelation over index-contiguous runs of idx only.
    let mean = idx.iter().map(|&i| e[i]).sum::<f64>() / n as f64;
    let var = idx.iter().map(|&i| (e[i] - mean).powi(2)).sum::<f64>() / n as f64;
    if var <= 0.0 {
        return n as f64;
    }
    let mut inset = vec![false; e.len()];
    for &i in idx {
        inset[i] = true;
    }
    let mut tau = 1.0;
    for lag in 1..n.min(2000) {
        let (mut s, mut c) = (0.0, 0usize);
        for &i in idx {
            if inset.get(i + lag).copied().unwrap_or(false) {
                s += (e[i] - mean) * (e[i + lag] - mean);
                c += 1;
            }
        }
        if c < 10 {
            break;
        }
        let rho = s / c as f64 / var;
        if rho <= 0.0 {
            break;
        }
        tau += 2.0 * rho;
    }
    (n as f64 / tau).max(1.0)
}

/// Least-squares line `e ≈ a + b t` over idx: (a, b, R²).
pub fn trend(t: &[f64], e: &[f64], idx: &[usize]) -> (f64, f64, f64) {
    let n = idx.len() as f64;
    if n < 3.0 {
        return (0.0, 0.0, 0.0);
    }
    let mt = idx.iter().map(|&i| t[i]).sum::<f64>() / n;
    let me = idx.iter().map(|&i| e[i]).sum::<f64>() / n;
    let stt: f64 = idx.iter().map(|&i| (t[i] - mt).powi(2)).sum();
    let ste: f64 = idx.iter().map(|&i| (t[i] - mt) * (e[i] - me)).sum();
    let see: f64 = idx.iter().map(|&i| (e[i] - me).powi(2)).sum();
    if stt <= 0.0 {
        return (me, 0.0, 0.0);
    }
    let b = ste / stt;
    let r2 = if see > 0.0 { ste * ste / (stt * see) } else { 0.0 };
    (me - b * mt, b, r2)
}

/// The one sinusoid that explains most of a signal's variance about its mean.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sinusoid {
    /// Share of the variance it explains (0…1).
    pub share: f64,
    /// Its frequency (NaN for [`Sinusoid::NONE`]).
    pub hz: f64,
}

impl Sinusoid {
    /// No sinusoid (a constant or too short a signal).
    pub const NONE: Sinusoid = Sinusoid { share: 0.0, hz: f64::NAN };
}

/// The dominant sinusoid of `x` (sampled at `ts`): least squares of one sine and cosine pair on a
/// frequency grid of a quarter of the record's resolution, from two whole periods in the record
/// to a tenth of the sampling rate (of the block-averaged signal, for long ones). Tells a
/// recording that shows one frequency only (a sine test) from one with many (steps): at one
/// frequency every lag reads as a delay.
pub fn dominant_sinusoid(x: &[f64], ts: f64) -> Sinusoid {
    // Long recordings are block-averaged to at most this many samples first (the grid's cost grows
    // with the square of the length): 80 s at 10 ms as they are, 10 minutes at 1 ms in 75-sample
    // blocks, which still resolve up to 1.3 Hz.
    const MAX_SAMPLES: usize = 8000;
    let none = Sinusoid::NONE;
    if !(ts.is_finite() && ts > 0.0) {
        return none;
    }
    let m = x.len().div_ceil(MAX_SAMPLES).max(1);
    let blocks: Vec<f64>;
    let (x, ts) = if m > 1 {
        blocks = x.chunks_exact(m).map(|c| c.iter().sum::<f64>() / m as f64).collect();
        (&blocks[..], ts * m as f64)
    } else {
        (x, ts)
    };
    let n = x.len();
    if n < 8 {
        return none;
    }
    let mean = x.iter().sum::<f64>() / n as f64;
    let d: Vec<f64> = x.iter().map(|v| v - mean).collect();
    let sst: f64 = d.iter().map(|v| v * v).sum();
    // A constant or non-finite signal has no sinusoid to speak of.
    if sst.is_nan() || sst <= 0.0 {
        return none;
    }
    let share_at = |f: f64| {
        // cos/sin of w·k by rotation (exact enough over a recording's length).
        let (sw, cw) = (std::f64::consts::TAU * f * ts).sin_cos();
        let (mut s, mut c) = (0.0f64, 1.0f64);
        let (mut ss, mut cc, mut sc, mut xs, mut xc) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for v in &d {
            ss += s * s;
            cc += c * c;
            sc += s * c;
            xs += v * s;
            xc += v * c;
            (s, c) = (s * cw + c * sw, c * cw - s * sw);
        }
        let det = ss * cc - sc * sc;
        if det > 0.0 {
            ((xs * cc - xc * sc) * xs + (xc * ss - xs * sc) * xc) / det / sst
        } else {
            0.0
        }
    };
    let span = n as f64 * ts;
    let (lo, hi, step) = (2.0 / span, 0.1 / ts, 0.25 / span);
    // Too short a recording for one period, or a non-finite Ts: no grid to search.
    if lo.is_nan() || hi.is_nan() || lo >= hi {
        return none;
    }
    let best_of = |fs: &mut dyn Iterator<Item = f64>| {
        fs.map(|f| Sinusoid { share: share_at(f), hz: f }).fold(none, |b, s| if s.share > b.share { s } else { b })
    };
    let coarse = best_of(&mut (0..).map(|i| lo + i as f64 * step).take_while(|&f| f <= hi));
    if coarse.share <= 0.0 {
        return none;
    }
    // Between grid points a sinusoid loses up to 5 % of its share: refine around the best one.
    let fine = best_of(&mut (-8..=8).map(|i| coarse.hz + i as f64 * step / 8.0).filter(|&f| f >= lo && f <= hi));
    if fine.share > coarse.share {
        fine
    } else {
        coarse
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    #[test]
    fn noise_of_white_noise_on_a_ramp() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let nd = Normal::new(0.0, 2e-4).unwrap();
        let y: Vec<f64> = (0..20000).map(|k| 1e-3 * k as f64 + nd.sample(&mut rng)).collect();
        let s = noise_std(&y);
        assert!((s / 2e-4 - 1.0).abs() < 0.05, "{s}");
    }

    #[test]
    fn effective_samples_of_white_and_of_a_moving_average() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        let nd = Normal::new(0.0, 1.0).unwrap();
        let w: Vec<f64> = (0..20000).map(|_| nd.sample(&mut rng)).collect();
        let idx: Vec<usize> = (0..20000).collect();
        let n_white = effective_samples(&w, &idx);
        assert!(n_white > 15000.0, "{n_white}");
        // MA(9) of white noise: tau = 1 + 2 Σ (10 − l)/10 = 10.
        let ma: Vec<f64> = (0..20000).map(|i: usize| w[i.saturating_sub(9)..=i].iter().sum()).collect();
        let n_ma = effective_samples(&ma, &idx);
        assert!((n_ma / 2000.0 - 1.0).abs() < 0.2, "{n_ma}");
    }

    #[test]
    fn savgol_keeps_quadratics_and_matches_the_tabulated_weights() {
        let y: Vec<f64> = (0..50).map(|k| 0.3 + 0.1 * k as f64 - 0.02 * (k * k) as f64).collect();
        for (a, b) in savgol(&y, 4).iter().zip(&y) {
            assert!((a - b).abs() < 1e-9);
        }
        // m = 3: the classic (−2, 3, 6, 7, 6, 3, −2)/21.
        let mut d = vec![0.0; 7];
        d[3] = 1.0;
        let mut z = vec![0.0; 13];
        z[6] = 1.0;
        let s = savgol(&z, 3);
        let expect = [-2.0, 3.0, 6.0, 7.0, 6.0, 3.0, -2.0];
        for (i, e) in expect.iter().enumerate() {
            assert!((s[3 + i] - e / 21.0).abs() < 1e-12, "{i}");
        }
        let _ = d;
    }

    /// Against the Fourier series: a sine is all fundamental, a square wave 8/π² of its variance
    /// at the fundamental, a triangle 96/π⁴, white noise next to none.
    #[test]
    fn dominant_sinusoid_of_a_sine_a_square_a_triangle_and_noise() {
        // Between the grid's points (a quarter of 1/40 s).
        let (ts, n, hz) = (0.01, 4000, 0.7531);
        let phase = |k: usize| (hz * k as f64 * ts).fract();
        let sine: Vec<f64> = (0..n).map(|k| 0.3 + (std::f64::consts::TAU * phase(k)).sin()).collect();
        let square: Vec<f64> = (0..n).map(|k| if phase(k) < 0.5 { 1.0 } else { -1.0 }).collect();
        let triangle: Vec<f64> = (0..n).map(|k| (4.0 * phase(k) - 2.0).abs() - 1.0).collect();
        let pi2 = std::f64::consts::PI.powi(2);
        for (x, share) in [(&sine, 1.0), (&square, 8.0 / pi2), (&triangle, 96.0 / (pi2 * pi2))] {
            let d = dominant_sinusoid(x, ts);
            assert!((d.share - share).abs() < 0.01, "{d:?} against {share}");
            assert!((d.hz - hz).abs() < 0.002, "{d:?}");
        }
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let nd = Normal::new(0.0, 1.0).unwrap();
        let w: Vec<f64> = (0..n).map(|_| nd.sample(&mut rng)).collect();
        assert!(dominant_sinusoid(&w, ts).share < 0.01);
        assert_eq!(dominant_sinusoid(&[1.0; 100], ts).share, 0.0);
        for none in [dominant_sinusoid(&sine, f64::INFINITY), dominant_sinusoid(&sine[..10], ts)] {
            assert!(none.share == 0.0 && none.hz.is_nan(), "{none:?}");
        }
        // Ten minutes at 1 ms, block-averaged first: the sine is still all of it.
        let long: Vec<f64> = (0..600_000).map(|k| (std::f64::consts::TAU * 0.5 * k as f64 * 1e-3).sin()).collect();
        let d = dominant_sinusoid(&long, 1e-3);
        assert!(d.share > 0.99 && (d.hz - 0.5).abs() < 0.002, "{d:?}");
    }

    #[test]
    fn fit_and_trend_by_hand() {
        let y = [0.0, 1.0, 2.0, 3.0];
        let idx = [0, 1, 2, 3];
        assert!((nrmse_fit(&y, &y, &idx) - 100.0).abs() < 1e-12);
        let mean = [1.5; 4];
        assert!(nrmse_fit(&y, &mean, &idx).abs() < 1e-12);
        let t = [0.0, 1.0, 2.0, 3.0];
        let e = [1.0, 3.0, 5.0, 7.0];
        let (a, b, r2) = trend(&t, &e, &idx);
        assert!((a - 1.0).abs() < 1e-12 && (b - 2.0).abs() < 1e-12 && (r2 - 1.0).abs() < 1e-12);
    }
}
