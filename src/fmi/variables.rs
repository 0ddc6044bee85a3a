//! The variable table: the one place an FMU declares its variables. The XML generator, the
//! documentation page and every argument check of the FFI layer read this table, so value
//! references, names, types, units and start values cannot drift apart.

use serde::{Deserialize, Serialize};

/// FMI 2.0 `causality` (only the kinds our FMUs use).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Causality {
    Parameter,
    CalculatedParameter,
    Input,
    Output,
    Local,
}

/// FMI 2.0 `variability`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Variability {
    Constant,
    Fixed,
    Tunable,
    Discrete,
    Continuous,
}

/// FMI 2.0 `initial`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Initial {
    Exact,
    Approx,
    Calculated,
}

/// A value of one variable. Enumerations are stored (and accessed through fmi2Get/SetInteger) as
/// integers, as FMI 2.0 prescribes.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Value {
    Real(f64),
    Integer(i32),
    Boolean(bool),
}

/// The FMI base type of a variable, with its type-specific attributes.
#[derive(Clone, Debug, PartialEq)]
pub enum Kind {
    Real {
        unit: Option<&'static str>,
        display_unit: Option<&'static str>,
        min: Option<f64>,
        max: Option<f64>,
    },
    Integer {
        min: Option<i32>,
        max: Option<i32>,
    },
    /// An enumeration of a type declared in [`super::ModelInfo::enum_types`].
    Enumeration {
        type_name: &'static str,
    },
    Boolean,
}

impl Kind {
    /// The FMI element name (`Real`, `Integer`, `Enumeration`, `Boolean`).
    pub fn element(&self) -> &'static str {
        match self {
            Kind::Real { .. } => "Real",
            Kind::Integer { .. } => "Integer",
            Kind::Enumeration { .. } => "Enumeration",
            Kind::Boolean => "Boolean",
        }
    }

    /// The fmi2Get/Set function family that accesses this kind.
    pub fn access(&self) -> Access {
        match self {
            Kind::Real { .. } => Access::Real,
            Kind::Integer { .. } | Kind::Enumeration { .. } => Access::Integer,
            Kind::Boolean => Access::Boolean,
        }
    }
}

/// Which fmi2Get/Set family a call uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Access {
    Real,
    Integer,
    Boolean,
    String,
}

impl Access {
    pub fn name(self) -> &'static str {
        match self {
            Access::Real => "Real",
            Access::Integer => "Integer",
            Access::Boolean => "Boolean",
            Access::String => "String",
        }
    }
}

/// What an output or calculated parameter depends on (ModelStructure).
#[derive(Clone, Debug, PartialEq)]
pub enum Deps {
    /// Every input and parameter (the `dependencies` attribute is omitted for initial unknowns).
    All,
    /// Every parameter, no input.
    Parameters,
    /// Exactly these value references (inputs and/or parameters); empty = none.
    Only(Vec<u32>),
}

/// One scalar variable.
#[derive(Clone, Debug, PartialEq)]
pub struct Variable {
    pub name: String,
    pub vr: u32,
    pub kind: Kind,
    pub causality: Causality,
    pub variability: Variability,
    pub initial: Option<Initial>,
    /// Start value; `None` for calculated variables (the slot starts at zero).
    pub start: Option<Value>,
    pub description: String,
    /// For outputs and calculated parameters: what they depend on.
    pub deps: Deps,
}

impl Variable {
    fn new(vr: u32, name: impl Into<String>, kind: Kind, causality: Causality, description: impl Into<String>) -> Self {
        let (variability, initial) = match causality {
            Causality::Parameter => (Variability::Fixed, Some(Initial::Exact)),
            Causality::CalculatedParameter => (Variability::Fixed, Some(Initial::Calculated)),
            Causality::Input => (Variability::Continuous, None),
            Causality::Output => (Variability::Discrete, Some(Initial::Calculated)),
            Causality::Local => (Variability::Discrete, Some(Initial::Calculated)),
        };
        Variable {
            name: name.into(),
            vr,
            kind,
            causality,
            variability,
            initial,
            start: None,
            description: description.into(),
            deps: Deps::All,
        }
    }

    fn real_kind(unit: Option<&'static str>) -> Kind {
        let display_unit = if unit == Some("m") { Some("mm") } else { None };
        Kind::Real { unit, display_unit, min: None, max: None }
    }

    /// A fixed Real parameter with a start value (`unit` None = dimensionless).
    pub fn parameter(
        vr: u32,
        name: impl Into<String>,
        start: f64,
        unit: Option<&'static str>,
        description: impl Into<String>,
    ) -> Self {
        let mut v = Self::new(vr, name, Self::real_kind(unit), Causality::Parameter, description);
        v.start = Some(Value::Real(start));
        v
    }

    /// A fixed Integer parameter.
    pub fn integer_parameter(
        vr: u32,
        name: impl Into<String>,
        start: i32,
        min: i32,
        max: i32,
        description: impl Into<String>,
    ) -> Self {
        let mut v =
            Self::new(vr, name, Kind::Integer { min: Some(min), max: Some(max) }, Causality::Parameter, description);
        v.start = Some(Value::Integer(start));
        v
    }

    /// A fixed Enumeration parameter of a declared type.
    pub fn enum_parameter(
        vr: u32,
        name: impl Into<String>,
        type_name: &'static str,
        start: i32,
        description: impl Into<String>,
    ) -> Self {
        let mut v = Self::new(vr, name, Kind::Enumeration { type_name }, Causality::Parameter, description);
        v.start = Some(Value::Integer(start));
        v
    }

    /// A Real input (held constant over a communication step).
    pub fn input(
        vr: u32,
        name: impl Into<String>,
        start: f64,
        unit: Option<&'static str>,
        description: impl Into<String>,
    ) -> Self {
        let mut v = Self::new(vr, name, Self::real_kind(unit), Causality::Input, description);
        v.start = Some(Value::Real(start));
        v
    }

    /// A Real discrete output computed by the model.
    pub fn output(
        vr: u32,
        name: impl Into<String>,
        unit: Option<&'static str>,
        deps: Deps,
        description: impl Into<String>,
    ) -> Self {
        let mut v = Self::new(vr, name, Self::real_kind(unit), Causality::Output, description);
        v.deps = deps;
        v
    }

    /// A Real parameter computed at initialisation from other parameters.
    pub fn calculated(
        vr: u32,
        name: impl Into<String>,
        unit: Option<&'static str>,
        deps: Deps,
        description: impl Into<String>,
    ) -> Self {
        let mut v = Self::new(vr, name, Self::real_kind(unit), Causality::CalculatedParameter, description);
        v.deps = deps;
        v
    }

    /// Inclusive bounds for a Real variable (written to the XML, enforced on fmi2SetReal).
    pub fn range(mut self, lo: Option<f64>, hi: Option<f64>) -> Self {
        if let Kind::Real { min, max, .. } = &mut self.kind {
            *min = lo;
            *max = hi;
        }
        self
    }

    /// Whether the host may set this variable at all (parameters and inputs).
    pub fn is_settable(&self) -> bool {
        matches!(self.causality, Causality::Parameter | Causality::Input) && self.variability != Variability::Constant
    }

    /// Check a value the host wants to set against the variable's type-level constraints.
    /// Returns a reason naming the variable on failure.
    pub fn check_value(&self, value: Value, enum_items: &[i32]) -> Result<(), String> {
        match (&self.kind, value) {
            (Kind::Real { min, max, .. }, Value::Real(x)) => {
                if !x.is_finite() {
                    return Err(format!("{} must be finite (got {x})", self.name));
                }
                if let Some(lo) = min {
                    if x < *lo {
                        return Err(format!("{} = {x} is below its minimum {lo}", self.name));
                    }
                }
                if let Some(hi) = max {
                    if x > *hi {
                        return Err(format!("{} = {x} is above its maximum {hi}", self.name));
                    }
                }
                Ok(())
            }
            (Kind::Integer { min, max }, Value::Integer(i)) => {
                if let Some(lo) = min {
                    if i < *lo {
                        return Err(format!("{} = {i} is below its minimum {lo}", self.name));
                    }
                }
                if let Some(hi) = max {
                    if i > *hi {
                        return Err(format!("{} = {i} is above its maximum {hi}", self.name));
                    }
                }
                Ok(())
            }
            (Kind::Enumeration { type_name }, Value::Integer(i)) => {
                if enum_items.contains(&i) {
                    Ok(())
                } else {
                    Err(format!(
                        "{} = {i} is not an item of enumeration {type_name} (items: {enum_items:?})",
                        self.name
                    ))
                }
            }
            (Kind::Boolean, Value::Boolean(_)) => Ok(()),
            (k, v) => Err(format!("{} is {}, cannot take {v:?}", self.name, k.element())),
        }
    }
}

/// The values of all variables of one instance, indexed by value reference (dense VRs: the table
/// checker insists on small VRs). Part of the FMU state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Values {
    slots: Vec<Option<Value>>,
}

impl Values {
    /// Start values of a table (calculated variables start at zero / false).
    pub fn from_table(vars: &[Variable]) -> Self {
        let n = vars.iter().map(|v| v.vr as usize + 1).max().unwrap_or(0);
        let mut slots = vec![None; n];
        for v in vars {
            slots[v.vr as usize] = Some(v.start.unwrap_or(match v.kind {
                Kind::Real { .. } => Value::Real(0.0),
                Kind::Integer { .. } | Kind::Enumeration { .. } => Value::Integer(0),
                Kind::Boolean => Value::Boolean(false),
            }));
        }
        Values { slots }
    }

    pub fn get(&self, vr: u32) -> Option<Value> {
        self.slots.get(vr as usize).copied().flatten()
    }

    /// The Real at `vr`, if it is one (read in place, see [`Values::real`]).
    #[inline]
    pub fn real_at(&self, vr: u32) -> Option<f64> {
        match self.slots.get(vr as usize) {
            Some(Some(Value::Real(x))) => Some(*x),
            _ => None,
        }
    }

    /// Store a value (the caller has checked the VR and type).
    pub fn put(&mut self, vr: u32, value: Value) {
        if let Some(slot) = self.slots.get_mut(vr as usize) {
            *slot = Some(value);
        }
    }

    /// The Real at `vr`. A VR that is not a Real is a bug in the model file (caught by its unit
    /// tests; at run time the panic is caught at the FMI boundary and reported as fmi2Error).
    /// Reads the slot in place (tag and value only): copying the whole slot out, padding
    /// included, would make the read wait for the store of a just-set input to retire.
    #[inline]
    pub fn real(&self, vr: u32) -> f64 {
        match self.slots.get(vr as usize) {
            Some(Some(Value::Real(x))) => *x,
            _ => self.wrong_type(vr, "a Real"),
        }
    }

    /// The Integer or Enumeration at `vr` (see [`Values::real`] on bugs).
    #[inline]
    pub fn integer(&self, vr: u32) -> i32 {
        match self.slots.get(vr as usize) {
            Some(Some(Value::Integer(i))) => *i,
            _ => self.wrong_type(vr, "an Integer"),
        }
    }

    #[cold]
    #[inline(never)]
    fn wrong_type(&self, vr: u32, what: &str) -> ! {
        panic!("model bug: vr {vr} is not {what} ({:?})", self.get(vr))
    }

    /// `n` consecutive Reals starting at `vr` (an array such as `a[1..n]`).
    pub fn reals(&self, vr: u32, n: usize) -> Vec<f64> {
        (0..n as u32).map(|i| self.real(vr + i)).collect()
    }

    /// Same slots with the same value types (a deserialised state fits this table).
    pub fn layout_matches(&self, other: &Values) -> bool {
        self.slots.len() == other.slots.len()
            && self.slots.iter().zip(&other.slots).all(|(a, b)| match (a, b) {
                (None, None) => true,
                (Some(a), Some(b)) => std::mem::discriminant(a) == std::mem::discriminant(b),
                _ => false,
            })
    }

    pub fn set_real(&mut self, vr: u32, x: f64) {
        self.put(vr, Value::Real(x));
    }
}

/// Check a table for the mistakes a model author can make: duplicate or huge VRs, duplicate names,
/// missing start values, settable calculated variables, undeclared enumeration types or units.
pub fn check_table(vars: &[Variable], enum_types: &[super::EnumType], units: &[&str]) -> Result<(), String> {
    let mut seen_vr = std::collections::BTreeSet::new();
    let mut seen_name = std::collections::BTreeSet::new();
    for v in vars {
        if v.vr >= 4096 {
            return Err(format!("{}: value reference {} too large (keep VRs dense, < 4096)", v.name, v.vr));
        }
        if !seen_vr.insert(v.vr) {
            return Err(format!("{}: duplicate value reference {}", v.name, v.vr));
        }
        if !seen_name.insert(v.name.clone()) {
            return Err(format!("duplicate variable name {}", v.name));
        }
        if v.description.trim().is_empty() {
            return Err(format!("{}: no description", v.name));
        }
        if let Kind::Real { min, max, .. } = &v.kind {
            // The per-step fast path relies on well-formed bounds (a NaN bound would refuse
            // every value there and be ignored by the full check).
            if min.is_some_and(f64::is_nan) || max.is_some_and(f64::is_nan) {
                return Err(format!("{}: a NaN min/max", v.name));
            }
            if let (Some(lo), Some(hi)) = (min, max) {
                if lo > hi {
                    return Err(format!("{}: min {lo} > max {hi}", v.name));
                }
            }
        }
        if v.causality == Causality::Parameter && v.variability == Variability::Tunable {
            // A value set between steps would be stored but never rebuild the model.
            return Err(format!(
                "{}: tunable parameters are not supported (the model is built at initialisation)",
                v.name
            ));
        }
        let needs_start =
            matches!(v.initial, Some(Initial::Exact | Initial::Approx)) || v.causality == Causality::Input;
        if needs_start != v.start.is_some() {
            return Err(format!(
                "{}: start value {} but initial = {:?}",
                v.name,
                if v.start.is_some() { "given" } else { "missing" },
                v.initial
            ));
        }
        match &v.kind {
            Kind::Enumeration { type_name } => {
                let Some(t) = enum_types.iter().find(|t| t.name == *type_name) else {
                    return Err(format!("{}: enumeration type {type_name} is not declared", v.name));
                };
                if let Some(Value::Integer(s)) = v.start {
                    if !t.items.iter().any(|i| i.value == s) {
                        return Err(format!("{}: start {s} is not an item of {type_name}", v.name));
                    }
                }
            }
            Kind::Real { unit: Some(u), .. } if !units.contains(u) => {
                return Err(format!("{}: unit {u} is not in the unit definitions", v.name));
            }
            _ => {}
        }
        if let Some(s) = v.start {
            let items: Vec<i32> = match &v.kind {
                Kind::Enumeration { type_name } => enum_types
                    .iter()
                    .find(|t| t.name == *type_name)
                    .map(|t| t.items.iter().map(|i| i.value).collect())
                    .unwrap_or_default(),
                _ => Vec::new(),
            };
            v.check_value(s, &items).map_err(|e| format!("start value: {e}"))?;
        }
        if let Deps::Only(list) = &v.deps {
            for d in list {
                if !vars.iter().any(|o| o.vr == *d && o.is_settable()) {
                    return Err(format!("{}: depends on vr {d}, which is not an input or parameter", v.name));
                }
            }
        }
    }
    Ok(())
}
