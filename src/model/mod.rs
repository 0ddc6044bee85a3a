//! Hammerstein model of the EPA: asymmetric dead-zone → ARX (DESIGN.md §2). Pure maths, no I/O
//! except reading and writing the model document.

mod arx;
pub mod augmented;
mod deadzone;
mod file;
mod hammerstein;
pub mod mode;
mod plant;

use std::path::Path;

pub use arx::{Arx, MAX_DELAY, MAX_ORDER};
pub use deadzone::DeadZone;
pub use file::{FitFigures, ModelFile, MODEL_FORMAT, MODEL_VERSION};
pub use hammerstein::{Hammerstein, HammersteinSim};
pub use plant::Plant;

#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    #[error("invalid model: {0}")]
    Invalid(String),
    #[error("cannot parse model file: {0}")]
    Parse(String),
    #[error("{0}")]
    Io(String),
    #[error("{file}: {inner}")]
    InFile { file: String, inner: Box<ModelError> },
}

impl ModelError {
    fn in_file(self, path: &Path) -> Self {
        ModelError::InFile { file: path.display().to_string(), inner: Box::new(self) }
    }
}

/// Push `v` in front of a short newest-first history, dropping the oldest (no-op when empty).
/// An element loop, not `rotate_right`: these histories hold 1–6 values, and the memmove call
/// `rotate_right` makes dominated the models' and the controller's per-sample step.
#[inline]
pub(crate) fn push_front(hist: &mut [f64], v: f64) {
    if hist.is_empty() {
        return;
    }
    for i in (1..hist.len()).rev() {
        hist[i] = hist[i - 1];
    }
    hist[0] = v;
}
