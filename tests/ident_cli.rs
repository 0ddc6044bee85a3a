//! `epa identify` and `epa simulate` through the binary: exit codes, messages, files.

mod ident_support;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use approx::assert_relative_eq;
use epa::ident::{record_closed_loop, PositionHold};
use epa::model::{HammersteinSim, ModelFile};
use epa::recording::Recording;
use ident_support::*;

fn epa(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_epa")).args(args).output().expect("run epa")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn good_csv(dir: &Path) -> (PathBuf, String) {
    let p = dir.join("good.csv");
    equation_noise_recording(40.0, 2e-5, 3).write_csv(&p).unwrap();
    let text = std::fs::read_to_string(&p).unwrap();
    (p, text)
}

/// Runs `epa identify` on `csv` and checks it is refused as bad input naming the file and `needle`.
fn refused(csv: &Path, needle: &str) {
    let out = csv.with_extension("json");
    let o = epa(&["identify", "--recording", csv.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{}: {e}", csv.display());
    assert!(e.contains(csv.to_str().unwrap()), "message must name the file: {e}");
    assert!(e.contains(needle), "message must say `{needle}`: {e}");
    assert!(!e.contains("panicked"), "{e}");
    assert!(!out.exists(), "no model written for a refused recording");
}

/// `epa identify --recording csv --out out EXTRA…`.
fn identify_with(csv: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["identify", "--recording", csv.to_str().unwrap(), "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    epa(&args)
}

/// A setting refused as the flag's fault (exit 2, `needle`, no blame on the recording, no output).
fn assert_setting_refused(o: &Output, csv: &Path, out: &Path, needle: &str) {
    assert_eq!(o.status.code(), Some(2), "{needle}: {}", stderr(o));
    assert!(stderr(o).contains(needle), "{}", stderr(o));
    assert!(!stderr(o).contains(csv.to_str().unwrap()), "a setting is not the recording's fault: {}", stderr(o));
    assert!(!out.exists());
}

#[test]
fn bad_recordings_exit_2_with_a_clear_message() {
    let dir = tempfile::tempdir().unwrap();
    let (_, text) = good_csv(dir.path());
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], "time,r,u,y");

    let missing: String = lines.iter().map(|l| l.rsplit_once(',').unwrap().0.to_string() + "\n").collect();
    refused(&write(dir.path(), "missing.csv", &missing), "missing column(s) y");

    let mut nan: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
    let f: Vec<&str> = lines[10].split(',').collect();
    nan[10] = format!("{},{},NaN,{}", f[0], f[1], f[3]);
    refused(&write(dir.path(), "nan.csv", &(nan.join("\n") + "\n")), "line 11, column `u`");

    let mut back: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
    let f: Vec<&str> = lines[20].split(',').collect();
    back[20] = format!("0.1,{},{},{}", f[1], f[2], f[3]);
    refused(&write(dir.path(), "back.csv", &(back.join("\n") + "\n")), "time is not increasing");

    refused(&write(dir.path(), "short.csv", &(lines[..31].join("\n") + "\n")), "too short");
    // Long enough for the reader, too short for identification.
    refused(&write(dir.path(), "short2.csv", &(lines[..120].join("\n") + "\n")), "too short");

    let constant: String = std::iter::once("time,r,u,y\n".to_string())
        .chain(lines[1..].iter().map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            format!("{},{},0.4,{}\n", f[0], f[1], f[3])
        }))
        .collect();
    refused(&write(dir.path(), "constant.csv", &constant), "no excitation");

    let still: String = std::iter::once("time,r,u,y\n".to_string())
        .chain(lines[1..].iter().map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            format!("{},{},{},0.25\n", f[0], f[1], f[2])
        }))
        .collect();
    refused(&write(dir.path(), "still.csv", &still), "no motion");

    let o = epa(&["identify", "--recording", "/nonexistent/r.csv", "--out", "/tmp/x.json"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("/nonexistent/r.csv"));
    // Bad settings are input errors too.
    let (good, _) = good_csv(dir.path());
    let o = epa(&["identify", "--recording", good.to_str().unwrap(), "--out", "/tmp/x.json", "--na", "0"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
}

#[test]
fn identify_writes_a_model_that_simulate_reproduces() {
    let dir = tempfile::tempdir().unwrap();
    let (csv, _) = good_csv(dir.path());
    let model = dir.path().join("model.json");
    // The truth's A(1) = 5e-4 is not an integrator: fit A freely.
    let orders = ["--seed", "4", "--na", "2", "--nb", "2", "--free-arx"];
    let o = identify_with(&csv, &model, &orders);
    let text = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    for needle in ["b_l =", "b_r =", "a = [", "one-step", "50-step", "free run", "held-out tail"] {
        assert!(text.contains(needle), "output lacks `{needle}`:\n{text}");
    }
    let mf = ModelFile::load(&model).unwrap();
    let fit = mf.fit.clone().unwrap();
    assert!(fit.on_validation_data && fit.k_step_fit_pct > 95.0);
    let t = truth();
    assert!((mf.deadzone.b_l - t.deadzone.b_l).abs() < 0.05 && (mf.deadzone.b_r - t.deadzone.b_r).abs() < 0.05);

    // The 50-step prediction written by `epa simulate` has the fit figure identify reported.
    let sim = dir.path().join("s.csv");
    let o = epa(&[
        "simulate",
        "--model",
        model.to_str().unwrap(),
        "--recording",
        csv.to_str().unwrap(),
        "--out",
        sim.to_str().unwrap(),
        "--horizon",
        "50",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let (time, yhat) = read_time_y(&sim);
    let rec = Recording::read_csv(&csv).unwrap();
    assert_eq!(time, rec.time);
    let n_fit = (0.7 * rec.len() as f64).round() as usize;
    let tail = &rec.y[n_fit..];
    let mean = tail.iter().sum::<f64>() / tail.len() as f64;
    let num: f64 = tail.iter().zip(&yhat[n_fit..]).map(|(a, b)| (a - b).powi(2)).sum();
    let den: f64 = tail.iter().map(|a| (a - mean).powi(2)).sum();
    assert_relative_eq!(100.0 * (1.0 - (num / den).sqrt()), fit.k_step_fit_pct, epsilon = 1e-6);

    // Same seed, same model.
    let again = dir.path().join("again.json");
    let o = identify_with(&csv, &again, &[&orders[..], &["--json"]].concat());
    assert_eq!(o.status.code(), Some(0));
    assert_eq!(std::fs::read_to_string(&again).unwrap(), std::fs::read_to_string(&model).unwrap());
    assert!(ModelFile::from_json(&String::from_utf8_lossy(&o.stdout)).is_ok(), "--json prints the model");
}

/// By default the written model has A(1) = 0 and the text says there is no operating point;
/// `--free-arx` reaches the identification: a free fit of this truth (A(1) = 5e-4) does not.
#[test]
fn identify_writes_an_integrator_unless_told_free_arx() {
    let dir = tempfile::tempdir().unwrap();
    let (csv, _) = good_csv(dir.path());
    let a_at_1 = |extra: &[&str]| {
        let model = dir.path().join("m.json");
        let o = identify_with(&csv, &model, extra);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        let text = String::from_utf8_lossy(&o.stdout).into_owned();
        (1.0 + ModelFile::load(&model).unwrap().arx.a.iter().sum::<f64>(), text)
    };
    let (free, text) = a_at_1(&["--na", "2", "--nb", "2", "--free-arx"]);
    assert!(free.abs() > 1e-4 && text.contains("about the operating point y0"), "A(1) = {free:e}\n{text}");
    let (fixed, text) = a_at_1(&["--na", "2", "--nb", "2"]);
    assert!(fixed.abs() < 1e-12 && text.contains("an integrator (without --free-arx)"), "A(1) = {fixed:e}\n{text}");
}

fn read_time_y(p: &Path) -> (Vec<f64>, Vec<f64>) {
    let mut rdr = csv::Reader::from_path(p).unwrap();
    assert_eq!(rdr.headers().unwrap().iter().collect::<Vec<_>>(), vec!["time", "y"]);
    let (mut t, mut y) = (vec![], vec![]);
    for r in rdr.records() {
        let r = r.unwrap();
        t.push(r[0].parse().unwrap());
        y.push(r[1].parse().unwrap());
    }
    (t, y)
}

#[test]
fn simulate_predicts_a_noise_free_recording_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let mut plant = HammersteinSim::new(truth(), TS, Y0);
    let rec = record_closed_loop(&mut plant, &excitation(30.0, 5), &PositionHold::default());
    let csv = dir.path().join("clean.csv");
    rec.write_csv(&csv).unwrap();
    let model = dir.path().join("truth.json");
    ModelFile::new(&truth(), TS).save(&model).unwrap();
    let rec = Recording::read_csv(&csv).unwrap(); // what the binary sees
    for horizon in [Some("1"), Some("50"), Some("400"), None] {
        let out = dir.path().join("s.csv");
        let mut args = vec![
            "simulate",
            "--model",
            model.to_str().unwrap(),
            "--recording",
            csv.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ];
        if let Some(k) = horizon {
            args.extend(["--horizon", k]);
        }
        let o = epa(&args);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        let (t, y) = read_time_y(&out);
        assert_eq!(t, rec.time);
        for (a, b) in y.iter().zip(&rec.y) {
            assert_relative_eq!(*a, *b, epsilon = 1e-12);
        }
    }
}

#[test]
fn simulate_refuses_what_it_cannot_do() {
    let dir = tempfile::tempdir().unwrap();
    let (csv, _) = good_csv(dir.path());
    let out = dir.path().join("s.csv");
    let run = |model: &Path, extra: &[&str]| {
        let mut a = vec![
            "simulate",
            "--model",
            model.to_str().unwrap(),
            "--recording",
            csv.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ];
        a.extend(extra);
        epa(&a)
    };
    // A model whose diagnosis effect is malformed (the augmented simulator reads typed effects).
    let mut mf = ModelFile::new(&truth(), TS);
    mf.effects.push(serde_json::json!({"effect": "coulomb_friction", "parameters": {"f_c": 12.0}}));
    let fx = dir.path().join("effects.json");
    std::fs::write(&fx, mf.to_json()).unwrap();
    let o = run(&fx, &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("effects[0]") && stderr(&o).contains("effects.json"), "{}", stderr(&o));
    // A model for another sample period.
    let slow = dir.path().join("slow.json");
    ModelFile::new(&truth(), 0.02).save(&slow).unwrap();
    let o = run(&slow, &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("Ts = 0.02"), "{}", stderr(&o));
    // Missing or broken model file, zero horizon.
    assert_eq!(run(&dir.path().join("none.json"), &[]).status.code(), Some(2));
    let broken = write(dir.path(), "broken.json", "{\"format\":\"epa-model\",\"version\":1}");
    assert_eq!(run(&broken, &[]).status.code(), Some(2));
    let good = dir.path().join("good.json");
    ModelFile::new(&truth(), TS).save(&good).unwrap();
    assert_eq!(run(&good, &["--horizon", "0"]).status.code(), Some(2));
    // A model that diverges on this recording (A has roots 1 and 3): an error naming the first
    // sample that is not a number, no file full of `inf`.
    let mut wild = ModelFile::new(&truth(), TS);
    wild.arx = epa::model::Arx::new(vec![-4.0, 3.0], wild.arx.b.clone(), wild.arx.nk).unwrap();
    let wild_path = dir.path().join("wild.json");
    wild.save(&wild_path).unwrap();
    let o = run(&wild_path, &[]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("wild.json") && stderr(&o).contains("not finite from sample"), "{}", stderr(&o));
    assert!(!out.exists());
}

#[test]
fn pso_coefficients_are_settable_and_checked() {
    let dir = tempfile::tempdir().unwrap();
    let (csv, _) = good_csv(dir.path());
    let run = |name: &str, extra: &[&str]| {
        let out = dir.path().join(name);
        (identify_with(&csv, &out, extra), out)
    };
    let (o, default) = run("default.json", &[]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    // A less damped swarm (another textbook setting) still finds the truth, by another path.
    let (o, other) = run("other.json", &["--inertia", "0.6", "--c1", "1.7", "--c2", "1.7"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let (mf, t) = (ModelFile::load(&other).unwrap(), truth());
    assert!((mf.deadzone.b_l - t.deadzone.b_l).abs() < 0.05 && (mf.deadzone.b_r - t.deadzone.b_r).abs() < 0.05);
    assert_ne!(std::fs::read(&other).unwrap(), std::fs::read(&default).unwrap(), "the coefficients reach the swarm");
    for (flag, name) in [("--inertia", "inertia w"), ("--c1", "c1"), ("--c2", "c2")] {
        let (o, out) = run("bad.json", &[flag, "-1"]);
        assert_setting_refused(&o, &csv, &out, &format!("PSO {name} must be finite and ≥ 0"));
    }
}

/// `--lambda` reaches the final RLS pass (the model changes and the text notes the memory), and a
/// value outside (0, 1] is the flag's error (exit 2), not the recording's.
#[test]
fn identify_lambda_is_settable_and_checked() {
    let dir = tempfile::tempdir().unwrap();
    let (csv, _) = good_csv(dir.path());
    let run = |name: &str, extra: &[&str]| {
        let out = dir.path().join(name);
        (identify_with(&csv, &out, extra), out)
    };
    let (o, plain) = run("plain.json", &[]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let (o, forgetting) = run("forgetting.json", &["--lambda", "0.999"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("λ = 0.999"), "{}", String::from_utf8_lossy(&o.stdout));
    let (p, f) = (ModelFile::load(&plain).unwrap(), ModelFile::load(&forgetting).unwrap());
    assert_eq!(p.deadzone, f.deadzone, "the dead-zone search is unweighted");
    assert_ne!(p.arx.b, f.arx.b, "λ reaches the ARX");
    for bad in ["0", "1.01", "NaN"] {
        let (o, out) = run("bad.json", &["--lambda", bad]);
        assert_setting_refused(&o, &csv, &out, "forgetting factor λ must be in (0, 1]");
    }
}

/// An `epa daq` recording with rows the host did not measure (`status` `stale`: the last position
/// held): identify, simulate and diagnose refuse it, naming the first such line; with `--only-ok`
/// they use the longest stretch of `ok` rows, exactly as if that stretch were the file. A run that
/// ended on a fault (Ctrl-C) needs no flag: its end is left out.
#[test]
fn rows_the_daq_host_did_not_measure_are_refused_or_left_out_with_only_ok() {
    let dir = tempfile::tempdir().unwrap();
    let (_, text) = good_csv(dir.path());
    let rows: Vec<&str> = text.lines().collect();
    let n = rows.len() - 1;
    let (stale_from, stale_to) = (3 * n / 4, 3 * n / 4 + 10);
    let mut daq = format!("{},status\n", rows[0]);
    let mut head = format!("{}\n", rows[0]);
    let mut ended = daq.clone();
    for (k, row) in rows[1..].iter().enumerate() {
        let stale = (stale_from..stale_to).contains(&k);
        daq += &format!("{row},{}\n", if stale { "stale" } else { "ok" });
        if k < stale_from {
            head += &format!("{row}\n");
            ended += &format!("{row},ok\n");
        } else if k == stale_from {
            ended += &format!("{row},fault:interrupted\n");
        }
    }
    let daq_csv = write(dir.path(), "daq.csv", &daq);
    let head_csv = write(dir.path(), "head.csv", &head);
    let ended_csv = write(dir.path(), "ended.csv", &ended);
    let first_line = format!("line {}, column `status`", stale_from + 2);
    // The model up to its provenance, which names the recording.
    let without_source = |p: &Path| {
        let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap();
        v.as_object_mut().unwrap().remove("source");
        v
    };

    let model = dir.path().join("model.json");
    let o = identify_with(&daq_csv, &model, &["--seed", "2"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    for needle in [daq_csv.to_str().unwrap(), &first_line, "`stale`", "10 of", "--only-ok"] {
        assert!(stderr(&o).contains(needle), "`{needle}` missing: {}", stderr(&o));
    }
    assert!(!model.exists());

    let o = identify_with(&daq_csv, &model, &["--seed", "2", "--only-ok"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let used = format!("lines 2–{} ({stale_from} samples", stale_from + 1);
    assert!(stderr(&o).contains(&used), "`{used}` missing: {}", stderr(&o));
    let reference = dir.path().join("reference.json");
    assert_eq!(identify_with(&head_csv, &reference, &["--seed", "2"]).status.code(), Some(0));
    assert_eq!(without_source(&model), without_source(&reference));
    let source = ModelFile::load(&model).unwrap().source.unwrap();
    assert!(source.contains(&format!("lines 2–{}", stale_from + 1)), "{source}");

    let from_ended = dir.path().join("ended.json");
    let o = identify_with(&ended_csv, &from_ended, &["--seed", "2"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(stderr(&o).contains("left out the run's end: 1 row from line"), "{}", stderr(&o));
    assert_eq!(without_source(&from_ended), without_source(&reference));

    let simulate = |csv: &Path, out: &Path, extra: &[&str]| {
        let mut args = vec!["simulate", "--model", model.to_str().unwrap(), "--recording", csv.to_str().unwrap()];
        args.extend_from_slice(&["--out", out.to_str().unwrap(), "--horizon", "20"]);
        args.extend_from_slice(extra);
        epa(&args)
    };
    let (sim, sim_head) = (dir.path().join("sim.csv"), dir.path().join("sim_head.csv"));
    let o = simulate(&daq_csv, &sim, &[]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains(&first_line) && !sim.exists(), "{}", stderr(&o));
    assert_eq!(simulate(&daq_csv, &sim, &["--only-ok"]).status.code(), Some(0));
    assert_eq!(simulate(&head_csv, &sim_head, &[]).status.code(), Some(0));
    assert_eq!(std::fs::read_to_string(&sim).unwrap(), std::fs::read_to_string(&sim_head).unwrap());

    let diagnose = |out: &Path, extra: &[&str]| {
        let mut args = vec!["diagnose", "--model", model.to_str().unwrap(), "--recording", daq_csv.to_str().unwrap()];
        args.extend_from_slice(&["--out", out.to_str().unwrap(), "--candidates", "dead_time"]);
        args.extend_from_slice(extra);
        epa(&args)
    };
    let out = dir.path().join("diag");
    let o = diagnose(&out, &[]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains(&first_line), "{}", stderr(&o));
    assert!(!out.join("diagnosis.json").exists());
    let o = diagnose(&out, &["--only-ok"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let d: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("diagnosis.json")).unwrap()).unwrap();
    assert_eq!(d["recording_samples"], stale_from, "the diagnosis read the stretch only");
    let augmented = ModelFile::load(&out.join("augmented_model.json")).unwrap().source.unwrap();
    let read = format!("diagnosed on recording {} (lines 2–{}", daq_csv.display(), stale_from + 1);
    assert!(augmented.contains(&read) && augmented.contains("against the model"), "{augmented}");
}

/// A recording too short and too little excited to identify from (5 s of closed-loop steps) still
/// gives its model, but `epa identify` warns that it predicts its held-out tail worse than that
/// tail's mean; a proper identification run (20 s on the virtual rig) gives no warning.
#[test]
fn identify_warns_when_the_model_predicts_worse_than_the_mean() {
    let dir = tempfile::tempdir().unwrap();
    let p = |name: &str| dir.path().join(name).to_str().unwrap().to_string();
    let run = |args: &[&str]| {
        let o = epa(args);
        assert_eq!(o.status.code(), Some(0), "epa {args:?}: {}", stderr(&o));
        o
    };
    run(&["rig", "--kind", "ident", "--duration", "20", "--out", &p("id.csv")]);
    let good = run(&["identify", "--recording", &p("id.csv"), "--out", &p("model.json")]);
    assert!(!stderr(&good).contains("warning"), "{}", stderr(&good));
    run(&["rig", "--kind", "steps", "--model", &p("model.json"), "--duration", "5", "--out", &p("steps.csv")]);
    let poor = run(&["identify", "--recording", &p("steps.csv"), "--out", &p("poor.json")]);
    let fit = ModelFile::load(Path::new(&p("poor.json"))).unwrap().fit.unwrap().k_step_fit_pct;
    assert!(fit < 0.0, "the short step recording was expected to identify poorly, got {fit} %");
    for needle in ["warning: the model predicts the held-out tail worse than that tail's mean", "steps.csv (5.0 s)"] {
        assert!(stderr(&poor).contains(needle), "`{needle}` missing: {}", stderr(&poor));
    }
}
