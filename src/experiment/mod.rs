//! `epa experiment`, the main job: on the virtual rig at the nominal load, record an identification
//! experiment, identify the Hammerstein model, design the controller, then (a) compare PP, NGIDZ and
//! FFIDZ on a 100 mm step and (b) run FFIDZ over the paper's 5 loads × 4 distances.
//!
//! As in the paper, one controller — designed once from the model identified at the nominal load —
//! serves every load: the sweep measures its robustness, not a re-tuned design per load.

pub mod paper;
pub mod report;
pub mod trend;

use rayon::prelude::*;
use serde::Serialize;

use crate::control::{closed_loop, step_metrics, step_reference, Controller, ControllerSpec, Mode, StepMetrics};
use crate::ident::{identify, record_closed_loop, Excitation, IdentConfig, Identification, PositionHold};
use crate::model::ModelFile;
use crate::recording::Recording;
use crate::rig::{Effects, Rig, RigConfig};

#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    #[error("virtual rig: {0}")]
    Rig(#[from] crate::rig::RigError),
    #[error("identification: {0}")]
    Ident(#[from] crate::ident::IdentError),
    #[error("controller: {0}")]
    Control(#[from] crate::control::ControlError),
}

/// What the experiment does; `Default` is the paper's experiment on the nominal virtual rig (with the
/// ARX identified as an integrator, A(1) = 0, where the paper fits A freely: README, "The integrator").
#[derive(Clone, Debug)]
pub struct ExperimentConfig {
    /// The rig at the nominal (identification and design) load.
    pub rig: RigConfig,
    pub seed: u64,
    /// Length of the identification recording, s.
    pub ident_duration_s: f64,
    pub ident: IdentConfig,
    pub spec: ControllerSpec,
    /// Position the piston rests at before each step, m (leaves room for a 200 mm step).
    pub y_start: f64,
    /// Time of the step after the start of each run, s.
    pub t_step: f64,
    /// Length of each step run, s.
    pub run_s: f64,
    /// Step distance of the controller comparison, m.
    pub comparison_distance: f64,
    pub loads_kg: Vec<f64>,
    pub distances_m: Vec<f64>,
}

impl Default for ExperimentConfig {
    fn default() -> Self {
        ExperimentConfig {
            rig: RigConfig::default(),
            seed: 1,
            ident_duration_s: 60.0,
            ident: IdentConfig::default(),
            spec: ControllerSpec::default(),
            y_start: 0.15,
            t_step: 0.5,
            run_s: 3.0,
            comparison_distance: 0.1,
            loads_kg: paper::LOADS_KG.to_vec(),
            distances_m: paper::DISTANCES_MM.iter().map(|d| d / 1000.0).collect(),
        }
    }
}

/// One closed-loop step run and its figures.
#[derive(Clone, Debug)]
pub struct StepRun {
    pub mode: Mode,
    pub load_kg: f64,
    pub distance_m: f64,
    pub metrics: StepMetrics,
    pub recording: Recording,
}

/// Everything the experiment produced.
#[derive(Clone, Debug)]
pub struct ExperimentResult {
    pub ident_recording: Recording,
    pub identification: Identification,
    pub model: ModelFile,
    pub controller: Controller,
    /// PP, NGIDZ, FFIDZ on the comparison step at the nominal load.
    pub comparison: Vec<StepRun>,
    /// FFIDZ over loads × distances (load-major order).
    pub sweep: Vec<StepRun>,
}

/// Record the identification experiment: a rich multisine plus random steps, with the weak position
/// feedback that keeps the piston inside the stroke.
pub fn record_identification(cfg: &ExperimentConfig) -> Result<Recording, ExperimentError> {
    let mut rig = Rig::new(&cfg.rig, &Effects::none(), cfg.seed)?;
    let hold = PositionHold { u_max: cfg.rig.u_max, y_ref: 0.5 * cfg.rig.stroke_m, ..PositionHold::default() };
    rig.set_position(hold.y_ref)?;
    let n = (cfg.ident_duration_s / cfg.rig.ts).round() as usize;
    let excitation = Excitation::rich(cfg.seed).samples(n, cfg.rig.ts)?;
    Ok(record_closed_loop(&mut rig, &excitation, &hold))
}

/// One step run of `ctrl` (reset first) on the rig with the given load.
pub fn step_run(
    cfg: &ExperimentConfig,
    ctrl: &Controller,
    mode: Mode,
    load_kg: f64,
    distance_m: f64,
) -> Result<StepRun, ExperimentError> {
    let rig_cfg = RigConfig { load_kg, ..cfg.rig.clone() };
    // Same noise seed for every run: the runs differ only by what is compared.
    let mut rig = Rig::new(&rig_cfg, &Effects::none(), cfg.seed.wrapping_add(1000))?;
    rig.set_position(cfg.y_start)?;
    let spec = ControllerSpec { mode, ..*ctrl.spec() };
    let mut ctrl = Controller::new(ctrl.model(), &spec, ctrl.ts())?;
    let r = step_reference(rig_cfg.ts, cfg.y_start, distance_m, cfg.t_step, cfg.run_s);
    let recording = closed_loop(&mut rig, &mut ctrl, &r);
    let metrics = step_metrics(&recording.time, &recording.y, cfg.y_start + distance_m, cfg.t_step)?;
    Ok(StepRun { mode, load_kg, distance_m, metrics, recording })
}

/// Run the whole experiment. `progress(done, total, what)` is called as work completes.
pub fn run(
    cfg: &ExperimentConfig,
    progress: &(dyn Fn(usize, usize, &str) + Sync),
) -> Result<ExperimentResult, ExperimentError> {
    let total = 2 + 3 + cfg.loads_kg.len() * cfg.distances_m.len();
    let done = std::sync::atomic::AtomicUsize::new(0);
    let tick = |what: &str| progress(done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1, total, what);

    let ident_recording = record_identification(cfg)?;
    tick("identification recording");
    let identification = identify(&ident_recording, &cfg.ident)?;
    let model = identification.model_file(&format!(
        "virtual rig, load {} kg, {} s rich multisine + random steps under position hold, seed {}",
        cfg.rig.load_kg, cfg.ident_duration_s, cfg.seed
    ));
    tick("identification");
    let controller = Controller::new(&identification.model, &cfg.spec, cfg.rig.ts)?;

    let comparison = [Mode::Pp, Mode::Ngidz, Mode::Ffidz]
        .par_iter()
        .map(|&mode| {
            let run = step_run(cfg, &controller, mode, cfg.rig.load_kg, cfg.comparison_distance);
            tick(mode.name());
            run
        })
        .collect::<Result<Vec<_>, _>>()?;
    let cases: Vec<(f64, f64)> =
        cfg.loads_kg.iter().flat_map(|&l| cfg.distances_m.iter().map(move |&d| (l, d))).collect();
    let sweep = cases
        .par_iter()
        .map(|&(load, d)| {
            let run = step_run(cfg, &controller, Mode::Ffidz, load, d);
            tick("sweep");
            run
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(ExperimentResult { ident_recording, identification, model, controller, comparison, sweep })
}

/// The machine-readable summary (`summary.json`): keys `model`, `comparison`, `sweep` as the
/// issue fixes them, plus the controller design and the paper's figures for reference.
#[derive(Serialize)]
pub struct Summary<'a> {
    pub model: &'a ModelFile,
    pub controller: SummaryController<'a>,
    pub comparison: std::collections::BTreeMap<&'static str, StepMetrics>,
    pub sweep: Vec<SweepEntry>,
}

#[derive(Serialize)]
pub struct SummaryController<'a> {
    pub spec: &'a ControllerSpec,
    pub f: &'a [f64],
    pub g: &'a [f64],
    pub h: f64,
}

#[derive(Serialize)]
pub struct SweepEntry {
    pub load_kg: f64,
    pub distance_mm: f64,
    #[serde(flatten)]
    pub metrics: StepMetrics,
}

impl ExperimentResult {
    pub fn summary(&self) -> Summary<'_> {
        let d = self.controller.design();
        Summary {
            model: &self.model,
            controller: SummaryController { spec: self.controller.spec(), f: &d.f, g: &d.g, h: d.h },
            comparison: self.comparison.iter().map(|r| (r.mode.name(), r.metrics)).collect(),
            sweep: self
                .sweep
                .iter()
                .map(|r| SweepEntry { load_kg: r.load_kg, distance_mm: r.distance_m * 1000.0, metrics: r.metrics })
                .collect(),
        }
    }
}
