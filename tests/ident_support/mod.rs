//! Synthetic identification data shared by the ident tests and benches/ident.rs: a known
//! Hammerstein model played under the closed-loop excitation, with equation-error (ARX) noise or
//! measurement noise. The truth is the parameters below, not anything the identification computes.
#![allow(dead_code)]

use epa::ident::{record_closed_loop, Excitation, IdentConfig, PositionHold};
use epa::model::{Arx, DeadZone, Hammerstein, HammersteinSim, Plant};
use epa::recording::Recording;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

pub const TS: f64 = 0.01;
pub const Y0: f64 = 0.25;

/// A rig-like truth: poles 0.9966 (near-integrator) and 0.8534, velocity gain ≈ 0.11 m/s per V,
/// asymmetric dead-zone b_l = −1.1 V, b_r = 0.8 V, m_l = 0.85, m_r = 1.15 (normalised, α = 0.15).
pub fn truth() -> Hammerstein {
    Hammerstein::new(
        DeadZone::new(-1.1, 0.8, 0.85, 1.15).unwrap(),
        Arx::new(vec![-1.85, 0.8505], vec![1.0e-4, 0.6e-4], 1).unwrap(),
    )
    .unwrap()
}

/// Identification settings with the truth's orders (na = 2, nb = 2, nk = 1) and a free A (the
/// truth's A(1) = 5e-4 is not an integrator), defaults otherwise.
pub fn truth_orders() -> IdentConfig {
    IdentConfig { na: 2, nb: 2, nk: 1, integrator: false, ..IdentConfig::default() }
}

/// ARX difference equation with white equation error: A(q)(y − y0) = B(q) u_d(t − nk) + e(t).
/// Written out here, independently of `Arx::next_output`.
pub struct EquationNoisePlant {
    m: Hammerstein,
    y0: f64,
    /// Deviations, `dev[t]`, and dead-zone outputs `ud[t]`, whole history.
    dev: Vec<f64>,
    ud: Vec<f64>,
    noise: Normal<f64>,
    rng: ChaCha8Rng,
}

impl EquationNoisePlant {
    pub fn new(m: Hammerstein, y0: f64, sigma: f64, seed: u64) -> Self {
        EquationNoisePlant {
            m,
            y0,
            dev: vec![0.0],
            ud: Vec::new(),
            noise: Normal::new(0.0, sigma).unwrap(),
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }
}

impl Plant for EquationNoisePlant {
    fn output(&self) -> f64 {
        self.dev.last().unwrap() + self.y0
    }
    fn step(&mut self, u: f64) {
        self.ud.push(self.m.deadzone.apply(u));
        let t = self.dev.len() as isize; // index of the sample being produced
        let mut v = self.noise.sample(&mut self.rng);
        for (i, ai) in self.m.arx.a.iter().enumerate() {
            let j = t - 1 - i as isize;
            if j >= 0 {
                v -= ai * self.dev[j as usize];
            }
        }
        for (i, bi) in self.m.arx.b.iter().enumerate() {
            let j = t - self.m.arx.nk as isize - i as isize;
            if j >= 0 {
                v += bi * self.ud[j as usize];
            }
        }
        self.dev.push(v);
    }
    fn ts(&self) -> f64 {
        TS
    }
}

/// The model's own simulator with white measurement noise on y (drawn once per sample).
pub struct MeasurementNoisePlant {
    sim: HammersteinSim,
    noise: Normal<f64>,
    rng: ChaCha8Rng,
    current: f64,
}

impl MeasurementNoisePlant {
    pub fn new(m: Hammerstein, y0: f64, sigma: f64, seed: u64) -> Self {
        let sim = HammersteinSim::new(m, TS, y0);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let noise = Normal::new(0.0, sigma).unwrap();
        let current = sim.output() + noise.sample(&mut rng);
        MeasurementNoisePlant { sim, noise, rng, current }
    }
}

impl Plant for MeasurementNoisePlant {
    fn output(&self) -> f64 {
        self.current
    }
    fn step(&mut self, u: f64) {
        self.sim.step(u);
        self.current = self.sim.output() + self.noise.sample(&mut self.rng);
    }
    fn ts(&self) -> f64 {
        TS
    }
}

/// `seconds` of the rich excitation (seed `seed`) under the default position hold.
pub fn excitation(seconds: f64, seed: u64) -> Vec<f64> {
    let n = (seconds / TS).round() as usize;
    Excitation::rich(seed).samples(n, TS).unwrap()
}

/// Closed-loop recording of the truth with equation-error noise σ (m).
pub fn equation_noise_recording(seconds: f64, sigma: f64, seed: u64) -> Recording {
    let mut plant = EquationNoisePlant::new(truth(), Y0, sigma, seed ^ 0x5eed);
    record_closed_loop(&mut plant, &excitation(seconds, seed), &PositionHold::default())
}

/// Closed-loop recording of the truth with measurement noise σ (m).
pub fn measurement_noise_recording(seconds: f64, sigma: f64, seed: u64) -> Recording {
    let mut plant = MeasurementNoisePlant::new(truth(), Y0, sigma, seed ^ 0x5eed);
    record_closed_loop(&mut plant, &excitation(seconds, seed), &PositionHold::default())
}

/// The equation-noise plant with end stops at `lower`/`upper`: a position beyond a stop is held at
/// the stop (the piston stops dead), as the rig's cylinder does.
pub struct EndStopPlant {
    inner: EquationNoisePlant,
    lower: f64,
    upper: f64,
}

impl EndStopPlant {
    pub fn new(m: Hammerstein, y0: f64, sigma: f64, seed: u64, lower: f64, upper: f64) -> Self {
        EndStopPlant { inner: EquationNoisePlant::new(m, y0, sigma, seed), lower, upper }
    }
}

impl Plant for EndStopPlant {
    fn output(&self) -> f64 {
        self.inner.output()
    }
    fn step(&mut self, u: f64) {
        self.inner.step(u);
        let y = self.inner.output();
        if y > self.upper || y < self.lower {
            let s = y.clamp(self.lower, self.upper);
            *self.inner.dev.last_mut().unwrap() = s - self.inner.y0;
            // Dead stop: the sample before is at the stop too, so the velocity is zero.
            let n = self.inner.dev.len();
            self.inner.dev[n - 2] = s - self.inner.y0;
        }
    }
    fn ts(&self) -> f64 {
        TS
    }
}

/// Closed-loop recording that keeps hitting the upper stop (position held near 0.47 m).
pub fn end_stop_recording(seconds: f64, sigma: f64, seed: u64) -> Recording {
    let mut plant = EndStopPlant::new(truth(), Y0, sigma, seed ^ 0x5eed, 0.0, 0.5);
    let hold = PositionHold { y_ref: 0.46, ..PositionHold::default() };
    record_closed_loop(&mut plant, &excitation(seconds, seed), &hold)
}
