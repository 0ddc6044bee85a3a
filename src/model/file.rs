//! `model.json`: the versioned Hammerstein model document (DESIGN.md §5).

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::{Arx, DeadZone, Hammerstein, ModelError};

pub const MODEL_FORMAT: &str = "epa-model";
pub const MODEL_VERSION: u32 = 1;

/// Fit figures from identification (NRMSE fit in %, MATLAB `compare` convention).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FitFigures {
    /// Fit of the k-step-ahead prediction, %.
    pub k_step_fit_pct: f64,
    /// The horizon k of `k_step_fit_pct`, in samples.
    pub k_step_horizon: usize,
    /// Fit of the one-step-ahead prediction, %.
    pub one_step_fit_pct: f64,
    /// Fit of the free-run simulation, % (can be poor for a near-integrator: see DESIGN.md §2).
    pub free_run_fit_pct: f64,
    /// Samples used for fitting / rejected (end stops).
    pub samples_used: usize,
    pub samples_rejected: usize,
    /// Whether the figures are on data not used for fitting.
    pub on_validation_data: bool,
}

/// The on-disk model: format tag and version, sample period, normalisation, the model, fit figures,
/// and (written by `epa diagnose`) augmentations with physics the plain model lacks.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelFile {
    pub format: String,
    pub version: u32,
    /// Sample period Ts in s.
    pub ts: f64,
    /// The slope/gain normalisation rule (see [`DeadZone::NORMALISATION`]).
    pub normalisation: String,
    pub deadzone: DeadZone,
    pub arx: Arx,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fit: Option<FitFigures>,
    /// Free-form provenance (what recording, which settings).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source: Option<String>,
    /// Physical augmentations found by diagnosis (empty for a plain Hammerstein model).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub effects: Vec<serde_json::Value>,
}

impl ModelFile {
    pub fn new(model: &Hammerstein, ts: f64) -> Self {
        ModelFile {
            format: MODEL_FORMAT.into(),
            version: MODEL_VERSION,
            ts,
            normalisation: DeadZone::NORMALISATION.into(),
            deadzone: model.deadzone,
            arx: model.arx.clone(),
            fit: None,
            source: None,
            effects: Vec::new(),
        }
    }

    pub fn hammerstein(&self) -> Hammerstein {
        Hammerstein { deadzone: self.deadzone, arx: self.arx.clone() }
    }

    pub fn validate(&self) -> Result<(), ModelError> {
        if self.format != MODEL_FORMAT {
            return Err(ModelError::Invalid(format!(
                "not an EPA model file (format is \"{}\", expected \"{MODEL_FORMAT}\")",
                self.format
            )));
        }
        if self.version != MODEL_VERSION {
            return Err(ModelError::Invalid(format!(
                "model file version {} is not supported (this build reads version {MODEL_VERSION})",
                self.version
            )));
        }
        if !(self.ts.is_finite() && self.ts > 0.0) {
            return Err(ModelError::Invalid(format!("sample period ts must be positive (got {})", self.ts)));
        }
        self.hammerstein().validate()
    }

    pub fn from_json(text: &str) -> Result<Self, ModelError> {
        // Check format/version first so a file of another version gets that message, not a field error.
        let raw: serde_json::Value = serde_json::from_str(text).map_err(|e| ModelError::Parse(e.to_string()))?;
        let format = raw.get("format").and_then(|v| v.as_str()).unwrap_or("");
        if format != MODEL_FORMAT {
            return Err(ModelError::Invalid(format!(
                "not an EPA model file (format is \"{format}\", expected \"{MODEL_FORMAT}\")"
            )));
        }
        match raw.get("version").and_then(|v| v.as_u64()) {
            Some(v) if v == MODEL_VERSION as u64 => {}
            Some(v) => {
                return Err(ModelError::Invalid(format!(
                    "model file version {v} is not supported (this build reads version {MODEL_VERSION})"
                )))
            }
            None => return Err(ModelError::Invalid("model file has no numeric \"version\"".into())),
        }
        let m: ModelFile = serde_json::from_value(raw).map_err(|e| ModelError::Parse(e.to_string()))?;
        m.validate()?;
        Ok(m)
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("model serialises")
    }

    pub fn load(path: &Path) -> Result<Self, ModelError> {
        let text = std::fs::read_to_string(path).map_err(|e| ModelError::Io(format!("{}: {e}", path.display())))?;
        Self::from_json(&text).map_err(|e| e.in_file(path))
    }

    pub fn save(&self, path: &Path) -> Result<(), ModelError> {
        crate::fsio::write(path, self.to_json() + "\n").map_err(|e| ModelError::Io(e.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn file() -> ModelFile {
        let m = Hammerstein::new(
            DeadZone::new(-1.0, 0.8, 1.0, 1.0).unwrap(),
            Arx::new(vec![-1.6, 0.6], vec![0.002], 1).unwrap(),
        )
        .unwrap();
        ModelFile::new(&m, 0.01)
    }

    #[test]
    fn json_round_trip() {
        let f = file();
        assert_eq!(ModelFile::from_json(&f.to_json()).unwrap(), f);
    }

    #[test]
    fn other_version_is_named() {
        let text = file().to_json().replace("\"version\": 1", "\"version\": 7");
        let e = ModelFile::from_json(&text).unwrap_err().to_string();
        assert!(e.contains("version 7"), "{e}");
    }

    #[test]
    fn wrong_format_is_named() {
        let e = ModelFile::from_json(r#"{"format":"x","version":1}"#).unwrap_err().to_string();
        assert!(e.contains("not an EPA model file"), "{e}");
    }
}
