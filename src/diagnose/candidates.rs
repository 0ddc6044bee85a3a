//! The effect library as fitting candidates: which parameters are fitted, their data-driven bounds,
//! and the "no effect" point each search starts from (so a fitted candidate is never worse than none).

use super::signals::Sinusoid;
use crate::model::augmented::Effect;

/// Smallest extra dead time (in samples) the dead-time candidate may have.
pub const MIN_DEAD_TIME_SAMPLES: f64 = 2.0;

/// What the bounds are derived from: the recording and the model, never a rig configuration.
#[derive(Clone, Debug)]
pub struct Context {
    pub ts: f64,
    /// Recording duration in s.
    pub duration: f64,
    /// Largest |u| in the recording, V.
    pub u_absmax: f64,
    pub y_min: f64,
    pub y_max: f64,
    /// Measurement noise (std) of y, m.
    pub noise: f64,
    /// Velocity below which the piston counts as at rest, m/s.
    pub v_rest: f64,
    /// The model's own air spring, natural frequency (rad/s) and damping ratio; `None` when its
    /// ARX has none (a first-order velocity lag).
    pub spring: Option<(f64, f64)>,
    /// The measured position's dominant sinusoid: how much of the motion is one frequency.
    pub position_sinusoid: Sinusoid,
}

impl Context {
    /// The smallest play the backlash candidate may have: well above the measurement noise.
    pub fn min_play(&self) -> f64 {
        (8.0 * self.noise).max(1e-4)
    }

    pub fn y_range(&self) -> f64 {
        (self.y_max - self.y_min).max(1e-6)
    }

    /// How far beyond the recorded range an end stop may be fitted; there it stops nothing (the
    /// candidate's "no stop").
    pub fn stop_margin(&self) -> f64 {
        0.05 * self.y_range()
    }
}

/// One fitted parameter: name, unit, bounds.
#[derive(Clone, Debug)]
pub struct ParamSpec {
    pub name: &'static str,
    pub unit: &'static str,
    pub lo: f64,
    pub hi: f64,
}

/// A candidate effect: its fitted parameters and how to build the effect from them.
#[derive(Clone, Debug)]
pub struct Candidate {
    pub name: &'static str,
    pub params: Vec<ParamSpec>,
    /// Parameter values that mean "no effect" (or the closest point to it inside the bounds).
    pub neutral: Vec<f64>,
    build: fn(&[f64], &Context) -> Effect,
}

impl Candidate {
    pub fn build(&self, x: &[f64], ctx: &Context) -> Effect {
        (self.build)(x, ctx)
    }
}

fn p(name: &'static str, unit: &'static str, lo: f64, hi: f64) -> ParamSpec {
    ParamSpec { name, unit, lo, hi }
}

/// Every candidate the library knows, in signal-chain order.
pub fn library(ctx: &Context) -> Vec<Candidate> {
    let t = ctx.duration;
    let r = ctx.y_range();
    let umax = ctx.u_absmax.max(0.1);
    let wn_hi = (2.0 * std::f64::consts::PI * 25.0).min(0.8 * std::f64::consts::PI / ctx.ts);
    let stop_margin = ctx.stop_margin();
    let stop_in = 2.0 * ctx.noise + 1e-4;
    vec![
        Candidate {
            name: "valve_saturation",
            params: vec![p("u_sat_v", "V", 0.3 * umax, umax)],
            neutral: vec![umax],
            build: |x, _| Effect::ValveSaturation { u_sat_v: x[0] },
        },
        Candidate {
            name: "dead_time",
            params: vec![p("delay_s", "s", 0.0, 0.15)],
            neutral: vec![0.0],
            // Below two samples a "delay" is not told apart from the valve's own dynamics (spool
            // lag, pressure build-up) that the ARX's B taps model approximately: it counts as none.
            build: |x, c| Effect::DeadTime { delay_s: if x[0] < MIN_DEAD_TIME_SAMPLES * c.ts { 0.0 } else { x[0] } },
        },
        Candidate {
            name: "coulomb_friction",
            // In a flow-controlled pneumatic cylinder friction acts through the pressure that holds
            // it: the charge (play on the integrated flow) is the physics, a command offset is not;
            // one parameter instead of three also keeps the penalty low.
            params: vec![p("breakaway_charge_v_s", "V·s", 0.0, 0.1 * umax)],
            neutral: vec![0.0],
            build: |x, c| Effect::CoulombFriction {
                kinetic_v: 0.0,
                breakaway_v: 0.0,
                breakaway_charge_v_s: x[0],
                stick_velocity_m_s: c.v_rest,
            },
        },
        Candidate {
            name: "direction_asymmetry",
            params: vec![p("asymmetry", "1", -0.4, 0.4)],
            neutral: vec![0.0],
            build: |x, _| Effect::DirectionAsymmetry { asymmetry: x[0] },
        },
        Candidate {
            name: "supply_pressure_drift",
            // The supply at half to one and a half times its start by the end of the recording.
            params: vec![p("pressure_rate_per_s", "1/s", -0.5 / t, 0.5 / t)],
            neutral: vec![0.0],
            build: |x, _| Effect::SupplyPressureDrift { pressure_rate_per_s: x[0] },
        },
        Candidate {
            name: "load_change",
            // From a third of the load to four times it (the paper's loads span 3.1–23.5 kg).
            params: vec![p("at_s", "s", 0.1 * t, 0.9 * t), p("mass_factor", "1", 0.3, 4.0)],
            neutral: vec![0.5 * t, 1.0],
            build: |x, _| Effect::LoadChange { at_s: x[0], mass_factor: x[1] },
        },
        match ctx.spring {
            // A model with an air spring of its own: that spring is softer (more dead volume), down
            // to a sixth of its stiffness; its damping ratio is kept, as measured on the virtual rig
            // with extra dead volume (`examples/dead_volume_physics.rs`). One parameter.
            Some((w0, _)) => Candidate {
                name: "air_compressibility",
                params: vec![p("wn_rad_s", "rad/s", 0.4 * w0, w0)],
                neutral: vec![w0],
                build: |x, c| Effect::AirCompressibility { wn_rad_s: x[0], zeta: c.spring.map_or(1.0, |s| s.1) },
            },
            None => Candidate {
                name: "air_compressibility",
                params: vec![
                    p("wn_rad_s", "rad/s", 2.0 * std::f64::consts::PI * 1.5, wn_hi),
                    p("zeta", "1", 0.05, 1.0),
                ],
                neutral: vec![wn_hi, 1.0],
                build: |x, _| Effect::AirCompressibility { wn_rad_s: x[0], zeta: x[1] },
            },
        },
        Candidate {
            name: "end_stop",
            params: vec![
                p("y_min_m", "m", ctx.y_min - stop_margin, ctx.y_min + stop_in),
                p("y_max_m", "m", ctx.y_max - stop_in, ctx.y_max + stop_margin),
            ],
            neutral: vec![ctx.y_min - stop_margin, ctx.y_max + stop_margin],
            build: |x, _| Effect::EndStop { y_min_m: x[0], y_max_m: x[1] },
        },
        Candidate {
            name: "backlash",
            params: vec![p("play_m", "m", 0.0, (0.2 * r).min(0.005))],
            neutral: vec![0.0],
            // A play comparable to the noise would act as a noise filter in the observer, not as
            // physics: below `min_play` it counts as none.
            build: |x, c| Effect::Backlash { play_m: if x[0] < c.min_play() { 0.0 } else { x[0] } },
        },
        Candidate {
            name: "sensor_drift",
            params: vec![p("rate_m_s", "m/s", -0.25 * r / t, 0.25 * r / t)],
            neutral: vec![0.0],
            build: |x, _| Effect::SensorDrift { rate_m_s: x[0] },
        },
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::augmented::EFFECT_NAMES;

    fn ctx() -> Context {
        Context {
            ts: 0.01,
            duration: 40.0,
            u_absmax: 5.0,
            y_min: 0.0,
            y_max: 0.2,
            noise: 5e-5,
            v_rest: 0.005,
            spring: None,
            position_sinusoid: Sinusoid::NONE,
        }
    }

    #[test]
    fn library_covers_the_vocabulary_and_neutral_points_are_inside_bounds() {
        for c in [ctx(), Context { spring: Some((26.0, 0.3)), ..ctx() }] {
            check_library(&c);
        }
    }

    fn check_library(c: &Context) {
        let c = c.clone();
        let lib = library(&c);
        let names: Vec<&str> = lib.iter().map(|k| k.name).collect();
        assert_eq!(names, EFFECT_NAMES.to_vec());
        for k in &lib {
            assert_eq!(k.params.len(), k.neutral.len());
            for (s, &v) in k.params.iter().zip(&k.neutral) {
                assert!(s.lo < s.hi && s.lo <= v && v <= s.hi, "{} {}", k.name, s.name);
            }
            let e = k.build(&k.neutral, &c);
            assert_eq!(e.name(), k.name);
            e.validate(c.ts).unwrap();
        }
    }
}
