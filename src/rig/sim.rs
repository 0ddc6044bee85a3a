//! The simulator: valve → chambers → piston/load → sensor, stepped on a fixed internal grid.
//!
//! Per internal step h (order matters, it makes the scheme semi-implicit and energy-stable):
//! 1. time-dependent effects (supply drift, load change) at the step's start time;
//! 2. valve: conditioned command through delay and spool lag → path conductances;
//! 3. ISO 6358 mass flows from the current pressures;
//! 4. mechanics with the current pressure force → new velocity and position (implicit friction,
//!    stops, play);
//! 5. chamber pressures (Richer & Hurmuzlu 2000):
//!    `ṗ = (R T / V)(α_in ṁ_in − α_out ṁ_out) − α (p / V) V̇`, the flow term explicit, the
//!    volume term Crank–Nicolson over the actual volume change of the step (so a closed chamber
//!    keeps `p V^α` constant to second order, and a piston resting on a stop compresses nothing).
//!
//! The explicit flow term is monotone for h·λ ≤ 1 (checked at construction, see
//! [`RigConfig::stiffest_pressure_rate`]); the mechanical step is symplectic Euler.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use super::config::{RigConfig, R_AIR};
use super::effects::{Effects, LoadChange, SoftStop, StopSide, STICTION_FACTOR, SUPPLY_CEILING_PA, SUPPLY_FLOOR_PA};
use super::error::RigError;
use super::mechanics::{Friction, GuideFriction, Mechanics};
use super::orifice::Iso6358;
use super::valve::Valve;
use crate::model::Plant;

/// A snapshot of the rig's physical state (for tests, plots and diagnosis ground truth).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RigState {
    /// Time (s).
    pub t: f64,
    /// Piston position (m) (0 = retracted stop).
    pub x: f64,
    /// Piston velocity (m/s).
    pub v: f64,
    /// Load position (m); equals `x` without backlash. The sensor reads it (through the
    /// coupling's play with `sensor_backlash`).
    pub x_load: f64,
    /// Load velocity (m/s).
    pub v_load: f64,
    /// Cap-side chamber pressure (Pa abs).
    pub p_a: f64,
    /// Rod-side chamber pressure (Pa abs).
    pub p_b: f64,
    /// Supply pressure now (Pa abs).
    pub p_supply: f64,
    /// Spool position (V-equivalent).
    pub spool: f64,
    /// Load mass now (kg).
    pub load_kg: f64,
    /// Sensor reading without noise and quantisation (m): the load position (with
    /// `sensor_backlash`, where the sensor's carrier sits) + drift offset.
    pub y_clean: f64,
}

/// The physics-based virtual rig. Deterministic given (config, effects, seed).
#[derive(Debug, Clone)]
pub struct Rig {
    cfg: RigConfig,
    effects: Effects,
    // constants
    h: f64,
    n_sub: usize,
    area_a: f64,
    area_b: f64,
    area_rod: f64,
    vol0_a: f64,
    vol0_b: f64,
    rt: f64,
    flow: Iso6358,
    delay_steps: usize,
    stop: Option<SoftStop>,
    drift_rate: f64,
    supply_rate: f64,
    supply_lo: f64,
    supply_hi: f64,
    // state
    valve: Valve,
    mech: Mechanics,
    p_a: f64,
    p_b: f64,
    p_s: f64,
    pending_load: Option<LoadChange>,
    /// Internal steps since construction (internal time = steps·h).
    steps: u64,
    /// Samples since construction (t_k = k·Ts).
    samples: u64,
    rng: ChaCha8Rng,
    noise: f64,
    /// Half the sensor coupling's play (m), 0 without one.
    sensor_half_play: f64,
    /// Where the sensor's carrier sits (m): the load's position once the clamp has taken up the play.
    carrier: f64,
}

impl Rig {
    /// Build a rig at rest at `cfg.x0_m` (pressures per `cfg.initial_pressures()`), with
    /// `effects` switched on and the sensor noise seeded by `seed`.
    pub fn new(cfg: &RigConfig, effects: &Effects, seed: u64) -> Result<Rig, RigError> {
        cfg.validate()?;
        effects.validate(cfg)?;
        let h = cfg.dt_internal_s;
        let extra_volume = effects.air_compressibility.unwrap_or(0.0);
        let pos_gain = effects.direction_asymmetry.unwrap_or(1.0);
        let k_stop = effects.end_stop.map_or(0.0, |s| s.stiffness_n_per_m);
        let play = effects.backlash.unwrap_or(0.0);
        let m_min = if play > 0.0 {
            cfg.piston_mass_kg
        } else {
            cfg.piston_mass_kg + cfg.load_kg.min(cfg.load_kg + effects.load_change.map_or(0.0, |l| l.delta_kg))
        };
        cfg.check_step(extra_volume, pos_gain, m_min, k_stop)?;
        if let Some(s) = effects.end_stop {
            let omega_c = s.damping_n_s_per_m / m_min;
            if omega_c * h > 0.5 {
                return Err(RigError::effect(
                    "end_stop",
                    s.damping_n_s_per_m,
                    format!("buffer damping too high for dt_internal_s = {h} s (c·h/m = {:.2})", omega_c * h),
                ));
            }
        }

        let delay_steps = (effects.dead_time.unwrap_or(0.0) / h).round() as usize;
        let extra_c = effects.coulomb_friction.unwrap_or(0.0);
        let seal = Friction {
            coulomb: cfg.coulomb_n + extra_c,
            stiction: cfg.stiction_n + STICTION_FACTOR * extra_c,
            stribeck_v: cfg.stribeck_velocity_m_s,
            viscous: cfg.viscous_n_s_per_m,
        };
        let valve = Valve::new(
            cfg.u_max,
            effects.valve_saturation.unwrap_or(cfg.u_max),
            cfg.b_l,
            cfg.b_r,
            cfg.spool_time_constant_s,
            h,
            cfg.sonic_conductance,
            pos_gain,
            delay_steps,
        );
        let mech = Mechanics::new(
            cfg.x0_m,
            cfg.piston_mass_kg,
            cfg.load_kg,
            seal,
            GuideFriction {
                coeff: cfg.guide_friction_coeff,
                stiction_ratio: cfg.guide_stiction_ratio,
                viscous_per_kg: cfg.guide_viscous_n_s_per_m_per_kg,
            },
            play,
            cfg.stroke_m,
            cfg.restitution,
        );
        let (p_a, p_b) = cfg.initial_pressures();
        let mut rig = Rig {
            cfg: cfg.clone(),
            effects: effects.clone(),
            h,
            n_sub: cfg.substeps(),
            area_a: cfg.area_a(),
            area_b: cfg.area_b(),
            area_rod: cfg.area_rod(),
            vol0_a: cfg.dead_volume_a_m3 + extra_volume,
            vol0_b: cfg.dead_volume_b_m3 + extra_volume,
            rt: R_AIR * cfg.temperature_k,
            flow: Iso6358::new(cfg.critical_pressure_ratio, cfg.laminar_pressure_ratio, cfg.temperature_k),
            delay_steps,
            stop: effects.end_stop,
            drift_rate: effects.sensor_drift.unwrap_or(0.0),
            supply_rate: effects.supply_pressure_drift.unwrap_or(0.0),
            supply_lo: SUPPLY_FLOOR_PA.min(cfg.supply_pa),
            supply_hi: SUPPLY_CEILING_PA.max(cfg.supply_pa),
            valve,
            mech,
            p_a,
            p_b,
            p_s: cfg.supply_pa,
            pending_load: effects.load_change,
            steps: 0,
            samples: 0,
            rng: ChaCha8Rng::seed_from_u64(seed),
            noise: 0.0,
            sensor_half_play: 0.5 * effects.sensor_backlash.unwrap_or(0.0),
            carrier: cfg.x0_m,
        };
        rig.draw_noise();
        Ok(rig)
    }

    /// The configuration the rig was built from.
    pub fn config(&self) -> &RigConfig {
        &self.cfg
    }

    /// The effects switched on.
    pub fn effects(&self) -> &Effects {
        &self.effects
    }

    /// Current time t_k (s) (k samples since construction).
    pub fn time(&self) -> f64 {
        self.samples as f64 * self.cfg.ts
    }

    /// The transport delay actually applied (s) (`dead_time` rounded to internal steps).
    pub fn effective_dead_time(&self) -> f64 {
        self.delay_steps as f64 * self.h
    }

    /// The friction force (N) that must be exceeded to move the assembly from rest now.
    pub fn breakaway_force(&self) -> f64 {
        self.mech.breakaway_force()
    }

    /// Net pneumatic force on the piston (N) now: p_a A_a − p_b A_b − p_atm A_rod.
    pub fn pressure_force(&self) -> f64 {
        self.p_a * self.area_a - self.p_b * self.area_b - self.cfg.atmosphere_pa * self.area_rod
    }

    /// Snapshot of the physical state.
    pub fn state(&self) -> RigState {
        RigState {
            t: self.time(),
            x: self.mech.x,
            v: self.mech.v,
            x_load: self.mech.x_load(),
            v_load: self.mech.v_load,
            p_a: self.p_a,
            p_b: self.p_b,
            p_supply: self.p_s,
            spool: self.valve.spool,
            load_kg: self.mech.m_load,
            y_clean: self.clean_output(),
        }
    }

    /// Put the piston at rest at `x0` (m) with balanced pressures (rod side at the mean of the
    /// current supply and atmosphere), the spool centred and no command in flight. Time, noise stream and effects continue.
    pub fn set_position(&mut self, x0: f64) -> Result<(), RigError> {
        if !(x0.is_finite() && (0.0..=self.cfg.stroke_m).contains(&x0)) {
            return Err(RigError::Argument {
                what: "x0",
                value: x0,
                reason: format!("must lie in [0, stroke_m = {}]", self.cfg.stroke_m),
            });
        }
        self.mech.place(x0);
        self.carrier = x0;
        let p_mid = 0.5 * (self.p_s + self.cfg.atmosphere_pa);
        let (p_a, p_b) = self.cfg.equilibrium_pressures(Some(p_mid));
        self.p_a = p_a;
        self.p_b = p_b;
        self.valve.reset();
        Ok(())
    }

    /// Run open loop: for each command, read y(t_k) then hold u_k for one Ts (Plant timing).
    pub fn run_open_loop(&mut self, u: &[f64]) -> Vec<f64> {
        u.iter()
            .map(|&uk| {
                let y = self.output();
                self.step(uk);
                y
            })
            .collect()
    }

    fn draw_noise(&mut self) {
        let z: f64 = StandardNormal.sample(&mut self.rng);
        self.noise = z * self.cfg.noise_std_m;
    }

    fn clean_output(&self) -> f64 {
        let sensed = if self.sensor_half_play > 0.0 { self.carrier } else { self.mech.x_load() };
        sensed + self.drift_rate * self.time()
    }

    fn supply_at(&self, t: f64) -> f64 {
        if self.supply_rate == 0.0 {
            self.cfg.supply_pa
        } else {
            (self.cfg.supply_pa + self.supply_rate * t).clamp(self.supply_lo, self.supply_hi)
        }
    }

    /// Force of the external buffer (effect `end_stop`) on the piston (N); it only pushes.
    #[inline]
    fn buffer_force(&self) -> f64 {
        match self.stop {
            None => 0.0,
            Some(s) => {
                let (x, v) = (self.mech.x, self.mech.v);
                match s.side {
                    StopSide::Upper if x > s.position_m => {
                        (-s.stiffness_n_per_m * (x - s.position_m) - s.damping_n_s_per_m * v).min(0.0)
                    }
                    StopSide::Lower if x < s.position_m => {
                        (s.stiffness_n_per_m * (s.position_m - x) - s.damping_n_s_per_m * v).max(0.0)
                    }
                    _ => 0.0,
                }
            }
        }
    }

    /// Polytropic weight of a mass flow into a chamber (charging α_in, discharging α_out).
    #[inline]
    fn weighted(&self, q_in: f64) -> f64 {
        if q_in >= 0.0 {
            self.cfg.alpha_in * q_in
        } else {
            self.cfg.alpha_out * q_in
        }
    }

    /// One internal step with the conditioned command `u`.
    #[inline]
    fn substep(&mut self, u: f64) {
        let t = self.steps as f64 * self.h;
        if self.supply_rate != 0.0 {
            self.p_s = self.supply_at(t);
        }
        if let Some(lc) = self.pending_load {
            if t >= lc.at_s {
                self.mech.change_load(lc.delta_kg);
                self.pending_load = None;
            }
        }

        let open = self.valve.advance(u);
        let (p_a, p_b, p_s, p_atm) = (self.p_a, self.p_b, self.p_s, self.cfg.atmosphere_pa);
        // Mass flows into each chamber [kg/s], polytropically weighted.
        let in_a = self.weighted(self.flow.mass_flow(open.c_pos, p_s, p_a))
            + self.weighted(-self.flow.mass_flow(open.c_neg, p_a, p_atm));
        let in_b = self.weighted(self.flow.mass_flow(open.c_neg, p_s, p_b))
            + self.weighted(-self.flow.mass_flow(open.c_pos, p_b, p_atm));

        let force = p_a * self.area_a - p_b * self.area_b - p_atm * self.area_rod + self.buffer_force();
        let x_old = self.mech.x;
        let dx = self.mech.step(force, self.h);
        let x_mid = x_old + 0.5 * dx;
        if self.sensor_half_play > 0.0 {
            // The clamp drags the carrier only where the load has taken up the play.
            let x = self.mech.x_load();
            self.carrier = self.carrier.clamp(x - self.sensor_half_play, x + self.sensor_half_play);
        }

        let h = self.h;
        let vol_a = self.vol0_a + self.area_a * x_mid;
        let c_a = 0.5 * self.cfg.alpha * self.area_a * dx / vol_a;
        self.p_a = ((p_a * (1.0 - c_a) + h * self.rt * in_a / vol_a) / (1.0 + c_a)).max(1.0);
        let vol_b = self.vol0_b + self.area_b * (self.cfg.stroke_m - x_mid);
        let c_b = -0.5 * self.cfg.alpha * self.area_b * dx / vol_b;
        self.p_b = ((p_b * (1.0 - c_b) + h * self.rt * in_b / vol_b) / (1.0 + c_b)).max(1.0);

        self.steps += 1;
    }
}

impl Plant for Rig {
    /// y(t_k): sensed load position + drift offset + this sample's noise, quantised if configured.
    fn output(&self) -> f64 {
        let y = self.clean_output() + self.noise;
        let q = self.cfg.quantization_m;
        if q > 0.0 {
            (y / q).round() * q
        } else {
            y
        }
    }

    /// Hold `u` (V) over [t_k, t_k + Ts) (clipped to ±u_max; NaN/Inf centre the spool).
    fn step(&mut self, u: f64) {
        let u = self.valve.condition(u);
        for _ in 0..self.n_sub {
            self.substep(u);
        }
        self.samples += 1;
        self.draw_noise();
    }

    fn ts(&self) -> f64 {
        self.cfg.ts
    }
}
