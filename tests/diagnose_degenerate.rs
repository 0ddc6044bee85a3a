//! The diagnosis on recordings that give it nothing or nonsense to judge: a frozen sensor, pure
//! noise, a command inside the dead band, the sensor swapped for the command, a jump to 1e6 m,
//! and, as the control case, the model's own noise-free output. Each is either refused with a
//! reason or diagnosed to a document whose numbers are all finite, whose findings are ranked
//! apart from its rejections, and whose augmented model validates and simulates finitely. The
//! model's own output gives no finding.

use std::panic::{catch_unwind, AssertUnwindSafe};

use epa::diagnose::{diagnose, DiagnoseError, Options};
use epa::model::augmented::simulate;
use epa::model::ModelFile;
use epa::recording::Recording;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const N: usize = 2000; // 20 s at 10 ms
const TS: f64 = 0.01;

fn steps(rng: &mut ChaCha8Rng) -> Vec<f64> {
    let mut u = Vec::with_capacity(N);
    while u.len() < N {
        let level = rng.gen_range(-3.0..3.0);
        u.extend(std::iter::repeat_n(level, rng.gen_range(20..80)));
    }
    u.truncate(N);
    u
}

/// Every number in a JSON document is finite (serde_json writes NaN and inf as null).
fn no_null_numbers(v: &serde_json::Value, at: &str) -> Result<(), String> {
    match v {
        serde_json::Value::Null => Err(format!("null at {at}")),
        serde_json::Value::Array(a) => {
            a.iter().enumerate().try_for_each(|(i, x)| no_null_numbers(x, &format!("{at}[{i}]")))
        }
        serde_json::Value::Object(o) => o.iter().try_for_each(|(k, x)| no_null_numbers(x, &format!("{at}.{k}"))),
        _ => Ok(()),
    }
}

#[test]
fn degenerate_recordings_are_diagnosed_soundly_or_refused() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("modelDescription/default_model.json");
    let model = ModelFile::load(&path).unwrap();
    let base = model.hammerstein();
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let u = steps(&mut rng);
    let y = base.simulate(&u, 0.25);
    let noise: Vec<f64> = (0..N).map(|_| 0.25 + rng.gen_range(-0.005..0.005)).collect();
    let in_band: Vec<f64> = u.iter().map(|x| x * 0.1).collect();
    let mut jump = y.clone();
    jump[N / 2..].iter_mut().for_each(|v| *v = 1e6);
    let cases: Vec<(&str, Vec<f64>, Vec<f64>)> = vec![
        ("the model's own output", u.clone(), y.clone()),
        ("frozen sensor", u.clone(), vec![0.25; N]),
        ("noise for a sensor", u.clone(), noise),
        ("command inside the dead band", in_band.clone(), base.simulate(&in_band, 0.25)),
        ("the command for a sensor", u.clone(), u.iter().map(|v| 0.25 + 0.01 * v).collect()),
        ("a jump to 1e6 m", u.clone(), jump),
    ];
    let opts = Options::default();
    for (name, u, y) in cases {
        let rec = Recording::from_samples(TS, None, u.clone(), y);
        let result = catch_unwind(AssertUnwindSafe(|| diagnose(&model, &rec, &opts, &|_: &str| {})))
            .unwrap_or_else(|_| panic!("{name}: the diagnosis panicked"));
        let out = match result {
            Err(e) => {
                assert!(matches!(e, DiagnoseError::Input(_)), "{name}: not an input error: {e}");
                assert!(e.to_string().len() > 10, "{name}: no reason: {e}");
                assert_ne!(name, "the model's own output", "the control case was refused: {e}");
                continue;
            }
            Ok(out) => out,
        };
        let doc = serde_json::to_value(&out.diagnosis).unwrap();
        no_null_numbers(&doc, "diagnosis").unwrap_or_else(|e| panic!("{name}: {e}"));
        let found: Vec<&str> = out.diagnosis.findings.iter().map(|f| f.effect.as_str()).collect();
        assert!(
            out.diagnosis.rejected.iter().all(|r| !found.contains(&r.effect.as_str())),
            "{name}: an effect is both found and rejected"
        );
        if name == "the model's own output" {
            assert!(found.is_empty(), "{name}: findings {found:?} on the model's own output");
        }
        let y_aug = simulate(&out.augmented, &u, 0.25).unwrap_or_else(|e| panic!("{name}: augmented model: {e}"));
        assert!(y_aug.iter().all(|v| v.is_finite()), "{name}");
    }
}
