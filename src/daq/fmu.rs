//! The controller FMU as a [`LoopController`], through the importer of [`crate::cosim`]: the very
//! file that ran in co-simulation. Per tick (Gauss-Seidel, DESIGN.md §4): set `r`, `y`; get `u`
//! (direct feedthrough); `fmi2DoStep(t_k, period)`.

use std::path::Path;

use super::controller::LoopController;
use super::DaqError;
use crate::cosim::{Causality, CosimError, Fmu, Instance, VarType};

pub struct FmuController {
    inst: Instance,
    /// Value references of the inputs `r`, `y` and the output `u`.
    vr_in: [u32; 2],
    vr_out: [u32; 1],
    /// The FMU's own discrete period and the host's communication step (the same).
    ts: f64,
    step: f64,
    label: String,
    // Dropped after the instance: keeps the unpacked FMU alive as long as it runs.
    _fmu: Fmu,
}

fn fmu_err(path: &Path, e: CosimError) -> DaqError {
    let msg = format!("{}: {e}", path.display());
    if e.is_input_error() {
        DaqError::Input(msg)
    } else {
        DaqError::Controller(msg)
    }
}

impl FmuController {
    /// Load the FMU, set the start values `NAME=VALUE` of `params`, initialise at t = 0, and check
    /// that `period` (default: the FMU's Ts) is the FMU's Ts.
    pub fn load(path: &Path, params: &[String], period: Option<f64>) -> Result<Self, DaqError> {
        let err = |e: CosimError| fmu_err(path, e);
        let fmu = Fmu::load(path).map_err(err)?;
        let id = fmu.info().model_identifier.clone();
        let mut inst = fmu.instantiate(&id).map_err(err)?;
        for p in params {
            let (name, value) =
                p.split_once('=').ok_or_else(|| DaqError::Input(format!("--param `{p}`: expected NAME=VALUE")))?;
            inst.set_from_str(name.trim(), value.trim()).map_err(|e| err(e.during_setup()))?;
        }
        let var = |inst: &Instance, name: &str, want: Causality| -> Result<u32, DaqError> {
            let v = inst.variable(name).map_err(err)?;
            if v.ty != VarType::Real || v.causality != want {
                return Err(DaqError::Input(format!(
                    "{}: `{name}` must be a Real {want:?} (found {:?} {:?}); the DAQ host needs inputs r, y and output u",
                    path.display(),
                    v.ty,
                    v.causality
                )));
            }
            Ok(v.vr)
        };
        let vr_in = [var(&inst, "r", Causality::Input)?, var(&inst, "y", Causality::Input)?];
        let vr_out = [var(&inst, "u", Causality::Output)?];
        inst.initialize(0.0, None).map_err(|e| err(e.during_setup()))?;
        // The FMU's period: its parameter Ts, else its DefaultExperiment stepSize, else the one
        // the user gives (nothing in the FMU says otherwise).
        let ts = match inst.variable("Ts") {
            Ok(_) => inst.get_real_by_name("Ts").map_err(err)?,
            Err(_) => fmu.info().default_experiment.step_size.or(period).ok_or_else(|| {
                DaqError::Input(format!(
                    "{}: no parameter Ts and no DefaultExperiment stepSize: give --period, the controller's sample period",
                    path.display()
                ))
            })?,
        };
        let step = period.unwrap_or(ts);
        // One sample per tick, as the native controller: a period of n·Ts would run n samples per
        // tick on held inputs, and the controller's history would hold commands the valve never got.
        if !(ts > 0.0 && ts.is_finite()) || (step - ts).abs() > 1e-9 * ts {
            return Err(DaqError::Input(format!(
                "{}: the controller runs at Ts = {ts} s and the host must too; --period {step} s would step it \
                 {:.3} samples per tick on held inputs (set --param Ts={step} to run the design at that period)",
                path.display(),
                step / ts
            )));
        }
        let label = format!("FMU {id} ({})", path.file_name().map(|s| s.to_string_lossy()).unwrap_or_default());
        Ok(FmuController { inst, vr_in, vr_out, ts, step, label, _fmu: fmu })
    }

    /// The FMU's discrete period Ts (s).
    pub fn ts(&self) -> f64 {
        self.ts
    }

    /// The communication step the host runs it at (s).
    pub fn step_size(&self) -> f64 {
        self.step
    }
}

impl LoopController for FmuController {
    fn step(&mut self, t: f64, r: f64, y: f64) -> Result<f64, DaqError> {
        let mut u = [0.0];
        self.inst.set_real(&self.vr_in, &[r, y]).map_err(|e| DaqError::Controller(e.to_string()))?;
        self.inst.get_real(&self.vr_out, &mut u).map_err(|e| DaqError::Controller(e.to_string()))?;
        self.inst.do_step(t, self.step).map_err(|e| DaqError::Controller(e.to_string()))?;
        Ok(u[0])
    }

    fn describe(&self) -> String {
        self.label.clone()
    }
}

impl Drop for FmuController {
    fn drop(&mut self) {
        let _ = self.inst.terminate();
    }
}
