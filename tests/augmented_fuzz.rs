//! Seeded random augmented models, as a hand-edited or damaged model file could carry them: one
//! to three effects with parameters drawn from ordinary, boundary and absurd values. Every set
//! of effects is either refused when the model is built, with a reason naming the effect, or
//! simulated (free run and 50-step-ahead prediction) to finite outputs: what passes validation
//! never diverges, so `epa simulate` never writes `inf`.

use epa::model::augmented::{AugmentedModel, Effect};
use epa::model::ModelFile;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const VALUES: [f64; 16] =
    [0.0, 1e-9, 0.001, 0.01, 0.3, 0.5, 0.99, 1.0, 2.0, 9.9, 10.0, 100.0, 1e6, 1e300, -0.5, -1e300];

fn random_effect(rng: &mut ChaCha8Rng) -> Effect {
    let mut v = || VALUES[rng.gen_range(0..VALUES.len())] * if rng.gen_bool(0.1) { -1.0 } else { 1.0 };
    let (a, b, c, d) = (v(), v(), v(), v());
    match rng.gen_range(0..10) {
        0 => {
            Effect::CoulombFriction { kinetic_v: a, breakaway_v: a + b, breakaway_charge_v_s: c, stick_velocity_m_s: d }
        }
        1 => Effect::DeadTime { delay_s: a },
        2 => Effect::ValveSaturation { u_sat_v: a },
        3 => Effect::Backlash { play_m: a },
        4 => Effect::SupplyPressureDrift { pressure_rate_per_s: a },
        5 => Effect::LoadChange { at_s: a, mass_factor: b },
        6 => Effect::DirectionAsymmetry { asymmetry: a },
        7 => Effect::AirCompressibility { wn_rad_s: a, zeta: b },
        8 => Effect::SensorDrift { rate_m_s: a },
        _ => Effect::EndStop { y_min_m: a - 0.5, y_max_m: b },
    }
}

/// Random steps of ±4 V held 0.2–1 s: through the dead band and into saturation, both ways.
fn command(rng: &mut ChaCha8Rng, n: usize) -> Vec<f64> {
    let mut u = Vec::with_capacity(n);
    while u.len() < n {
        let level = rng.gen_range(-4.0..4.0);
        let hold = rng.gen_range(20..100);
        u.extend(std::iter::repeat_n(level, hold));
    }
    u.truncate(n);
    u
}

#[test]
fn random_augmented_models_are_refused_or_simulate_to_finite_outputs() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("modelDescription/default_model.json");
    let file = ModelFile::load(&path).unwrap();
    let base = file.hammerstein();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let u = command(&mut rng, 600);
    let y_plain = base.simulate(&u, 0.25);
    let (mut refused, mut simulated) = (0, 0);
    for case in 0..3000 {
        let effects: Vec<Effect> = (0..rng.gen_range(1..=3)).map(|_| random_effect(&mut rng)).collect();
        let built = AugmentedModel::new(base.clone(), file.ts, effects.clone());
        let model = match built {
            Err(e) => {
                let msg = e.to_string();
                let named = effects.iter().any(|x| msg.contains(x.name()));
                assert!(named, "case {case}: the refusal names no effect: {msg} ({effects:?})");
                refused += 1;
                continue;
            }
            Ok(m) => m,
        };
        let free = model.simulate(&u, 0.25);
        let ahead = model.predict(&u, &y_plain, 50);
        for (what, y) in [("free run", &free), ("50-step prediction", &ahead)] {
            assert_eq!(y.len(), u.len());
            if let Some(k) = y.iter().position(|v| !v.is_finite()) {
                panic!("case {case}: {what} is {} at sample {k} with {effects:?}", y[k]);
            }
        }
        simulated += 1;
    }
    assert!(refused > 300 && simulated > 300, "refused {refused}, simulated {simulated}");
}
