//! PP vs NGIDZ vs FFIDZ on a Hammerstein plant with a dead-zone (the paper's section 4.1, in
//! simulation). References are the steady-state (stall) formulas derived in the module docs of
//! `epa::control`, checked against the simulation, and the paper's qualitative trends.
//!
//! Plant: dead-zone b_l = −1.0 V, b_r = 0.8 V (the virtual rig's spool overlap), integrating ARX
//! A = 1 − 1.6 q⁻¹ + 0.6 q⁻², nk = 1, Ts = 0.01 s, with two valve gains b: 0.002 (the lead's example)
//! and 0.0007 (≈ 0.17 m/s per volt beyond the band, the rig's ≈ 0.7 m/s full-opening speed), and
//! Gaussian position noise σ = 20 µm (the rig's sensor).

use epa::control::{
    closed_loop, step_metrics, step_reference, CompensatorParams, Controller, ControllerSpec, Mode, PoleSpec,
};
use epa::model::{Arx, DeadZone, Hammerstein, HammersteinSim, Plant};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// The design these synthetic-plant checks were derived for (ζ = 2, ωn = 35 rad/s, lc = 0.8,
/// e_se = 50 mm): the analytic stall/residual formulas below are evaluated for it. The library's
/// defaults are tuned on the virtual rig instead (tests/experiment_paper.rs checks those).
fn tuned() -> ControllerSpec {
    ControllerSpec {
        poles: PoleSpec { zeta: 2.0, wn: 35.0 },
        comp: CompensatorParams { lc: 0.8, e_se: 0.05 },
        ..ControllerSpec { mode: Mode::Ffidz, ..Default::default() }
    }
}
const TS: f64 = 0.01;
const Y0: f64 = 0.2;
const T_STEP: f64 = 0.5;
const DURATION: f64 = 4.5;
const NOISE: f64 = 20e-6;
const B_R: f64 = 0.8;
const B_L: f64 = -1.0;

fn hammerstein(scale: f64, b: f64, lag: f64) -> Hammerstein {
    Hammerstein::new(
        DeadZone::new(B_L * scale, B_R * scale, 1.0, 1.0).unwrap(),
        Arx::new(vec![-(1.0 + lag), lag], vec![b], 1).unwrap(),
    )
    .unwrap()
}

/// A plant whose measurement carries seeded Gaussian noise, drawn once per sample.
struct Noisy {
    inner: HammersteinSim,
    rng: ChaCha8Rng,
    dist: Normal<f64>,
    current: f64,
}

impl Noisy {
    fn new(model: Hammerstein, sigma: f64, seed: u64) -> Self {
        let mut n = Noisy {
            inner: HammersteinSim::new(model, TS, Y0),
            rng: ChaCha8Rng::seed_from_u64(seed),
            dist: Normal::new(0.0, sigma.max(1e-300)).unwrap(),
            current: 0.0,
        };
        n.current = if sigma > 0.0 { n.dist.sample(&mut n.rng) } else { 0.0 };
        n
    }
}

impl Plant for Noisy {
    fn output(&self) -> f64 {
        self.inner.output() + self.current
    }
    fn step(&mut self, u: f64) {
        self.inner.step(u);
        if self.dist.std_dev() > 1e-200 {
            self.current = self.dist.sample(&mut self.rng);
        }
    }
    fn ts(&self) -> f64 {
        TS
    }
}

struct Outcome {
    sse_mm: f64,
    overshoot_pct: f64,
    rise_s: f64,
    /// Sign changes of u over the last second (steady state).
    sign_changes: usize,
    /// True position at the end minus the target (m).
    final_error: f64,
}

fn run(model: &Hammerstein, plant: &Hammerstein, spec: &ControllerSpec, step: f64, noise: f64) -> Outcome {
    let mut ctrl = Controller::new(model, spec, TS).unwrap();
    let mut p = Noisy::new(plant.clone(), noise, 7);
    let r = step_reference(TS, Y0, step, T_STEP, DURATION);
    let rec = closed_loop(&mut p, &mut ctrl, &r);
    // Metrics on the noise-free position (the figure of merit is where the piston is).
    let mut clean = HammersteinSim::new(plant.clone(), TS, Y0);
    let y: Vec<f64> = rec
        .u
        .iter()
        .map(|&u| {
            let y = clean.output();
            clean.step(u);
            y
        })
        .collect();
    let m = step_metrics(&rec.time, &y, Y0 + step, T_STEP).unwrap();
    let tail = &rec.u[rec.u.len() - (1.0 / TS) as usize..];
    let sign_changes = tail.windows(2).filter(|w| (w[0] > 0.0) != (w[1] > 0.0)).count();
    Outcome {
        sse_mm: m.sse_mm,
        overshoot_pct: m.overshoot_pct,
        rise_s: m.rise_s,
        sign_changes,
        final_error: y[y.len() - 1] - (Y0 + step),
    }
}

/// The stall formulas give where the valve closes for good on a slow approach. The derivative part
/// of G closes it slightly earlier while the piston still moves, and the piston coasts a little
/// further (the lag pole), so the formula is an upper bound that the stop lies just below.
fn assert_stall(sse_mm: f64, pred_mm: f64, what: &str) {
    assert!(
        sse_mm <= 1.01 * pred_mm + 0.05 && sse_mm >= 0.85 * pred_mm,
        "{what}: sse {sse_mm:.3} mm vs stall formula {pred_mm:.3} mm"
    );
}

fn spec(mode: Mode) -> ControllerSpec {
    ControllerSpec { mode, ..tuned() }
}

/// K = G(1)/F(1), the loop's static gain at rest (V/m).
fn static_gain(model: &Hammerstein) -> f64 {
    Controller::new(model, &tuned(), TS).unwrap().design().static_feedback_gain()
}

#[test]
fn exact_model_pp_stalls_ngidz_cancels_but_chatters_ffidz_rests() {
    for b in [0.002, 0.0007] {
        let truth = hammerstein(1.0, b, 0.6);
        let k = static_gain(&truth);
        let lc = tuned().comp.lc;
        let pp = run(&truth, &truth, &spec(Mode::Pp), 0.1, NOISE);
        let ng = run(&truth, &truth, &spec(Mode::Ngidz), 0.1, NOISE);
        let ff = run(&truth, &truth, &spec(Mode::Ffidz), 0.1, NOISE);
        println!(
            "b = {b}: K = {k:.2} V/m; sse PP {:.3} mm, NGIDZ {:.3} mm, FFIDZ {:.3} mm; sign changes of u in the last second: \
             PP {}, NGIDZ {}, FFIDZ {}",
            pp.sse_mm, ng.sse_mm, ff.sse_mm, pp.sign_changes, ng.sign_changes, ff.sign_changes
        );
        // PP stops where u_pp = K e falls to the right break point: e = b_r / K.
        let pp_pred = B_R / k * 1e3;
        assert_stall(pp.sse_mm, pp_pred, "PP");
        assert!(pp.final_error < 0.0, "PP stops short of the target");
        // NGIDZ on the exact model cancels the dead band: error at the noise level…
        assert!(ng.sse_mm < 0.05, "NGIDZ sse {}", ng.sse_mm);
        // … but its command flips between ≈ b_l and ≈ b_r with the sign of u_pp (noise suffices).
        assert!(ng.sign_changes >= 20, "NGIDZ sign changes {}", ng.sign_changes);
        // FFIDZ (lc < 1) rests short of the target, within the static bound, with a steady command.
        let ff_bound = (B_R - lc * B_R) / ((1.0 + lc) * k) * 1e3;
        assert!(ff.sse_mm <= ff_bound + 0.05 && ff.final_error < 0.0, "FFIDZ {} vs bound {ff_bound}", ff.sse_mm);
        assert!(ff.sign_changes <= 1, "FFIDZ sign changes {}", ff.sign_changes);
        assert!(ng.sign_changes > ff.sign_changes);
        assert!(ff.sse_mm < pp.sse_mm / 5.0);
    }
}

#[test]
fn paper_ordering_when_the_plant_dead_band_is_wider_than_identified() {
    // The plant shows a wider dead band at rest than the model knows (stiction at breakaway, a
    // conservatively identified dead-zone): ratio = model/plant break points < lc.
    let lc = tuned().comp.lc;
    for b in [0.002, 0.0007] {
        let truth = hammerstein(1.0, b, 0.6);
        for ratio in [0.5, 0.6, 0.7] {
            assert!(ratio < lc);
            let model = hammerstein(ratio, b, 0.6);
            let k = static_gain(&model);
            let pp = run(&model, &truth, &spec(Mode::Pp), 0.1, NOISE);
            let ng = run(&model, &truth, &spec(Mode::Ngidz), 0.1, NOISE);
            let ff = run(&model, &truth, &spec(Mode::Ffidz), 0.1, NOISE);
            println!(
                "b = {b}, model/plant dead band {ratio}: sse PP {:.3} mm, NGIDZ {:.3} mm, FFIDZ {:.3} mm \
                 (FFIDZ vs PP −{:.1} %, vs NGIDZ −{:.1} %)",
                pp.sse_mm,
                ng.sse_mm,
                ff.sse_mm,
                100.0 * (1.0 - ff.sse_mm / pp.sse_mm),
                100.0 * (1.0 - ff.sse_mm / ng.sse_mm)
            );
            assert!(ff.sse_mm < ng.sse_mm && ng.sse_mm < pp.sse_mm, "ordering FFIDZ < NGIDZ < PP");
            // NGIDZ leaves the part of the band it does not know: e = (b − b̂)/K.
            let ng_pred = (1.0 - ratio) * B_R / k * 1e3;
            assert_stall(ng.sse_mm, ng_pred, "NGIDZ");
            let ff_bound = (B_R - lc * ratio * B_R) / ((1.0 + lc) * k) * 1e3;
            assert!(ff.sse_mm <= ff_bound + 0.05, "FFIDZ {} vs bound {ff_bound}", ff.sse_mm);
            assert!(ff.overshoot_pct < 0.5, "FFIDZ overshoot {}", ff.overshoot_pct);
        }
    }
}

#[test]
fn ngidz_wins_when_lc_is_below_the_identified_fraction() {
    // The criterion's other side: with b̂/b = 0.9 > lc = 0.8, FFIDZ's residual band is the larger one.
    let truth = hammerstein(1.0, 0.002, 0.6);
    let model = hammerstein(0.9, 0.002, 0.6);
    let ng = run(&model, &truth, &spec(Mode::Ngidz), 0.1, NOISE);
    let ff = run(&model, &truth, &spec(Mode::Ffidz), 0.1, NOISE);
    println!("model/plant 0.9: NGIDZ {:.3} mm, FFIDZ {:.3} mm", ng.sse_mm, ff.sse_mm);
    assert!(ng.sse_mm < ff.sse_mm);
    // … and raising lc above the fraction turns it round.
    let s = ControllerSpec { comp: CompensatorParams { lc: 0.95, ..tuned().comp }, ..spec(Mode::Ffidz) };
    let ff95 = run(&model, &truth, &s, 0.1, NOISE);
    println!("  with lc = 0.95: FFIDZ {:.3} mm", ff95.sse_mm);
    assert!(ff95.sse_mm < ng.sse_mm);
}

#[test]
fn ffidz_without_overshoot_on_all_distances_and_heavier_loads() {
    // A heavier load slows the plant's lag pole; the controller stays designed for the nominal 0.6.
    for b in [0.002, 0.0007] {
        let model = hammerstein(1.0, b, 0.6);
        let (k, lc) = (static_gain(&model), tuned().comp.lc);
        for lag in [0.6, 0.7, 0.8] {
            let truth = hammerstein(1.0, b, lag);
            for d in [0.025, 0.05, 0.1, 0.2, -0.025, -0.1, -0.2] {
                let ff = run(&model, &truth, &spec(Mode::Ffidz), d, NOISE);
                assert!(ff.overshoot_pct < 0.5, "b {b} lag {lag} step {d}: overshoot {}", ff.overshoot_pct);
                let band = if d > 0.0 { B_R } else { -B_L };
                let bound = (1.0 - lc) * band / ((1.0 + lc) * k) * 1e3;
                assert!(ff.sse_mm <= bound + 0.05, "b {b} lag {lag} step {d}: sse {} vs bound {bound}", ff.sse_mm);
            }
        }
    }
}

/// 10–90 % rise time of the continuous two-pole step response with damping ζ > 1 and ωn: the
/// poles the design maps to z = e^{sTs}. Found by bisection on the closed form.
fn two_pole_rise(zeta: f64, wn: f64) -> f64 {
    let r = (zeta * zeta - 1.0).sqrt();
    let (p1, p2) = (wn * (zeta - r), wn * (zeta + r));
    let y = |t: f64| 1.0 - (p2 * (-p1 * t).exp() - p1 * (-p2 * t).exp()) / (p2 - p1);
    let crossing = |level: f64| {
        let (mut lo, mut hi) = (0.0, 100.0 / p1);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if y(mid) < level {
                lo = mid
            } else {
                hi = mid
            }
        }
        lo
    };
    crossing(0.9) - crossing(0.1)
}

#[test]
fn tuned_poles_rise_as_the_continuous_two_pole_response_without_overshoot_on_a_linear_model() {
    let PoleSpec { zeta, wn } = tuned().poles;
    let want = two_pole_rise(zeta, wn);
    assert!((0.2..0.3).contains(&want), "ζ 2, ωn 35 rad/s: {want} s"); // 2.2 / (ωn (ζ − √(ζ² − 1))) ≈ 0.234
    for b in [0.002, 0.0007] {
        let linear = Hammerstein::new(DeadZone::identity(), Arx::new(vec![-1.6, 0.6], vec![b], 1).unwrap()).unwrap();
        let o = run(&linear, &linear, &spec(Mode::Pp), 0.1, 0.0);
        println!(
            "b = {b}: linear rise {:.4} s (continuous two-pole {want:.4} s), overshoot {:.4} %",
            o.rise_s, o.overshoot_pct
        );
        // Sampling (10 ms) and the one-sample delay move the discrete loop's crossings by under a sample.
        assert!((o.rise_s - want).abs() < TS, "rise {} vs {want}", o.rise_s);
        assert!(o.overshoot_pct < 1e-6);
        assert!(o.sse_mm < 1e-6);
    }
}

/// A plant whose position falls with the command (B(1) < 0: a sensor mounted the other way) is the
/// mirror image of the plant that rises, y → −y: every mode, designed for it, must run the mirrored
/// loop with the same valve commands. For FFIDZ this needs DE to follow the gain's sign: eq. 11 read
/// literally (DE = e > 0) would push by lc·b the wrong way inside the band.
#[test]
fn a_plant_wired_the_other_way_round_runs_the_mirrored_loop() {
    let rising = hammerstein(1.0, 0.002, 0.6);
    let falling = Hammerstein::new(rising.deadzone, Arx::new(rising.arx.a.clone(), vec![-0.002], 1).unwrap()).unwrap();
    let run = |model: &Hammerstein, mode: Mode, sign: f64| {
        let mut ctrl = Controller::new(model, &spec(mode), TS).unwrap();
        let mut plant = HammersteinSim::new(model.clone(), TS, sign * Y0);
        let r: Vec<f64> = step_reference(TS, Y0, 0.1, T_STEP, DURATION).iter().map(|r| sign * r).collect();
        closed_loop(&mut plant, &mut ctrl, &r)
    };
    for mode in [Mode::Pp, Mode::Ngidz, Mode::Ffidz] {
        let up = run(&rising, mode, 1.0);
        let down = run(&falling, mode, -1.0);
        for k in 0..up.len() {
            assert!((up.u[k] - down.u[k]).abs() < 1e-9, "{mode:?} k = {k}: u {} vs {}", up.u[k], down.u[k]);
            assert!((up.y[k] + down.y[k]).abs() < 1e-12, "{mode:?} k = {k}: y {} vs −{}", up.y[k], down.y[k]);
        }
    }
}
