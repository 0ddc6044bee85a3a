//! `epa identify --recording R.csv --out model.json`: identify a Hammerstein model (DESIGN.md §6).

use std::path::PathBuf;

use anyhow::anyhow;
use epa::ident::{identify, EndStops, IdentConfig, PredictionCost};

use crate::cli::{CliError, CliResult};

#[derive(clap::Args)]
#[command(allow_negative_numbers = true)]
pub struct Args {
    /// Recording CSV (time,[r,]u,y).
    #[arg(long)]
    recording: PathBuf,
    /// Where to write model.json.
    #[arg(long)]
    out: PathBuf,
    /// Order of A (number of poles).
    #[arg(long, default_value_t = 3)]
    na: usize,
    /// Number of B coefficients.
    #[arg(long, default_value_t = 1)]
    nb: usize,
    /// Input delay in samples.
    #[arg(long, default_value_t = 1)]
    nk: usize,
    /// PSO seed (same seed, same model).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// PSO swarm size.
    #[arg(long, default_value_t = 30)]
    particles: usize,
    /// PSO iterations.
    #[arg(long, default_value_t = 100)]
    iterations: usize,
    /// PSO inertia weight w (default: Clerc and Kennedy's constriction, 0.7298).
    #[arg(long)]
    inertia: Option<f64>,
    /// PSO cognitive coefficient c1, the pull to a particle's own best (default 1.49618).
    #[arg(long)]
    c1: Option<f64>,
    /// PSO social coefficient c2, the pull to the swarm's best (default 1.49618).
    #[arg(long)]
    c2: Option<f64>,
    /// Fraction of the recording used for fitting (the rest validates).
    #[arg(long, default_value_t = 0.7)]
    fit_fraction: f64,
    /// Horizon of the k-step fit figure, samples.
    #[arg(long, default_value_t = 50)]
    horizon: usize,
    /// Minimise the k-step (this horizon) instead of the one-step prediction error.
    #[arg(long)]
    cost_horizon: Option<usize>,
    /// Lower end stop, m.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    stroke_min: f64,
    /// Upper end stop, m.
    #[arg(long, default_value_t = 0.5, allow_hyphen_values = true)]
    stroke_max: f64,
    /// Reject samples closer than this to an end stop, m.
    #[arg(long, default_value_t = 0.005)]
    stop_margin: f64,
    /// Keep samples at the end stops (e.g. a recording in other coordinates).
    #[arg(long)]
    no_stop_rejection: bool,
    /// Fit A freely, as MATLAB's arx and the paper do, instead of holding A(1) = 0 (one root of A
    /// exactly at z = 1: the cylinder's position integrates its velocity). For a plant with a
    /// spring; on a cylinder the free fit's small A(1) ≠ 0 makes the designed loop settle about
    /// A(1)F(1)/T(1) of the absolute position off target (README, "The integrator").
    #[arg(long)]
    free_arx: bool,
    /// Forgetting factor λ of the final RLS pass, in (0, 1]: below 1 the ARX weights the last
    /// ≈ 1/(1 − λ) fitting samples most (a rig that changed during the recording).
    #[arg(long, default_value_t = 1.0)]
    lambda: f64,
    /// Print the result as JSON (the model file's content) instead of text.
    #[arg(long)]
    json: bool,
    /// Use only the longest stretch of rows whose `status` is `ok` (an `epa daq` recording with
    /// stale or fault rows, which is refused without it).
    #[arg(long)]
    only_ok: bool,
}

pub fn run(a: Args) -> CliResult {
    crate::cli::output_file("--out", &a.out)?;
    let (rec, source) = crate::cli::read_measured(&a.recording, a.only_ok)?;
    let mut cfg = IdentConfig {
        na: a.na,
        nb: a.nb,
        nk: a.nk,
        fit_fraction: a.fit_fraction,
        k_step_horizon: a.horizon,
        integrator: !a.free_arx,
        rls_lambda: a.lambda,
        ..Default::default()
    };
    cfg.pso.seed = a.seed;
    cfg.pso.particles = a.particles;
    cfg.pso.iterations = a.iterations;
    cfg.pso.inertia = a.inertia.unwrap_or(cfg.pso.inertia);
    cfg.pso.c1 = a.c1.unwrap_or(cfg.pso.c1);
    cfg.pso.c2 = a.c2.unwrap_or(cfg.pso.c2);
    if let Some(k) = a.cost_horizon {
        cfg.cost = PredictionCost::KStep(k);
        cfg.pso.parallel = true; // a prediction pass per candidate: worth the threads
    }
    cfg.end_stops = if a.no_stop_rejection {
        None
    } else {
        Some(EndStops { lower: a.stroke_min, upper: a.stroke_max, margin: a.stop_margin })
    };
    let file = a.recording.display().to_string();
    let id = identify(&rec, &cfg).map_err(|e| {
        // A setting out of range is the flags' fault, not the recording's: no file name on it.
        let err = if matches!(e, epa::ident::IdentError::Config(_)) { anyhow!("{e}") } else { anyhow!("{file}: {e}") };
        if e.is_input() {
            CliError::Input(err)
        } else {
            CliError::Failure(err)
        }
    })?;
    let mf = id.model_file(&source);
    mf.save(&a.out).map_err(CliError::failure)?;
    // Written all the same (it is what the data gave), but a model that predicts its own held-out
    // tail worse than that tail's mean would mislead a design or a diagnosis without this line.
    if id.fit.k_step_fit_pct < 0.0 {
        eprintln!(
            "warning: the model predicts the held-out tail worse than that tail's mean ({}-step fit {:.0} %): \
             {file} ({:.1} s) is too short or too little excited to identify from; `epa rig --kind ident` \
             records 60 s of a rich command",
            id.fit.k_step_horizon,
            id.fit.k_step_fit_pct,
            id.n_samples as f64 * id.ts
        );
    }
    if a.json {
        println!("{}", mf.to_json());
        return Ok(());
    }
    let m = &id.model;
    let fmt = |v: &[f64]| v.iter().map(|x| format!("{x:.6e}")).collect::<Vec<_>>().join(", ");
    println!("identified {} ({} samples, Ts = {} s)", file, id.n_samples, id.ts);
    println!(
        "dead-zone: b_l = {:.4} V, b_r = {:.4} V, m_l = {:.4}, m_r = {:.4}  ({})",
        m.deadzone.b_l,
        m.deadzone.b_r,
        m.deadzone.m_l,
        m.deadzone.m_r,
        epa::model::DeadZone::NORMALISATION
    );
    println!("ARX: na = {}, nb = {}, nk = {}", m.arx.na(), m.arx.nb(), m.arx.nk);
    println!("  a = [{}]", fmt(&m.arx.a));
    println!("  b = [{}]", fmt(&m.arx.b));
    let a_at_1 = 1.0 + m.arx.a.iter().sum::<f64>();
    if !a.free_arx {
        println!(
            "  A(1) = 0 (to {:.0e}): an integrator (without --free-arx), so no operating point",
            a_at_1.abs().max(1e-16)
        );
    } else {
        println!("  A(1) = {a_at_1:.3e}, about the operating point y0 = {} m", id.y0);
    }
    let f = &id.fit;
    println!("fit on the held-out tail (samples {}..{}), NRMSE %:", id.fit_end, id.n_samples);
    println!("  one-step         {:8.3}", f.one_step_fit_pct);
    println!("  {:>3}-step         {:8.3}", f.k_step_horizon, f.k_step_fit_pct);
    println!("  free run         {:8.3}", f.free_run_fit_pct);
    println!(
        "samples: {} fitting rows used, {} rejected near the end stops; PSO {} evaluations, best cost {:.4e} m²",
        f.samples_used, f.samples_rejected, id.pso.evaluations, id.pso.best_cost
    );
    println!("final RLS vs batch least squares: relative difference {:.2e}", id.rls_ls_rel_diff);
    for n in &id.notes {
        println!("note: {n}");
    }
    println!("wrote {}", a.out.display());
    Ok(())
}
