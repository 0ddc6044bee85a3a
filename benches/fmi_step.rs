//! Cost of one closed-loop step (controller + plant) through FMI 2.0 with the Rust master,
//! against a raw loop of FMI calls and the native Rust step (no FMI):
//!
//! (a) the minimal C FMU pair of benches/c_fmu (P controller + discrete integrator), built
//!     with gcc from the official headers at bench time;
//! (b) EpaController + EpaPlant from target/fmu, when ./fmu-build/build.sh has made them;
//! (c) the same P + integrator loop in plain Rust;
//! and, as the peer for (a), a C host (benches/c_fmu/host.c) making the same FMI calls.
//!
//! Times are per closed-loop step, best of 3 runs, both wall clock and thread CPU time (the
//! machine is shared: CPU time is the steadier figure; rates and ratios use it).
//! Plain harness: `cargo bench --bench fmi_step` (EPA_BENCH_STEPS sets the steps per run,
//! EPA_FMU_DIR where the Epa FMUs are, default `<target dir>/fmu` as build.sh writes them).

mod c_fmu;
#[path = "c_fmu/epa_native.rs"]
mod epa_native;

use std::hint::black_box;
use std::path::Path;
use std::time::Instant;

use epa::cosim::{Fmu, Master, MasterConfig, Signal, VarPath};

const H: f64 = 0.01;
const REPEATS: usize = 3;

fn steps() -> u64 {
    std::env::var("EPA_BENCH_STEPS").ok().and_then(|s| s.parse().ok()).unwrap_or(5_000_000)
}

#[repr(C)]
struct Timespec {
    sec: i64,
    nsec: i64,
}

unsafe extern "C" {
    fn clock_gettime(clock: i32, ts: *mut Timespec) -> i32;
}

/// CPU time of the calling thread in s (Linux CLOCK_THREAD_CPUTIME_ID).
fn thread_cpu() -> f64 {
    let mut ts = Timespec { sec: 0, nsec: 0 };
    unsafe { clock_gettime(3, &mut ts) };
    ts.sec as f64 + 1e-9 * ts.nsec as f64
}

/// (wall, cpu) ns per step of `f(n)` running n steps, each the best of REPEATS.
#[derive(Clone, Copy)]
struct Timing {
    wall: f64,
    cpu: f64,
}

fn time_per_step(n: u64, mut f: impl FnMut(u64)) -> Timing {
    f(n.min(10_000)); // warm-up
    let mut best = Timing { wall: f64::INFINITY, cpu: f64::INFINITY };
    for _ in 0..REPEATS {
        let (t, c) = (Instant::now(), thread_cpu());
        f(n);
        best.cpu = best.cpu.min((thread_cpu() - c) * 1e9 / n as f64);
        best.wall = best.wall.min(t.elapsed().as_secs_f64() * 1e9 / n as f64);
    }
    best
}

fn loop_config(
    ctrl: &str,
    plant: &str,
    n: u64,
    record: Option<Vec<VarPath>>,
    params: Vec<(VarPath, String)>,
) -> MasterConfig {
    MasterConfig {
        connections: vec![
            format!("{plant}.y -> {ctrl}.y").parse().unwrap(),
            format!("{ctrl}.u -> {plant}.u").parse().unwrap(),
        ],
        inputs: vec![(format!("{ctrl}.r").parse().unwrap(), Signal::constant(0.1))],
        parameters: params,
        record,
        stop: Some(n as f64 * H),
        step: Some(H),
        ..Default::default()
    }
}

/// The master over a fresh pair of instances, n steps.
fn master_run(ctrl: &Fmu, plant: &Fmu, cfg: &MasterConfig) {
    let insts = vec![ctrl.instantiate(ctrl.name()).unwrap(), plant.instantiate(plant.name()).unwrap()];
    let mut m = Master::new(insts, cfg).unwrap();
    m.run(|row| {
        black_box(row);
    })
    .unwrap();
}

/// The same exchange written by hand against `Instance` (vrs resolved once): the floor of
/// what any Rust master can do through FMI.
fn raw_run(ctrl: &Fmu, plant: &Fmu, n: u64) {
    let mut c = ctrl.instantiate("c").unwrap();
    let mut p = plant.instantiate("p").unwrap();
    let (cr, cy, cu) = (c.variable("r").unwrap().vr, c.variable("y").unwrap().vr, c.variable("u").unwrap().vr);
    let (pu, py) = (p.variable("u").unwrap().vr, p.variable("y").unwrap().vr);
    c.initialize(0.0, None).unwrap();
    p.initialize(0.0, None).unwrap();
    let (mut y, mut u) = ([0.0], [0.0]);
    let cin = [cr, cy];
    for k in 0..n {
        let t = k as f64 * H;
        p.get_real(&[py], &mut y).unwrap();
        c.set_real(&cin, &[0.1, y[0]]).unwrap();
        c.get_real(&[cu], &mut u).unwrap();
        p.set_real(&[pu], &u).unwrap();
        c.do_step(t, H).unwrap();
        p.do_step(t, H).unwrap();
    }
    black_box(y);
}

/// The P + integrator loop natively (b = 0.5, Kp = 1 as the C FMUs' defaults).
fn native_run(n: u64) {
    let (kp, b, r) = (black_box(1.0), black_box(0.5), black_box(0.1));
    let mut y = 0.0f64;
    for _ in 0..n {
        let u = kp * (r - black_box(y));
        y += b * u;
    }
    black_box(y);
}

/// The native equivalent of the Epa FMU pair (controller and plant from their start values).
fn native_epa_run(mut ctrl: epa::control::Controller, mut plant: epa::model::HammersteinSim, n: u64) {
    use epa::model::Plant;
    let r = black_box(0.1);
    for _ in 0..n {
        let y = plant.output();
        let u = ctrl.step(r, y);
        plant.step(u);
    }
    black_box(plant.output());
}

fn row(name: &str, t: Timing, native: Timing, peer: Option<Timing>) {
    let vs_peer = peer.map(|p| format!("{:>7.2}", t.cpu / p.cpu)).unwrap_or_else(|| "      -".into());
    println!("{name:<50} {:>8.1} {:>8.1} {:>9.2} {:>8.1} {vs_peer}", t.wall, t.cpu, 1e3 / t.cpu, t.cpu / native.cpu);
}

/// `<target dir>/fmu`, where ./fmu-build/build.sh writes the FMUs: the target directory is the
/// parent of CARGO_TARGET_TMPDIR (so CARGO_TARGET_DIR is honoured), else `./target`.
fn default_fmu_dir() -> std::path::PathBuf {
    option_env!("CARGO_TARGET_TMPDIR")
        .and_then(|t| Path::new(t).parent().map(Path::to_path_buf))
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("target"))
        .join("fmu")
}

/// Runs the C host loop on the two shared libraries; `None` (with a note) if it cannot.
fn c_host(dir: &Path, n: u64) -> Option<Timing> {
    let host = dir.join("host");
    if let Err(e) = c_fmu::compile_host(&host) {
        println!("C host: skipped: {e}");
        return None;
    }
    let guid = |xml: &str| -> String {
        let text = std::fs::read_to_string(c_fmu::source_dir().join(xml)).unwrap();
        let i = text.find("guid=\"").unwrap() + 6;
        text[i..i + text[i..].find('"').unwrap()].to_owned()
    };
    let out = std::process::Command::new(&host)
        .arg(dir.join("CController.so"))
        .arg(guid("CController.xml"))
        .args(["0", "1", "2"])
        .arg(dir.join("CPlant.so"))
        .arg(guid("CPlant.xml"))
        .args(["0", "1"])
        .env("STEPS", n.to_string())
        .output()
        .ok()?;
    let text = String::from_utf8_lossy(&out.stdout);
    let mut it = text.split_whitespace().filter_map(|x| x.parse::<f64>().ok());
    match (out.status.success(), it.next(), it.next()) {
        (true, Some(wall), Some(cpu)) => Some(Timing { wall, cpu }),
        _ => {
            println!("C host: failed: {}", String::from_utf8_lossy(&out.stderr));
            None
        }
    }
}

fn main() {
    let n = steps();
    println!("fmi_step: one closed-loop step = controller + plant exchange + 2 x fmi2DoStep; {n} steps per run, best of {REPEATS}");
    println!("{:<50} {:>8} {:>8} {:>9} {:>8} {:>7}", "case", "wall ns", "cpu ns", "M steps/s", "x native", "x peer");
    println!("(x native: against (c); x peer: against the C host loop for (a), the native Epa loop for (b))");
    let native = time_per_step(n, native_run);
    row("(c) native Rust P + integrator (no FMI)", native, native, None);

    // (FMI step of the C pair via the Rust master, FMI step of the Epa pair, native Epa step).
    let (mut c_master, mut epa_master, mut epa_native) = (None, None, None);

    let dir = tempfile::tempdir().unwrap();
    match c_fmu::build_pair(dir.path()) {
        Err(e) => println!("(a) C FMU pair: skipped, cannot build: {e}"),
        Ok((cp, pp)) => {
            let (ctrl, plant) = (Fmu::load(cp).unwrap(), Fmu::load(pp).unwrap());
            let peer = c_host(dir.path(), n);
            if let Some(p) = peer {
                row("(a) C FMUs, C host loop (peer)", p, native, peer);
            }
            let raw = time_per_step(n, |n| raw_run(&ctrl, &plant, n));
            row("(a) C FMUs, hand-written Rust Instance calls", raw, native, peer);
            let cfg = loop_config("CController", "CPlant", n, Some(vec![]), vec![]);
            let m = time_per_step(n, |n| {
                master_run(&ctrl, &plant, &MasterConfig { stop: Some(n as f64 * H), ..cfg.clone() })
            });
            row("(a) C FMUs, Rust Master (Gauss-Seidel, no record)", m, native, peer);
            c_master = Some(m);
            let cfg = loop_config("CController", "CPlant", n, None, vec![]);
            let m = time_per_step(n, |n| {
                master_run(&ctrl, &plant, &MasterConfig { stop: Some(n as f64 * H), ..cfg.clone() })
            });
            row("(a) C FMUs, Rust Master (recording time,r,u,y)", m, native, peer);
        }
    }

    let fmu_dir = std::env::var_os("EPA_FMU_DIR").map(std::path::PathBuf::from).unwrap_or_else(default_fmu_dir);
    println!("Epa FMUs from {}", fmu_dir.display());
    let (cp, pp) = (fmu_dir.join("EpaController.fmu"), fmu_dir.join("EpaPlant.fmu"));
    if cp.is_file() && pp.is_file() {
        match (Fmu::load(&cp), Fmu::load(&pp)) {
            (Ok(ctrl), Ok(plant)) => {
                let cfg = loop_config("EpaController", "EpaPlant", n, Some(vec![]), vec![]);
                // Probe once so a refusal is reported instead of panicking inside the timer.
                let probe = Master::new(
                    vec![ctrl.instantiate("EpaController").unwrap(), plant.instantiate("EpaPlant").unwrap()],
                    &MasterConfig { stop: Some(10.0 * H), ..cfg.clone() },
                )
                .and_then(|mut m| m.run(|_| {}));
                match probe {
                    Err(e) => println!("(b) Epa FMUs: skipped: {e}"),
                    Ok(_) => {
                        let peer = match epa_native::native_pair(ctrl.info(), plant.info()) {
                            Err(e) => {
                                println!("(b) native Epa loop: skipped: {e}");
                                None
                            }
                            Ok((c0, p0)) => {
                                let t = time_per_step(n, |n| native_epa_run(c0.clone(), p0.clone(), n));
                                row("(b) native Rust RST + Hammerstein (no FMI)", t, native, Some(t));
                                epa_native = Some(t);
                                Some(t)
                            }
                        };
                        let raw = time_per_step(n, |n| raw_run(&ctrl, &plant, n));
                        row("(b) Epa FMUs, hand-written Rust Instance calls", raw, native, peer);
                        let m = time_per_step(n, |n| {
                            master_run(&ctrl, &plant, &MasterConfig { stop: Some(n as f64 * H), ..cfg.clone() })
                        });
                        row("(b) Epa FMUs, Rust Master (Gauss-Seidel, no record)", m, native, peer);
                        epa_master = Some(m);
                    }
                }
            }
            (Err(e), _) | (_, Err(e)) => println!("(b) Epa FMUs: skipped: {e}"),
        }
    } else {
        println!("(b) Epa FMUs: skipped, {} not built (./fmu-build/build.sh)", fmu_dir.display());
    }
    summary(native, c_master, epa_master, epa_native);
}

/// The two targets of the benchmark: FMI overhead of the Epa pair within 2× of the C pair's,
/// and the Rust master above 5 M closed-loop steps/s.
///
/// Overhead = FMI closed-loop step − native step of the same models (CPU time, Rust master,
/// Gauss-Seidel, no recording): for the C pair against (c), the native P + integrator; for the
/// Epa pair against (b)'s native RST + Hammerstein step. Subtracting each pair's own model cost
/// leaves what FMI adds (calls, checks, copies) on both sides.
fn summary(native: Timing, c_master: Option<Timing>, epa_master: Option<Timing>, epa_native: Option<Timing>) {
    const RATIO_TARGET: f64 = 2.0;
    const RATE_TARGET: f64 = 5.0; // M steps/s
    println!();
    println!("targets (cpu time per closed-loop step):");
    let c_over = c_master.map(|m| m.cpu - native.cpu);
    if let (Some(m), Some(o)) = (c_master, c_over) {
        println!("  C pair  : FMI step {:>7.1} ns - native {:>6.1} ns = FMI overhead {:>7.1} ns", m.cpu, native.cpu, o);
    }
    let epa_over = match (epa_master, epa_native) {
        (Some(m), Some(n)) => {
            let o = m.cpu - n.cpu;
            println!("  Epa pair: FMI step {:>7.1} ns - native {:>6.1} ns = FMI overhead {:>7.1} ns", m.cpu, n.cpu, o);
            Some(o)
        }
        _ => None,
    };
    match (epa_over, c_over) {
        (Some(e), Some(c)) if c > 0.0 => {
            let ratio = e / c;
            println!(
                "  overhead ratio Epa / C = {ratio:.2} (target <= {RATIO_TARGET}): {}",
                if ratio <= RATIO_TARGET { "MET" } else { "NOT MET" }
            );
        }
        _ => println!("  overhead ratio Epa / C: not measured (a pair was skipped)"),
    }
    for (name, m) in [("C pair", c_master), ("Epa pair", epa_master)] {
        if let Some(m) = m {
            let rate = 1e3 / m.cpu;
            println!(
                "  Rust master on the {name}: {rate:.2} M closed-loop steps/s (target > {RATE_TARGET}): {}",
                if rate > RATE_TARGET { "MET" } else { "NOT MET" }
            );
        }
    }
}
