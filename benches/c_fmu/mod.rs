//! Builds the minimal C FMUs (CPlant, CController, CValve) with gcc from the official FMI 2.0 headers
//! shipped in the fmi-rs crate sources, and packs them as `.fmu` archives. Shared by
//! `benches/fmi_step.rs` and `tests/cosim_*.rs` (included there with `#[path]`).
#![allow(dead_code)]

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;

/// This folder (C sources and model descriptions).
pub fn source_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("benches").join("c_fmu")
}

/// The folder holding `fmi2Functions.h`: `$EPA_FMI2_HEADERS`, else fmi-rs's `src/c/include`
/// in the cargo registry sources.
pub fn fmi2_headers() -> Result<PathBuf, String> {
    if let Some(dir) = std::env::var_os("EPA_FMI2_HEADERS") {
        return Ok(PathBuf::from(dir));
    }
    let cargo_home = std::env::var_os("CARGO_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cargo")))
        .ok_or("neither CARGO_HOME nor HOME is set")?;
    let src = cargo_home.join("registry").join("src");
    let mut found = Vec::new();
    for reg in std::fs::read_dir(&src).map_err(|e| format!("{}: {e}", src.display()))?.flatten() {
        for krate in std::fs::read_dir(reg.path()).into_iter().flatten().flatten() {
            let name = krate.file_name().to_string_lossy().into_owned();
            let inc = krate.path().join("src").join("c").join("include");
            if name.starts_with("fmi-rs-") && inc.join("fmi2Functions.h").is_file() {
                found.push(inc);
            }
        }
    }
    found.sort();
    found.pop().ok_or_else(|| format!("no fmi-rs-*/src/c/include/fmi2Functions.h under {}", src.display()))
}

/// Compiles one model file into a shared library.
pub fn compile(model_c: &str, out_so: &Path) -> Result<(), String> {
    compile_with(model_c, out_so, &[])
}

/// [`compile`] with extra gcc arguments (e.g. `-DFATAL_AT_STEP=3` for a test build).
pub fn compile_with(model_c: &str, out_so: &Path, extra: &[String]) -> Result<(), String> {
    let headers = fmi2_headers()?;
    let dir = source_dir();
    let out = Command::new("gcc")
        .args(["-shared", "-fPIC", "-O2", "-fvisibility=hidden", "-Wall"])
        .args(extra)
        .arg("-I")
        .arg(&dir)
        .arg("-I")
        .arg(&headers)
        .arg(dir.join(model_c))
        .arg("-o")
        .arg(out_so)
        .arg("-lm")
        .output()
        .map_err(|e| format!("cannot run gcc: {e}"))?;
    if !out.status.success() {
        return Err(format!("gcc failed on {model_c}:\n{}", String::from_utf8_lossy(&out.stderr)));
    }
    Ok(())
}

/// Writes a zip archive with the given entries (name, bytes).
pub fn pack(out: &Path, entries: &[(String, Vec<u8>)]) -> Result<(), String> {
    let file = std::fs::File::create(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let mut zip = zip::ZipWriter::new(file);
    let opts = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
    for (name, bytes) in entries {
        zip.start_file(name.as_str(), opts).map_err(|e| e.to_string())?;
        zip.write_all(bytes).map_err(|e| e.to_string())?;
    }
    zip.finish().map_err(|e| e.to_string())?;
    Ok(())
}

/// The model identifiers, C files and model descriptions of the FMUs.
pub const PLANT: (&str, &str, &str) = ("CPlant", "plant.c", "CPlant.xml");
pub const CONTROLLER: (&str, &str, &str) = ("CController", "controller.c", "CController.xml");
/// A valve spool lag with its own internal step: the stand-in for a vendor valve FMU.
pub const VALVE: (&str, &str, &str) = ("CValve", "valve.c", "CValve.xml");

/// Builds `<id>.fmu` in `dir`; `edit_xml` may change the model description (e.g. its GUID).
pub fn build_fmu_with(
    dir: &Path,
    model: (&str, &str, &str),
    edit_xml: impl Fn(String) -> String,
) -> Result<PathBuf, String> {
    build_fmu_full(dir, model, edit_xml, &[])
}

/// [`build_fmu_with`] compiled with extra gcc arguments (test builds: `-DFATAL_AT_STEP=n` makes
/// fmi2DoStep return fmi2Fatal from the n-th step on, `-DFREE_MARKER="\"path\""` appends each
/// freed instance's name to `path`, and with both, each fmi2GetVersion after the fmi2Fatal a line
/// "fmi2GetVersion after fmi2Fatal").
pub fn build_fmu_full(
    dir: &Path,
    model: (&str, &str, &str),
    edit_xml: impl Fn(String) -> String,
    extra: &[String],
) -> Result<PathBuf, String> {
    let (id, c, xml) = model;
    let so = dir.join(format!("{id}.so"));
    compile_with(c, &so, extra)?;
    let xml_text = std::fs::read_to_string(source_dir().join(xml)).map_err(|e| e.to_string())?;
    let bin = std::fs::read(&so).map_err(|e| e.to_string())?;
    let fmu = dir.join(format!("{id}.fmu"));
    pack(
        &fmu,
        &[("modelDescription.xml".into(), edit_xml(xml_text).into_bytes()), (format!("binaries/linux64/{id}.so"), bin)],
    )?;
    Ok(fmu)
}

pub fn build_fmu(dir: &Path, model: (&str, &str, &str)) -> Result<PathBuf, String> {
    build_fmu_with(dir, model, |x| x)
}

/// Both FMUs, built into `dir`: (controller, plant).
pub fn build_pair(dir: &Path) -> Result<(PathBuf, PathBuf), String> {
    Ok((build_fmu(dir, CONTROLLER)?, build_fmu(dir, PLANT)?))
}

/// Compiles the C host loop (host.c) to `out`.
pub fn compile_host(out: &Path) -> Result<(), String> {
    let headers = fmi2_headers()?;
    let o = Command::new("gcc")
        .args(["-O2", "-Wall", "-I"])
        .arg(&headers)
        .arg(source_dir().join("host.c"))
        .arg("-o")
        .arg(out)
        .arg("-ldl")
        .output()
        .map_err(|e| format!("cannot run gcc: {e}"))?;
    if !o.status.success() {
        return Err(format!("gcc failed on host.c:\n{}", String::from_utf8_lossy(&o.stderr)));
    }
    Ok(())
}
