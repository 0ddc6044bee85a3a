//! The run's recording, written as it happens: DESIGN.md §5 CSV `time,r,u,y,status`, flushed to the
//! operating system every few periods so a killed host loses at most [`MAX_LOSS_S`] of data.
//!
//! `time` is the nominal sample time k·Ts (the sampled-data time the model uses; timing lives in
//! the sidecar JSON). `u` is the command actually sent; `y` the position used at that tick (the held
//! value when the sample was stale or invalid, so the file stays finite and readable by
//! [`crate::recording::Recording::read_csv`]). `status`: `ok`, `stale` (no fresh sample, previous
//! position held), `fault:<name>` (valve at null; see [`super::watchdog::Fault::name`]).

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use super::DaqError;

/// The most recorded time a killed process may lose, in s.
pub const MAX_LOSS_S: f64 = 0.1;
/// Flush at least every this many periods.
pub const MAX_FLUSH_PERIODS: u64 = 10;

pub struct Recorder {
    w: BufWriter<File>,
    path: PathBuf,
    flush_every: u64,
    rows: u64,
}

impl Recorder {
    pub fn create(path: &Path, ts: f64) -> Result<Self, DaqError> {
        let f = File::create(path).map_err(|e| DaqError::Io(format!("{}: cannot create: {e}", path.display())))?;
        let mut w = BufWriter::new(f);
        let flush_every = ((MAX_LOSS_S / ts).floor() as u64).clamp(1, MAX_FLUSH_PERIODS);
        writeln!(w, "time,r,u,y,status").map_err(|e| DaqError::Io(format!("{}: {e}", path.display())))?;
        let mut rec = Recorder { w, path: path.to_path_buf(), flush_every, rows: 0 };
        rec.flush()?;
        Ok(rec)
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    pub fn flush_every(&self) -> u64 {
        self.flush_every
    }

    pub fn row(&mut self, t: f64, r: f64, u: f64, y: f64, status: &str) -> Result<(), DaqError> {
        writeln!(self.w, "{t},{r},{u},{y},{status}").map_err(|e| self.err(e))?;
        self.rows += 1;
        if self.rows.is_multiple_of(self.flush_every) {
            self.flush()?;
        }
        Ok(())
    }

    pub fn flush(&mut self) -> Result<(), DaqError> {
        self.w.flush().map_err(|e| self.err(e))
    }

    fn err(&self, e: std::io::Error) -> DaqError {
        DaqError::Io(format!("{}: write failed: {e}", self.path.display()))
    }
}

/// The sidecar path: `rec.csv` → `rec.timing.json`.
pub fn timing_path(recording: &Path) -> PathBuf {
    recording.with_extension("timing.json")
}
