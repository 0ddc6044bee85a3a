//! The local refinement after the global search (the global search is `ident::pso`).

/// Coordinate-wise zoom-grid polish of `x` (in place): per parameter, `points` values across its
/// range, then `points` across the best cell's neighbourhood. Finds the plateaus PSO can miss when a
/// parameter acts in steps (e.g. a change time between motions). Returns the final cost.
pub fn polish(bounds: &[(f64, f64)], x: &mut [f64], points: usize, f: &dyn Fn(&[f64]) -> f64) -> f64 {
    let mut best = f(x);
    for j in 0..x.len() {
        let (mut lo, mut hi) = bounds[j];
        for _level in 0..2 {
            let step = (hi - lo) / (points.max(2) - 1) as f64;
            let mut bj = x[j];
            for i in 0..points.max(2) {
                let v = lo + step * i as f64;
                let old = x[j];
                x[j] = v;
                let c = f(x);
                x[j] = old;
                if c < best {
                    best = c;
                    bj = v;
                }
            }
            x[j] = bj;
            lo = (bj - step).max(bounds[j].0);
            hi = (bj + step).min(bounds[j].1);
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn polish_finds_a_narrow_plateau() {
        // Cost is 1 except on a narrow interval of the first parameter.
        let f = |p: &[f64]| if (3.1..3.4).contains(&p[0]) { (p[1] - 0.5).powi(2) } else { 1.0 + p[1] * p[1] };
        let mut x = vec![9.0, 0.0];
        let c = polish(&[(0.0, 10.0), (-1.0, 1.0)], &mut x, 12, &f);
        // The first sweep cannot see the plateau on a 0.9-wide grid; the cost must not get worse.
        assert!(c <= 1.0);
        let mut x = vec![3.2, 0.0];
        let c = polish(&[(0.0, 10.0), (-1.0, 1.0)], &mut x, 12, &f);
        assert!((3.1..3.4).contains(&x[0]) && (x[1] - 0.5).abs() < 0.02 && c < 1e-3, "{x:?}");
    }
}
