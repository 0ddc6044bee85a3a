//! Builds `CValve.fmu`, the C stand-in for a vendor valve FMU that the co-simulation tests put
//! between EpaController and EpaPlant (benches/c_fmu/valve.c, compiled with gcc), into the
//! directory given (default: the current one):
//! `cargo run --release --example c_valve_fmu -- target/fmu`.

#[path = "../benches/c_fmu/mod.rs"]
mod c_fmu;

fn main() {
    let dir = std::env::args().nth(1).unwrap_or_else(|| ".".into());
    match c_fmu::build_fmu(std::path::Path::new(&dir), c_fmu::VALVE) {
        Ok(fmu) => {
            // The compiled .so is packed into the .fmu: the loose copy is not needed.
            let _ = std::fs::remove_file(std::path::Path::new(&dir).join("CValve.so"));
            println!("wrote {}", fmu.display());
        }
        Err(e) => {
            eprintln!("c_valve_fmu: {e}");
            std::process::exit(1);
        }
    }
}
