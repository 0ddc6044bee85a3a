//! FMI 2.0 Co-Simulation importer and fixed-step master (the Rust side of DESIGN.md §4).
//!
//! - [`Fmu::load`] unpacks a `.fmu` into a private temporary directory (removed on drop),
//!   parses `modelDescription.xml` into [`ModelInfo`], loads `binaries/linux64/<id>.so` and
//!   resolves the FMI 2.0 functions.
//! - [`Fmu::instantiate`] creates an [`Instance`] (several per FMU are fine): the calling
//!   sequence with status checks, get/set by value reference (the allocation-free hot path) or
//!   by name, FMU state save/restore, and the FMU's log messages carried by every error.
//! - [`Master`] couples instances by name ([`MasterConfig`]: connections, external input
//!   [`Signal`]s, parameters, recorded columns) and runs a fixed-step loop, Gauss-Seidel by
//!   default (see [`Scheme`] for the timing of each scheme).
//!
//! ```no_run
//! use epa::cosim::{Fmu, Master, MasterConfig};
//! let ctrl = Fmu::load("target/fmu/EpaController.fmu")?;
//! let plant = Fmu::load("target/fmu/EpaPlant.fmu")?;
//! let config = MasterConfig {
//!     connections: vec!["EpaPlant.y -> EpaController.y".parse()?, "EpaController.u -> EpaPlant.u".parse()?],
//!     inputs: vec![("EpaController.r".parse()?, "step:0.1@0.5".parse()?)],
//!     stop: Some(3.0),
//!     ..Default::default()
//! };
//! let mut master = Master::new(vec![ctrl.instantiate("EpaController")?, plant.instantiate("EpaPlant")?], &config)?;
//! master.run_csv(&mut std::io::stdout().lock())?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod description;
mod error;
mod ffi;
mod fmu;
mod instance;
mod master;
mod signal;
mod spec;

pub use description::{
    Capabilities, Causality, DefaultExperiment, Initial, ModelInfo, Value, VarType, Variability, Variable,
};
pub use error::{CosimError, LogMessage, Status};
pub use fmu::{Fmu, PLATFORM};
pub use instance::{Instance, InstanceOptions, Phase, StateId};
pub use master::{Master, RunSummary};
pub use signal::{Cursor, Signal};
pub use spec::{split_assignment, Connection, MasterConfig, Scheme, VarPath};

/// Loads each FMU and instantiates it once: `(instance name, path)` pairs.
pub fn load_instances(
    fmus: &[(String, std::path::PathBuf)],
    options: &InstanceOptions,
) -> Result<Vec<Instance>, CosimError> {
    let mut out = Vec::with_capacity(fmus.len());
    for (name, path) in fmus {
        let fmu = Fmu::load(path)?;
        out.push(fmu.instantiate_with(name, options)?);
    }
    Ok(out)
}
