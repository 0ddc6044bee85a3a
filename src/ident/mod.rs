//! Identification of the Hammerstein model (dead-zone → ARX) from a recording (DESIGN.md §2).
//!
//! - [`rls`]: recursive least squares with forgetting (and batch least squares, its reference);
//! - [`pso`]: seeded, reproducible, bounds-aware particle swarm optimisation;
//! - [`excitation`]: the paper's multisine (our reading of its eq. 1), a richer multisine + random
//!   steps, and the weak position feedback that keeps the piston inside the stroke;
//! - [`separable`]: the per-candidate least squares that makes PSO over the dead-zone cheap;
//! - [`procedure`]: the identification itself (the paper's split: PSO for the dead-zone, ARX by least
//!   squares for each candidate, a final RLS pass), with end-stop rejection and a validation split;
//! - [`fit`]: NRMSE fit (MATLAB `compare` convention) and free run from measured initial conditions.

pub mod excitation;
pub mod fit;
pub mod procedure;
pub mod pso;
pub mod rls;
pub mod separable;

pub use excitation::{record_closed_loop, Excitation, Multisine, PositionHold, RandomSteps, Tone};
pub use fit::{free_run_from, nrmse_fit, nrmse_fit_all};
pub use procedure::{
    identify, identify_signals, DeadZoneBounds, EndStops, IdentConfig, Identification, PredictionCost,
};
pub use pso::{minimise, Boundary, PsoConfig, PsoResult};
pub use rls::{lstsq, Rls};

/// Why identification could not be done.
#[derive(Debug, thiserror::Error)]
pub enum IdentError {
    /// The data cannot give a model (no excitation, no motion, too short, all at the end stops…).
    #[error("{0}")]
    Data(String),
    /// A setting is out of range.
    #[error("invalid setting: {0}")]
    Config(String),
    /// A numerical step failed on data that looked usable.
    #[error("numerical failure: {0}")]
    Numerical(String),
}

impl IdentError {
    /// Whether the cause is the input (data or settings) rather than the method: the CLI's exit 2.
    pub fn is_input(&self) -> bool {
        matches!(self, IdentError::Data(_) | IdentError::Config(_))
    }
}
