//! The FMI 2.0 Co-Simulation state machine (standard §4.2.4), as far as a synchronous slave that
//! never discards a step can reach it.

use serde::{Deserialize, Serialize};

/// The states of one instance.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum ModelState {
    Instantiated,
    InitializationMode,
    StepComplete,
    Terminated,
    /// A call returned fmi2Error: only getters (for diagnosis), fmi2SetFMUstate (to restart
    /// from a stored state), fmi2Reset and fmi2FreeInstance are allowed.
    Error,
    /// Only fmi2FreeInstance.
    Fatal,
}

/// The calls whose legality depends on the state.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Call {
    SetDebugLogging,
    SetupExperiment,
    EnterInitializationMode,
    ExitInitializationMode,
    Terminate,
    Reset,
    Get,
    Set,
    GetFmuState,
    SetFmuState,
    FreeFmuState,
    SerializeFmuState,
    DirectionalDerivative,
    SetRealInputDerivatives,
    GetRealOutputDerivatives,
    DoStep,
    CancelStep,
    GetStatus,
}

impl ModelState {
    /// Whether `call` may be made in this state (fmi2Set* additionally depends on the variable:
    /// see [`crate::fmi::instance`]).
    pub fn allows(self, call: Call) -> bool {
        use Call::*;
        use ModelState::*;
        match self {
            Fatal => false,
            Instantiated => matches!(
                call,
                SetDebugLogging
                    | SetupExperiment
                    | EnterInitializationMode
                    | Reset
                    | Set
                    | GetFmuState
                    | SetFmuState
                    | FreeFmuState
                    | SerializeFmuState
                    | SetRealInputDerivatives
            ),
            InitializationMode => matches!(
                call,
                SetDebugLogging
                    | ExitInitializationMode
                    | Reset
                    | Get
                    | Set
                    | GetFmuState
                    | SetFmuState
                    | FreeFmuState
                    | SerializeFmuState
                    | DirectionalDerivative
                    | SetRealInputDerivatives
            ),
            StepComplete => matches!(
                call,
                SetDebugLogging
                    | Terminate
                    | Reset
                    | Get
                    | Set
                    | GetFmuState
                    | SetFmuState
                    | FreeFmuState
                    | SerializeFmuState
                    | DirectionalDerivative
                    | SetRealInputDerivatives
                    | GetRealOutputDerivatives
                    | DoStep
                    | GetStatus
            ),
            Terminated => matches!(
                call,
                SetDebugLogging
                    | Reset
                    | Get
                    | GetFmuState
                    | SetFmuState
                    | FreeFmuState
                    | SerializeFmuState
                    | DirectionalDerivative
                    | GetRealOutputDerivatives
                    | GetStatus
            ),
            Error => matches!(
                call,
                SetDebugLogging
                    | Reset
                    | Get
                    | GetFmuState
                    | SetFmuState
                    | FreeFmuState
                    | SerializeFmuState
                    | DirectionalDerivative
                    | GetRealOutputDerivatives
            ),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            ModelState::Instantiated => "instantiated",
            ModelState::InitializationMode => "initializationMode",
            ModelState::StepComplete => "stepComplete",
            ModelState::Terminated => "terminated",
            ModelState::Error => "error",
            ModelState::Fatal => "fatal",
        }
    }
}
