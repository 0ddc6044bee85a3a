//! The native Rust equivalent of an EpaController + EpaPlant pair, built from the FMUs' own
//! start values (variable names of DESIGN.md §4): the reference the FMI loop must reproduce
//! sample for sample, and the native peer of the Epa case in benches/fmi_step.rs.
#![allow(dead_code)]

use epa::control::{CompensatorParams, Controller, ControllerSpec, Mode, PoleSpec};
use epa::cosim::{ModelInfo, Value};
use epa::model::{Arx, DeadZone, Hammerstein, HammersteinSim};

fn real(info: &ModelInfo, name: &str) -> Result<f64, String> {
    match info.variable(name).and_then(|v| v.start.clone()) {
        Some(Value::Real(x)) => Ok(x),
        other => Err(format!("{}: no Real start value for {name} ({other:?})", info.model_identifier)),
    }
}

fn int(info: &ModelInfo, name: &str) -> Result<i64, String> {
    match info.variable(name).and_then(|v| v.start.clone()) {
        Some(Value::Integer(x)) => Ok(x as i64),
        other => Err(format!("{}: no Integer start value for {name} ({other:?})", info.model_identifier)),
    }
}

/// `a[1..]`, `b[1..]` with the unused (zero) tail removed.
fn coefficients(info: &ModelInfo, base: &str) -> Result<Vec<f64>, String> {
    let mut c = Vec::new();
    for i in 1.. {
        let name = format!("{base}[{i}]");
        if info.variable(&name).is_none() {
            break;
        }
        c.push(real(info, &name)?);
    }
    while c.last() == Some(&0.0) {
        c.pop();
    }
    Ok(c)
}

/// The Hammerstein model an FMU declares (plant, or the controller's design model), and Ts.
pub fn model_of(info: &ModelInfo) -> Result<(Hammerstein, f64), String> {
    let dz = DeadZone::new(
        real(info, "deadzone.b_l")?,
        real(info, "deadzone.b_r")?,
        real(info, "deadzone.m_l")?,
        real(info, "deadzone.m_r")?,
    )
    .map_err(|e| e.to_string())?;
    let arx = Arx::new(coefficients(info, "a")?, coefficients(info, "b")?, int(info, "nk")? as usize)
        .map_err(|e| e.to_string())?;
    Ok((Hammerstein::new(dz, arx).map_err(|e| e.to_string())?, real(info, "Ts")?))
}

/// The native controller and plant equivalent to the two FMUs' defaults.
pub fn native_pair(ctrl: &ModelInfo, plant: &ModelInfo) -> Result<(Controller, HammersteinSim), String> {
    let (design_model, ts) = model_of(ctrl)?;
    let spec = ControllerSpec {
        poles: PoleSpec { zeta: real(ctrl, "poles.zeta")?, wn: real(ctrl, "poles.wn")? },
        mode: Mode::from_index(int(ctrl, "mode")?).ok_or("controller: mode start value is not 1, 2 or 3")?,
        comp: CompensatorParams { lc: real(ctrl, "lc")?, e_se: real(ctrl, "e_se")? },
        u_max: real(ctrl, "u_max")?,
    };
    let c = Controller::new(&design_model, &spec, ts).map_err(|e| e.to_string())?;
    let (plant_model, plant_ts) = model_of(plant)?;
    let y0 = real(plant, "y0")?;
    Ok((c, HammersteinSim::new(plant_model, plant_ts, y0)))
}
