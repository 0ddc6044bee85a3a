//! Regenerate `modelDescription/default_model.json`, the FMUs' default plant model: the model
//! identified on the virtual rig at the nominal load, exactly as `epa experiment` identifies it
//! (same rig, seed, excitation and identification settings).
//!
//! `cargo run --release --example fmu_default_model` then `cargo run --example fmu_xml` (the XML
//! start values and GUIDs follow) and commit both.

use std::path::PathBuf;

use epa::experiment::{record_identification, ExperimentConfig};
use epa::ident::identify;

fn main() -> anyhow::Result<()> {
    let cfg = ExperimentConfig::default();
    let rec = record_identification(&cfg)?;
    let id = identify(&rec, &cfg.ident)?;
    let model = id.model_file(&format!(
        "virtual rig, load {} kg, {} s rich multisine + random steps under position hold, seed {} (FMU default)",
        cfg.rig.load_kg, cfg.ident_duration_s, cfg.seed
    ));
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("modelDescription").join("default_model.json");
    model.save(&path)?;
    println!(
        "wrote {}: A = {:?}, B = {:?}, nk = {}, dead-zone {:?}",
        path.display(),
        model.arx.a,
        model.arx.b,
        model.arx.nk,
        model.deadzone
    );
    Ok(())
}
