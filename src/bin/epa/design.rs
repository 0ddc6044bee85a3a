//! `epa design` (see DESIGN.md §6): model.json → controller.json, with a short summary.

use std::path::PathBuf;

use anyhow::Context;
use epa::control::{Controller, ControllerFile, ControllerSpec, Mode};

use crate::cli::{CliError, CliResult};

#[derive(clap::Args)]
#[command(allow_negative_numbers = true)]
pub struct Args {
    /// The Hammerstein model (model.json, from `epa identify`).
    #[arg(long)]
    model: PathBuf,
    /// Where to write the controller document (controller.json).
    #[arg(long)]
    out: PathBuf,
    /// Damping ζ of the dominant closed-loop pole pair.
    #[arg(long, allow_hyphen_values = true)]
    zeta: Option<f64>,
    /// Natural frequency ωn of the dominant pair, rad/s.
    #[arg(long, allow_hyphen_values = true)]
    wn: Option<f64>,
    /// PP, NGIDZ or FFIDZ.
    #[arg(long, value_parser = parse_mode)]
    mode: Option<Mode>,
    /// FFIDZ chattering limiter, 0 < lc ≤ 1.
    #[arg(long, allow_hyphen_values = true)]
    lc: Option<f64>,
    /// FFIDZ band on |r − y|, m.
    #[arg(long = "e-se", allow_hyphen_values = true)]
    e_se: Option<f64>,
    /// Command limit, V.
    #[arg(long = "u-max", allow_hyphen_values = true)]
    u_max: Option<f64>,
}

fn parse_mode(s: &str) -> Result<Mode, String> {
    s.parse::<Mode>().map_err(|e| e.to_string())
}

pub fn run(args: Args) -> CliResult {
    crate::cli::output_file("--out", &args.out)?;
    let mf = crate::cli::model_for_design(&args.model)?;
    let mut spec = ControllerSpec::default();
    if let Some(v) = args.zeta {
        spec.poles.zeta = v;
    }
    if let Some(v) = args.wn {
        spec.poles.wn = v;
    }
    if let Some(v) = args.mode {
        spec.mode = v;
    }
    if let Some(v) = args.lc {
        spec.comp.lc = v;
    }
    if let Some(v) = args.e_se {
        spec.comp.e_se = v;
    }
    if let Some(v) = args.u_max {
        spec.u_max = v;
    }
    let model = mf.hammerstein();
    let ctrl = Controller::new(&model, &spec, mf.ts)
        .with_context(|| format!("designing for {}", args.model.display()))
        .map_err(CliError::input)?;
    let mut doc = ControllerFile::new(&ctrl);
    doc.source = Some(args.model.display().to_string());
    doc.save(&args.out).map_err(CliError::failure)?;

    let d = ctrl.design();
    let fmt = |v: &[f64]| {
        v.iter().map(|&c| format!("{:.6}", if c.abs() < 1e-12 { 0.0 } else { c })).collect::<Vec<_>>().join(", ")
    };
    println!("controller for {} (Ts = {} s), mode {}", args.model.display(), mf.ts, spec.mode);
    println!("  poles: zeta = {}, wn = {} rad/s", spec.poles.zeta, spec.poles.wn);
    println!("  F = [{}]", fmt(&d.f));
    println!("  G = [{}]", fmt(&d.g));
    println!("  H = {:.6}", d.h);
    let poles: Vec<String> = d
        .closed_loop_poles()
        .iter()
        .map(|z| {
            let re = if z.re.abs() < 1e-9 { 0.0 } else { z.re };
            if z.im.abs() < 1e-9 {
                format!("{re:.6}")
            } else {
                format!("{re:.6}{:+.6}i", z.im)
            }
        })
        .collect();
    println!("  closed-loop poles (z): {}", poles.join(", "));
    let stall = d.dead_band_stall_error(&model.deadzone);
    println!(
        "  static feedback gain G(1)/F(1) = {:.3} V/m; plain PP can stall anywhere within |e| ≤ {:.2} mm \
         (the dead band over that gain)",
        d.static_feedback_gain(),
        stall * 1e3
    );
    if spec.mode == Mode::Ffidz {
        println!("  FFIDZ: lc = {}, e_se = {} mm", spec.comp.lc, spec.comp.e_se * 1e3);
        if spec.comp.e_se < stall {
            println!(
                "  warning: e_se is below the PP stall error, so FFIDZ will not engage before the loop stalls \
                 (use --e-se {:.4} or more)",
                1.5 * stall
            );
        }
    }
    println!("wrote {}", args.out.display());
    Ok(())
}
