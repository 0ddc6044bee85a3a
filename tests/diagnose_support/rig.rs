//! The proof pipeline on the physics rig, as a user meets it: the plain Hammerstein model was
//! identified on the healthy rig (an identification recording, identification, a controller designed
//! from the model); later the rig has changed (the effect is switched on) and a closed-loop step test
//! no longer matches the model. Diagnosis reads only that model and that step test.
//!
//! Why the model comes from the healthy rig: an identification experiment on the changed rig folds
//! several effects into the plain model's own parameters (extra friction widens the fitted dead
//! zone, a direction asymmetry moves the two slopes apart, a dead time bends the ARX), leaving
//! nothing for a diagnosis to find.

use epa::control::{closed_loop, Controller, ControllerSpec, Mode, PoleSpec};
use epa::diagnose::{diagnose, Options, Outcome};
use epa::ident::{identify, record_closed_loop, Excitation, IdentConfig, PositionHold};
use epa::model::augmented::AugmentedModel;
use epa::model::{Hammerstein, ModelFile, Plant};
use epa::recording::Recording;
use epa::rig::{Effects, Rig, RigConfig, RigState};

pub const IDENT_S: f64 = 40.0;

/// The rig the proofs run on: the default rig with the seals' viscous friction only (100 N·s/m
/// instead of the default 350, which also counts the load carriage). The proofs were established
/// on this lower-friction cylinder; on the default rig the plain model fits a clean step test
/// better (0.5 s-ahead RMS ≈ 5 mm instead of ≈ 8 mm); there the dead-time proof holds with a
/// 5–7 ms low bias, while a 0.8 direction asymmetry is not found (docs/diagnosis-on-the-rig.md).
pub fn rig_config() -> RigConfig {
    RigConfig { viscous_n_s_per_m: 100.0, ..RigConfig::default() }
}
pub const STEPS_S: f64 = 36.0;

/// Random steps of 30–120 mm, both directions, from 0.25 m, turned back towards the middle
/// beyond [0.16, 0.34] m (levels stay inside (0.04, 0.46) m of the 0.5 m stroke); each held `hold` s.
pub fn steps(seed: u64, ts: f64, duration: f64, hold: f64) -> Vec<f64> {
    steps_sized(seed, ts, duration, hold, STEP_RANGE_M)
}

/// The proofs' step sizes, m.
pub const STEP_RANGE_M: (f64, f64) = (0.03, 0.12);

/// [`steps`] with step sizes drawn from `range` (m): the library's generator on the 0.5 m stroke.
pub fn steps_sized(seed: u64, ts: f64, duration: f64, hold: f64, range: (f64, f64)) -> Vec<f64> {
    epa::control::random_steps(seed, ts, duration, hold, range, 0.5)
}

/// Identification settings of the proofs: third-order ARX (the integrator and the rig's air-spring
/// resonance) with three B taps (the valve's spool lag), so a clean rig leaves less to explain, and
/// A fitted freely (`epa identify --free-arx`), as the proofs were calibrated. On models with A(1)
/// held at 0 (the identification's default) 17 of the 21 proofs in diagnose_rig.rs that use this
/// hold on every seed and 4 each miss one seed: a second finding beside the right one (2: a
/// friction charge that follows the rig's own dry friction, an asymmetry), or the parameter 1–3 %
/// outside its band (2). README, "The integrator".
pub fn ident_config() -> IdentConfig {
    IdentConfig { na: 3, nb: 3, integrator: false, ..IdentConfig::default() }
}

/// The step-test controller: plain pole placement (PP) with ζ = 1, ωn = 20 rad/s. PP sends no
/// dead-zone switching, so the recording is free of the command chatter that FFIDZ/NGIDZ produce
/// against the rig's air spring (chatter makes every recording look like it had a missing input
/// lag); it stalls a few mm short in the dead band, which does no harm to a diagnosis.
pub fn step_controller(cfg: &RigConfig) -> ControllerSpec {
    ControllerSpec {
        u_max: cfg.u_max,
        mode: Mode::Pp,
        poles: PoleSpec { zeta: 1.0, wn: 20.0 },
        ..ControllerSpec::default()
    }
}

pub struct Case {
    pub model: ModelFile,
    pub steps: Recording,
}

/// How a case is produced: the identification settings, the step-test controller, the reference
/// (the steps, or a sine), and how many seconds of it run as warm-up before the recorded
/// [`STEPS_S`]. Rig effects that act at a
/// time (a load change, a drift) count from the start of the warm-up.
#[derive(Clone, Debug)]
pub struct Pipeline {
    pub ident: IdentConfig,
    pub step_controller: ControllerSpec,
    pub warmup_s: f64,
    /// Step sizes of the step test, m.
    pub step_range_m: (f64, f64),
    /// Instead of the steps, a sine about `centre_m`: (amplitude m, frequency Hz). Not for the proofs:
    /// what a play needs, slow reversals, which a step test lacks (`diagnose_explore --sine`, and
    /// the test of what the diagnosis sees of a sensor play).
    pub sine: Option<(f64, f64)>,
    /// The periodic reference is a square wave (same amplitude and frequency) instead of a sine.
    pub square: bool,
    /// The periodic reference's centre, m (0.25: mid-stroke).
    pub centre_m: f64,
}

impl Pipeline {
    /// The proofs' pipeline on `cfg`: [`ident_config`], [`step_controller`], no warm-up.
    pub fn proofs(cfg: &RigConfig) -> Self {
        Pipeline {
            ident: ident_config(),
            step_controller: step_controller(cfg),
            warmup_s: 0.0,
            step_range_m: STEP_RANGE_M,
            sine: None,
            square: false,
            centre_m: 0.25,
        }
    }

    /// The richer model of the valve-saturation proof: fifth-order ARX with five B taps, and
    /// [`RICH_WARMUP_S`] s of steps run before the recorded step test. The richer ARX follows the
    /// pneumatic transient of the rig's moves better (clean 0.5 s-ahead RMS 2.8–5.4 mm on seeds
    /// 1–8, against 6.9–11.3 mm with `na = nb = 3`), so the clipped valve's slower moves stand out
    /// from a mere lower gain. It also follows the working state so closely that the first moves,
    /// from the initial chamber pressures, differ from it: without the warm-up a clean recording
    /// names a "load change" at 6 s (seed 1). Both parts are needed (`examples/diagnose_explore.rs`):
    /// with `na = nb = 3` and the warm-up, 3 V of saturation is named on 2 of 5 seeds (3.35 and
    /// 3.96 V) and misnamed as a dead time on a third.
    pub fn rich(cfg: &RigConfig) -> Self {
        Pipeline {
            ident: IdentConfig { na: 5, nb: 5, ..ident_config() },
            warmup_s: RICH_WARMUP_S,
            ..Pipeline::proofs(cfg)
        }
    }

    /// The reference of the recorded test and its warm-up: the steps, or the sine (square wave).
    pub fn reference(&self, seed: u64, ts: f64) -> Vec<f64> {
        let duration = STEPS_S + self.warmup_s;
        match self.sine {
            None => steps_sized(seed, ts, duration, 2.0, self.step_range_m),
            Some((amp, hz)) => {
                let n = (duration / ts).round() as usize;
                let wave = |phase: f64| {
                    let s = (std::f64::consts::TAU * phase).sin();
                    if self.square {
                        s.signum()
                    } else {
                        s
                    }
                };
                (0..n).map(|k| self.centre_m + amp * wave(hz * k as f64 * ts)).collect()
            }
        }
    }
}

/// Warm-up of the richer pipeline: steps run before the recorded step test, whose 36 s follow.
pub const RICH_WARMUP_S: f64 = 9.0;

/// Identification recording + identification on the healthy rig, then a closed-loop step test on
/// the rig with `effects` on.
pub fn record(cfg: &RigConfig, effects: &Effects, seed: u64) -> Case {
    record_with(cfg, effects, seed, &Pipeline::proofs(cfg))
}

/// The model identified on the rig with `effects` on: [`ident_recording`] of `seed`, identified
/// with `ident`.
pub fn identify_rig(cfg: &RigConfig, effects: &Effects, seed: u64, ident: &IdentConfig) -> ModelFile {
    identify(&ident_recording(cfg, effects, seed), ident).expect("identification").model_file("virtual rig")
}

/// The identification recording: the rich excitation of `seed` under a position hold at
/// mid-stroke for [`IDENT_S`], on the rig with `effects` on.
pub fn ident_recording(cfg: &RigConfig, effects: &Effects, seed: u64) -> Recording {
    let n = (IDENT_S / cfg.ts).round() as usize;
    let mut rig = Rig::new(cfg, effects, seed).expect("rig");
    let hold = PositionHold { u_max: cfg.u_max, y_ref: 0.5 * cfg.stroke_m, ..PositionHold::default() };
    rig.set_position(hold.y_ref).unwrap();
    let excitation = Excitation::rich(seed).samples(n, cfg.ts).unwrap();
    record_closed_loop(&mut rig, &excitation, &hold)
}

/// [`record`] with other identification settings, another step-test controller or a warm-up.
pub fn record_with(cfg: &RigConfig, effects: &Effects, seed: u64, pipeline: &Pipeline) -> Case {
    let model = identify_rig(cfg, &Effects::none(), seed, &pipeline.ident);
    let mut ctrl = Controller::new(&model.hammerstein(), &pipeline.step_controller, model.ts).expect("controller");
    let r = pipeline.reference(seed, cfg.ts);
    let mut rig = Rig::new(cfg, effects, seed + 1000).expect("rig");
    rig.set_position(r[0]).unwrap();
    let mut steps = closed_loop(&mut rig, &mut ctrl, &r);
    steps.drop_first((pipeline.warmup_s / cfg.ts).round() as usize);
    Case { model, steps }
}

/// The step test of [`record_with`], stepped here so that the rig's state can be read along it.
pub struct Trace {
    /// The model identified on the healthy rig.
    pub model: Hammerstein,
    /// Per recorded sample (after the warm-up): the command, the reading, and the rig's state
    /// when it was read.
    pub u: Vec<f64>,
    pub y: Vec<f64>,
    pub states: Vec<RigState>,
}

/// [`record_with`]'s step test with the rig's state at every sample (for the physics examples).
pub fn trace_with(cfg: &RigConfig, effects: &Effects, seed: u64, pipeline: &Pipeline) -> Trace {
    let model = identify_rig(cfg, &Effects::none(), seed, &pipeline.ident).hammerstein();
    let mut ctrl = Controller::new(&model, &pipeline.step_controller, cfg.ts).expect("controller");
    let r = pipeline.reference(seed, cfg.ts);
    let mut rig = Rig::new(cfg, effects, seed + 1000).expect("rig");
    rig.set_position(r[0]).unwrap();
    let (mut u, mut y, mut states) = (vec![], vec![], vec![]);
    for &rk in &r {
        let yk = rig.output();
        states.push(rig.state());
        let uk = ctrl.step(rk, yk);
        u.push(uk);
        y.push(yk);
        rig.step(uk);
    }
    let k0 = (pipeline.warmup_s / cfg.ts).round() as usize;
    Trace { model, u: u.split_off(k0), y: y.split_off(k0), states: states.split_off(k0) }
}

/// Steady velocity of `m` at 2.5 V, m/s (the physics examples' measure of the velocity gain).
pub fn steady_velocity(m: &Hammerstein, ts: f64) -> f64 {
    let y = AugmentedModel { base: m.clone(), ts, effects: vec![] }.simulate(&[2.5; 100], 0.0);
    (y[99] - y[69]) / (30.0 * ts)
}

/// The plain model's `k`-step-ahead RMS on `rec`, mm, without its first `skip` samples.
pub fn rms_mm(m: &Hammerstein, ts: f64, rec: &Recording, k: usize, skip: usize) -> f64 {
    let p = AugmentedModel { base: m.clone(), ts, effects: vec![] }.predict(&rec.u, &rec.y, k);
    let n = rec.y.len() - skip;
    1e3 * ((skip..rec.y.len()).map(|t| (rec.y[t] - p[t]).powi(2)).sum::<f64>() / n as f64).sqrt()
}

pub fn run(case: &Case, seed: u64) -> Outcome {
    diagnose(&case.model, &case.steps, &Options { seed, ..Default::default() }, &|_| {}).expect("diagnosis")
}
