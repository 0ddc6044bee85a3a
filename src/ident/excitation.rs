//! Excitation signals for identification, and a weak position feedback that keeps the piston inside
//! its stroke while they play.
//!
//! **Paper eq. 1.** The extracted text reads `u(t) = 0.8 cos cos(2π·0.05t) + 0.5 cos(2π·0.2t) +
//! 3 cos cos(2π·0.05t)`: three cosines, two of them apparently at 0.05 Hz, which would merge into one
//! tone and make the signal poorer than the "rich frequencies input" the text announces. Our reading
//! ([`Multisine::paper_eq1`]) keeps the three amplitudes and the two legible frequencies and moves the
//! duplicated one a decade up: `u(t) = 3 cos(2π·0.05t) + 0.8 cos(2π·0.5t) + 0.5 cos(2π·0.2t)` V.
//! Amplitudes and frequencies are plain data, so any other reading is one struct literal away.
//!
//! **Richer option** ([`Excitation::rich`]): a Schroeder-phased multisine (harmonics of 0.2 Hz up to
//! 5 Hz, low crest factor) plus PRBS-like random steps (random level, random hold time), seeded. Steps give long
//! excursions through and beyond the dead band at many amplitudes, which is what the break points
//! are identified from; the tones give the ARX its frequency content.
//!
//! **Staying inside the stroke.** The rig is close to an integrator with end stops at 0 and 0.5 m, so
//! any open-loop excitation with a non-zero mean of `u_d` (an asymmetric dead-zone makes one even from
//! a zero-mean `u`) drifts into a stop. [`PositionHold`] adds a low-gain proportional position feedback
//! `u = sat(e(t) + k_p (y_ref − y))`: the piston wanders around `y_ref` (mid-stroke) while, above the
//! loop's bandwidth (≈ k_p·velocity gain, well below the tones), the excitation dominates the valve
//! command. This is closed-loop identification; least-squares ARX stays consistent under feedback
//! when the equation error is white (the regressors are past values only) and the excitation keeps
//! the data informative, which the excitation dominating guarantees. The feedback acts on the
//! measured `y`, which is what a controller on the rig sees.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::model::Plant;
use crate::recording::Recording;

use super::IdentError;

/// One cosine component `A cos(2π f t + φ)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tone {
    /// Amplitude in V.
    pub amplitude: f64,
    /// Frequency in Hz.
    pub frequency: f64,
    /// Phase in rad.
    pub phase: f64,
}

/// Sum of cosines.
#[derive(Clone, Debug, PartialEq)]
pub struct Multisine {
    pub tones: Vec<Tone>,
}

impl Multisine {
    /// Our reading of the paper's eq. 1 (see the module docs).
    pub fn paper_eq1() -> Self {
        let tone = |amplitude, frequency| Tone { amplitude, frequency, phase: 0.0 };
        Multisine { tones: vec![tone(3.0, 0.05), tone(0.8, 0.5), tone(0.5, 0.2)] }
    }

    /// Harmonics `k·f0` (k = 1..=n) with equal amplitudes and Schroeder phases
    /// `φ_k = −π k(k−1)/n`, scaled to `rms` V. For harmonically related tones these phases keep the
    /// crest factor low (peak ≈ 1.5–2 × rms instead of √(2n) for equal phases), so a large rms fits
    /// under the valve's ±u_max. Period `1/f0`.
    pub fn schroeder(f0: f64, n: usize, rms: f64) -> Result<Self, IdentError> {
        if n == 0 || !(f0 > 0.0 && f0.is_finite() && rms >= 0.0 && rms.is_finite()) {
            return Err(IdentError::Config(format!(
                "multisine needs n ≥ 1 harmonics of f0 > 0 and rms ≥ 0 (got n = {n}, f0 = {f0} Hz, rms = {rms})"
            )));
        }
        let amplitude = rms * (2.0 / n as f64).sqrt(); // each tone has rms A/√2
        let tones = (1..=n)
            .map(|k| {
                let kk = k as f64;
                Tone { amplitude, frequency: kk * f0, phase: -std::f64::consts::PI * kk * (kk - 1.0) / n as f64 }
            })
            .collect();
        Ok(Multisine { tones })
    }

    /// Value at time `t` s.
    pub fn value(&self, t: f64) -> f64 {
        let w = 2.0 * std::f64::consts::PI;
        self.tones.iter().map(|c| c.amplitude * (w * c.frequency * t + c.phase).cos()).sum()
    }
}

/// PRBS-like random steps: a level drawn uniformly in `[−amplitude, amplitude]`, held for a time
/// drawn uniformly in `[min_hold, max_hold]` s, repeated; seeded.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RandomSteps {
    /// Largest level in V.
    pub amplitude: f64,
    /// Shortest and longest hold in s.
    pub min_hold: f64,
    pub max_hold: f64,
    pub seed: u64,
}

impl RandomSteps {
    /// `n` samples at period `ts`.
    pub fn samples(&self, n: usize, ts: f64) -> Result<Vec<f64>, IdentError> {
        if !(self.amplitude >= 0.0 && self.min_hold > 0.0 && self.max_hold >= self.min_hold && ts > 0.0) {
            return Err(IdentError::Config(format!(
                "random steps need amplitude ≥ 0 and 0 < min_hold ≤ max_hold (got {self:?}, ts = {ts})"
            )));
        }
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        let mut out = Vec::with_capacity(n);
        while out.len() < n {
            let level = if self.amplitude > 0.0 { rng.gen_range(-self.amplitude..=self.amplitude) } else { 0.0 };
            let hold = rng.gen_range(self.min_hold..=self.max_hold);
            let len = ((hold / ts).round() as usize).max(1);
            out.extend(std::iter::repeat_n(level, len.min(n - out.len())));
        }
        Ok(out)
    }
}

/// An excitation signal `e(t)` in V.
#[derive(Clone, Debug, PartialEq)]
pub enum Excitation {
    Multisine(Multisine),
    /// Sum of a multisine and random steps.
    MultisineSteps {
        multisine: Multisine,
        steps: RandomSteps,
    },
}

impl Excitation {
    /// The paper's eq. 1 (our reading).
    pub fn paper() -> Self {
        Excitation::Multisine(Multisine::paper_eq1())
    }

    /// The richer default: 25 Schroeder-phased harmonics of 0.2 Hz (0.2–5 Hz, 1 V rms) plus random
    /// steps up to ±3 V held 0.15–0.6 s. Sized for a ±5 V valve with a dead band of up to ~2 V: the sum
    /// reaches well past the band on both sides at many different levels.
    pub fn rich(seed: u64) -> Self {
        Excitation::MultisineSteps {
            multisine: Multisine::schroeder(0.2, 25, 1.0).expect("valid constants"),
            steps: RandomSteps { amplitude: 3.0, min_hold: 0.15, max_hold: 0.6, seed },
        }
    }

    /// `n` samples at period `ts` (t = k·ts).
    pub fn samples(&self, n: usize, ts: f64) -> Result<Vec<f64>, IdentError> {
        if !(ts > 0.0 && ts.is_finite()) {
            return Err(IdentError::Config(format!("sample period must be positive (got {ts})")));
        }
        match self {
            Excitation::Multisine(m) => Ok((0..n).map(|k| m.value(k as f64 * ts)).collect()),
            Excitation::MultisineSteps { multisine, steps } => {
                let s = steps.samples(n, ts)?;
                Ok(s.iter().enumerate().map(|(k, v)| v + multisine.value(k as f64 * ts)).collect())
            }
        }
    }
}

/// Low-gain proportional position feedback added to the excitation (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PositionHold {
    /// Proportional gain in V/m.
    pub kp: f64,
    /// Position held on average, m (mid-stroke).
    pub y_ref: f64,
    /// Valve command limit in V (symmetric).
    pub u_max: f64,
}

impl Default for PositionHold {
    /// 10 V/m around mid-stroke of the 0.5 m cylinder, ±5 V valve. At a velocity gain of the order
    /// of 0.1–0.3 m/s per V the loop's bandwidth is 1–3 rad/s: about the lowest tone of
    /// [`Excitation::rich`] (0.2 Hz ≈ 1.3 rad/s), so most of the excitation (tones up to 5 Hz, the
    /// steps' edges) passes to the valve unopposed, while the slow drift is held back.
    fn default() -> Self {
        PositionHold { kp: 10.0, y_ref: 0.25, u_max: 5.0 }
    }
}

impl PositionHold {
    /// The valve command for excitation value `e` and measured position `y`.
    #[inline]
    pub fn command(&self, e: f64, y: f64) -> f64 {
        (e + self.kp * (self.y_ref - y)).clamp(-self.u_max, self.u_max)
    }
}

/// Play `excitation` (one value per sample) into `plant` under `hold` and record it. Timing as in
/// [`Plant`]: at sample k read `y_k`, compute `u_k`, step. The `r` column holds `y_ref`.
pub fn record_closed_loop<P: Plant + ?Sized>(plant: &mut P, excitation: &[f64], hold: &PositionHold) -> Recording {
    let n = excitation.len();
    let (mut u, mut y) = (Vec::with_capacity(n), Vec::with_capacity(n));
    for &e in excitation {
        let yk = plant.output();
        let uk = hold.command(e, yk);
        plant.step(uk);
        y.push(yk);
        u.push(uk);
    }
    Recording::from_samples(plant.ts(), Some(vec![hold.y_ref; n]), u, y)
}
