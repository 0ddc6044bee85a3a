//! The valve command is always a number within ±u_max. Seeded random designs (pole damping
//! and frequency from deadbeat-fast to sluggish, every mode, band and limiter settings, command
//! limits, ARX gains and dead zones scaled from the default model) that the controller accepts,
//! driven by random references and measurements (jumps across the stroke, noise, NaN and
//! infinite readings, out-of-stroke values): every command is finite and within the limit. A
//! design it refuses is refused with a reason, never a panic.

use std::panic::{catch_unwind, AssertUnwindSafe};

use epa::control::{CompensatorParams, Controller, ControllerSpec, Mode, PoleSpec};
use epa::model::{Arx, DeadZone, Hammerstein, ModelFile};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn pick(rng: &mut ChaCha8Rng, values: &[f64]) -> f64 {
    values[rng.gen_range(0..values.len())]
}

#[test]
fn every_accepted_design_keeps_the_command_finite_and_within_the_limit() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("modelDescription/default_model.json");
    let file = ModelFile::load(&path).unwrap();
    let base = file.hammerstein();
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let (mut accepted, mut refused) = (0, 0);
    for case in 0..1500 {
        let gain = pick(&mut rng, &[1e-3, 0.1, 1.0, 10.0, 1e3]);
        let dz_scale = pick(&mut rng, &[0.0, 0.5, 1.0, 3.0]);
        let b: Vec<f64> = base.arx.b.iter().map(|x| x * gain).collect();
        let (Ok(arx), Ok(dz)) = (
            Arx::new(base.arx.a.clone(), b, base.arx.nk + rng.gen_range(0..3)),
            DeadZone::new(
                base.deadzone.b_l * dz_scale,
                base.deadzone.b_r * dz_scale,
                base.deadzone.m_l,
                base.deadzone.m_r,
            ),
        ) else {
            continue;
        };
        let model = Hammerstein { deadzone: dz, arx };
        let spec = ControllerSpec {
            poles: PoleSpec {
                zeta: pick(&mut rng, &[0.05, 0.5, 0.9, 1.0, 1.5, 5.0]),
                wn: pick(&mut rng, &[0.1, 1.0, 10.0, 30.0, 100.0, 1e4]),
            },
            mode: [Mode::Pp, Mode::Ngidz, Mode::Ffidz][rng.gen_range(0..3)],
            comp: CompensatorParams {
                lc: pick(&mut rng, &[0.01, 0.4, 1.0]),
                e_se: pick(&mut rng, &[0.0, 0.001, 0.03, 1.0]),
            },
            u_max: pick(&mut rng, &[0.5, 5.0, 10.0]),
        };
        let built = catch_unwind(AssertUnwindSafe(|| Controller::new(&model, &spec, file.ts)))
            .unwrap_or_else(|_| panic!("case {case}: Controller::new panicked on {spec:?}"));
        let mut ctrl = match built {
            Ok(c) => c,
            Err(e) => {
                assert!(!e.to_string().is_empty());
                refused += 1;
                continue;
            }
        };
        accepted += 1;
        let (mut r, mut y) = (0.25, 0.25);
        for k in 0..400 {
            if rng.gen_bool(0.02) {
                r = rng.gen_range(0.0..0.5);
            }
            y = match rng.gen_range(0..50) {
                0 => f64::NAN,
                1 => f64::INFINITY,
                2 => -1e6,
                3 => rng.gen_range(-1.0..2.0),
                _ => (y + rng.gen_range(-0.002..0.002)).clamp(-1.0, 2.0),
            };
            let u = ctrl.step(r, y);
            assert!(
                u.is_finite() && u.abs() <= spec.u_max,
                "case {case}, sample {k}: u = {u} (u_max {}) for r = {r}, y = {y}, {spec:?}",
                spec.u_max
            );
            if !y.is_finite() {
                y = 0.25;
            }
        }
    }
    assert!(accepted > 300, "accepted {accepted}, refused {refused}");
}
