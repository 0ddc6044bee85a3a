//! The `epa` command line (DESIGN.md §6). Each verb lives in its own file and only parses
//! arguments, calls the library and prints; the work itself is in `epa::*`.
//! Exit codes: 0 ok, 1 failure, 2 usage or input error.

mod cli;
mod cosim;
mod daq;
mod design;
mod diagnose;
mod experiment;
mod identify;
mod rig;
mod simulate;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(name = "epa", version, about = "Electro-pneumatic positioning toolkit")]
struct Cli {
    #[command(subcommand)]
    verb: Verb,
}

#[derive(Subcommand)]
enum Verb {
    /// The main job: identify on the virtual rig, design, reproduce the paper's comparison and sweep.
    Experiment(experiment::Args),
    /// Identify a Hammerstein model (dead-zone → ARX) from a recording.
    Identify(identify::Args),
    /// Design the pole-placement controller and its compensators for a model.
    Design(design::Args),
    /// Free-run or k-step-ahead prediction of a recording's y from its u.
    Simulate(simulate::Args),
    /// Find the physics a model misses, from a recording that disagrees with it.
    ///
    /// Best from a closed-loop step test over many moves of both directions and sizes, under a
    /// brisk design: e.g. `epa design --mode PP --zeta 1 --wn 20` and
    /// `epa rig --kind steps --controller … --steps random` (README, "When the rig disagrees with
    /// the model"). A slow, calm loop hardly shows a delay; a single sine cannot tell a dead time
    /// from a softer air spring.
    Diagnose(diagnose::Args),
    /// Record an experiment from the virtual rig to CSV.
    Rig(rig::Args),
    /// Co-simulate FMI 2.0 CS FMUs with a fixed-step master (Gauss-Seidel or Jacobi).
    Cosim(cosim::Args),
    /// Run the controller FMU against an I/O backend in real time (the DAQ host).
    Daq(daq::Args),
    /// Serve the virtual rig as a UDP DAQ endpoint (for tests and demos).
    RigServer(daq::ServerArgs),
}

/// Exit code of a run ended by Ctrl-C or SIGTERM (the shell's 128 + SIGINT).
const INTERRUPTED: i32 = 130;

fn main() {
    // `epa … | head` closes stdout early: end quietly on SIGPIPE as Unix tools do, instead of a
    // panic (with backtrace) in println! when Rust's default ignores the signal.
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of one signal before any thread is started.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = Cli::parse(); // clap exits with 2 on usage errors
    if !matches!(cli.verb, Verb::Daq(_) | Verb::RigServer(_)) {
        // The DAQ host has its own handler (it nulls the valve first). Elsewhere Ctrl-C/SIGTERM
        // ends the run at once, without the half-written outputs a signal would otherwise leave.
        let _ = ctrlc::set_handler(|| {
            epa::fsio::remove_temporaries_and_exit(INTERRUPTED, || {
                eprintln!("epa: interrupted; outputs not yet complete were not written")
            })
        });
    }
    let result = match cli.verb {
        Verb::Experiment(a) => experiment::run(a),
        Verb::Identify(a) => identify::run(a),
        Verb::Design(a) => design::run(a),
        Verb::Simulate(a) => simulate::run(a),
        Verb::Diagnose(a) => diagnose::run(a),
        Verb::Rig(a) => rig::run(a),
        Verb::Cosim(a) => cosim::run(a),
        Verb::Daq(a) => daq::run(a),
        Verb::RigServer(a) => daq::serve(a),
    };
    if let Err(e) = result {
        eprintln!("epa: {e:#}");
        std::process::exit(e.exit_code());
    }
}
