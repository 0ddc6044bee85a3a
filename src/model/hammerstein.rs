//! Hammerstein model = dead-zone → ARX, with simulation and k-step-ahead prediction.
//!
//! Operating point: the ARX acts on the deviation `y − y0`, where `y0` is the position the
//! simulation starts from at rest (the plant FMU's `y0`). The plant is close to an integrator, so an
//! identified `A(1)` is small but not zero; taking the deviation keeps a model at rest where it
//! starts instead of relaxing towards y = 0.

use serde::{Deserialize, Serialize};

use super::{Arx, DeadZone, ModelError, Plant};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Hammerstein {
    pub deadzone: DeadZone,
    pub arx: Arx,
}

impl Hammerstein {
    pub fn new(deadzone: DeadZone, arx: Arx) -> Result<Self, ModelError> {
        let m = Hammerstein { deadzone, arx };
        m.validate()?;
        Ok(m)
    }

    pub fn validate(&self) -> Result<(), ModelError> {
        self.deadzone.validate()?;
        self.arx.validate()
    }

    /// Free-run simulation from rest at `y0`: `y[k]` is the output at sample k, before `u[k]` acts.
    pub fn simulate(&self, u: &[f64], y0: f64) -> Vec<f64> {
        let mut sim = HammersteinSim::new(self.clone(), 0.0, y0);
        u.iter()
            .map(|&uk| {
                let y = sim.output();
                sim.step(uk);
                y
            })
            .collect()
    }

    /// k-step-ahead prediction of `y` from `u` (k ≥ 1): ŷ(t) is simulated from the measured outputs up
    /// to t−k and the inputs up to t−1. Samples before the first full window are copied from `y`.
    /// The operating point is `y[0]` (see module docs).
    pub fn predict(&self, u: &[f64], y: &[f64], k: usize) -> Vec<f64> {
        assert_eq!(u.len(), y.len(), "predict: u and y must have the same length");
        let n = y.len();
        // A horizon of the whole record already copies every sample: longer ones change nothing.
        let k = k.clamp(1, n.max(1));
        let na = self.arx.na();
        let mem = self.arx.input_memory();
        let start = na.max(mem) + k - 1;
        let y0 = y.first().copied().unwrap_or(0.0);
        let ud: Vec<f64> = u.iter().map(|&v| self.deadzone.apply(v)).collect();
        let mut out = y.to_vec();
        let mut yw = vec![0.0; na + k];
        let mut uw = vec![0.0; mem];
        #[allow(clippy::needless_range_loop)] // t indexes y, u and out at different offsets
        for t in start..n {
            // Window yw holds deviations: first the na measured values up to t−k (newest first, at
            // indices k..k+na), then the k predicted values filled in.
            let origin = t + 1 - k; // first predicted sample
            for i in 0..na {
                yw[k + i] = y[origin - 1 - i] - y0;
            }
            for s in 0..k {
                let tt = origin + s; // sample being predicted
                for (i, slot) in uw.iter_mut().enumerate() {
                    *slot = ud[tt - 1 - i];
                }
                let pred = self.arx.next_output(&yw[k - s..k - s + na], &uw);
                yw[k - 1 - s] = pred;
            }
            out[t] = yw[0] + y0;
        }
        out
    }
}

/// Stepping simulator of a Hammerstein model, as a [`Plant`] (no noise: the model's output).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct HammersteinSim {
    model: Hammerstein,
    ts: f64,
    y0: f64,
    /// Past output deviations, newest first: `y_hist[0] = y(t_k) − y0`.
    y_hist: Vec<f64>,
    /// Past dead-zone outputs, newest first: `u_hist[0] = u_d(t_{k−1})`.
    u_hist: Vec<f64>,
}

impl HammersteinSim {
    /// Start at rest at position `y0` (m) with sample period `ts` (s).
    pub fn new(model: Hammerstein, ts: f64, y0: f64) -> Self {
        let na = model.arx.na().max(1);
        let mem = model.arx.input_memory();
        HammersteinSim { model, ts, y0, y_hist: vec![0.0; na], u_hist: vec![0.0; mem] }
    }

    pub fn model(&self) -> &Hammerstein {
        &self.model
    }

    /// Back to rest at `y0`.
    pub fn reset(&mut self) {
        self.y_hist.iter_mut().for_each(|v| *v = 0.0);
        self.u_hist.iter_mut().for_each(|v| *v = 0.0);
    }
}

impl Plant for HammersteinSim {
    fn output(&self) -> f64 {
        self.y_hist[0] + self.y0
    }

    fn step(&mut self, u: f64) {
        super::push_front(&mut self.u_hist, self.model.deadzone.apply(u));
        let y = self.model.arx.next_output(&self.y_hist, &self.u_hist);
        super::push_front(&mut self.y_hist, y);
    }

    fn ts(&self) -> f64 {
        self.ts
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn model() -> Hammerstein {
        Hammerstein::new(
            DeadZone::new(-1.0, 0.8, 0.9, 1.1).unwrap(),
            Arx::new(vec![-1.6, 0.6], vec![0.002, 0.001], 2).unwrap(),
        )
        .unwrap()
    }

    /// Direct evaluation of the difference equation, written independently of `next_output`.
    fn reference(m: &Hammerstein, u: &[f64], y0: f64) -> Vec<f64> {
        let (a, b, nk) = (&m.arx.a, &m.arx.b, m.arx.nk as isize);
        let ud: Vec<f64> = u.iter().map(|&v| m.deadzone.apply(v)).collect();
        let mut d = vec![0.0; u.len()];
        for t in 0..u.len() as isize {
            let mut v = 0.0;
            for (i, ai) in a.iter().enumerate() {
                let j = t - 1 - i as isize;
                if j >= 0 {
                    v -= ai * d[j as usize];
                }
            }
            for (i, bi) in b.iter().enumerate() {
                let j = t - nk - i as isize;
                if j >= 0 {
                    v += bi * ud[j as usize];
                }
            }
            d[t as usize] = v;
        }
        d.iter().map(|v| v + y0).collect()
    }

    fn input(n: usize) -> Vec<f64> {
        (0..n).map(|k| 3.0 * (0.05 * k as f64).sin() + 0.7 * (0.31 * k as f64).cos()).collect()
    }

    #[test]
    fn simulate_matches_difference_equation() {
        let m = model();
        let u = input(300);
        let y = m.simulate(&u, 0.2);
        let r = reference(&m, &u, 0.2);
        for (a, b) in y.iter().zip(&r) {
            assert_relative_eq!(a, b, epsilon = 1e-12);
        }
    }

    #[test]
    fn prediction_of_a_noise_free_recording_is_exact_for_every_horizon() {
        let m = model();
        let u = input(300);
        let y = reference(&m, &u, 0.1);
        for k in [1, 2, 5, 40] {
            let p = m.predict(&u, &y, k);
            for (a, b) in p.iter().zip(&y) {
                assert_relative_eq!(a, b, epsilon = 1e-11);
            }
        }
    }

    #[test]
    fn one_step_prediction_uses_measured_past() {
        // A biased recording: one-step prediction must follow the measurement, not drift away.
        let m = model();
        let u = input(200);
        let mut y = reference(&m, &u, 0.0);
        for v in y.iter_mut().skip(100) {
            *v += 0.01;
        }
        let p = m.predict(&u, &y, 1);
        // Away from the jump, the one-step prediction error of a shifted signal is A(1)·0.01-ish.
        let a1: f64 = 1.0 + m.arx.a.iter().sum::<f64>();
        assert_relative_eq!(p[150] - y[150], -a1 * 0.01, epsilon = 1e-9);
    }

    #[test]
    fn sim_rests_at_y0() {
        let mut s = HammersteinSim::new(model(), 0.01, 0.25);
        for _ in 0..100 {
            s.step(0.5); // inside the dead band
        }
        assert_relative_eq!(s.output(), 0.25);
    }
}
