//! 2-DOF pole placement (paper eqs. 4–10) in the RST form `F(q) u(t) = H r(t) − G(q) y(t)`:
//! T from the pole specification, F and G from the Diophantine equation, `H = T(1)/B(1)`.
//! With this H the linear closed loop `y = B H / T · r` has unit static gain.

use nalgebra::Complex;
use serde::{Deserialize, Serialize};

use super::{diophantine, poly, ControlError, PoleSpec};
use crate::model::{Arx, DeadZone};

/// The solved 2-DOF design `F u = H r − G y`, coefficients by power of q⁻¹ (`f[0] = 1`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RstDesign {
    pub f: Vec<f64>,
    pub g: Vec<f64>,
    pub h: f64,
    /// The closed-loop characteristic polynomial T (monic).
    pub t: Vec<f64>,
}

impl PoleSpec {
    /// The dominant pair in z: `z = e^{s Ts}` of `s² + 2ζωn s + ωn²` (complex for ζ < 1, real and
    /// distinct for ζ > 1, a double real pole for ζ = 1).
    pub fn dominant_poles(&self, ts: f64) -> [Complex<f64>; 2] {
        let (z, w) = (self.zeta, self.wn);
        let s = if z < 1.0 {
            let wd = w * (1.0 - z * z).sqrt();
            [Complex::new(-z * w, wd), Complex::new(-z * w, -wd)]
        } else {
            let d = w * (z * z - 1.0).sqrt();
            [Complex::new(-z * w + d, 0.0), Complex::new(-z * w - d, 0.0)]
        };
        s.map(|si| (si * ts).exp())
    }

    /// The monic T of the given degree (≥ 2): the dominant pair, the other poles at the origin
    /// (deadbeat: they only add pure delays to the observer, not dynamics).
    pub fn characteristic(&self, ts: f64, degree: usize) -> Vec<f64> {
        let mut t = poly::from_roots(&self.dominant_poles(ts));
        t.resize(degree.max(2) + 1, 0.0);
        t
    }
}

/// Design the RST controller for the ARX part of the model (the dead-zone is handled by the
/// compensators). The degree of T is na + nb + nk − 1.
pub fn design(arx: &Arx, poles: &PoleSpec, ts: f64) -> Result<RstDesign, ControlError> {
    arx.validate().map_err(|e| ControlError::Spec(e.to_string()))?;
    poles.validate(ts)?;
    if arx.na() == 0 {
        return Err(ControlError::Spec(
            "the ARX model has na = 0 (no output dynamics): pole placement needs na ≥ 1".into(),
        ));
    }
    let a = arx.a_poly();
    let b = arx.b_poly_delayed();
    let degree = arx.na() + arx.nb() + arx.nk - 1;
    let t = poles.characteristic(ts, degree);
    let sol = diophantine::solve(&a, &b, &t)?;
    let b1 = poly::eval_at_one(&b);
    let bnorm: f64 = b.iter().map(|v| v.abs()).sum();
    if b1.abs() <= 1e-9 * bnorm {
        return Err(ControlError::Design(format!(
            "B(1) = {b1:.3e}: the model has no static gain from u to y, so H = T(1)/B(1) is undefined"
        )));
    }
    let h = poly::eval_at_one(&t) / b1;
    // A gain so far out of range (|b| near 1e308) that the design over- or underflows would give
    // a controller that sends nothing or infinity: refuse it by name.
    let finite = sol.f.iter().chain(&sol.g).all(|v| v.is_finite());
    if !finite || !h.is_normal() || !sol.g.iter().any(|v| v.is_normal()) {
        return Err(ControlError::Design(format!(
            "the design over- or underflows (H = {h:e}): the model's gain B(1) = {b1:e} is out of range"
        )));
    }
    Ok(RstDesign { f: sol.f, g: sol.g, h, t })
}

impl RstDesign {
    /// The closed-loop poles in z (roots of T).
    pub fn closed_loop_poles(&self) -> Vec<Complex<f64>> {
        poly::roots(&self.t).unwrap_or_default()
    }

    /// Proportional gain of the loop at rest, `G(1)/F(1)` in V/m: the command a static error of
    /// 1 m produces once the loop has settled (used to judge the dead band's effect).
    pub fn static_feedback_gain(&self) -> f64 {
        poly::eval_at_one(&self.g) / poly::eval_at_one(&self.f)
    }

    /// The error (m) at which plain PP stops in the dead band on an integrating plant:
    /// `max(b_r, −b_l) / (G(1)/F(1))`. FFIDZ's band `e_se` must exceed it to ever engage.
    pub fn dead_band_stall_error(&self, dz: &DeadZone) -> f64 {
        dz.b_r.max(-dz.b_l) / self.static_feedback_gain().abs()
    }
}
