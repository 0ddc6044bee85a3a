//! Lookup tables built once per instance from the variable table, so that the per-step
//! fmi2Get/Set calls find a value reference's variable, kind, causality and bounds with one
//! indexed load, neither searching nor allocating.

use super::model::ModelInfo;
use super::state::ModelState;
use super::variables::{Access, Causality, Kind, Variability, Variable};

/// Position in `info.variables` by value reference, the outputs, and enumeration item values.
pub(super) struct Tables {
    /// By value reference: what fmi2Get/Set need to accept a value without touching the
    /// (large) [`Variable`]; `var == NONE` for a VR that is not a variable.
    pub(super) by_vr: Vec<Slot>,
    /// Value references of the outputs (checked for finiteness after every output evaluation).
    pub(super) outputs: Vec<u32>,
    /// Per variable (same order as `info.variables`): its enumeration's item values, else empty.
    pub(super) enum_values: Vec<Vec<i32>>,
}

const NONE: u32 = u32::MAX;

/// The per-VR summary of a variable for the fast path of fmi2Get/Set. Only acceptance is decided
/// from it; whenever it says no, the full checks run and produce the reason.
#[derive(Clone, Copy)]
pub(super) struct Slot {
    var: u32,
    pub(super) access: Access,
    pub(super) causality: Causality,
    /// A parameter or input (may be set before initialisation ends).
    settable: bool,
    /// An input or tunable parameter (may also be set in stepComplete).
    settable_running: bool,
    /// An output, calculated parameter or local: computed by the model, made current on a read.
    pub(super) computed: bool,
    /// A parameter: setting it rebuilds the model.
    pub(super) parameter: bool,
    /// Inclusive bounds of an acceptable Real: the declared min/max narrowed to the finite
    /// range, so `lo <= x && x <= hi` alone also refuses NaN and ±inf (NaN for non-Real kinds,
    /// so that no value passes).
    lo: f64,
    hi: f64,
}

impl Slot {
    const EMPTY: Slot = Slot {
        var: NONE,
        access: Access::String,
        causality: Causality::Local,
        settable: false,
        settable_running: false,
        computed: false,
        parameter: false,
        lo: f64::NAN,
        hi: f64::NAN,
    };

    fn of(index: usize, v: &Variable) -> Slot {
        let (lo, hi) = match v.kind {
            // `m < MIN` is false for NaN: a NaN bound stays NaN and refuses every value.
            Kind::Real { min, max, .. } => (
                min.map_or(f64::MIN, |m| if m < f64::MIN { f64::MIN } else { m }),
                max.map_or(f64::MAX, |m| if m > f64::MAX { f64::MAX } else { m }),
            ),
            _ => (f64::NAN, f64::NAN),
        };
        Slot {
            var: index as u32,
            access: v.kind.access(),
            causality: v.causality,
            settable: v.is_settable(),
            settable_running: v.is_settable()
                && (v.causality == Causality::Input || v.variability == Variability::Tunable),
            computed: is_computed(v.causality),
            parameter: v.causality == Causality::Parameter,
            lo,
            hi,
        }
    }

    /// Surely acceptable for fmi2SetReal in `state` (false = let the full checks decide): the
    /// variable may be set now, and `x` is a finite Real within its bounds (see `lo`, `hi`).
    #[inline]
    pub(super) fn accepts_real(&self, state: ModelState, x: f64) -> bool {
        let now = match state {
            ModelState::Instantiated | ModelState::InitializationMode => self.settable,
            ModelState::StepComplete => self.settable_running,
            _ => false,
        };
        now && x >= self.lo && x <= self.hi
    }
}

impl Tables {
    pub(super) fn new(info: &ModelInfo) -> Self {
        let n = info.variables.iter().map(|v| v.vr as usize + 1).max().unwrap_or(0);
        let mut by_vr = vec![Slot::EMPTY; n];
        for (i, v) in info.variables.iter().enumerate() {
            by_vr[v.vr as usize] = Slot::of(i, v);
        }
        let outputs = info.variables.iter().filter(|v| v.causality == Causality::Output).map(|v| v.vr).collect();
        let enum_values = info
            .variables
            .iter()
            .map(|v| match &v.kind {
                Kind::Enumeration { type_name } => info.enum_items(type_name),
                _ => Vec::new(),
            })
            .collect();
        Tables { by_vr, outputs, enum_values }
    }

    pub(super) fn index(&self, vr: u32) -> Option<usize> {
        self.slot(vr).map(|s| s.var as usize)
    }

    #[inline]
    pub(super) fn slot(&self, vr: u32) -> Option<&Slot> {
        self.by_vr.get(vr as usize).filter(|s| s.var != NONE)
    }
}

/// Whether the model computes a variable of this causality (its value is made current on a read).
pub(super) fn is_computed(c: Causality) -> bool {
    matches!(c, Causality::Output | Causality::CalculatedParameter | Causality::Local)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn running_input(mut v: Variable) -> Slot {
        v.causality = Causality::Input;
        v.variability = Variability::Discrete;
        Slot::of(0, &v)
    }

    /// The fast path of fmi2SetReal decides acceptance from the slot alone, so a settable
    /// non-Real slot must refuse every Real by its bounds (NaN), not only by its access kind.
    /// (No shipped model has an Integer input today; a future one must not open this door.)
    #[test]
    fn a_settable_integer_or_enumeration_slot_refuses_every_real() {
        let int = running_input(Variable::integer_parameter(0, "n", 0, 0, 5, "an integer"));
        let en = running_input(Variable::enum_parameter(0, "kind", "Kind", 1, "an enumeration"));
        for slot in [int, en] {
            assert!(slot.settable_running, "the slot under test must be settable while running");
            for x in [0.0, 1.0, 3.0, -1.0, f64::MAX] {
                assert!(!slot.accepts_real(ModelState::StepComplete, x), "accepted {x}");
                assert!(!slot.accepts_real(ModelState::InitializationMode, x), "accepted {x}");
            }
        }
        let real = Slot::of(0, &Variable::input(0, "x", 0.0, None, "a real").range(Some(-1.0), Some(1.0)));
        assert!(real.accepts_real(ModelState::StepComplete, 0.5));
        for x in [1.5, -1.5, f64::NAN, f64::INFINITY] {
            assert!(!real.accepts_real(ModelState::StepComplete, x), "accepted {x}");
        }
        assert!(!real.accepts_real(ModelState::Terminated, 0.5));
    }
}
