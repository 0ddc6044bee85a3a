//! Output files written whole or not at all. A plain file (new, or an existing regular file with
//! no other hard link) is written to a temporary file beside it, `<name>.<random>.partial`, and
//! renamed over it once complete, keeping an existing file's mode: a run that fails halfway (an
//! error, a full disk) leaves the file as it was. Anything a rename would replace instead of
//! writing to (a symlink, a device, a FIFO, `/dev/stdout`, a file with other hard links), and a
//! file in a directory where no temporary can be made, is written in place, as a plain create
//! would. Every error names the file.
//!
//! A process killed by a signal runs no destructors, so the temporary files being written are
//! also listed here, with any other temporary path registered as a [`Temporary`] (an FMU's
//! unpacked directory): [`remove_temporaries_and_exit`] (the `epa` binary's Ctrl-C/SIGTERM handler)
//! removes them, and an interrupted run leaves its outputs as they were, with no `.partial`
//! beside them and nothing of its own in the temporary directory.

use std::fs::{File, OpenOptions};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The temporary files being written now, and other temporary paths (registered while they exist).
static LIVE: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn live() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    LIVE.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// Remove every temporary file still being written and every registered temporary directory,
/// run `farewell`, and exit the process with `code` (for a signal handler: the targets are left
/// as they were). The list stays locked throughout, so no other thread registers or releases a
/// path between the sweep and the end.
pub fn remove_temporaries_and_exit(code: i32, farewell: impl FnOnce()) -> ! {
    let list = live();
    sweep(&list, |_| true);
    farewell();
    std::process::exit(code)
}

#[cfg(test)]
fn remove_temporaries_where(pick: impl Fn(&Path) -> bool) -> usize {
    sweep(&live(), pick)
}

fn sweep(list: &[PathBuf], pick: impl Fn(&Path) -> bool) -> usize {
    let remove = |p: &Path| if p.is_dir() { std::fs::remove_dir_all(p) } else { std::fs::remove_file(p) };
    list.iter().filter(|p| pick(p) && remove(p).is_ok()).count()
}

#[cfg(test)]
pub(crate) fn temporaries() -> Vec<PathBuf> {
    live().clone()
}

/// A temporary path's registration in the list the signal handler reads: made when the path is
/// created, dropped after it is removed (or persisted). The owner removes it; the registration
/// only tells the signal handler what to remove if the owner never gets to.
pub struct Temporary(PathBuf);

impl Temporary {
    pub fn register(path: &Path) -> Self {
        live().push(path.to_path_buf());
        Temporary(path.to_path_buf())
    }
}

impl Drop for Temporary {
    fn drop(&mut self) {
        let mut l = live();
        if let Some(i) = l.iter().position(|p| *p == self.0) {
            l.swap_remove(i);
        }
    }
}

/// An output file being written; [`commit`](Self::commit) puts it in place. Dropped without a
/// commit, a temporary file is removed and the target is untouched (an in-place one keeps what
/// was written).
pub struct AtomicFile {
    w: BufWriter<Sink>,
    path: PathBuf,
}

enum Sink {
    /// Fields drop in order: the file is removed (unless persisted) before it is unregistered.
    Temp(tempfile::NamedTempFile, Temporary),
    InPlace(File),
}

impl Write for Sink {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        match self {
            Sink::Temp(t, _) => t.write(buf),
            Sink::InPlace(f) => f.write(buf),
        }
    }
    fn flush(&mut self) -> io::Result<()> {
        match self {
            Sink::Temp(t, _) => t.flush(),
            Sink::InPlace(f) => f.flush(),
        }
    }
}

fn named(path: &Path, e: io::Error) -> io::Error {
    io::Error::new(e.kind(), format!("{}: {e}", path.display()))
}

/// How `path` is written.
enum Plan {
    /// Through a temporary file renamed over it; `Some(mode)` of the file it replaces.
    Rename(Option<std::fs::Permissions>),
    InPlace,
}

fn plan(path: &Path) -> io::Result<Plan> {
    match std::fs::symlink_metadata(path) {
        Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(Plan::Rename(None)),
        Err(e) => Err(named(path, e)),
        Ok(m) if m.is_dir() => {
            Err(io::Error::new(io::ErrorKind::IsADirectory, format!("{}: is a directory", path.display())))
        }
        Ok(m) if m.file_type().is_file() && single_link(&m) => {
            // A file we may not write (read-only) stays refused, as a plain create refuses it.
            OpenOptions::new().write(true).open(path).map_err(|e| named(path, e))?;
            Ok(Plan::Rename(Some(m.permissions())))
        }
        Ok(_) => Ok(Plan::InPlace),
    }
}

#[cfg(unix)]
fn single_link(m: &std::fs::Metadata) -> bool {
    use std::os::unix::fs::MetadataExt;
    m.nlink() <= 1
}

#[cfg(not(unix))]
fn single_link(_: &std::fs::Metadata) -> bool {
    true
}

/// A temporary file beside `path`, `<name>.<random>.partial<ext>`, with `mode` or, for a new
/// file, the mode a plain create would get (0666 less the umask), not tempfile's 0600.
fn temp_beside(path: &Path, ext: &str, mode: Option<&std::fs::Permissions>) -> io::Result<tempfile::NamedTempFile> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let prefix = format!("{name}.");
    let suffix = format!(".partial{ext}");
    let mut b = tempfile::Builder::new();
    b.prefix(&prefix).suffix(&suffix);
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        b.permissions(std::fs::Permissions::from_mode(0o666));
    }
    let tmp = b.tempfile_in(dir)?;
    if let Some(mode) = mode {
        tmp.as_file().set_permissions(mode.clone())?;
    }
    Ok(tmp)
}

/// The temporary file `path` is written through, or `None` to write it in place: a target a
/// rename would replace rather than write to, or a writable file in a directory where no
/// temporary can be made (as a plain create, which needs no new entry there).
fn temp_for(path: &Path, ext: &str) -> io::Result<Option<tempfile::NamedTempFile>> {
    match plan(path)? {
        Plan::Rename(mode) => match temp_beside(path, ext, mode.as_ref()) {
            Ok(t) => Ok(Some(t)),
            Err(e) if e.kind() == io::ErrorKind::PermissionDenied && mode.is_some() => Ok(None),
            Err(e) => Err(named(path, e)),
        },
        Plan::InPlace => Ok(None),
    }
}

impl AtomicFile {
    /// Start writing `path` (see the module docs for when it goes through a temporary file).
    pub fn create(path: &Path) -> io::Result<Self> {
        let sink = match temp_for(path, "")? {
            Some(t) => {
                let reg = Temporary::register(t.path());
                Sink::Temp(t, reg)
            }
            None => Sink::InPlace(File::create(path).map_err(|e| named(path, e))?),
        };
        Ok(AtomicFile { w: BufWriter::new(sink), path: path.to_path_buf() })
    }

    /// Flush and put the file in place.
    pub fn commit(self) -> io::Result<()> {
        let path = self.path;
        match self.w.into_inner().map_err(|e| named(&path, e.into_error()))? {
            Sink::Temp(tmp, _reg) => {
                tmp.as_file().sync_all().map_err(|e| named(&path, e))?;
                tmp.persist(&path).map_err(|e| named(&path, e.error))?;
            }
            Sink::InPlace(mut f) => f.flush().map_err(|e| named(&path, e))?,
        }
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

/// Write `bytes` to `path` whole or not at all.
pub fn write(path: &Path, bytes: impl AsRef<[u8]>) -> io::Result<()> {
    let mut f = AtomicFile::create(path)?;
    f.write_all(bytes.as_ref())?;
    f.commit()
}

/// Let `render` write a file by its path (plotters' PNG backend opens the file itself and picks the
/// format by the extension), whole or not at all as [`AtomicFile`] writes.
pub fn write_by_path(path: &Path, render: impl FnOnce(&Path) -> Result<(), String>) -> Result<(), String> {
    let ext = path.extension().map(|e| format!(".{}", e.to_string_lossy())).unwrap_or_default();
    match temp_for(path, &ext).map_err(|e| e.to_string())? {
        Some(t) => {
            let _reg = Temporary::register(t.path()); // dropped last: after the file is gone or in place
            let tmp = t.into_temp_path();
            render(&tmp)?;
            tmp.persist(path).map_err(|e| named(path, e.error).to_string())
        }
        None => render(path),
    }
}

/// Refuse an output path that cannot be written, before any work is done: a directory (or a
/// name ending in `/`), a file in a directory that does not exist (or is a file) or where no file
/// can be created, or an existing file that cannot be opened for writing.
pub fn check_output_file(path: &Path) -> Result<(), String> {
    if path.is_dir() {
        return Err(format!("{}: is a directory, not a file", path.display()));
    }
    if path.as_os_str().to_string_lossy().ends_with('/') {
        return Err(format!("{}: ends in `/`, so it names a directory, not a file", path.display()));
    }
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if dir.exists() && !dir.is_dir() {
        return Err(format!("{}: {} is a file, not a directory", path.display(), dir.display()));
    }
    if !dir.is_dir() {
        return Err(format!("{}: directory {} does not exist", path.display(), dir.display()));
    }
    match std::fs::symlink_metadata(path) {
        // Opening a regular file for writing (no truncation) tells whether it can be written; a
        // FIFO or device is not opened here (a FIFO would block until a reader comes).
        Ok(m) if m.file_type().is_file() => OpenOptions::new()
            .write(true)
            .open(path)
            .map(|_| ())
            .map_err(|e| format!("{}: cannot be written: {e}", path.display())),
        Ok(_) => Ok(()),
        Err(_) => tempfile::tempfile_in(dir)
            .map(|_| ())
            .map_err(|e| format!("{}: no file can be created in {}: {e}", path.display(), dir.display())),
    }
}

/// Refuse an output directory that cannot be used, before any work is done: it or a directory on
/// its path is an existing file, no file can be created in it, or (when it does not exist yet) it
/// cannot be created in the nearest directory that does exist.
pub fn check_output_dir(path: &Path) -> Result<(), String> {
    // Without a trailing `/`: `a-file/` names the file `a-file` here (a stat of it with the slash
    // fails, so the file would go unseen).
    let normal: std::path::PathBuf = path.components().collect();
    let mut nearest = None;
    let mut p = Some(normal.as_path());
    while let Some(d) = p.filter(|d| !d.as_os_str().is_empty()) {
        if d.exists() && !d.is_dir() {
            return Err(format!("{}: {} is a file, not a directory", path.display(), d.display()));
        }
        if nearest.is_none() && d.is_dir() {
            nearest = Some(d);
        }
        p = d.parent();
    }
    let nearest = nearest.unwrap_or(Path::new("."));
    if nearest == normal {
        tempfile::tempfile_in(path)
            .map(|_| ())
            .map_err(|e| format!("{}: no file can be created in it: {e}", path.display()))
    } else {
        tempfile::TempDir::new_in(nearest)
            .map(|_| ())
            .map_err(|e| format!("{}: cannot be created in {}: {e}", path.display(), nearest.display()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> =
            std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        v.sort();
        v
    }

    /// The temporary files of this directory that the registry lists.
    fn listed(dir: &Path) -> Vec<PathBuf> {
        temporaries().into_iter().filter(|p| p.starts_with(dir)).collect()
    }

    #[test]
    fn temporaries_are_listed_while_they_exist_and_removable_by_the_signal_handler() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("a.csv"), dir.path().join("b.csv"));
        std::fs::write(&a, "old a").unwrap();
        let mut fa = AtomicFile::create(&a).unwrap();
        fa.write_all(b"new a, half written").unwrap();
        let fb = AtomicFile::create(&b).unwrap();
        let open = listed(dir.path());
        assert_eq!(open.len(), 2, "{open:?}");
        assert!(open.iter().all(|p| p.is_file() && p.to_string_lossy().contains(".partial")));

        // What the Ctrl-C handler does before it exits (here only to this test's files: other
        // tests write beside it in this process): the targets stay as they were.
        assert_eq!(remove_temporaries_where(|p| p.starts_with(dir.path())), 2);
        assert!(open.iter().all(|p| !p.exists()));
        assert_eq!(std::fs::read_to_string(&a).unwrap(), "old a");
        assert!(!b.exists());
        drop((fa, fb));
        assert_eq!(listed(dir.path()), Vec::<PathBuf>::new());

        // A committed file is unregistered too.
        let mut f = AtomicFile::create(&b).unwrap();
        f.write_all(b"b").unwrap();
        assert_eq!(listed(dir.path()).len(), 1);
        f.commit().unwrap();
        assert_eq!(listed(dir.path()), Vec::<PathBuf>::new());
        assert_eq!(names(dir.path()), ["a.csv", "b.csv"]);

        // A registered directory (an FMU's unpacked files) goes too, with its contents.
        let unpacked = dir.path().join("unpacked");
        std::fs::create_dir_all(unpacked.join("binaries")).unwrap();
        std::fs::write(unpacked.join("binaries").join("m.so"), b"elf").unwrap();
        let reg = Temporary::register(&unpacked);
        assert_eq!(listed(dir.path()), std::slice::from_ref(&unpacked));
        assert_eq!(remove_temporaries_where(|p| p.starts_with(dir.path())), 1);
        assert!(!unpacked.exists());
        drop(reg);
        assert_eq!(listed(dir.path()), Vec::<PathBuf>::new());
    }

    #[test]
    fn a_failed_write_leaves_the_old_file_and_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("out.csv");
        std::fs::write(&p, "old\n").unwrap();
        {
            let mut f = AtomicFile::create(&p).unwrap();
            f.write_all(b"half of the new").unwrap();
            assert_eq!(names(dir.path()).len(), 2, "the new content goes to a temporary beside");
            // dropped without commit: the run failed
        }
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "old\n");
        write(&p, "new\n").unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "new\n");
        assert_eq!(names(dir.path()), ["out.csv"], "no temporary file left behind");
    }

    #[cfg(unix)]
    #[test]
    fn a_new_file_gets_a_plain_create_mode_and_an_existing_one_keeps_its_own() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let (a, b, c) = (dir.path().join("a"), dir.path().join("b"), dir.path().join("c"));
        std::fs::write(&a, "x").unwrap();
        write(&b, "x").unwrap();
        let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode(&b), mode(&a));
        std::fs::write(&c, "private").unwrap();
        std::fs::set_permissions(&c, std::fs::Permissions::from_mode(0o600)).unwrap();
        write(&c, "still private").unwrap();
        assert_eq!(mode(&c), 0o600);
    }

    /// A rename would replace a symlink or a hard-linked file instead of writing to it: those
    /// are written in place, through the link, as a plain create writes them.
    #[cfg(unix)]
    #[test]
    fn links_are_written_through_not_replaced() {
        use std::os::unix::fs::MetadataExt;
        let dir = tempfile::tempdir().unwrap();
        let (real, link, hard) = (dir.path().join("real"), dir.path().join("link"), dir.path().join("hard"));
        std::fs::write(&real, "old").unwrap();
        std::os::unix::fs::symlink(&real, &link).unwrap();
        write(&link, "via symlink").unwrap();
        assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink());
        assert_eq!(std::fs::read_to_string(&real).unwrap(), "via symlink");
        std::fs::hard_link(&real, &hard).unwrap();
        write(&hard, "via hard link").unwrap();
        assert_eq!(std::fs::read_to_string(&real).unwrap(), "via hard link");
        assert_eq!(std::fs::metadata(&real).unwrap().nlink(), 2);
        let png = dir.path().join("p.png");
        std::os::unix::fs::symlink(&real, &png).unwrap();
        write_by_path(&png, |p| std::fs::write(p, "rendered").map_err(|e| e.to_string())).unwrap();
        assert!(std::fs::symlink_metadata(&png).unwrap().file_type().is_symlink());
        assert_eq!(std::fs::read_to_string(&real).unwrap(), "rendered");
        assert_eq!(names(dir.path()), ["hard", "link", "p.png", "real"]);
    }

    #[test]
    fn unwritable_outputs_are_named_before_any_work() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("f");
        std::fs::write(&file, "x").unwrap();
        assert!(check_output_file(dir.path()).unwrap_err().contains("is a directory"));
        assert!(check_output_file(&file.join("x.csv")).unwrap_err().contains("is a file"));
        assert!(check_output_file(&dir.path().join("nope/x.csv")).unwrap_err().contains("does not exist"));
        let slash = format!("{}/new/", dir.path().display());
        assert!(check_output_file(Path::new(&slash)).unwrap_err().contains("names a directory"));
        assert!(check_output_file(&dir.path().join("x.csv")).is_ok());
        assert!(check_output_file(&file).is_ok());
        assert!(check_output_file(Path::new("x.csv")).is_ok());
        assert!(check_output_dir(&file).unwrap_err().contains("is a file"));
        assert!(check_output_dir(&file.join("sub")).unwrap_err().contains("is a file"));
        assert!(check_output_dir(&dir.path().join("new/sub")).is_ok());
        assert!(AtomicFile::create(dir.path()).is_err());
    }
}
