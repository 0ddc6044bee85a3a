//! The dead-zone compensators of the paper's section 4.1, as a map from the linear command `u_pp`
//! to the valve command `u`. At any sample the map is affine, `u = gain · u_pp + offset`, with the
//! branch chosen by the mode, the sign of u_pp (NGIDZ) or the error (FFIDZ): the controller inverts
//! it when the command is clipped, to keep the linear recursion consistent (anti-windup).

use super::{CompensatorParams, Mode};
use crate::model::DeadZone;

/// `u = gain · u_pp + offset` on the active branch.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Branch {
    pub gain: f64,
    pub offset: f64,
}

impl Branch {
    const IDENTITY: Branch = Branch { gain: 1.0, offset: 0.0 };

    #[inline]
    pub fn apply(&self, u_pp: f64) -> f64 {
        self.gain * u_pp + self.offset
    }

    /// The `u_pp` this branch maps to `u` (the gain is always positive).
    #[inline]
    pub fn invert(&self, u: f64) -> f64 {
        (u - self.offset) / self.gain
    }
}

/// Whether FFIDZ's switch is on: SE = `|e| ≤ e_se` on the current sample (see the module docs of
/// [`crate::control`] for why this reading).
#[inline]
pub fn in_steady_state_band(e: f64, comp: &CompensatorParams) -> bool {
    e.abs() <= comp.e_se
}

/// The active branch for the linear command `u_pp` and the error `e = r − y` (for a plant whose
/// gain B(1) is negative, the controller passes `−e`: see the module docs of [`crate::control`]).
///
/// - PP: identity.
/// - NGIDZ: `DZ⁻¹(u_pp)`: `u_pp/m_r + b_r` for u_pp > 0, `u_pp/m_l + b_l` for u_pp < 0, 0 at 0.
/// - FFIDZ (eq. 11): `u_pp + lc·(u_pp/m_r + b_r)` when SE ∧ e > 0, `u_pp + lc·(u_pp/m_l + b_l)`
///   when SE ∧ e ≤ 0, `u_pp` outside the band. (e = 0 exactly is inside the band and takes the
///   left branch, as ¬DE: it only happens on a sample where the position is exactly on target.)
#[inline]
pub fn branch(mode: Mode, dz: &DeadZone, comp: &CompensatorParams, u_pp: f64, e: f64) -> Branch {
    match mode {
        Mode::Pp => Branch::IDENTITY,
        Mode::Ngidz => {
            if u_pp > 0.0 {
                Branch { gain: 1.0 / dz.m_r, offset: dz.b_r }
            } else if u_pp < 0.0 {
                Branch { gain: 1.0 / dz.m_l, offset: dz.b_l }
            } else {
                Branch::IDENTITY
            }
        }
        Mode::Ffidz => {
            if !in_steady_state_band(e, comp) {
                Branch::IDENTITY
            } else if e > 0.0 {
                Branch { gain: 1.0 + comp.lc / dz.m_r, offset: comp.lc * dz.b_r }
            } else {
                Branch { gain: 1.0 + comp.lc / dz.m_l, offset: comp.lc * dz.b_l }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn dz() -> DeadZone {
        DeadZone::new(-1.0, 0.8, 0.9, 1.1).unwrap()
    }

    #[test]
    fn ngidz_is_the_model_inverse() {
        let c = CompensatorParams { lc: 0.5, e_se: 0.01 };
        for v in [-2.0, -0.3, 0.0, 0.2, 3.0] {
            let u = branch(Mode::Ngidz, &dz(), &c, v, 0.0).apply(v);
            assert_relative_eq!(u, dz().inverse(v), epsilon = 1e-15);
        }
    }

    #[test]
    fn ffidz_is_equation_11() {
        let (c, d) = (CompensatorParams { lc: 0.4, e_se: 0.01 }, dz());
        let v = 0.3;
        // SE ∧ DE: u = u_pp + lc (u_pp/m_r + b_r)
        assert_relative_eq!(branch(Mode::Ffidz, &d, &c, v, 0.005).apply(v), v + 0.4 * (v / 1.1 + 0.8));
        // SE ∧ ¬DE: u = u_pp + lc (u_pp/m_l + b_l)
        assert_relative_eq!(branch(Mode::Ffidz, &d, &c, v, -0.005).apply(v), v + 0.4 * (v / 0.9 - 1.0));
        // outside the band: u = u_pp
        assert_relative_eq!(branch(Mode::Ffidz, &d, &c, v, 0.02).apply(v), v);
        assert_relative_eq!(branch(Mode::Pp, &d, &c, v, 0.0).apply(v), v);
    }

    #[test]
    fn invert_undoes_apply() {
        let b = Branch { gain: 1.7, offset: -0.4 };
        assert_relative_eq!(b.invert(b.apply(0.37)), 0.37, epsilon = 1e-15);
    }
}
