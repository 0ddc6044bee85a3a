//! Diagnosis speed: a 40 s closed-loop step test at Ts = 0.01 s from the physics rig (with a
//! concealed dead time), the model identified from the rig, all candidates. Target: < 10 s on 2 cores.
//! Plain harness: `cargo bench --bench diagnose`.

use std::time::Instant;

use epa::control::{closed_loop, Controller, ControllerSpec, PoleSpec};
use epa::diagnose::{diagnose, Options};
use epa::ident::{identify, record_closed_loop, Excitation, IdentConfig, PositionHold};
use epa::rig::{Effects, Rig, RigConfig};

fn main() {
    let cfg = RigConfig::default();
    let effects = Effects { dead_time: Some(0.04), ..Effects::none() };
    let n = (40.0 / cfg.ts).round() as usize;
    let mut rig = Rig::new(&cfg, &effects, 1).expect("rig");
    let hold = PositionHold { u_max: cfg.u_max, y_ref: 0.25, ..PositionHold::default() };
    rig.set_position(0.25).unwrap();
    let ex = Excitation::rich(1).samples(n, cfg.ts).unwrap();
    let ident = record_closed_loop(&mut rig, &ex, &hold);
    // The proofs' identification (tests/diagnose_support): na = nb = 3, A fitted freely.
    let id =
        identify(&ident, &IdentConfig { na: 3, nb: 3, integrator: false, ..IdentConfig::default() }).expect("identify");
    let model = id.model_file("bench");
    let spec = ControllerSpec { poles: PoleSpec { zeta: 1.0, wn: 12.0 }, ..ControllerSpec::default() };
    let mut ctrl = Controller::new(&id.model, &spec, cfg.ts).expect("controller");
    let levels = [
        0.25, 0.33, 0.2, 0.3, 0.15, 0.28, 0.36, 0.22, 0.3, 0.18, 0.26, 0.34, 0.24, 0.16, 0.3, 0.2, 0.27, 0.35, 0.21,
        0.29,
    ];
    let r: Vec<f64> = (0..n).map(|k| levels[(k / 200) % levels.len()]).collect();
    let mut rig = Rig::new(&cfg, &effects, 2).expect("rig");
    rig.set_position(r[0]).unwrap();
    let rec = closed_loop(&mut rig, &mut ctrl, &r);
    println!(
        "diagnose bench: {} samples ({:.0} s at Ts = {} s), {} threads",
        rec.len(),
        rec.len() as f64 * cfg.ts,
        cfg.ts,
        rayon::current_num_threads()
    );
    let mut times = vec![];
    for run in 0..3 {
        let t = Instant::now();
        let out = diagnose(&model, &rec, &Options::default(), &|_| {}).expect("diagnosis");
        let dt = t.elapsed().as_secs_f64();
        times.push(dt);
        let found: Vec<&str> = out.diagnosis.findings.iter().map(|f| f.effect.as_str()).collect();
        println!("  run {}: {:.2} s, findings {:?}, {} rejected", run + 1, dt, found, out.diagnosis.rejected.len());
    }
    times.sort_by(f64::total_cmp);
    println!("diagnose 40 s recording, all candidates: median {:.2} s (target < 10 s on 2 cores)", times[1]);
    // Peer in the same run: one 0.5 s-ahead prediction pass of the plain model over the recording
    // (what every candidate evaluation repeats), so the ratio says how many passes a diagnosis costs.
    let plain = epa::model::augmented::AugmentedModel::from_file(&model).expect("model");
    let passes = 20;
    let t = Instant::now();
    for _ in 0..passes {
        std::hint::black_box(plain.predict(&rec.u, &rec.y, 50));
    }
    let pass = t.elapsed().as_secs_f64() / passes as f64;
    println!(
        "peer: one 50-step-ahead prediction pass of the plain model {:.2} ms; diagnosis = {:.0} passes",
        1e3 * pass,
        times[1] / pass
    );
}
