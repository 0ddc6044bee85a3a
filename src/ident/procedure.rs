//! The identification procedure (paper section 2, DESIGN.md §2): separable least squares.
//!
//! 1. Checks: the input must vary (excitation) and reach both sides of zero, the output must move.
//! 2. Samples within `margin` of an end stop (or beyond) are rejected: at a stop the piston does not
//!    follow the valve and the model does not hold. A regression row is used only when its target and
//!    every lagged value in it are accepted samples.
//! 3. Split: rows before `fit_fraction · N` fit the model; the fit figures are computed on the
//!    held-out tail only (`FitFigures::on_validation_data = true`).
//! 4. PSO over the three free dead-zone parameters `(b_l, b_r, α)` with `m_l = 1 − α`, `m_r = 1 + α`
//!    (so `(m_l + m_r)/2 = 1`, the gain lives in B); for each candidate the ARX is fitted by least
//!    squares on `u_d = DZ(u)` ([`super::separable`]) and the cost is its one-step (default) or k-step
//!    prediction mean squared error on the fitting rows.
//! 5. At the best dead-zone a final RLS pass (λ = 1, `P₀ = δI`, on column-scaled regressors) gives
//!    the ARX; it is checked against batch least squares by QR on the explicit regressor.
//!
//! Orders default to na = 3, nb = 1, nk = 1. The linearised valve–cylinder is an integrator in
//! series with the pneumatic spring–mass resonance (chamber air stiffness against the moving mass):
//! three poles, one at z = 1 (held there by default: [`IdentConfig::integrator`]), and no finite
//! zeros. One B coefficient is enough (the ZOH sampling
//! zeros are small at Ts = 10 ms, and a fitted second coefficient tends to put a zero outside the
//! unit circle, which pole placement can only work around); nk = 1 because the sampled plant has no
//! direct feedthrough and the spool lag (~4 ms) is below Ts. On the virtual rig at 8.2 kg this gives
//! ≈ 90 % 50-step fit on held-out data where na = 2 gives ≈ 82 %, and larger orders gain nothing.
//!
//! The ARX acts on deviations from `y0 = y[0]` of the recording (see [`crate::model::Hammerstein`]),
//! so `Hammerstein::predict` on the same recording reproduces the figures reported here. With
//! [`IdentConfig::integrator`] (the default) A(1) = 0 and y0 drops out.

use nalgebra::{DMatrix, DVector};

use crate::model::{DeadZone, FitFigures, Hammerstein, ModelFile};
use crate::recording::Recording;

use super::fit::{free_run_from, nrmse_fit};
use super::pso::{minimise, PsoConfig, PsoResult};
use super::rls::{lstsq, Rls};
use super::separable::DzRegression;
use super::IdentError;

/// Lowest fit figure reported, % (a diverging prediction is reported as this).
pub const FIT_FLOOR: f64 = -1e6;

/// Search box of the three free dead-zone parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DeadZoneBounds {
    /// Range of the left break point b_l, V (within ≤ 0).
    pub b_l: (f64, f64),
    /// Range of the right break point b_r, V (within ≥ 0).
    pub b_r: (f64, f64),
    /// Range of the slope asymmetry α: `m_l = 1 − α`, `m_r = 1 + α` (within (−1, 1)).
    pub asymmetry: (f64, f64),
}

impl Default for DeadZoneBounds {
    /// Break points up to half the ±5 V command range; slope ratio m_r/m_l between 1/4 and 4.
    fn default() -> Self {
        DeadZoneBounds { b_l: (-2.5, 0.0), b_r: (0.0, 2.5), asymmetry: (-0.6, 0.6) }
    }
}

/// End stops of the stroke (m) and how close to them a sample is rejected.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EndStops {
    pub lower: f64,
    pub upper: f64,
    pub margin: f64,
}

impl Default for EndStops {
    /// The rig's 500 mm cylinder, rejecting within 5 mm of a stop.
    fn default() -> Self {
        EndStops { lower: 0.0, upper: 0.5, margin: 0.005 }
    }
}

impl EndStops {
    fn accepts(&self, y: f64) -> bool {
        y > self.lower + self.margin && y < self.upper - self.margin
    }
}

/// What the PSO minimises for each dead-zone candidate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PredictionCost {
    /// One-step prediction MSE of the least-squares ARX (cheap: read off the normal equations).
    OneStep,
    /// k-step-ahead prediction MSE of the least-squares ARX (one prediction pass per candidate).
    KStep(usize),
}

#[derive(Clone, Debug)]
pub struct IdentConfig {
    pub na: usize,
    pub nb: usize,
    pub nk: usize,
    pub pso: PsoConfig,
    pub bounds: DeadZoneBounds,
    pub cost: PredictionCost,
    /// Fraction of the recording (from its start) used for fitting; the rest is the validation tail.
    pub fit_fraction: f64,
    /// Horizon of the k-step fit figure, samples (50 = 0.5 s at Ts = 0.01 s).
    pub k_step_horizon: usize,
    /// `None` disables end-stop rejection.
    pub end_stops: Option<EndStops>,
    /// δ of the final RLS pass (on regressors scaled to unit rms).
    pub rls_delta: f64,
    /// Forgetting factor λ ∈ (0, 1] of the final RLS pass (DESIGN.md §2; default 1). Below 1 the
    /// ARX weights the fitting rows by λ^(age), a memory of about 1/(1 − λ) samples, so a rig
    /// that changed during the recording is identified as it ended. The dead-zone search stays
    /// unweighted; the reference the RLS is checked against is least squares with the same weights.
    pub rls_lambda: f64,
    /// Identify an integrator, A(1) = 0: the cylinder's position integrates its velocity (the
    /// default). `false` fits A freely about the first sample `y[0]`, as MATLAB's `arx` and the
    /// paper do; on a cylinder its small A(1) ≠ 0 makes H ≠ G(1), so the loop settles off target by
    /// about A(1)F(1)/T(1) of the absolute position (see [`super::separable`]). Use it for a plant
    /// with a spring (a return spring, a load on a lever), whose A(1) is really not 0.
    pub integrator: bool,
}

impl Default for IdentConfig {
    fn default() -> Self {
        IdentConfig {
            na: 3,
            nb: 1,
            nk: 1,
            // The one-step cost takes 2–6 µs per candidate: a parallel swarm of 30 spends more on
            // synchronisation than it saves (measured in benches/ident.rs). Turn it on for the
            // k-step cost. Results are identical either way.
            pso: PsoConfig { parallel: false, ..PsoConfig::default() },
            bounds: DeadZoneBounds::default(),
            cost: PredictionCost::OneStep,
            fit_fraction: 0.7,
            k_step_horizon: 50,
            end_stops: Some(EndStops::default()),
            rls_delta: 1e8,
            rls_lambda: 1.0,
            integrator: true,
        }
    }
}

/// The identified model and how it was obtained.
#[derive(Clone, Debug)]
pub struct Identification {
    pub model: Hammerstein,
    /// Sample period, s.
    pub ts: f64,
    /// Operating point of the ARX (= `y[0]` of the recording), m.
    pub y0: f64,
    /// Figures on the held-out tail.
    pub fit: FitFigures,
    /// The PSO run over (b_l, b_r, α).
    pub pso: PsoResult,
    /// One-step mean squared equation error at the chosen dead-zone on the fitting rows, m².
    pub one_step_mse: f64,
    /// `‖θ_RLS − θ_LS‖ / ‖θ_LS‖` on the scaled regressors (final RLS pass vs QR least squares).
    pub rls_ls_rel_diff: f64,
    /// Samples `0..fit_end` fit the model; `fit_end..N` is the validation tail.
    pub fit_end: usize,
    pub n_samples: usize,
    /// Samples rejected near the end stops (whole recording).
    pub rejected_samples: usize,
    /// Remarks worth showing to a user (what was rejected, fallbacks taken).
    pub notes: Vec<String>,
    /// A(1) was held at 0 ([`IdentConfig::integrator`]).
    pub integrator: bool,
}

impl Identification {
    /// The model document, with fit figures and a provenance line.
    pub fn model_file(&self, source: &str) -> ModelFile {
        let mut f = ModelFile::new(&self.model, self.ts);
        f.fit = Some(self.fit.clone());
        let arx = if self.integrator { "least-squares ARX with A(1) = 0 (an integrator)" } else { "least-squares ARX" };
        f.source = Some(format!(
            "{source}; identified by epa ident (PSO over the dead-zone + {arx}, final RLS); \
             fitted on samples 0..{} of {}, figures on the held-out tail {}..{}; {} samples rejected near the end stops",
            self.fit_end, self.n_samples, self.fit_end, self.n_samples, self.rejected_samples
        ));
        f
    }
}

/// Identify from a recording (uses its `u`, `y` and sample period).
pub fn identify(rec: &Recording, cfg: &IdentConfig) -> Result<Identification, IdentError> {
    identify_signals(&rec.u, &rec.y, sample_period(&rec.time), cfg)
}

/// The mean sample period `(t_N − t_0)/(N − 1)`, rounded to 10 significant digits so that time
/// stamps written as `k·0.01` give `0.01`, not `0.009999999999999787`.
fn sample_period(time: &[f64]) -> f64 {
    if time.len() < 2 {
        return f64::NAN;
    }
    let ts = (time[time.len() - 1] - time[0]) / (time.len() - 1) as f64;
    format!("{ts:.9e}").parse().unwrap_or(ts)
}

fn validate(cfg: &IdentConfig) -> Result<(), IdentError> {
    let cerr = |m: String| Err(IdentError::Config(m));
    use crate::model::{MAX_DELAY, MAX_ORDER};
    let orders = (1..=MAX_ORDER).contains(&cfg.na) && (1..=MAX_ORDER).contains(&cfg.nb);
    if !orders || !(1..=MAX_DELAY).contains(&cfg.nk) {
        return cerr(format!(
            "orders must satisfy 1 ≤ na ≤ {MAX_ORDER}, 1 ≤ nb ≤ {MAX_ORDER}, 1 ≤ nk ≤ {MAX_DELAY} (got na = {}, nb = {}, \
             nk = {})",
            cfg.na, cfg.nb, cfg.nk
        ));
    }
    if !(cfg.fit_fraction >= 0.2 && cfg.fit_fraction <= 0.95) {
        return cerr(format!(
            "fit fraction must be in [0.2, 0.95] to leave a validation tail (got {})",
            cfg.fit_fraction
        ));
    }
    if cfg.k_step_horizon < 1 {
        return cerr("k-step horizon must be at least 1 sample".into());
    }
    if let PredictionCost::KStep(0) = cfg.cost {
        return cerr("k-step cost horizon must be at least 1 sample".into());
    }
    let b = &cfg.bounds;
    let ok = |(lo, hi): (f64, f64)| lo.is_finite() && hi.is_finite() && lo < hi;
    if !(ok(b.b_l)
        && ok(b.b_r)
        && ok(b.asymmetry)
        && b.b_l.1 <= 0.0
        && b.b_r.0 >= 0.0
        && b.asymmetry.0 > -1.0
        && b.asymmetry.1 < 1.0)
    {
        return cerr(format!("dead-zone bounds must satisfy b_l ≤ 0 ≤ b_r and −1 < α < 1 with lo < hi (got {b:?})"));
    }
    if let Some(s) = cfg.end_stops {
        if !(s.lower.is_finite() && s.upper.is_finite() && s.margin >= 0.0 && s.lower + 2.0 * s.margin < s.upper) {
            return cerr(format!(
                "end stops must be finite with lower + 2·margin < upper (got lower {} m, upper {} m, margin {} m)",
                s.lower, s.upper, s.margin
            ));
        }
    }
    if !(cfg.rls_delta > 0.0 && cfg.rls_delta.is_finite()) {
        return cerr(format!("RLS δ must be positive (got {})", cfg.rls_delta));
    }
    if !(cfg.rls_lambda > 0.0 && cfg.rls_lambda <= 1.0) {
        return cerr(format!("RLS forgetting factor λ must be in (0, 1] (got {})", cfg.rls_lambda));
    }
    Ok(())
}

fn dead_zone(x: &[f64]) -> DeadZone {
    DeadZone { b_l: x[0], b_r: x[1], m_l: 1.0 - x[2], m_r: 1.0 + x[2] }
}

/// `ok[t]` ⇔ every sample in `t−span..=t` is accepted (false for `t < span`).
fn windows_ok(good: &[bool], span: usize) -> Vec<bool> {
    let mut bad_run = 0usize; // samples since the last rejected one, inclusive count of good
    let mut ok = vec![false; good.len()];
    for (t, &g) in good.iter().enumerate() {
        bad_run = if g { bad_run + 1 } else { 0 };
        ok[t] = t >= span && bad_run > span;
    }
    ok
}

/// Identify from sampled signals `u` (V) and `y` (m) at period `ts` (s).
pub fn identify_signals(u: &[f64], y: &[f64], ts: f64, cfg: &IdentConfig) -> Result<Identification, IdentError> {
    validate(cfg)?;
    let data = |m: String| Err(IdentError::Data(m));
    let n = u.len();
    if y.len() != n {
        return data(format!("u has {n} samples but y has {}", y.len()));
    }
    if !(ts > 0.0 && ts.is_finite()) {
        return data(format!("sample period must be positive (got {ts})"));
    }
    if let Some(i) = u.iter().chain(y).position(|v| !v.is_finite()) {
        return data(format!("non-finite value at sample {}", i % n.max(1)));
    }
    let first = DzRegression::first_row(cfg.na, cfg.nb, cfg.nk);
    let min_rows = (20 * (cfg.na + cfg.nb)).max(200);
    if n < first + min_rows {
        return data(format!("too short for identification: {n} samples, at least {} needed", first + min_rows));
    }
    let cost_k = match cfg.cost {
        PredictionCost::KStep(k) => k,
        PredictionCost::OneStep => 1,
    };
    if cfg.k_step_horizon >= n || cost_k >= n {
        return Err(IdentError::Config(format!(
            "a prediction horizon of {} samples is not shorter than the recording ({n} samples)",
            cfg.k_step_horizon.max(cost_k)
        )));
    }
    let (umin, umax) = u.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
    if umax - umin <= 1e-9 * umax.abs().max(umin.abs()).max(1.0) {
        return data(format!(
            "no excitation: the input u is constant ({umin} V); identification needs a varying valve command"
        ));
    }
    if !(umin < 0.0 && umax > 0.0) {
        return data(format!(
            "the input u stays on one side of zero ({umin} … {umax} V): both sides of the dead-zone must be excited"
        ));
    }
    let (ymin, ymax) = y.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
    if ymax - ymin <= 1e-9 {
        return data(format!("no motion: the output y is constant ({ymin} m), nothing to identify"));
    }

    let good: Vec<bool> = match cfg.end_stops {
        Some(s) => y.iter().map(|&v| s.accepts(v)).collect(),
        None => vec![true; n],
    };
    let rejected = good.iter().filter(|g| !**g).count();
    let mut notes = Vec::new();
    if rejected > 0 {
        let s = cfg.end_stops.expect("rejection implies end stops");
        notes.push(format!(
            "{rejected} of {n} samples rejected within {} mm of the end stops [{} m, {} m]",
            s.margin * 1e3,
            s.lower,
            s.upper
        ));
    }
    let row_ok = windows_ok(&good, first);
    let fit_end = ((cfg.fit_fraction * n as f64).round() as usize).clamp(first + 1, n - 1);
    let fit_rows: Vec<usize> = (first..fit_end).filter(|&t| row_ok[t]).collect();
    if fit_rows.len() < min_rows {
        return data(format!(
            "too short for identification: {} usable samples in the fitting part (0..{fit_end} of {n}, after rejecting \
             samples near the end stops), at least {min_rows} needed",
            fit_rows.len()
        ));
    }
    let y0 = y[0];
    let reg = DzRegression::new(u, y, y0, fit_rows.clone(), cfg.na, cfg.nb, cfg.nk)?.integrating(cfg.integrator);
    let m_rows = fit_rows.len() as f64;
    if fit_rows.iter().all(|&t| y[t] == y[t - 1]) {
        return data("no motion in the usable fitting samples: y does not change".into());
    }

    // Rows whose k-step window is entirely accepted, for the k-step cost and figure.
    let kstep_rows = |k: usize, range: std::ops::Range<usize>| -> Vec<usize> {
        let ok = windows_ok(&good, first + k);
        range.filter(|&t| ok[t]).collect()
    };
    let cost_rows = match cfg.cost {
        PredictionCost::KStep(k) => kstep_rows(k, first..fit_end),
        PredictionCost::OneStep => Vec::new(),
    };
    let cost = |x: &[f64]| -> f64 {
        let dz = dead_zone(x);
        let Some(sol) = reg.solve(&dz) else { return f64::INFINITY };
        match cfg.cost {
            PredictionCost::OneStep => sol.rss / m_rows,
            PredictionCost::KStep(k) => {
                let Ok(arx) = reg.to_arx(&sol.theta) else { return f64::INFINITY };
                let model = Hammerstein { deadzone: dz, arx };
                let p = model.predict(&u[..fit_end], &y[..fit_end], k);
                let sse: f64 = cost_rows.iter().map(|&t| (p[t] - y[t]).powi(2)).sum();
                if cost_rows.is_empty() {
                    f64::INFINITY
                } else {
                    sse / cost_rows.len() as f64
                }
            }
        }
    };
    let b = cfg.bounds;
    let pso = minimise(cost, &[b.b_l, b.b_r, b.asymmetry], &[], &cfg.pso)?;
    if !pso.best_cost.is_finite() {
        return data(
            "no dead-zone candidate gave a solvable least-squares problem: the input never leaves the \
                     dead-zone search range or the data carry no excitation"
                .into(),
        );
    }
    let dz = dead_zone(&pso.best);

    // Final pass at the chosen dead-zone: explicit regressor, QR reference and RLS, over the free
    // parameters (all but θ₀ = −A(1) for an integrator).
    let free: Vec<usize> = (0..reg.n_params()).filter(|&c| !(c == 0 && reg.is_integrating())).collect();
    let p = free.len();
    let mut phi = DMatrix::zeros(fit_rows.len(), p);
    let mut target = DVector::zeros(fit_rows.len());
    let mut row = vec![0.0; reg.n_params()];
    for (r, &t) in fit_rows.iter().enumerate() {
        target[r] = reg.regressor(t, &dz, &mut row);
        for (c, &f) in free.iter().enumerate() {
            phi[(r, c)] = row[f];
        }
    }
    let scale: Vec<f64> = (0..p)
        .map(|c| {
            let rms = (phi.column(c).norm_squared() / m_rows).sqrt();
            if rms > 0.0 {
                rms
            } else {
                1.0
            }
        })
        .collect();
    // The reference: least squares with RLS's weights, λ^(M−1−r) on the squared error of row r.
    let theta_ls = if cfg.rls_lambda == 1.0 {
        lstsq(&phi, &target)?
    } else {
        let m = fit_rows.len();
        let w = DVector::from_fn(m, |r, _| cfg.rls_lambda.powf(0.5 * (m - 1 - r) as f64));
        let mut phi_w = phi.clone();
        for (r, mut row) in phi_w.row_iter_mut().enumerate() {
            row *= w[r];
        }
        lstsq(&phi_w, &target.component_mul(&w))?
    };
    let mut rls = Rls::new(p, cfg.rls_delta, cfg.rls_lambda)?;
    let mut scaled = vec![0.0; p];
    for r in 0..fit_rows.len() {
        for c in 0..p {
            scaled[c] = phi[(r, c)] / scale[c];
        }
        rls.update(&scaled, target[r]);
    }
    let theta_rls: Vec<f64> = rls.theta().iter().zip(&scale).map(|(v, s)| v / s).collect();
    let (mut num, mut den) = (0.0, 0.0);
    for c in 0..p {
        num += ((theta_rls[c] - theta_ls[c]) * scale[c]).powi(2);
        den += (theta_ls[c] * scale[c]).powi(2);
    }
    let rls_ls_rel_diff = (num / den.max(f64::MIN_POSITIVE)).sqrt();
    if cfg.rls_lambda < 1.0 {
        notes.push(format!(
            "RLS forgetting factor λ = {}: the ARX weights the last ≈ {:.0} fitting samples most",
            cfg.rls_lambda,
            1.0 / (1.0 - cfg.rls_lambda)
        ));
    }
    let theta: Vec<f64> = if rls_ls_rel_diff <= 1e-6 {
        theta_rls
    } else {
        notes.push(format!(
            "final RLS pass differs from batch least squares by {rls_ls_rel_diff:.2e} (relative); the least-squares \
             solution is used"
        ));
        theta_ls.iter().copied().collect()
    };
    let resid = &target - &phi * DVector::from_column_slice(&theta);
    let one_step_mse = resid.norm_squared() / m_rows;
    let mut theta_all = vec![0.0; reg.n_params()];
    for (&f, v) in free.iter().zip(&theta) {
        theta_all[f] = *v;
    }
    let arx = reg.to_arx(&theta_all)?;
    let model =
        Hammerstein::new(dz, arx).map_err(|e| IdentError::Data(format!("identified model is not usable: {e}")))?;

    // Figures on the held-out tail.
    let tail1: Vec<usize> = (fit_end..n).filter(|&t| row_ok[t]).collect();
    let k = cfg.k_step_horizon;
    let tailk = kstep_rows(k, fit_end..n);
    let tail_err = |what: &str| {
        IdentError::Data(format!(
            "the held-out tail ({fit_end}..{n}) has no usable {what} (too short, at the end stops, or no motion); \
             use a longer recording or a smaller fit fraction"
        ))
    };
    let one = nrmse_fit(y, &model.predict(u, y, 1), &tail1).ok_or_else(|| tail_err("samples"))?;
    let kf = nrmse_fit(y, &model.predict(u, y, k), &tailk).ok_or_else(|| tail_err("k-step windows"))?;
    let (s, e) = longest_run(&good, fit_end);
    let free_start = s.saturating_add(first).max(first);
    if e <= free_start + 1 {
        return Err(tail_err("stretch for a free run"));
    }
    let free = free_run_from(&model, u, y, y0, free_start, e);
    let free_idx: Vec<usize> = (free_start..e).collect();
    let ff = nrmse_fit(y, &free, &free_idx).ok_or_else(|| tail_err("stretch for a free run"))?;
    if s != fit_end || e != n {
        notes.push(format!(
            "free-run figure on samples {free_start}..{e} (longest stretch of the tail clear of the end stops)"
        ));
    }
    // A diverging free run gives −∞ or NaN, which JSON cannot hold: report a floor instead.
    let floor = |v: f64| if v.is_finite() { v.max(FIT_FLOOR) } else { FIT_FLOOR };
    let (kf, one, ff) = (floor(kf), floor(one), floor(ff));
    let fit = FitFigures {
        k_step_fit_pct: kf,
        k_step_horizon: k,
        one_step_fit_pct: one,
        free_run_fit_pct: ff,
        samples_used: fit_rows.len(),
        samples_rejected: rejected,
        on_validation_data: true,
    };
    Ok(Identification {
        model,
        ts,
        y0,
        fit,
        pso,
        one_step_mse,
        rls_ls_rel_diff,
        fit_end,
        n_samples: n,
        rejected_samples: rejected,
        notes,
        integrator: cfg.integrator,
    })
}

/// Longest run of accepted samples starting at or after `from`: `(start, end)`.
fn longest_run(good: &[bool], from: usize) -> (usize, usize) {
    let (mut best, mut cur) = ((from, from), None::<usize>);
    for t in from..=good.len() {
        let g = t < good.len() && good[t];
        match (g, cur) {
            (true, None) => cur = Some(t),
            (false, Some(s)) => {
                if t - s > best.1 - best.0 {
                    best = (s, t);
                }
                cur = None;
            }
            _ => {}
        }
    }
    best
}
