//! What the user asks for: the mode, the closed-loop poles, the FFIDZ settings and the command limit,
//! with their defaults and validation. (Why the defaults are what they are: see the module docs of
//! [`crate::control`].)

use serde::{Deserialize, Serialize};

use super::ControlError;

/// Which command the controller sends (the paper's section 4.1). Numbering = the FMU's `mode`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Mode {
    /// Plain pole placement: `u = u_pp`.
    #[serde(rename = "PP")]
    Pp = 1,
    /// Cascade inverse dead-zone: `u = DZ⁻¹(u_pp)`.
    #[serde(rename = "NGIDZ")]
    Ngidz = 2,
    /// Feed-forward switching inverse dead-zone (paper eq. 11): `u = u_pp + u_ff`.
    #[serde(rename = "FFIDZ")]
    Ffidz = 3,
}

impl Mode {
    pub const ALL: [Mode; 3] = [Mode::Pp, Mode::Ngidz, Mode::Ffidz];

    /// The paper's name (also the serde and CLI spelling).
    pub fn name(self) -> &'static str {
        match self {
            Mode::Pp => "PP",
            Mode::Ngidz => "NGIDZ",
            Mode::Ffidz => "FFIDZ",
        }
    }

    /// From the FMU's enumeration value (1, 2, 3).
    pub fn from_index(i: i64) -> Option<Mode> {
        match i {
            1 => Some(Mode::Pp),
            2 => Some(Mode::Ngidz),
            3 => Some(Mode::Ffidz),
            _ => None,
        }
    }
}

impl std::str::FromStr for Mode {
    type Err = ControlError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Mode::ALL
            .into_iter()
            .find(|m| m.name().eq_ignore_ascii_case(s))
            .ok_or_else(|| ControlError::Spec(format!("unknown mode `{s}` (expected PP, NGIDZ or FFIDZ)")))
    }
}

impl std::fmt::Display for Mode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Desired closed-loop poles: a dominant pair (ζ, ωn) mapped by z = e^{sTs}, the rest at the origin.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PoleSpec {
    pub zeta: f64,
    /// Natural frequency in rad/s.
    pub wn: f64,
}

/// FFIDZ settings: `lc` limits chattering, `e_se` is the steady-state band on |r − y| (m).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CompensatorParams {
    pub lc: f64,
    pub e_se: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ControllerSpec {
    pub poles: PoleSpec,
    pub mode: Mode,
    pub comp: CompensatorParams,
    /// Command limit in V.
    pub u_max: f64,
}

impl Default for PoleSpec {
    fn default() -> Self {
        PoleSpec { zeta: DEFAULT_ZETA, wn: DEFAULT_WN }
    }
}

impl Default for CompensatorParams {
    fn default() -> Self {
        CompensatorParams { lc: DEFAULT_LC, e_se: DEFAULT_E_SE }
    }
}

impl Default for ControllerSpec {
    /// FFIDZ (the mode users want, and the FMU default), default poles and compensator, ±5 V.
    fn default() -> Self {
        ControllerSpec {
            poles: PoleSpec::default(),
            mode: Mode::Ffidz,
            comp: CompensatorParams::default(),
            u_max: DEFAULT_U_MAX,
        }
    }
}

/// Default damping: overdamped, so the dominant pair is real (no overshoot from the poles).
/// Chosen with ωn, lc and e_se on the virtual rig: see [`DEFAULT_WN`].
pub const DEFAULT_ZETA: f64 = 2.0;
/// Default natural frequency (rad/s). With ζ = 2 the dominant pole is at s ≈ −2.4 rad/s and the
/// rig's 100 mm step rises in ≈ 0.9 s. Faster designs (ωn ≥ 16) raise the loop gain so much that
/// plain PP already stalls within ≈ 0.2 mm of the target, and the three controllers' steady-state
/// errors drown in the sensor noise; at ωn ≈ 10 the dead-zone matters as on the paper's rig.
/// (ζ, ωn, lc, e_se) = (2, 9, 0.6, 25 mm) were chosen for the identified integrator (A(1) = 0, the
/// identification's default) on a grid of ωn 8–11, ζ 1.5–2.5, lc 0.5–1 and e_se 5–40 mm, scored on
/// seeds 1–16 against every paper finding the tests check, the error ordering first
/// (`examples/load_trend.rs`): 16 of 16 with the ordering, 13 with every finding. On seeds 17–40,
/// run after the choice, the ordering holds on 24 of 24 and every finding on 18; most misses are a
/// 25 mm step at 23.5 kg still hunting at the end of its 3 s run. With lc = 0.5, the choice for
/// the free fit, the ordering fails on 5 of 40 seeds: without the free fit's bias NGIDZ rests
/// closer, and FFIDZ needs a firmer push to beat it. README, "Against the paper".
pub const DEFAULT_WN: f64 = 9.0;
/// Default FFIDZ chattering limiter: in the band FFIDZ leaves a residual dead band of
/// (b − lc·b̂)/(1 + lc/m) in u_pp (b̂ = the model's break point). The identified b̂ includes
/// breakaway friction and exceeds the spool's own overlap; lc = 0.6 keeps lc·b̂ (≈ 0.55 V) well inside
/// the spool band (−1.0 to 0.8 V), so the feed-forward alone never opens the valve. At lc = 0.8 it
/// reaches ≈ 0.74 V, within noise and u_pp's share of the right edge, and in the sweeps 0.8–1 hunt
/// around the target.
pub const DEFAULT_LC: f64 = 0.6;
/// Default FFIDZ band on |r − y| (m). It must exceed the error at which plain PP stalls in the dead
/// band, max(b_r, −b_l)·F(1)/G(1) (a few mm with the default poles), or FFIDZ never engages; 25 mm
/// covers it with margin and keeps the switch off during most of a 100 mm or larger step.
pub const DEFAULT_E_SE: f64 = 0.025;
/// Default command limit (V).
pub const DEFAULT_U_MAX: f64 = 5.0;

impl PoleSpec {
    pub fn validate(&self, ts: f64) -> Result<(), ControlError> {
        let bad = |m: String| Err(ControlError::Spec(m));
        if !(self.zeta.is_finite() && self.zeta > 0.0) {
            return bad(format!("damping zeta must be positive (got {})", self.zeta));
        }
        if !(self.wn.is_finite() && self.wn > 0.0) {
            return bad(format!("natural frequency wn must be positive, in rad/s (got {})", self.wn));
        }
        if !(ts.is_finite() && ts > 0.0) {
            return bad(format!("sample period Ts must be positive (got {ts})"));
        }
        let wd = self.wn * (1.0 - self.zeta * self.zeta).max(0.0).sqrt();
        if wd * ts >= std::f64::consts::PI {
            return bad(format!(
                "the pole pair aliases: damped frequency {wd:.4} rad/s is above the Nyquist frequency \
                 π/Ts = {:.4} rad/s; lower wn or raise zeta",
                std::f64::consts::PI / ts
            ));
        }
        Ok(())
    }
}

impl CompensatorParams {
    pub fn validate(&self) -> Result<(), ControlError> {
        if !(self.lc.is_finite() && self.lc > 0.0 && self.lc <= 1.0) {
            return Err(ControlError::Spec(format!("lc must satisfy 0 < lc <= 1 (got {})", self.lc)));
        }
        if !(self.e_se.is_finite() && self.e_se >= 0.0) {
            return Err(ControlError::Spec(format!(
                "e_se (steady-state band, m) must be non-negative (got {})",
                self.e_se
            )));
        }
        Ok(())
    }
}

impl ControllerSpec {
    pub fn validate(&self, ts: f64) -> Result<(), ControlError> {
        self.poles.validate(ts)?;
        self.comp.validate()?;
        if !(self.u_max.is_finite() && self.u_max > 0.0) {
            return Err(ControlError::Spec(format!("u_max must be positive, in V (got {})", self.u_max)));
        }
        Ok(())
    }
}
