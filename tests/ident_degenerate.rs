//! Identification on recordings that cannot or can barely give a model, as users produce them by
//! mistake: no command, a command that never leaves the dead band, a frozen or disconnected
//! sensor, pure noise, values scaled to the edges of f64, a spike, u copied into y, a drifting
//! ramp. Each either gives a model that validates, with finite fit figures, or is refused with a
//! reason; none panics, none is a numerical failure (that would mean the data looked usable).
//! The one healthy recording among them must identify.

use std::panic::{catch_unwind, AssertUnwindSafe};

use epa::ident::{identify_signals, IdentConfig, IdentError};
use epa::model::ModelFile;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const N: usize = 1500;
const TS: f64 = 0.01;

/// Random steps of ±4 V held 0.1–0.6 s.
fn steps(rng: &mut ChaCha8Rng, scale: f64) -> Vec<f64> {
    let mut u = Vec::with_capacity(N);
    while u.len() < N {
        let level = rng.gen_range(-4.0..4.0) * scale;
        u.extend(std::iter::repeat_n(level, rng.gen_range(10..60)));
    }
    u.truncate(N);
    u
}

#[test]
fn degenerate_recordings_are_identified_or_refused_with_a_reason() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("modelDescription/default_model.json");
    let truth = ModelFile::load(&path).unwrap().hammerstein();
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let u = steps(&mut rng, 1.0);
    let y = truth.simulate(&u, 0.25);
    let noise: Vec<f64> = (0..N).map(|_| rng.gen_range(-0.01..0.01)).collect();
    let in_band: Vec<f64> = u.iter().map(|x| x * 0.1).collect();
    let mut spiked = y.clone();
    spiked[N / 2] = 1e10;
    let cases: Vec<(&str, Vec<f64>, Vec<f64>, bool)> = vec![
        ("healthy", u.clone(), y.clone(), true),
        ("no command", vec![0.0; N], vec![0.25; N], false),
        ("command inside the dead band", in_band.clone(), truth.simulate(&in_band, 0.25), false),
        ("frozen sensor", u.clone(), vec![0.25; N], false),
        ("disconnected sensor (noise)", u.clone(), noise.clone(), false),
        ("noise in, noise out", noise.clone(), noise.iter().rev().copied().collect(), false),
        ("y scaled by 1e200", u.clone(), y.iter().map(|v| v * 1e200).collect(), false),
        (
            "both scaled by 1e-300",
            u.iter().map(|v| v * 1e-300).collect(),
            y.iter().map(|v| v * 1e-300).collect(),
            false,
        ),
        ("a 1e10 spike", u.clone(), spiked, false),
        ("u copied into y", u.clone(), u.clone(), false),
        ("a ramp", vec![3.0; N], (0..N).map(|k| 0.25 + 1e-4 * k as f64).collect(), false),
    ];
    // Both forms of the ARX: the default integrator (A(1) = 0) and the free fit, whose extra column
    // (c₀, a constant regressor) is the one a frozen sensor makes singular first.
    for integrator in [true, false] {
        let cfg = IdentConfig { integrator, ..IdentConfig::default() };
        for (name, u, y, must_identify) in &cases {
            let name = format!("{name} ({})", if integrator { "integrator" } else { "free A" });
            let must_identify = *must_identify;
            let result = catch_unwind(AssertUnwindSafe(|| identify_signals(u, y, TS, &cfg)))
                .unwrap_or_else(|_| panic!("{name}: identification panicked"));
            match result {
                Ok(id) => {
                    let file = id.model_file(&name);
                    file.validate().unwrap_or_else(|e| panic!("{name}: the model it gave does not validate: {e}"));
                    let fit = file.fit.as_ref().unwrap();
                    let figures = [fit.k_step_fit_pct, fit.one_step_fit_pct, fit.free_run_fit_pct];
                    assert!(figures.iter().all(|f| f.is_finite()), "{name}: fit figures {figures:?}");
                }
                Err(e) => {
                    assert!(!must_identify, "{name}: refused: {e}");
                    assert!(!matches!(e, IdentError::Numerical(_)), "{name}: a numerical failure: {e}");
                    assert!(e.to_string().len() > 10, "{name}: no reason given: {e}");
                }
            }
        }
    }
}
