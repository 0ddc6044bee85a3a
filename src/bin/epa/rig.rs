//! `epa rig`: record an experiment from the virtual rig to CSV (DESIGN.md §5), with load and physical
//! effects selectable. Two kinds: `ident` (rich excitation under a weak position hold, open-loop
//! identification data) and `steps` (closed loop under the default design from `--model`, or a
//! designed controller from `--controller`; over a given step profile or random steps).

use std::path::PathBuf;

use anyhow::Context;
use epa::control::{closed_loop, random_steps, Controller, ControllerFile, ControllerSpec, Mode};
use epa::ident::{record_closed_loop, Excitation, PositionHold};
use epa::rig::{Effects, Rig, RigConfig};

use crate::cli::{CliError, CliResult};

#[derive(Clone, Copy, clap::ValueEnum)]
enum Kind {
    /// Rich multisine + random steps under a weak position hold (for `epa identify`).
    Ident,
    /// Closed-loop reference steps under the pole-placement controller (needs --model or --controller).
    Steps,
}

#[derive(clap::Args)]
#[command(allow_negative_numbers = true)]
pub struct Args {
    /// Output CSV (time,r,u,y).
    #[arg(long)]
    out: PathBuf,
    #[arg(long, value_enum, default_value = "ident")]
    kind: Kind,
    /// Payload, kg (default: the rig's nominal 8.2 kg).
    #[arg(long)]
    load: Option<f64>,
    /// A physical effect `name=value` (repeatable), e.g. `dead_time=0.02`, `coulomb_friction=15`,
    /// `load_change=20:5` (at 20 s, +5 kg). Names: DESIGN.md §7 vocabulary, and `sensor_backlash`
    /// (a play in the sensor's coupling rather than between piston and load).
    #[arg(long = "effect")]
    effects: Vec<String>,
    /// Rig configuration file (JSON or TOML, fields of RigConfig; missing fields take defaults).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Recording length, s (after any warm-up).
    #[arg(long, default_value_t = 40.0)]
    duration: f64,
    /// Seed of the rig's noise and of the excitation or the random steps (same seed, same
    /// recording).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Model the step controller is designed from with the default design (kind `steps`).
    #[arg(long)]
    model: Option<PathBuf>,
    /// Controller mode for kind `steps` with `--model`.
    #[arg(long, default_value = "FFIDZ", conflicts_with = "controller")]
    mode: String,
    /// A designed controller (controller.json from `epa design`) to run instead of the default
    /// design from `--model` (kind `steps`).
    #[arg(long, conflicts_with = "model")]
    controller: Option<PathBuf>,
    /// Seconds of the step test run before the recording starts (kind `steps`), so that the
    /// chambers reach their working state first; the recording's time starts there, and effects
    /// timed from the start (`load_change=T:…`, drifts) count from the warm-up's start.
    #[arg(long, default_value_t = 0.0)]
    warmup: f64,
    /// Reference for kind `steps`: `POSITION_M@TIME_S,…` (held from each time on), or `random`:
    /// steps of 30–120 mm every 2 s, both directions, over the whole recording, drawn from
    /// `--seed` (the reference of the diagnosis proofs; a diagnosis needs many moves).
    #[arg(long, default_value = "0.15@0,0.25@1,0.2@4,0.35@7,0.1@10,0.3@14,0.25@18")]
    steps: String,
}

/// Longest run, s (warm-up included): a day of samples fits in memory; a typo of 1e12 s does not.
const MAX_RECORD_S: f64 = 86_400.0;

/// `--steps random`: step sizes (m) and hold (s) of the diagnosis proofs' reference.
const RANDOM_STEP_SIZES_M: (f64, f64) = (0.03, 0.12);
const RANDOM_STEP_HOLD_S: f64 = 2.0;

fn input(e: impl Into<anyhow::Error>) -> CliError {
    CliError::input(e)
}

/// `0.15@0,0.25@1` → reference samples (each position held from its time until the next).
fn reference(spec: &str, ts: f64, n: usize) -> anyhow::Result<Vec<f64>> {
    let mut points = Vec::new();
    for part in spec.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let (p, t) = part.split_once('@').with_context(|| format!("`{part}` is not POSITION_M@TIME_S"))?;
        let p: f64 = p.trim().parse().with_context(|| format!("position `{p}` in `{part}` is not a number"))?;
        let t: f64 = t.trim().parse().with_context(|| format!("time `{t}` in `{part}` is not a number"))?;
        anyhow::ensure!(
            p.is_finite() && t.is_finite() && t >= 0.0,
            "`{part}`: position and time must be finite, time ≥ 0"
        );
        if let Some(&(_, last)) = points.last() {
            anyhow::ensure!(t > last, "`{part}`: times must increase");
        }
        points.push((p, t));
    }
    anyhow::ensure!(!points.is_empty(), "the step profile is empty");
    Ok((0..n)
        .map(|k| {
            let t = k as f64 * ts;
            points.iter().rev().find(|&&(_, tp)| tp <= t + 1e-12).map(|&(p, _)| p).unwrap_or(points[0].0)
        })
        .collect())
}

/// The controller of a step test: the designed one of `--controller`, or the default design of
/// `--mode` from `--model`.
fn step_controller(args: &Args, cfg: &RigConfig) -> Result<Controller, CliError> {
    if let Some(path) = &args.controller {
        let file = ControllerFile::load(path).map_err(input)?;
        same_period(path, file.ts, cfg.ts, "controller")?;
        if file.spec.u_max > cfg.u_max {
            // The rig clips the command; the recording would hold commands the valve never saw.
            return Err(input(anyhow::anyhow!(
                "{}: the controller's command limit ±{} V exceeds the rig's ±{} V",
                path.display(),
                file.spec.u_max,
                cfg.u_max
            )));
        }
        return file.controller().map_err(input);
    }
    let path = args.model.as_ref().ok_or_else(|| {
        input(anyhow::anyhow!("--kind steps needs --model model.json or --controller controller.json"))
    })?;
    let model = crate::cli::model_for_design(path)?;
    same_period(path, model.ts, cfg.ts, "model")?;
    let mode = match args.mode.to_ascii_uppercase().as_str() {
        "PP" => Mode::Pp,
        "NGIDZ" => Mode::Ngidz,
        "FFIDZ" => Mode::Ffidz,
        other => return Err(input(anyhow::anyhow!("--mode `{other}` is not PP, NGIDZ or FFIDZ"))),
    };
    let spec = ControllerSpec { mode, u_max: cfg.u_max, ..ControllerSpec::default() };
    Controller::new(&model.hammerstein(), &spec, model.ts).map_err(input)
}

/// The controller runs once per rig sample: a file made for another Ts would run at the wrong
/// speed.
fn same_period(path: &std::path::Path, ts: f64, rig_ts: f64, what: &str) -> Result<(), CliError> {
    if (ts - rig_ts).abs() > 1e-9 * rig_ts {
        return Err(input(anyhow::anyhow!(
            "{}: the {what} is sampled at Ts = {ts} s, the rig at {rig_ts} s",
            path.display()
        )));
    }
    Ok(())
}

pub fn run(args: Args) -> CliResult {
    crate::cli::output_file("--out", &args.out)?;
    let mut cfg = match &args.config {
        None => RigConfig::default(),
        Some(p) => {
            let text =
                std::fs::read_to_string(p).with_context(|| format!("cannot read {}", p.display())).map_err(input)?;
            let parsed: Result<RigConfig, String> = if p.extension().is_some_and(|e| e == "toml") {
                toml::from_str(&text).map_err(|e| e.to_string())
            } else {
                serde_json::from_str(&text).map_err(|e| e.to_string())
            };
            parsed.map_err(|e| input(anyhow::anyhow!("{}: {e}", p.display())))?
        }
    };
    if let Some(load) = args.load {
        cfg.load_kg = load;
    }
    let mut effects = Effects::none();
    let mut named: Vec<&str> = Vec::new();
    for e in &args.effects {
        let name = e.split_once('=').map_or(e.as_str(), |(n, _)| n).trim();
        if named.contains(&name) {
            return Err(input(anyhow::anyhow!("--effect {name} is given twice")));
        }
        named.push(name);
        effects.parse_assignment(e).map_err(input)?;
    }
    if !(args.duration.is_finite() && args.duration > 0.0) {
        return Err(input(anyhow::anyhow!("--duration must be positive (got {})", args.duration)));
    }
    if args.duration + args.warmup.max(0.0) > MAX_RECORD_S {
        return Err(input(anyhow::anyhow!(
            "--duration {} s (with --warmup {} s) exceeds the rig's limit of {MAX_RECORD_S} s (a day) per run",
            args.duration,
            args.warmup
        )));
    }
    let n = (args.duration / cfg.ts).round() as usize;
    if n == 0 {
        return Err(input(anyhow::anyhow!("--duration {} s is shorter than one sample ({} s)", args.duration, cfg.ts)));
    }
    let mut rig = Rig::new(&cfg, &effects, args.seed).map_err(input)?;
    let rec = match args.kind {
        Kind::Ident => {
            if args.warmup != 0.0 {
                return Err(input(anyhow::anyhow!("--warmup is for --kind steps")));
            }
            if args.model.is_some() || args.controller.is_some() {
                return Err(input(anyhow::anyhow!(
                    "--model and --controller are for --kind steps (an identification run has its own position hold)"
                )));
            }
            let hold = PositionHold { u_max: cfg.u_max, y_ref: 0.5 * cfg.stroke_m, ..PositionHold::default() };
            rig.set_position(hold.y_ref).map_err(input)?;
            let excitation = Excitation::rich(args.seed).samples(n, cfg.ts).map_err(input)?;
            record_closed_loop(&mut rig, &excitation, &hold)
        }
        Kind::Steps => {
            if !(args.warmup.is_finite() && args.warmup >= 0.0) {
                return Err(input(anyhow::anyhow!("--warmup must be ≥ 0 s (got {})", args.warmup)));
            }
            let warm = (args.warmup / cfg.ts).round() as usize;
            let n = n + warm;
            let mut ctrl = step_controller(&args, &cfg)?;
            let r = if args.steps.trim().eq_ignore_ascii_case("random") {
                let (lo, hi) = RANDOM_STEP_SIZES_M;
                if hi >= 0.32 * cfg.stroke_m {
                    return Err(input(anyhow::anyhow!(
                        "--steps random needs a stroke of more than {:.3} m (the rig's is {} m)",
                        hi / 0.32,
                        cfg.stroke_m
                    )));
                }
                random_steps(args.seed, cfg.ts, n as f64 * cfg.ts, RANDOM_STEP_HOLD_S, (lo, hi), cfg.stroke_m)
            } else {
                reference(&args.steps, cfg.ts, n).map_err(input)?
            };
            rig.set_position(r[0]).map_err(input)?;
            let mut rec = closed_loop(&mut rig, &mut ctrl, &r);
            rec.drop_first(warm);
            rec
        }
    };
    rec.write_csv(&args.out).context("cannot write the recording").map_err(CliError::failure)?;
    if rec.len() < epa::recording::MIN_SAMPLES {
        eprintln!(
            "epa rig: note: {} samples is fewer than the {} that identify, simulate and diagnose read",
            rec.len(),
            epa::recording::MIN_SAMPLES
        );
    }
    let active = effects.active();
    println!(
        "Recorded {} samples ({} s) from the virtual rig at {} kg{} to {}",
        rec.len(),
        args.duration,
        cfg.load_kg,
        if active.is_empty() { String::new() } else { format!(" with {}", active.join(", ")) },
        args.out.display()
    );
    Ok(())
}
