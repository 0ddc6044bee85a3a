//! The FMUs' defaults, read through here by the XML start values, the native reference loop and
//! the tests: the plant model is `modelDescription/default_model.json` (a `model.json` document:
//! the model identified on the virtual rig at the nominal load), the controller specification is
//! [`ControllerSpec::default`] (mode FFIDZ), the plant's start position is in
//! `modelDescription/defaults.json`.

use serde::Deserialize;

use crate::control::ControllerSpec;
use crate::model::{Hammerstein, ModelFile};

const MODEL_JSON: &str = include_str!("../../modelDescription/default_model.json");
const DEFAULTS_JSON: &str = include_str!("../../modelDescription/defaults.json");

#[derive(Deserialize)]
struct Defaults {
    plant: PlantDefaults,
}

#[derive(Deserialize)]
struct PlantDefaults {
    y0: f64,
}

/// The default plant model document (Hammerstein model + Ts).
pub fn default_model_file() -> ModelFile {
    ModelFile::from_json(MODEL_JSON).expect("modelDescription/default_model.json is a valid model (checked by tests)")
}

/// The default Hammerstein model and its sample period.
pub fn default_model() -> (Hammerstein, f64) {
    let f = default_model_file();
    (f.hammerstein(), f.ts)
}

fn defaults() -> Defaults {
    serde_json::from_str(DEFAULTS_JSON).expect("modelDescription/defaults.json is valid (checked by tests)")
}

/// The default controller specification (mode FFIDZ).
pub fn default_spec() -> ControllerSpec {
    ControllerSpec::default()
}

/// The plant's default start position y0 in m.
pub fn default_y0() -> f64 {
    defaults().plant.y0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::Mode;

    #[test]
    fn defaults_parse_and_mode_is_ffidz() {
        let (m, ts) = default_model();
        m.validate().unwrap();
        assert_eq!(ts, 0.01, "DESIGN.md §2: Ts defaults to 0.01 s");
        // The integrator the rig is: identified with A(1) held at 0, a root of A at z = 1.
        let a_at_1 = 1.0 + m.arx.a.iter().sum::<f64>();
        assert!(a_at_1.abs() < 1e-12, "A(1) = {a_at_1}");
        // FMI Library-based hosts ignore enumerations: the default must be the mode users want.
        assert_eq!(default_spec().mode, Mode::Ffidz);
        // The plant FMU starts from y = 0 unless its parameter y0 is set.
        assert_eq!(default_y0(), 0.0);
    }
}
