//! What can be wrong with a rig configuration or an effect set.

/// A rejected [`RigConfig`](super::RigConfig), [`Effects`](super::Effects) or rig call.
/// Every variant names the offending field so a user can fix the input.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RigError {
    /// A configuration field is out of its physical range.
    #[error("rig config: `{field}` = {}: {reason}", short(*value))]
    Config { field: &'static str, value: f64, reason: String },
    /// An effect's magnitude is out of range (possibly given the config it is applied to).
    #[error("rig effect `{effect}` = {}: {reason}", short(*value))]
    Effect { effect: &'static str, value: f64, reason: String },
    /// An effect assignment string (`name=value`) could not be understood.
    #[error("rig effect assignment `{text}`: {reason}")]
    Parse { text: String, reason: String },
    /// A run-time call got an argument out of range.
    #[error("rig: `{what}` = {}: {reason}", short(*value))]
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

/// A value as a reader wants it: plain, or with an exponent when very large or small (Rust's
/// plain form of 1e-300 has three hundred digits).
fn short(v: f64) -> String {
    if v != 0.0 && v.is_finite() && !(1e-4..1e15).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_in_messages_are_short() {
        assert_eq!(short(0.01), "0.01");
        assert_eq!(short(-350.0), "-350");
        assert_eq!(short(1e-300), "1e-300");
        assert_eq!(short(1e300), "1e300");
        assert_eq!(short(f64::NAN), "NaN");
        let e = RigError::config("dt_internal_s", 1e-300, "too fine");
        assert_eq!(e.to_string(), "rig config: `dt_internal_s` = 1e-300: too fine");
    }
}
