//! Identification speed: 60 s recordings at Ts = 0.01 s (a synthetic Hammerstein model and the
//! virtual rig), PSO 30 particles × 100 iterations, against the same procedure in numpy + pyswarms
//! (benches/python/ident_peer.py) timed in the same run. Rust is timed for the whole `identify`
//! (including the final RLS pass and the fit figures); Python for its PSO + final least squares only.
//!
//! `cargo bench --bench ident`. The Python peer runs with `$EPA_PYTHON`, else `./.venv/bin/python`,
//! else `python3` (needs numpy and pyswarms: `python3 -m venv .venv && .venv/bin/pip install numpy
//! pyswarms`); without it only the Rust figures are printed.

#[path = "../tests/ident_support/mod.rs"]
mod ident_support;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use epa::ident::{identify, record_closed_loop, Excitation, IdentConfig, Identification, PositionHold, PsoConfig};
use epa::recording::Recording;
use epa::rig::{Effects, Rig, RigConfig};

const RUNS: usize = 15;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

fn time_rust(rec: &Recording, cfg: &IdentConfig) -> (f64, Identification) {
    let mut last = identify(rec, cfg).expect("identification"); // warm-up
    let mut times = Vec::with_capacity(RUNS);
    for _ in 0..RUNS {
        let t0 = Instant::now();
        last = identify(rec, cfg).expect("identification");
        times.push(t0.elapsed().as_secs_f64());
    }
    (median(times), last)
}

fn python() -> Option<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let candidates = [
        std::env::var_os("EPA_PYTHON").map(PathBuf::from),
        Some(root.join(".venv/bin/python")),
        Some("python3".into()),
    ];
    candidates.into_iter().flatten().find(|p| {
        Command::new(p).args(["-c", "import numpy, pyswarms"]).output().map(|o| o.status.success()).unwrap_or(false)
    })
}

fn main() {
    let dir = std::env::temp_dir().join(format!("epa-ident-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let py = python();
    if py.is_none() {
        println!("python peer skipped: no interpreter with numpy + pyswarms (set EPA_PYTHON or make ./.venv)");
    }

    // Synthetic: the known (na, nb, nk) = (2, 2, 1) Hammerstein model with equation noise.
    let synthetic = ident_support::equation_noise_recording(60.0, 2e-5, 1);
    case("synthetic Hammerstein (2, 2, 1)", &synthetic, ident_support::truth_orders(), &dir, py.as_deref());

    // The virtual rig at its nominal load, identified with the default orders (3, 1, 1).
    let rig_cfg = RigConfig::default();
    let mut rig = Rig::new(&rig_cfg, &Effects::none(), 1).expect("rig");
    let hold = PositionHold { u_max: rig_cfg.u_max, y_ref: 0.5 * rig_cfg.stroke_m, ..PositionHold::default() };
    rig.set_position(hold.y_ref).expect("rig position");
    let n = (60.0 / rig_cfg.ts).round() as usize;
    let rec = record_closed_loop(&mut rig, &Excitation::rich(1).samples(n, rig_cfg.ts).unwrap(), &hold);
    // The peer fits A freely, so Rust does too here (the default holds A(1) at 0: one column fewer).
    let free = IdentConfig { integrator: false, ..IdentConfig::default() };
    case("virtual rig, default orders (3, 1, 1), free A", &rec, free, &dir, py.as_deref());
    let _ = std::fs::remove_dir_all(&dir);
}

fn case(name: &str, rec: &Recording, cfg: IdentConfig, dir: &Path, py: Option<&Path>) {
    let csv = dir.join("recording.csv");
    rec.write_csv(&csv).unwrap();
    let rec = Recording::read_csv(&csv).unwrap(); // both sides see the same numbers
    println!(
        "\n{name}: {} s recording ({} samples, Ts = {} s), PSO {} × {}",
        (rec.len() as f64 * id_ts(&rec)).round(),
        rec.len(),
        id_ts(&rec),
        cfg.pso.particles,
        cfg.pso.iterations
    );
    let (t_seq, id) =
        time_rust(&rec, &IdentConfig { pso: PsoConfig { parallel: false, ..cfg.pso.clone() }, ..cfg.clone() });
    let (t_par, _) =
        time_rust(&rec, &IdentConfig { pso: PsoConfig { parallel: true, ..cfg.pso.clone() }, ..cfg.clone() });
    let threads = rayon::current_num_threads();
    println!(
        "  rust (epa::ident)             {:8.2} ms median of {RUNS} (one thread, the default; {:.2} ms on {threads})  fit 1-step {:.3} %, {}-step {:.3} %  b_l {:.4} b_r {:.4} m_r {:.4}",
        t_seq * 1e3,
        t_par * 1e3,
        id.fit.one_step_fit_pct,
        id.fit.k_step_horizon,
        id.fit.k_step_fit_pct,
        id.model.deadzone.b_l,
        id.model.deadzone.b_r,
        id.model.deadzone.m_r
    );
    let Some(py) = py else { return };
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/python/ident_peer.py");
    // Old-OpenBLAS workarounds slow a current numpy down: not for this one command.
    let out = Command::new(py)
        .arg(&script)
        .arg(&csv)
        .args(["--repeat", "3", "--na", &cfg.na.to_string(), "--nb", &cfg.nb.to_string(), "--nk", &cfg.nk.to_string()])
        .args(["--particles", &cfg.pso.particles.to_string(), "--iterations", &cfg.pso.iterations.to_string()])
        .env_remove("OPENBLAS_CORETYPE")
        .env_remove("OPENBLAS_L2_SIZE")
        .output()
        .expect("run the python peer");
    if !out.status.success() {
        println!("  python peer failed: {}", String::from_utf8_lossy(&out.stderr));
        return;
    }
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("peer prints JSON");
    let t_py = v["time_s"].as_f64().unwrap();
    let f = |k: &str| v[k].as_f64().unwrap_or(f64::NAN);
    println!(
        "  numpy {} + pyswarms {}   {:8.2} ms median of 3                            fit 1-step {:.3} %, {}-step {:.3} %  b_l {:.4} b_r {:.4} m_r {:.4}",
        v["numpy"].as_str().unwrap_or("?"),
        v["pyswarms"].as_str().unwrap_or("?"),
        t_py * 1e3,
        f("one_step_fit_pct"),
        id.fit.k_step_horizon,
        f("k_step_fit_pct"),
        v["deadzone"]["b_l"].as_f64().unwrap_or(f64::NAN),
        v["deadzone"]["b_r"].as_f64().unwrap_or(f64::NAN),
        v["deadzone"]["m_r"].as_f64().unwrap_or(f64::NAN)
    );
    println!(
        "  ratio python / rust: {:.1}× ({:.1}× against rust's parallel swarm); {}-step fit rust − python {:+.4} points",
        t_py / t_seq,
        t_py / t_par,
        id.fit.k_step_horizon,
        id.fit.k_step_fit_pct - f("k_step_fit_pct")
    );
}

/// The sample period as the identification sees it (mean step).
fn id_ts(rec: &Recording) -> f64 {
    (rec.time[rec.len() - 1] - rec.time[0]) / (rec.len() - 1) as f64
}
