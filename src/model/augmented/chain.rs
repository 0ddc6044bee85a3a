//! The signal chain of an [`AugmentedModel`], compiled for stepping: each effect at its fixed place
//! (module docs of [`super`]), the ARX schedule of a changing mechanics, and the observer that
//! corrects the hidden state by the measurement.

use super::{AugmentedModel, Effect};
use crate::model::{Arx, Hammerstein};

/// Samples over which the friction's model velocity is estimated (robust to sensor noise).
const VELOCITY_WINDOW: usize = 3;

/// The command the valve sees during a sample, after saturation and the dead time: the delayed
/// command `now` and, for a delay of m + f samples (0 < f < 1), the one before it, which still
/// holds for the first f of the sample (`before` is read only then).
#[derive(Clone, Copy, Debug)]
pub(super) struct Command {
    now: f64,
    before: f64,
}

struct Friction {
    kinetic: f64,
    breakaway: f64,
    charge: f64,
    stick: f64,
}

impl Friction {
    /// The command less the friction's offsets at model velocity `vel`: the kinetic level in
    /// motion, the breakaway band at rest.
    fn offset(&self, c: f64, vel: f64) -> f64 {
        if vel.abs() > self.stick {
            c - self.kinetic * vel.signum()
        } else if c > self.breakaway {
            c - self.breakaway
        } else if c < -self.breakaway {
            c + self.breakaway
        } else {
            0.0
        }
    }
}

/// Steps of the drifting spring stiffness between two pre-computed ARXs (ln units: 0.5 %).
const STIFFNESS_STEP: f64 = 0.005;
/// The supply ratio p(t)/p(0) a drift is held within (a supply at a fifth, or five times, its start).
pub const SUPPLY_RANGE: (f64, f64) = (0.2, 5.0);

/// How the velocity gain follows the supply pressure, gain ∝ p^exponent. A flow-metering valve
/// sets the velocity by volume flow, which hardly depends on the pressure level (choked flow is
/// ∝ p, the chamber density too). Measured on the virtual rig identified at 400, 500 and 600 kPa
/// (`examples/supply_physics.rs`): the steady velocity gives ≈ 0.1, the 0.5 s-ahead fit of moves
/// ≈ 0.25 (the start of a move, when the chambers are off their working pressures, loses more).
pub const SUPPLY_GAIN_EXPONENT: f64 = 0.25;

/// p(t)/p(0) of a supply drifting at `rate` (1/s), held within [`SUPPLY_RANGE`].
pub fn supply_ratio(rate: f64, t: f64) -> f64 {
    (1.0 + rate * t).clamp(SUPPLY_RANGE.0, SUPPLY_RANGE.1)
}

/// The ARX in force at each sample when the mechanics change along the recording: a heavier mass
/// from `load_at` on (load_change), and the air spring's stiffness following the supply pressure,
/// `1 + rate·t` (supply_pressure_drift), quantised to [`STIFFNESS_STEP`] so that ARXs computed
/// once serve a whole recording (140 for the largest drift the diagnosis fits, at most 323 per mass
/// for an open-ended simulation). Without a change the ARX is the model's own, bit for bit.
struct ArxSchedule {
    load_at: f64,
    rate: f64,
    /// Index of ln(stiffness)/step of `before[0]` / `after[0]`.
    k_lo: i64,
    before: Vec<Arx>,
    after: Vec<Arx>,
}

impl ArxSchedule {
    /// `None` when nothing changes or the ARX has no mode to change. `samples`: how far in time
    /// the schedule must reach.
    fn new(arx: &Arx, ts: f64, load: Option<(f64, f64)>, rate: f64, samples: usize) -> Option<Self> {
        if load.is_none() && rate == 0.0 {
            return None;
        }
        let shift = crate::model::mode::ModeShift::new(arx, ts)?;
        if load.is_none() && !shift.has_spring() {
            // A drift without a spring to soften leaves the ARX as it is.
            return None;
        }
        let k = |t: f64| Self::index(rate, t);
        let end = samples as f64 * ts;
        let (k_lo, k_hi) = (k(0.0).min(k(end)), k(0.0).max(k(end)));
        let levels = |mass: f64| -> Vec<Arx> {
            (k_lo..=k_hi)
                .map(|i| {
                    if i == 0 && mass == 1.0 {
                        arx.clone()
                    } else {
                        shift.arx(mass, (i as f64 * STIFFNESS_STEP).exp())
                    }
                })
                .collect()
        };
        let (load_at, mass) = load.unwrap_or((f64::INFINITY, 1.0));
        let after = if load.is_some() { levels(mass) } else { vec![] };
        Some(ArxSchedule { load_at, rate, k_lo, before: levels(1.0), after })
    }

    fn index(rate: f64, t: f64) -> i64 {
        let s = supply_ratio(rate, t);
        (s.ln() / STIFFNESS_STEP).round() as i64
    }

    fn at(&self, tau: f64, ts: f64) -> &Arx {
        let levels = if tau >= self.load_at - 1e-9 * ts { &self.after } else { &self.before };
        let i = (Self::index(self.rate, tau) - self.k_lo).clamp(0, levels.len() as i64 - 1);
        &levels[i as usize]
    }
}

/// Tustin-discretised `wn² / (s² + 2ζ wn s + wn²)`: `y = b0 (x + 2x₁ + x₂) − a1 y₁ − a2 y₂`.
struct Biquad {
    b0: f64,
    a1: f64,
    a2: f64,
}

pub(super) struct Chain {
    m: Hammerstein,
    pub(super) ts: f64,
    y0: f64,
    sat: Option<f64>,
    delay: Option<(usize, f64)>,
    friction: Option<Friction>,
    asym: f64,
    supply_rate: f64,
    arx_schedule: Option<ArxSchedule>,
    air: Option<Biquad>,
    stop: Option<(f64, f64)>,
    play: f64,
    sensor_rate: f64,
    nx: usize,
}

#[derive(Clone, Debug)]
pub(super) struct State {
    /// Index of the current sample (the output `output()` reports).
    pub(super) t: usize,
    /// Piston deviations from y0, newest first: `x[0]` = x(t).
    pub(super) x: Vec<f64>,
    /// Processed inputs to the ARX, newest first: `ud[0]` = input at t−1.
    pub(super) ud: Vec<f64>,
    /// Biquad memory: inputs x₁, x₂, outputs y₁, y₂.
    air: [f64; 4],
    /// Backlash output (measured-side position, deviation from y0, without sensor drift).
    b: f64,
    /// Friction: the held pressure difference as integrated flow, within ±charge (V·s).
    charge: f64,
}

impl Chain {
    /// `samples`: the length of the recording the chain runs along (how far its ARX schedule
    /// must reach).
    pub(super) fn new(am: &AugmentedModel, y0: f64, samples: usize) -> Self {
        let ts = am.ts;
        let mut c = Chain {
            m: am.base.clone(),
            ts,
            y0,
            sat: None,
            delay: None,
            friction: None,
            asym: 0.0,
            supply_rate: 0.0,
            arx_schedule: None,
            air: None,
            stop: None,
            play: 0.0,
            sensor_rate: 0.0,
            nx: am.base.arx.na().max(1),
        };
        let mut load = None;
        for e in &am.effects {
            match *e {
                Effect::ValveSaturation { u_sat_v } => c.sat = Some(u_sat_v),
                Effect::DeadTime { delay_s } => {
                    let d = delay_s / ts;
                    let m = d.floor();
                    c.delay = Some((m as usize, d - m));
                }
                Effect::CoulombFriction { kinetic_v, breakaway_v, breakaway_charge_v_s, stick_velocity_m_s } => {
                    c.friction = Some(Friction {
                        kinetic: kinetic_v,
                        breakaway: breakaway_v,
                        charge: breakaway_charge_v_s,
                        stick: stick_velocity_m_s,
                    });
                    c.nx = c.nx.max(VELOCITY_WINDOW + 1);
                }
                Effect::DirectionAsymmetry { asymmetry } => c.asym = asymmetry,
                Effect::SupplyPressureDrift { pressure_rate_per_s } => c.supply_rate = pressure_rate_per_s,
                Effect::LoadChange { at_s, mass_factor } => load = Some((at_s, mass_factor)),
                Effect::AirCompressibility { wn_rad_s, zeta } => {
                    if let Some(moved) =
                        crate::model::mode::ModeShift::new(&c.m.arx, ts).and_then(|m| m.with_spring(wn_rad_s, zeta))
                    {
                        // The model has an air spring of its own: that one is the softer one.
                        c.m.arx = moved;
                        continue;
                    }
                    // Pre-warped so the resonance sits at wn exactly.
                    let w = 2.0 / ts * (wn_rad_s * ts / 2.0).tan();
                    let k = 2.0 / ts;
                    let a0 = k * k + 2.0 * zeta * w * k + w * w;
                    c.air = Some(Biquad {
                        b0: w * w / a0,
                        a1: (2.0 * w * w - 2.0 * k * k) / a0,
                        a2: (k * k - 2.0 * zeta * w * k + w * w) / a0,
                    });
                }
                Effect::SensorDrift { rate_m_s } => c.sensor_rate = rate_m_s,
                Effect::EndStop { y_min_m, y_max_m } => c.stop = Some((y_min_m - y0, y_max_m - y0)),
                Effect::Backlash { play_m } => c.play = play_m,
            }
        }
        // An ARX without a mode (validated against in `AugmentedModel::validate`; possible only
        // inside the optimiser) keeps its ARX.
        c.arx_schedule = ArxSchedule::new(&c.m.arx, ts, load, c.supply_rate, samples);
        c
    }

    /// Samples of history the recursion needs before a prediction window is fully measured.
    pub(super) fn history(&self) -> usize {
        self.m.arx.na().max(self.m.arx.input_memory()).max(if self.friction.is_some() { VELOCITY_WINDOW } else { 0 })
    }

    pub(super) fn delay_samples(&self) -> usize {
        self.delay.map_or(0, |(m, f)| m + usize::from(f > 0.0))
    }

    /// The command after the valve's saturation.
    pub(super) fn clip(&self, v: f64) -> f64 {
        self.sat.map_or(v, |s| v.clamp(-s, s))
    }

    /// The command the valve sees now, from the clipped commands `past` (newest first), as
    /// [`Self::command`] takes it along a record.
    pub(super) fn delayed(&self, past: &[f64]) -> Command {
        match self.delay {
            None => Command { now: past[0], before: past[0] },
            Some((m, _)) => Command { now: past[m], before: past[m + 1] },
        }
    }

    /// The command after saturation and dead time along a recording (both act on u alone). Before
    /// the recording the valve is taken at its null (0 V).
    pub(super) fn command(&self, u: &[f64]) -> Vec<Command> {
        let at = |i: isize| if i < 0 { 0.0 } else { self.clip(u[i as usize]) };
        match self.delay {
            None => u.iter().map(|&v| Command { now: self.clip(v), before: self.clip(v) }).collect(),
            Some((m, _)) => {
                let m = m as isize;
                (0..u.len() as isize).map(|t| Command { now: at(t - m), before: at(t - m - 1) }).collect()
            }
        }
    }

    pub(super) fn rest(&self) -> State {
        State {
            t: 0,
            x: vec![0.0; self.nx],
            ud: vec![0.0; self.m.arx.input_memory()],
            air: [0.0; 4],
            b: 0.0,
            charge: 0.0,
        }
    }

    pub(super) fn output(&self, s: &State) -> f64 {
        self.y0 + s.b + self.sensor_rate * s.t as f64 * self.ts
    }

    /// Apply the (saturated, delayed) command `v` at sample `s.t` and advance to `s.t + 1`.
    #[inline]
    pub(super) fn step(&self, s: &mut State, v: Command) {
        let tau = s.t as f64 * self.ts;
        let vel = || (s.x[0] - s.x[VELOCITY_WINDOW]) / (VELOCITY_WINDOW as f64 * self.ts);
        let flow = |c: f64| self.m.deadzone.apply(self.friction.as_ref().map_or(c, |f| f.offset(c, vel())));
        let mut d = flow(v.now);
        if let Some((_, f)) = self.delay.filter(|&(_, f)| f > 0.0) {
            // The older command holds for the first f of the sample: the valve's flow over it
            // mixes the two dead-zone outputs. Mixing the commands before the dead zone would
            // average a controller's sample-to-sample chatter away, and a "dead time" fitted
            // through that stands for a low-pass of the command (on the healthy rig's square
            // waves 22–23 ms were named for it).
            d = (1.0 - f) * d + f * flow(v.before);
        }
        if let Some(f) = self.friction.as_ref().filter(|f| f.charge > 0.0) {
            // The pressure difference that holds the friction: the flow first swings it across
            // ±charge (play on the integrated flow); only the excess moves the piston.
            let p = s.charge + d * self.ts;
            let held = p.clamp(-f.charge, f.charge);
            d = (p - held) / self.ts;
            s.charge = held;
        }
        if self.asym != 0.0 {
            d *= if d > 0.0 { 1.0 + self.asym } else { 1.0 - self.asym };
        }
        if self.supply_rate != 0.0 {
            d *= supply_ratio(self.supply_rate, tau).powf(SUPPLY_GAIN_EXPONENT);
        }
        if let Some(q) = &self.air {
            let a = &mut s.air;
            let out = q.b0 * (d + 2.0 * a[0] + a[1]) - q.a1 * a[2] - q.a2 * a[3];
            *a = [d, a[0], out, a[2]];
            d = out;
        }
        crate::model::push_front(&mut s.ud, d);
        let arx = match &self.arx_schedule {
            Some(a) => a.at(tau, self.ts),
            None => &self.m.arx,
        };
        let mut xn = arx.next_output(&s.x, &s.ud);
        if let Some((lo, hi)) = self.stop {
            xn = xn.clamp(lo, hi);
        }
        crate::model::push_front(&mut s.x, xn);
        let h = 0.5 * self.play;
        if h > 0.0 {
            if xn - h > s.b {
                s.b = xn - h;
            } else if xn + h < s.b {
                s.b = xn + h;
            }
        } else {
            s.b = xn;
        }
        s.t += 1;
    }

    /// Observer correction at the current sample with the measurement `y`. Without backlash the
    /// piston position is the measurement. With it, the predicted piston position is shifted by the
    /// innovation of the measured-side position (`y − predicted y`) and kept inside the play around
    /// `y`: in contact that is exactly `y ± play/2`, inside the gap the model's own position. The
    /// shift keeps the measurement noise in the state as the plain predictor does — projecting
    /// without it would filter noise and let a tiny "play" win on any recording.
    #[inline]
    pub(super) fn correct(&self, s: &mut State, y: f64) {
        let bm = y - self.y0 - self.sensor_rate * s.t as f64 * self.ts;
        let h = 0.5 * self.play;
        let mut x = if h > 0.0 { (s.x[0] + (bm - s.b)).clamp(bm - h, bm + h) } else { bm };
        if let Some((lo, hi)) = self.stop {
            x = x.clamp(lo, hi);
        }
        s.x[0] = x;
        s.b = bm;
    }
}
