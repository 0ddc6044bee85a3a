//! What every verb shares: the error type that carries the exit code.

use std::fmt;

/// A verb's failure: `Input` (bad arguments or input files, exit 2) or `Failure` (exit 1).
#[derive(Debug)]
pub enum CliError {
    Input(anyhow::Error),
    Failure(anyhow::Error),
}

impl CliError {
    pub fn exit_code(&self) -> i32 {
        match self {
            CliError::Input(_) => 2,
            CliError::Failure(_) => 1,
        }
    }
    pub fn input(e: impl Into<anyhow::Error>) -> Self {
        CliError::Input(e.into())
    }
    pub fn failure(e: impl Into<anyhow::Error>) -> Self {
        CliError::Failure(e.into())
    }
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CliError::Input(e) | CliError::Failure(e) => {
                if f.alternate() {
                    write!(f, "{e:#}")
                } else {
                    write!(f, "{e}")
                }
            }
        }
    }
}

pub type CliResult = Result<(), CliError>;

/// An output file that cannot be written (a directory, a missing directory) is a usage error,
/// found before any work is done.
pub fn output_file(flag: &str, path: &std::path::Path) -> CliResult {
    epa::fsio::check_output_file(path).map_err(|e| CliError::input(anyhow::anyhow!("{flag} {e}")))
}

/// An output directory that is (inside) an existing file is a usage error, found before any work.
pub fn output_dir(path: &std::path::Path) -> CliResult {
    epa::fsio::check_output_dir(path).map_err(|e| CliError::input(anyhow::anyhow!("--out {e}")))
}
