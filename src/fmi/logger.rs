//! Logging through the host's callback.
//!
//! Hosts treat the message as a printf format, so the text is always passed as the argument of a
//! `"%s"` format. Errors and fatal errors are always reported (the standard says the logger has
//! been called whenever a function returns fmi2Warning or worse); warnings are on unless the host
//! switched `logStatusWarning` off; `logAll` (debug detail) follows `loggingOn` /
//! fmi2SetDebugLogging.

use std::ffi::{c_char, CString};

use fmi_rs::fmi2::types::{fmi2ComponentEnvironment, fmi2Status, fmi2String};

/// The logger type of the official header: variadic, unlike the non-variadic alias in fmi-rs.
pub type VariadicLogger =
    unsafe extern "C" fn(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);

/// Log categories declared in every model description, with their descriptions.
pub const CATEGORIES: &[(&str, &str)] = &[
    ("logStatusWarning", "Warnings: something looks wrong but the computation continues"),
    ("logStatusError", "Errors: misuse of the FMI API or invalid parameters; the call returns fmi2Error"),
    ("logStatusFatal", "Fatal errors: the instance cannot continue"),
    ("logAll", "Debug detail: calls, designs, parameter summaries"),
];

const WARNING: usize = 0;
const ERROR: usize = 1;
const FATAL: usize = 2;
const ALL: usize = 3;

/// What unit tests receive instead of C logger calls: (status, category, text).
#[cfg(test)]
pub(crate) type TestSink = std::rc::Rc<std::cell::RefCell<Vec<(fmi2Status, String, String)>>>;

/// The host's logger plus the per-category switches of one instance.
pub struct Logger {
    callback: Option<VariadicLogger>,
    env: fmi2ComponentEnvironment,
    instance_name: CString,
    enabled: [bool; 4],
    /// Unit tests read what would have been logged (a variadic C logger cannot be written in Rust).
    #[cfg(test)]
    pub(crate) sink: Option<TestSink>,
}

impl Logger {
    /// `callback` may be None (the host gave no logger): then nothing is logged.
    pub fn new(
        callback: Option<VariadicLogger>,
        env: fmi2ComponentEnvironment,
        instance_name: &str,
        logging_on: bool,
    ) -> Self {
        Logger {
            callback,
            env,
            instance_name: to_cstring(instance_name),
            enabled: [true, true, true, logging_on],
            #[cfg(test)]
            sink: None,
        }
    }

    /// A logger that drops everything (unit tests of the instance core).
    pub fn silent() -> Self {
        Logger::new(None, std::ptr::null_mut(), "test", false)
    }

    pub fn instance_name(&self) -> &str {
        self.instance_name.to_str().unwrap_or("?")
    }

    /// fmi2SetDebugLogging: with no categories, switch all; otherwise only the named ones.
    /// Unknown names are an error naming the declared categories.
    pub fn set_debug_logging(&mut self, on: bool, categories: &[String]) -> Result<(), String> {
        if categories.is_empty() {
            self.enabled = [on; 4];
            return Ok(());
        }
        let mut idx = Vec::with_capacity(categories.len());
        for c in categories {
            match CATEGORIES.iter().position(|(n, _)| n == c) {
                Some(i) => idx.push(i),
                None => {
                    let known: Vec<&str> = CATEGORIES.iter().map(|(n, _)| *n).collect();
                    return Err(format!("unknown log category \"{c}\" (declared: {})", known.join(", ")));
                }
            }
        }
        for i in idx {
            self.enabled[i] = on;
        }
        Ok(())
    }

    pub fn debug_enabled(&self) -> bool {
        self.enabled[ALL]
    }

    pub fn error(&self, text: &str) {
        self.emit(fmi2Status::Error, ERROR, text);
    }

    pub fn fatal(&self, text: &str) {
        self.emit(fmi2Status::Fatal, FATAL, text);
    }

    pub fn warning(&self, text: &str) {
        if self.enabled[WARNING] {
            self.emit(fmi2Status::Warning, WARNING, text);
        }
    }

    /// Debug detail, only when `logAll` is on. Takes a closure so disabled logging costs nothing.
    pub fn debug(&self, text: impl FnOnce() -> String) {
        if self.enabled[ALL] {
            self.emit(fmi2Status::Ok, ALL, &text());
        }
    }

    fn emit(&self, status: fmi2Status, category: usize, text: &str) {
        #[cfg(test)]
        if let Some(sink) = &self.sink {
            sink.borrow_mut().push((status, CATEGORIES[category].0.to_string(), text.to_string()));
        }
        let Some(cb) = self.callback else { return };
        let cat = to_cstring(CATEGORIES[category].0);
        let msg = to_cstring(text);
        let fmt: &[u8] = b"%s\0";
        // SAFETY: the host gave us this logger for this instance; all strings are NUL-terminated
        // and live until the call returns; the format consumes exactly one string argument.
        unsafe {
            cb(
                self.env,
                self.instance_name.as_ptr(),
                status,
                cat.as_ptr(),
                fmt.as_ptr() as *const c_char,
                msg.as_ptr(),
            );
        }
    }
}

/// A C string from Rust text, with interior NULs replaced (they would truncate the message).
pub fn to_cstring(s: &str) -> CString {
    CString::new(s.replace('\0', "\u{FFFD}")).unwrap_or_default()
}
