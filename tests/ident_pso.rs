//! PSO on standard test functions with known minima, bounds handling and reproducibility.

use approx::assert_relative_eq;
use epa::ident::{minimise, Boundary, PsoConfig};

fn sphere(c: &[f64]) -> impl Fn(&[f64]) -> f64 + Sync + '_ {
    move |x: &[f64]| x.iter().zip(c).map(|(a, b)| (a - b).powi(2)).sum()
}

/// Rosenbrock in n dimensions, global minimum 0 at (1, …, 1).
fn rosenbrock(x: &[f64]) -> f64 {
    x.windows(2).map(|w| 100.0 * (w[1] - w[0] * w[0]).powi(2) + (1.0 - w[0]).powi(2)).sum()
}

#[test]
fn sphere_minimum_found_in_3d() {
    let c = [1.0, -2.0, 0.5];
    for boundary in [Boundary::Reflect, Boundary::Clamp] {
        let cfg = PsoConfig { boundary, ..Default::default() };
        let r = minimise(sphere(&c), &[(-5.0, 5.0); 3], &[], &cfg).unwrap();
        for (x, cj) in r.best.iter().zip(&c) {
            assert_relative_eq!(*x, *cj, epsilon = 1e-5);
        }
        assert!(r.best_cost < 1e-9, "{boundary:?}: {}", r.best_cost);
        assert_eq!(r.evaluations, 30 * 101);
        assert_eq!(r.history.len(), 101);
        assert!(r.history.windows(2).all(|w| w[1] <= w[0]), "best cost never increases");
    }
}

#[test]
fn rosenbrock_2d_and_3d() {
    let cfg = PsoConfig { iterations: 300, ..Default::default() };
    let r = minimise(rosenbrock, &[(-2.0, 2.0); 2], &[], &cfg).unwrap();
    for x in &r.best {
        assert_relative_eq!(*x, 1.0, epsilon = 1e-3);
    }
    // The curved valley is slow for any PSO: 3-D needs more iterations.
    for seed in 1..=3 {
        let cfg = PsoConfig { iterations: 1000, seed, ..Default::default() };
        let r = minimise(rosenbrock, &[(-2.0, 2.0); 3], &[], &cfg).unwrap();
        for x in &r.best {
            assert_relative_eq!(*x, 1.0, epsilon = 1e-2);
        }
        assert!(r.best_cost < 1e-4, "seed {seed}: {}", r.best_cost);
    }
}

#[test]
fn minimum_on_the_boundary_stays_feasible() {
    // Unconstrained minimum at (3, −4) lies outside the box [−1, 1]²: the constrained one is (1, −1).
    let c = [3.0, -4.0];
    for boundary in [Boundary::Reflect, Boundary::Clamp] {
        let cfg = PsoConfig { boundary, ..Default::default() };
        let seen = std::sync::Mutex::new(Vec::new());
        let f = |x: &[f64]| {
            seen.lock().unwrap().push(x.to_vec());
            sphere(&c)(x)
        };
        let r = minimise(f, &[(-1.0, 1.0), (-1.0, 1.0)], &[], &cfg).unwrap();
        assert_relative_eq!(r.best[0], 1.0, epsilon = 1e-6);
        assert_relative_eq!(r.best[1], -1.0, epsilon = 1e-6);
        for x in seen.into_inner().unwrap() {
            assert!(x.iter().all(|v| (-1.0..=1.0).contains(v)), "{boundary:?} evaluated outside the box: {x:?}");
        }
    }
}

#[test]
fn same_seed_same_result_other_seed_other_path() {
    let cfg = PsoConfig { iterations: 40, ..Default::default() };
    let a = minimise(rosenbrock, &[(-2.0, 2.0); 3], &[], &cfg).unwrap();
    let b = minimise(rosenbrock, &[(-2.0, 2.0); 3], &[], &cfg).unwrap();
    assert_eq!(a, b);
    let c = minimise(rosenbrock, &[(-2.0, 2.0); 3], &[], &PsoConfig { seed: 2, ..cfg }).unwrap();
    assert_ne!(a.history, c.history);
}

#[test]
fn result_does_not_depend_on_thread_count_or_parallelism() {
    let cfg = PsoConfig { iterations: 50, ..Default::default() };
    let run = |threads: usize, parallel: bool| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| minimise(rosenbrock, &[(-2.0, 2.0); 3], &[], &PsoConfig { parallel, ..cfg.clone() }).unwrap())
    };
    let one = run(1, true);
    assert_eq!(one, run(2, true));
    assert_eq!(one, run(4, true));
    assert_eq!(one, run(1, false));
}

#[test]
fn initial_guess_is_used_and_nan_counts_as_worst() {
    let c = [0.3, 0.7];
    // A guess at the optimum: the first evaluation already has cost 0.
    let cfg = PsoConfig { iterations: 0, ..Default::default() };
    let r = minimise(sphere(&c), &[(0.0, 1.0); 2], &[c.to_vec()], &cfg).unwrap();
    assert_eq!(r.best_cost, 0.0);
    assert_eq!(r.best, c.to_vec());
    // NaN on half the box never wins.
    let f = |x: &[f64]| if x[0] < 0.0 { f64::NAN } else { (x[0] - 0.5).powi(2) + x[1] * x[1] };
    let r = minimise(f, &[(-1.0, 1.0); 2], &[], &PsoConfig::default()).unwrap();
    assert_relative_eq!(r.best[0], 0.5, epsilon = 1e-5);
}

#[test]
fn bad_settings_are_refused() {
    let f = |x: &[f64]| x[0];
    let d = PsoConfig::default();
    assert!(minimise(f, &[], &[], &d).is_err());
    assert!(minimise(f, &[(1.0, 0.0)], &[], &d).is_err());
    assert!(minimise(f, &[(0.0, f64::INFINITY)], &[], &d).is_err());
    // Finite ends whose width overflows (it drew random numbers over an infinite range and panicked).
    let e = minimise(f, &[(-1e308, 1e308)], &[], &d).unwrap_err().to_string();
    assert!(e.contains("finite width"), "{e}");
    // A finite width whose velocity range (± fraction × width) overflows.
    let wide = PsoConfig { max_velocity_fraction: 1.0, ..d.clone() };
    let e = minimise(f, &[(0.0, 1e308)], &[], &wide).unwrap_err().to_string();
    assert!(e.contains("overflows"), "{e}");
    assert!(minimise(f, &[(0.0, 1.0)], &[], &PsoConfig { particles: 1, ..d.clone() }).is_err());
    assert!(minimise(f, &[(0.0, 1.0)], &[], &PsoConfig { c1: -1.0, ..d.clone() }).is_err());
    assert!(minimise(f, &[(0.0, 1.0)], &[vec![0.0, 1.0]], &d).is_err());
}
