//! The exported C API against the official FMI 2.0 headers (shipped in the fmi-rs crate sources):
//! a cbindgen header of src/fmi/ffi/ is compiled with gcc together with fmi2Functions.h, so any
//! signature mismatch is a "conflicting types" error; every common and Co-Simulation function of the
//! official header must be there; and a small C host, linked against the built libepa.so, runs the
//! plant FMU with a real variadic logger and checks that misuse is reported through it.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;

fn manifest_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn metadata() -> serde_json::Value {
    let out = Command::new(env!("CARGO"))
        .args(["metadata", "--format-version", "1"])
        .current_dir(manifest_dir())
        .output()
        .expect("cargo metadata runs");
    assert!(out.status.success(), "cargo metadata: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

/// src/c/include of the fmi-rs package this crate depends on (found with `cargo metadata`).
fn official_include_dir() -> PathBuf {
    let meta = metadata();
    let pkg =
        meta["packages"].as_array().unwrap().iter().find(|p| p["name"] == "fmi-rs").expect("fmi-rs is a dependency");
    let dir = Path::new(pkg["manifest_path"].as_str().unwrap()).parent().unwrap().join("src/c/include");
    assert!(dir.join("fmi2Functions.h").is_file(), "{} has no fmi2Functions.h", dir.display());
    dir
}

fn generate_header(out: &Path) {
    let mut config = cbindgen::Config { language: cbindgen::Language::C, usize_is_size_t: true, ..Default::default() };
    // The int-typed wrappers are the header's enums (received as ints so no value is UB in Rust).
    config.export.exclude = vec!["FmuTypeArg".into(), "StatusKindArg".into()];
    config.export.rename = HashMap::from([
        ("FmuTypeArg".to_string(), "fmi2Type".to_string()),
        ("StatusKindArg".to_string(), "fmi2StatusKind".to_string()),
    ]);
    config.include_guard = Some("EPA_FMI2_EXPORTS_H".into());
    let mut builder = cbindgen::Builder::new().with_config(config);
    let dir = manifest_dir().join("src/fmi/ffi");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().path()).collect();
    files.sort();
    assert!(files.len() > 1, "{}: the exported functions' files", dir.display());
    for f in files.iter().filter(|f| f.extension().is_some_and(|e| e == "rs")) {
        builder = builder.with_src(f);
    }
    builder.generate().expect("cbindgen generates the header").write_to_file(out);
}

fn gcc(args: &[&str]) -> std::process::Output {
    Command::new("gcc").env("LC_ALL", "C").args(args).output().expect("gcc runs")
}

fn tmp() -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("fmi_header");
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The functions the official header declares in its common and Co-Simulation sections.
fn official_cs_functions(include: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(include.join("fmi2Functions.h")).unwrap();
    let mut section = "";
    let mut names = Vec::new();
    for line in text.lines() {
        if line.starts_with("Common Functions")
            || line.contains("Functions for FMI2 for Model Exchange")
            || line.contains("Functions for FMI2 for Co-Simulation")
        {
            section = line;
        }
        let l = line.trim();
        if let Some(rest) = l.strip_prefix("FMI2_Export") {
            if !section.contains("Model Exchange") {
                let name = rest.split_whitespace().nth(1).unwrap().trim_end_matches(';');
                names.push(name.to_string());
            }
        }
    }
    names
}

#[test]
fn header_compiles_with_the_official_fmi2_functions_h() {
    let include = official_include_dir();
    let dir = tmp();
    let header = dir.join("epa_fmi2.h");
    generate_header(&header);
    let text = std::fs::read_to_string(&header).unwrap();

    // Every common and Co-Simulation function is exported; no Model Exchange function is.
    let official = official_cs_functions(&include);
    assert_eq!(official.len(), 34, "25 common + 9 Co-Simulation functions in the official header");
    for f in &official {
        let declared = [" ", "*"].iter().any(|before| text.contains(&format!("{before}{f}(")));
        assert!(declared, "the generated header lacks {f}");
    }
    for me in ["fmi2EnterEventMode", "fmi2SetTime", "fmi2GetDerivatives"] {
        assert!(!text.contains(me), "{me} is Model Exchange only");
    }

    let check = dir.join("check.c");
    std::fs::write(&check, "#include \"fmi2Functions.h\"\n#include \"epa_fmi2.h\"\nint main(void) { return 0; }\n")
        .unwrap();
    let inc = format!("-I{}", include.display());
    let inc2 = format!("-I{}", dir.display());
    let out = gcc(&["-std=c99", "-Wall", "-Wextra", "-Werror", "-fsyntax-only", &inc, &inc2, check.to_str().unwrap()]);
    assert!(out.status.success(), "gcc: {}\n--- header ---\n{text}", String::from_utf8_lossy(&out.stderr));

    // The check has teeth: the same header with one parameter type changed must fail.
    let broken = text.replacen("fmi2Real communicationStepSize", "float communicationStepSize", 1);
    assert_ne!(broken, text, "the doStep declaration was not found");
    std::fs::write(dir.join("epa_fmi2.h"), broken).unwrap();
    let out = gcc(&["-std=c99", "-fsyntax-only", &inc, &inc2, check.to_str().unwrap()]);
    assert!(!out.status.success(), "a mismatching signature compiled");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("conflicting types") && err.contains("fmi2DoStep"), "{err}");
}

const HOST_C: &str = r#"
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"

static int errors = 0;
static char last[1024];

/* A logger as hosts write them: the message is a printf format. */
static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category, fmi2String message, ...) {
    va_list ap;
    (void)env;
    va_start(ap, message);
    vsnprintf(last, sizeof last, message, ap);
    va_end(ap);
    if (status == fmi2Error) errors++;
    printf("LOG %s %d %s %s\n", name, (int)status, category, last);
}

int main(int argc, char **argv) {
    fmi2CallbackFunctions cb = { logger, calloc, free, NULL, NULL };
    fmi2Component c;
    fmi2ValueReference vu = 0, vy = 1;
    fmi2Real u = 3.0, y = 0.0;
    int k;
    if (argc < 2) return 2;
    if (fmi2Instantiate("bad", fmi2CoSimulation, "{nope}", NULL, &cb, fmi2False, fmi2False) != NULL) return 3;
    c = fmi2Instantiate("plant", fmi2CoSimulation, argv[1], NULL, &cb, fmi2False, fmi2False);
    if (!c) return 4;
    if (fmi2DoStep(c, 0.0, 0.01, fmi2True) != fmi2Error) return 5;
    if (fmi2Reset(c) != fmi2OK) return 6;
    if (fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) != fmi2OK) return 7;
    if (fmi2EnterInitializationMode(c) != fmi2OK || fmi2ExitInitializationMode(c) != fmi2OK) return 8;
    for (k = 0; k < 10; k++) {
        if (fmi2SetReal(c, &vu, 1, &u) != fmi2OK) return 9;
        if (fmi2DoStep(c, k * 0.01, 0.01, fmi2True) != fmi2OK) return 10;
    }
    if (fmi2GetReal(c, &vy, 1, &y) != fmi2OK) return 11;
    printf("Y %.17g\n", y);
    if (fmi2DoStep(c, 0.1, 0.015, fmi2True) != fmi2Error) return 12;
    fmi2FreeInstance(c);
    fmi2FreeInstance(NULL);
    printf("ERRORS %d\n", errors);
    return 0;
}
"#;

#[test]
fn a_c_host_runs_the_plant_and_receives_the_reasons() {
    // Build the cdylib (cargo test builds the rlib only); the lock is free while tests run.
    let status =
        Command::new(env!("CARGO")).args(["build", "--lib"]).current_dir(manifest_dir()).status().expect("cargo build");
    assert!(status.success());
    let lib_dir = PathBuf::from(metadata()["target_directory"].as_str().unwrap()).join("debug");
    assert!(lib_dir.join("libepa.so").is_file(), "{} has no libepa.so", lib_dir.display());

    let dir = tmp();
    let src = dir.join("host.c");
    std::fs::write(&src, HOST_C).unwrap();
    let exe = dir.join("host");
    let inc = format!("-I{}", official_include_dir().display());
    let l = format!("-L{}", lib_dir.display());
    let rpath = format!("-Wl,-rpath,{}", lib_dir.display());
    let out = gcc(&[
        "-std=c99",
        "-Wall",
        "-Werror",
        &inc,
        src.to_str().unwrap(),
        "-o",
        exe.to_str().unwrap(),
        &l,
        &rpath,
        "-lepa",
    ]);
    assert!(out.status.success(), "gcc: {}", String::from_utf8_lossy(&out.stderr));

    let guid = epa::fmus::MODELS.iter().find(|m| m.info().identifier == "EpaPlant").unwrap().guid();
    // cargo test puts target/<profile>/ on LD_LIBRARY_PATH, which outranks the host's RUNPATH: a
    // stale release libepa.so there would answer with another model's GUID.
    let run = Command::new(&exe).arg(&guid).env_remove("LD_LIBRARY_PATH").output().unwrap();
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(run.status.success(), "host exited with {:?}\n{stdout}", run.status.code());
    assert!(
        stdout.contains("LOG bad 3 logStatusError fmi2Instantiate: GUID {nope} matches none of the models"),
        "{stdout}"
    );
    assert!(stdout.contains("LOG plant 3 logStatusError fmi2DoStep: illegal call sequence"), "{stdout}");
    assert!(stdout.contains("not a whole multiple of the sample period"), "{stdout}");
    assert!(stdout.contains("ERRORS 3"), "{stdout}");

    // y after 10 samples of u = 3 V, by the difference equation written out here.
    let (model, _) = epa::fmus::defaults::default_model();
    let (a, b, dz) = (&model.arx.a, &model.arx.b, &model.deadzone);
    let ud = if 3.0 > dz.b_r { dz.m_r * (3.0 - dz.b_r) } else { 0.0 };
    let mut y = [0.0f64; 11];
    for t in 1..=10usize {
        let mut v = 0.0;
        for (i, ai) in a.iter().enumerate() {
            if t > i {
                v -= ai * y[t - 1 - i];
            }
        }
        for (j, bj) in b.iter().enumerate() {
            if t >= model.arx.nk + j {
                v += bj * ud;
            }
        }
        y[t] = v;
    }
    let line = stdout.lines().find(|l| l.starts_with("Y ")).unwrap();
    let got: f64 = line[2..].trim().parse().unwrap();
    approx::assert_relative_eq!(got, y[10] + epa::fmus::defaults::default_y0(), epsilon = 1e-15);
}
