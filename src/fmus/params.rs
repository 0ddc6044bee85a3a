//! The Hammerstein model parameters both FMUs declare (same names, same value references): the
//! plant simulates this model, the controller is designed for it.

use crate::fmi::{ModelError, Values, Variable};
use crate::model::{Arx, DeadZone, Hammerstein};

/// Maximum ARX orders an FMU exposes; unused coefficients are zero.
pub const NA_MAX: usize = 4;
pub const NB_MAX: usize = 4;
pub const NK_MAX: i32 = 4;

/// First VR of `a[1..NA_MAX]`.
pub const VR_A: u32 = 10;
/// First VR of `b[1..NB_MAX]`.
pub const VR_B: u32 = 20;
pub const VR_NK: u32 = 30;
pub const VR_B_L: u32 = 31;
pub const VR_B_R: u32 = 32;
pub const VR_M_L: u32 = 33;
pub const VR_M_R: u32 = 34;
pub const VR_TS: u32 = 36;

/// The value references of the ARX part and the sample period: what a design from the model
/// depends on (the dead zone only shapes the command afterwards).
pub fn arx_and_ts_vrs() -> Vec<u32> {
    let a = (0..NA_MAX as u32).map(|i| VR_A + i);
    let b = (0..NB_MAX as u32).map(|i| VR_B + i);
    a.chain(b).chain([VR_NK, VR_TS]).collect()
}

/// The parameter variables of a Hammerstein model, with start values from `model` and `ts`.
pub fn model_variables(model: &Hammerstein, ts: f64) -> Vec<Variable> {
    let mut v = Vec::new();
    for i in 0..NA_MAX {
        v.push(Variable::parameter(
            VR_A + i as u32,
            format!("a[{}]", i + 1),
            model.arx.a.get(i).copied().unwrap_or(0.0),
            None,
            format!("ARX denominator coefficient a_{0}: A(q) = 1 + a_1 q^-1 + ... + a_na q^-na (MATLAB arx convention); 0 beyond the order", i + 1),
        ));
    }
    for i in 0..NB_MAX {
        v.push(Variable::parameter(
            VR_B + i as u32,
            format!("b[{}]", i + 1),
            model.arx.b.get(i).copied().unwrap_or(0.0),
            Some("m/V"),
            format!("ARX numerator coefficient b_{0}: B(q) = b_1 + b_2 q^-1 + ..., acting on the dead-zone output u_d(t - nk); 0 beyond the order", i + 1),
        ));
    }
    v.push(Variable::integer_parameter(
        VR_NK,
        "nk",
        model.arx.nk as i32,
        1,
        NK_MAX,
        "ARX input delay in samples (>= 1: no direct feedthrough)",
    ));
    let dz = &model.deadzone;
    v.push(
        Variable::parameter(
            VR_B_L,
            "deadzone.b_l",
            dz.b_l,
            Some("V"),
            "Dead-zone left break point (<= 0): u_d = m_l (u - b_l) for u < b_l",
        )
        .range(None, Some(0.0)),
    );
    v.push(
        Variable::parameter(
            VR_B_R,
            "deadzone.b_r",
            dz.b_r,
            Some("V"),
            "Dead-zone right break point (>= 0): u_d = m_r (u - b_r) for u > b_r",
        )
        .range(Some(0.0), None),
    );
    v.push(
        Variable::parameter(
            VR_M_L,
            "deadzone.m_l",
            dz.m_l,
            None,
            "Dead-zone left slope (> 0; normalisation (m_l + m_r)/2 = 1, gain in B)",
        )
        .range(Some(0.0), None),
    );
    v.push(
        Variable::parameter(
            VR_M_R,
            "deadzone.m_r",
            dz.m_r,
            None,
            "Dead-zone right slope (> 0; normalisation (m_l + m_r)/2 = 1, gain in B)",
        )
        .range(Some(0.0), None),
    );
    v.push(
        Variable::parameter(
            VR_TS,
            "Ts",
            ts,
            Some("s"),
            "Sample period; fmi2DoStep accepts Ts or a whole multiple of it",
        )
        .range(Some(1e-6), None),
    );
    v
}

/// Coefficients up to the last non-zero one (trailing zeros are unused orders).
fn trimmed(mut c: Vec<f64>) -> Vec<f64> {
    while c.last() == Some(&0.0) {
        c.pop();
    }
    c
}

/// The Hammerstein model and Ts from the parameter values, validated.
pub fn read_model(values: &Values) -> Result<(Hammerstein, f64), ModelError> {
    let a = trimmed(values.reals(VR_A, NA_MAX));
    let b = trimmed(values.reals(VR_B, NB_MAX));
    if b.is_empty() {
        return Err(ModelError::parameter("b", format!("at least one of b[1..{NB_MAX}] must be non-zero")));
    }
    let nk = values.integer(VR_NK);
    if !(1..=NK_MAX).contains(&nk) {
        return Err(ModelError::parameter("nk", format!("must be in 1..={NK_MAX} (got {nk})")));
    }
    let dz = DeadZone::new(values.real(VR_B_L), values.real(VR_B_R), values.real(VR_M_L), values.real(VR_M_R))
        .map_err(|e| ModelError::parameter("deadzone", e.to_string()))?;
    let arx = Arx::new(a, b, nk as usize).map_err(|e| ModelError::parameter("a/b/nk", e.to_string()))?;
    let ts = values.real(VR_TS);
    if !(ts.is_finite() && ts > 0.0) {
        return Err(ModelError::parameter("Ts", format!("must be positive (got {ts})")));
    }
    let model = Hammerstein::new(dz, arx).map_err(|e| ModelError::parameter("model", e.to_string()))?;
    Ok((model, ts))
}
