//! A loaded FMU: the archive unpacked into a private temporary directory, its model
//! description, and its binary with the resolved FMI 2.0 entry points. [`Fmu::instantiate`]
//! creates [`Instance`]s (several per FMU are fine); the directory and the library live until
//! the `Fmu` and all its instances are dropped.

use std::fs::File;
use std::mem::ManuallyDrop;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

use libloading::Library;

use super::description::ModelInfo;
use super::error::CosimError;
use super::ffi::{load_library, Api};
use super::instance::{Instance, InstanceOptions};

/// FMI 2.0 platform folder of this build.
pub const PLATFORM: &str = "linux64";

/// A directory removed (recursively) on drop, and by the Ctrl-C handler if the drop never comes.
struct TempDir {
    path: PathBuf,
    _listed: crate::fsio::Temporary,
}

impl TempDir {
    fn new(stem: &str) -> std::io::Result<TempDir> {
        static COUNTER: AtomicU64 = AtomicU64::new(0);
        let base = std::env::temp_dir();
        let clean: String = stem.chars().filter(|c| c.is_ascii_alphanumeric() || *c == '_').take(40).collect();
        loop {
            let n = COUNTER.fetch_add(1, Ordering::Relaxed);
            let nanos = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map(|d| d.subsec_nanos())
                .unwrap_or(0);
            let dir = base.join(format!("epa-fmu-{clean}-{}-{n}-{nanos:x}", std::process::id()));
            match std::fs::create_dir(&dir) {
                Ok(()) => {
                    let listed = crate::fsio::Temporary::register(&dir);
                    return Ok(TempDir { path: dir, _listed: listed });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
                Err(e) => return Err(e),
            }
        }
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.path);
    }
}

/// What the instances of one FMU share. Field order matters for drop: the library is closed
/// before its unpacked directory is removed.
pub(crate) struct FmuShared {
    pub info: ModelInfo,
    pub api: Api,
    pub resource_uri: String,
    pub source: PathBuf,
    /// `fmi2GetVersion()`, read once at load: after an fmi2Fatal no FMU function may be called.
    pub version: String,
    /// An instance returned fmi2Fatal: FMI 2.0 (2.1.3) then allows no further call to any instance
    /// of this FMU, fmi2FreeInstance included.
    pub fatal: std::sync::atomic::AtomicBool,
    /// Not unloaded after fmi2Fatal: unloading runs the library's destructors, FMU code too.
    library: ManuallyDrop<Library>,
    dir: TempDir,
}

impl Drop for FmuShared {
    fn drop(&mut self) {
        if !*self.fatal.get_mut() {
            // SAFETY: the last instance is gone (each holds an Arc of this); not used again.
            unsafe { ManuallyDrop::drop(&mut self.library) };
        }
    }
}

/// An FMI 2.0 Co-Simulation FMU loaded from its `.fmu` archive.
#[derive(Clone)]
pub struct Fmu {
    pub(crate) shared: Arc<FmuShared>,
}

impl std::fmt::Debug for Fmu {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Fmu")
            .field("model_identifier", &self.shared.info.model_identifier)
            .field("source", &self.shared.source)
            .finish()
    }
}

impl Fmu {
    /// Unpacks `path` into a new temporary directory, parses `modelDescription.xml`, loads
    /// `binaries/linux64/<modelIdentifier>.so` and resolves the FMI 2.0 CS functions.
    pub fn load(path: impl AsRef<Path>) -> Result<Fmu, CosimError> {
        let path = path.as_ref();
        let io = |e| CosimError::Io { path: path.to_owned(), cause: e };
        let file = File::open(path).map_err(io)?;
        if file.metadata().map_err(io)?.is_dir() {
            return Err(CosimError::Io {
                path: path.to_owned(),
                cause: std::io::Error::other("is a directory, expected a .fmu file"),
            });
        }
        let mut archive =
            zip::ZipArchive::new(file).map_err(|e| CosimError::NotZip { path: path.to_owned(), cause: e })?;
        if archive.index_for_name("modelDescription.xml").is_none() {
            return Err(CosimError::NoModelDescription { path: path.to_owned() });
        }
        let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("fmu");
        let dir = TempDir::new(stem).map_err(io)?;
        archive.extract(&dir.path).map_err(|e| CosimError::Unpack { path: path.to_owned(), cause: e })?;
        let md_path = dir.path.join("modelDescription.xml");
        let text = std::fs::read_to_string(&md_path).map_err(io)?;
        let origin = path.join("modelDescription.xml");
        let info = ModelInfo::from_xml(&text, &origin)?;

        let id = info.model_identifier.clone();
        let bin_dir = dir.path.join("binaries").join(PLATFORM);
        let bin = bin_dir.join(format!("{id}.so"));
        if !bin.is_file() {
            return Err(CosimError::MissingBinary {
                fmu: id,
                path: bin.strip_prefix(&dir.path).unwrap_or(&bin).to_owned(),
                found: list_binaries(&dir.path),
            });
        }
        let library = load_library(&id, &bin)?;
        let api = Api::resolve(&id, &library)?;
        let resource_uri = file_uri(&dir.path.join("resources"));
        // SAFETY: resolved entry point; FMI requires a static NUL-terminated string.
        let p = unsafe { (api.get_version)() };
        let version = if p.is_null() {
            String::new()
        } else {
            unsafe { std::ffi::CStr::from_ptr(p) }.to_string_lossy().into_owned()
        };
        Ok(Fmu {
            shared: Arc::new(FmuShared {
                info,
                api,
                resource_uri,
                source: path.to_owned(),
                version,
                fatal: false.into(),
                library: ManuallyDrop::new(library),
                dir,
            }),
        })
    }

    pub fn info(&self) -> &ModelInfo {
        &self.shared.info
    }

    /// The model identifier (also the default instance name).
    pub fn name(&self) -> &str {
        &self.shared.info.model_identifier
    }

    /// Where the archive was unpacked (removed when the FMU and its instances are dropped).
    pub fn unpacked_dir(&self) -> &Path {
        &self.shared.dir.path
    }

    /// The `file://` URI of the unpacked `resources` folder passed to `fmi2Instantiate`.
    pub fn resource_uri(&self) -> &str {
        &self.shared.resource_uri
    }

    /// The `.fmu` file this was loaded from.
    pub fn source(&self) -> &Path {
        &self.shared.source
    }

    /// `fmi2GetVersion()` of the binary (expected "2.0"), as read when it was loaded.
    pub fn fmi_version(&self) -> &str {
        &self.shared.version
    }

    /// Instantiates with default options (no debug logging).
    pub fn instantiate(&self, instance_name: &str) -> Result<Instance, CosimError> {
        Instance::new(self.shared.clone(), instance_name, &InstanceOptions::default())
    }

    pub fn instantiate_with(&self, instance_name: &str, options: &InstanceOptions) -> Result<Instance, CosimError> {
        Instance::new(self.shared.clone(), instance_name, options)
    }
}

fn list_binaries(root: &Path) -> String {
    let mut found = Vec::new();
    if let Ok(platforms) = std::fs::read_dir(root.join("binaries")) {
        for p in platforms.flatten() {
            if let Ok(files) = std::fs::read_dir(p.path()) {
                for f in files.flatten() {
                    found.push(format!(
                        "binaries/{}/{}",
                        p.file_name().to_string_lossy(),
                        f.file_name().to_string_lossy()
                    ));
                }
            }
        }
    }
    if found.is_empty() {
        "no binaries at all".to_owned()
    } else {
        found.sort();
        found.join(", ")
    }
}

/// RFC 3986 `file:` URI of an absolute path, with a trailing slash (a directory).
fn file_uri(path: &Path) -> String {
    let mut out = String::from("file://");
    for b in path.to_string_lossy().bytes() {
        match b {
            b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'-' | b'.' | b'_' | b'~' | b'/' => out.push(b as char),
            _ => out.push_str(&format!("%{b:02X}")),
        }
    }
    if !out.ends_with('/') {
        out.push('/');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn file_uri_escapes_and_ends_with_slash() {
        assert_eq!(file_uri(Path::new("/tmp/a b/resources")), "file:///tmp/a%20b/resources/");
        assert_eq!(file_uri(Path::new("/x/ü")), "file:///x/%C3%BC/");
    }

    #[test]
    fn temp_dir_is_removed_on_drop() {
        let d = TempDir::new("t").unwrap();
        let p = d.path.clone();
        std::fs::write(p.join("f"), b"x").unwrap();
        assert!(crate::fsio::temporaries().contains(&p), "listed for the Ctrl-C handler");
        drop(d);
        assert!(!p.exists());
        assert!(!crate::fsio::temporaries().contains(&p), "and no longer once removed");
    }
}
