//! controller.json round trip and errors, and `epa design` end to end.

use std::process::Command;

use epa::control::{ControlError, Controller, ControllerFile, ControllerSpec, Mode, PoleSpec};
use epa::model::{Arx, DeadZone, Hammerstein, ModelFile};

fn model() -> Hammerstein {
    Hammerstein::new(
        DeadZone::new(-1.0, 0.8, 0.95, 1.05).unwrap(),
        Arx::new(vec![-1.6, 0.6], vec![0.0007, 0.0002], 1).unwrap(),
    )
    .unwrap()
}

fn doc() -> ControllerFile {
    let spec =
        ControllerSpec { mode: Mode::Ngidz, poles: PoleSpec { zeta: 1.5, wn: 25.0 }, ..ControllerSpec::default() };
    ControllerFile::new(&Controller::new(&model(), &spec, 0.01).unwrap())
}

#[test]
fn round_trip_through_json_and_disk() {
    let d = doc();
    let text = d.to_json();
    assert!(text.contains("\"format\": \"epa-controller\"") && text.contains("\"version\": 1"));
    assert!(text.contains("\"NGIDZ\""));
    assert_eq!(ControllerFile::from_json(&text).unwrap(), d);
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("controller.json");
    d.save(&p).unwrap();
    let back = ControllerFile::load(&p).unwrap();
    assert_eq!(back, d);
    // The controller rebuilt from the file behaves like the original.
    let mut a = Controller::new(&model(), &d.spec, d.ts).unwrap();
    let mut b = back.controller().unwrap();
    for k in 0..100 {
        let y = 0.001 * k as f64;
        assert_eq!(a.step(0.1, y), b.step(0.1, y));
    }
}

#[test]
fn other_version_wrong_format_and_edits_are_named() {
    let text = doc().to_json();
    let e = ControllerFile::from_json(&text.replace("\"version\": 1", "\"version\": 2")).unwrap_err().to_string();
    assert!(e.contains("version 2") && e.contains("not supported"), "{e}");
    let e = ControllerFile::from_json(&text.replace("epa-controller", "epa-model")).unwrap_err().to_string();
    assert!(e.contains("not an EPA controller file") && e.contains("epa-model"), "{e}");
    let e = ControllerFile::from_json("{\"version\": 1}").unwrap_err().to_string();
    assert!(e.contains("no \"format\""), "{e}");
    let e = ControllerFile::from_json("{ not json").unwrap_err();
    assert!(matches!(e, ControlError::Parse(_)), "{e}");
    // A hand-edited H no longer matches the model and spec.
    let mut d = doc();
    d.design.h *= 1.01;
    let e = ControllerFile::from_json(&d.to_json()).unwrap_err().to_string();
    assert!(e.contains("H[0]") && e.contains("stale or was edited"), "{e}");
    // A bad spec in the file.
    let mut d = doc();
    d.spec.comp.lc = 1.5;
    let e = ControllerFile::from_json(&d.to_json()).unwrap_err().to_string();
    assert!(e.contains("lc"), "{e}");
    // A missing field.
    let e = ControllerFile::from_json(&text.replace("\"u_max\"", "\"umax\"")).unwrap_err().to_string();
    assert!(e.contains("u_max"), "{e}");
    // File errors name the file.
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.json");
    std::fs::write(&p, text.replace("\"version\": 1", "\"version\": 9")).unwrap();
    let e = ControllerFile::load(&p).unwrap_err().to_string();
    assert!(e.contains("bad.json") && e.contains("version 9"), "{e}");
    assert!(ControllerFile::load(&dir.path().join("missing.json")).unwrap_err().to_string().contains("missing.json"));
}

fn epa(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_epa")).args(args).output().unwrap()
}

#[test]
fn epa_design_end_to_end() {
    let dir = tempfile::tempdir().unwrap();
    let mpath = dir.path().join("model.json");
    let cpath = dir.path().join("controller.json");
    ModelFile::new(&model(), 0.01).save(&mpath).unwrap();
    let (m, c) = (mpath.to_str().unwrap(), cpath.to_str().unwrap());

    let out = epa(&["design", "--model", m, "--out", c]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&out.stderr));
    for word in ["F = [", "G = [", "H = ", "closed-loop poles", "FFIDZ"] {
        assert!(stdout.contains(word), "missing `{word}` in:\n{stdout}");
    }
    let d = ControllerFile::load(&cpath).unwrap();
    assert_eq!(d.spec, ControllerSpec::default());
    assert_eq!(d.model, model());
    assert_eq!(d.ts, 0.01);
    // The same design as the library gives (the loaded document carries the recomputed design).
    let lib = Controller::new(&model(), &ControllerSpec::default(), 0.01).unwrap();
    assert_eq!(&d.design, lib.design());

    // Options reach the spec.
    let out = epa(&[
        "design", "--model", m, "--out", c, "--zeta", "0.9", "--wn", "12", "--mode", "ngidz", "--lc", "0.5", "--e-se",
        "0.01", "--u-max", "4",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let s = ControllerFile::load(&cpath).unwrap().spec;
    assert_eq!(
        (s.poles.zeta, s.poles.wn, s.mode, s.comp.lc, s.comp.e_se, s.u_max),
        (0.9, 12.0, Mode::Ngidz, 0.5, 0.01, 4.0)
    );

    // A model augmented by `epa diagnose`: the same design (the effects are left out, and the
    // user is told), but an effect that does not parse is refused as `epa simulate` refuses it.
    let mut aug = ModelFile::new(&model(), 0.01);
    aug.effects = vec![serde_json::json!({"effect": "dead_time", "delay_s": 0.03})];
    let apath = dir.path().join("aug.json");
    aug.save(&apath).unwrap();
    let out = epa(&["design", "--model", apath.to_str().unwrap(), "--out", c]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stderr).contains("effects (dead_time) that the design leaves out"));
    assert_eq!(&ControllerFile::load(&cpath).unwrap().design, lib.design());
    aug.effects = vec![serde_json::json!({"effect": "warp_drive"})];
    aug.save(&apath).unwrap();
    let out = epa(&["design", "--model", apath.to_str().unwrap(), "--out", c]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("unknown variant `warp_drive`"));

    // A band below the PP stall error is warned about.
    let out = epa(&["design", "--model", m, "--out", c, "--e-se", "0.0001"]);
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stdout).contains("warning: e_se"));

    // Bad input: exit 2 with the reason.
    let out = epa(&["design", "--model", m, "--out", c, "--zeta", "-1"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("zeta"));
    let out = epa(&["design", "--model", dir.path().join("nope.json").to_str().unwrap(), "--out", c]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("nope.json"));
    std::fs::write(&mpath, "{\"format\":\"epa-model\",\"version\":5}").unwrap();
    let out = epa(&["design", "--model", m, "--out", c]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("version 5"));
    let out = epa(&["design", "--model", m, "--out", c, "--mode", "PID"]);
    assert_eq!(out.status.code(), Some(2));
    // A model with a pole-zero cancellation: not coprime, exit 2.
    let bad = Hammerstein::new(
        DeadZone::new(-1.0, 0.8, 1.0, 1.0).unwrap(),
        Arx::new(vec![-1.7, 0.7], vec![0.01, -0.007], 1).unwrap(),
    )
    .unwrap();
    ModelFile::new(&bad, 0.01).save(&mpath).unwrap();
    let out = epa(&["design", "--model", m, "--out", c]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("not coprime"));
    // An output in a directory that does not exist: a usage error, found before the design runs.
    ModelFile::new(&model(), 0.01).save(&mpath).unwrap();
    let out = epa(&["design", "--model", m, "--out", dir.path().join("no/such/dir/c.json").to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("does not exist"));
}
