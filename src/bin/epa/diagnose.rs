//! `epa diagnose --model M --recording R --out DIR` (DESIGN.md §7): find the physics the model
//! misses, write DIR/diagnosis.json, DIR/augmented_model.json and DIR/report.html, and print a
//! plain-language summary. Blind: it reads only the model file and the recording.

use std::io::IsTerminal;
use std::path::PathBuf;

use anyhow::anyhow;
use epa::diagnose::{diagnose, write_outputs, DiagnoseError, Options};
use epa::model::ModelFile;

use crate::cli::{CliError, CliResult};

#[derive(clap::Args)]
#[command(allow_negative_numbers = true)]
pub struct Args {
    /// Model file (model.json, as written by `epa identify`).
    #[arg(long)]
    model: PathBuf,
    /// Recording CSV (time,[r,]u,y) that disagrees with the model.
    #[arg(long)]
    recording: PathBuf,
    /// Output directory (created if missing).
    #[arg(long)]
    out: PathBuf,
    /// Seed of the fitting (same seed, same diagnosis).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Candidate effects to try, comma-separated (default: all of DESIGN.md §7).
    #[arg(long, value_delimiter = ',')]
    candidates: Vec<String>,
    /// Short (localisation) prediction horizon, s.
    #[arg(long, default_value_t = 0.1)]
    short_horizon: f64,
    /// Long (fitting and judging) prediction horizon, s.
    #[arg(long, default_value_t = 0.5)]
    horizon: f64,
    /// Supply pressure in Pa at the recording's start, if known: reports a supply drift also in Pa/s.
    #[arg(long)]
    supply_pressure: Option<f64>,
    /// Allow re-fitting the ARX by least squares with each candidate (when the re-fitted plain
    /// model predicts this recording better than the given one).
    #[arg(long)]
    refit_arx: bool,
    /// Print diagnosis.json to stdout instead of the summary.
    #[arg(long)]
    json: bool,
    /// Use only the longest stretch of rows whose `status` is `ok` (an `epa daq` recording with
    /// stale or fault rows, which is refused without it).
    #[arg(long)]
    only_ok: bool,
}

pub fn run(a: Args) -> CliResult {
    crate::cli::output_dir(&a.out)?;
    let model = ModelFile::load(&a.model).map_err(CliError::input)?;
    let (rec, source) = crate::cli::read_measured(&a.recording, a.only_ok)?;
    for (name, v) in [("--short-horizon", a.short_horizon), ("--horizon", a.horizon)] {
        if !(v.is_finite() && v > 0.0) {
            return Err(CliError::input(anyhow!("{name} must be a positive number of seconds (got {v})")));
        }
    }
    if a.short_horizon > a.horizon {
        return Err(CliError::input(anyhow!(
            "--short-horizon {} s is longer than --horizon {} s (the localisation's horizon is the shorter one)",
            a.short_horizon,
            a.horizon
        )));
    }
    if let Some(p) = a.supply_pressure {
        if !(p.is_finite() && p > 0.0) {
            return Err(CliError::input(anyhow!("--supply-pressure must be a positive pressure in Pa (got {p})")));
        }
    }
    let opts = Options {
        short_horizon_s: a.short_horizon,
        long_horizon_s: a.horizon,
        candidates: a.candidates.iter().map(|s| s.trim().to_string()).filter(|s| !s.is_empty()).collect(),
        seed: a.seed,
        supply_pressure_pa: a.supply_pressure,
        refit_arx: a.refit_arx,
        ..Options::default()
    };
    let bar = std::io::stderr().is_terminal().then(|| {
        let b = indicatif::ProgressBar::new_spinner();
        b.enable_steady_tick(std::time::Duration::from_millis(120));
        b
    });
    let progress = |msg: &str| {
        if let Some(b) = &bar {
            b.set_message(msg.to_string());
        }
    };
    let file = a.recording.display().to_string();
    let outcome = diagnose(&model, &rec, &opts, &progress).map_err(|e| match e {
        DiagnoseError::Input(m) => CliError::input(anyhow!("{file}: {m}")),
        DiagnoseError::Model(m) => CliError::input(anyhow!("{}: {m}", a.model.display())),
    });
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let mut outcome = outcome?;
    // The library knows the model's provenance, not the files: name the two this diagnosis read.
    if let Some(s) = outcome.augmented.source.as_mut() {
        *s = format!("{s}; diagnosed on {source} against the model {}", a.model.display());
    }
    let d = write_outputs(&outcome, &a.out).map_err(CliError::failure)?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&d).map_err(CliError::failure)?);
    } else {
        print!("{}", d.summary);
        println!("Wrote {0}/diagnosis.json, {0}/{1} and {0}/report.html.", a.out.display(), d.augmented_model);
    }
    Ok(())
}
