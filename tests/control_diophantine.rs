//! The Diophantine solver and the RST design against independent references: random coprime pairs
//! built from chosen roots (the identity A F + B G = T checked by a convolution written here, and
//! the closed-loop poles compared with the requested ones), a hand-solved first-order case, the
//! pole mapping z = e^{sTs} written out, and refusal of non-coprime pairs.

use approx::assert_relative_eq;
use epa::control::{design, diophantine, poly, PoleSpec};
use epa::model::Arx;
use nalgebra::Complex;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Direct convolution, independent of `poly::mul`.
fn conv(a: &[f64], b: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; a.len() + b.len() - 1];
    for i in 0..a.len() {
        for j in 0..b.len() {
            out[i + j] += a[i] * b[j];
        }
    }
    out
}

/// `∏(1 − z_i x)` by repeated real multiplication (conjugate pairs as real quadratics).
fn poly_of(real: &[f64], pairs: &[(f64, f64)]) -> Vec<f64> {
    let mut p = vec![1.0];
    for &r in real {
        p = conv(&p, &[1.0, -r]);
    }
    for &(re, im) in pairs {
        p = conv(&p, &[1.0, -2.0 * re, re * re + im * im]);
    }
    p
}

fn roots_list(real: &[f64], pairs: &[(f64, f64)]) -> Vec<Complex<f64>> {
    let mut v: Vec<Complex<f64>> = real.iter().map(|&r| Complex::new(r, 0.0)).collect();
    for &(re, im) in pairs {
        v.push(Complex::new(re, im));
        v.push(Complex::new(re, -im));
    }
    v
}

/// `n` roots inside radius `rmax`, at least `gap` from each other and from `avoid`.
fn random_roots(
    rng: &mut ChaCha8Rng,
    n: usize,
    rmax: f64,
    gap: f64,
    avoid: &[Complex<f64>],
) -> (Vec<f64>, Vec<(f64, f64)>) {
    loop {
        let (mut real, mut pairs) = (Vec::new(), Vec::new());
        let mut all: Vec<Complex<f64>> = Vec::new();
        while real.len() + 2 * pairs.len() < n {
            if n - real.len() - 2 * pairs.len() >= 2 && rng.gen_bool(0.5) {
                let (m, th): (f64, f64) = (rng.gen_range(0.1..rmax), rng.gen_range(0.2..2.9));
                pairs.push((m * th.cos(), m * th.sin()));
                all.push(Complex::new(m * th.cos(), m * th.sin()));
                all.push(Complex::new(m * th.cos(), -m * th.sin()));
            } else {
                let r = rng.gen_range(-rmax..rmax);
                real.push(r);
                all.push(Complex::new(r, 0.0));
            }
        }
        let ok = all.iter().enumerate().all(|(i, x)| {
            all.iter().skip(i + 1).all(|y| (x - y).norm() > gap) && avoid.iter().all(|y| (x - y).norm() > gap)
        });
        if ok {
            return (real, pairs);
        }
    }
}

fn matched(got: &[Complex<f64>], want: &[Complex<f64>], tol: f64) -> bool {
    got.len() == want.len()
        && want.iter().all(|w| got.iter().map(|g| (g - w).norm()).fold(f64::INFINITY, f64::min) < tol)
}

#[test]
fn random_coprime_pairs_solve_to_rounding_and_place_the_poles() {
    let mut rng = ChaCha8Rng::seed_from_u64(2024);
    let mut cases = 0;
    let mut worst_residual: f64 = 0.0;
    let mut worst_pole: f64 = 0.0;
    for na in 1..=4 {
        for nb in 1..=3 {
            for nk in 1..=3 {
                for _ in 0..3 {
                    // A: roots incl. possibly unstable ones (an integrator-like root near 1 too).
                    let (ar, ap) = random_roots(&mut rng, na, 1.1, 0.05, &[]);
                    let a = poly_of(&ar, &ap);
                    let a_roots = roots_list(&ar, &ap);
                    // B = q^-nk · gain · ∏(1 − z q⁻¹), zeros away from A's roots.
                    let (br, bp) = random_roots(&mut rng, nb - 1, 1.5, 0.05, &a_roots);
                    let gain = rng.gen_range(0.001..2.0) * if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
                    let mut b = vec![0.0; nk];
                    b.extend(poly_of(&br, &bp).iter().map(|c| c * gain));
                    // Requested closed-loop poles: na + nb + nk − 1 of them, stable, well apart.
                    let nt = na + nb + nk - 1;
                    let (tr, tp) = random_roots(&mut rng, nt, 0.9, 0.08, &[]);
                    let t = poly_of(&tr, &tp);
                    let s = diophantine::solve(&a, &b, &t).expect("coprime pair must solve");
                    assert_eq!(s.f.len(), nb + nk, "deg F = nb + nk − 1");
                    assert_eq!(s.g.len(), na, "deg G = na − 1");
                    assert_eq!(s.f[0], 1.0, "F monic");
                    // A F + B G = T, to rounding.
                    let af = conv(&a, &s.f);
                    let bg = conv(&b, &s.g);
                    let scale = t.iter().chain(&af).fold(1.0_f64, |m, v| m.max(v.abs()));
                    for k in 0..af.len().max(bg.len()) {
                        let lhs = af.get(k).unwrap_or(&0.0) + bg.get(k).unwrap_or(&0.0);
                        let r = (lhs - t.get(k).unwrap_or(&0.0)).abs() / scale;
                        worst_residual = worst_residual.max(r);
                        assert!(r < 1e-9, "na {na} nb {nb} nk {nk}: residual {r:e} at q^-{k}");
                    }
                    // The closed-loop poles are the requested ones.
                    let cl: Vec<f64> = (0..af.len()).map(|k| af[k] + bg.get(k).unwrap_or(&0.0)).collect();
                    let got = poly::roots(&cl[..=nt]).unwrap();
                    let want = roots_list(&tr, &tp);
                    let err = want
                        .iter()
                        .map(|w| got.iter().map(|g| (g - w).norm()).fold(f64::INFINITY, f64::min))
                        .fold(0.0, f64::max);
                    worst_pole = worst_pole.max(err);
                    assert!(matched(&got, &want, 1e-6), "na {na} nb {nb} nk {nk}: poles {got:?} vs {want:?}");
                    cases += 1;
                }
            }
        }
    }
    println!("{cases} random cases: worst relative residual {worst_residual:.2e}, worst pole error {worst_pole:.2e}");
}

#[test]
fn non_coprime_pairs_are_refused_with_the_condition_number() {
    // Common root z = 0.7 (A = (1 − 0.7q⁻¹)(1 − q⁻¹), B = 0.01 q⁻² (1 − 0.7 q⁻¹)).
    let a = poly_of(&[0.7, 1.0], &[]);
    let mut b = vec![0.0, 0.0];
    b.extend(poly_of(&[0.7], &[]).iter().map(|c| 0.01 * c));
    let t = poly_of(&[0.5, 0.4], &[]);
    let e = diophantine::solve(&a, &b, &t).unwrap_err().to_string();
    assert!(e.contains("not coprime") && e.contains("condition number"), "{e}");
    // Nearly common (1e-13 apart) is refused too; 1e-3 apart is fine.
    let b_near: Vec<f64> = {
        let mut v = vec![0.0, 0.0];
        v.extend(poly_of(&[0.7 + 1e-13], &[]).iter().map(|c| 0.01 * c));
        v
    };
    assert!(diophantine::solve(&a, &b_near, &t).is_err());
    let b_ok: Vec<f64> = {
        let mut v = vec![0.0, 0.0];
        v.extend(poly_of(&[0.701], &[]).iter().map(|c| 0.01 * c));
        v
    };
    assert!(diophantine::solve(&a, &b_ok, &t).is_ok());
    // Through the design API: an ARX with a pole-zero cancellation.
    let arx = Arx::new(vec![-1.7, 0.7], vec![0.01, -0.007], 1).unwrap();
    let e = design(&arx, &PoleSpec::default(), 0.01).unwrap_err().to_string();
    assert!(e.contains("not coprime"), "{e}");
}

#[test]
fn first_order_plant_by_hand() {
    // A = 1 − 0.9 q⁻¹, B = 0.5 q⁻¹ (na = nb = nk = 1): F = 1 + f₁ q⁻¹, G = g₀, deg T = 2.
    // A F + B G = 1 + (f₁ − 0.9 + 0.5 g₀) q⁻¹ − 0.9 f₁ q⁻² = 1 + t₁ q⁻¹ + t₂ q⁻², so
    //   f₁ = −t₂/0.9,   g₀ = (t₁ + 0.9 − f₁)/0.5,   H = T(1)/B(1) = (1 + t₁ + t₂)/0.5.
    // ζ = 2, ωn = 10 rad/s, Ts = 0.01 s: s = −ωn(ζ ∓ √(ζ²−1)), z = e^{s Ts}:
    let (zeta, wn, ts) = (2.0_f64, 10.0_f64, 0.01_f64);
    let z1 = (-wn * (zeta - (zeta * zeta - 1.0).sqrt()) * ts).exp();
    let z2 = (-wn * (zeta + (zeta * zeta - 1.0).sqrt()) * ts).exp();
    let (t1, t2) = (-(z1 + z2), z1 * z2);
    let f1 = -t2 / 0.9;
    let g0 = (t1 + 0.9 - f1) / 0.5;
    let h = (1.0 + t1 + t2) / 0.5;
    let d = design(&Arx::new(vec![-0.9], vec![0.5], 1).unwrap(), &PoleSpec { zeta, wn }, ts).unwrap();
    assert_eq!(d.f.len(), 2);
    assert_eq!(d.g.len(), 1);
    assert_relative_eq!(d.f[1], f1, max_relative = 1e-12);
    assert_relative_eq!(d.g[0], g0, max_relative = 1e-12);
    assert_relative_eq!(d.h, h, max_relative = 1e-12);
    assert_relative_eq!(d.t[1], t1, max_relative = 1e-14);
    assert_relative_eq!(d.t[2], t2, max_relative = 1e-14);
}

/// The same plant with a gain at the top of f64's range: G and H underflow (to subnormals), a
/// controller that would send nothing, so the design is refused by name instead.
#[test]
fn a_gain_out_of_floating_point_range_is_refused() {
    let spec = PoleSpec { zeta: 2.0, wn: 10.0 };
    for b in [1e308, -1e307] {
        let e = design(&Arx::new(vec![-0.9], vec![b], 1).unwrap(), &spec, 0.01).unwrap_err().to_string();
        assert!(e.contains("out of range"), "b = {b:e}: {e}");
    }
    assert!(design(&Arx::new(vec![-0.9], vec![1e-6], 1).unwrap(), &spec, 0.01).is_ok());
}

#[test]
fn characteristic_polynomial_maps_the_pair_and_pads_with_origin_poles() {
    let ts = 0.01;
    // ζ < 1: z = e^{−ζωnTs ± jωn√(1−ζ²)Ts} ⇒ T = 1 − 2r cos θ q⁻¹ + r² q⁻².
    let p = PoleSpec { zeta: 0.6, wn: 20.0 };
    let (r, th) = ((-0.6_f64 * 20.0 * ts).exp(), 20.0 * (1.0_f64 - 0.36).sqrt() * ts);
    let t = p.characteristic(ts, 5);
    assert_eq!(t.len(), 6);
    assert_relative_eq!(t[1], -2.0 * r * th.cos(), max_relative = 1e-14);
    assert_relative_eq!(t[2], r * r, max_relative = 1e-14);
    assert!(t[3..].iter().all(|&c| c == 0.0));
    // ζ = 1: a double real pole e^{−ωnTs}.
    let t = PoleSpec { zeta: 1.0, wn: 20.0 }.characteristic(ts, 2);
    let z = (-20.0_f64 * ts).exp();
    assert_relative_eq!(t[1], -2.0 * z, max_relative = 1e-14);
    assert_relative_eq!(t[2], z * z, max_relative = 1e-14);
    // Through the design: A F + B G equals T for an EPA-like model with delay.
    let arx = Arx::new(vec![-1.6, 0.6], vec![0.002, 0.001], 2).unwrap();
    let d = design(&arx, &PoleSpec::default(), ts).unwrap();
    let cl: Vec<f64> = {
        let af = conv(&arx.a_poly(), &d.f);
        let bg = conv(&arx.b_poly_delayed(), &d.g);
        (0..af.len().max(bg.len())).map(|k| af.get(k).unwrap_or(&0.0) + bg.get(k).unwrap_or(&0.0)).collect()
    };
    assert_eq!(d.t.len(), 2 + 2 + 2); // deg T = na + nb + nk − 1 = 5
    for (k, c) in cl.iter().enumerate() {
        assert!((c - d.t.get(k).unwrap_or(&0.0)).abs() < 1e-12, "coefficient {k}");
    }
    // H gives unit static gain: B(1) H = T(1).
    assert_relative_eq!(0.003 * d.h, d.t.iter().sum::<f64>(), max_relative = 1e-12);
}

#[test]
fn bad_pole_specs_are_named() {
    let arx = Arx::new(vec![-1.6, 0.6], vec![0.002], 1).unwrap();
    for (p, word) in [
        (PoleSpec { zeta: 0.0, wn: 10.0 }, "zeta"),
        (PoleSpec { zeta: 1.0, wn: f64::NAN }, "wn"),
        (PoleSpec { zeta: 0.1, wn: 400.0 }, "aliases"),
    ] {
        let e = design(&arx, &p, 0.01).unwrap_err().to_string();
        assert!(e.contains(word), "{e}");
    }
    assert!(design(&arx, &PoleSpec::default(), 0.0).unwrap_err().to_string().contains("Ts"));
}
