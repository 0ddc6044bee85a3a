//! Recursive least squares with exponential forgetting, and batch least squares as its reference.
//!
//! RLS minimises `Σ_t λ^(N−t) (y(t) − φ(t)ᵀθ)² + λ^N (θ − θ₀)ᵀ P₀⁻¹ (θ − θ₀)`. With `λ = 1` and
//! `P₀ = δI` its estimate after N samples is exactly `(ΦᵀΦ + I/δ)⁻¹ (Φᵀy + θ₀/δ)`, so it tends to the
//! batch least-squares solution as δ grows; that identity is what the tests check.

use nalgebra::{DMatrix, DVector};

use super::IdentError;

/// Recursive least-squares estimator on an `n`-dimensional regressor.
#[derive(Clone, Debug)]
pub struct Rls {
    theta: DVector<f64>,
    p: DMatrix<f64>,
    lambda: f64,
    /// Scratch `P φ`, kept to avoid allocating per update.
    pphi: DVector<f64>,
    samples: usize,
}

impl Rls {
    /// Default initial covariance scale δ in `P₀ = δ I`: large, i.e. an uninformative prior.
    pub const DEFAULT_DELTA: f64 = 1e6;

    /// `n` parameters, `P₀ = δ I`, forgetting factor `λ ∈ (0, 1]`, `θ₀ = 0`.
    pub fn new(n: usize, delta: f64, lambda: f64) -> Result<Self, IdentError> {
        if n == 0 {
            return Err(IdentError::Config("RLS needs at least one parameter".into()));
        }
        if !(delta.is_finite() && delta > 0.0) {
            return Err(IdentError::Config(format!("RLS initial covariance δ must be positive (got {delta})")));
        }
        if !(lambda > 0.0 && lambda <= 1.0) {
            return Err(IdentError::Config(format!("RLS forgetting factor λ must be in (0, 1] (got {lambda})")));
        }
        Ok(Rls {
            theta: DVector::zeros(n),
            p: DMatrix::identity(n, n) * delta,
            lambda,
            pphi: DVector::zeros(n),
            samples: 0,
        })
    }

    /// Start from a prior estimate `θ₀` instead of zero.
    pub fn with_initial(mut self, theta0: &[f64]) -> Result<Self, IdentError> {
        if theta0.len() != self.theta.len() {
            return Err(IdentError::Config(format!(
                "RLS initial θ has {} entries, the regressor has {}",
                theta0.len(),
                self.theta.len()
            )));
        }
        self.theta.copy_from_slice(theta0);
        Ok(self)
    }

    pub fn theta(&self) -> &DVector<f64> {
        &self.theta
    }

    /// The covariance matrix P (proportional to the parameter covariance when λ = 1).
    pub fn covariance(&self) -> &DMatrix<f64> {
        &self.p
    }

    pub fn lambda(&self) -> f64 {
        self.lambda
    }

    pub fn samples(&self) -> usize {
        self.samples
    }

    /// One update with regressor `φ` and observation `y`; returns the a-priori error `y − φᵀθ`.
    ///
    /// `k = Pφ / (λ + φᵀPφ)`, `θ ← θ + k e`, `P ← (P − k φᵀP)/λ`, then P is symmetrised so rounding
    /// cannot make it drift away from symmetric over long runs.
    #[allow(clippy::needless_range_loop)] // the index form mirrors the formulas
    pub fn update(&mut self, phi: &[f64], y: f64) -> f64 {
        let n = self.theta.len();
        assert_eq!(phi.len(), n, "RLS regressor length");
        let mut e = y;
        for i in 0..n {
            e -= phi[i] * self.theta[i];
        }
        for i in 0..n {
            let mut s = 0.0;
            for j in 0..n {
                s += self.p[(i, j)] * phi[j];
            }
            self.pphi[i] = s;
        }
        let denom = self.lambda + phi.iter().zip(self.pphi.iter()).map(|(a, b)| a * b).sum::<f64>();
        let inv_l = 1.0 / self.lambda;
        for i in 0..n {
            let ki = self.pphi[i] / denom;
            self.theta[i] += ki * e;
            for j in 0..n {
                // P φ φᵀ P is symmetric; P symmetric ⇒ (φᵀP)_j = (Pφ)_j.
                self.p[(i, j)] = (self.p[(i, j)] - ki * self.pphi[j]) * inv_l;
            }
        }
        for i in 0..n {
            for j in 0..i {
                let m = 0.5 * (self.p[(i, j)] + self.p[(j, i)]);
                self.p[(i, j)] = m;
                self.p[(j, i)] = m;
            }
        }
        self.samples += 1;
        e
    }
}

/// Batch least squares `argmin ‖Φθ − y‖` by Householder QR on column-scaled Φ (the scaling only
/// improves the conditioning; it does not change the solution). Errors when Φ is rank deficient.
pub fn lstsq(phi: &DMatrix<f64>, y: &DVector<f64>) -> Result<DVector<f64>, IdentError> {
    let (m, n) = phi.shape();
    if m != y.len() {
        return Err(IdentError::Config(format!("least squares: Φ has {m} rows but y has {}", y.len())));
    }
    if m < n || n == 0 {
        return Err(IdentError::Data(format!("least squares: {m} equations for {n} unknowns")));
    }
    let scale: Vec<f64> = (0..n)
        .map(|j| {
            let s = phi.column(j).norm();
            if s > 0.0 {
                s
            } else {
                1.0
            }
        })
        .collect();
    let mut a = phi.clone();
    for (j, s) in scale.iter().enumerate() {
        a.column_mut(j).scale_mut(1.0 / s);
    }
    let qr = a.qr();
    let r = qr.r();
    let rmax = (0..n).map(|i| r[(i, i)].abs()).fold(0.0, f64::max);
    if (0..n).any(|i| r[(i, i)].abs() <= rmax * 1e-12) || rmax == 0.0 {
        return Err(IdentError::Data(
            "least squares: regressor matrix is rank deficient (not enough excitation)".into(),
        ));
    }
    let qty = qr.q().transpose() * y;
    let z = r
        .solve_upper_triangular(&qty)
        .ok_or_else(|| IdentError::Numerical("least squares: triangular solve failed".into()))?;
    Ok(DVector::from_iterator(n, z.iter().zip(&scale).map(|(v, s)| v / s)))
}
