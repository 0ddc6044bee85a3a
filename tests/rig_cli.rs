//! `epa rig --kind steps` through the binary: the random step reference a diagnosis needs, a
//! designed controller from `epa design`, and the mistakes they refuse (exit code 2).

use std::path::Path;
use std::process::Command;

use epa::control::ControllerFile;
use epa::recording::Recording;

fn epa(args: &[&str]) -> (i32, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_epa")).args(args).output().expect("run epa");
    (o.status.code().unwrap_or(-1), String::from_utf8_lossy(&o.stderr).into())
}

fn ok(args: &[&str]) {
    let (code, stderr) = epa(args);
    assert_eq!(code, 0, "epa {args:?}: {stderr}");
}

fn p(dir: &Path, name: &str) -> String {
    dir.join(name).display().to_string()
}

/// A model of the healthy default rig (a short identification run keeps the test quick).
fn model(d: &Path) -> String {
    ok(&["rig", "--kind", "ident", "--duration", "30", "--out", &p(d, "id.csv")]);
    ok(&["identify", "--recording", &p(d, "id.csv"), "--out", &p(d, "model.json")]);
    p(d, "model.json")
}

fn steps(d: &Path, name: &str, extra: &[&str]) -> Recording {
    let out = p(d, name);
    let mut args = vec!["rig", "--kind", "steps", "--duration", "20", "--out", &out];
    args.extend_from_slice(extra);
    ok(&args);
    Recording::read_csv(Path::new(&out)).unwrap()
}

#[test]
fn random_steps_move_every_two_seconds_by_30_to_120_mm_inside_the_stroke() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let m = model(d);
    let rec = steps(d, "a.csv", &["--model", &m, "--mode", "PP", "--steps", "random", "--seed", "4"]);
    let r = rec.r.as_ref().expect("a reference column");
    assert_eq!(r[0], 0.25, "starts at mid-stroke");
    let changes: Vec<(usize, f64)> = (1..r.len()).filter(|&k| r[k] != r[k - 1]).map(|k| (k, r[k] - r[k - 1])).collect();
    // 20 s at Ts = 0.01 s: a step at 2, 4, …, 18 s.
    assert_eq!(changes.iter().map(|c| c.0).collect::<Vec<_>>(), (1..10).map(|i| 200 * i).collect::<Vec<_>>());
    assert!(changes.iter().all(|c| (0.03..0.12).contains(&c.1.abs())), "{changes:?}");
    assert!(changes.iter().any(|c| c.1 > 0.0) && changes.iter().any(|c| c.1 < 0.0), "both directions");
    assert!(r.iter().all(|&x| (0.04..=0.46).contains(&x)), "levels inside the 0.5 m stroke with margin");
    // Reproducible per seed, another seed draws other steps.
    let again = steps(d, "b.csv", &["--model", &m, "--mode", "PP", "--steps", "random", "--seed", "4"]);
    assert_eq!(again.r, rec.r);
    assert_eq!(again.y, rec.y);
    let other = steps(d, "c.csv", &["--model", &m, "--mode", "PP", "--steps", "random", "--seed", "5"]);
    assert_ne!(other.r, rec.r);
}

#[test]
fn a_warm_up_runs_unrecorded_before_the_record() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let m = model(d);
    let args = ["--model", &m, "--mode", "PP", "--steps", "random", "--seed", "3"];
    let mut long = args.to_vec();
    long.extend_from_slice(&["--duration", "23"]);
    let mut warm = args.to_vec();
    warm.extend_from_slice(&["--warmup", "3"]);
    // `steps` records 20 s; the same run of 23 s from the start, without its first 3 s.
    let whole = {
        let out = p(d, "whole.csv");
        let mut a = vec!["rig", "--kind", "steps", "--out", &out];
        a.extend_from_slice(&long);
        ok(&a);
        Recording::read_csv(Path::new(&out)).unwrap()
    };
    let rec = steps(d, "warm.csv", &warm);
    assert_eq!(rec.len(), 2000);
    assert!((rec.time[0] - 3.0).abs() < 1e-9, "the record starts at the warm-up's end: {}", rec.time[0]);
    assert_eq!(rec.u, whole.u[300..]);
    assert_eq!(rec.y, whole.y[300..]);
    let (code, stderr) = epa(&["rig", "--kind", "ident", "--warmup", "3", "--out", &p(d, "i.csv")]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("--warmup is for --kind steps"), "{stderr}");
}

#[test]
fn a_designed_controller_runs_as_designed() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let m = model(d);
    // The default design in PP mode, once from `epa design` and once built from --model: the
    // same controller, so the same recording sample for sample.
    ok(&["design", "--model", &m, "--mode", "PP", "--out", &p(d, "pp.json")]);
    let from_file = steps(d, "f.csv", &["--controller", &p(d, "pp.json"), "--steps", "random"]);
    let from_model = steps(d, "m.csv", &["--model", &m, "--mode", "PP", "--steps", "random"]);
    assert_eq!(from_file.u, from_model.u);
    assert_eq!(from_file.y, from_model.y);
    // Another design is another loop, and each recording's commands are its own file's control
    // law: the file's controller, stepped by hand on the recorded r and y, gives the recorded u.
    ok(&["design", "--model", &m, "--mode", "PP", "--zeta", "1", "--wn", "20", "--out", &p(d, "fast.json")]);
    let fast = steps(d, "w.csv", &["--controller", &p(d, "fast.json"), "--steps", "random"]);
    assert_ne!(fast.u, from_file.u);
    for (file, rec) in [("pp.json", &from_file), ("fast.json", &fast)] {
        let mut ctrl = ControllerFile::load(Path::new(&p(d, file))).unwrap().controller().unwrap();
        let r = rec.r.as_ref().expect("a step test records r");
        assert_eq!(r.len(), rec.len());
        for (k, (&rk, (&yk, &uk))) in r.iter().zip(rec.y.iter().zip(&rec.u)).enumerate() {
            assert_eq!(ctrl.step(rk, yk), uk, "{file}: sample {k}");
        }
    }
}

#[test]
fn step_tests_refuse_what_they_cannot_run() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let m = model(d);
    let out = p(d, "x.csv");
    let refused = |args: &[&str], needle: &str| {
        let mut all = vec!["rig", "--kind", "steps", "--duration", "5", "--out", &out];
        all.extend_from_slice(args);
        let (code, stderr) = epa(&all);
        assert_eq!(code, 2, "{args:?}: {stderr}");
        assert!(stderr.contains(needle), "expected `{needle}` in: {stderr}");
    };
    refused(&[], "needs --model model.json or --controller controller.json");
    ok(&["design", "--model", &m, "--out", &p(d, "c.json")]);
    refused(&["--model", &m, "--controller", &p(d, "c.json")], "cannot be used with");
    refused(&["--controller", &p(d, "c.json"), "--mode", "PP"], "cannot be used with");
    ok(&["design", "--model", &m, "--u-max", "8", "--out", &p(d, "wide.json")]);
    refused(&["--controller", &p(d, "wide.json")], "command limit ±8 V exceeds the rig's ±5 V");
    // Model and controller are sampled at 0.01 s; a rig at 0.005 s would run them twice as fast.
    std::fs::write(d.join("fast.toml"), "ts = 0.005\n").unwrap();
    refused(
        &["--controller", &p(d, "c.json"), "--config", &p(d, "fast.toml")],
        "sampled at Ts = 0.01 s, the rig at 0.005 s",
    );
    refused(&["--model", &m, "--config", &p(d, "fast.toml")], "sampled at Ts = 0.01 s, the rig at 0.005 s");
    std::fs::write(d.join("bad.json"), "{\"format\": \"epa-model\"}").unwrap();
    refused(&["--controller", &p(d, "bad.json")], "bad.json");
    std::fs::write(d.join("short.toml"), "stroke_m = 0.3\n").unwrap();
    refused(&["--model", &m, "--config", &p(d, "short.toml"), "--steps", "random"], "needs a stroke of more than");
    refused(&["--model", &m, "--steps", "0.2@0,0.3@x"], "time `x`");
    let (code, stderr) = epa(&["rig", "--kind", "steps", "--model", &m, "--duration", "0.004", "--out", &out]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("shorter than one sample"), "{stderr}");
    assert!(!Path::new(&out).exists(), "nothing written on refusal");
    // A recording too short for the other verbs is written, with a note saying so.
    let (code, stderr) = epa(&["rig", "--duration", "0.3", "--out", &out]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stderr.contains("30 samples is fewer than the 50"), "{stderr}");
}
