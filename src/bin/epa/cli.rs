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

/// An output file that cannot be written (a directory, a missing directory, a file or a directory
/// we may not write) is a usage error, found before any work is done.
pub fn output_file(flag: &str, path: &std::path::Path) -> CliResult {
    epa::fsio::check_output_file(path).map_err(|e| CliError::input(anyhow::anyhow!("{flag} {e}")))
}

/// An output directory that is (inside) an existing file, or that cannot be created or written in,
/// is a usage error, found before any work.
pub fn output_dir(path: &std::path::Path) -> CliResult {
    epa::fsio::check_output_dir(path).map_err(|e| CliError::input(anyhow::anyhow!("--out {e}")))
}

/// A model file a controller is designed from. Effects found by `epa diagnose` must parse (as
/// `epa simulate` requires), but a design uses only the dead zone and the ARX: say so on stderr.
pub fn model_for_design(path: &std::path::Path) -> Result<epa::model::ModelFile, CliError> {
    let mf = epa::model::ModelFile::load(path).map_err(CliError::input)?;
    if !mf.effects.is_empty() {
        let m = epa::model::augmented::AugmentedModel::from_file(&mf)
            .map_err(|e| CliError::input(anyhow::anyhow!("{}: {e}", path.display())))?;
        let names: Vec<&str> = m.effects.iter().map(|e| e.name()).collect();
        eprintln!(
            "epa: note: {} carries effects ({}) that the design leaves out: it uses the dead zone and the ARX only",
            path.display(),
            names.join(", ")
        );
    }
    Ok(mf)
}

/// Reads a recording for fitting or prediction: rows `epa daq` marked as not measured (`status`
/// `stale` or `fault:…`) are refused, or with `only_ok` cut down to the longest stretch of `ok`
/// rows; a run's end after a fault is left out. What was left out is said on stderr, and the
/// provenance names the lines used when they are not all.
pub fn read_measured(path: &std::path::Path, only_ok: bool) -> Result<(epa::recording::Recording, String), CliError> {
    let file = path.display().to_string();
    let mut rec = epa::recording::Recording::read_csv(path).map_err(CliError::input)?;
    let mut source = format!("recording {file}");
    if let Some(note) = rec.measured_only(&file, only_ok).map_err(CliError::input)? {
        eprintln!("{note}");
        if let Some((first, last)) = rec.line_range() {
            source += &format!(" (lines {first}–{last}, its measured samples)");
        }
    }
    Ok((rec, source))
}

/// A path as given, with the directory a relative one is taken from: a default such as
/// `target/fmu/…` only resolves from the repository's root.
pub fn path_from_here(path: &std::path::Path) -> String {
    match std::env::current_dir() {
        Ok(dir) if path.is_relative() => format!("{} (relative to {})", path.display(), dir.display()),
        _ => path.display().to_string(),
    }
}
