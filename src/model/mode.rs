//! The ARX's mechanical mode, and what a heavier moving mass (the `load_change` effect), a softer
//! air spring (the `supply_pressure_drift` effect) or a spring moved outright (the
//! `air_compressibility` effect, [`ModeShift::with_spring`]) does to it.
//!
//! In a pneumatic cylinder the valve's flow sets the piston velocity, so a heavier load hardly
//! changes the velocity gain: it slows the mode between flow and velocity. For the air spring,
//! `m s² + c s + k`, mass × μ divides both lower coefficients of the monic `s² + c₁ s + c₀` by μ; a
//! first-order velocity lag `m s + c` has its time constant × μ. Stiffness × κ (the chamber
//! pressures following the supply) multiplies c₀ alone. The DC velocity gain stays.
//!
//! The mode is read off the ARX's poles besides the integrator (the pole nearest z = 1): the
//! slowest complex pair if there is one (a resonance is the air spring), otherwise the two slowest
//! positive real poles, or the only one. Negative real poles (ringing at Nyquist) are no mechanical
//! mode and are left alone.

use nalgebra::Complex;

use super::Arx;
use crate::control::poly;

type C = Complex<f64>;

/// The mode of an ARX: its poles in z and their indices among the roots of `A`.
struct Mode {
    roots: Vec<C>,
    chosen: Vec<usize>,
}

fn continuous(z: C, ts: f64) -> C {
    z.ln() / ts
}

fn find(arx: &Arx, ts: f64) -> Option<Mode> {
    let roots = poly::roots(&arx.a_poly())?;
    if roots.len() < 2 {
        return None;
    }
    let one = C::new(1.0, 0.0);
    let integrator = (0..roots.len()).min_by(|&i, &j| (roots[i] - one).norm().total_cmp(&(roots[j] - one).norm()))?;
    let speed = |i: usize| continuous(roots[i], ts).norm();
    let mut usable: Vec<usize> = (0..roots.len()).filter(|&i| i != integrator && roots[i].re > 0.0).collect();
    usable.sort_by(|&i, &j| speed(i).total_cmp(&speed(j)));
    let imag_tol = 1e-9;
    let chosen = if let Some(&i) = usable.iter().find(|&&i| roots[i].im > imag_tol) {
        // Its conjugate: the other root nearest conj(z).
        let partner = (0..roots.len())
            .filter(|&j| j != i)
            .min_by(|&a, &b| (roots[a] - roots[i].conj()).norm().total_cmp(&(roots[b] - roots[i].conj()).norm()))?;
        vec![i, partner]
    } else {
        usable.into_iter().filter(|&i| roots[i].im.abs() <= imag_tol).take(2).collect()
    };
    if chosen.is_empty() {
        return None;
    }
    Some(Mode { roots, chosen })
}

impl Mode {
    /// The mode's poles in continuous time (rad/s).
    fn continuous_poles(&self, ts: f64) -> Vec<C> {
        self.chosen.iter().map(|&i| continuous(self.roots[i], ts)).collect()
    }

    /// `√c₀` for a pole pair, `1/τ` for a single real pole, rad/s.
    fn frequency(&self, ts: f64) -> f64 {
        match self.continuous_poles(ts).as_slice() {
            [s1, s2] => (s1 * s2).re.abs().sqrt(),
            [s1] => s1.re.abs(),
            _ => unreachable!("a mode has one or two poles"),
        }
    }
}

/// The mode's natural frequency in rad/s: `√c₀` for a pole pair, `1/τ` for a single real pole.
/// `None` when the ARX has no mode besides the integrator.
pub fn mode_frequency(arx: &Arx, ts: f64) -> Option<f64> {
    find(arx, ts).map(|m| m.frequency(ts))
}

/// The air spring's natural frequency in rad/s: [`mode_frequency`] when the mode is a pole pair;
/// `None` for a first-order velocity lag (no spring) or no mode at all.
pub fn spring_frequency(arx: &Arx, ts: f64) -> Option<f64> {
    find(arx, ts).filter(|m| m.chosen.len() == 2).map(|m| m.frequency(ts))
}

/// The ARX with its moving mass × `mu` (> 0): the mode's continuous coefficients divided by `mu`,
/// B re-scaled so that the DC velocity gain `B(1) / Π(1 − zᵢ)` over the mode's poles is kept.
/// `None` when the ARX has no mode besides the integrator (then a mass change does not show in it).
pub fn heavier(arx: &Arx, mu: f64, ts: f64) -> Option<Arx> {
    if mu == 1.0 {
        return find(arx, ts).map(|_| arx.clone());
    }
    Some(ModeShift::new(arx, ts)?.arx(mu, 1.0))
}

/// An ARX whose mode is moved many times (a drifting supply re-tunes its air spring at every
/// sample): the roots are found once, each moved ARX is then a polynomial product.
pub struct ModeShift {
    arx: Arx,
    ts: f64,
    mode: Mode,
    /// The mode's monic continuous coefficients (c₁, c₀) for a pole pair; (0, −s) for one pole.
    c: (f64, f64),
    /// `Π(1 − zᵢ)` over the mode's poles.
    dc: f64,
}

impl ModeShift {
    /// `None` when the ARX has no mode besides the integrator, or its mode has no DC gain.
    pub fn new(arx: &Arx, ts: f64) -> Option<Self> {
        let mode = find(arx, ts)?;
        let poles = mode.continuous_poles(ts);
        let c = match poles.as_slice() {
            [s1, s2] => (-(s1 + s2).re, (s1 * s2).re),
            [s1] => (0.0, -s1.re),
            _ => unreachable!("a mode has one or two poles"),
        };
        let old: Vec<C> = mode.chosen.iter().map(|&i| mode.roots[i]).collect();
        let dc = dc_factor(&old);
        if dc.abs() < 1e-12 {
            return None;
        }
        Some(ModeShift { arx: arx.clone(), ts, mode, c, dc })
    }

    /// Whether the mode is a pole pair (an air spring), so that a stiffness change moves it.
    pub fn has_spring(&self) -> bool {
        self.mode.chosen.len() == 2
    }

    /// The ARX with its moving mass × `mass` and its spring stiffness × `stiffness` (both > 0):
    /// `m s² + c s + k` becomes `c₁/mass`, `c₀·stiffness/mass`. A first-order velocity lag has no
    /// spring: its time constant follows the mass alone. The DC velocity gain is kept.
    pub fn arx(&self, mass: f64, stiffness: f64) -> Arx {
        if self.has_spring() {
            self.with_coefficients(self.c.0 / mass, self.c.1 * stiffness / mass)
        } else {
            self.with_poles(&[C::new(-self.c.1 / mass, 0.0)])
        }
    }

    /// The air spring's natural frequency (rad/s) and damping ratio, `(√c₀, c₁ / 2√c₀)`; `None`
    /// for a first-order velocity lag, or a pair that is not a damped spring (c₀ or c₁ not
    /// positive). This is what `air_compressibility` moves, in the chain and in the diagnosis alike.
    pub fn spring(&self) -> Option<(f64, f64)> {
        let (c1, c0) = self.c;
        (self.has_spring() && c0.is_finite() && c1.is_finite() && c0 > 0.0 && c1 > 0.0).then(|| {
            let w = c0.sqrt();
            (w, c1 / (2.0 * w))
        })
    }

    /// The ARX with its air spring moved to natural frequency `wn` (rad/s) and damping ratio
    /// `zeta` (`s² + 2ζωn s + ωn²`), the DC velocity gain kept. `None` when [`Self::spring`] is.
    pub fn with_spring(&self, wn: f64, zeta: f64) -> Option<Arx> {
        self.spring().map(|_| self.with_coefficients(2.0 * zeta * wn, wn * wn))
    }

    /// The ARX with the mode's monic continuous coefficients `s² + c1 s + c0`.
    fn with_coefficients(&self, c1: f64, c0: f64) -> Arx {
        let d = C::new(c1 * c1 - 4.0 * c0, 0.0).sqrt();
        self.with_poles(&[(-c1 + d) / 2.0, (-c1 - d) / 2.0])
    }

    /// The ARX with the mode's continuous poles replaced by `moved_s`.
    fn with_poles(&self, moved_s: &[C]) -> Arx {
        let moved: Vec<C> = moved_s.iter().map(|s| (s * self.ts).exp()).collect();
        let mut roots = self.mode.roots.clone();
        for (&i, &z) in self.mode.chosen.iter().zip(&moved) {
            roots[i] = z;
        }
        let a = poly::from_roots(&roots)[1..].to_vec();
        let scale = dc_factor(&moved) / self.dc;
        let b = self.arx.b.iter().map(|b| b * scale).collect();
        Arx { a, b, nk: self.arx.nk }
    }
}

fn dc_factor(z: &[C]) -> f64 {
    z.iter().fold(C::new(1.0, 0.0), |acc, z| acc * (1.0 - z)).re
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    const TS: f64 = 0.01;

    /// Integrator × the exact zero-order-hold discretisation of `1 / (s² + 2ζω s + ω²)`'s poles.
    fn resonant(w: f64, zeta: f64) -> Arx {
        let s = C::new(-zeta * w, w * (1.0 - zeta * zeta).sqrt());
        let z = (s * TS).exp();
        let a = poly::from_roots(&[C::new(1.0, 0.0), z, z.conj()]);
        Arx::new(a[1..].to_vec(), vec![1e-4, 2e-4], 1).unwrap()
    }

    /// The DC velocity gain `B(1) / Π(1 − zᵢ)` over the poles besides the integrator, from the
    /// ARX's own roots (independent of how a moved ARX was built).
    fn dc(a: &Arx) -> f64 {
        let r = poly::roots(&a.a_poly()).unwrap();
        let rest: C =
            r.iter().filter(|z| (*z - C::new(1.0, 0.0)).norm() > 1e-6).fold(C::new(1.0, 0.0), |p, z| p * (1.0 - z));
        a.b.iter().sum::<f64>() / rest.re
    }

    #[test]
    fn a_heavier_mass_lowers_the_air_spring_frequency_by_the_square_root() {
        let arx = resonant(60.0, 0.3);
        assert_relative_eq!(mode_frequency(&arx, TS).unwrap(), 60.0, max_relative = 1e-9);
        let h = heavier(&arx, 4.0, TS).unwrap();
        // k/m falls by 4: ω halves; c/m falls by 4: ζ = c/(2√(km)) halves too.
        assert_relative_eq!(mode_frequency(&h, TS).unwrap(), 30.0, max_relative = 1e-9);
        assert_relative_eq!(dc(&h), dc(&arx), max_relative = 1e-9);
        // The integrator stays.
        let r = poly::roots(&h.a_poly()).unwrap();
        assert!(r.iter().any(|z| (z - C::new(1.0, 0.0)).norm() < 1e-9), "{r:?}");
    }

    #[test]
    fn a_first_order_velocity_lag_gets_a_longer_time_constant() {
        let p: f64 = (-TS / 0.05).exp();
        let arx = Arx::new(vec![-(1.0 + p), p], vec![1e-3], 1).unwrap();
        assert_relative_eq!(mode_frequency(&arx, TS).unwrap(), 1.0 / 0.05, max_relative = 1e-9);
        let h = heavier(&arx, 2.0, TS).unwrap();
        let p2: f64 = (-TS / 0.1).exp();
        assert_relative_eq!(h.a[0], -(1.0 + p2), max_relative = 1e-9);
        assert_relative_eq!(h.a[1], p2, max_relative = 1e-9);
        // DC velocity gain b / (1 − p) kept.
        assert_relative_eq!(h.b[0] / (1.0 - p2), 1e-3 / (1.0 - p), max_relative = 1e-9);
    }

    #[test]
    fn a_softer_spring_lowers_the_frequency_by_the_square_root_and_keeps_the_damping_term() {
        let (w, zeta) = (50.0, 0.4);
        let arx = resonant(w, zeta);
        let soft = ModeShift::new(&arx, TS).unwrap().arx(1.0, 0.64);
        // m s² + c s + k·0.64: ω × 0.8, c/m = 2ζω unchanged, so ζ × 1/0.8.
        let r = poly::roots(&soft.a_poly()).unwrap();
        let pair: Vec<C> = r.iter().filter(|z| z.im.abs() > 1e-9).map(|z| continuous(*z, TS)).collect();
        assert_eq!(pair.len(), 2, "{r:?}");
        assert_relative_eq!((pair[0] * pair[1]).re.sqrt(), 0.8 * w, max_relative = 1e-9);
        assert_relative_eq!(-(pair[0] + pair[1]).re, 2.0 * zeta * w, max_relative = 1e-9);
        // The DC velocity gain B(1)/Π(1 − zᵢ) over the non-integrator poles is kept, for a softer
        // spring and for a heavier mass on a softer spring alike.
        let shift = ModeShift::new(&arx, TS).unwrap();
        for (mass, k) in [(1.0, 0.64), (2.5, 0.5), (0.5, 1.7)] {
            assert_relative_eq!(dc(&shift.arx(mass, k)), dc(&arx), max_relative = 1e-9);
        }
        // Stiffness 1 and mass 1 give the ARX back.
        let same = ModeShift::new(&arx, TS).unwrap().arx(1.0, 1.0);
        for (a, b) in same.a.iter().zip(&arx.a).chain(same.b.iter().zip(&arx.b)) {
            assert_relative_eq!(a, b, max_relative = 1e-9);
        }
    }

    /// Moving the spring to (ω, ζ) puts the pole pair exactly there, keeps the DC velocity gain,
    /// and the spring read back from the moved ARX is the one asked for.
    #[test]
    fn the_spring_moves_to_the_frequency_and_damping_asked_for() {
        let arx = resonant(50.0, 0.4);
        let shift = ModeShift::new(&arx, TS).unwrap();
        let (w, z) = shift.spring().unwrap();
        assert_relative_eq!(w, 50.0, max_relative = 1e-9);
        assert_relative_eq!(z, 0.4, max_relative = 1e-9);
        let moved = shift.with_spring(30.0, 0.25).unwrap();
        let r = poly::roots(&moved.a_poly()).unwrap();
        let s = C::new(-0.25 * 30.0, 30.0 * (1.0f64 - 0.25 * 0.25).sqrt());
        assert!(r.iter().any(|z| (continuous(*z, TS) - s).norm() < 1e-6 * 30.0), "{r:?}");
        assert_relative_eq!(dc(&moved), dc(&arx), max_relative = 1e-9);
        let (w2, z2) = ModeShift::new(&moved, TS).unwrap().spring().unwrap();
        assert_relative_eq!(w2, 30.0, max_relative = 1e-9);
        assert_relative_eq!(z2, 0.25, max_relative = 1e-9);
        // An overdamped pair (two real poles, ζ = 1.4) is a spring too, and moves to a resonance.
        let (a1, a2) = (-20.0f64, -80.0f64);
        let one = C::new(1.0, 0.0);
        let a = poly::from_roots(&[one, C::new((a1 * TS).exp(), 0.0), C::new((a2 * TS).exp(), 0.0)]);
        let over = Arx::new(a[1..].to_vec(), vec![1e-4], 1).unwrap();
        let over_shift = ModeShift::new(&over, TS).unwrap();
        let (w, z) = over_shift.spring().unwrap();
        assert_relative_eq!(w, (a1 * a2).sqrt(), max_relative = 1e-9);
        assert_relative_eq!(z, -(a1 + a2) / (2.0 * (a1 * a2).sqrt()), max_relative = 1e-9);
        let resonant_again = over_shift.with_spring(30.0, 0.3).unwrap();
        let (w3, z3) = ModeShift::new(&resonant_again, TS).unwrap().spring().unwrap();
        assert_relative_eq!(w3, 30.0, max_relative = 1e-9);
        assert_relative_eq!(z3, 0.3, max_relative = 1e-9);
        assert_relative_eq!(dc(&resonant_again), dc(&over), max_relative = 1e-9);
        let lag = Arx::new(vec![-(1.0 + 0.8), 0.8], vec![1e-3], 1).unwrap();
        let lag_shift = ModeShift::new(&lag, TS).unwrap();
        assert!(lag_shift.spring().is_none() && lag_shift.with_spring(30.0, 0.3).is_none());
    }

    #[test]
    fn no_mode_besides_the_integrator_means_no_mass_change() {
        let arx = Arx::new(vec![-1.0], vec![1e-3], 1).unwrap();
        assert!(heavier(&arx, 2.0, TS).is_none() && mode_frequency(&arx, TS).is_none());
        assert_eq!(heavier(&resonant(50.0, 0.5), 1.0, TS).unwrap(), resonant(50.0, 0.5));
    }
}
