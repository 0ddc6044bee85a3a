//! `controller.json`: the versioned controller document (DESIGN.md §5) — the spec, the model it was
//! designed for, Ts, and the solved design F/G/H/T (calculated; checked against a fresh design on
//! load, so a hand-edited or stale file is refused rather than run).

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::{ControlError, Controller, ControllerSpec, RstDesign};
use crate::model::{DeadZone, Hammerstein};

pub const CONTROLLER_FORMAT: &str = "epa-controller";
pub const CONTROLLER_VERSION: u32 = 1;

/// Relative tolerance when comparing stored F/G/H/T with a fresh design.
const DESIGN_TOLERANCE: f64 = 1e-8;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ControllerFile {
    pub format: String,
    pub version: u32,
    /// Sample period Ts in s.
    pub ts: f64,
    pub spec: ControllerSpec,
    /// The slope/gain normalisation of the model (see [`DeadZone::NORMALISATION`]).
    pub normalisation: String,
    /// The Hammerstein model the controller was designed for.
    pub model: Hammerstein,
    /// F, G, H, T (calculated from model, spec and Ts).
    pub design: RstDesign,
    /// Roots of T as `[re, im]` (informative; recomputed, never read back).
    #[serde(default)]
    pub closed_loop_poles: Vec<[f64; 2]>,
    /// Free-form provenance (e.g. the model file it came from).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source: Option<String>,
}

impl ControllerFile {
    /// The document of a designed controller.
    pub fn new(ctrl: &Controller) -> Self {
        let design = ctrl.design().clone();
        let closed_loop_poles = design.closed_loop_poles().iter().map(|z| [z.re, z.im]).collect();
        ControllerFile {
            format: CONTROLLER_FORMAT.into(),
            version: CONTROLLER_VERSION,
            ts: ctrl.ts(),
            spec: *ctrl.spec(),
            normalisation: DeadZone::NORMALISATION.into(),
            model: ctrl.model().clone(),
            design,
            closed_loop_poles,
            source: None,
        }
    }

    /// A fresh controller from the document (validates it first).
    pub fn controller(&self) -> Result<Controller, ControlError> {
        self.check_header()?;
        let ctrl =
            Controller::new(&self.model, &self.spec, self.ts).map_err(|e| ControlError::Invalid(e.to_string()))?;
        check_same_design(&self.design, ctrl.design())?;
        Ok(ctrl)
    }

    pub fn validate(&self) -> Result<(), ControlError> {
        self.controller().map(|_| ())
    }

    fn check_header(&self) -> Result<(), ControlError> {
        check_format(Some(&self.format))?;
        check_version(Some(self.version as u64))?;
        if self.normalisation != DeadZone::NORMALISATION {
            return Err(ControlError::Invalid(format!(
                "model normalisation \"{}\" is not the one this build uses (\"{}\")",
                self.normalisation,
                DeadZone::NORMALISATION
            )));
        }
        Ok(())
    }

    pub fn from_json(text: &str) -> Result<Self, ControlError> {
        // Format and version first, so another version gets that message rather than a field error.
        let raw: serde_json::Value = serde_json::from_str(text).map_err(|e| ControlError::Parse(e.to_string()))?;
        check_format(raw.get("format").and_then(|v| v.as_str()))?;
        check_version(raw.get("version").and_then(|v| v.as_u64()))?;
        let mut f: ControllerFile = serde_json::from_value(raw).map_err(|e| ControlError::Parse(e.to_string()))?;
        let ctrl = f.controller()?;
        // Keep the freshly computed design (equal to the stored one within DESIGN_TOLERANCE): the
        // loaded document then describes exactly the controller it builds, whatever the last digit
        // the JSON float parser produced.
        let fresh = ControllerFile::new(&ctrl);
        f.design = fresh.design;
        f.closed_loop_poles = fresh.closed_loop_poles;
        Ok(f)
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("controller document serialises")
    }

    pub fn load(path: &Path) -> Result<Self, ControlError> {
        let text = std::fs::read_to_string(path).map_err(|e| ControlError::Io(format!("{}: {e}", path.display())))?;
        Self::from_json(&text)
            .map_err(|e| ControlError::InFile { file: path.display().to_string(), inner: Box::new(e) })
    }

    pub fn save(&self, path: &Path) -> Result<(), ControlError> {
        crate::fsio::write(path, self.to_json() + "\n").map_err(|e| ControlError::Io(e.to_string()))
    }
}

fn check_format(format: Option<&str>) -> Result<(), ControlError> {
    match format {
        Some(CONTROLLER_FORMAT) => Ok(()),
        Some(f) => Err(ControlError::Invalid(format!(
            "not an EPA controller file (format is \"{f}\", expected \"{CONTROLLER_FORMAT}\")"
        ))),
        None => Err(ControlError::Invalid(format!(
            "not an EPA controller file (no \"format\"; expected \"{CONTROLLER_FORMAT}\")"
        ))),
    }
}

fn check_version(version: Option<u64>) -> Result<(), ControlError> {
    match version {
        Some(v) if v == CONTROLLER_VERSION as u64 => Ok(()),
        Some(v) => Err(ControlError::Invalid(format!(
            "controller file version {v} is not supported (this build reads version {CONTROLLER_VERSION})"
        ))),
        None => Err(ControlError::Invalid("controller file has no numeric \"version\"".into())),
    }
}

fn check_same_design(stored: &RstDesign, fresh: &RstDesign) -> Result<(), ControlError> {
    let close = |a: f64, b: f64| (a - b).abs() <= DESIGN_TOLERANCE * a.abs().max(b.abs()).max(1.0);
    let cmp = |name: &str, a: &[f64], b: &[f64]| -> Result<(), ControlError> {
        if a.len() != b.len() {
            return Err(ControlError::Invalid(format!(
                "{name} has {} coefficients but the model and spec give {}: the file is stale or was edited",
                a.len(),
                b.len()
            )));
        }
        if let Some(i) = (0..a.len()).find(|&i| !close(a[i], b[i])) {
            return Err(ControlError::Invalid(format!(
                "{name}[{i}] = {} but the model and spec give {}: the file is stale or was edited",
                a[i], b[i]
            )));
        }
        Ok(())
    };
    cmp("F", &stored.f, &fresh.f)?;
    cmp("G", &stored.g, &fresh.g)?;
    cmp("H", &[stored.h], &[fresh.h])?;
    cmp("T", &stored.t, &fresh.t)
}
