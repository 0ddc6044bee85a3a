//! Switchable physical effects (DESIGN.md §7 vocabulary) layered on the nominal rig.
//!
//! Each effect is a small piece of physics inside the simulator (never a hack on the recorded
//! y): the diagnosis work records from a rig with some of these switched on and must name them.
//! `Default` = all off; serde skips the effects that are off, so `{}` is the nominal rig.

use serde::{Deserialize, Serialize};

use super::config::RigConfig;
use super::error::RigError;

/// Breakaway force of the extra friction, as a multiple of its Coulomb level (a little stiction,
/// the same 1.3× as the nominal seals).
pub const STICTION_FACTOR: f64 = 1.3;
/// Lowest supply pressure a drift can reach (Pa abs): below ~2 bar a drive like this one stalls;
/// the regulator's relief is assumed to hold it there.
pub const SUPPLY_FLOOR_PA: f64 = 2.0e5;
/// Highest supply pressure a drift can reach (Pa abs): the 10 bar rating of valve and cylinder.
pub const SUPPLY_CEILING_PA: f64 = 1.0e6;

/// The effect names, in the vocabulary of DESIGN.md §7.
pub const VOCABULARY: [&str; 10] = [
    "coulomb_friction",
    "dead_time",
    "valve_saturation",
    "backlash",
    "supply_pressure_drift",
    "load_change",
    "direction_asymmetry",
    "air_compressibility",
    "sensor_drift",
    "end_stop",
];

/// A step change of the moving mass (a part picked up or dropped).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoadChange {
    /// Time of the change (s).
    pub at_s: f64,
    /// Change of the load mass (kg) (negative = mass removed; the load may not go below 0).
    pub delta_kg: f64,
}

/// Which travel a soft stop limits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopSide {
    /// Blocks travel beyond the position in +x (extension).
    #[default]
    Upper,
    /// Blocks travel below the position in −x (retraction).
    Lower,
}

/// An external elastic buffer (shock absorber, obstacle) at a position inside the stroke.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SoftStop {
    /// Contact position of the piston (m), inside (0, stroke).
    pub position_m: f64,
    /// Which side of `position_m` is blocked.
    #[serde(default)]
    pub side: StopSide,
    /// Buffer stiffness (N/m); 1e5 N/m: a rubber buffer, ~6 mm deflection at full drive force.
    #[serde(default = "SoftStop::default_stiffness")]
    pub stiffness_n_per_m: f64,
    /// Buffer damping (N·s/m), acting only while in contact and only pushing.
    #[serde(default = "SoftStop::default_damping")]
    pub damping_n_s_per_m: f64,
}

impl SoftStop {
    fn default_stiffness() -> f64 {
        1.0e5
    }
    fn default_damping() -> f64 {
        300.0
    }
    /// A stop at `position_m` on `side` with the default buffer.
    pub fn new(position_m: f64, side: StopSide) -> Self {
        SoftStop {
            position_m,
            side,
            stiffness_n_per_m: Self::default_stiffness(),
            damping_n_s_per_m: Self::default_damping(),
        }
    }
}

/// The set of switched-on effects with their magnitudes. Each `None` = off.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Effects {
    /// Extra Coulomb friction of the seals (N) on top of the nominal, breakaway
    /// [`STICTION_FACTOR`]× higher (Stribeck curve with the rig's Stribeck velocity).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub coulomb_friction: Option<f64>,
    /// Extra transport delay of the valve command (s) (cable/fieldbus/driver), rounded to a whole
    /// number of internal steps.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dead_time: Option<f64>,
    /// The valve driver saturates the effective command at ±this (V) (< u_max): the spool never
    /// opens beyond it, which caps the speed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub valve_saturation: Option<f64>,
    /// Total mechanical play (m) between piston/rod and the sensed load: the load (with its guide
    /// friction and inertia) is a second body coupled through a gap of this width.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub backlash: Option<f64>,
    /// Total play (m) in the sensor's coupling: the transducer's carrier sits on the load through a
    /// loose clamp of this width, so the reading follows the load only once the clamp has taken
    /// up the play. The carrier is light and held by its own guide's friction (its braking
    /// capacity far above the rig's accelerations), so it stops where the load leaves it. The
    /// motion itself is untouched, unlike [`backlash`](Self::backlash); only what is measured
    /// lags. Named `backlash` in the DESIGN.md §7 vocabulary.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sensor_backlash: Option<f64>,
    /// Supply pressure ramp (Pa/s) from t = 0 (negative = drop), held within
    /// [[`SUPPLY_FLOOR_PA`], [`SUPPLY_CEILING_PA`]].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub supply_pressure_drift: Option<f64>,
    /// The moving mass changes by `delta_kg` at `at_s`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub load_change: Option<LoadChange>,
    /// Sensor offset drifting at this rate (m/s) from 0 at t = 0 (thermal drift of the transducer).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sensor_drift: Option<f64>,
    /// Gain (-) on the sonic conductance of the paths a positive command opens (supply → A and
    /// B → exhaust): < 1 = a partly clogged/worn extension side. 1 = no change.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub direction_asymmetry: Option<f64>,
    /// Extra dead volume on both chambers (m³) (longer/wider tubing): a softer air spring.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub air_compressibility: Option<f64>,
    /// An elastic stop inside the stroke.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub end_stop: Option<SoftStop>,
}

impl Effects {
    /// No effect switched on.
    pub fn none() -> Self {
        Effects::default()
    }

    /// True when every effect is off.
    pub fn is_none(&self) -> bool {
        self.active().is_empty()
    }

    /// Names (DESIGN.md §7 vocabulary) of the effects that are on, in [`VOCABULARY`] order.
    pub fn active(&self) -> Vec<&'static str> {
        let on = [
            self.coulomb_friction.is_some(),
            self.dead_time.is_some(),
            self.valve_saturation.is_some(),
            self.backlash.is_some() || self.sensor_backlash.is_some(),
            self.supply_pressure_drift.is_some(),
            self.load_change.is_some(),
            self.direction_asymmetry.is_some(),
            self.air_compressibility.is_some(),
            self.sensor_drift.is_some(),
            self.end_stop.is_some(),
        ];
        VOCABULARY.iter().zip(on).filter(|(_, o)| *o).map(|(n, _)| *n).collect()
    }

    /// Apply one `name=value` assignment (CLI form). Scalars take a number in the effect's unit;
    /// `load_change=AT_S:DELTA_KG`; `end_stop=POSITION_M[:upper|lower[:STIFFNESS_N_PER_M]]`.
    pub fn parse_assignment(&mut self, text: &str) -> Result<(), RigError> {
        let err = |reason: String| RigError::Parse { text: text.to_string(), reason };
        let (name, value) = text.split_once('=').ok_or_else(|| err("expected `name=value`".into()))?;
        let name = name.trim();
        let value = value.trim();
        let num = |s: &str| -> Result<f64, RigError> {
            s.trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| err(format!("`{s}` is not a finite number")))
        };
        match name {
            "coulomb_friction" => self.coulomb_friction = Some(num(value)?),
            "dead_time" => self.dead_time = Some(num(value)?),
            "valve_saturation" => self.valve_saturation = Some(num(value)?),
            "backlash" => self.backlash = Some(num(value)?),
            "sensor_backlash" => self.sensor_backlash = Some(num(value)?),
            "supply_pressure_drift" => self.supply_pressure_drift = Some(num(value)?),
            "sensor_drift" => self.sensor_drift = Some(num(value)?),
            "direction_asymmetry" => self.direction_asymmetry = Some(num(value)?),
            "air_compressibility" => self.air_compressibility = Some(num(value)?),
            "load_change" => {
                let (at, delta) =
                    value.split_once(':').ok_or_else(|| err("expected `load_change=AT_S:DELTA_KG`".into()))?;
                self.load_change = Some(LoadChange { at_s: num(at)?, delta_kg: num(delta)? });
            }
            "end_stop" => {
                let mut parts = value.split(':');
                let pos = num(parts.next().unwrap_or(""))?;
                let side = match parts.next().map(str::trim) {
                    None | Some("upper") => StopSide::Upper,
                    Some("lower") => StopSide::Lower,
                    Some(s) => return Err(err(format!("side `{s}` is neither `upper` nor `lower`"))),
                };
                let mut stop = SoftStop::new(pos, side);
                if let Some(k) = parts.next() {
                    stop.stiffness_n_per_m = num(k)?;
                }
                if parts.next().is_some() {
                    return Err(err("expected `end_stop=POSITION_M[:upper|lower[:STIFFNESS]]`".into()));
                }
                self.end_stop = Some(stop);
            }
            other => {
                return Err(err(format!("unknown effect `{other}`; known: {}, sensor_backlash", VOCABULARY.join(", "))))
            }
        }
        Ok(())
    }

    /// Check the magnitudes against the rig they are applied to.
    pub fn validate(&self, cfg: &RigConfig) -> Result<(), RigError> {
        use RigError as E;
        let finite = |name: &'static str, v: f64| {
            if v.is_finite() {
                Ok(v)
            } else {
                Err(E::effect(name, v, "must be a finite number"))
            }
        };
        if let Some(f) = self.coulomb_friction {
            if finite("coulomb_friction", f)? < 0.0 {
                return Err(E::effect("coulomb_friction", f, "extra friction force must be ≥ 0 N"));
            }
        }
        if let Some(d) = self.dead_time {
            if !(0.0..=1.0).contains(&finite("dead_time", d)?) {
                return Err(E::effect("dead_time", d, "must lie in [0, 1] s"));
            }
        }
        if let Some(s) = self.valve_saturation {
            let lo = cfg.b_r.max(-cfg.b_l);
            if !(finite("valve_saturation", s)? > lo && s < cfg.u_max) {
                return Err(E::effect(
                    "valve_saturation",
                    s,
                    format!("must lie in (max(b_r, -b_l) = {lo}, u_max = {}) V so the valve still opens", cfg.u_max),
                ));
            }
        }
        if let Some(w) = self.backlash {
            if !(0.0..=0.1 * cfg.stroke_m).contains(&finite("backlash", w)?) {
                return Err(E::effect("backlash", w, "play width must lie in [0, 10 % of the stroke] m"));
            }
        }
        if let Some(w) = self.sensor_backlash {
            if !(0.0..=0.02 * cfg.stroke_m).contains(&finite("sensor_backlash", w)?) {
                return Err(E::effect("sensor_backlash", w, "play width must lie in [0, 2 % of the stroke] m"));
            }
        }
        if let Some(r) = self.supply_pressure_drift {
            finite("supply_pressure_drift", r)?;
        }
        if let Some(lc) = self.load_change {
            if finite("load_change", lc.at_s)? < 0.0 {
                return Err(E::effect("load_change", lc.at_s, "`at_s` must be ≥ 0 s"));
            }
            if cfg.load_kg + finite("load_change", lc.delta_kg)? < 0.0 {
                return Err(E::effect(
                    "load_change",
                    lc.delta_kg,
                    format!("`delta_kg` would make the load negative (load_kg = {})", cfg.load_kg),
                ));
            }
        }
        if let Some(r) = self.sensor_drift {
            finite("sensor_drift", r)?;
        }
        if let Some(g) = self.direction_asymmetry {
            if !(finite("direction_asymmetry", g)? > 0.0 && g <= 4.0) {
                return Err(E::effect("direction_asymmetry", g, "conductance gain must lie in (0, 4]"));
            }
        }
        if let Some(v) = self.air_compressibility {
            if !(0.0..=1e-2).contains(&finite("air_compressibility", v)?) {
                return Err(E::effect("air_compressibility", v, "extra dead volume must lie in [0, 0.01] m³"));
            }
        }
        if let Some(s) = self.end_stop {
            if !(finite("end_stop", s.position_m)? > 0.0 && s.position_m < cfg.stroke_m) {
                return Err(E::effect(
                    "end_stop",
                    s.position_m,
                    format!("position must lie in (0, {}) m", cfg.stroke_m),
                ));
            }
            if finite("end_stop", s.stiffness_n_per_m)? <= 0.0 {
                return Err(E::effect("end_stop", s.stiffness_n_per_m, "stiffness must be > 0 N/m"));
            }
            if finite("end_stop", s.damping_n_s_per_m)? < 0.0 {
                return Err(E::effect("end_stop", s.damping_n_s_per_m, "damping must be ≥ 0 N·s/m"));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_is_all_off_and_serialises_empty() {
        let e = Effects::default();
        assert!(e.is_none());
        assert_eq!(serde_json::to_string(&e).unwrap(), "{}");
    }

    #[test]
    fn assignments_parse_and_name_themselves() {
        let mut e = Effects::none();
        e.parse_assignment("dead_time=0.02").unwrap();
        e.parse_assignment("load_change=10:5.5").unwrap();
        e.parse_assignment("end_stop=0.4:lower:2e5").unwrap();
        assert_eq!(e.dead_time, Some(0.02));
        assert_eq!(e.load_change, Some(LoadChange { at_s: 10.0, delta_kg: 5.5 }));
        let s = e.end_stop.unwrap();
        assert_eq!((s.position_m, s.side, s.stiffness_n_per_m), (0.4, StopSide::Lower, 2e5));
        assert_eq!(e.active(), vec!["dead_time", "load_change", "end_stop"]);
        let mut play = Effects::none();
        play.parse_assignment("sensor_backlash=0.001").unwrap();
        assert_eq!((play.sensor_backlash, play.backlash), (Some(0.001), None));
        assert_eq!(play.active(), vec!["backlash"]);
        assert!(play.parse_assignment("warp_drive=1").unwrap_err().to_string().contains("sensor_backlash"));
        assert!(e.parse_assignment("warp_drive=1").is_err());
        assert!(e.parse_assignment("dead_time=abc").is_err());
        assert!(e.parse_assignment("dead_time").is_err());
    }

    #[test]
    fn json_round_trip_and_unknown_field_rejected() {
        let mut e = Effects::none();
        e.backlash = Some(1e-3);
        e.end_stop = Some(SoftStop::new(0.3, StopSide::Upper));
        let s = serde_json::to_string(&e).unwrap();
        let back: Effects = serde_json::from_str(&s).unwrap();
        assert_eq!(back, e);
        assert!(serde_json::from_str::<Effects>(r#"{"backlash_m": 1e-3}"#).is_err());
        let partial: Effects = serde_json::from_str(r#"{"end_stop": {"position_m": 0.3}}"#).unwrap();
        assert_eq!(partial.end_stop.unwrap().stiffness_n_per_m, 1.0e5);
    }

    #[test]
    fn magnitudes_are_checked_against_the_rig() {
        let cfg = RigConfig::default();
        let bad = [
            Effects { valve_saturation: Some(6.0), ..Default::default() },
            Effects { valve_saturation: Some(0.5), ..Default::default() },
            Effects { dead_time: Some(-0.1), ..Default::default() },
            Effects { coulomb_friction: Some(f64::NAN), ..Default::default() },
            Effects { load_change: Some(LoadChange { at_s: 1.0, delta_kg: -100.0 }), ..Default::default() },
            Effects { end_stop: Some(SoftStop::new(0.6, StopSide::Upper)), ..Default::default() },
            Effects { direction_asymmetry: Some(0.0), ..Default::default() },
        ];
        for e in bad {
            assert!(e.validate(&cfg).is_err(), "{e:?} should be rejected");
        }
        let good = Effects { valve_saturation: Some(3.0), dead_time: Some(0.02), ..Default::default() };
        assert!(good.validate(&cfg).is_ok());
    }
}
