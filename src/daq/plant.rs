//! The plants the `sim` backend and `epa rig-server` can run: the physics virtual rig (default) or
//! a Hammerstein model file.

use std::path::Path;

use super::DaqError;
use crate::model::{HammersteinSim, ModelFile, Plant};
use crate::rig::{Effects, Rig, RigConfig};

/// Which plant, and how it starts.
#[derive(Clone, Debug, PartialEq)]
pub struct PlantChoice {
    /// A `model.json` to simulate; `None` = the virtual rig.
    pub model: Option<std::path::PathBuf>,
    /// Start position in m (`None`: the rig's nominal x0, 0.25 m).
    pub y0: Option<f64>,
    /// Rig payload in kg (`None`: nominal).
    pub load_kg: Option<f64>,
    /// Rig sensor-noise seed.
    pub seed: u64,
}

/// A built plant: the plant, a label for logs, its stroke (m).
pub type Built = (Box<dyn Plant + Send>, String, (f64, f64));

/// Build the plant running at period `ts` (s).
pub fn build(choice: &PlantChoice, ts: f64) -> Result<Built, DaqError> {
    let nominal = RigConfig::default();
    let y0 = choice.y0.unwrap_or(nominal.x0_m);
    match &choice.model {
        Some(path) => {
            let m = ModelFile::load(path).map_err(|e| DaqError::Input(e.to_string()))?;
            if ((m.ts - ts) / ts).abs() > 1e-9 {
                return Err(DaqError::Input(format!(
                    "{}: the model is sampled at Ts = {} s, the host period is {ts} s",
                    path.display(),
                    m.ts
                )));
            }
            let label = format!("Hammerstein model {}", file_name(path));
            Ok((Box::new(HammersteinSim::new(m.hammerstein(), ts, y0)), label, (0.0, nominal.stroke_m)))
        }
        None => {
            let mut cfg = RigConfig { ts, x0_m: y0, ..nominal };
            if let Some(l) = choice.load_kg {
                cfg.load_kg = l;
            }
            let rig = Rig::new(&cfg, &Effects::none(), choice.seed)
                .map_err(|e| DaqError::Input(format!("virtual rig: {e}")))?;
            let label = format!("virtual rig, {} kg, seed {}", cfg.load_kg, choice.seed);
            Ok((Box::new(rig), label, (0.0, cfg.stroke_m)))
        }
    }
}

fn file_name(p: &Path) -> String {
    p.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| p.display().to_string())
}
