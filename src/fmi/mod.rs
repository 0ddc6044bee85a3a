//! Generic FMI 2.0 Co-Simulation export layer (DESIGN.md §4).
//!
//! The crate's cdylib exports the fmi2* functions ([`ffi`]); `fmi2Instantiate` picks the model by
//! the GUID of its modelDescription.xml from [`crate::fmus::MODELS`], so both FMUs ship the same
//! binary. A model implements [`FmuModel`] and declares its variables once ([`Variable`]); from
//! that table come the XML ([`xml::model_description`]), the documentation page, the GUID, and
//! every argument check of [`instance::Instance`] (state machine, VR and type checks, NaN/Inf,
//! min/max, communication point and step size, FMU state).

pub mod ffi;
pub(crate) mod fmu_state;
pub mod instance;
pub mod logger;
pub mod model;
pub mod state;
pub mod variables;
mod vr_table;
pub mod xml;

pub use instance::{Fmu, Instance};
pub use logger::Logger;
pub use model::{DefaultExperiment, EnumItem, EnumType, FmuModel, ModelError, ModelInfo};
pub use state::ModelState;
pub use variables::{Causality, Deps, Initial, Kind, Value, Values, Variability, Variable};

/// One entry of the model table that `fmi2Instantiate` searches by GUID. Built only by
/// [`ModelEntry::of`] (the fields are private to the crate): the C layer's unchecked cast of an
/// instance to `Instance<M>` is sound only because `type_id` and `create` come from the same `M`.
pub struct ModelEntry {
    pub(crate) info: fn() -> ModelInfo,
    pub(crate) guid: fn() -> String,
    pub(crate) create: fn(Logger) -> Box<dyn Fmu>,
    /// `TypeId` of the model `M` (`create` makes an `Instance<M>`): lets the C layer call the
    /// per-step functions of the models it knows without dynamic dispatch.
    pub(crate) type_id: fn() -> std::any::TypeId,
}

impl ModelEntry {
    pub const fn of<M: FmuModel>() -> Self {
        ModelEntry { info: M::info, guid: guid_of::<M>, create: create::<M>, type_id: std::any::TypeId::of::<M> }
    }

    /// The model's description (identifier, variables, …).
    pub fn info(&self) -> ModelInfo {
        (self.info)()
    }

    /// The model's GUID (derived from its description).
    pub fn guid(&self) -> String {
        (self.guid)()
    }
}

fn guid_of<M: FmuModel>() -> String {
    xml::guid(&M::info())
}

fn create<M: FmuModel>(log: Logger) -> Box<dyn Fmu> {
    Box::new(Instance::<M>::new(log))
}

/// Check a model's table (VRs, names, start values, units, enumeration types): the model files'
/// unit tests call this.
pub fn check_model(info: &ModelInfo) -> Result<(), String> {
    variables::check_table(&info.variables, &info.enum_types, &xml::unit_names())
}

#[cfg(test)]
mod tests;
