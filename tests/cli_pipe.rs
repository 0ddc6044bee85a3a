//! `epa … | head`: a reader that closes the pipe early must not make the CLI panic; and the
//! experiment's one switch of the identification, `--free-arx`, reaches the model it writes.

use std::io::Read;
use std::process::{Command, Stdio};

#[test]
fn a_closed_stdout_ends_the_cli_without_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_epa"))
        .args(["experiment", "--out", dir.path().to_str().unwrap()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take()); // the reader goes away before the first table is printed
    let mut err = String::new();
    child.stderr.take().unwrap().read_to_string(&mut err).unwrap();
    let status = child.wait().unwrap();
    assert!(!err.contains("panicked"), "stderr: {err}");
    #[cfg(unix)]
    {
        use std::os::unix::process::ExitStatusExt;
        assert_eq!(status.signal(), Some(libc::SIGPIPE), "ended by SIGPIPE, as `cat` would: {status:?}");
    }
}

#[test]
fn experiment_writes_an_integrator_unless_told_free_arx() {
    let dir = tempfile::tempdir().unwrap();
    let a_at_1 = |extra: &[&str]| {
        let out = dir.path().join(extra.join("_"));
        let mut args = vec!["experiment", "--out", out.to_str().unwrap()];
        args.extend_from_slice(extra);
        let o = Command::new(env!("CARGO_BIN_EXE_epa")).args(&args).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let m = epa::model::ModelFile::load(&out.join("model.json")).unwrap();
        let said = m.source.unwrap_or_default().contains("A(1) = 0 (an integrator)");
        (1.0 + m.arx.a.iter().sum::<f64>(), said)
    };
    let (free, fixed) = (a_at_1(&["--free-arx"]), a_at_1(&[]));
    assert!(free.0.abs() > 1e-6 && fixed.0.abs() < 1e-12, "A(1): --free-arx {free:?}, default {fixed:?}");
    assert!(!free.1 && fixed.1, "model.json's source says whether A(1) was held at 0");
}
