//! The fast per-candidate least squares against the explicit regression solved by QR, in the
//! MATLAB `arx` parametrisation (an independent formulation of the same problem).

use approx::assert_relative_eq;
use epa::ident::lstsq;
use epa::ident::separable::{solve_spd_scaled, DzRegression};
use epa::model::DeadZone;
use nalgebra::{DMatrix, DVector};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// Arbitrary (not model-generated) signals: u a random multisine-ish in ±4 V, y a smooth random path.
fn signals(n: usize, seed: u64) -> (Vec<f64>, Vec<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let nd = Normal::new(0.0, 1.0).unwrap();
    let f: Vec<f64> = (0..4).map(|_| rng.gen_range(0.005..0.1)).collect();
    let u: Vec<f64> = (0..n)
        .map(|k| {
            f.iter().enumerate().map(|(i, fi)| (4.0 / (i + 1) as f64) * (fi * k as f64 + i as f64).sin()).sum::<f64>()
                * 0.6
        })
        .collect();
    let mut y = vec![0.2];
    let mut v = 0.0;
    for k in 1..n {
        v = 0.9 * v + 1e-4 * u[k - 1] + 1e-5 * nd.sample(&mut rng);
        y.push(y[k - 1] + v);
    }
    (u, y)
}

#[allow(clippy::too_many_arguments)]
/// MATLAB form: (y(t) − y0) = −Σ a_i (y(t−i) − y0) + Σ b_j u_d(t − nk − j + 1), solved by QR.
fn matlab_form(
    u: &[f64],
    y: &[f64],
    y0: f64,
    rows: &[usize],
    dz: &DeadZone,
    na: usize,
    nb: usize,
    nk: usize,
) -> (Vec<f64>, Vec<f64>, f64) {
    let p = na + nb;
    let phi = DMatrix::from_fn(rows.len(), p, |r, c| {
        let t = rows[r];
        if c < na {
            -(y[t - 1 - c] - y0)
        } else {
            dz.apply(u[t - nk - (c - na)])
        }
    });
    let target = DVector::from_fn(rows.len(), |r, _| y[rows[r]] - y0);
    let th = lstsq(&phi, &target).unwrap();
    let rss = (&target - &phi * &th).norm_squared();
    (th.as_slice()[..na].to_vec(), th.as_slice()[na..].to_vec(), rss)
}

#[test]
fn fast_normal_equations_match_explicit_least_squares() {
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    for (case, &(na, nb, nk)) in [(2, 2, 1), (1, 1, 1), (3, 2, 2), (2, 3, 1), (4, 1, 3)].iter().enumerate() {
        let (u, y) = signals(3000, case as u64);
        let y0 = y[0];
        let first = DzRegression::first_row(na, nb, nk);
        // Rows with gaps, as end-stop rejection makes them.
        let rows: Vec<usize> = (first..2500).filter(|t| !(1000..1100).contains(t)).collect();
        let reg = DzRegression::new(&u, &y, y0, rows.clone(), na, nb, nk).unwrap();
        for _ in 0..20 {
            let a = rng.gen_range(-0.6..0.6);
            let dz = DeadZone::new(rng.gen_range(-2.0..0.0), rng.gen_range(0.0..2.0), 1.0 - a, 1.0 + a).unwrap();
            let sol = reg.solve(&dz).unwrap();
            let arx = reg.to_arx(&sol.theta).unwrap();
            let (a_ref, b_ref, rss_ref) = matlab_form(&u, &y, y0, &rows, &dz, na, nb, nk);
            for (x, r) in arx.a.iter().zip(&a_ref) {
                assert_relative_eq!(*x, *r, epsilon = 1e-7, max_relative = 1e-7);
            }
            for (x, r) in arx.b.iter().zip(&b_ref) {
                assert_relative_eq!(*x, *r, max_relative = 1e-6);
            }
            // The residual sum of squares is read off the normal equations: compare relatively.
            assert_relative_eq!(sol.rss, rss_ref, max_relative = 1e-5);
        }
    }
}

#[test]
fn explicit_regressor_rows_give_the_same_solution() {
    let (u, y) = signals(2000, 7);
    let rows: Vec<usize> = (2..1800).collect();
    let reg = DzRegression::new(&u, &y, y[0], rows.clone(), 2, 2, 1).unwrap();
    let dz = DeadZone::new(-0.7, 1.1, 0.8, 1.2).unwrap();
    let mut phi = DMatrix::zeros(rows.len(), 4);
    let mut target = DVector::zeros(rows.len());
    let mut row = [0.0; 4];
    for (r, &t) in rows.iter().enumerate() {
        target[r] = reg.regressor(t, &dz, &mut row);
        for c in 0..4 {
            phi[(r, c)] = row[c];
        }
    }
    let qr = lstsq(&phi, &target).unwrap();
    let fast = reg.solve(&dz).unwrap();
    for (a, b) in fast.theta.iter().zip(qr.iter()) {
        assert_relative_eq!(*a, *b, max_relative = 1e-7, epsilon = 1e-12);
    }
}

#[test]
fn a_band_that_swallows_every_input_is_singular() {
    let (u, y) = signals(1000, 3);
    let reg = DzRegression::new(&u, &y, y[0], (2..900).collect(), 2, 2, 1).unwrap();
    let umax = u.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let dz = DeadZone::new(-umax - 0.1, umax + 0.1, 1.0, 1.0).unwrap();
    assert!(reg.solve(&dz).is_none());
}

#[test]
fn spd_solver_matches_nalgebra_cholesky() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for _ in 0..10 {
        let m = DMatrix::from_fn(6, 5, |_, j| rng.gen_range(-1.0..1.0) * 10f64.powi(j as i32 - 2));
        let g = m.transpose() * &m;
        let h = DVector::from_fn(5, |_, _| rng.gen_range(-1.0..1.0));
        let x = solve_spd_scaled(g.as_slice(), h.as_slice()).unwrap(); // symmetric: layout irrelevant
        let r = g.clone().cholesky().unwrap().solve(&h);
        for (a, b) in x.iter().zip(r.iter()) {
            assert_relative_eq!(*a, *b, max_relative = 1e-8);
        }
    }
    assert!(solve_spd_scaled(&[1.0, 1.0, 1.0, 1.0], &[1.0, 2.0]).is_none());
}

#[test]
fn bad_orders_and_rows_are_refused() {
    let (u, y) = signals(500, 1);
    assert!(DzRegression::new(&u, &y, 0.0, (2..400).collect(), 0, 2, 1).is_err());
    assert!(DzRegression::new(&u, &y, 0.0, (2..400).collect(), 2, 2, 0).is_err());
    assert!(DzRegression::new(&u, &y, 0.0, (0..400).collect(), 2, 2, 1).is_err());
    assert!(DzRegression::new(&u, &y, 0.0, (2..501).collect(), 2, 2, 1).is_err());
}
