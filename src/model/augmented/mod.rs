//! Augmented Hammerstein model: the plain dead-zone → ARX model plus the physical effects it lacks
//! (DESIGN.md §7 vocabulary), as `epa diagnose` writes them into [`ModelFile::effects`].
//!
//! Every effect has a fixed place in the signal chain, whatever its place in the list (each kind at
//! most once), because the physics fixes the order:
//!
//! ```text
//! u ─ valve_saturation ─ dead_time ─ coulomb_friction ─ dead-zone ─ direction_asymmetry
//!   ─ supply_pressure_drift ─ air_compressibility ─ ARX (+ load_change, end_stop, or the
//!   ARX's own spring moved by air_compressibility) = piston x
//!   ─ backlash ─ sensor_drift ─ measured y
//! ```
//!
//! A fractional dead time holds the older of two commands for part of each sample, so it mixes the
//! flows of the two, each after the friction's offsets and the dead zone (mixing the commands
//! themselves would average a loop's chatter away).
//!
//! A supply drift acts twice: on the flow before the ARX and on the ARX's air spring. An air
//! compressibility moves the ARX's own air spring when it has one, and is a lag before the ARX only
//! when it has none.
//!
//! Times inside effects (`at_s`, drift) count from the first sample (t = k·Ts), because prediction
//! sees only `u` and `y`. The ARX acts on deviations from `y0 = y[0]`, exactly as in
//! [`Hammerstein::predict`]; with no effects the two predictors agree sample for sample.
//!
//! k-step prediction needs the hidden state at the prediction origin (the piston position behind a
//! backlash, the filters' states). It comes from an observer run along the recording: the one-step
//! prediction of the piston position, corrected by the measurement (see `Chain::correct`).

use serde::{Deserialize, Serialize};

use super::{Hammerstein, ModelError, ModelFile, Plant};

mod chain;

pub use chain::{supply_ratio, SUPPLY_GAIN_EXPONENT, SUPPLY_RANGE};
use chain::{Chain, State};

/// A physical effect the plain Hammerstein model lacks. Parameters in SI units (V, s, m, 1/s).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "effect", rename_all = "snake_case", deny_unknown_fields)]
pub enum Effect {
    /// Coulomb friction with stiction. In a flow-controlled pneumatic cylinder the friction is held
    /// by a pressure difference across the piston, so it acts on the flow: the dead-zone output,
    /// integrated, first swings a held state across ±`breakaway_charge_v_s` (V·s; play of width
    /// twice that on the integrated flow) and only the excess moves the piston. A move in the same
    /// direction as the last starts at once; a reversal waits 2·charge/u_d. As command offsets
    /// (the physics of a force-controlled drive), while moving the command is also offset by
    /// `kinetic_v` against the motion, and from rest it must exceed `breakaway_v` (≥ kinetic);
    /// "rest" = model velocity below `stick_velocity_m_s`.
    CoulombFriction {
        kinetic_v: f64,
        breakaway_v: f64,
        #[serde(default)]
        breakaway_charge_v_s: f64,
        stick_velocity_m_s: f64,
    },
    /// Extra pure input delay in s. A fractional part f mixes the flows (after friction and dead
    /// zone) of the two commands it falls between, f of the older: the flow of a held command
    /// delayed by part of a sample.
    DeadTime { delay_s: f64 },
    /// The valve opening saturates: the command is clipped to ±`u_sat_v` before the dead-zone.
    ValveSaturation { u_sat_v: f64 },
    /// Play of total width `play_m` between the piston and the measured position.
    Backlash { play_m: f64 },
    /// The supply pressure drifts linearly, `p(t) = p(0) · (1 + pressure_rate_per_s · t)`, from the
    /// model's own at the first sample (held within [`SUPPLY_RANGE`]). The chamber pressures follow
    /// it, and with them the air spring's stiffness (the mode's `c₀` × p(t)/p(0) in 0.5 % steps, so
    /// ω ∝ √p; a first-order velocity lag has no spring and keeps its mode); the velocity gain
    /// follows only weakly, × (p(t)/p(0))^[`SUPPLY_GAIN_EXPONENT`], since the valve meters flow per
    /// chamber pressure.
    SupplyPressureDrift { pressure_rate_per_s: f64 },
    /// From `at_s` on, the moving mass is × `mass_factor`: the ARX's mode between flow and velocity
    /// (the air spring) slows, the velocity gain stays (see [`super::mode`]).
    LoadChange { at_s: f64, mass_factor: f64 },
    /// Gain for extending (u_d > 0) is `1 + asymmetry`, for retracting `1 − asymmetry`.
    DirectionAsymmetry { asymmetry: f64 },
    /// The pneumatic spring resonates at `wn_rad_s` with damping `zeta` (more dead volume in the
    /// chambers or tubing makes it softer). An ARX with an air spring of its own (a pole pair
    /// besides the integrator, [`super::mode`]) has that spring moved there, its DC velocity gain
    /// kept; an ARX without one gets a second-order lag (unit static gain) between flow and velocity.
    AirCompressibility { wn_rad_s: f64, zeta: f64 },
    /// The sensor reading drifts at `rate_m_s` (measured = true + rate · t).
    SensorDrift { rate_m_s: f64 },
    /// The piston cannot leave `[y_min_m, y_max_m]` (the cylinder's end stops).
    EndStop { y_min_m: f64, y_max_m: f64 },
}

/// The §7 names, in signal-chain order (load_change acts on the ARX itself, and so does
/// air_compressibility on an ARX with an air spring of its own).
pub const EFFECT_NAMES: [&str; 10] = [
    "valve_saturation",
    "dead_time",
    "coulomb_friction",
    "direction_asymmetry",
    "supply_pressure_drift",
    "load_change",
    "air_compressibility",
    "end_stop",
    "backlash",
    "sensor_drift",
];

impl Effect {
    /// The snake_case name (DESIGN.md §7), also the serde tag.
    pub fn name(&self) -> &'static str {
        match self {
            Effect::CoulombFriction { .. } => "coulomb_friction",
            Effect::DeadTime { .. } => "dead_time",
            Effect::ValveSaturation { .. } => "valve_saturation",
            Effect::Backlash { .. } => "backlash",
            Effect::SupplyPressureDrift { .. } => "supply_pressure_drift",
            Effect::LoadChange { .. } => "load_change",
            Effect::DirectionAsymmetry { .. } => "direction_asymmetry",
            Effect::AirCompressibility { .. } => "air_compressibility",
            Effect::SensorDrift { .. } => "sensor_drift",
            Effect::EndStop { .. } => "end_stop",
        }
    }

    /// Parameters as (name, value, unit), names as in the serialised form.
    pub fn parameters(&self) -> Vec<(&'static str, f64, &'static str)> {
        match *self {
            Effect::CoulombFriction { kinetic_v, breakaway_v, breakaway_charge_v_s, stick_velocity_m_s } => vec![
                ("kinetic_v", kinetic_v, "V"),
                ("breakaway_v", breakaway_v, "V"),
                ("breakaway_charge_v_s", breakaway_charge_v_s, "V·s"),
                ("stick_velocity_m_s", stick_velocity_m_s, "m/s"),
            ],
            Effect::DeadTime { delay_s } => vec![("delay_s", delay_s, "s")],
            Effect::ValveSaturation { u_sat_v } => vec![("u_sat_v", u_sat_v, "V")],
            Effect::Backlash { play_m } => vec![("play_m", play_m, "m")],
            Effect::SupplyPressureDrift { pressure_rate_per_s } => {
                vec![("pressure_rate_per_s", pressure_rate_per_s, "1/s")]
            }
            Effect::LoadChange { at_s, mass_factor } => vec![("at_s", at_s, "s"), ("mass_factor", mass_factor, "1")],
            Effect::DirectionAsymmetry { asymmetry } => vec![("asymmetry", asymmetry, "1")],
            Effect::AirCompressibility { wn_rad_s, zeta } => {
                vec![("wn_rad_s", wn_rad_s, "rad/s"), ("zeta", zeta, "1")]
            }
            Effect::SensorDrift { rate_m_s } => vec![("rate_m_s", rate_m_s, "m/s")],
            Effect::EndStop { y_min_m, y_max_m } => vec![("y_min_m", y_min_m, "m"), ("y_max_m", y_max_m, "m")],
        }
    }

    /// Check the parameters are physical; `ts` is the model's sample period.
    pub fn validate(&self, ts: f64) -> Result<(), ModelError> {
        let name = self.name();
        let bad = |msg: String| Err(ModelError::Invalid(format!("effect {name}: {msg}")));
        if let Some((p, v, _)) = self.parameters().into_iter().find(|(_, v, _)| !v.is_finite()) {
            return bad(format!("parameter {p} is not finite ({v})"));
        }
        match *self {
            Effect::CoulombFriction { kinetic_v, breakaway_v, breakaway_charge_v_s, stick_velocity_m_s } => {
                if kinetic_v < 0.0 || breakaway_v < kinetic_v {
                    return bad(format!("need 0 <= kinetic_v <= breakaway_v (got {kinetic_v} V, {breakaway_v} V)"));
                }
                if breakaway_charge_v_s < 0.0 {
                    return bad(format!("breakaway_charge_v_s must be >= 0 (got {breakaway_charge_v_s})"));
                }
                if stick_velocity_m_s <= 0.0 {
                    return bad(format!("stick_velocity_m_s must be positive (got {stick_velocity_m_s})"));
                }
            }
            Effect::DeadTime { delay_s } if !(0.0..=10.0).contains(&delay_s) => {
                return bad(format!("delay_s must lie in [0, 10] s (got {delay_s})"))
            }
            Effect::ValveSaturation { u_sat_v } if u_sat_v <= 0.0 => {
                return bad(format!("u_sat_v must be positive (got {u_sat_v})"))
            }
            // Bounds far outside anything physical (or that diagnosis fits), inside which the
            // simulation stays finite: a play wider than any stroke, a mass changed a
            // hundredfold, a sensor drifting faster than a piston moves.
            Effect::Backlash { play_m } if !(0.0..=1.0).contains(&play_m) => {
                return bad(format!("play_m must lie in [0, 1] m (got {play_m})"))
            }
            Effect::LoadChange { at_s, mass_factor } if at_s < 0.0 || !(0.01..=100.0).contains(&mass_factor) => {
                return bad(format!("need at_s >= 0 and mass_factor in [0.01, 100] (got {at_s}, {mass_factor})"))
            }
            Effect::SensorDrift { rate_m_s } if rate_m_s.abs() > 10.0 => {
                return bad(format!("|rate_m_s| must be at most 10 m/s (got {rate_m_s})"))
            }
            Effect::DirectionAsymmetry { asymmetry } if asymmetry.abs() >= 1.0 => {
                return bad(format!("|asymmetry| must be below 1 (got {asymmetry})"))
            }
            Effect::AirCompressibility { wn_rad_s, zeta } => {
                if wn_rad_s < 0.1 || !(zeta > 0.0 && zeta <= 10.0) {
                    return bad(format!("need wn_rad_s >= 0.1 and 0 < zeta <= 10 (got {wn_rad_s}, {zeta})"));
                }
                if wn_rad_s * ts >= std::f64::consts::PI {
                    return bad(format!("wn_rad_s = {wn_rad_s} is above the Nyquist frequency of Ts = {ts} s"));
                }
            }
            Effect::EndStop { y_min_m, y_max_m } if y_min_m >= y_max_m => {
                return bad(format!("y_min_m must be below y_max_m (got {y_min_m}, {y_max_m})"))
            }
            _ => {}
        }
        Ok(())
    }
}

/// A Hammerstein model with effects. `base` may differ from the file it came from only in what
/// diagnosis re-fitted (the ARX gain).
#[derive(Clone, Debug, PartialEq)]
pub struct AugmentedModel {
    pub base: Hammerstein,
    /// Sample period in s.
    pub ts: f64,
    pub effects: Vec<Effect>,
}

impl AugmentedModel {
    pub fn new(base: Hammerstein, ts: f64, effects: Vec<Effect>) -> Result<Self, ModelError> {
        let m = AugmentedModel { base, ts, effects };
        m.validate()?;
        Ok(m)
    }

    pub fn validate(&self) -> Result<(), ModelError> {
        self.base.validate()?;
        if !(self.ts.is_finite() && self.ts > 0.0) {
            return Err(ModelError::Invalid(format!("sample period ts must be positive (got {})", self.ts)));
        }
        for (i, e) in self.effects.iter().enumerate() {
            e.validate(self.ts)?;
            if self.effects[..i].iter().any(|o| o.name() == e.name()) {
                return Err(ModelError::Invalid(format!("effect {} appears more than once", e.name())));
            }
            if let Effect::AirCompressibility { wn_rad_s, .. } = *e {
                let own_spring = super::mode::ModeShift::new(&self.base.arx, self.ts).and_then(|m| m.spring());
                if own_spring.is_some() && wn_rad_s * self.ts >= 0.5 * std::f64::consts::PI {
                    // Beyond a quarter of the sampling frequency the moved pair leaves the right
                    // half of the z-plane, where the mode is no longer found (a load change or a
                    // drift on it would be dropped).
                    return Err(ModelError::Invalid(format!(
                        "effect air_compressibility: the model's air spring cannot be moved to wn_rad_s = {wn_rad_s} \
                         (at most a quarter of the sampling frequency, {:.1} rad/s)",
                        0.5 * std::f64::consts::PI / self.ts
                    )));
                }
            }
            if matches!(e, Effect::LoadChange { .. }) && super::mode::heavier(&self.base.arx, 2.0, self.ts).is_none() {
                return Err(ModelError::Invalid(format!(
                    "effect load_change: the ARX (na = {}) has no mode besides the integrator for a heavier mass to slow",
                    self.base.arx.na()
                )));
            }
        }
        Ok(())
    }

    /// Read the model and its effects from a model document.
    pub fn from_file(file: &ModelFile) -> Result<Self, ModelError> {
        file.validate()?;
        let effects = file
            .effects
            .iter()
            .enumerate()
            .map(|(i, v)| {
                serde_json::from_value::<Effect>(v.clone()).map_err(|e| ModelError::Parse(format!("effects[{i}]: {e}")))
            })
            .collect::<Result<Vec<_>, _>>()?;
        Self::new(file.hammerstein(), file.ts, effects)
    }

    /// The model document: `template`'s metadata with this model's Hammerstein part and effects.
    pub fn to_file(&self, template: &ModelFile) -> ModelFile {
        let mut f = template.clone();
        f.ts = self.ts;
        f.deadzone = self.base.deadzone;
        f.arx = self.base.arx.clone();
        f.effects = self.effects.iter().map(|e| serde_json::to_value(e).expect("effect serialises")).collect();
        f
    }

    /// Free-run simulation from rest at `y0` (m): `y[k]` is the output at sample k, before `u[k]` acts.
    pub fn simulate(&self, u: &[f64], y0: f64) -> Vec<f64> {
        let c = Chain::new(self, y0, u.len());
        let v = c.command(u);
        let mut s = c.rest();
        v.iter()
            .map(|&vk| {
                let y = c.output(&s);
                c.step(&mut s, vk);
                y
            })
            .collect()
    }

    /// k-step-ahead prediction (k ≥ 1), same contract as [`Hammerstein::predict`]: ŷ(t) from the
    /// measurements up to t−k and the inputs up to t−1; samples before the first full window are
    /// copied from `y`. Operating point `y0 = y[0]`.
    pub fn predict(&self, u: &[f64], y: &[f64], k: usize) -> Vec<f64> {
        let all: Vec<usize> = (0..y.len()).collect();
        let p = self.predict_at(u, y, k, &all);
        let mut out = y.to_vec();
        for (&t, v) in all.iter().zip(p) {
            out[t] = v;
        }
        out
    }

    /// The signals the ARX sees when the chain is driven along a recording (the observer corrected
    /// by every measurement): `x[t]`, the piston deviation from `y[0]` behind the output-side
    /// effects, and `ud[t]`, the processed input entering the ARX at t (after the input-side
    /// effects). `x[t] + a_1 x[t−1] + … = b_1 ud[t−nk] + …` is the regression that re-fits the ARX
    /// with the effects in place.
    pub fn arx_data(&self, u: &[f64], y: &[f64]) -> (Vec<f64>, Vec<f64>) {
        assert_eq!(u.len(), y.len(), "arx_data: u and y must have the same length");
        let y0 = y.first().copied().unwrap_or(0.0);
        let c = Chain::new(self, y0, y.len());
        let v = c.command(u);
        let mut s = c.rest();
        let n = y.len();
        let (mut x, mut ud) = (Vec::with_capacity(n), Vec::with_capacity(n));
        for t in 0..n {
            c.correct(&mut s, y[t]);
            x.push(s.x[0]);
            c.step(&mut s, v[t]);
            ud.push(s.ud[0]);
        }
        (x, ud)
    }

    /// The k-step-ahead prediction at the sample indices `at` only (sorted ascending); cheaper than
    /// [`predict`](Self::predict) when fitting on a subset.
    pub fn predict_at(&self, u: &[f64], y: &[f64], k: usize, at: &[usize]) -> Vec<f64> {
        assert_eq!(u.len(), y.len(), "predict: u and y must have the same length");
        debug_assert!(at.windows(2).all(|w| w[0] < w[1]), "predict_at: indices must be sorted");
        // A horizon of the whole record already copies every sample: longer ones change nothing.
        let k = k.clamp(1, y.len().max(1));
        let y0 = y.first().copied().unwrap_or(0.0);
        let c = Chain::new(self, y0, y.len());
        let v = c.command(u);
        let start = c.history() + c.delay_samples() + k - 1;
        let mut obs = c.rest();
        c.correct(&mut obs, y[0]);
        let mut scratch = obs.clone();
        let mut out = Vec::with_capacity(at.len());
        for &t in at {
            if t < start || t >= y.len() {
                out.push(y.get(t).copied().unwrap_or(f64::NAN));
                continue;
            }
            let origin = t - k;
            while obs.t < origin {
                let vt = v[obs.t];
                c.step(&mut obs, vt);
                let yt = y[obs.t];
                c.correct(&mut obs, yt);
            }
            scratch.clone_from(&obs);
            for &vs in &v[origin..t] {
                c.step(&mut scratch, vs);
            }
            out.push(c.output(&scratch));
        }
        out
    }
}

/// k-step-ahead prediction of a model document (`k = None`: free run from rest at `y[0]`).
/// This is what `epa simulate` calls for a model with effects.
pub fn predict(model: &ModelFile, u: &[f64], y: &[f64], k: Option<usize>) -> Result<Vec<f64>, ModelError> {
    if u.len() != y.len() {
        return Err(ModelError::Invalid(format!("u and y have different lengths ({} and {})", u.len(), y.len())));
    }
    let m = AugmentedModel::from_file(model)?;
    finite(match k {
        Some(k) => m.predict(u, y, k),
        None => m.simulate(u, y.first().copied().unwrap_or(0.0)),
    })
}

/// Free-run simulation of a model document from rest at `y0`.
pub fn simulate(model: &ModelFile, u: &[f64], y0: f64) -> Result<Vec<f64>, ModelError> {
    finite(AugmentedModel::from_file(model)?.simulate(u, y0))
}

/// The output, or an error naming the first sample where it stopped being a number (a model
/// that diverges on this input: no file with `inf` in it).
pub fn finite(y: Vec<f64>) -> Result<Vec<f64>, ModelError> {
    match y.iter().position(|v| !v.is_finite()) {
        None => Ok(y),
        Some(k) => Err(ModelError::Invalid(format!(
            "the model's output is not finite from sample {k} on ({}): it diverges on this input",
            y[k]
        ))),
    }
}

/// Stepping simulator of an augmented model, as a [`Plant`] (no noise: the model's output).
pub struct AugmentedSim {
    chain: Chain,
    state: State,
    /// Past commands, newest first (for the dead time).
    u_past: Vec<f64>,
}

impl AugmentedSim {
    /// Start at rest at `y0` (m).
    pub fn new(model: &AugmentedModel, y0: f64) -> Self {
        // Open-ended: the ARX schedule covers the whole range a drift can reach.
        let chain = Chain::new(model, y0, usize::MAX / 2);
        let state = chain.rest();
        let keep = chain.delay_samples() + 2;
        AugmentedSim { chain, state, u_past: vec![0.0; keep] }
    }
}

impl Plant for AugmentedSim {
    fn output(&self) -> f64 {
        self.chain.output(&self.state)
    }

    fn step(&mut self, u: f64) {
        let clipped = self.chain.clip(u);
        super::push_front(&mut self.u_past, clipped);
        let v = self.chain.delayed(&self.u_past);
        self.chain.step(&mut self.state, v);
    }

    fn ts(&self) -> f64 {
        self.chain.ts
    }
}
