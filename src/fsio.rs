//! Output files written whole or not at all. The content goes to a temporary file beside the
//! target and is renamed over it only once complete, so a run that fails halfway (an error, a full
//! disk) leaves an existing file as it was, never truncated. Every error names the file.

use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

/// An output file being written; [`commit`](Self::commit) puts it in place. Dropped without a
/// commit, the temporary file is removed and the target is untouched.
pub struct AtomicFile {
    w: BufWriter<tempfile::NamedTempFile>,
    path: PathBuf,
}

fn named(path: &Path, e: io::Error) -> io::Error {
    io::Error::new(e.kind(), format!("{}: {e}", path.display()))
}

impl AtomicFile {
    /// Start writing `path`: its directory must exist and `path` must not be a directory.
    pub fn create(path: &Path) -> io::Result<Self> {
        let tmp = temp_beside(path, ".tmp")?;
        Ok(AtomicFile { w: BufWriter::new(tmp), path: path.to_path_buf() })
    }

    /// Flush and rename over the target.
    pub fn commit(self) -> io::Result<()> {
        let path = self.path;
        let tmp = self.w.into_inner().map_err(|e| named(&path, e.into_error()))?;
        tmp.as_file().sync_all().map_err(|e| named(&path, e))?;
        tmp.persist(&path).map_err(|e| named(&path, e.error))?;
        Ok(())
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.w.write(buf).map_err(|e| named(&self.path, e))
    }
    fn flush(&mut self) -> io::Result<()> {
        self.w.flush().map_err(|e| named(&self.path, e))
    }
}

/// A temporary file beside `path`, ending in `suffix`.
fn temp_beside(path: &Path, suffix: &str) -> io::Result<tempfile::NamedTempFile> {
    if path.is_dir() {
        return Err(io::Error::new(io::ErrorKind::IsADirectory, format!("{}: is a directory", path.display())));
    }
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let mut b = tempfile::Builder::new();
    b.prefix(".epa-").suffix(suffix);
    // The mode a plain create would get (0666 less the umask), not the temporary file's 0600.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        b.permissions(std::fs::Permissions::from_mode(0o666));
    }
    b.tempfile_in(dir).map_err(|e| named(path, e))
}

/// A temporary path beside `path` with its extension, for a writer that opens the file itself and
/// picks the format by the extension (plotters' PNG backend); `persist(path)` puts it in place,
/// and dropped, it is removed.
pub fn temp_path_beside(path: &Path) -> io::Result<tempfile::TempPath> {
    let ext = path.extension().map(|e| format!(".{}", e.to_string_lossy())).unwrap_or_default();
    Ok(temp_beside(path, &format!(".tmp{ext}"))?.into_temp_path())
}

/// Write `bytes` to `path` whole or not at all.
pub fn write(path: &Path, bytes: impl AsRef<[u8]>) -> io::Result<()> {
    let mut f = AtomicFile::create(path)?;
    f.write_all(bytes.as_ref())?;
    f.commit()
}

/// Refuse an output path that cannot be written before any work is done: a directory, or a
/// file in a directory that does not exist (or is a file).
pub fn check_output_file(path: &Path) -> Result<(), String> {
    if path.is_dir() {
        return Err(format!("{}: is a directory, not a file", path.display()));
    }
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() && d.exists() && !d.is_dir() => {
            Err(format!("{}: {} is a file, not a directory", path.display(), d.display()))
        }
        Some(d) if !d.as_os_str().is_empty() && !d.is_dir() => {
            Err(format!("{}: directory {} does not exist", path.display(), d.display()))
        }
        _ => Ok(()),
    }
}

/// Refuse an output directory that is an existing file, before any work is done.
pub fn check_output_dir(path: &Path) -> Result<(), String> {
    let mut p = Some(path);
    while let Some(d) = p.filter(|d| !d.as_os_str().is_empty()) {
        if d.exists() && !d.is_dir() {
            return Err(format!("{}: {} is a file, not a directory", path.display(), d.display()));
        }
        p = d.parent();
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_failed_write_leaves_the_old_file_and_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("out.csv");
        std::fs::write(&p, "old\n").unwrap();
        {
            let mut f = AtomicFile::create(&p).unwrap();
            f.write_all(b"half of the new").unwrap();
            // dropped without commit: the run failed
        }
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "old\n");
        write(&p, "new\n").unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "new\n");
        let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(names, vec![std::ffi::OsString::from("out.csv")], "no temporary file left behind");
    }

    #[cfg(unix)]
    #[test]
    fn the_file_gets_a_plain_create_mode_not_the_temporary_files() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("a"), dir.path().join("b"));
        std::fs::write(&a, "x").unwrap();
        write(&b, "x").unwrap();
        let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode(&b), mode(&a));
    }

    #[test]
    fn unwritable_outputs_are_named_before_any_work() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("f");
        std::fs::write(&file, "x").unwrap();
        assert!(check_output_file(dir.path()).unwrap_err().contains("is a directory"));
        assert!(check_output_file(&file.join("x.csv")).unwrap_err().contains("is a file"));
        assert!(check_output_file(&dir.path().join("nope/x.csv")).unwrap_err().contains("does not exist"));
        assert!(check_output_file(&dir.path().join("x.csv")).is_ok());
        assert!(check_output_file(Path::new("x.csv")).is_ok());
        assert!(check_output_dir(&file).unwrap_err().contains("is a file"));
        assert!(check_output_dir(&file.join("sub")).unwrap_err().contains("is a file"));
        assert!(check_output_dir(&dir.path().join("new/sub")).is_ok());
        assert!(AtomicFile::create(dir.path()).is_err());
    }
}
