//! `epa diagnose` through the binary: README's worked examples on the virtual rig (the user's whole
//! path: rig → identify → [design →] rig steps → diagnose → simulate), a synthetic recording checked against the
//! contract files, and bad input (exit code 2 with a message naming the problem).

mod diagnose_support;

use std::path::Path;
use std::process::Command;

use diagnose_support as s;
use epa::model::augmented::{self, Effect};
use epa::model::ModelFile;

fn epa() -> Command {
    Command::new(env!("CARGO_BIN_EXE_epa"))
}

fn write_case(dir: &Path, effects: Vec<Effect>, seconds: f64) -> (std::path::PathBuf, std::path::PathBuf) {
    let truth = s::truth(effects);
    let r = s::step_reference(3, seconds, 2.0);
    let rec = s::closed_loop(&truth, &r, 3);
    let m = dir.join("model.json");
    let c = dir.join("rec.csv");
    ModelFile::new(&s::truth_base(), s::TS).save(&m).unwrap();
    rec.write_csv(&c).unwrap();
    (m, c)
}

fn ok(args: &[&str]) {
    let o = epa().args(args).output().expect("run epa");
    assert!(o.status.success(), "epa {args:?}: {}", String::from_utf8_lossy(&o.stderr));
}

/// README.md, whose worked examples these tests run.
fn readme() -> String {
    std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md")).unwrap()
}

fn p(dir: &Path, name: &str) -> String {
    dir.join(name).display().to_string()
}

fn run(args: &[&str]) -> (i32, String, String) {
    let o = epa().args(args).output().expect("run epa");
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into(),
        String::from_utf8_lossy(&o.stderr).into(),
    )
}

#[test]
fn the_worked_example_names_the_dead_time_its_model_lacks_and_improves_the_fit() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // README's worked example exactly: identification and step test both on the default rig with
    // 30 ms of extra delay, which the model (nk = 1) cannot hold, so the loop designed from it
    // hunts; the step test under plain PP (the default design) over random steps. 30 ms fitted on
    // seed 2 today; 30–34 ms on seeds 1–6, a 0.89 direction asymmetry second on seeds 3 and 5
    // (README says why).
    ok(&["rig", "--kind", "ident", "--duration", "60", "--effect", "dead_time=0.03", "--out", &p(d, "id.csv")]);
    ok(&["identify", "--recording", &p(d, "id.csv"), "--out", &p(d, "model.json")]);
    ok(&[
        "rig",
        "--kind",
        "steps",
        "--model",
        &p(d, "model.json"),
        "--mode",
        "PP",
        "--steps",
        "random",
        "--duration",
        "40",
        "--seed",
        "2",
        "--effect",
        "dead_time=0.03",
        "--out",
        &p(d, "steps.csv"),
    ]);
    let (code, stdout, stderr) =
        run(&["diagnose", "--model", &p(d, "model.json"), "--recording", &p(d, "steps.csv"), "--out", &p(d, "diag")]);
    assert_eq!(code, 0, "{stderr}");
    // README shows this output: every line but the localisation (elided there) and the file list
    // (other paths here) must be what the tool prints today, in README's order.
    let readme = readme();
    let shown: Vec<&str> = stdout.lines().filter(|l| !l.starts_with("Where: ") && !l.starts_with("Wrote ")).collect();
    assert!(shown.len() >= 3, "{stdout}");
    assert!(
        readme.contains(&(shown.join("\n") + "\nWhere: …")),
        "README's worked example does not show the output:\n{}",
        shown.join("\n")
    );
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("diag/diagnosis.json")).unwrap()).unwrap();
    let top = &j["findings"][0];
    assert_eq!(top["effect"], "dead_time", "{j:#}");
    let params = top["parameters"].as_array().unwrap();
    let delay = params.iter().find(|q| q["unit"] == "s").expect("a dead time in s")["value"].as_f64().unwrap();
    assert!((delay - 0.03).abs() <= 0.005, "fitted dead time {delay} s vs 0.03 s");
    assert!(d.join("diag/report.html").exists());
    // The augmented model predicts the recording better than the plain one (`epa simulate`).
    let aug = d.join("diag").join(j["augmented_model"].as_str().unwrap());
    ok(&[
        "simulate",
        "--model",
        &aug.display().to_string(),
        "--recording",
        &p(d, "steps.csv"),
        "--horizon",
        "50",
        "--out",
        &p(d, "aug.csv"),
    ]);
    ok(&[
        "simulate",
        "--model",
        &p(d, "model.json"),
        "--recording",
        &p(d, "steps.csv"),
        "--horizon",
        "50",
        "--out",
        &p(d, "plain.csv"),
    ]);
    let y = epa::recording::Recording::read_csv(&d.join("steps.csv")).unwrap().y;
    let rms = |f: &str| {
        let mut r = csv::Reader::from_path(d.join(f)).unwrap();
        let yh: Vec<f64> = r.records().map(|x| x.unwrap()[1].parse().unwrap()).collect();
        (yh.iter().zip(&y).map(|(a, b)| (a - b).powi(2)).sum::<f64>() / y.len() as f64).sqrt()
    };
    let (plain, augmented) = (rms("plain.csv"), rms("aug.csv"));
    assert!(augmented < 0.8 * plain, "0.5 s-ahead RMS: augmented {augmented} m vs plain {plain} m");
}

/// README's advice for modest effects, run as README writes it: a model of the healthy rig, the
/// proofs' brisk PP from `epa design`, random steps; the rig's stop at 0.33 m is named as the upper
/// stop within the default-rig proof's tolerance, and the printed line is README's.
#[test]
fn the_brisk_pp_step_test_names_an_end_stop_against_a_healthy_model() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok(&["rig", "--kind", "ident", "--duration", "60", "--out", &p(d, "healthy.csv")]);
    ok(&["identify", "--recording", &p(d, "healthy.csv"), "--nb", "3", "--out", &p(d, "healthy.json")]);
    ok(&[
        "design",
        "--model",
        &p(d, "healthy.json"),
        "--mode",
        "PP",
        "--zeta",
        "1",
        "--wn",
        "20",
        "--out",
        &p(d, "pp.json"),
    ]);
    ok(&[
        "rig",
        "--kind",
        "steps",
        "--controller",
        &p(d, "pp.json"),
        "--steps",
        "random",
        "--duration",
        "40",
        "--effect",
        "end_stop=0.33",
        "--out",
        &p(d, "stop.csv"),
    ]);
    let (code, stdout, stderr) = run(&[
        "diagnose",
        "--model",
        &p(d, "healthy.json"),
        "--recording",
        &p(d, "stop.csv"),
        "--out",
        &p(d, "diag-stop"),
    ]);
    assert_eq!(code, 0, "{stderr}");
    let first = stdout.lines().next().unwrap_or_default();
    let readme = readme();
    assert!(readme.contains(&format!("# {first}")), "README does not show the first line printed:\n{first}");
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("diag-stop/diagnosis.json")).unwrap()).unwrap();
    let top = &j["findings"][0];
    assert_eq!(top["effect"], "end_stop", "{j:#}");
    let y_max = top["parameters"].as_array().unwrap().iter().find(|q| q["name"] == "y_max_m").unwrap()["value"]
        .as_f64()
        .unwrap();
    assert!((0.328..=0.345).contains(&y_max), "upper stop fitted at {y_max} m, the rig's is at 0.33 m");
    assert!(first.contains("(upper)"), "{first}");
    // The evidence names the largest position the piston reached, read here from the CSV.
    let csv = std::fs::read_to_string(d.join("stop.csv")).unwrap();
    let y_col = csv.lines().next().unwrap().split(',').position(|c| c == "y").unwrap();
    let reached = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(y_col).unwrap().parse::<f64>().unwrap())
        .fold(f64::NEG_INFINITY, f64::max);
    let held = format!("the recording's largest position is {:.1} mm", reached * 1e3);
    assert!(top["evidence"]["text"].as_array().unwrap().iter().any(|t| t.as_str().unwrap().contains(&held)), "{j:#}");
}

/// README's richer pipeline from the command line (seals-only rig, fifth-order model, 9 s of
/// warm-up): a 3 V valve saturation is named within the library proof's ±0.4 V.
#[test]
fn the_richer_pipeline_names_a_valve_saturation_from_the_command_line() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("seals.toml"), "viscous_n_s_per_m = 100.0\n").unwrap();
    let seals = p(d, "seals.toml");
    ok(&["rig", "--kind", "ident", "--config", &seals, "--duration", "60", "--out", &p(d, "id5.csv")]);
    ok(&["identify", "--recording", &p(d, "id5.csv"), "--na", "5", "--nb", "5", "--out", &p(d, "m5.json")]);
    ok(&[
        "design",
        "--model",
        &p(d, "m5.json"),
        "--mode",
        "PP",
        "--zeta",
        "1",
        "--wn",
        "20",
        "--out",
        &p(d, "pp5.json"),
    ]);
    ok(&[
        "rig",
        "--kind",
        "steps",
        "--config",
        &seals,
        "--controller",
        &p(d, "pp5.json"),
        "--steps",
        "random",
        "--warmup",
        "9",
        "--duration",
        "36",
        "--effect",
        "valve_saturation=3",
        "--out",
        &p(d, "sat.csv"),
    ]);
    let (code, stdout, stderr) =
        run(&["diagnose", "--model", &p(d, "m5.json"), "--recording", &p(d, "sat.csv"), "--out", &p(d, "diag-sat")]);
    assert_eq!(code, 0, "{stderr}");
    let first = stdout.lines().next().unwrap_or_default();
    let readme = readme();
    let shown = first.split(':').next().unwrap_or_default();
    assert!(readme.contains(&format!("# {shown}:")), "README does not show the first line printed:\n{first}");
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("diag-sat/diagnosis.json")).unwrap()).unwrap();
    let top = &j["findings"][0];
    assert_eq!(top["effect"], "valve_saturation", "{j:#}");
    let v = top["parameters"][0]["value"].as_f64().unwrap();
    assert!((v - 3.0).abs() <= 0.4, "saturation fitted at {v} V, the rig's is at 3 V");
}

#[test]
fn diagnoses_a_dead_time_and_writes_the_contract_files() {
    let dir = tempfile::tempdir().unwrap();
    let (m, c) = write_case(dir.path(), vec![Effect::DeadTime { delay_s: 0.04 }], 24.0);
    let out = dir.path().join("diag");
    let (code, stdout, stderr) = run(&[
        "diagnose",
        "--model",
        m.to_str().unwrap(),
        "--recording",
        c.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "stdout: {stdout}\nstderr: {stderr}");
    assert!(stdout.contains("dead time of about 40 ms"), "{stdout}");
    let d: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("diagnosis.json")).unwrap()).unwrap();
    let f = &d["findings"][0];
    assert_eq!(f["effect"], "dead_time");
    let delay = f["parameters"][0]["value"].as_f64().unwrap();
    assert!((delay - 0.04).abs() < 0.005, "{delay}");
    assert_eq!(f["parameters"][0]["unit"], "s");
    assert!(!f["evidence"]["text"].as_array().unwrap().is_empty());
    // Held-out fit improves (standard 0.5 s-ahead predictor).
    let before = f["fit_before"][1]["nrmse_fit_pct"].as_f64().unwrap();
    let after = f["fit_after"][1]["nrmse_fit_pct"].as_f64().unwrap();
    assert!(after > before, "{before} -> {after}");
    assert!(d["rejected"].as_array().unwrap().iter().all(|r| r["effect"] != "dead_time"));
    // The augmented model is a model file the simulator accepts, with the effect in it.
    let am = ModelFile::load(&out.join(d["augmented_model"].as_str().unwrap())).unwrap();
    assert_eq!(am.effects[0]["effect"], "dead_time");
    let rec = epa::recording::Recording::read_csv(&c).unwrap();
    let p = augmented::predict(&am, &rec.u, &rec.y, Some(50)).unwrap();
    assert_eq!(p.len(), rec.len());
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("<svg") && html.contains("dead_time"));
}

#[test]
fn bad_input_exits_with_code_2_and_names_the_problem() {
    let dir = tempfile::tempdir().unwrap();
    let (m, c) = write_case(dir.path(), vec![], 12.0);
    let out = dir.path().join("o");
    let args = |model: &Path, rec: &Path| -> Vec<String> {
        [
            "diagnose",
            "--model",
            model.to_str().unwrap(),
            "--recording",
            rec.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]
        .iter()
        .map(|s| s.to_string())
        .collect()
    };
    let check = |a: Vec<String>, needle: &str| {
        let a: Vec<&str> = a.iter().map(|s| s.as_str()).collect();
        let (code, _, stderr) = run(&a);
        assert_eq!(code, 2, "{needle}: {stderr}");
        assert!(stderr.contains(needle), "expected `{needle}` in: {stderr}");
    };
    // Wrong columns.
    let bad = dir.path().join("cols.csv");
    std::fs::write(&bad, std::fs::read_to_string(&c).unwrap().replacen("time,r,u,y", "time,r,volts,y", 1)).unwrap();
    check(args(&m, &bad), "missing column(s) u");
    // NaN.
    let text = std::fs::read_to_string(&c).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let mut cells: Vec<String> = lines[10].split(',').map(String::from).collect();
    cells[3] = "NaN".into();
    lines[10] = cells.join(",");
    let nan = dir.path().join("nan.csv");
    std::fs::write(&nan, lines.join("\n") + "\n").unwrap();
    check(args(&m, &nan), "line 11");
    // Too short to judge (valid CSV, 3 s).
    let short = dir.path().join("short.csv");
    std::fs::write(&short, text.lines().take(301).collect::<Vec<_>>().join("\n") + "\n").unwrap();
    check(args(&m, &short), "too short to judge");
    // A model file of another version.
    let v2 = dir.path().join("v2.json");
    std::fs::write(&v2, std::fs::read_to_string(&m).unwrap().replace("\"version\": 1", "\"version\": 2")).unwrap();
    check(args(&v2, &c), "version 2");
    // A model sampled at another rate.
    let mut mf = ModelFile::load(&m).unwrap();
    mf.ts = 0.005;
    let ts = dir.path().join("ts.json");
    mf.save(&ts).unwrap();
    check(args(&ts, &c), "sampled at");
    // A recording that never moves.
    let still: String = std::iter::once("time,u,y".to_string())
        .chain((0..1500).map(|k| format!("{},{},{}", k as f64 * 0.01, 0.1, 0.2)))
        .collect::<Vec<_>>()
        .join("\n");
    let still_p = dir.path().join("still.csv");
    std::fs::write(&still_p, still + "\n").unwrap();
    check(args(&m, &still_p), "hardly moves");
    // Columns in other units: u in mV, y in mm.
    let scaled = |col: usize, factor: f64, name: &str| {
        let lines: Vec<String> = text
            .lines()
            .enumerate()
            .map(|(i, l)| {
                if i == 0 {
                    return l.to_string();
                }
                let mut cells: Vec<String> = l.split(',').map(String::from).collect();
                cells[col] = (cells[col].parse::<f64>().unwrap() * factor).to_string();
                cells.join(",")
            })
            .collect();
        let p = dir.path().join(name);
        std::fs::write(&p, lines.join("\n") + "\n").unwrap();
        p
    };
    assert!(text.starts_with("time,r,u,y"));
    check(args(&m, &scaled(2, 1000.0, "mv.csv")), "is it in mV?");
    check(args(&m, &scaled(3, 1000.0, "mm.csv")), "is it in mm?");
    // A model whose prediction of the recording overflows.
    let mut huge = ModelFile::load(&m).unwrap();
    huge.arx.b = vec![1e308];
    let huge_p = dir.path().join("huge.json");
    huge.save(&huge_p).unwrap();
    check(args(&huge_p, &c), "prediction of this recording is not finite");
    // Horizons in the wrong order.
    let mut a = args(&m, &c);
    a.extend(["--short-horizon", "0.5", "--horizon", "0.1"].map(String::from));
    check(a, "longer than --horizon");
    // An unknown candidate, a missing file.
    let mut a = args(&m, &c);
    a.extend(["--candidates".to_string(), "warp_drive".to_string()]);
    check(a, "unknown effect `warp_drive`");
    check(args(&dir.path().join("nope.json"), &c), "nope.json");
}
