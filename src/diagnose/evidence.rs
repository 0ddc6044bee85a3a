//! Explaining a finding in words and numbers: where the residual it removes lay (time, regime), the
//! effect-specific signature (lag, saturation share, drift, …), and physical conversions the model
//! allows (a friction command offset as a velocity at the model's gain; a supply drift as Pa/s when
//! the user gives the supply pressure).

use serde_json::{json, Map};

use super::locate::{self, concentrated, pct, regime_sentence, Labels, Regime};
use super::plausible::{self, STOP_HOLD_S};
use super::problem::{Problem, Stage};
use super::{capitalise, Evidence, GainRefit, HeldOutFit, Localisation, Parameter};
use crate::model::augmented::Effect;

pub struct Inputs<'a> {
    pub problem: &'a Problem<'a>,
    pub before: &'a Stage,
    pub after: &'a Stage,
    pub effect: &'a Effect,
    pub k_short: usize,
    pub labels: &'a Labels,
    pub regimes: &'a [Regime],
    pub idx: &'a [usize],
    pub t0: f64,
    pub supply_pressure_pa: Option<f64>,
}

pub struct Explained {
    pub derived: Vec<Parameter>,
    pub evidence: Evidence,
    pub summary: String,
}

/// Steady velocity per volt of dead-zone output of a stage's model, m/s/V (the ARX's integrating
/// gain, from a 2 s simulation with constant input).
pub fn velocity_gain(p: &Problem, s: &Stage) -> f64 {
    let m = p.stage_model(s);
    let n = (2.0 / p.ts).round() as usize;
    let mut arx = m.base.clone();
    arx.deadzone = crate::model::DeadZone::identity();
    let y = arx.simulate(&vec![1.0; n], 0.0);
    (y[n - 1] - y[n - 2]) / p.ts
}

fn residual(p: &Problem, s: &Stage, k: usize) -> Vec<f64> {
    let yhat = p.stage_model(s).predict(p.u, p.y, k);
    p.y.iter().zip(&yhat).map(|(a, b)| a - b).collect()
}

fn param(name: &str, value: f64, unit: &str) -> Parameter {
    Parameter { name: name.into(), value, unit: unit.into() }
}

pub fn explain(i: &Inputs) -> Explained {
    let p = i.problem;
    let ts = p.ts;
    let eb = residual(p, i.before, i.k_short);
    let ea = residual(p, i.after, i.k_short);
    let eb2: f64 = i.idx.iter().map(|&t| eb[t] * eb[t]).sum();
    let removed: Vec<f64> = eb.iter().zip(&ea).map(|(b, a)| (b * b - a * a).max(0.0)).collect();
    let removed_total: f64 = i.idx.iter().map(|&t| removed[t]).sum();
    let stats = locate::regime_stats(i.regimes, &removed, i.idx);
    let mut numbers = Map::new();
    let mut text = vec![];
    let mut derived = vec![];
    let horizon = i.k_short as f64 * ts;
    let share_removed = if eb2 > 0.0 { removed_total / eb2 } else { 0.0 };
    numbers.insert("short_horizon_s".into(), json!(horizon));
    numbers.insert("removed_energy_share".into(), json!(share_removed));
    let duration = p.ctx.duration;
    let kv = velocity_gain(p, i.after);
    let summary = match *i.effect {
        Effect::DeadTime { delay_s } => {
            let lag = locate::lag_structure(&residual(p, i.before, 1), &deadzone_out(p), i.idx, ts, p.base.arx.nk);
            numbers.insert("delay_s".into(), json!(delay_s));
            numbers.insert("one_step_residual_peak_lag_s".into(), json!(lag.peak_lag_s));
            numbers.insert("one_step_residual_peak_rho".into(), json!(lag.peak_rho));
            // The one-step residual shows a delay only when its correlation with the command peaks
            // beyond the model's own delay; otherwise the longer predictions, where it is fitted, do.
            let lag_text = if lag.peak_lag_s > lag.model_delay_s + 0.5 * ts {
                format!(
                    "the one-step residual correlates most with command changes {:.0} ms earlier (ρ = {:.2}), beyond \
                     the model's own delay of {:.0} ms",
                    lag.peak_lag_s * 1e3,
                    lag.peak_rho,
                    lag.model_delay_s * 1e3
                )
            } else {
                format!(
                    "it shows in the longer predictions, where it was fitted, not one step ahead (there the \
                     residual's correlation with command changes peaks {:.0} ms after them, ρ = {:.2}, within the \
                     model's own delay of {:.0} ms)",
                    lag.peak_lag_s * 1e3,
                    lag.peak_rho,
                    lag.model_delay_s * 1e3
                )
            };
            text.push(format!(
                "The plant responds {:.0} ms ({:.1} samples) later than the model: {lag_text}.",
                delay_s * 1e3,
                delay_s / ts,
            ));
            format!("The model misses a dead time of about {:.0} ms (the rig responds that much later than the model expects).", delay_s * 1e3)
        }
        Effect::ValveSaturation { u_sat_v } => {
            let k = i.k_short;
            let sat: Vec<bool> =
                (0..p.u.len()).map(|t| (1..=k).any(|j| t >= j && p.u[t - j].abs() > u_sat_v)).collect();
            let ns = i.idx.iter().filter(|&&t| p.u[t].abs() > u_sat_v).count() as f64 / i.idx.len().max(1) as f64;
            let es: f64 =
                i.idx.iter().filter(|&&t| sat[t]).map(|&t| removed[t]).sum::<f64>() / removed_total.max(1e-300);
            numbers.insert("u_sat_v".into(), json!(u_sat_v));
            numbers.insert("samples_beyond_share".into(), json!(ns));
            numbers.insert("removed_energy_after_saturated_commands_share".into(), json!(es));
            text.push(format!(
                "The command exceeds ±{u_sat_v:.2} V in {} of the samples; {} of the residual energy the saturation \
                 removes lies within {:.0} ms after such commands.",
                pct(ns),
                pct(es),
                horizon * 1e3
            ));
            format!(
                "The model misses the valve's saturation at about ±{u_sat_v:.2} V: commands beyond it do not move the piston faster."
            )
        }
        Effect::CoulombFriction { kinetic_v, breakaway_v, breakaway_charge_v_s, stick_velocity_m_s } => {
            derived.push(param("model_velocity_gain_m_s_per_v", kv, "m/s/V"));
            // The charge as travel: what the flow spent on re-pressurising would have moved the
            // piston. Times the air spring's stiffness (N/m, not in the model) it is the force.
            let travel = breakaway_charge_v_s * kv;
            derived.push(param("charge_travel_equivalent_m", travel, "m"));
            // The same dead band read as a play: exactly so on an integrator (the
            // `a_play_on_the_travel_is_a_charge_on_the_flow_of_an_integrator` test).
            let gain_known = kv.is_finite() && kv > 0.0;
            if gain_known {
                derived.push(param("equivalent_play_m", 2.0 * travel, "m"));
            }
            let u_full = p.base.deadzone.apply(p.ctx.u_absmax.max(breakaway_v + 0.1) - breakaway_v).abs().max(1e-9);
            derived.push(param("reversal_delay_at_largest_command_s", 2.0 * breakaway_charge_v_s / u_full, "s"));
            numbers.insert("breakaway_charge_v_s".into(), json!(breakaway_charge_v_s));
            for name in ["after_start", "after_reversal", "rest"] {
                if let Some(s) = stats.iter().find(|s| s.name == name) {
                    numbers.insert(format!("removed_energy_share_{name}"), json!(s.energy_share));
                    numbers.insert(format!("sample_share_{name}"), json!(s.sample_share));
                }
            }
            if kinetic_v > 0.0 || breakaway_v > 0.0 {
                numbers.insert("kinetic_v".into(), json!(kinetic_v));
                numbers.insert("breakaway_v".into(), json!(breakaway_v));
                text.push(format!(
                    "As valve-command offsets: {kinetic_v:.2} V against the motion while moving (model velocity above \
                     {:.1} mm/s), {breakaway_v:.2} V to break away from rest.",
                    stick_velocity_m_s * 1e3
                ));
            }
            text.push(format!(
                "The friction is held by a pressure difference across the piston, worth {:.1} mm of travel at the \
                 model's gain of {:.0} mm/s per V (the friction force over the air spring's stiffness). Before the \
                 piston moves the other way the valve must swing it across, which takes {:.3} V·s of flow (a delay of \
                 {:.0} ms at the largest command); a move in the same direction as the last one starts at once.",
                1e3 * travel,
                kv * 1e3,
                2.0 * breakaway_charge_v_s,
                2e3 * breakaway_charge_v_s / u_full
            ));
            if gain_known {
                text.push(format!(
                    "Where the velocity follows the flow closely, a play of {:.1} mm between the piston and the \
                     sensor leaves nearly the same trace (on an integrator a dead band on the flow and one on the \
                     travel are the same): if this is more friction than the seals can hold, look for a loose \
                     coupling. A second test can tell them apart: the flow that swings a friction shrinks toward the \
                     stroke's ends, where the chambers are stiffer, and the flow a play takes does not; reversals near \
                     an end that take a larger share of mid-stroke's flow than the seals alone would point to a play \
                     (how large a share the seals take depends on the cylinder).",
                    2e3 * travel
                ));
            }
            format!(
                "The model misses Coulomb friction: the pressure difference that holds it is worth {:.1} mm of travel \
                 (friction force ÷ air-spring stiffness; the model has no force scale), so every reversal first spends \
                 {:.3} V·s of valve flow swinging it.{}",
                1e3 * travel,
                2.0 * breakaway_charge_v_s,
                if gain_known {
                    format!(
                        " A play of {:.1} mm between the piston and the sensor would look nearly the same.",
                        2e3 * travel
                    )
                } else {
                    String::new()
                }
            )
        }
        Effect::Backlash { play_m } => {
            if let Some(s) = stats.iter().find(|s| s.name == "after_reversal") {
                numbers.insert("removed_energy_share_after_reversal".into(), json!(s.energy_share));
                numbers.insert("sample_share_after_reversal".into(), json!(s.sample_share));
            }
            numbers.insert("play_m".into(), json!(play_m));
            text.push(format!(
                "A play of {:.2} mm: after each reversal the measured position stands still until the piston has crossed it.",
                play_m * 1e3
            ));
            // The same dead band read as a friction charge (see the coulomb_friction arm).
            let charge = (kv.is_finite() && kv > 0.0).then(|| 0.5 * play_m / kv);
            if let Some(charge) = charge {
                derived.push(param("equivalent_breakaway_charge_v_s", charge, "V·s"));
                text.push(format!(
                    "Where the velocity follows the flow closely, a friction with a breakaway charge of {charge:.3} \
                     V·s (each reversal spending {:.3} V·s of valve flow to cross it) leaves nearly the same trace; \
                     what tells them apart is how the motion resumes (at speed behind a play, from rest behind a \
                     friction), and the stroke's ends, where a friction's charge shrinks (the chambers are \
                     stiffer there) and a play's does not.",
                    2.0 * charge
                ));
            }
            format!(
                "The model misses a backlash (play) of about {:.2} mm between the piston and the measured position.{}",
                play_m * 1e3,
                match charge {
                    Some(c) => format!(
                        " A friction whose reversals each spend {:.3} V·s of valve flow would look nearly the same.",
                        2.0 * c
                    ),
                    None => String::new(),
                }
            )
        }
        Effect::SupplyPressureDrift { pressure_rate_per_s: rate } => {
            let change = rate * duration;
            numbers.insert("pressure_rate_per_s".into(), json!(rate));
            numbers.insert("supply_change_over_recording".into(), json!(change));
            let first_last = early_late(&removed, i.idx, ts, duration);
            numbers.insert("removed_energy_share_last_third".into(), json!(first_last.1));
            let spring = crate::model::mode::spring_frequency(&p.stage_model(i.after).base.arx, ts);
            let mut pa = String::new();
            if let Some(ps) = i.supply_pressure_pa {
                derived.push(param("supply_pressure_rate_pa_s", rate * ps, "Pa/s"));
                pa = format!("; from the given supply of {:.0} kPa that is about {:.0} Pa/s", ps / 1e3, rate * ps);
            }
            // The drift's own softening (a load change found with it is not included).
            let air = spring.map_or(String::new(), |w| {
                let end = crate::model::augmented::supply_ratio(rate, duration).sqrt() * w;
                numbers.insert("spring_frequency_start_rad_s".into(), json!(w));
                numbers.insert("spring_frequency_end_rad_s".into(), json!(end));
                format!(", its air spring from {w:.0} to {end:.0} rad/s")
            });
            text.push(format!(
                "The supply pressure {} by {:.1} % over the {:.0} s recording ({:+.3} %/s){pa}; it takes the chamber \
                 pressures along{air}. {} of the residual energy this removes lies in the first third and {} in the last.",
                if change < 0.0 { "falls" } else { "rises" },
                100.0 * change.abs(),
                duration,
                100.0 * rate,
                pct(first_last.0),
                pct(first_last.1)
            ));
            format!(
                "The model misses a drift of the supply pressure: it {} by about {:.0} % over the recording ({:+.2} %/s{}).",
                if change < 0.0 { "falls" } else { "rises" },
                100.0 * change.abs(),
                100.0 * rate,
                i.supply_pressure_pa.map_or(String::new(), |ps| format!(", ≈ {:.0} Pa/s", rate * ps))
            )
        }
        Effect::LoadChange { at_s, mass_factor } => {
            let at = (at_s / ts).round() as usize;
            let after_share: f64 =
                i.idx.iter().filter(|&&t| t >= at).map(|&t| removed[t]).sum::<f64>() / removed_total.max(1e-300);
            numbers.insert("at_s".into(), json!(at_s));
            numbers.insert("removed_energy_share_after_change".into(), json!(after_share));
            numbers.insert("time_share_after_change".into(), json!(1.0 - at_s / duration));
            let arx = &p.stage_model(i.after).base.arx;
            let modes = crate::model::mode::mode_frequency(arx, ts).zip(
                crate::model::mode::heavier(arx, mass_factor, ts)
                    .and_then(|h| crate::model::mode::mode_frequency(&h, ts)),
            );
            let mode_text = match modes {
                Some((w0, w1)) => {
                    let hz = |w: f64| w / (2.0 * std::f64::consts::PI);
                    derived.push(param("mode_frequency_before_hz", hz(w0), "Hz"));
                    derived.push(param("mode_frequency_after_hz", hz(w1), "Hz"));
                    format!(
                        ", which moves the mode between valve flow and piston velocity from {:.1} Hz to {:.1} Hz",
                        hz(w0),
                        hz(w1)
                    )
                }
                None => String::new(),
            };
            text.push(format!(
                "From t = {:.2} s on the plant responds as if its moving mass were ×{mass_factor:.2}{mode_text}; {} of the \
                 residual energy this removes lies after the change, which is {} of the recording.",
                i.t0 + at_s,
                pct(after_share),
                pct(1.0 - at_s / duration)
            ));
            format!(
                "The model misses a change of the load at about t = {:.1} s: the moving mass is ×{mass_factor:.2} after it \
                 ({} load).",
                i.t0 + at_s,
                if mass_factor > 1.0 { "a heavier" } else { "a lighter" }
            )
        }
        Effect::DirectionAsymmetry { asymmetry } => {
            let ratio = (1.0 + asymmetry) / (1.0 - asymmetry);
            derived.push(param("extend_to_retract_gain_ratio", ratio, "1"));
            for name in ["extending", "retracting"] {
                if let Some(s) = stats.iter().find(|s| s.name == name) {
                    numbers.insert(format!("removed_energy_share_{name}"), json!(s.energy_share));
                }
            }
            text.push(format!(
                "Extending is {:.0} % {} than retracting relative to the model (gain ratio {ratio:.2}).",
                100.0 * (ratio - 1.0).abs(),
                if ratio > 1.0 { "faster" } else { "slower" }
            ));
            format!("The model misses a direction asymmetry: the extend/retract gain ratio is about {ratio:.2}.")
        }
        Effect::AirCompressibility { wn_rad_s, zeta } if p.ctx.spring.is_some() => {
            let w0 = p.ctx.spring.map_or(wn_rad_s, |s| s.0);
            let (f, f0) = (wn_rad_s / (2.0 * std::f64::consts::PI), w0 / (2.0 * std::f64::consts::PI));
            let stiffness = (wn_rad_s / w0).powi(2);
            derived.push(param("resonance_hz", f, "Hz"));
            derived.push(param("stiffness_ratio", stiffness, "1"));
            numbers.insert("model_resonance_hz".into(), json!(f0));
            text.push(format!(
                "The air spring between valve flow and piston velocity has its natural frequency at {f:.2} Hz instead of the model's \
                 {f0:.2} Hz (damping ζ = {zeta:.2} kept): its stiffness is × {stiffness:.2}, as more dead volume in the \
                 chambers or the tubing makes it."
            ));
            format!(
                "The model misses a softer air spring: {f:.2} Hz instead of {f0:.2} Hz (stiffness × {stiffness:.2}; more \
                 dead volume, e.g. longer tubing)."
            )
        }
        Effect::AirCompressibility { wn_rad_s, zeta } => {
            let f = wn_rad_s / (2.0 * std::f64::consts::PI);
            derived.push(param("resonance_hz", f, "Hz"));
            text.push(format!(
                "Between valve flow and piston velocity there is a second-order lag at {f:.1} Hz with damping ζ = {zeta:.2} \
                 (the air in the chambers acts as a spring)."
            ));
            format!("The model misses the air's compressibility: a pneumatic-spring resonance near {f:.1} Hz (ζ = {zeta:.2}).")
        }
        Effect::SensorDrift { rate_m_s } => {
            let d = locate::drift(&residual(p, i.before, p.k), i.idx, ts);
            numbers.insert("rate_m_s".into(), json!(rate_m_s));
            numbers.insert("drift_over_recording_m".into(), json!(rate_m_s * duration));
            numbers.insert("long_residual_trend_m_s".into(), json!(d.slope_m_s));
            if let Some(s) = stats.iter().find(|s| s.name == "rest") {
                numbers.insert("removed_energy_share_rest".into(), json!(s.energy_share));
            }
            text.push(format!(
                "The position reading drifts at {:+.3} mm/s ({:+.2} mm over the recording): at rest the controller keeps \
                 moving the piston while the reading stays put.",
                rate_m_s * 1e3,
                rate_m_s * duration * 1e3
            ));
            format!(
                "The model misses a drift of the position sensor of about {:+.3} mm/s ({:+.1} mm over the recording).",
                rate_m_s * 1e3,
                rate_m_s * duration * 1e3
            )
        }
        Effect::EndStop { y_min_m, y_max_m } => {
            let tol = 3.0 * p.ctx.noise + 2e-4;
            let at_lo = i.idx.iter().filter(|&&t| p.y[t] <= y_min_m + tol).count() as f64 / i.idx.len().max(1) as f64;
            let at_hi = i.idx.iter().filter(|&&t| p.y[t] >= y_max_m - tol).count() as f64 / i.idx.len().max(1) as f64;
            numbers.insert("share_at_lower_stop".into(), json!(at_lo));
            numbers.insert("share_at_upper_stop".into(), json!(at_hi));
            // Name the stops the piston was held against; the other one is fitted only as far as
            // the recording allows (at or just beyond its extreme, where it stops nothing).
            let (held_lo, held_hi) = plausible::stop_contact(p, y_min_m, y_max_m);
            numbers.insert("share_held_at_lower_stop".into(), json!(held_lo));
            numbers.insert("share_held_at_upper_stop".into(), json!(held_hi));
            let (name_lo, name_hi) = stops_to_name(held_lo, held_hi);
            let sides: Vec<(&str, f64, f64)> =
                [("lower", y_min_m, held_lo, name_lo), ("upper", y_max_m, held_hi, name_hi)]
                    .into_iter()
                    .filter(|s| s.3)
                    .map(|(name, y, share, _)| (name, y, share))
                    .collect();
            for &(name, _, share) in &sides {
                // The recording's extreme beside the fitted position: a stop fitted a little beyond
                // it (where the long-horizon prediction is cut off) is no position the piston reached.
                let (word, extreme) =
                    if name == "lower" { ("smallest", p.ctx.y_min) } else { ("largest", p.ctx.y_max) };
                text.push(format!(
                    "The piston is held against the {name} stop (the recording's {word} position is {:.1} mm), pushing \
                     into it for {STOP_HOLD_S:.1} s or more, in {} of the samples.",
                    extreme * 1e3,
                    pct(share)
                ));
            }
            match sides[..] {
                [(name, y, _)] => format!("The model misses an end stop at {:.1} mm ({name}).", y * 1e3),
                _ => format!(
                    "The model misses the cylinder's end stops at {:.1} mm and {:.1} mm.",
                    y_min_m * 1e3,
                    y_max_m * 1e3
                ),
            }
        }
    };
    // Where the removed residual lay.
    match concentrated(&stats, 1.3).first() {
        Some(s) => text.push(format!(
            "It removes {} of the {:.2} s-ahead residual energy; {}.",
            pct(share_removed),
            horizon,
            regime_sentence("removed energy", s)
        )),
        None => text.push(format!(
            "It removes {} of the {:.2} s-ahead residual energy, spread over the operating regimes.",
            pct(share_removed),
            horizon
        )),
    }
    let _ = i.labels;
    for s in &stats {
        numbers.insert(
            format!("regime.{}", s.name),
            json!({"sample_share": s.sample_share, "removed_energy_share": s.energy_share}),
        );
    }
    Explained { derived, evidence: Evidence { text, numbers }, summary }
}

fn deadzone_out(p: &Problem) -> Vec<f64> {
    p.u.iter().map(|&v| p.base.deadzone.apply(v)).collect()
}

/// Shares of `e` in the first and the last third of the recording.
fn early_late(e: &[f64], idx: &[usize], ts: f64, duration: f64) -> (f64, f64) {
    let total: f64 = idx.iter().map(|&t| e[t]).sum::<f64>().max(1e-300);
    let first: f64 = idx.iter().filter(|&&t| (t as f64 * ts) < duration / 3.0).map(|&t| e[t]).sum();
    let last: f64 = idx.iter().filter(|&&t| (t as f64 * ts) >= 2.0 * duration / 3.0).map(|&t| e[t]).sum();
    (first / total, last / total)
}

/// Which end stops (lower, upper) a finding names, from the shares of the samples the piston is
/// held against each: those held on [`plausible::MIN_STOP_SHARE`] of them. Neither can follow
/// only from the joint re-fit moving a stop after the plausibility check: then the one held more,
/// or both when that does not decide.
fn stops_to_name(held_lo: f64, held_hi: f64) -> (bool, bool) {
    let held = |share: f64| share >= plausible::MIN_STOP_SHARE;
    match (held(held_lo), held(held_hi)) {
        (false, false) if held_lo != held_hi => (held_lo > held_hi, held_hi > held_lo),
        (false, false) => (true, true),
        named => named,
    }
}

fn fit_words(f: &[HeldOutFit]) -> String {
    // The standard predictor at the long horizon (reproducible with `epa simulate --horizon`).
    f.get(1).map_or(String::new(), |f| format!("{:.1} % (RMS {:.2} mm)", f.nrmse_fit_pct, f.rms_m * 1e3))
}

/// The plain-language summary printed on stdout.
pub fn overall_summary(
    findings: &[super::Finding],
    given: &[HeldOutFit],
    fin: &[HeldOutFit],
    loc: &Localisation,
    null: &GainRefit,
    one_frequency: Option<super::signals::Sinusoid>,
) -> String {
    let h = given.get(1).map_or(0.0, |f| f.horizon_s);
    let mut s = String::new();
    if findings.is_empty() {
        s += &format!(
            "No missing physics found: no candidate effect improves the {h:.1} s-ahead prediction on held-out data \
             significantly (fit {}).\n",
            fit_words(given)
        );
    } else {
        for f in findings {
            s += &format!("{}. {}\n", f.rank, f.summary);
            if let Some(t) = f.evidence.text.last() {
                s += &format!("   {}\n", t);
            }
        }
        s += &format!(
            "With {} the {h:.1} s-ahead prediction on held-out data improves from {} to {}.\n",
            if findings.len() == 1 { "it".to_string() } else { format!("these {}", findings.len()) },
            fit_words(given),
            fit_words(fin)
        );
    }
    if let (Some(g), Some(n)) = (given.get(1), null.fit.get(1)) {
        if g.rms_m > 0.0 && 1.0 - n.rms_m / g.rms_m > 0.1 {
            s += &format!(
                "Note: re-fitting only the model's gain (×{:.3}) already reduces the residual RMS by {:.0} %: the model's \
                 gain is off for this recording.\n",
                null.factor,
                100.0 * (1.0 - n.rms_m / g.rms_m)
            );
        }
    }
    if let Some(m) = one_frequency {
        s += &format!(
            "Note: the position is {:.0} % one sinusoid of {:.2} Hz, so a dead time and a softer air spring were not \
             named: at one frequency each changes only the gain and phase there, as a small error of the model does. \
             A step test tells them apart.\n",
            100.0 * m.share,
            m.hz
        );
    }
    if let Some(t) = loc.text.first() {
        s += &format!("Where: {}\n", capitalise(t));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::stops_to_name;

    #[test]
    fn an_end_stop_finding_names_the_stops_the_piston_was_held_against() {
        assert_eq!(stops_to_name(0.0, 0.08), (false, true));
        assert_eq!(stops_to_name(0.05, 0.0), (true, false));
        assert_eq!(stops_to_name(0.02, 0.03), (true, true));
        // Below the plausibility share on both sides (a joint re-fit moved them): the one held more.
        assert_eq!(stops_to_name(0.004, 0.001), (true, false));
        assert_eq!(stops_to_name(0.0, 0.0), (true, true));
    }
}
