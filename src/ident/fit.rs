//! Fit measures (MATLAB `compare` convention) and the free run from measured initial conditions.

use crate::model::Hammerstein;

/// NRMSE fit in %: `100 (1 − ‖y − ŷ‖ / ‖y − ȳ‖)` over the samples `idx`. 100 is a perfect fit, 0 is
/// no better than the mean, negative is worse. `None` when `idx` is empty or y is constant on it.
pub fn nrmse_fit(y: &[f64], yhat: &[f64], idx: &[usize]) -> Option<f64> {
    if idx.is_empty() {
        return None;
    }
    let mean = idx.iter().map(|&i| y[i]).sum::<f64>() / idx.len() as f64;
    let (mut err, mut dev) = (0.0, 0.0);
    for &i in idx {
        err += (y[i] - yhat[i]).powi(2);
        dev += (y[i] - mean).powi(2);
    }
    if dev <= 0.0 {
        return None;
    }
    Some(100.0 * (1.0 - (err / dev).sqrt()))
}

/// NRMSE fit over all samples.
pub fn nrmse_fit_all(y: &[f64], yhat: &[f64]) -> Option<f64> {
    let idx: Vec<usize> = (0..y.len().min(yhat.len())).collect();
    nrmse_fit(y, yhat, &idx)
}

/// Free-run simulation over `start..end` from the measured initial conditions before `start`
/// (the `na` outputs and the inputs before it), with the ARX acting on deviations from `y0` as
/// everywhere in the toolkit. Entries outside `start..end` are copied from `y`.
/// Needs `start ≥ max(na, nk + nb − 1)`.
pub fn free_run_from(model: &Hammerstein, u: &[f64], y: &[f64], y0: f64, start: usize, end: usize) -> Vec<f64> {
    let na = model.arx.na();
    let mem = model.arx.input_memory();
    assert!(start >= na.max(mem) && end <= y.len() && u.len() == y.len(), "free_run_from: window");
    let mut out = y.to_vec();
    // Deviations, newest first.
    let mut yw: Vec<f64> = (0..na).map(|i| y[start - 1 - i] - y0).collect();
    let mut uw = vec![0.0; mem];
    for t in start..end {
        for (i, slot) in uw.iter_mut().enumerate() {
            *slot = model.deadzone.apply(u[t - 1 - i]);
        }
        let next = model.arx.next_output(&yw, &uw);
        crate::model::push_front(&mut yw, next);
        out[t] = next + y0;
    }
    out
}
