//! The contract between the generic FMI layer and one FMU model.
//!
//! A model is a discrete block with period Ts. The layer owns the variable values, the state
//! machine, every argument check, logging and the FMU state; the model only turns parameters into a
//! running object ([`FmuModel::initialize`]), computes its outputs at a communication point
//! ([`FmuModel::outputs`]) and advances one sample ([`FmuModel::step`]).

use serde::{de::DeserializeOwned, Serialize};

use super::variables::{Values, Variable};

/// One item of an enumeration type.
#[derive(Clone, Debug, PartialEq)]
pub struct EnumItem {
    pub name: &'static str,
    pub value: i32,
    pub description: &'static str,
}

/// An enumeration `SimpleType` of the model description.
#[derive(Clone, Debug, PartialEq)]
pub struct EnumType {
    pub name: &'static str,
    pub description: &'static str,
    pub items: Vec<EnumItem>,
}

/// `DefaultExperiment` (stepSize must be the default Ts).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DefaultExperiment {
    pub start_time: f64,
    pub stop_time: f64,
    pub step_size: f64,
}

/// Everything the XML, the documentation page and the argument checks need to know about a model.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelInfo {
    /// `modelIdentifier` = `modelName` = binary name (`binaries/linux64/<id>.so`).
    pub identifier: &'static str,
    /// One sentence for `fmiModelDescription/@description`.
    pub description: String,
    pub variables: Vec<Variable>,
    pub enum_types: Vec<EnumType>,
    pub default_experiment: DefaultExperiment,
    /// HTML fragment for documentation/index.html: what the block computes and its timing.
    pub documentation: String,
}

impl ModelInfo {
    pub fn variable(&self, vr: u32) -> Option<&Variable> {
        self.variables.iter().find(|v| v.vr == vr)
    }

    pub fn variable_by_name(&self, name: &str) -> Option<&Variable> {
        self.variables.iter().find(|v| v.name == name)
    }

    /// The item values of the enumeration type `name`.
    pub fn enum_items(&self, name: &str) -> Vec<i32> {
        self.enum_types
            .iter()
            .find(|t| t.name == name)
            .map(|t| t.items.iter().map(|i| i.value).collect())
            .unwrap_or_default()
    }
}

/// Why a model refused to initialise or step. The layer logs it as fmi2Error.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    /// A parameter value (or combination) is not acceptable.
    #[error("parameter {name}: {reason}")]
    Parameter { name: String, reason: String },
    /// The design step failed (e.g. a singular Diophantine equation).
    #[error("design failed: {0}")]
    Design(String),
    /// The computation produced something unusable (a non-finite output).
    #[error("{0}")]
    Numeric(String),
}

impl ModelError {
    pub fn parameter(name: impl Into<String>, reason: impl Into<String>) -> Self {
        ModelError::Parameter { name: name.into(), reason: reason.into() }
    }
}

/// One FMU model on top of the generic FMI layer. Implement this, list the type in
/// `crate::fmus::MODELS`, and the FMU exists (XML and documentation are generated from
/// [`FmuModel::info`]).
///
/// Timing contract (DESIGN.md §4): at communication point t_k the host sets the inputs, then
/// reads the outputs, which [`FmuModel::outputs`] computes from the inputs at t_k and the state
/// (direct feedthrough where the table declares it); `fmi2DoStep(t_k, n·Ts)` calls
/// [`FmuModel::step`] n times with the inputs held.
pub trait FmuModel: Clone + Serialize + DeserializeOwned + 'static {
    /// The model's static description. Called at instantiation and by the XML generator.
    fn info() -> ModelInfo;

    /// Validate the parameters in `values` and build the running model, writing the calculated
    /// parameters back into `values`. Called when the host leaves initialisation mode (or earlier,
    /// when it reads a calculated value during initialisation).
    fn initialize(values: &mut Values) -> Result<Self, ModelError>;

    /// The sample period Ts of the built model, in s.
    fn sample_period(&self) -> f64;

    /// Write the outputs at the current communication point into `values`. Must not change the
    /// model's observable state: the host may read the outputs several times, or change inputs and
    /// read again, and [`FmuModel::step`] must then advance as if `outputs` had not been called.
    /// `&mut self` only so that a model can cache what it computed for the step to reuse (the
    /// controller keeps the evaluated, uncommitted sample; this runs on every fmi2Get of an output).
    fn outputs(&mut self, values: &mut Values) -> Result<(), ModelError>;

    /// Advance one sample period with the inputs in `values` held.
    fn step(&mut self, values: &mut Values) -> Result<(), ModelError>;
}
