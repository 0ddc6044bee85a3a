//! `epa experiment [--out DIR]`: the main job on the embedded virtual rig (see `epa::experiment`).

use std::io::IsTerminal;
use std::path::PathBuf;

use epa::experiment::{self, report, ExperimentConfig};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use crate::cli::{CliError, CliResult};

#[derive(clap::Args)]
#[command(allow_negative_numbers = true)]
pub struct Args {
    /// Folder for summary.json, model.json, traces (CSV) and plots (PNG).
    #[arg(long, default_value = "out/experiment")]
    out: PathBuf,
    /// Seed of the rig's sensor noise and of the excitation.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Nominal load (identification and design), kg.
    #[arg(long)]
    load: Option<f64>,
    /// Print summary.json to stdout instead of the tables.
    #[arg(long)]
    json: bool,
    /// Fit A freely (as `epa identify --free-arx`, the paper's form) instead of holding A(1) = 0.
    /// The controller defaults were tuned on the integrator (README, "The integrator").
    #[arg(long)]
    free_arx: bool,
}

pub fn run(args: Args) -> CliResult {
    crate::cli::output_dir(&args.out)?;
    let mut cfg = ExperimentConfig { seed: args.seed, ..ExperimentConfig::default() };
    cfg.ident.integrator = !args.free_arx;
    if let Some(load) = args.load {
        if !(load.is_finite() && load >= 0.0) {
            return Err(CliError::input(anyhow::anyhow!("--load must be a non-negative mass in kg (got {load})")));
        }
        cfg.rig.load_kg = load;
    }
    let bar = ProgressBar::new(0);
    if std::io::stderr().is_terminal() {
        bar.set_style(ProgressStyle::with_template("{bar:40} {pos}/{len} {msg}").expect("template"));
    } else {
        bar.set_draw_target(ProgressDrawTarget::hidden());
    }
    let started = std::time::Instant::now();
    let result = experiment::run(&cfg, &|done, total, what| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
        bar.set_message(what.to_string());
    })
    .map_err(CliError::failure)?;
    bar.finish_and_clear();
    let files = report::write(&result, &args.out).map_err(CliError::failure)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&result.summary()).map_err(CliError::failure)?);
        return Ok(());
    }
    let m = &result.model;
    println!("Identified on the virtual rig at {} kg ({} samples):", cfg.rig.load_kg, result.ident_recording.len());
    println!(
        "  dead-zone b_l = {:.3} V, b_r = {:.3} V, m_l = {:.3}, m_r = {:.3}; A = {:?}, B = {:?}, nk = {}",
        m.deadzone.b_l, m.deadzone.b_r, m.deadzone.m_l, m.deadzone.m_r, m.arx.a, m.arx.b, m.arx.nk
    );
    if let Some(f) = &m.fit {
        println!(
            "  fit on held-out data: {:.1} % one-step, {:.1} % {}-step, {:.1} % free run",
            f.one_step_fit_pct, f.k_step_fit_pct, f.k_step_horizon, f.free_run_fit_pct
        );
    }
    println!();
    print!("{}", report::tables(&result));
    println!();
    println!("Wrote {} files to {} in {:.1} s", files.len(), args.out.display(), started.elapsed().as_secs_f64());
    Ok(())
}
