//! `epa simulate --model M --recording R --out S.csv [--horizon K]` (DESIGN.md §7): writes `time,y`,
//! the K-step-ahead prediction of R's y from R's u, or the free run from rest at y[0] without K.

use std::path::{Path, PathBuf};

use anyhow::anyhow;
use epa::model::ModelFile;

use crate::cli::{CliError, CliResult};

#[derive(clap::Args)]
#[command(allow_negative_numbers = true)]
pub struct Args {
    /// Model file (model.json).
    #[arg(long)]
    model: PathBuf,
    /// Recording CSV whose u drives the model (and whose y seeds a k-step prediction).
    #[arg(long)]
    recording: PathBuf,
    /// Output CSV (time,y).
    #[arg(long)]
    out: PathBuf,
    /// k-step-ahead prediction horizon in samples (free run if absent).
    #[arg(long)]
    horizon: Option<usize>,
    /// Use only the longest stretch of rows whose `status` is `ok` (an `epa daq` recording with
    /// stale or fault rows, which is refused without it).
    #[arg(long)]
    only_ok: bool,
}

/// Relative tolerance between the model's and the recording's sample period.
const TS_TOLERANCE: f64 = 1e-3;

pub fn run(a: Args) -> CliResult {
    crate::cli::output_file("--out", &a.out)?;
    if same_file(&a.out, &a.recording) {
        return Err(CliError::input(anyhow!("--out {} is the recording itself: give another file", a.out.display())));
    }
    let mf = ModelFile::load(&a.model).map_err(CliError::input)?;
    let (rec, _) = crate::cli::read_measured(&a.recording, a.only_ok)?;
    match a.horizon {
        Some(0) => return Err(CliError::input(anyhow!("--horizon must be at least 1 sample"))),
        // A horizon as long as the recording predicts nothing: every sample would be copied.
        Some(k) if k >= rec.len() => {
            return Err(CliError::input(anyhow!(
                "--horizon {k} samples is not shorter than the recording ({} samples)",
                rec.len()
            )))
        }
        _ => {}
    }
    let ts = rec.ts();
    if ((ts - mf.ts) / mf.ts).abs() > TS_TOLERANCE {
        return Err(CliError::input(anyhow!(
            "{}: sampled at {ts} s but the model {} is for Ts = {} s",
            a.recording.display(),
            a.model.display(),
            mf.ts
        )));
    }
    let y = if mf.effects.is_empty() {
        let m = mf.hammerstein();
        epa::model::augmented::finite(match a.horizon {
            Some(k) => m.predict(&rec.u, &rec.y, k),
            None => m.simulate(&rec.u, rec.y[0]),
        })
        .map_err(|e| CliError::input(anyhow!("{}: {e}", a.model.display())))?
    } else {
        // A model augmented by `epa diagnose`: the effects are simulated with it.
        match a.horizon {
            Some(k) => epa::model::augmented::predict(&mf, &rec.u, &rec.y, Some(k)),
            None => epa::model::augmented::simulate(&mf, &rec.u, rec.y[0]),
        }
        .map_err(|e| CliError::input(anyhow!("{}: {e}", a.model.display())))?
    };
    write_time_y(&a.out, &rec.time, &y).map_err(|e| CliError::failure(anyhow!("cannot write: {e}")))?;
    let what = match a.horizon {
        Some(k) => format!("{k}-step-ahead prediction ({} s ahead)", (k as f64 * ts * 1e9).round() / 1e9),
        None => "free-run simulation".to_string(),
    };
    println!("wrote {} ({} samples of time,y: the {what} of {})", a.out.display(), y.len(), a.recording.display());
    Ok(())
}

/// Whole or not at all ([`epa::fsio`]).
fn write_time_y(path: &Path, time: &[f64], y: &[f64]) -> std::io::Result<()> {
    let mut file = epa::fsio::AtomicFile::create(path)?;
    {
        let mut w = csv::Writer::from_writer(&mut file);
        w.write_record(["time", "y"])?;
        for (t, v) in time.iter().zip(y) {
            w.write_record([t.to_string(), v.to_string()])?;
        }
        w.flush()?;
    }
    file.commit()
}

/// Both paths name one existing file.
fn same_file(a: &Path, b: &Path) -> bool {
    matches!((a.canonicalize(), b.canonicalize()), (Ok(x), Ok(y)) if x == y)
}
