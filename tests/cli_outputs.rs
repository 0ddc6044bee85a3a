//! What every verb does with its output and with options out of range: an output path that
//! cannot be written is a usage error found before any work (exit 2), and sizes no run could
//! use are refused by name instead of panicking or exhausting memory.

use std::path::Path;
use std::process::{Command, Output};

fn epa(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_epa")).args(args).output().expect("run epa")
}

fn refused(args: &[&str], needle: &str) {
    let o = epa(args);
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
    assert!(e.contains(needle), "{args:?} must say `{needle}`: {e}");
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn outputs_that_cannot_be_written_are_usage_errors() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let rec = d.join("id.csv");
    let model = d.join("model.json");
    let file = d.join("a-file");
    std::fs::write(&file, "x").unwrap();
    assert_eq!(epa(&["rig", "--kind", "ident", "--duration", "10", "--out", s(&rec)]).status.code(), Some(0));
    assert_eq!(epa(&["identify", "--recording", s(&rec), "--out", s(&model)]).status.code(), Some(0));
    let inside_file = file.join("x");
    for out in [s(d), s(&inside_file)] {
        refused(&["rig", "--duration", "1", "--out", out], "--out");
        refused(&["identify", "--recording", s(&rec), "--out", out], "--out");
        refused(&["design", "--model", s(&model), "--out", out], "--out");
        refused(&["simulate", "--model", s(&model), "--recording", s(&rec), "--out", out], "--out");
    }
    refused(&["diagnose", "--model", s(&model), "--recording", s(&rec), "--out", s(&file)], "is a file");
    refused(&["experiment", "--out", s(&inside_file)], "is a file");
    refused(&["experiment", "--out", &format!("{}/", s(&file))], "is a file");
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "x", "the file in the way is untouched");
    // A directory nothing can be made in, even by root: /proc.
    #[cfg(target_os = "linux")]
    {
        refused(&["experiment", "--out", "/proc/epa-no-such-dir/x"], "cannot be created in /proc");
        refused(
            &["diagnose", "--model", s(&model), "--recording", s(&rec), "--out", "/proc"],
            "no file can be created",
        );
    }

    // simulate never writes over its own input, and a horizon of the whole record predicts nothing.
    let before = std::fs::read(&rec).unwrap();
    refused(&["simulate", "--model", s(&model), "--recording", s(&rec), "--out", s(&rec)], "the recording itself");
    assert_eq!(std::fs::read(&rec).unwrap(), before);
    let pred = d.join("p.csv");
    for k in ["1000", "18446744073709551615"] {
        let args = ["simulate", "--model", s(&model), "--recording", s(&rec), "--horizon", k, "--out", s(&pred)];
        refused(&args, "not shorter than the recording");
    }
    assert!(!pred.exists());
}

#[test]
fn sizes_no_run_could_use_are_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let rec = d.join("id.csv");
    assert_eq!(epa(&["rig", "--kind", "ident", "--duration", "10", "--out", s(&rec)]).status.code(), Some(0));
    let out = d.join("x.json");
    let identify = |extra: &[&str], needle: &str| {
        let mut args = vec!["identify", "--recording", s(&rec), "--out", s(&out)];
        args.extend_from_slice(extra);
        refused(&args, needle);
    };
    identify(&["--nk", "1500"], "nk ≤ 500");
    identify(&["--na", "17"], "na ≤ 16");
    identify(&["--horizon", "18446744073709551615"], "not shorter than the recording");
    identify(&["--cost-horizon", "10000000000"], "not shorter than the recording");
    identify(&["--particles", "100000000000"], "PSO size");

    // A hand-edited model with an absurd delay or order is refused on loading.
    assert_eq!(epa(&["identify", "--recording", s(&rec), "--out", s(&out)]).status.code(), Some(0));
    let text = std::fs::read_to_string(&out).unwrap();
    let mut m: serde_json::Value = serde_json::from_str(&text).unwrap();
    m["arx"]["nk"] = 100_000.into();
    let nk = d.join("nk.json");
    std::fs::write(&nk, m.to_string()).unwrap();
    refused(&["design", "--model", s(&nk), "--out", s(&d.join("c.json"))], "nk = 100000 exceeds 500");

    let r = d.join("r.csv");
    refused(&["rig", "--duration", "1e12", "--out", s(&r)], "exceeds the rig's limit");
    refused(&["rig", "--kind", "ident", "--model", s(&out), "--out", s(&r)], "for --kind steps");
    refused(&["rig", "--effect", "dead_time=0.03", "--effect", "dead_time=0.02", "--out", s(&r)], "given twice");
    let cfg = d.join("fine.toml");
    std::fs::write(&cfg, "dt_internal_s = 1e-300\n").unwrap();
    refused(&["rig", "--config", s(&cfg), "--out", s(&r)], "dt_internal_s` = 1e-300");
    assert!(!r.exists());
}

/// A negative number is a value, not an unknown flag: a lower end stop below zero (a recording in
/// other coordinates) is accepted, and an out-of-range negative is refused by its own check.
#[test]
fn negative_numbers_are_values() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let rec = d.join("id.csv");
    assert_eq!(epa(&["rig", "--kind", "ident", "--duration", "10", "--out", s(&rec)]).status.code(), Some(0));
    let o = epa(&["identify", "--recording", s(&rec), "--stroke-min", "-0.1", "--out", s(&d.join("m.json"))]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    refused(&["rig", "--duration", "-1", "--out", s(&d.join("r.csv"))], "--duration must be positive");
}
