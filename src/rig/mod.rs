//! Physics-based virtual rig: proportional 5/3 valve + double-acting cylinder + load + sensor,
//! with switchable physical effects (DESIGN.md §1, §7).
//!
//! It is the embedded default plant: identification recordings are made on it, the paper's
//! experiment is reproduced on it, and diagnosis proofs record from it with [`Effects`] on.
//!
//! Physics, in the order a command travels (SI units throughout):
//! - **valve**: command clipped to ±u_max, optional driver saturation and transport
//!   delay, first-order spool lag, asymmetric overlap b_l < 0 < b_r (the dead-zone the
//!   identification must find), linear metering beyond it;
//! - **orifices** ([`orifice`]): ISO 6358 mass flow (sonic conductance C, critical ratio b) on the
//!   four paths supply→A, A→exhaust, supply→B, B→exhaust, reverse flow included;
//! - **chambers**: Richer & Hurmuzlu (2000) polytropic pressure dynamics with position-dependent
//!   volumes and dead volumes;
//! - **mechanics**: piston + load mass, viscous + Coulomb friction with stiction
//!   (Stribeck), load guide friction proportional to the load weight (Coulomb, optional stiction
//!   and viscous), hard end stops at 0 and the stroke, optional play and
//!   buffer;
//! - **sensor**: load position + optional drift + seeded Gaussian noise (+ optional quantisation).
//!
//! Sign convention: u > 0 extends (x grows). Typical numbers at the nominal config (8.2 kg):
//! - the valve passes no air for b_l = −1.0 V ≤ u ≤ b_r = +0.8 V (motion from rest starts just
//!   beyond: at 0.85 V / −1.05 V the mean speed is ±15 mm/s);
//! - steady full-opening speed (choked exhaust) 0.708 m/s extending, 0.595 m/s retracting, almost
//!   load-independent; from rest over the 0.5 m stroke the mean speed is higher (~0.75 m/s)
//!   because the exhaust chamber is pre-charged at mid pressure;
//! - velocity per volt beyond the break points ≈ 0.169 (m/s)/V extending, 0.149 (m/s)/V
//!   retracting: m_r/m_l ≈ 1.13, i.e. m_r ≈ 1.06, m_l ≈ 0.94 with (m_l + m_r)/2 = 1 and a
//!   velocity gain ≈ 0.159 (m/s)/V (1.6 mm per V per 10 ms sample);
//! - air-spring mode at mid stroke ≈ 3 Hz at 8.2 kg (≈ 2 Hz at 23.5 kg), lightly damped.
//!
//! Chamber pressures stay in [atmosphere, supply] except by compression/expansion of a chamber
//! (cushioning peaks of up to ~1.6 × supply when a heavy load is braked near a stop): the valve
//! flows alone always pull a pressure back into the range.
mod config;
mod effects;
mod error;
mod mechanics;
pub mod orifice;
mod sim;
mod valve;

pub use config::{RigConfig, GAMMA_AIR, G_N, R_AIR};
pub use effects::{
    Effects, LoadChange, SoftStop, StopSide, STICTION_FACTOR, SUPPLY_CEILING_PA, SUPPLY_FLOOR_PA, VOCABULARY,
};
pub use error::RigError;
pub use sim::{Rig, RigState};
