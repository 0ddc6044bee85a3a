//! Mass flow through a valve metering path, ISO 6358 (sonic conductance C, critical ratio b).
//!
//! `q_m = C · p_up · ρ_ANR · sqrt(T_ANR / T_up) · φ(p_down / p_up)` with
//! `φ = 1` for a choked path (ratio ≤ b) and `φ = sqrt(1 − ((r − b)/(1 − b))²)` subsonic.
//! The subsonic curve has an infinite slope at r = 1, which makes the chamber ODE stiff and
//! chatter when a chamber settles on supply or exhaust pressure; above `laminar_ratio` the curve
//! is replaced by the straight segment to zero flow at r = 1 (continuous, finite slope).

/// Density of air at ISO 8778 standard reference atmosphere (ANR: 20 °C, 100 kPa) (kg/m³).
pub const RHO_ANR: f64 = 1.185;
/// Temperature of the ISO 8778 reference atmosphere (K).
pub const T_ANR: f64 = 293.15;

/// The flow characteristic of a path type, with its constant factors computed once.
#[derive(Debug, Clone, Copy)]
pub struct Iso6358 {
    b: f64,
    laminar_ratio: f64,
    /// φ at the start of the laminar segment.
    phi_lam: f64,
    /// ρ_ANR · sqrt(T_ANR / T_up).
    density_factor: f64,
}

impl Iso6358 {
    /// `b`: critical pressure ratio in [0, 1); `laminar_ratio` in (b, 1); `t_up`: upstream
    /// temperature (K).
    pub fn new(b: f64, laminar_ratio: f64, t_up: f64) -> Self {
        Iso6358 {
            b,
            laminar_ratio,
            phi_lam: subsonic_phi(laminar_ratio, b),
            density_factor: RHO_ANR * (T_ANR / t_up).sqrt(),
        }
    }

    /// Flow function φ(r) for a pressure ratio r = p_down/p_up in [0, 1].
    #[inline]
    pub fn phi(&self, r: f64) -> f64 {
        if r <= self.b {
            1.0
        } else if r < self.laminar_ratio {
            subsonic_phi(r, self.b)
        } else {
            self.phi_lam * (1.0 - r).max(0.0) / (1.0 - self.laminar_ratio)
        }
    }

    /// Signed mass flow (kg/s) from the side at `p1` to the side at `p2` through conductance `c`
    /// (m³/(s·Pa)): positive when p1 > p2 (reverse flow is the same law with the roles swapped).
    #[inline]
    pub fn mass_flow(&self, c: f64, p1: f64, p2: f64) -> f64 {
        if c <= 0.0 {
            0.0
        } else if p1 >= p2 {
            c * p1 * self.density_factor * self.phi(p2 / p1)
        } else {
            -c * p2 * self.density_factor * self.phi(p1 / p2)
        }
    }

    /// The largest |dq/dp| (kg/(s·Pa)) of a path with conductance `c`: the laminar segment.
    pub fn max_slope(&self, c: f64) -> f64 {
        c * self.density_factor * self.phi_lam / (1.0 - self.laminar_ratio)
    }
}

#[inline]
fn subsonic_phi(r: f64, b: f64) -> f64 {
    let s = (r - b) / (1.0 - b);
    (1.0 - s * s).max(0.0).sqrt()
}

/// [`Iso6358::max_slope`] without building the characteristic (used by config validation).
pub fn max_flow_slope(c: f64, b: f64, laminar_ratio: f64, t_up: f64) -> f64 {
    Iso6358::new(b, laminar_ratio, t_up).max_slope(c)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn continuous_at_the_segment_joints() {
        let f = Iso6358::new(0.3, 0.999, 293.15);
        assert_relative_eq!(f.phi(0.3 - 1e-12), f.phi(0.3 + 1e-12), epsilon = 1e-5);
        assert_relative_eq!(f.phi(0.999 - 1e-12), f.phi(0.999 + 1e-12), epsilon = 1e-6);
        assert_eq!(f.phi(1.0), 0.0);
    }

    #[test]
    fn monotone_decreasing_in_downstream_pressure() {
        let f = Iso6358::new(0.3, 0.999, 293.0);
        let mut last = f64::INFINITY;
        for i in 0..=1000 {
            let q = f.mass_flow(1e-8, 6e5, 6e5 * i as f64 / 1000.0);
            assert!(q <= last + 1e-18);
            last = q;
        }
    }

    #[test]
    fn antisymmetric_in_the_pressures() {
        let f = Iso6358::new(0.3, 0.999, 293.0);
        for (p1, p2) in [(6e5, 4e5), (2e5, 1.013e5), (5e5, 5.001e5)] {
            assert_relative_eq!(f.mass_flow(1e-8, p1, p2), -f.mass_flow(1e-8, p2, p1), max_relative = 1e-12);
        }
    }
}
