//! How well the DAQ host keeps time (measured here, never asserted in a test).
//!
//! Needs in Cargo.toml: `[[bench]] name = "daq_timing" harness = false`. Three peers in one run,
//! each `TICKS` ticks on absolute deadlines at the product's rate (Ts = 10 ms), each reporting how
//! late its ticks started (p50 / p99 / max):
//! - `sleep`: a plain `std::thread::sleep` to each deadline — what timer slack costs;
//! - `pacer`: [`epa::daq::timing::sleep_until`] alone (sleep, then spin the last 200 µs) — the floor;
//! - `host`: `epa daq` itself in real time: the native FFIDZ controller on the default model, the
//!   virtual rig in process as the backend, every row recorded to a CSV.
//!
//! The ratio host/pacer says what the host's own work adds to the floor. Run with
//! `cargo bench --bench daq_timing`; it takes about `3 × TICKS × 10 ms`.

use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use epa::control::Controller;
use epa::daq::timing::{sleep_until, Histogram, Quantiles};
use epa::daq::{self, HostConfig, Profile, Recorder, SimBackend};
use epa::fmus::defaults::{default_model, default_spec};
use epa::rig::{Effects, Rig, RigConfig};

const TICKS: u64 = 1000;

fn deadlines(ts: f64, wait: impl Fn(Instant)) -> Quantiles {
    let period = Duration::from_secs_f64(ts);
    let mut late = Histogram::default();
    let start = Instant::now();
    for k in 1..=TICKS {
        let due = start + period.mul_f64(k as f64);
        wait(due);
        late.record(Instant::now().saturating_duration_since(due));
    }
    late.summary()
}

fn host(ts: f64) -> Quantiles {
    let (model, model_ts) = default_model();
    assert_eq!(model_ts, ts, "the default model is sampled at the bench's rate");
    let mut ctrl = Controller::new(&model, &default_spec(), ts).expect("default design");
    let rig = Rig::new(&RigConfig::default(), &Effects::none(), 1).expect("default rig");
    let mut backend = SimBackend::new(Box::new(rig), "virtual rig");
    let dir = tempfile::tempdir().expect("temp dir");
    let mut rec = Recorder::create(&dir.path().join("bench.csv"), ts).expect("recorder");
    let profile = Profile::parse_steps("0.10@0,0.20@2,0.15@6").expect("profile");
    let mut cfg = HostConfig::new(ts, TICKS);
    cfg.realtime = true;
    let stop = AtomicBool::new(false);
    let report = daq::run(&cfg, &mut ctrl, &mut backend, &profile, Some(&mut rec), &stop, &mut |m| eprintln!("{m}"))
        .expect("host run");
    assert!(report.completed, "{report:?}");
    report.timing.jitter
}

fn main() {
    let ts = 0.01;
    let show = |name: &str, q: &Quantiles| {
        println!(
            "daq_timing/{name:<6} late p50 {:>7.1} µs  p99 {:>7.1} µs  max {:>8.1} µs",
            q.p50_us, q.p99_us, q.max_us
        )
    };
    let sleep = deadlines(ts, |due| std::thread::sleep(due.saturating_duration_since(Instant::now())));
    show("sleep", &sleep);
    let pacer = deadlines(ts, sleep_until);
    show("pacer", &pacer);
    let host = host(ts);
    show("host", &host);
    println!(
        "daq_timing/ratio  host/pacer p99 {:.2}, sleep/pacer p99 {:.2}",
        host.p99_us / pacer.p99_us.max(0.1),
        sleep.p99_us / pacer.p99_us.max(0.1)
    );
}
