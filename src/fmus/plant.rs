//! `EpaPlant`: the Hammerstein model (dead-zone → ARX) as a Co-Simulation FMU.
//! Input `u` (V), output `y` (m); `y(t_k)` does not depend on `u(t_k)` (nk ≥ 1), and
//! `fmi2DoStep` applies `u(t_k)` over [t_k, t_k + Ts).

use serde::{Deserialize, Serialize};

use super::defaults;
use super::params::{self, VR_TS};
use crate::fmi::{DefaultExperiment, Deps, FmuModel, ModelError, ModelInfo, Values, Variable};
use crate::model::{HammersteinSim, Plant};

pub const VR_U: u32 = 0;
pub const VR_Y: u32 = 1;
pub const VR_Y0: u32 = 35;

/// The running plant: the model's stepping simulator (its state is the FMU state).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct EpaPlant {
    sim: HammersteinSim,
}

impl FmuModel for EpaPlant {
    fn info() -> ModelInfo {
        let (model, ts) = defaults::default_model();
        let mut variables = vec![
            Variable::input(
                VR_U,
                "u",
                0.0,
                Some("V"),
                "Valve command relative to the spool null, held over the communication step",
            ),
            Variable::output(
                VR_Y,
                "y",
                Some("m"),
                Deps::Only(vec![VR_Y0]),
                "Piston position y(t_k) at the current communication point (no direct feedthrough from u)",
            ),
        ];
        variables.extend(params::model_variables(&model, ts));
        variables.push(Variable::parameter(
            VR_Y0,
            "y0",
            defaults::default_y0(),
            Some("m"),
            "Start position: the model starts at rest at y = y0",
        ));
        ModelInfo {
            identifier: "EpaPlant",
            description: "Hammerstein model of an electro-pneumatic positioning axis: asymmetric valve dead-zone followed by an ARX model".into(),
            variables,
            enum_types: Vec::new(),
            default_experiment: DefaultExperiment { start_time: 0.0, stop_time: 3.0, step_size: ts },
            documentation: DOC.into(),
        }
    }

    fn initialize(values: &mut Values) -> Result<Self, ModelError> {
        let (model, ts) = params::read_model(values)?;
        debug_assert_eq!(values.real(VR_TS), ts);
        let y0 = values.real(VR_Y0);
        Ok(EpaPlant { sim: HammersteinSim::new(model, ts, y0) })
    }

    fn sample_period(&self) -> f64 {
        self.sim.ts()
    }

    #[inline]
    fn outputs(&mut self, values: &mut Values) -> Result<(), ModelError> {
        values.set_real(VR_Y, self.sim.output());
        Ok(())
    }

    #[inline]
    fn step(&mut self, values: &mut Values) -> Result<(), ModelError> {
        self.sim.step(values.real(VR_U));
        let y = self.sim.output();
        if !y.is_finite() {
            return Err(diverged(y));
        }
        Ok(())
    }
}

/// Out of line: keeps the per-step `step` small enough to inline into fmi2DoStep.
#[cold]
#[inline(never)]
fn diverged(y: f64) -> ModelError {
    ModelError::Numeric(format!("the plant output diverged (y = {y})"))
}

const DOC: &str = r#"<h2>Model</h2>
<p>Dead-zone (paper eq. 3): <code>u_d = m_l (u − b_l)</code> for <code>u &lt; b_l</code>, <code>0</code> for
<code>b_l ≤ u ≤ b_r</code>, <code>m_r (u − b_r)</code> for <code>u &gt; b_r</code>. ARX (MATLAB convention):
<code>A(q) (y(t) − y0) = B(q) u_d(t − nk)</code>, <code>A = 1 + a_1 q⁻¹ + … + a_na q⁻ⁿᵃ</code>,
<code>B = b_1 + b_2 q⁻¹ + …</code>. Orders are those of the last non-zero coefficient (up to 4);
the model starts at rest at <code>y0</code>.</p>
<p>At a communication point t<sub>k</sub>, <code>y</code> is y(t<sub>k</sub>); <code>fmi2DoStep</code> applies the
<code>u</code> set at t<sub>k</sub> over the step.</p>
"#;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fmi::check_model;

    #[test]
    fn table_is_consistent() {
        check_model(&EpaPlant::info()).unwrap();
    }

    #[test]
    fn default_parameters_build_the_default_model() {
        let info = EpaPlant::info();
        let mut v = Values::from_table(&info.variables);
        let p = EpaPlant::initialize(&mut v).unwrap();
        let (m, ts) = defaults::default_model();
        assert_eq!(p.sim.model(), &m);
        assert_eq!(p.sample_period(), ts);
    }
}
