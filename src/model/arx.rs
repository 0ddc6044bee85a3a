//! ARX linear part (MATLAB `arx` convention, DESIGN.md §2):
//! `A(q) y(t) = B(q) u_d(t − nk) + e(t)`, `A = 1 + a_1 q⁻¹ + … + a_na q⁻ⁿᵃ`,
//! `B = b_1 + b_2 q⁻¹ + … + b_nb q⁻⁽ⁿᵇ⁻¹⁾`.

use serde::{Deserialize, Serialize};

use super::ModelError;

/// Largest na and nb a model may have: far above what a valve–cylinder needs (3–5), low enough
/// that a design or a diagnosis stays quick.
pub const MAX_ORDER: usize = 16;
/// Largest input delay nk in samples (5 s at Ts = 10 ms, 0.5 s at 1 ms): a longer one is no
/// positioning loop's, and the design's degree grows with it.
pub const MAX_DELAY: usize = 500;

/// ARX coefficients. `a[i-1]` is `a_i`, `b[j-1]` is `b_j` (MATLAB indexing shifted to 0-based).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Arx {
    pub a: Vec<f64>,
    pub b: Vec<f64>,
    /// Input delay in samples (≥ 1: the plant has no direct feedthrough).
    pub nk: usize,
}

impl Arx {
    pub fn new(a: Vec<f64>, b: Vec<f64>, nk: usize) -> Result<Self, ModelError> {
        let m = Arx { a, b, nk };
        m.validate()?;
        Ok(m)
    }

    pub fn na(&self) -> usize {
        self.a.len()
    }

    pub fn nb(&self) -> usize {
        self.b.len()
    }

    pub fn validate(&self) -> Result<(), ModelError> {
        if self.nk < 1 {
            return Err(ModelError::Invalid("ARX delay nk must be at least 1 sample".into()));
        }
        if self.nk > MAX_DELAY {
            return Err(ModelError::Invalid(format!("ARX delay nk = {} exceeds {MAX_DELAY} samples", self.nk)));
        }
        if self.a.len() > MAX_ORDER || self.b.len() > MAX_ORDER {
            return Err(ModelError::Invalid(format!(
                "ARX orders na = {}, nb = {} exceed {MAX_ORDER}",
                self.a.len(),
                self.b.len()
            )));
        }
        if self.b.is_empty() {
            return Err(ModelError::Invalid("ARX numerator B has no coefficient (nb = 0)".into()));
        }
        if let Some((i, v)) = self.a.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(ModelError::Invalid(format!("ARX coefficient a[{}] is not finite ({v})", i + 1)));
        }
        if let Some((i, v)) = self.b.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(ModelError::Invalid(format!("ARX coefficient b[{}] is not finite ({v})", i + 1)));
        }
        if self.b.iter().all(|&v| v == 0.0) {
            return Err(ModelError::Invalid("ARX numerator B is identically zero".into()));
        }
        Ok(())
    }

    /// `A` as coefficients of powers of q⁻¹: `[1, a_1, …, a_na]`.
    pub fn a_poly(&self) -> Vec<f64> {
        std::iter::once(1.0).chain(self.a.iter().copied()).collect()
    }

    /// `B` including the delay, as coefficients of powers of q⁻¹: `[0; nk]` then `b_1 … b_nb`
    /// (the paper's `B(z)` of eqs. 7–10).
    pub fn b_poly_delayed(&self) -> Vec<f64> {
        std::iter::repeat_n(0.0, self.nk).chain(self.b.iter().copied()).collect()
    }

    /// How many past inputs the recursion needs: `nk + nb − 1`.
    pub fn input_memory(&self) -> usize {
        self.nk + self.nb() - 1
    }

    /// One step of the recursion. `y_past[i]` = y(t−1−i) (i < na), `u_past[i]` = u_d(t−1−i)
    /// (i < nk+nb−1); returns y(t).
    #[inline]
    pub fn next_output(&self, y_past: &[f64], u_past: &[f64]) -> f64 {
        let mut y = 0.0;
        for (ai, yi) in self.a.iter().zip(y_past) {
            y -= ai * yi;
        }
        for (bj, uj) in self.b.iter().zip(&u_past[self.nk - 1..]) {
            y += bj * uj;
        }
        y
    }
}
