//! `EpaController`: the 2-DOF pole-placement controller with dead-zone compensation as a
//! Co-Simulation FMU. Inputs `r`, `y` (m), output `u` (V). The Diophantine equation is solved when
//! the host leaves initialisation mode; `F[i]`, `G[i]` (by power of q⁻¹) and `H` are exposed as
//! calculated parameters. `u(t_k)` depends directly on `r(t_k)` and `y(t_k)`.

use serde::{Deserialize, Serialize};

use super::defaults;
use super::params::{self, NA_MAX, NB_MAX, NK_MAX};
use crate::control::{CompensatorParams, Controller, ControllerSpec, Mode, Pending, PoleSpec};
use crate::fmi::{DefaultExperiment, Deps, EnumItem, EnumType, FmuModel, ModelError, ModelInfo, Values, Variable};

pub const VR_R: u32 = 0;
pub const VR_Y: u32 = 1;
pub const VR_U: u32 = 2;
pub const VR_MODE: u32 = 40;
pub const VR_ZETA: u32 = 41;
pub const VR_WN: u32 = 42;
pub const VR_LC: u32 = 43;
pub const VR_E_SE: u32 = 44;
pub const VR_U_MAX: u32 = 45;
/// First VR of `F[0..=NF_MAX]`.
pub const VR_F: u32 = 50;
/// First VR of `G[0..=NG_MAX]`.
pub const VR_G: u32 = 60;
pub const VR_H: u32 = 70;

/// Highest power of q⁻¹ in F: deg F = nb + nk − 1.
pub const NF_MAX: usize = NB_MAX + NK_MAX as usize - 1;
/// Highest power of q⁻¹ in G: deg G = na − 1.
pub const NG_MAX: usize = NA_MAX - 1;

/// The running controller (its state is the FMU state).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct EpaController {
    /// The committed state at the current communication point. Reading `u` evaluates the sample
    /// without committing it ([`Controller::evaluate`]); fmi2DoStep commits it.
    ctrl: Controller,
    /// The sample evaluated for the last read of `u` at this communication point: fmi2DoStep
    /// commits it, even if an input changed after the read. The command the host last read is
    /// the one it applied, so the controller's history must hold that one. (A Jacobi master reads
    /// all outputs before it sets the new inputs: committing a sample evaluated afresh from them
    /// would put a command in the history that the plant never got, by g₀·Δy, which is ~100 V on
    /// the default design, and the loop would run away. Committing the read one gives a
    /// controller with one sample of sensor delay.) Evaluated on this very `ctrl`, and part of
    /// the FMU state with it (in memory and serialised); dropped after every step.
    pending: Option<Pending>,
}

fn mode_of(i: i32) -> Option<Mode> {
    match i {
        1 => Some(Mode::Pp),
        2 => Some(Mode::Ngidz),
        3 => Some(Mode::Ffidz),
        _ => None,
    }
}

impl FmuModel for EpaController {
    fn info() -> ModelInfo {
        let (model, ts) = defaults::default_model();
        let spec = defaults::default_spec();
        let mut variables = vec![
            Variable::input(VR_R, "r", 0.0, Some("m"), "Reference position r(t_k)"),
            Variable::input(VR_Y, "y", 0.0, Some("m"), "Measured piston position y(t_k)"),
            Variable::output(
                VR_U,
                "u",
                Some("V"),
                Deps::All,
                "Valve command u(t_k), computed from r(t_k) and y(t_k) (direct feedthrough), limited to +-u_max",
            ),
        ];
        variables.extend(params::model_variables(&model, ts));
        variables.extend([
            Variable::enum_parameter(
                VR_MODE,
                "mode",
                "Mode",
                spec.mode as i32,
                "Which command is sent: PP, NGIDZ or FFIDZ (the default)",
            ),
            Variable::parameter(
                VR_ZETA,
                "poles.zeta",
                spec.poles.zeta,
                None,
                "Damping ratio of the dominant desired closed-loop pole pair",
            )
            .range(Some(0.0), None),
            Variable::parameter(
                VR_WN,
                "poles.wn",
                spec.poles.wn,
                Some("rad/s"),
                "Natural frequency of the dominant pole pair (mapped by z = exp(s Ts)); other poles at the origin",
            )
            .range(Some(0.0), None),
            Variable::parameter(
                VR_LC,
                "lc",
                spec.comp.lc,
                None,
                "FFIDZ feed-forward weight, 0 < lc <= 1 (limits chattering)",
            )
            .range(Some(0.0), Some(1.0)),
            Variable::parameter(
                VR_E_SE,
                "e_se",
                spec.comp.e_se,
                Some("m"),
                "FFIDZ steady-state band: the feed-forward acts while |r - y| <= e_se",
            )
            .range(Some(0.0), None),
            Variable::parameter(
                VR_U_MAX,
                "u_max",
                spec.u_max,
                Some("V"),
                "Command limit: u is clipped to [-u_max, u_max]",
            )
            .range(Some(0.0), None),
        ]);
        // F, G and H are the RST design: from the ARX part, Ts and the poles only.
        let design_deps = Deps::Only([params::arx_and_ts_vrs(), vec![VR_ZETA, VR_WN]].concat());
        for i in 0..=NF_MAX {
            variables.push(Variable::calculated(
                VR_F + i as u32,
                format!("F[{i}]"),
                None,
                design_deps.clone(),
                format!("Coefficient of q^-{i} in F(q) of F u = H r - G y (F[0] = 1; 0 beyond deg F = nb + nk - 1)"),
            ));
        }
        for i in 0..=NG_MAX {
            variables.push(Variable::calculated(
                VR_G + i as u32,
                format!("G[{i}]"),
                Some("V/m"),
                design_deps.clone(),
                format!("Coefficient of q^-{i} in G(q) of F u = H r - G y (0 beyond deg G = na - 1)"),
            ));
        }
        variables.push(Variable::calculated(
            VR_H,
            "H",
            Some("V/m"),
            design_deps.clone(),
            "Reference gain H = T(1)/B(1) of F u = H r - G y (unit static gain r -> y)",
        ));
        ModelInfo {
            identifier: "EpaController",
            description: "2-DOF pole-placement controller (RST) with dead-zone compensation (PP, NGIDZ, FFIDZ) for an electro-pneumatic positioning axis".into(),
            variables,
            enum_types: vec![EnumType {
                name: "Mode",
                description: "Dead-zone compensation of the pole-placement command",
                items: vec![
                    EnumItem { name: "PP", value: 1, description: "Plain pole placement: u = u_pp" },
                    EnumItem { name: "NGIDZ", value: 2, description: "Cascade inverse dead-zone: u = DZ^-1(u_pp)" },
                    EnumItem { name: "FFIDZ", value: 3, description: "Feed-forward switching inverse dead-zone (paper eq. 11): u = u_pp + u_ff" },
                ],
            }],
            default_experiment: DefaultExperiment { start_time: 0.0, stop_time: 3.0, step_size: ts },
            documentation: DOC.into(),
        }
    }

    fn initialize(values: &mut Values) -> Result<Self, ModelError> {
        let (model, ts) = params::read_model(values)?;
        let mode_i = values.integer(VR_MODE);
        let mode = mode_of(mode_i)
            .ok_or_else(|| ModelError::parameter("mode", format!("{mode_i} is not PP=1, NGIDZ=2 or FFIDZ=3")))?;
        let spec = ControllerSpec {
            poles: PoleSpec { zeta: values.real(VR_ZETA), wn: values.real(VR_WN) },
            mode,
            comp: CompensatorParams { lc: values.real(VR_LC), e_se: values.real(VR_E_SE) },
            u_max: values.real(VR_U_MAX),
        };
        let ctrl = Controller::new(&model, &spec, ts).map_err(|e| ModelError::Design(e.to_string()))?;
        let d = ctrl.design();
        if d.f.len() > NF_MAX + 1 || d.g.len() > NG_MAX + 1 {
            return Err(ModelError::Design(format!(
                "deg F = {} / deg G = {} exceed the FMU's F[0..{NF_MAX}] / G[0..{NG_MAX}]",
                d.f.len() as i64 - 1,
                d.g.len() as i64 - 1
            )));
        }
        for i in 0..=NF_MAX {
            values.set_real(VR_F + i as u32, d.f.get(i).copied().unwrap_or(0.0));
        }
        for i in 0..=NG_MAX {
            values.set_real(VR_G + i as u32, d.g.get(i).copied().unwrap_or(0.0));
        }
        values.set_real(VR_H, d.h);
        Ok(EpaController { ctrl, pending: None })
    }

    fn sample_period(&self) -> f64 {
        self.ctrl.ts()
    }

    #[inline]
    fn outputs(&mut self, values: &mut Values) -> Result<(), ModelError> {
        // u(t_k) without committing the sample: the host may change inputs and read again.
        let (r, y) = (values.real(VR_R), values.real(VR_Y));
        let u = self.ctrl.evaluate_into(r, y, &mut self.pending);
        // An overflow holds the valve at null (u = 0): only then is the sample's kind looked at.
        if u == 0.0 && self.pending.as_ref().is_some_and(|p| p.overflowed()) {
            return Err(overflowed(r, y));
        }
        values.set_real(VR_U, u);
        Ok(())
    }

    #[inline(always)]
    fn step(&mut self, values: &mut Values) -> Result<(), ModelError> {
        let (r, y) = (values.real(VR_R), values.real(VR_Y));
        let p = match self.pending.take() {
            Some(p) => p,
            None => evaluate_afresh(&self.ctrl, r, y),
        };
        if p.overflowed() {
            return Err(overflowed(r, y));
        }
        let u = self.ctrl.commit(p);
        if !u.is_finite() {
            return Err(non_finite_command(u));
        }
        Ok(())
    }
}

/// A step without a read of `u` at this communication point: evaluated here, out of line, so that the usual read-then-step `step` stays small enough to inline into
/// fmi2DoStep.
#[inline(never)]
fn evaluate_afresh(ctrl: &Controller, r: f64, y: f64) -> Pending {
    ctrl.evaluate(r, y)
}

/// Finite inputs whose command overflows: the native loop holds the valve at null; an FMU says so.
#[cold]
#[inline(never)]
fn overflowed(r: f64, y: f64) -> ModelError {
    ModelError::Numeric(format!("the controller's command overflows for r = {r:e} m, y = {y:e} m (valve held at null)"))
}

/// Out of line: keeps the per-step `step` small enough to inline into fmi2DoStep.
#[cold]
#[inline(never)]
fn non_finite_command(u: f64) -> ModelError {
    ModelError::Numeric(format!("the controller produced a non-finite command (u = {u})"))
}

const DOC: &str = r#"<h2>Controller</h2>
<p>RST form <code>F(q) u_pp(t) = H r(t) − G(q) y(t)</code>, <code>F</code> monic of degree
<code>nb + nk − 1</code>, <code>G</code> of degree <code>na − 1</code>, from the Diophantine equation
<code>A F + B G = T</code> (<code>B</code> including the delay q⁻ⁿᵏ). <code>T</code> has the dominant pair
(ζ = <code>poles.zeta</code>, ωn = <code>poles.wn</code>) mapped by z = e<sup>sTs</sup> and its other roots at the
origin; <code>H = T(1)/B(1)</code>. The design is solved in <code>fmi2ExitInitializationMode</code> (or when a
calculated parameter is read during initialisation) from the plant-model parameters, which carry the same
names and value references as in <code>EpaPlant</code>.</p>
<p><code>mode</code>: PP sends <code>u_pp</code>; NGIDZ sends the inverse dead-zone of <code>u_pp</code>; FFIDZ
(default) adds <code>u_ff = lc·(u_pp/m_r + b_r)</code> when <code>|r − y| ≤ e_se</code> and <code>r − y &gt; 0</code>,
<code>lc·(u_pp/m_l + b_l)</code> when <code>|r − y| ≤ e_se</code> and <code>r − y ≤ 0</code>, else nothing (DESIGN.md's
DE = e &gt; 0: at r = y exactly it sends about lc·b_l, inside the dead zone, so the valve stays shut). For a
plant model whose gain B(1) is negative (y falls as the command rises) the two conditions on <code>r − y</code>
swap, so the feedforward still pushes towards the target. The command is limited to <code>±u_max</code>.</p>
<p>At a communication point t<sub>k</sub>, reading <code>u</code> computes u(t<sub>k</sub>) from the inputs set at
t<sub>k</sub> (reading again after changing an input recomputes it); <code>fmi2DoStep</code> commits the sample of
the last read, also when an input changed after it (a Jacobi master reads before it sets): the controller's history
keeps the command the host applied, so a Jacobi master gets one sample of sensor delay, not a runaway. With no
read, <code>fmi2DoStep</code> takes the sample from the inputs as set. Finite inputs whose command overflows (a non-finite
<code>u_pp</code>) are an error, reported on that read or step; the native loop on the rig holds the valve at null
instead.</p>
"#;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fmi::check_model;

    #[test]
    fn table_is_consistent() {
        check_model(&EpaController::info()).unwrap();
    }

    /// `outputs` peeks: reading `u`, changing an input and reading again, or stepping after an
    /// input changed without a re-read, must leave exactly the state of a native controller that
    /// stepped with the inputs of the last read (the command the host applied), or with the
    /// inputs as set when nothing was read.
    #[test]
    fn reading_u_never_changes_what_step_commits() {
        let info = EpaController::info();
        let mut values = Values::from_table(&info.variables);
        let mut fmu = EpaController::initialize(&mut values).unwrap();
        let mut native = fmu.ctrl.clone();
        let u_of = |fmu: &mut EpaController, values: &mut Values, r: f64, y: f64| {
            values.set_real(VR_R, r);
            values.set_real(VR_Y, y);
            fmu.outputs(values).unwrap();
            values.real(VR_U)
        };
        for k in 0..300 {
            let (r, y) = (0.1, 0.0003 * k as f64);
            match k % 4 {
                // the Gauss-Seidel pattern: set, read, step
                0 => assert_eq!(u_of(&mut fmu, &mut values, r, y).to_bits(), native.clone().step(r, y).to_bits()),
                // read with other inputs first, then with the real ones
                1 => {
                    u_of(&mut fmu, &mut values, 0.5, -0.2);
                    assert_eq!(u_of(&mut fmu, &mut values, r, y).to_bits(), native.clone().step(r, y).to_bits());
                }
                // the Jacobi pattern: read (with the previous inputs), then set the new ones and
                // step without reading again: the read sample is the one committed
                2 => {
                    let read = u_of(&mut fmu, &mut values, 0.5, -0.2);
                    assert_eq!(read.to_bits(), native.clone().step(0.5, -0.2).to_bits());
                    values.set_real(VR_R, r);
                    values.set_real(VR_Y, y);
                }
                // no read at all
                _ => {
                    values.set_real(VR_R, r);
                    values.set_real(VR_Y, y);
                }
            }
            fmu.step(&mut values).unwrap();
            if k % 4 == 2 {
                native.step(0.5, -0.2);
            } else {
                native.step(r, y);
            }
            // Same committed state: the next command agrees bit for bit.
            assert_eq!(fmu.ctrl.clone().step(0.1, y).to_bits(), native.clone().step(0.1, y).to_bits(), "k = {k}");
        }
    }

    /// A state captured between a read of `u` and the step, after the inputs changed (the Jacobi
    /// pattern), holds the read sample: restored from bytes it commits what it commits restored
    /// from memory (FMI 2.0: a serialised state is the state).
    #[test]
    fn a_serialised_state_keeps_the_sample_that_was_read() {
        let info = EpaController::info();
        let mut values = Values::from_table(&info.variables);
        let mut fmu = EpaController::initialize(&mut values).unwrap();
        for k in 0..40 {
            values.set_real(VR_R, 0.1);
            values.set_real(VR_Y, 0.002 * k as f64);
            fmu.outputs(&mut values).unwrap();
            fmu.step(&mut values).unwrap();
        }
        values.set_real(VR_Y, 0.05);
        fmu.outputs(&mut values).unwrap();
        values.set_real(VR_Y, 0.09);
        let bytes = crate::fmi::fmu_state::serialize("guid", &fmu).unwrap();
        let from_bytes: EpaController = crate::fmi::fmu_state::deserialize("guid", &bytes).unwrap();
        let next = |mut c: EpaController, values: &mut Values| {
            c.step(values).unwrap();
            c.ctrl.step(0.1, 0.09).to_bits()
        };
        let mut native = fmu.ctrl.clone();
        native.step(0.1, 0.05);
        let expected = native.step(0.1, 0.09).to_bits();
        assert_eq!(next(fmu.clone(), &mut values), expected, "from memory: the read sample (y = 0.05) is committed");
        assert_eq!(next(from_bytes, &mut values), expected, "from bytes: the same");
    }

    /// Finite inputs whose command overflows: the native controller holds the valve (u = 0); the
    /// FMU reports an error on the read of `u` and on a step without one, instead of a silent 0.
    #[test]
    fn an_overflowing_command_is_an_error_not_a_silent_hold() {
        let info = EpaController::info();
        let mut values = Values::from_table(&info.variables);
        let mut fmu = EpaController::initialize(&mut values).unwrap();
        let (r, y) = (0.0, 1e306);
        assert_eq!(fmu.ctrl.clone().step(r, y), 0.0, "the native loop holds");
        values.set_real(VR_R, r);
        values.set_real(VR_Y, y);
        let read = fmu.outputs(&mut values).unwrap_err().to_string();
        assert!(read.contains("overflows") && read.contains("y = 1e306"), "{read}");
        let step = fmu.step(&mut values).unwrap_err().to_string();
        assert!(step.contains("overflows"), "{step}");
        // A step with no read of `u` before it (the sample evaluated afresh) reports it too.
        let mut values = Values::from_table(&info.variables);
        let mut fresh = EpaController::initialize(&mut values).unwrap();
        values.set_real(VR_R, r);
        values.set_real(VR_Y, y);
        let step = fresh.step(&mut values).unwrap_err().to_string();
        assert!(step.contains("overflows"), "{step}");
        // A finite command with the same history is unaffected.
        values.set_real(VR_Y, 0.001);
        fmu.outputs(&mut values).unwrap();
        fmu.step(&mut values).unwrap();
    }

    /// ModelStructure's dependencies of F, G and H, checked by perturbing each parameter: the
    /// declared ones change the design, every other parameter leaves it as it was.
    #[test]
    fn the_design_depends_on_exactly_the_declared_parameters() {
        use crate::fmi::{Causality, Value};
        let info = EpaController::info();
        let design_vrs: Vec<u32> =
            (0..=NF_MAX as u32).map(|i| VR_F + i).chain((0..=NG_MAX as u32).map(|i| VR_G + i)).chain([VR_H]).collect();
        let declared = match &info.variable(VR_H).unwrap().deps {
            Deps::Only(list) => list.clone(),
            other => panic!("H declares {other:?}"),
        };
        for v in info.variables.iter().filter(|v| design_vrs.contains(&v.vr)) {
            assert_eq!(v.deps, Deps::Only(declared.clone()), "{}", v.name);
        }
        let design = |values: &mut Values| {
            EpaController::initialize(values).unwrap_or_else(|e| panic!("{e}"));
            design_vrs.iter().map(|&vr| values.real(vr).to_bits()).collect::<Vec<_>>()
        };
        let mut nominal = Values::from_table(&info.variables);
        let base = design(&mut nominal);
        for v in info.variables.iter().filter(|v| v.causality == Causality::Parameter) {
            let mut values = Values::from_table(&info.variables);
            match values.get(v.vr).unwrap() {
                // 0 → a small coefficient (a higher order), else a 5 % change that keeps it valid
                Value::Real(x) => values.set_real(v.vr, if x == 0.0 { 1e-3 } else { x * 0.95 }),
                Value::Integer(i) if v.name == "mode" => values.put(v.vr, Value::Integer(if i == 1 { 2 } else { 1 })),
                Value::Integer(i) => values.put(v.vr, Value::Integer(i + 1)),
                other => panic!("{}: {other:?}", v.name),
            }
            let changed = design(&mut values) != base;
            assert_eq!(changed, declared.contains(&v.vr), "{}: design changed = {changed}", v.name);
        }
    }

    #[test]
    fn shares_parameter_names_and_vrs_with_the_plant() {
        let c = EpaController::info();
        let p = super::super::EpaPlant::info();
        for v in p.variables.iter().filter(|v| v.causality == crate::fmi::Causality::Parameter && v.name != "y0") {
            let w = c.variable_by_name(&v.name).unwrap_or_else(|| panic!("controller lacks {}", v.name));
            assert_eq!((w.vr, &w.kind, w.start), (v.vr, &v.kind, v.start), "{}", v.name);
        }
    }
}
