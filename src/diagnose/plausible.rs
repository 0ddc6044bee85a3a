//! Physical plausibility beyond the fit: checks that a fitted effect is the physics it names, not
//! just a shape that happens to lower the residual (an end stop nothing rests against, an "air
//! spring" stiffer than the model's own or softer in only part of the recording, a load "change"
//! the recording before it agrees with, a delay or spring read off a recording of one
//! frequency). A candidate that fails one is rejected with the reason.

use super::problem::{Problem, Stage};
use crate::model::augmented::Effect;
use crate::model::Hammerstein;

/// Why the fitted `e`, the newest effect of `joint`, is not the physics it names, or `None` when
/// nothing speaks against it.
pub fn implausible(p: &Problem, joint: &Stage, e: &Effect) -> Option<String> {
    match *e {
        Effect::EndStop { y_min_m, y_max_m } => stop_not_touched(p, y_min_m, y_max_m),
        Effect::AirCompressibility { wn_rad_s, .. } => {
            let own = p.ctx.spring.map(|s| s.0).or_else(|| own_mode_rad_s(&p.base, p.ts));
            one_frequency_only(&p.ctx.position_sinusoid)
                .or_else(|| spring_not_softer(own, wn_rad_s))
                .or_else(|| softer_not_throughout(p, joint))
        }
        Effect::LoadChange { at_s, mass_factor } => not_a_change(p, joint, at_s, mass_factor),
        Effect::DeadTime { .. } => one_frequency_only(&p.ctx.position_sinusoid),
        _ => None,
    }
}

/// Share of the measured position in one sinusoid from which the recording counts as a
/// one-frequency test. Sine-tracking tests on the virtual rig (±20–50 mm at 0.2–1 Hz, also with
/// extra friction or a play) show 0.95–0.998; square waves through the closed loop 0.82–0.92 (a
/// square wave itself 8/π² = 0.81: its edges are steps, which show a delay), the step tests
/// 0.38–0.47.
pub const ONE_FREQUENCY_SHARE: f64 = 0.94;

/// The candidates that a one-frequency recording cannot judge (turned away with the reason why).
pub const NOT_JUDGED_AT_ONE_FREQUENCY: [&str; 2] = ["dead_time", "air_compressibility"];

/// Whether a recording whose position is `s` shows one frequency only (a sine-tracking test).
pub fn is_one_frequency(s: &super::signals::Sinusoid) -> bool {
    s.share >= ONE_FREQUENCY_SHARE
}

/// A dead time and a softer air spring are constant changes of the plant's dynamics, told apart
/// (and from what the model gets slightly wrong anyway) only across frequencies: the phase of a
/// delay grows with frequency, a lag's levels off, a resonance moves. When the motion is one
/// sinusoid, each changes only the gain and phase at that frequency, so a fitted one is no
/// evidence. A load change stays judged (it shows at a time), and so do the nonlinear effects
/// (friction, saturation, play, stops) and the drifts.
fn one_frequency_only(position: &super::signals::Sinusoid) -> Option<String> {
    is_one_frequency(position).then(|| {
        format!(
            "the position is {:.0} % one sinusoid of {:.2} Hz: at one frequency a dead time and a softer air spring \
             change only the gain and phase there, as any small error of the model does, so neither can be told \
             from it (a step test can)",
            100.0 * position.share,
            position.hz
        )
    })
}

/// A load change is a change: the recording before it must fit the mass the model had better than
/// the fitted one. When the new mass fits the part before the change as well, the model's mode is
/// off throughout (what a re-identification fixes), and the fitted time only marks where the
/// search stopped looking. Judged only when enough of the recording's motion lies before the
/// change: at rest a k-step prediction tells no mass from another (and carries the initial noise
/// longer in a slower mode).
fn not_a_change(p: &Problem, joint: &Stage, at_s: f64, mass_factor: f64) -> Option<String> {
    let at = ((at_s / p.ts).round() as usize).min(p.y.len());
    let moving = moving_samples(p);
    let before_moving = moving[..at].iter().filter(|&&m| m).count() as f64;
    let all_moving = moving.iter().filter(|&&m| m).count() as f64;
    let share = before_moving / all_moving.max(1.0);
    if share < MIN_MOTION_BEFORE_CHANGE {
        return Some(format!(
            "only {:.0} % of the recording's motion lies before the fitted change at {at_s:.1} s: too little to tell a \
             changed load from a mode that is off throughout",
            100.0 * share
        ));
    }
    let before: Vec<usize> = (0..at).collect();
    let from_start: Vec<Effect> = joint
        .effects
        .iter()
        .map(|e| match e {
            Effect::LoadChange { mass_factor, .. } => Effect::LoadChange { at_s: 0.0, mass_factor: *mass_factor },
            other => other.clone(),
        })
        .collect();
    let as_fitted = p.sse(&p.stage_model(joint), &before);
    let heavier_throughout = p.sse(&p.stage_model(&Stage { effects: from_start, ..joint.clone() }), &before);
    (heavier_throughout <= as_fitted).then(|| {
        format!(
            "the {at_s:.1} s before the fitted change fit the mass × {mass_factor:.2} as well as the model's own \
             (residual energy {:.0} % of it): the model's mode is off throughout, no load changed",
            100.0 * heavier_throughout / as_fitted.max(1e-300)
        )
    })
}

/// Which samples of the recording move (measured velocity above the rest threshold).
fn moving_samples(p: &Problem) -> Vec<bool> {
    super::signals::velocity(p.y, p.ts).iter().map(|v| v.abs() > p.ctx.v_rest).collect()
}

/// The share of the recording's moving samples a load change needs before it.
const MIN_MOTION_BEFORE_CHANGE: f64 = 0.1;

/// A push into a stop counts from this share of the recording's largest dead-zone output...
const STOP_PUSH_SHARE: f64 = 0.25;
/// ...and only where it lasts at least this long (s) with the piston at rest against the stop.
/// A loop that holds a level by stiction ramps its command past the share too, but the piston
/// breaks away within tens of milliseconds (the one false stop of 24 square-wave runs on the
/// virtual rig); against a stop the reference lies beyond, the push lasts as long as the
/// reference stays there (4–24 % of the samples in such holds in the default rig's end-stop proof).
pub(super) const STOP_HOLD_S: f64 = 0.2;

/// An end stop must have the piston resting against it while the command pushes into it, hard
/// and for a while (otherwise it only clips predictions at the data's extremes, or marks a level
/// the loop held). Against it: at or beyond the fitted stop, or the recording's extreme when the
/// fit lies beyond that (a stop that clips the model's predictions sits a little past where the
/// piston rests, and an elastic one is pressed into). A side the fit left at its "no stop" bound
/// is not judged. Each side's push is measured against the largest in its own direction.
fn stop_not_touched(p: &Problem, y_min_m: f64, y_max_m: f64) -> Option<String> {
    let (at_lo, at_hi) = stop_contact(p, y_min_m, y_max_m);
    (at_hi.max(at_lo) < MIN_STOP_SHARE).then(|| {
        format!(
            "the piston rests against neither fitted stop (or the recording's extreme) while pushing into it with at \
             least {:.0} % of the largest valve opening that way for {:.1} s or more ({:.1} % / {:.1} % of the \
             samples; {:.0} % needed)",
            100.0 * STOP_PUSH_SHARE,
            STOP_HOLD_S,
            100.0 * at_lo,
            100.0 * at_hi,
            100.0 * MIN_STOP_SHARE
        )
    })
}

/// The shares of the samples (lower, upper) in which the piston rests against each fitted stop
/// (or the recording's extreme, if the stop lies beyond it) while the command pushes into it, in
/// runs of at least [`STOP_HOLD_S`]. A stop fitted out at the candidate's "no stop" margin counts 0.
pub(super) fn stop_contact(p: &Problem, y_min_m: f64, y_max_m: f64) -> (f64, f64) {
    // Within a few noise levels, or 1 % of the travel for an elastic stop the piston presses into.
    let tol = (3.0 * p.ctx.noise + 2e-4).max(0.01 * p.ctx.y_range());
    let dz = &p.base.deadzone;
    let unset = 0.95 * p.ctx.stop_margin();
    let moving = moving_samples(p);
    let min_run = (STOP_HOLD_S / p.ts).round().max(1.0) as usize;
    // Share of the samples in runs of at least `min_run` at rest where `pred` holds.
    let held = |pred: &dyn Fn(usize) -> bool| {
        let (mut total, mut run) = (0usize, 0usize);
        // One step past the end closes the last run.
        for (t, &m) in moving.iter().chain([&true]).enumerate() {
            if !m && pred(t) {
                run += 1;
                continue;
            }
            if run >= min_run {
                total += run;
            }
            run = 0;
        }
        total as f64 / p.y.len().max(1) as f64
    };
    // One side, `sign` = +1 for the upper stop and −1 for the lower: positions and pushes are
    // measured in the direction of the stop.
    let against = |sign: f64, fitted: f64, extreme: f64| {
        let push = STOP_PUSH_SHARE * p.u.iter().fold(0.0f64, |m, &v| m.max(sign * dz.apply(v)));
        if sign * (fitted - extreme) >= unset || push <= 0.0 {
            return 0.0;
        }
        let level = sign * (sign * fitted).min(sign * extreme);
        held(&|t| sign * (p.y[t] - level) >= -tol && sign * dz.apply(p.u[t]) >= push)
    };
    (against(-1.0, y_min_m, p.ctx.y_min), against(1.0, y_max_m, p.ctx.y_max))
}

/// The share of the samples an end stop must hold the piston against it for.
pub(super) const MIN_STOP_SHARE: f64 = 0.01;

/// Extra dead volume softens the air spring, so its resonance lies below the one the model already
/// has (`own`, rad/s); a fitted one at or above it is no softer spring (in series it only adds a
/// lag, what a dead time or the ARX's own dynamics explain).
fn spring_not_softer(own: Option<f64>, wn_rad_s: f64) -> Option<String> {
    let own = own?;
    (wn_rad_s >= own).then(|| {
        format!(
            "a softer air spring resonates below the model's own mode ({own:.0} rad/s), not at the fitted \
             {wn_rad_s:.0} rad/s"
        )
    })
}

/// Dead volume is there all along: a softer spring must fit both halves of the recording better
/// than the model's own (the same stage without it). One that helps a half only marks a spring
/// that changed during the recording, such as a heavier load from some time on; a supply that sags
/// from the start is softer throughout and passes. Judged only when each half holds a tenth of
/// the recording's motion (at rest a k-step prediction tells no spring from another).
fn softer_not_throughout(p: &Problem, joint: &Stage) -> Option<String> {
    let n = p.y.len();
    let s = p.fit_rows.first().copied().unwrap_or(0).min(p.val_idx.first().copied().unwrap_or(0));
    let mid = s + (n - s) / 2;
    let moving = moving_samples(p);
    let all_moving = moving[s..].iter().filter(|&&m| m).count().max(1) as f64;
    let first_share = moving[s..mid].iter().filter(|&&m| m).count() as f64 / all_moving;
    if first_share < MIN_MOTION_BEFORE_CHANGE || 1.0 - first_share < MIN_MOTION_BEFORE_CHANGE {
        return None;
    }
    let without = Stage {
        effects: joint.effects.iter().filter(|e| !matches!(e, Effect::AirCompressibility { .. })).cloned().collect(),
        ..joint.clone()
    };
    let (with, own) = (p.stage_model(joint), p.stage_model(&without));
    let ratio = |idx: Vec<usize>| p.sse(&with, &idx) / p.sse(&own, &idx).max(1e-300);
    let (first, second) = (ratio((s..mid).collect()), ratio((mid..n).collect()));
    let which = match (first < 1.0, second < 1.0) {
        (true, true) => return None,
        (true, false) => "only the first half of the recording",
        (false, true) => "only the second half of the recording",
        (false, false) => "neither half of the recording",
    };
    Some(format!(
        "the softer spring fits {which} better (residual energy {:.0} % / {:.0} % of the model's own): a spring \
         that changed during the recording (a heavier load from some time on), not more dead volume",
        100.0 * first,
        100.0 * second
    ))
}

/// Natural frequency (rad/s) of the model's own air-spring mode, the one a heavier load slows
/// ([`crate::model::mode`]); `None` for a first-order velocity lag (no spring to soften).
fn own_mode_rad_s(base: &Hammerstein, ts: f64) -> Option<f64> {
    crate::model::mode::spring_frequency(&base.arx, ts)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diagnose::candidates::Context;
    use crate::diagnose::problem::{Problem, Stage};
    use crate::model::augmented::AugmentedModel;
    use crate::model::{Arx, DeadZone};
    use nalgebra::Complex;

    /// The ARX (in q⁻¹) of an integrator times continuous poles `s`, sampled exactly (z = e^{s·ts}).
    fn arx_with_poles(s: &[Complex<f64>], ts: f64) -> Arx {
        let one = Complex::new(1.0, 0.0);
        let mut a = vec![one];
        for z in std::iter::once(one).chain(s.iter().map(|p| (p * ts).exp())) {
            let mut next = a.clone();
            next.push(Complex::new(0.0, 0.0));
            for j in 1..next.len() {
                next[j] -= z * a[j - 1];
            }
            a = next;
        }
        Arx::new(a.iter().skip(1).map(|c| c.re).collect(), vec![1e-4], 1).unwrap()
    }

    /// A sine is one frequency, a square wave (its harmonics carry a fifth of it) is not.
    #[test]
    fn dynamics_are_not_judged_on_one_frequency() {
        use crate::diagnose::signals::{dominant_sinusoid, Sinusoid};
        let ts = 0.01;
        let sine: Vec<f64> = (0..3000).map(|k| (std::f64::consts::TAU * 0.5 * k as f64 * ts).cos()).collect();
        let why = one_frequency_only(&dominant_sinusoid(&sine, ts)).expect("a sine is one frequency");
        assert!(why.contains("100 % one sinusoid of 0.50 Hz"), "{why}");
        // A square wave is 8/π² = 81 % fundamental, the rest its harmonics: its steps show a delay.
        let square: Vec<f64> = (0..3000).map(|k| if k % 200 < 100 { 1.0 } else { -1.0 }).collect();
        assert_eq!(one_frequency_only(&dominant_sinusoid(&square, ts)), None);
        assert_eq!(one_frequency_only(&Sinusoid::NONE), None);
        let at = |share| one_frequency_only(&Sinusoid { share, hz: 1.0 }).is_some();
        assert!(at(ONE_FREQUENCY_SHARE) && !at(ONE_FREQUENCY_SHARE - 1e-4));
    }

    /// The model's own mode: ωn of a resonant pair, √(p₁p₂) of two real poles, none for one pole;
    /// and the air-spring rule rejects a spring at or above it.
    #[test]
    fn own_mode_is_the_natural_frequency_beside_the_integrator() {
        let ts = 0.01;
        let dz = DeadZone::new(-1.0, 1.0, 1.0, 1.0).unwrap();
        let model = |poles: &[Complex<f64>]| Hammerstein::new(dz, arx_with_poles(poles, ts)).unwrap();
        let (wn, zeta) = (26.0, 0.5);
        let pair = Complex::new(-zeta * wn, wn * (1.0f64 - zeta * zeta).sqrt());
        let resonant = model(&[pair, pair.conj()]);
        assert!((own_mode_rad_s(&resonant, ts).unwrap() - wn).abs() < 1e-6 * wn);
        let damped = model(&[Complex::new(-14.0, 0.0), Complex::new(-80.0, 0.0)]);
        assert!((own_mode_rad_s(&damped, ts).unwrap() - (14.0f64 * 80.0).sqrt()).abs() < 1e-6);
        assert_eq!(own_mode_rad_s(&model(&[Complex::new(-16.7, 0.0)]), ts), None);
        assert!(spring_not_softer(own_mode_rad_s(&resonant, ts), 30.0).is_some());
        assert!(spring_not_softer(own_mode_rad_s(&resonant, ts), 20.0).is_none());
        assert!(spring_not_softer(own_mode_rad_s(&model(&[Complex::new(-16.7, 0.0)]), ts), 40.0).is_none());
    }

    /// The both-halves rule, on recordings simulated by the model chain with a known effect: a
    /// spring softer from the start (dead volume) passes; the same softer spring on a recording
    /// whose mass doubled half-way (the first half is the model's own) is rejected, naming the half
    /// it helps; and with hardly any motion in either half the rule does not judge.
    #[test]
    fn a_softer_spring_must_fit_both_halves() {
        let ts = 0.01;
        let (wn, zeta) = (26.0, 0.4);
        let pair = Complex::new(-zeta * wn, wn * (1.0f64 - zeta * zeta).sqrt());
        let base =
            Hammerstein::new(DeadZone::new(-0.5, 0.5, 1.0, 1.0).unwrap(), arx_with_poles(&[pair, pair.conj()], ts))
                .unwrap();
        let n = 3000;
        let duration = n as f64 * ts;
        let moving = |from: usize, to: usize| -> Vec<f64> {
            (0..n)
                .map(|k| {
                    if k < from || k >= to {
                        0.0
                    } else {
                        2.0 * (0.021 * k as f64).sin() + 1.5 * (0.13 * k as f64).sin()
                    }
                })
                .collect()
        };
        // The rule splits what follows the first judged sample (50) in two: at sample 1525.
        let mid = 50 + (n - 50) / 2;
        let softer = Effect::AirCompressibility { wn_rad_s: wn / 2f64.sqrt(), zeta };
        let heavier_half_way = Effect::LoadChange { at_s: mid as f64 * ts, mass_factor: 2.0 };
        let verdict = |truth: Effect, u: &[f64]| {
            let rec = AugmentedModel { base: base.clone(), ts, effects: vec![truth] };
            // A little deterministic "noise" so no residual is exactly zero.
            let y: Vec<f64> =
                rec.simulate(u, 0.0).iter().enumerate().map(|(i, v)| v + 2e-6 * ((i * 37) % 11) as f64).collect();
            let ctx = Context {
                ts,
                duration,
                u_absmax: 3.5,
                y_min: -0.1,
                y_max: 0.1,
                noise: 2e-6,
                v_rest: 0.003,
                spring: Some((wn, zeta)),
                position_sinusoid: crate::diagnose::signals::Sinusoid::NONE,
            };
            let p = Problem {
                u,
                y: &y,
                y_obs: y.clone(),
                lag: 0,
                ts,
                base: base.clone(),
                k: 30,
                fit_idx: (50..n).step_by(3).collect(),
                fit_rows: (50..n).collect(),
                val_idx: (50..n).collect(),
                ctx,
                seed: 1,
                initial: vec![],
                refit: false,
            };
            softer_not_throughout(&p, &Stage::given(base.clone(), vec![softer.clone()]))
        };
        let u = moving(0, n);
        assert_eq!(verdict(softer.clone(), &u), None);
        let why = verdict(heavier_half_way.clone(), &u).expect("a spring that changed half-way is not dead volume");
        assert!(why.contains("only the second half"), "{why}");
        // Motion only in the last 5 % of the first half, or only in the first 5 % of the second
        // (a change the softer spring fits in neither half then): not judged.
        assert_eq!(verdict(heavier_half_way.clone(), &moving(mid - n / 40, n)), None);
        assert_eq!(verdict(heavier_half_way, &moving(0, mid + n / 40)), None);
    }
}
