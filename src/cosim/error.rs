//! One error type for the importer and the master. Every variant names the FMU (or instance)
//! and, for failed FMI calls, the call and the messages the FMU logged, so a user can act on it
//! without a debugger.

use std::fmt;
use std::path::PathBuf;

/// An FMI 2.0 status code as returned by an FMU (kept raw: a broken FMU may return anything).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    Ok,
    Warning,
    Discard,
    Error,
    Fatal,
    Pending,
    /// A value outside the FMI 2.0 enumeration.
    Invalid(i32),
}

impl Status {
    pub fn from_raw(raw: i32) -> Self {
        match raw {
            0 => Status::Ok,
            1 => Status::Warning,
            2 => Status::Discard,
            3 => Status::Error,
            4 => Status::Fatal,
            5 => Status::Pending,
            other => Status::Invalid(other),
        }
    }
}

impl fmt::Display for Status {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Status::Ok => f.write_str("fmi2OK"),
            Status::Warning => f.write_str("fmi2Warning"),
            Status::Discard => f.write_str("fmi2Discard"),
            Status::Error => f.write_str("fmi2Error"),
            Status::Fatal => f.write_str("fmi2Fatal"),
            Status::Pending => f.write_str("fmi2Pending"),
            Status::Invalid(v) => write!(f, "invalid status {v}"),
        }
    }
}

/// One message an FMU sent through the logger callback (already formatted: printf varargs are
/// expanded in C before they reach Rust).
#[derive(Debug, Clone, PartialEq)]
pub struct LogMessage {
    pub status: Status,
    pub category: String,
    pub message: String,
}

impl fmt::Display for LogMessage {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "[{}] [{}] {}", self.status, self.category, self.message.trim_end())
    }
}

/// Renders the FMU's log as a suffix of an error message (empty when the FMU said nothing).
fn log_suffix(log: &[LogMessage]) -> String {
    if log.is_empty() {
        return " (the FMU logged nothing)".to_owned();
    }
    let lines: Vec<String> = log.iter().map(|m| m.message.trim_end().to_owned()).collect();
    format!("; FMU log: {}", lines.join(" | "))
}

#[derive(Debug, thiserror::Error)]
/// Field `cause` (not `source`): the message already embeds it, so error-chain printers
/// (`anyhow`'s `{:#}`) do not repeat it.
pub enum CosimError {
    #[error("{path}: cannot read FMU: {cause}")]
    Io { path: PathBuf, cause: std::io::Error },

    #[error("{path}: not an FMU (not a zip archive): {cause}")]
    NotZip { path: PathBuf, cause: zip::result::ZipError },

    #[error("{path}: cannot unpack FMU: {cause}")]
    Unpack { path: PathBuf, cause: zip::result::ZipError },

    #[error("{path}: not an FMU: no modelDescription.xml at the root of the archive")]
    NoModelDescription { path: PathBuf },

    #[error("{path}: invalid modelDescription.xml: {reason}")]
    BadModelDescription { path: PathBuf, reason: String },

    #[error("{path}: FMU '{model}' has no Co-Simulation interface (only FMI 2.0 CS is supported)")]
    NotCoSimulation { path: PathBuf, model: String },

    #[error("FMU {fmu}: no binary for this platform: {path} is missing (found: {found})")]
    MissingBinary { fmu: String, path: PathBuf, found: String },

    #[error("FMU {fmu}: cannot load {path}: {cause}")]
    Load { fmu: String, path: PathBuf, cause: libloading::Error },

    #[error("FMU {fmu}: the binary does not export {symbol}")]
    MissingSymbol { fmu: String, symbol: &'static str },

    #[error("FMU {fmu}: fmi2Instantiate of instance '{instance}' failed{}", log_suffix(.log))]
    Instantiate { fmu: String, instance: String, log: Vec<LogMessage> },

    #[error("FMU {fmu}, instance '{instance}': {call} returned {status}{}", log_suffix(.log))]
    Call { fmu: String, instance: String, call: &'static str, status: Status, log: Vec<LogMessage> },

    #[error("FMU {fmu}, instance '{instance}': {call}: {reason}")]
    Usage { fmu: String, instance: String, call: &'static str, reason: String },

    /// An instance of this FMU returned fmi2Fatal before: FMI 2.0 allows no further call to any
    /// of its instances, so none is made (not even fmi2FreeInstance).
    #[error(
        "FMU {fmu}, instance '{instance}': not called: an instance of this FMU returned fmi2Fatal, after which FMI 2.0 allows no call to any of its instances"
    )]
    FmuFatal { fmu: String, instance: String },

    #[error("FMU {fmu}: no variable named '{name}' ({hint})")]
    UnknownVariable { fmu: String, name: String, hint: String },

    #[error("{fmu}.{name}: {reason}")]
    BadVariable { fmu: String, name: String, reason: String },

    #[error("no FMU instance named '{name}' in '{spec}' (instances: {known})")]
    UnknownInstance { name: String, spec: String, known: String },

    #[error("bad connection '{spec}': {reason}")]
    BadConnection { spec: String, reason: String },

    #[error("bad input '{spec}': {reason}")]
    BadInput { spec: String, reason: String },

    #[error("bad parameter '{spec}': {reason}")]
    BadParameter { spec: String, reason: String },

    #[error("algebraic loop through direct feedthrough: {cycle} (use the Jacobi scheme, or an FMU whose ModelStructure declares no feedthrough)")]
    AlgebraicLoop { cycle: String },

    #[error("{0}")]
    Config(String),

    #[error("{path}: cannot write output: {cause}")]
    Output { path: PathBuf, cause: std::io::Error },

    /// An error during a run, with the communication point where it happened.
    #[error("at t = {t} s: {cause}")]
    AtTime { t: f64, cause: Box<CosimError> },

    /// An FMU refused a call of its set-up (a `--param` value, or its initialisation with the
    /// values given): what the user gave is at fault, not the run.
    #[error("{cause}")]
    Setup { cause: Box<CosimError> },
}

impl CosimError {
    /// True when the user's input is at fault (a file, a name, a value, a parameter the FMU
    /// refuses while being set up): `epa` exits with 2. Failures of the FMU itself (load, calls
    /// during the run) are runtime failures (exit 1).
    pub fn is_input_error(&self) -> bool {
        match self {
            CosimError::AtTime { cause, .. } => return cause.is_input_error(),
            CosimError::Setup { .. } => return true,
            _ => {}
        }
        !matches!(
            self,
            CosimError::Load { .. }
                | CosimError::MissingSymbol { .. }
                | CosimError::Instantiate { .. }
                | CosimError::Call { .. }
                | CosimError::Usage { .. }
                | CosimError::FmuFatal { .. }
                | CosimError::Output { .. }
        )
    }

    /// This error as one of the set-up (parameters, initialisation): a call the FMU refused
    /// becomes [`CosimError::Setup`], an input error; others stay as they are.
    pub fn during_setup(self) -> Self {
        match self {
            // fmi2Fatal is the FMU broken, whatever it was given.
            CosimError::Call { status: Status::Fatal, .. } => self,
            CosimError::Call { .. } => CosimError::Setup { cause: Box::new(self) },
            other => other,
        }
    }

    /// The messages the FMU logged with this error (empty for errors that are not FMI calls).
    pub fn fmu_log(&self) -> &[LogMessage] {
        match self {
            CosimError::Instantiate { log, .. } | CosimError::Call { log, .. } => log,
            CosimError::AtTime { cause, .. } | CosimError::Setup { cause } => cause.fmu_log(),
            _ => &[],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A call the FMU refuses during set-up is the user's input at fault; the same call refused
    /// during the run is a runtime failure.
    #[test]
    fn refusals_during_setup_are_input_errors() {
        let call = || CosimError::Call {
            fmu: "F".into(),
            instance: "i".into(),
            call: "fmi2SetInteger",
            status: Status::Error,
            log: vec![],
        };
        assert!(!call().is_input_error());
        assert!(!CosimError::AtTime { t: 0.5, cause: Box::new(call()) }.is_input_error());
        let setup = call().during_setup();
        assert!(setup.is_input_error());
        assert_eq!(setup.to_string(), call().to_string(), "the message is the call's");
        let other = CosimError::Config("x".into()).during_setup();
        assert!(matches!(other, CosimError::Config(_)), "only refused calls change");
        let fatal = CosimError::Call {
            fmu: "F".into(),
            instance: "i".into(),
            call: "fmi2ExitInitializationMode",
            status: Status::Fatal,
            log: vec![],
        }
        .during_setup();
        assert!(!fatal.is_input_error(), "fmi2Fatal is the FMU's failure, not the input's: {fatal:?}");
    }
}
