//! The reference closed loop, natively in Rust: `Controller` + `HammersteinSim` with the FMUs'
//! defaults (modelDescription/default_model.json, defaults.json) or given parameters, Gauss-Seidel
//! timing (DESIGN.md §4): at each sample k, y = plant.output(); u = ctrl.step(r, y); plant.step(u).
//! Writes CSV `time,r,u,y` (s, m, V, m) with round-trip float precision: the fmpy test compares the
//! FMUs against it.
//!
//! ```text
//! cargo run --example native_loop -- [--mode PP|NGIDZ|FFIDZ] [--step 0.1] [--duration 3]
//!     [--set NAME=VALUE]... [--out FILE]
//! ```
//! `--step` is the reference step in m (r = y0 + step from t = 0); `--set` takes the FMU parameter
//! names (`a[1]`, `b[2]`, `nk`, `deadzone.b_l`, `y0`, `Ts`, `poles.wn`, `lc`, `e_se`, `u_max`, …).
//! `--jacobi`: the loop a Jacobi master runs with the FMUs (one sample of sensor delay): the
//! controller sees the y of the sample before, its start value 0 at the first.

use std::io::Write;

use anyhow::{bail, Context};
use epa::control::{Controller, Mode};
use epa::fmus::defaults;
use epa::model::{HammersteinSim, Plant};

fn main() -> anyhow::Result<()> {
    let (mut model, mut ts) = defaults::default_model();
    let mut spec = defaults::default_spec();
    let mut y0 = defaults::default_y0();
    let (mut step, mut duration, mut out, mut jacobi) = (0.1, 3.0, None::<String>, false);

    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut val = || args.next().with_context(|| format!("{a} needs a value"));
        match a.as_str() {
            "--mode" => {
                spec.mode = match val()?.as_str() {
                    "PP" | "1" => Mode::Pp,
                    "NGIDZ" | "2" => Mode::Ngidz,
                    "FFIDZ" | "3" => Mode::Ffidz,
                    m => bail!("unknown mode {m} (PP, NGIDZ, FFIDZ)"),
                }
            }
            "--step" => step = val()?.parse().context("--step")?,
            "--duration" => duration = val()?.parse().context("--duration")?,
            "--out" => out = Some(val()?),
            "--jacobi" => jacobi = true,
            "--set" => {
                let kv = val()?;
                let (k, v) = kv.split_once('=').with_context(|| format!("--set {kv}: expected NAME=VALUE"))?;
                let x: f64 = v.parse().with_context(|| format!("--set {k}: not a number"))?;
                let index = |prefix: &str| -> Option<usize> {
                    k.strip_prefix(prefix)?.strip_suffix(']')?.parse::<usize>().ok().filter(|&i| i >= 1)
                };
                let set_coeff = |c: &mut Vec<f64>, i: usize| {
                    if c.len() < i {
                        c.resize(i, 0.0);
                    }
                    c[i - 1] = x;
                    while c.last() == Some(&0.0) {
                        c.pop();
                    }
                };
                if let Some(i) = index("a[") {
                    set_coeff(&mut model.arx.a, i);
                } else if let Some(i) = index("b[") {
                    set_coeff(&mut model.arx.b, i);
                } else {
                    match k {
                        "nk" => model.arx.nk = x as usize,
                        "deadzone.b_l" => model.deadzone.b_l = x,
                        "deadzone.b_r" => model.deadzone.b_r = x,
                        "deadzone.m_l" => model.deadzone.m_l = x,
                        "deadzone.m_r" => model.deadzone.m_r = x,
                        "y0" => y0 = x,
                        "Ts" => ts = x,
                        "poles.zeta" => spec.poles.zeta = x,
                        "poles.wn" => spec.poles.wn = x,
                        "lc" => spec.comp.lc = x,
                        "e_se" => spec.comp.e_se = x,
                        "u_max" => spec.u_max = x,
                        "mode" => {
                            spec.mode = match x as i32 {
                                1 => Mode::Pp,
                                2 => Mode::Ngidz,
                                3 => Mode::Ffidz,
                                m => bail!("mode {m} is not 1, 2 or 3"),
                            }
                        }
                        _ => bail!("unknown parameter {k}"),
                    }
                }
            }
            "-h" | "--help" => {
                println!(
                    "native_loop [--mode PP|NGIDZ|FFIDZ] [--step M] [--duration S] [--set NAME=VALUE]... [--jacobi] [--out FILE]"
                );
                return Ok(());
            }
            _ => bail!("unknown argument {a}"),
        }
    }
    model.validate().context("model")?;

    let mut ctrl = Controller::new(&model, &spec, ts).context("controller design")?;
    let mut plant = HammersteinSim::new(model, ts, y0);
    let n = (duration / ts).round() as usize + 1;
    let r = y0 + step;

    let mut w: Box<dyn Write> = match &out {
        Some(p) => Box::new(std::io::BufWriter::new(std::fs::File::create(p).with_context(|| p.clone())?)),
        None => Box::new(std::io::BufWriter::new(std::io::stdout().lock())),
    };
    writeln!(w, "time,r,u,y")?;
    let mut y_seen = 0.0; // the controller FMU's start value of y
    for k in 0..n {
        let t = k as f64 * ts;
        let y = plant.output();
        let u = ctrl.step(r, if jacobi { y_seen } else { y });
        writeln!(w, "{t},{r},{u},{y}")?;
        plant.step(u);
        y_seen = y;
    }
    w.flush()?;
    Ok(())
}
