//! The diagnosis document, `diagnosis.json` (DESIGN.md §7): what [`super::diagnose`] found,
//! rejected and measured, in the shape other tools read.

use serde::Serialize;

use super::locate::{self, LagStructure, RegimeStat, Window};
use super::select::Thresholds;

pub const DIAGNOSIS_FORMAT: &str = "epa-diagnosis";
pub const DIAGNOSIS_VERSION: u32 = 1;

/// Fit of a prediction on held-out data.
#[derive(Clone, Debug, Serialize)]
pub struct HeldOutFit {
    pub horizon_s: f64,
    /// `k_step`: the standard predictor (as `epa simulate --horizon`); `k_step_smoothed_state`: the
    /// criterion's, started from the smoothed measurement (see `criterion`).
    pub predictor: String,
    /// NRMSE fit, % (MATLAB `compare`).
    pub nrmse_fit_pct: f64,
    /// Residual RMS, m.
    pub rms_m: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct Parameter {
    pub name: String,
    pub value: f64,
    pub unit: String,
}

#[derive(Clone, Debug, Serialize)]
pub struct Evidence {
    /// Sentences with numbers.
    pub text: Vec<String>,
    /// The numbers behind them, by name (SI units; shares in 0…1).
    pub numbers: serde_json::Map<String, serde_json::Value>,
}

#[derive(Clone, Debug, Serialize)]
pub struct Score {
    pub delta_bic: f64,
    /// Relative reduction of the validation residual RMS against the stage before it.
    pub rel_improvement: f64,
    pub n_params: usize,
    pub n_eff: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct Finding {
    pub rank: usize,
    pub effect: String,
    pub parameters: Vec<Parameter>,
    /// Values derived from the parameters in other physical units (e.g. velocity-equivalent).
    pub derived: Vec<Parameter>,
    pub evidence: Evidence,
    /// The model before this finding (the given model for rank 1), on validation data.
    pub fit_before: Vec<HeldOutFit>,
    /// With this finding (and the ones ranked above), on validation data.
    pub fit_after: Vec<HeldOutFit>,
    /// ARX gain factor re-fitted with it.
    pub gain_factor: f64,
    pub score: Score,
    pub summary: String,
}

#[derive(Clone, Debug, Serialize)]
pub struct Rejected {
    pub effect: String,
    pub parameters: Vec<Parameter>,
    pub score: Score,
    pub reason: String,
}

#[derive(Clone, Debug, Serialize)]
pub struct Localisation {
    pub horizon_s: f64,
    pub residual_rms_m: f64,
    pub windows: Vec<Window>,
    pub window_energy_share: f64,
    pub window_time_share: f64,
    pub regimes: Vec<RegimeStat>,
    pub drift: locate::Drift,
    pub lag: LagStructure,
    pub text: Vec<String>,
}

#[derive(Clone, Debug, Serialize)]
pub struct Criterion {
    pub description: String,
    /// Whether the ARX was re-fitted by least squares (with each candidate's effect in place),
    /// because the re-fitted model already predicts this recording better than the given one.
    pub arx_refit: bool,
    pub thresholds: Thresholds,
    pub fit_horizon_s: f64,
    pub split: String,
    pub fit_samples: usize,
    pub validation_samples: usize,
}

/// The content of `diagnosis.json`.
#[derive(Clone, Debug, Serialize)]
pub struct Diagnosis {
    pub format: String,
    pub version: u32,
    pub recording_samples: usize,
    pub ts: f64,
    pub duration_s: f64,
    /// Measurement noise estimated from the recording, m.
    pub noise_m: f64,
    pub findings: Vec<Finding>,
    pub rejected: Vec<Rejected>,
    /// Path of the augmented model file (relative to the output directory), set by the writer.
    pub augmented_model: String,
    /// The given model on all of the validation data; also its free-run fit on the whole recording.
    pub fit_given: Vec<HeldOutFit>,
    pub free_run_fit_pct: f64,
    /// The given model with only its gain re-fitted (the null hypothesis).
    pub gain_refit: GainRefit,
    pub fit_final: Vec<HeldOutFit>,
    pub localisation: Localisation,
    pub criterion: Criterion,
    pub summary: String,
}

#[derive(Clone, Debug, Serialize)]
pub struct GainRefit {
    pub factor: f64,
    pub fit: Vec<HeldOutFit>,
}
