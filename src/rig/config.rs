//! The nominal rig: one flat serde document, every field in SI with the reason for its value.
//!
//! The defaults describe a plausible laboratory rig like the paper's (Enfield-type proportional
//! 5/3 valve on a 40/16 × 500 mm double-acting cylinder, load on a linear guide, horizontal).
//! Position x is measured from the retracted end stop; a positive command extends (u > 0 opens
//! supply → chamber A and chamber B → exhaust).

use serde::{Deserialize, Serialize};

use super::error::RigError;
use super::orifice;

/// Ratio of specific heats of air: the upper bound of every polytropic exponent.
pub const GAMMA_AIR: f64 = 1.4;
/// Specific gas constant of dry air, J/(kg·K).
pub const R_AIR: f64 = 287.05;
/// Standard gravity, m/s² (guide friction of the load).
pub const G_N: f64 = 9.806_65;

/// Most internal steps per sample: 10 000 (the default is 50) is already far finer than the
/// pressure modes need; more only makes a run take hours.
const MAX_INTERNAL_STEPS: f64 = 10_000.0;

/// Physical parameters of the virtual rig. `Default` is the documented nominal rig.
/// Unknown fields are rejected so that a typo in a TOML/JSON file is an error, not a silent default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RigConfig {
    // ---- cylinder -------------------------------------------------------------------------
    /// Piston (bore) diameter (m). 40 mm: a common ISO 15552 size for 5–25 kg payloads.
    pub bore_m: f64,
    /// Rod diameter (m). 16 mm: the ISO 15552 rod for a 40 mm bore (rod side area 84 % of cap side).
    pub rod_m: f64,
    /// Stroke (m); hard end stops at 0 and `stroke_m`. 500 mm as on the paper's rig.
    pub stroke_m: f64,
    /// Dead volume of chamber A (cap side) at x = 0 (m³): port, cushion and ~1 m of 4 mm-ID tube
    /// (≈ 20 cm³). It bounds the stiffest pressure mode, so it also bounds the internal step.
    pub dead_volume_a_m3: f64,
    /// Dead volume of chamber B (rod side) at x = stroke (m³); same plumbing as A.
    pub dead_volume_b_m3: f64,

    // ---- air --------------------------------------------------------------------------------
    /// Supply pressure, absolute (Pa). 6 bar abs: a typical regulated shop-air supply.
    pub supply_pa: f64,
    /// Atmospheric (exhaust) pressure, absolute (Pa). 1.013 bar.
    pub atmosphere_pa: f64,
    /// Supply air temperature (K); chamber air is taken at this temperature in the flow and
    /// mass relations (Richer & Hurmuzlu 2000). 293 K (20 °C).
    pub temperature_k: f64,
    /// Polytropic exponent of charging (inflow) (-). 1.4: filling is close to adiabatic
    /// (the value Richer & Hurmuzlu 2000 adopt).
    pub alpha_in: f64,
    /// Polytropic exponent of discharging (outflow) (-). 1.0: discharge is close to isothermal.
    pub alpha_out: f64,
    /// Polytropic exponent of the volume-change (compression/expansion) term (-). 1.2: between
    /// isothermal and adiabatic, the heat-transfer compromise of Richer & Hurmuzlu 2000. Setting
    /// all three exponents to 1.0 gives the isothermal model, 1.4 the adiabatic one.
    pub alpha: f64,

    // ---- valve ------------------------------------------------------------------------------
    /// Command range (V): the command is clipped to ±u_max (DESIGN.md §2). 5 V.
    pub u_max: f64,
    /// Left spool break point b_l (V) (< 0): spool overlap seen from the command side. −1.0 V.
    pub b_l: f64,
    /// Right spool break point b_r (V) (> 0). +0.8 V: asymmetric overlap as on real valves.
    pub b_r: f64,
    /// First-order spool lag time constant (s). 4 ms: a proportional valve with ~40 Hz bandwidth.
    pub spool_time_constant_s: f64,
    /// ISO 6358 sonic conductance C of each metering path at full opening (m³/(s·Pa)).
    /// 9e-9 (0.9 dm³/(s·bar)): at full opening and the nominal load the rig moves at ≈ 0.7 m/s
    /// extending and ≈ 0.6 m/s retracting (over 0.30–0.45 / 0.20–0.05 m from mid-stroke); with
    /// little friction it reaches the choked-exhaust speed C·p_ANR/A·α_out/α (tests/rig_physics.rs).
    pub sonic_conductance: f64,
    /// ISO 6358 critical pressure ratio b (-). 0.3: typical of spool valves.
    pub critical_pressure_ratio: f64,
    /// Pressure ratio above which the subsonic ISO 6358 curve is replaced by a linear (laminar)
    /// segment (-), because the ISO curve has an infinite slope at ratio 1 (stiff, chattering).
    /// 0.999, the usual choice of gas-network tools; changes the flow by < 0.1 % of choked flow.
    pub laminar_pressure_ratio: f64,

    // ---- mechanics --------------------------------------------------------------------------
    /// Moving mass of piston + rod (+ coupling) (kg). 1.0 kg: 40 mm piston and a 0.6 m × 16 mm rod.
    pub piston_mass_kg: f64,
    /// Payload on the guide (kg). 8.2 kg: the middle of the paper's load set (3.1–23.5 kg), the
    /// load at which identification and design are done by default.
    pub load_kg: f64,
    /// Viscous friction of the moving assembly, seals and the load's carriage together (N·s/m).
    /// 350: ≈ 120 N at a typical 0.35 m/s, about the fifth of the piston force commonly quoted as
    /// lost to friction in cylinders. The paper reports no friction; this level is chosen because
    /// it is the main damping of the air-spring mode, and with the seals alone (≈ 100) the default
    /// loop limit-cycles at light loads, which inverts the paper's load trend (README, "Against the
    /// paper"). Tests of analytic references (and the diagnosis proofs) use 100 where they say so.
    pub viscous_n_s_per_m: f64,
    /// Coulomb (sliding) friction of the seals (N). 20 N ≈ 0.16 bar across the piston.
    pub coulomb_n: f64,
    /// Static (breakaway) friction of the seals (N), ≥ `coulomb_n`. 26 N: a little stiction (1.3×).
    pub stiction_n: f64,
    /// Stribeck velocity (m/s): friction falls from stiction to Coulomb over this speed. 10 mm/s.
    pub stribeck_velocity_m_s: f64,
    /// Coulomb friction coefficient of the load's linear guide (-) (force μ·m_load·g).
    /// 0.02: a plain/ball guide; it makes friction grow a little with the load. Plain-bushing
    /// values (0.05–0.3, with or without stiction/viscous terms below) were tried, with the seals'
    /// viscous friction alone, for the paper's "transients grow with load" and did not bring it
    /// (the 200 mm rise fell with load at every μ: light loads limit-cycled in saturation), while
    /// μ ≥ 0.2 starts to break the sse ordering and the < 1 mm overshoot; so the default stays low.
    pub guide_friction_coeff: f64,
    /// Static (breakaway) friction of the guide relative to its Coulomb level (-), ≥ 1: breakaway
    /// force `ratio·μ·m_load·g`, falling to μ·m_load·g over the seals' Stribeck velocity (the
    /// same smoothing as the seals). 1.0: no guide stiction.
    pub guide_stiction_ratio: f64,
    /// Viscous friction of the guide per kg of load (N·s/m per kg): a lubricated slide's viscous
    /// drag grows with the normal force that squeezes its film. 0: none.
    pub guide_viscous_n_s_per_m_per_kg: f64,
    /// Coefficient of restitution at the hard end stops (-), in [0, 1). 0: the rubber cushions
    /// absorb the impact, the piston stays on the stop.
    pub restitution: f64,

    // ---- sensor -----------------------------------------------------------------------------
    /// Standard deviation of the Gaussian position-sensor noise (m). 20 µm, drawn once per sample.
    pub noise_std_m: f64,
    /// Sensor quantisation step (m); 0 = off (default: the noise dominates a 16-bit reading).
    pub quantization_m: f64,

    // ---- simulation -------------------------------------------------------------------------
    /// Sample period Ts (s) (DESIGN.md §2): 0.01 s.
    pub ts: f64,
    /// Fixed internal integration step (s); must divide `ts`. 0.2 ms: the coarsest round step
    /// that keeps the explicit pressure update monotone with margin (h·λ ≈ 0.67 ≤ 1 for the
    /// stiffest chamber mode at nominal values; checked at construction). Against a 25 µs
    /// reference a 10 s open-loop run deviates by ≤ 0.08 mm (first-order convergence).
    pub dt_internal_s: f64,
    /// Initial piston position (m), at rest. Mid-stroke (0.25 m).
    pub x0_m: f64,
    /// Initial pressure of chamber A (Pa); `None` = force equilibrium with `p_b0_pa`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub p_a0_pa: Option<f64>,
    /// Initial pressure of chamber B (Pa); `None` = (supply + atmosphere)/2 or the equilibrium
    /// with a given `p_a0_pa`. Both given: used as is (possibly unbalanced, for tests).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub p_b0_pa: Option<f64>,
}

impl Default for RigConfig {
    fn default() -> Self {
        RigConfig {
            bore_m: 0.040,
            rod_m: 0.016,
            stroke_m: 0.5,
            dead_volume_a_m3: 2.0e-5,
            dead_volume_b_m3: 2.0e-5,
            supply_pa: 6.0e5,
            atmosphere_pa: 1.013e5,
            temperature_k: 293.0,
            alpha_in: 1.4,
            alpha_out: 1.0,
            alpha: 1.2,
            u_max: 5.0,
            b_l: -1.0,
            b_r: 0.8,
            spool_time_constant_s: 0.004,
            sonic_conductance: 9.0e-9,
            critical_pressure_ratio: 0.3,
            laminar_pressure_ratio: 0.999,
            piston_mass_kg: 1.0,
            load_kg: 8.2,
            viscous_n_s_per_m: 350.0,
            coulomb_n: 20.0,
            stiction_n: 26.0,
            stribeck_velocity_m_s: 0.01,
            guide_friction_coeff: 0.02,
            guide_stiction_ratio: 1.0,
            guide_viscous_n_s_per_m_per_kg: 0.0,
            restitution: 0.0,
            noise_std_m: 20e-6,
            quantization_m: 0.0,
            ts: 0.01,
            dt_internal_s: 2e-4,
            x0_m: 0.25,
            p_a0_pa: None,
            p_b0_pa: None,
        }
    }
}

impl RigConfig {
    /// The nominal rig carrying `load_kg` (the paper's experiment varies only the load).
    pub fn with_load(load_kg: f64) -> Self {
        RigConfig { load_kg, ..RigConfig::default() }
    }

    /// Cap-side piston area A_a (m²).
    pub fn area_a(&self) -> f64 {
        std::f64::consts::PI * 0.25 * self.bore_m * self.bore_m
    }
    /// Rod-side annulus area A_b (m²).
    pub fn area_b(&self) -> f64 {
        self.area_a() - self.area_rod()
    }
    /// Rod cross-section (m²); atmosphere acts on it against extension.
    pub fn area_rod(&self) -> f64 {
        std::f64::consts::PI * 0.25 * self.rod_m * self.rod_m
    }

    /// Number of internal steps per sample (validated: `ts` is a multiple of `dt_internal_s`).
    pub fn substeps(&self) -> usize {
        (self.ts / self.dt_internal_s).round() as usize
    }

    /// Chamber pressures (p_a, p_b) that balance the piston at rest with no friction load:
    /// p_a·A_a = p_b·A_b + p_atm·A_rod, with p_b = `p_b` or the mid pressure (p_s + p_atm)/2.
    pub fn equilibrium_pressures(&self, p_b: Option<f64>) -> (f64, f64) {
        let p_b = p_b.unwrap_or(0.5 * (self.supply_pa + self.atmosphere_pa));
        let p_a = (p_b * self.area_b() + self.atmosphere_pa * self.area_rod()) / self.area_a();
        (p_a, p_b)
    }

    /// Initial chamber pressures per the `p_a0_pa` / `p_b0_pa` rules.
    pub fn initial_pressures(&self) -> (f64, f64) {
        match (self.p_a0_pa, self.p_b0_pa) {
            (Some(a), Some(b)) => (a, b),
            (Some(a), None) => {
                let b = (a * self.area_a() - self.atmosphere_pa * self.area_rod()) / self.area_b();
                (a, b)
            }
            (None, b) => self.equilibrium_pressures(b),
        }
    }

    /// Worst-case rate λ (1/s) of the pressure mode: a chamber at its dead volume on a fully
    /// open path in the laminar segment (steepest part of the flow curve), charged with α_in.
    /// The explicit pressure update is monotone for h·λ ≤ 1.
    pub fn stiffest_pressure_rate(&self, extra_volume_m3: f64, conductance_gain: f64) -> f64 {
        let v_min = self.dead_volume_a_m3.min(self.dead_volume_b_m3) + extra_volume_m3;
        let dmdp = orifice::max_flow_slope(
            self.sonic_conductance * conductance_gain.max(1.0),
            self.critical_pressure_ratio,
            self.laminar_pressure_ratio,
            self.temperature_k,
        );
        self.alpha_in.max(self.alpha_out) * R_AIR * self.temperature_k * dmdp / v_min
    }

    /// Check every field; the first problem found is reported by name.
    pub fn validate(&self) -> Result<(), RigError> {
        use RigError as E;
        let fields: [(&'static str, f64); 32] = [
            ("bore_m", self.bore_m),
            ("rod_m", self.rod_m),
            ("stroke_m", self.stroke_m),
            ("dead_volume_a_m3", self.dead_volume_a_m3),
            ("dead_volume_b_m3", self.dead_volume_b_m3),
            ("supply_pa", self.supply_pa),
            ("atmosphere_pa", self.atmosphere_pa),
            ("temperature_k", self.temperature_k),
            ("alpha_in", self.alpha_in),
            ("alpha_out", self.alpha_out),
            ("alpha", self.alpha),
            ("u_max", self.u_max),
            ("b_l", self.b_l),
            ("b_r", self.b_r),
            ("spool_time_constant_s", self.spool_time_constant_s),
            ("sonic_conductance", self.sonic_conductance),
            ("critical_pressure_ratio", self.critical_pressure_ratio),
            ("laminar_pressure_ratio", self.laminar_pressure_ratio),
            ("piston_mass_kg", self.piston_mass_kg),
            ("load_kg", self.load_kg),
            ("viscous_n_s_per_m", self.viscous_n_s_per_m),
            ("coulomb_n", self.coulomb_n),
            ("stiction_n", self.stiction_n),
            ("stribeck_velocity_m_s", self.stribeck_velocity_m_s),
            ("guide_friction_coeff", self.guide_friction_coeff),
            ("guide_stiction_ratio", self.guide_stiction_ratio),
            ("guide_viscous_n_s_per_m_per_kg", self.guide_viscous_n_s_per_m_per_kg),
            ("restitution", self.restitution),
            ("noise_std_m", self.noise_std_m),
            ("quantization_m", self.quantization_m),
            ("ts", self.ts),
            ("dt_internal_s", self.dt_internal_s),
        ];
        for (name, v) in fields {
            if !v.is_finite() {
                return Err(E::config(name, v, "must be a finite number"));
            }
        }
        let positive = [
            ("bore_m", self.bore_m),
            ("rod_m", self.rod_m),
            ("stroke_m", self.stroke_m),
            ("dead_volume_a_m3", self.dead_volume_a_m3),
            ("dead_volume_b_m3", self.dead_volume_b_m3),
            ("atmosphere_pa", self.atmosphere_pa),
            ("temperature_k", self.temperature_k),
            ("u_max", self.u_max),
            ("sonic_conductance", self.sonic_conductance),
            ("piston_mass_kg", self.piston_mass_kg),
            ("stribeck_velocity_m_s", self.stribeck_velocity_m_s),
            ("ts", self.ts),
            ("dt_internal_s", self.dt_internal_s),
        ];
        for (name, v) in positive {
            if v <= 0.0 {
                return Err(E::config(name, v, "must be > 0"));
            }
        }
        let non_negative = [
            ("load_kg", self.load_kg),
            ("viscous_n_s_per_m", self.viscous_n_s_per_m),
            ("coulomb_n", self.coulomb_n),
            ("guide_friction_coeff", self.guide_friction_coeff),
            ("guide_viscous_n_s_per_m_per_kg", self.guide_viscous_n_s_per_m_per_kg),
            ("spool_time_constant_s", self.spool_time_constant_s),
            ("noise_std_m", self.noise_std_m),
            ("quantization_m", self.quantization_m),
        ];
        for (name, v) in non_negative {
            if v < 0.0 {
                return Err(E::config(name, v, "must be ≥ 0"));
            }
        }
        if self.rod_m >= self.bore_m {
            return Err(E::config("rod_m", self.rod_m, format!("must be smaller than bore_m = {}", self.bore_m)));
        }
        if self.supply_pa <= self.atmosphere_pa {
            return Err(E::config(
                "supply_pa",
                self.supply_pa,
                format!("must exceed atmosphere_pa = {} (absolute pressures)", self.atmosphere_pa),
            ));
        }
        for (name, v) in [("alpha_in", self.alpha_in), ("alpha_out", self.alpha_out), ("alpha", self.alpha)] {
            if !(1.0..=GAMMA_AIR).contains(&v) {
                return Err(E::config(name, v, "polytropic exponent must lie in [1, 1.4] (isothermal … adiabatic)"));
            }
        }
        if !(self.b_l < 0.0 && self.b_l > -self.u_max) {
            return Err(E::config("b_l", self.b_l, format!("need -u_max < b_l < 0 (u_max = {})", self.u_max)));
        }
        if !(self.b_r > 0.0 && self.b_r < self.u_max) {
            return Err(E::config("b_r", self.b_r, format!("need 0 < b_r < u_max (u_max = {})", self.u_max)));
        }
        if !(0.0..1.0).contains(&self.critical_pressure_ratio) {
            return Err(E::config("critical_pressure_ratio", self.critical_pressure_ratio, "must lie in [0, 1)"));
        }
        if !(self.laminar_pressure_ratio > self.critical_pressure_ratio && self.laminar_pressure_ratio < 1.0) {
            return Err(E::config(
                "laminar_pressure_ratio",
                self.laminar_pressure_ratio,
                "must lie in (critical_pressure_ratio, 1)",
            ));
        }
        if self.stiction_n < self.coulomb_n {
            return Err(E::config("stiction_n", self.stiction_n, format!("must be ≥ coulomb_n = {}", self.coulomb_n)));
        }
        if self.guide_stiction_ratio < 1.0 {
            return Err(E::config(
                "guide_stiction_ratio",
                self.guide_stiction_ratio,
                "must be ≥ 1 (breakaway at least the sliding level)",
            ));
        }
        if !(0.0..1.0).contains(&self.restitution) {
            return Err(E::config("restitution", self.restitution, "must lie in [0, 1)"));
        }
        let n = self.ts / self.dt_internal_s;
        if n > MAX_INTERNAL_STEPS {
            return Err(E::config(
                "dt_internal_s",
                self.dt_internal_s,
                format!("splits ts = {} into more than {MAX_INTERNAL_STEPS} internal steps", self.ts),
            ));
        }
        if n < 1.0 - 1e-9 || (n - n.round()).abs() > 1e-6 * n.max(1.0) {
            return Err(E::config(
                "dt_internal_s",
                self.dt_internal_s,
                format!("must divide ts = {} into a whole number of internal steps", self.ts),
            ));
        }
        if !(0.0..=self.stroke_m).contains(&self.x0_m) || !self.x0_m.is_finite() {
            return Err(E::config("x0_m", self.x0_m, format!("must lie in [0, stroke_m = {}]", self.stroke_m)));
        }
        for (name, p) in [("p_a0_pa", self.p_a0_pa), ("p_b0_pa", self.p_b0_pa)] {
            if let Some(p) = p {
                if !(p.is_finite() && p >= self.atmosphere_pa && p <= self.supply_pa) {
                    return Err(E::config(name, p, "initial pressure must lie in [atmosphere_pa, supply_pa]"));
                }
            }
        }
        let (pa, pb) = self.initial_pressures();
        for (name, p) in [("p_a0_pa", pa), ("p_b0_pa", pb)] {
            if !(p >= self.atmosphere_pa * (1.0 - 1e-9) && p <= self.supply_pa * (1.0 + 1e-9)) {
                return Err(E::config(name, p, "the balancing initial pressure falls outside [atmosphere, supply]"));
            }
        }
        self.check_step(0.0, 1.0, self.piston_mass_kg, 0.0)
    }

    /// Stability of the fixed step for the given extra dead volume, conductance gain, smallest
    /// moving mass and extra spring stiffness (effects can change all four).
    pub(crate) fn check_step(&self, extra_volume: f64, c_gain: f64, m_min: f64, k_extra: f64) -> Result<(), RigError> {
        let h = self.dt_internal_s;
        let lam = self.stiffest_pressure_rate(extra_volume, c_gain);
        if h * lam > 1.0 {
            return Err(RigError::config(
                "dt_internal_s",
                h,
                format!(
                    "too coarse for the stiffest pressure mode (h·λ = {:.2} > 1, λ = {lam:.0}/s): \
                     reduce it, enlarge the dead volumes or lower laminar_pressure_ratio",
                    h * lam
                ),
            ));
        }
        // Pneumatic spring of both chambers at supply pressure and dead volume, plus extra springs.
        let v_min = self.dead_volume_a_m3.min(self.dead_volume_b_m3) + extra_volume;
        let k_air = self.alpha * self.supply_pa * self.area_a() * self.area_a() / v_min;
        let omega = ((k_air + k_extra) / m_min).sqrt();
        if omega * h > 0.2 {
            return Err(RigError::config(
                "dt_internal_s",
                h,
                format!("too coarse for the stiffest mechanical mode (ω·h = {:.3} > 0.2)", omega * h),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn guide_friction_fields_are_checked_by_name() {
        let bad = RigConfig { guide_stiction_ratio: 0.9, ..RigConfig::default() };
        match bad.validate() {
            Err(RigError::Config { field, .. }) => assert_eq!(field, "guide_stiction_ratio"),
            other => panic!("expected a guide_stiction_ratio error, got {other:?}"),
        }
        let bad = RigConfig { guide_viscous_n_s_per_m_per_kg: -1.0, ..RigConfig::default() };
        match bad.validate() {
            Err(RigError::Config { field, .. }) => {
                assert_eq!(field, "guide_viscous_n_s_per_m_per_kg")
            }
            other => panic!("expected a guide_viscous error, got {other:?}"),
        }
        assert!(RigConfig::default().validate().is_ok());
    }
}
