//! Controller design and the three controllers compared in the paper (DESIGN.md §2):
//! polynomials and the Diophantine (Sylvester) solver, 2-DOF RST pole placement, PP / NGIDZ / FFIDZ,
//! the native closed loop, step metrics with MATLAB `stepinfo` conventions, and `controller.json`.
//!
//! # The control law, per sample
//! `u_pp = H r(t) − G(q) y(t) − (F(q) − 1) u_pp(t)` (the RST law `F u_pp = H r − G y`), then the
//! compensator of the mode maps u_pp to the valve command, then `u` is clipped to ±u_max:
//! - PP: `u = u_pp`;
//! - NGIDZ: `u = DZ⁻¹(u_pp)` (model inverse: `u_pp/m_r + b_r` above 0, `u_pp/m_l + b_l` below);
//! - FFIDZ (eq. 11): `u = u_pp + lc·(u_pp/m_r + b_r)` if SE ∧ DE, `u_pp + lc·(u_pp/m_l + b_l)` if
//!   SE ∧ ¬DE, else `u_pp`; DE = `e > 0`, `e = r − y`. (The paper's plant rises with the
//!   command. For one that falls, B(1) < 0, as with a reversed sensor, DE is `e < 0`: DE says the
//!   valve must open to the right, and eq. 11 taken literally would push away from the target.)
//!
//! **What the F recursion remembers: the linear command u_pp**, the paper's controller output, since
//! the compensation exists to make the plant see ≈ u_pp. When the command is clipped it remembers
//! instead the u_pp that the active (affine) compensator branch maps to the clipped u — the
//! classical RST anti-windup with observer polynomial 1, which matches T's extra poles at the
//! origin; without clipping the two are identical. **Bumpless start**: on the first sample after
//! [`Controller::new`] or [`Controller::reset`] the history is taken as at rest at the measured
//! position with the valve at null. **NaN**: a non-finite r or y gives u = 0 (valve at null) and
//! enters the history as "u_pp = 0, position unchanged"; the state stays finite, and the next finite
//! sample resumes from it. Per step the controller does not allocate (fixed-length histories).
//!
//! # The SE reading
//! SE is `|e| ≤ e_se` evaluated on the current sample only (memoryless; no latch, no hysteresis).
//! Why: it is the literal reading of eq. 11's Boolean product SE·DE evaluated at t; it keeps the
//! controller's state equal to the RST state (simple FMU state, Jacobi/Gauss-Seidel equivalence);
//! and a latch would keep pushing after an overshoot. The paper calls the band "the steady-state
//! error", but for it to act at all the band must contain the error at which plain PP *stalls* in
//! the dead band: on an integrating plant at rest `u_pp = (G(1)/F(1))·e`, so PP stops where
//! `u_pp` falls to the break point, `e_stall = max(b_r, −b_l)·F(1)/G(1)`
//! ([`RstDesign::dead_band_stall_error`]); with `e_se < e_stall` FFIDZ is PP. So e_se is read as the
//! *final-approach band* (the default 25 mm; `epa design` warns when it is below e_stall).
//!
//! # Steady state: what to expect (and what the tests check)
//! On an integrating plant (A(1) = 0, so H = G(1)) with true break point b and model break point b̂
//! (approach from below, slopes 1), the loop stops where the valve closes:
//! PP at `e = b/K`, NGIDZ at `e = (b − b̂)/K` (0 for an exact model), FFIDZ at
//! `e ≤ (b − lc·b̂)/((1 + lc)·K)`, with `K = G(1)/F(1)`. Hence FFIDZ beats NGIDZ exactly when
//! `lc > b̂/b`: when the dead band the plant shows at rest is wider than the identified one by more
//! than 1/lc (stiction at breakaway, a conservatively identified dead-zone) — which is when the
//! paper's ordering FFIDZ < NGIDZ < PP appears. On an exact model NGIDZ cancels the dead-zone and
//! wins on error, but its command jumps between ≈ b_l and ≈ b_r whenever u_pp changes sign (noise
//! is enough): it chatters, while FFIDZ (lc < 1) rests just short of the target with a steady
//! command.
//!
//! # Defaults ([`ControllerSpec::default`])
//! FFIDZ, ζ = 2, ωn = 9 rad/s, lc = 0.6, e_se = 25 mm, u_max = 5 V: see the constants
//! [`DEFAULT_ZETA`], [`DEFAULT_WN`], [`DEFAULT_LC`], [`DEFAULT_E_SE`] for the reasons.

mod closed_loop;
pub mod compensator;
mod controller;
pub mod diophantine;
mod file;
mod metrics;
pub mod poly;
mod rst;
mod spec;

pub use closed_loop::{closed_loop, random_steps, step_reference};
pub use controller::{Controller, Pending};
pub use file::{ControllerFile, CONTROLLER_FORMAT, CONTROLLER_VERSION};
pub use metrics::{step_metrics, StepMetrics};
pub use rst::{design, RstDesign};
pub use spec::{
    CompensatorParams, ControllerSpec, Mode, PoleSpec, DEFAULT_E_SE, DEFAULT_LC, DEFAULT_U_MAX, DEFAULT_WN,
    DEFAULT_ZETA,
};

#[derive(Debug, thiserror::Error)]
pub enum ControlError {
    #[error("invalid controller specification: {0}")]
    Spec(String),
    #[error("controller design failed: {0}")]
    Design(String),
    #[error("invalid controller file: {0}")]
    Invalid(String),
    #[error("cannot parse controller file: {0}")]
    Parse(String),
    #[error("{0}")]
    Io(String),
    #[error("{file}: {inner}")]
    InFile { file: String, inner: Box<ControlError> },
}
