//! Piston + load motion: implicit (time-stepping) friction with stiction, play, hard end stops.
//!
//! Each internal step solves `m (v' − v) = h (F − b v') − h F_f ∂|v'|` for v': friction is
//! treated as a set-valued force, so the body sticks exactly (no chatter, no velocity sign
//! flipping) whenever the drive impulse cannot overcome the friction level during the step; the
//! level follows a Stribeck curve `F_c + (F_s − F_c) exp(−(v/v_s)²)` evaluated at the start of
//! the step (at rest: the breakaway force F_s). Position follows with the new velocity
//! (semi-implicit Euler). The load is a second body coupled to the piston through a gap
//! (backlash); with no gap it is rigidly attached. Contacts are perfectly inelastic.

use super::config::G_N;

/// Friction of the load's guide per unit normal force (m_load·g): its levels scale with the load,
/// so a load change changes them too.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct GuideFriction {
    /// Coulomb coefficient μ (-).
    pub(crate) coeff: f64,
    /// Breakaway/Coulomb ratio (-), ≥ 1.
    pub(crate) stiction_ratio: f64,
    /// Viscous coefficient per kg of load (N·s/m/kg).
    pub(crate) viscous_per_kg: f64,
}

/// Friction parameters of one sliding contact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Friction {
    pub(crate) coulomb: f64,
    pub(crate) stiction: f64,
    pub(crate) stribeck_v: f64,
    pub(crate) viscous: f64,
}

impl Friction {
    /// Friction force magnitude available at velocity `v` (Stribeck curve).
    #[inline]
    pub(crate) fn level(&self, v: f64) -> f64 {
        let extra = self.stiction - self.coulomb;
        if extra <= 0.0 {
            return self.coulomb;
        }
        let r = v / self.stribeck_v;
        let r2 = r * r;
        if r2 > 40.0 {
            self.coulomb
        } else {
            self.coulomb + extra * (-r2).exp()
        }
    }
}

/// The implicit friction step of one body of mass `m` driven by `force` for `h`, with friction
/// magnitude `level` and viscous coefficient `viscous`. Returns the new velocity.
#[inline]
pub(crate) fn friction_step(m: f64, v: f64, force: f64, h: f64, level: f64, viscous: f64) -> f64 {
    let p = m * v + h * force;
    let stop = h * level;
    if p.abs() <= stop {
        0.0
    } else {
        (p - stop.copysign(p)) / (m + h * viscous)
    }
}

/// Piston (+rod) and load. The load sits `gap` = x_load − x_piston ∈ [−w/2, w/2] from the piston.
#[derive(Debug, Clone)]
pub(crate) struct Mechanics {
    pub(crate) x: f64,
    pub(crate) v: f64,
    pub(crate) gap: f64,
    pub(crate) v_load: f64,
    m_piston: f64,
    pub(crate) m_load: f64,
    seal: Friction,
    guide: GuideFriction,
    half_play: f64,
    stroke: f64,
    restitution: f64,
}

impl Mechanics {
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn new(
        x0: f64,
        m_piston: f64,
        m_load: f64,
        seal: Friction,
        guide: GuideFriction,
        play: f64,
        stroke: f64,
        restitution: f64,
    ) -> Self {
        Mechanics {
            x: x0,
            v: 0.0,
            gap: 0.0,
            v_load: 0.0,
            m_piston,
            m_load,
            seal,
            guide,
            half_play: 0.5 * play,
            stroke,
            restitution,
        }
    }

    /// Sensed (load) position.
    #[inline]
    pub(crate) fn x_load(&self) -> f64 {
        self.x + self.gap
    }

    /// The guide's friction as a contact of the load's current mass (Stribeck smoothing of the
    /// seals).
    #[inline]
    fn guide_friction(&self) -> Friction {
        // Same evaluation order as μ·m·g everywhere (bit-identical to the Coulomb-only guide).
        let coulomb = self.guide.coeff * self.m_load * G_N;
        Friction {
            coulomb,
            stiction: coulomb * self.guide.stiction_ratio,
            stribeck_v: self.seal.stribeck_v,
            viscous: self.guide.viscous_per_kg * self.m_load,
        }
    }

    /// Advance by `h` with the drive force `force` on the piston (pressures, atmosphere,
    /// external buffers; friction excluded). Returns the piston displacement of the step.
    #[inline]
    pub(crate) fn step(&mut self, force: f64, h: f64) -> f64 {
        let seal_level = self.seal.level(self.v);
        let guide = self.guide_friction();
        let viscous = self.seal.viscous + guide.viscous;
        let (mut v_new, gap_new, coupled) = if self.half_play == 0.0 {
            let m = self.m_piston + self.m_load;
            let v = friction_step(m, self.v, force, h, seal_level + guide.level(self.v), viscous);
            (v, 0.0, true)
        } else {
            let vp = friction_step(self.m_piston, self.v, force, h, seal_level, self.seal.viscous);
            let vl = friction_step(self.m_load, self.v_load, 0.0, h, guide.level(self.v_load), guide.viscous);
            let gap = self.gap + h * (vl - vp);
            if gap.abs() > self.half_play {
                // Contact: both bodies share one velocity (inelastic), momentum + impulse conserved;
                // both contacts' friction levels are taken at that shared velocity.
                let m = self.m_piston + self.m_load;
                let p = self.m_piston * self.v + self.m_load * self.v_load;
                let level = self.seal.level(p / m) + guide.level(p / m);
                let v = friction_step(m, p / m, force, h, level, viscous);
                (v, gap.clamp(-self.half_play, self.half_play), true)
            } else {
                self.v_load = vl;
                (vp, gap, false)
            }
        };
        // At a contact the load (the sensed body) moves on continuously with the shared velocity
        // and the piston takes up what is left of the gap (it crossed it at its free velocity).
        let mut x_new = if coupled { self.x_load() + h * v_new - gap_new } else { self.x + h * v_new };
        if x_new < 0.0 {
            x_new = 0.0;
            if v_new < 0.0 {
                v_new *= -self.restitution;
            }
        } else if x_new > self.stroke {
            x_new = self.stroke;
            if v_new > 0.0 {
                v_new *= -self.restitution;
            }
        }
        if coupled {
            self.v_load = v_new;
        }
        let dx = x_new - self.x;
        self.x = x_new;
        self.v = v_new;
        self.gap = gap_new;
        dx
    }

    /// Change the load mass by `delta` (kg). Added mass is picked up at rest (momentum is
    /// conserved, the assembly slows); removed mass leaves with the load's velocity.
    pub(crate) fn change_load(&mut self, delta: f64) {
        let new_m = (self.m_load + delta).max(0.0);
        if delta > 0.0 {
            if self.half_play == 0.0 {
                let m_old = self.m_piston + self.m_load;
                self.v *= m_old / (self.m_piston + new_m);
                self.v_load = self.v;
            } else if new_m > 0.0 {
                self.v_load *= self.m_load / new_m;
            }
        }
        self.m_load = new_m;
    }

    /// Put the assembly at rest at `x` with the load centred in the play.
    pub(crate) fn place(&mut self, x: f64) {
        self.x = x;
        self.v = 0.0;
        self.gap = 0.0;
        self.v_load = 0.0;
    }

    /// The friction force magnitude needed to break the assembly away from rest.
    pub(crate) fn breakaway_force(&self) -> f64 {
        self.seal.stiction + self.guide_friction().stiction
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn guide(coeff: f64) -> GuideFriction {
        GuideFriction { coeff, stiction_ratio: 1.0, viscous_per_kg: 0.0 }
    }

    fn seal() -> Friction {
        Friction { coulomb: 20.0, stiction: 26.0, stribeck_v: 0.01, viscous: 40.0 }
    }

    #[test]
    fn sticks_below_breakaway_and_slides_above() {
        let mut m = Mechanics::new(0.25, 1.0, 8.2, seal(), guide(0.0), 0.0, 0.5, 0.0);
        for _ in 0..10_000 {
            m.step(25.9, 1e-4);
        }
        assert_eq!((m.x, m.v), (0.25, 0.0));
        m.step(26.1, 1e-4);
        assert!(m.v > 0.0);
    }

    #[test]
    fn sliding_decelerates_at_coulomb_plus_viscous_rate() {
        // No drive, fast motion: m dv/dt = −F_c − b v, decay to rest in finite time.
        let f = Friction { stiction: 20.0, ..seal() };
        let mut m = Mechanics::new(0.25, 1.0, 9.0, f, guide(0.0), 0.0, 0.5, 0.0);
        m.v = 0.5;
        let h = 1e-5;
        let mut t = 0.0;
        while m.v > 0.0 {
            m.step(0.0, h);
            t += h;
        }
        // Analytic stop time of m v' = −F_c − b v: t = (m/b) ln(1 + b v0 / F_c).
        let t_ref = (10.0 / 40.0) * (1.0f64 + 40.0 * 0.5 / 20.0).ln();
        assert_relative_eq!(t, t_ref, max_relative = 1e-3);
    }

    #[test]
    fn guide_stiction_raises_breakaway_by_the_load_weight() {
        // Breakaway = seal stiction + ratio·μ·m_load·g = 26 + 1.5·0.1·8.2·g_n ≈ 38.06 N.
        let g = GuideFriction { coeff: 0.1, stiction_ratio: 1.5, viscous_per_kg: 0.0 };
        let mut m = Mechanics::new(0.25, 1.0, 8.2, seal(), g, 0.0, 0.5, 0.0);
        let f_break = 26.0 + 1.5 * 0.1 * 8.2 * G_N;
        assert_relative_eq!(m.breakaway_force(), f_break, max_relative = 1e-12);
        for _ in 0..10_000 {
            m.step(f_break - 0.05, 1e-4);
        }
        assert_eq!((m.x, m.v), (0.25, 0.0));
        m.step(f_break + 0.05, 1e-4);
        assert!(m.v > 0.0);
    }

    #[test]
    fn guide_viscous_and_coulomb_scale_with_the_load() {
        // No drive, fast motion: (m_p + m_l) v' = −(F_c + μ m_l g) − (b + c m_l) v stops at
        // t = (m/b_tot) ln(1 + b_tot v0 / F_tot) (same analytic form as the seals alone).
        let f = Friction { stiction: 20.0, ..seal() };
        let g = GuideFriction { coeff: 0.2, stiction_ratio: 1.0, viscous_per_kg: 5.0 };
        for m_load in [3.1, 23.5] {
            let mut m = Mechanics::new(0.25, 1.0, m_load, f, g, 0.0, 0.5, 0.0);
            m.v = 0.5;
            let h = 1e-5;
            let mut t = 0.0;
            while m.v > 0.0 {
                m.step(0.0, h);
                t += h;
            }
            let (mass, b, fc) = (1.0 + m_load, 40.0 + 5.0 * m_load, 20.0 + 0.2 * m_load * G_N);
            let t_ref = (mass / b) * (1.0f64 + b * 0.5 / fc).ln();
            assert_relative_eq!(t, t_ref, max_relative = 1e-3);
        }
    }

    #[test]
    fn hard_stops_hold_with_a_pushing_force() {
        let mut m = Mechanics::new(0.49, 1.0, 8.2, seal(), guide(0.0), 0.0, 0.5, 0.0);
        for _ in 0..20_000 {
            m.step(500.0, 1e-4);
            assert!(m.x <= 0.5);
        }
        assert_eq!(m.x, 0.5);
        assert_eq!(m.v, 0.0);
    }

    #[test]
    fn play_lets_the_piston_move_before_the_load() {
        let mut m = Mechanics::new(0.25, 1.0, 8.2, seal(), guide(0.02), 0.004, 0.5, 0.0);
        // Push gently: the piston crosses its half gap before dragging the load along.
        let mut steps = 0;
        while m.gap > -0.002 + 1e-12 {
            // Until contact the load (guide friction, no drive) stays exactly where it was.
            assert_relative_eq!(m.x_load(), 0.25, epsilon = 1e-12);
            m.step(60.0, 1e-4);
            steps += 1;
            assert!(steps < 100_000);
        }
        // The piston crossed its half gap (the load moves at most one step at contact).
        assert!(m.x > 0.25 + 0.002 - 1e-4 * m.v - 1e-12);
        let x_load_at_contact = m.x_load();
        for _ in 0..1000 {
            m.step(60.0, 1e-4);
        }
        assert_relative_eq!(m.gap, -0.002, epsilon = 1e-12);
        assert!(m.x_load() > x_load_at_contact);
    }

    #[test]
    fn at_contact_the_seal_friction_is_taken_at_the_shared_velocity() {
        // A light piston coasting at 0.04 m/s (4× the Stribeck velocity: the seal is at its
        // Coulomb level, 0 here) hits a resting 99 kg load. The shared velocity, 0.4 mm/s, is deep
        // in the stiction regime (50 N): h·50 N = 0.05 N·s ≥ the momentum 0.04 N·s, so the assembly
        // sticks in that step. Taken at the piston's own velocity, the seal would let it slide on.
        let seal = Friction { coulomb: 0.0, stiction: 50.0, stribeck_v: 0.01, viscous: 0.0 };
        let mut m = Mechanics::new(0.25, 1.0, 99.0, seal, guide(0.0), 0.004, 0.5, 0.0);
        m.v = 0.04;
        m.gap = -0.002 + 1e-6; // one step from contact
        m.step(0.0, 1e-3);
        assert_eq!(m.gap, -0.002, "contact made");
        assert_eq!((m.v, m.v_load), (0.0, 0.0), "the assembly sticks at the shared velocity");
    }
}
