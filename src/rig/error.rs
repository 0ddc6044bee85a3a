//! What can be wrong with a rig configuration or an effect set.

/// A rejected [`RigConfig`](super::RigConfig), [`Effects`](super::Effects) or rig call.
/// Every variant names the offending field so a user can fix the input.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RigError {
    /// A configuration field is out of its physical range.
    #[error("rig config: `{field}` = {value}: {reason}")]
    Config { field: &'static str, value: f64, reason: String },
    /// An effect's magnitude is out of range (possibly given the config it is applied to).
    #[error("rig effect `{effect}` = {value}: {reason}")]
    Effect { effect: &'static str, value: f64, reason: String },
    /// An effect assignment string (`name=value`) could not be understood.
    #[error("rig effect assignment `{text}`: {reason}")]
    Parse { text: String, reason: String },
    /// A run-time call got an argument out of range.
    #[error("rig: `{what}` = {value}: {reason}")]
    Argument { what: &'static str, value: f64, reason: String },
}

impl RigError {
    pub(crate) fn config(field: &'static str, value: f64, reason: impl Into<String>) -> Self {
        RigError::Config { field, value, reason: reason.into() }
    }
    pub(crate) fn effect(effect: &'static str, value: f64, reason: impl Into<String>) -> Self {
        RigError::Effect { effect, value, reason: reason.into() }
    }
}
