//! The thin DAQ host (`epa daq`): runs the same controller FMU that ran in co-simulation at a fixed
//! period against an I/O backend — the virtual rig in process, or a DAQ endpoint over UDP — with a
//! watchdog that puts the valve to null on any doubt, and records the run as DESIGN.md §5 CSV.
//!
//! Parts: [`protocol`] (the wire format, documented byte by byte), [`backend`] (the I/O trait and
//! the in-process simulation), [`udp`] (the UDP client), [`server`] (the virtual rig as a UDP
//! endpoint with fault injection: `epa rig-server`), [`watchdog`] (safety), [`timing`] (pacing
//! and statistics), [`recorder`] (CSV), [`profile`] (the reference), [`controller`] (the
//! controller trait), [`host`] (the loop).

pub mod backend;
pub mod controller;
pub mod fmu;
pub mod host;
pub mod plant;
pub mod profile;
pub mod protocol;
pub mod recorder;
pub mod server;
pub mod timing;
pub mod udp;
pub mod watchdog;

pub use backend::{Backend, Command, Sample, SimBackend};
pub use controller::{FnController, LoopController};
pub use fmu::FmuController;
pub use host::{run, FaultEvent, HostConfig, OnFault, RunReport};
pub use profile::Profile;
pub use recorder::{timing_path, Recorder};
pub use server::{Injection, RigServer, ServerConfig, ServerMode, ServerReport};
pub use udp::UdpBackend;
pub use watchdog::{most_stale_periods, Fault, SafetyConfig};

#[derive(Debug, thiserror::Error)]
pub enum DaqError {
    /// Bad arguments or input files (the CLI's exit code 2).
    #[error("{0}")]
    Input(String),
    /// The I/O backend failed or refused (exit 1).
    #[error("{0}")]
    Backend(String),
    /// The controller failed to load or step (exit 1).
    #[error("controller: {0}")]
    Controller(String),
    /// Writing the recording or the report failed (exit 1).
    #[error("{0}")]
    Io(String),
}
