//! The Epa FMUs through the Rust master reproduce the native closed loop sample for sample
//! (DESIGN.md §4 timing). Needs the FMUs: run `./fmu-build/build.sh`, then
//! `cargo test --test cosim_epa -- --ignored` (EPA_FMU_DIR overrides target/fmu).

#[path = "../benches/c_fmu/epa_native.rs"]
mod epa_native;

use std::path::PathBuf;

use approx::assert_abs_diff_eq;
use epa::control::{closed_loop, step_reference};
use epa::cosim::{Fmu, Master, MasterConfig, Scheme, Signal};

fn fmu_dir() -> PathBuf {
    std::env::var_os("EPA_FMU_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target").join("fmu"))
}

#[test]
#[ignore = "needs target/fmu/EpaController.fmu and EpaPlant.fmu from ./fmu-build/build.sh"]
fn epa_loop_through_fmi_matches_the_native_loop() {
    let dir = fmu_dir();
    let ctrl = Fmu::load(dir.join("EpaController.fmu")).unwrap();
    let plant = Fmu::load(dir.join("EpaPlant.fmu")).unwrap();
    let (mut native_ctrl, mut native_plant) = epa_native::native_pair(ctrl.info(), plant.info()).unwrap();
    let ts = native_ctrl.ts();

    let (d, t_step, stop) = (0.1, 0.5, 3.0);
    let cfg = MasterConfig {
        connections: vec![
            "EpaPlant.y -> EpaController.y".parse().unwrap(),
            "EpaController.u -> EpaPlant.u".parse().unwrap(),
        ],
        inputs: vec![("EpaController.r".parse().unwrap(), Signal::step(0.0, d, t_step))],
        stop: Some(stop),
        step: Some(ts),
        scheme: Scheme::GaussSeidel,
        ..Default::default()
    };
    let mut m =
        Master::new(vec![ctrl.instantiate("EpaController").unwrap(), plant.instantiate("EpaPlant").unwrap()], &cfg)
            .unwrap();
    assert_eq!(m.columns(), ["time", "r", "u", "y"]);
    let mut rows = Vec::new();
    m.run(|r| rows.push(r.to_vec())).unwrap();

    let r = step_reference(ts, 0.0, d, t_step, stop);
    let native = closed_loop(&mut native_plant, &mut native_ctrl, &r);
    assert_eq!(rows.len(), r.len() + 1);
    let (nu, ny) = (native.u.clone(), native.y.clone());
    for k in 0..r.len() {
        assert_eq!(rows[k][1], r[k], "r at k = {k}");
        assert_abs_diff_eq!(rows[k][3], ny[k], epsilon = 1e-12);
        assert_abs_diff_eq!(rows[k][2], nu[k], epsilon = 1e-9);
    }
    // The loop is live: y moved towards the reference (how close it gets is the design's
    // business, checked where the controller is tested, not here).
    assert!(rows[r.len() - 1][3] > 0.25 * d, "y(end) = {}", rows[r.len() - 1][3]);
}
