//! Shared pieces of the DAQ tests: a small EPA-like plant, a simple in-process controller, and
//! the virtual-rig UDP endpoint in a thread on loopback.
#![allow(dead_code)]

use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::thread::JoinHandle;

use epa::daq::{Injection, RigServer, ServerConfig, ServerMode, ServerReport};
use epa::model::{Arx, DeadZone, Hammerstein, HammersteinSim};
use epa::recording::Recording;

pub const TS: f64 = 0.01;

/// A near-integrator with a lag (poles 1 and 0.6) behind an asymmetric dead-zone: the EPA's shape.
pub fn model() -> Hammerstein {
    Hammerstein::new(
        DeadZone::new(-1.0, 0.8, 0.9, 1.1).unwrap(),
        Arx::new(vec![-1.6, 0.6], vec![0.0002, 0.0001], 1).unwrap(),
    )
    .unwrap()
}

pub fn plant(y0: f64) -> HammersteinSim {
    HammersteinSim::new(model(), TS, y0)
}

/// Proportional control with the inverse dead-zone (NGIDZ-like), clipped to ±5 V. Stateless, so
/// two instances give identical commands for identical inputs.
pub fn p_control(_t: f64, r: f64, y: f64) -> f64 {
    let dz = model().deadzone;
    let v = 60.0 * (r - y);
    dz.inverse(v).clamp(-5.0, 5.0)
}

pub struct Server {
    pub addr: SocketAddr,
    pub handle: JoinHandle<ServerReport>,
    pub log: PathBuf,
    pub stop: Arc<AtomicBool>,
}

/// The virtual-rig endpoint on 127.0.0.1 (ephemeral port), exiting after the host's final command.
pub fn spawn_server(dir: &Path, name: &str, y0: f64, mode: ServerMode, injections: Vec<Injection>) -> Server {
    let log = dir.join(format!("{name}.commands.csv"));
    let mut cfg = ServerConfig::new("127.0.0.1:0".parse().unwrap());
    cfg.mode = mode;
    cfg.injections = injections;
    cfg.once = true;
    cfg.idle_exit = Some(std::time::Duration::from_secs(10));
    cfg.command_log = Some(log.clone());
    let server = RigServer::bind(cfg, Box::new(plant(y0)), false).unwrap();
    let addr = server.local_addr();
    let stop = Arc::new(AtomicBool::new(false));
    let s2 = stop.clone();
    let handle = std::thread::spawn(move || server.run(&s2, &mut |m| eprintln!("rig-server: {m}")).unwrap());
    Server { addr, handle, log, stop }
}

/// A command the endpoint received: (seconds since server start, seq, status bits, u).
#[derive(Clone, Copy, Debug)]
pub struct Received {
    pub t: f64,
    pub seq: u32,
    pub status: u32,
    pub u: f64,
}

pub fn read_command_log(path: &Path) -> Vec<Received> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("recv_s,seq,status,u"));
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            Received {
                t: f[0].parse().unwrap(),
                seq: f[1].parse().unwrap(),
                status: f[2].parse().unwrap(),
                u: f[3].parse().unwrap(),
            }
        })
        .collect()
}

// ---- the `epa` binary ----------------------------------------------------------------------

pub const EPA: &str = env!("CARGO_BIN_EXE_epa");

/// A rough model of the nominal virtual rig (integrator × lag, 0.17 m/s per V beyond the
/// dead-zone): good enough to design a controller that closes a stable loop on it.
pub fn rig_model() -> Hammerstein {
    Hammerstein::new(DeadZone::new(-1.0, 0.8, 1.0, 1.0).unwrap(), Arx::new(vec![-1.6, 0.6], vec![0.00068], 1).unwrap())
        .unwrap()
}

pub fn write_rig_model(dir: &Path) -> PathBuf {
    let p = dir.join("rig_model.json");
    epa::model::ModelFile::new(&rig_model(), TS).save(&p).unwrap();
    p
}

/// `epa rig-server` on 127.0.0.1 (free port), exiting after the host's final command.
pub struct ServerProcess {
    pub child: std::process::Child,
    pub addr: String,
    pub log: PathBuf,
}

pub fn start_rig_server(dir: &Path, name: &str, extra: &[&str]) -> ServerProcess {
    use std::io::BufRead;
    let log = dir.join(format!("{name}.commands.csv"));
    let mut child = std::process::Command::new(EPA)
        .args(["rig-server", "--listen", "127.0.0.1:0", "--once", "--log-commands"])
        .arg(&log)
        .args(if extra.contains(&"--idle-exit") { &[][..] } else { &["--idle-exit", "20"][..] })
        .args(extra)
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut line = String::new();
    std::io::BufReader::new(child.stdout.take().unwrap()).read_line(&mut line).unwrap();
    let addr = line
        .strip_prefix("listening on ")
        .and_then(|s| s.split_whitespace().next())
        .unwrap_or_else(|| panic!("unexpected first line from rig-server: {line:?}"))
        .to_string();
    assert!(addr.starts_with("127.0.0.1:"), "{addr}");
    ServerProcess { child, addr, log }
}

impl ServerProcess {
    /// Wait for the server to exit (it does after the host's final command) and return its log.
    pub fn finish(mut self) -> Vec<Received> {
        let st = self.child.wait().unwrap();
        assert!(st.success(), "rig-server exited with {st}");
        read_command_log(&self.log)
    }
}

/// The recording's per-sample `status` column (`ok`, `stale`, `fault:…`).
pub fn status_col(rec: &Recording) -> Vec<String> {
    rec.extra.iter().find(|(n, _)| n == "status").expect("status column").1.clone()
}

/// Samples before the first one that is not `ok`: until a tick is held, a lockstep loop over UDP
/// must be the simulation itself, sample for sample.
pub fn assert_identical_until_first_stale(sim: &Recording, udp: &Recording) -> usize {
    let st = status_col(udp);
    let n = st.iter().position(|s| s != "ok").unwrap_or(st.len());
    for k in 0..n {
        assert_eq!((sim.u[k], sim.y[k]), (udp.u[k], udp.y[k]), "sample {k} before any stale tick");
    }
    n
}

/// Runs a real-time stale-fault case again, up to 3 runs in all, while its stale fault comes
/// before `first_possible`, the first tick at which the injected fault can make one. Such a fault
/// is the machine's, not the host's: on CI the endpoint has been descheduled for longer than the
/// 2-period limit (20 ms) these cases must keep to check their exact tick. A host that faults
/// early by its own logic does so on every run, and the last run's outcome is returned to fail.
/// `run` gives the outcome and the tick of its stale fault, if it had one.
pub fn rerun_while_stalled<T>(name: &str, first_possible: u64, mut run: impl FnMut() -> (T, Option<u64>)) -> T {
    for attempt in 1..=3 {
        let (outcome, stale_at) = run();
        match stale_at {
            Some(tick) if tick < first_possible && attempt < 3 => eprintln!(
                "{name}: run {attempt} went stale at tick {tick}, before the injected fault could act \
                 (tick {first_possible}): the machine stalled; running again"
            ),
            _ => return outcome,
        }
    }
    unreachable!("the third run returns")
}
