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

/// The most recorded time a killed process may lose, in s (one period when a period is longer).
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
    /// Creates the recording, replacing a file already at `path`.
    pub fn create(path: &Path, ts: f64) -> Result<Self, DaqError> {
        let f = File::create(path).map_err(|e| DaqError::Io(format!("{}: cannot create: {e}", path.display())))?;
        Self::start(f, path, ts)
    }

    /// Creates the recording, refusing (an input error) a regular file already at `path`: a run on
    /// the rig cannot be repeated. The check and the create are one step (`O_EXCL`), so a file that
    /// appears after a caller's own check is not truncated either. What exists and is not a regular
    /// file (/dev/stdout, a FIFO, a device) is written through.
    pub fn create_new(path: &Path, ts: f64) -> Result<Self, DaqError> {
        let io = |e: std::io::Error| DaqError::Io(format!("{}: cannot create: {e}", path.display()));
        let f = match File::options().write(true).create_new(true).open(path) {
            Ok(f) => f,
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                if std::fs::metadata(path).map_err(io)?.is_file() {
                    return Err(DaqError::Input(format!("{}: a recording is already there", path.display())));
                }
                File::options().write(true).open(path).map_err(io)?
            }
            Err(e) => return Err(io(e)),
        };
        Self::start(f, path, ts)
    }

    fn start(f: File, path: &Path, ts: f64) -> Result<Self, DaqError> {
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

    /// Rows written so far (the header not counted).
    pub fn rows(&self) -> u64 {
        self.rows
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn create_new_keeps_an_existing_recording_and_writes_through_a_device() {
        let dir = tempfile::tempdir().unwrap();
        let old = dir.path().join("run.csv");
        std::fs::write(&old, "time,r,u,y,status\n0,0,0,0.1,ok\n").unwrap();
        match Recorder::create_new(&old, 0.01) {
            Err(DaqError::Input(m)) => assert!(m.contains("run.csv") && m.contains("already there"), "{m}"),
            Err(e) => panic!("expected an input error, got {e}"),
            Ok(_) => panic!("an existing recording was opened for writing"),
        }
        assert_eq!(std::fs::read_to_string(&old).unwrap(), "time,r,u,y,status\n0,0,0,0.1,ok\n");

        let fresh = dir.path().join("new.csv");
        let mut rec = Recorder::create_new(&fresh, 0.01).unwrap();
        rec.row(0.0, 0.1, 0.5, 0.1, "ok").unwrap();
        rec.flush().unwrap();
        assert_eq!(std::fs::read_to_string(&fresh).unwrap(), "time,r,u,y,status\n0,0.1,0.5,0.1,ok\n");

        // Not a regular file: written through, as `epa daq --out /dev/null` has always done.
        Recorder::create_new(Path::new("/dev/null"), 0.01).unwrap().row(0.0, 0.0, 0.0, 0.0, "ok").unwrap();
    }
}
