//! What the importer needs from `modelDescription.xml`, typed. The XML is parsed by fmi-rs
//! (`fmi_rs::model_description::fmi2`); this module keeps the parts a co-simulation master uses
//! (identity, variables with typed start values, default experiment, capability flags, output
//! dependencies for direct feedthrough) behind a small stable API and a name index.

use std::collections::HashMap;
use std::path::Path;

use fmi_rs::model_description::fmi2 as md;
pub use fmi_rs::model_description::fmi2::{Causality, Initial, Variability};

use super::error::CosimError;

/// The FMI 2.0 type of a scalar variable. `Enumeration` is set and read as an Integer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VarType {
    Real,
    Integer,
    Boolean,
    String,
    Enumeration,
}

impl VarType {
    pub fn name(self) -> &'static str {
        match self {
            VarType::Real => "Real",
            VarType::Integer => "Integer",
            VarType::Boolean => "Boolean",
            VarType::String => "String",
            VarType::Enumeration => "Enumeration",
        }
    }
}

/// A typed variable value (a start value, or a value to set by name).
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    Real(f64),
    Integer(i32),
    Boolean(bool),
    String(String),
}

impl Value {
    /// Parses `text` as a value of type `ty` (booleans: true/false/1/0).
    pub fn parse(ty: VarType, text: &str) -> Result<Value, String> {
        let t = text.trim();
        match ty {
            VarType::Real => match t.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(Value::Real(v)),
                Ok(_) => Err(format!("'{t}' is not a finite number")),
                Err(_) => Err(format!("'{t}' is not a number")),
            },
            VarType::Integer | VarType::Enumeration => {
                t.parse::<i32>().map(Value::Integer).map_err(|_| format!("'{t}' is not an integer"))
            }
            VarType::Boolean => match t {
                "true" | "1" => Ok(Value::Boolean(true)),
                "false" | "0" => Ok(Value::Boolean(false)),
                _ => Err(format!("'{t}' is not a boolean (true, false, 1, 0)")),
            },
            VarType::String => Ok(Value::String(text.to_owned())),
        }
    }
}

/// One `ScalarVariable`.
#[derive(Debug, Clone)]
pub struct Variable {
    pub name: String,
    pub vr: u32,
    pub ty: VarType,
    pub causality: Causality,
    pub variability: Variability,
    /// The `initial` attribute as written (None: the FMI 2.0 default for the combination).
    pub initial: Option<Initial>,
    pub start: Option<Value>,
    pub unit: Option<String>,
    pub description: Option<String>,
    /// An Enumeration's items (name, value) from its declared type; empty for other types.
    pub items: Vec<(String, i32)>,
}

impl Variable {
    /// Parses `text` as a value of this variable: its type's form, or for an Enumeration also the
    /// name of one of its items (`mode=PP`; a number is read as a number first).
    pub fn parse_value(&self, text: &str) -> Result<Value, String> {
        let parsed = Value::parse(self.ty, text);
        if parsed.is_ok() || self.items.is_empty() {
            return parsed;
        }
        match self.items.iter().find(|(name, _)| name == text.trim()) {
            Some((_, v)) => Ok(Value::Integer(*v)),
            None => {
                let items: Vec<String> = self.items.iter().map(|(n, v)| format!("{n} = {v}")).collect();
                Err(format!("'{}' is neither an integer nor an item ({})", text.trim(), items.join(", ")))
            }
        }
    }

    /// Why no fmi2Set* may ever touch this variable (FMI 2.0 §2.2.7 and the Co-Simulation state
    /// table): a constant, a calculated parameter, the independent variable, or a variable the FMU
    /// computes (`initial="calculated"`, the default for outputs and locals). `None`: settable in
    /// some state (parameters and exact/approx start values before initialization, inputs).
    pub fn never_settable(&self) -> Option<&'static str> {
        if self.variability == Variability::Constant {
            return Some("a constant");
        }
        match self.causality {
            Causality::Input => None,
            Causality::CalculatedParameter => match self.initial.unwrap_or(Initial::Calculated) {
                Initial::Approx => None, // a start guess for the FMU's own iteration
                _ => Some("a calculatedParameter, computed by the FMU"),
            },
            Causality::Independent => Some("the independent variable (time)"),
            Causality::Parameter => None,
            Causality::Output | Causality::Local => match self.initial.unwrap_or(Initial::Calculated) {
                Initial::Exact | Initial::Approx => None,
                Initial::Calculated => Some(if self.causality == Causality::Output {
                    "an output computed by the FMU (initial=\"calculated\")"
                } else {
                    "a local variable computed by the FMU (initial=\"calculated\")"
                }),
            },
        }
    }
}

/// `DefaultExperiment`; every field is optional in FMI 2.0.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct DefaultExperiment {
    pub start_time: Option<f64>,
    pub stop_time: Option<f64>,
    pub tolerance: Option<f64>,
    pub step_size: Option<f64>,
}

/// The `CoSimulation` capability flags.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Capabilities {
    pub needs_execution_tool: bool,
    pub can_handle_variable_communication_step_size: bool,
    pub can_interpolate_inputs: bool,
    pub max_output_derivative_order: u32,
    pub can_run_asynchronuously: bool,
    pub can_be_instantiated_only_once_per_process: bool,
    pub can_not_use_memory_management_functions: bool,
    pub can_get_and_set_fmu_state: bool,
    pub can_serialize_fmu_state: bool,
    pub provides_directional_derivative: bool,
}

/// The parsed model description of an FMI 2.0 Co-Simulation FMU.
#[derive(Debug, Clone)]
pub struct ModelInfo {
    pub model_name: String,
    pub model_identifier: String,
    pub guid: String,
    pub description: Option<String>,
    pub generation_tool: Option<String>,
    pub variables: Vec<Variable>,
    pub default_experiment: DefaultExperiment,
    pub capabilities: Capabilities,
    /// For each output (index into `variables`), the variables it depends on (indices into
    /// `variables`); `None` = not declared = depends on everything (FMI 2.0 rule).
    pub output_dependencies: Vec<(usize, Option<Vec<usize>>)>,
    by_name: HashMap<String, usize>,
}

fn bad(path: &Path, reason: impl Into<String>) -> CosimError {
    CosimError::BadModelDescription { path: path.to_owned(), reason: reason.into() }
}

fn parse_opt_f64(path: &Path, what: &str, s: &Option<String>) -> Result<Option<f64>, CosimError> {
    match s {
        None => Ok(None),
        Some(text) => match text.trim().parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(Some(v)),
            _ => Err(bad(path, format!("{what}=\"{text}\" is not a finite number"))),
        },
    }
}

impl ModelInfo {
    /// Parses `modelDescription.xml` (`path` is used in error messages and to read the file).
    pub fn from_file(path: &Path) -> Result<ModelInfo, CosimError> {
        let text = std::fs::read_to_string(path).map_err(|e| CosimError::Io { path: path.to_owned(), cause: e })?;
        Self::from_xml(&text, path)
    }

    /// Parses the text of a `modelDescription.xml`; `origin` names it in errors.
    pub fn from_xml(text: &str, origin: &Path) -> Result<ModelInfo, CosimError> {
        let desc = md::ModelDescription::from_string(text).map_err(|e| bad(origin, e.to_string()))?;
        let Some(cs) = &desc.coSimulation else {
            return Err(CosimError::NotCoSimulation { path: origin.to_owned(), model: desc.modelName });
        };
        if cs.modelIdentifier.trim().is_empty() {
            return Err(bad(origin, "empty modelIdentifier"));
        }
        // It names the binary (binaries/linux64/<id>.so) and prefixes the C functions (FMI 2.0
        // §2.2.1): a C identifier. Anything else, e.g. "../x", would point outside the FMU.
        let id = &cs.modelIdentifier;
        let c_identifier = id.chars().next().is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
            && id.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
        if !c_identifier {
            return Err(bad(
                origin,
                format!("modelIdentifier \"{id}\" is not a C identifier ([A-Za-z_][A-Za-z0-9_]*)"),
            ));
        }
        let mut variables = Vec::with_capacity(desc.modelVariables.len());
        let mut by_name = HashMap::with_capacity(desc.modelVariables.len());
        for (i, sv) in desc.modelVariables.iter().enumerate() {
            let (ty, start, unit) = match &sv.variableType {
                md::VariableType::Real { start, unit, .. } => (VarType::Real, start, unit.clone()),
                md::VariableType::Integer { start, .. } => (VarType::Integer, start, None),
                md::VariableType::Boolean { start, .. } => (VarType::Boolean, start, None),
                md::VariableType::String { start, .. } => (VarType::String, start, None),
                md::VariableType::Enumeration { start, .. } => (VarType::Enumeration, start, None),
            };
            let items = match &sv.variableType {
                md::VariableType::Enumeration { declaredType, .. } => desc
                    .typeDefinitions
                    .iter()
                    .find_map(|t| match t {
                        md::SimpleType::Enumeration { name, items, .. } if name == declaredType => {
                            Some(items.iter().map(|i| (i.name.clone(), i.value)).collect())
                        }
                        _ => None,
                    })
                    .unwrap_or_default(),
                _ => Vec::new(),
            };
            let start = match start {
                None => None,
                Some(s) => Some(
                    Value::parse(ty, s).map_err(|e| bad(origin, format!("variable '{}': start value {e}", sv.name)))?,
                ),
            };
            if by_name.insert(sv.name.clone(), i).is_some() {
                return Err(bad(origin, format!("variable name '{}' is used twice", sv.name)));
            }
            variables.push(Variable {
                name: sv.name.clone(),
                vr: sv.valueReference,
                ty,
                causality: sv.causality,
                variability: sv.variability,
                initial: sv.initial,
                start,
                unit,
                description: sv.description.clone(),
                items,
            });
        }
        let n = variables.len();
        let index = |one_based: u32| -> Result<usize, CosimError> {
            match (one_based as usize).checked_sub(1) {
                Some(i) if i < n => Ok(i),
                _ => Err(bad(
                    origin,
                    format!("ModelStructure refers to variable index {one_based}, but there are {n} variables"),
                )),
            }
        };
        let mut output_dependencies = Vec::with_capacity(desc.outputs.len());
        for u in &desc.outputs {
            let deps = match &u.dependencies {
                None => None,
                Some(d) => Some(d.iter().map(|&j| index(j)).collect::<Result<Vec<_>, _>>()?),
            };
            output_dependencies.push((index(u.index)?, deps));
        }
        let de = desc.defaultExperiment.as_ref();
        let default_experiment = match de {
            None => DefaultExperiment::default(),
            Some(d) => DefaultExperiment {
                start_time: parse_opt_f64(origin, "startTime", &d.startTime)?,
                stop_time: parse_opt_f64(origin, "stopTime", &d.stopTime)?,
                tolerance: parse_opt_f64(origin, "tolerance", &d.tolerance)?,
                step_size: parse_opt_f64(origin, "stepSize", &d.stepSize)?,
            },
        };
        let capabilities = Capabilities {
            needs_execution_tool: cs.needsExecutionTool,
            can_handle_variable_communication_step_size: cs.canHandleVariableCommunicationStepSize,
            can_interpolate_inputs: cs.canInterpolateInputs,
            max_output_derivative_order: cs.maxOutputDerivativeOrder,
            can_run_asynchronuously: cs.canRunAsynchronuously,
            can_be_instantiated_only_once_per_process: cs.canBeInstantiatedOnlyOncePerProcess,
            can_not_use_memory_management_functions: cs.canNotUseMemoryManagementFunctions,
            can_get_and_set_fmu_state: cs.canGetAndSetFMUstate,
            can_serialize_fmu_state: cs.canSerializeFMUstate,
            provides_directional_derivative: cs.providesDirectionalDerivative,
        };
        Ok(ModelInfo {
            model_name: desc.modelName.clone(),
            model_identifier: cs.modelIdentifier.clone(),
            guid: desc.guid.clone(),
            description: desc.description.clone(),
            generation_tool: desc.generationTool.clone(),
            variables,
            default_experiment,
            capabilities,
            output_dependencies,
            by_name,
        })
    }

    /// The index (into `variables`) of the variable called `name`.
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.by_name.get(name).copied()
    }

    pub fn variable(&self, name: &str) -> Option<&Variable> {
        self.index_of(name).map(|i| &self.variables[i])
    }

    /// Like [`variable`](Self::variable), with an error that lists what the FMU does have.
    pub fn find(&self, name: &str) -> Result<&Variable, CosimError> {
        self.variable(name).ok_or_else(|| CosimError::UnknownVariable {
            fmu: self.model_identifier.clone(),
            name: name.to_owned(),
            hint: self.names_hint(),
        })
    }

    /// "inputs: r, y; outputs: u; parameters: Kp, …" (for error messages).
    pub fn names_hint(&self) -> String {
        let group = |c: Causality| -> Vec<&str> {
            self.variables.iter().filter(|v| v.causality == c).map(|v| v.name.as_str()).collect()
        };
        let mut parts = Vec::new();
        for (label, c) in
            [("inputs", Causality::Input), ("outputs", Causality::Output), ("parameters", Causality::Parameter)]
        {
            let names = group(c);
            if !names.is_empty() {
                let shown: Vec<&str> = names.iter().take(12).copied().collect();
                let more = if names.len() > shown.len() { ", …" } else { "" };
                parts.push(format!("{label}: {}{more}", shown.join(", ")));
            }
        }
        if parts.is_empty() {
            "the FMU declares no inputs, outputs or parameters".to_owned()
        } else {
            parts.join("; ")
        }
    }

    /// Whether output `output` (index into `variables`) depends directly on variable `input`
    /// (index), per ModelStructure. Undeclared = depends (the FMI 2.0 default).
    pub fn output_depends_on(&self, output: usize, input: usize) -> bool {
        match self.output_dependencies.iter().find(|(o, _)| *o == output) {
            None => true,
            Some((_, None)) => true,
            Some((_, Some(deps))) => deps.contains(&input),
        }
    }

    /// Whether any output depends directly on `input` (index into `variables`).
    pub fn has_feedthrough_from(&self, input: usize) -> bool {
        let outputs: Vec<usize> = self
            .variables
            .iter()
            .enumerate()
            .filter(|(_, v)| v.causality == Causality::Output)
            .map(|(i, _)| i)
            .collect();
        outputs.iter().any(|&o| self.output_depends_on(o, input))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn var(causality: Causality, variability: Variability, initial: Option<Initial>) -> Variable {
        let (name, vr, ty) = ("x".to_owned(), 0, VarType::Real);
        Variable {
            name,
            vr,
            ty,
            causality,
            variability,
            initial,
            start: None,
            unit: None,
            description: None,
            items: Vec::new(),
        }
    }

    /// An Enumeration is set by number or by item name, the items read from its declared type.
    #[test]
    fn an_enumeration_takes_its_item_names() {
        let path = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/modelDescription/EpaController.xml"));
        let info = ModelInfo::from_file(path).unwrap();
        let mode = info.variable("mode").unwrap();
        assert_eq!(mode.ty, VarType::Enumeration);
        assert_eq!(mode.parse_value("NGIDZ"), Ok(Value::Integer(2)));
        assert_eq!(mode.parse_value(" PP "), Ok(Value::Integer(1)));
        assert_eq!(mode.parse_value("3"), Ok(Value::Integer(3)));
        let e = mode.parse_value("ffidz").unwrap_err();
        assert_eq!(e, "'ffidz' is neither an integer nor an item (PP = 1, NGIDZ = 2, FFIDZ = 3)");
        let lc = info.variable("lc").unwrap();
        assert!(lc.items.is_empty() && lc.parse_value("PP").is_err());
    }

    /// FMI 2.0's table of settable variables, combination by combination.
    #[test]
    fn what_can_never_be_set() {
        use Causality::*;
        use Variability::*;
        let settable = [
            var(Parameter, Fixed, None),
            var(Parameter, Tunable, Some(Initial::Approx)),
            var(Input, Continuous, None),
            var(Output, Discrete, Some(Initial::Exact)),
            var(Local, Continuous, Some(Initial::Approx)),
            var(CalculatedParameter, Fixed, Some(Initial::Approx)),
        ];
        for v in &settable {
            assert_eq!(v.never_settable(), None, "{:?} {:?} {:?}", v.causality, v.variability, v.initial);
        }
        let refused = [
            (var(Output, Discrete, None), "an output"),
            (var(Output, Continuous, Some(Initial::Calculated)), "an output"),
            (var(Local, Discrete, None), "a local variable"),
            (var(CalculatedParameter, Fixed, None), "calculatedParameter"),
            (var(CalculatedParameter, Tunable, Some(Initial::Calculated)), "calculatedParameter"),
            (var(Independent, Continuous, None), "independent"),
            (var(Output, Constant, None), "a constant"),
        ];
        for (v, why) in &refused {
            assert!(v.never_settable().is_some_and(|m| m.contains(why)), "{:?}: {:?}", v.causality, v.never_settable());
        }
    }
}
