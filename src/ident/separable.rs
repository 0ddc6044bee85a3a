//! Separable least squares: for a dead-zone candidate, the ARX by least squares on `u_d = DZ(u)`,
//! fast enough to run for every particle of every PSO iteration.
//!
//! **Regression form ("delta form").** The ARX `A(q)(y − y0) = B(q) u_d(t − nk) + e` is rewritten
//! with the velocity-like increment `v(t) = y(t) − y(t−1)` as target:
//! `v(t) = c₀ (y(t−1) − y0) + Σ_{k=1}^{na−1} c_k v(t−k) + Σ_j b_{j+1} u_d(t−nk−j) + e(t)`,
//! with `c₀ = −A(1)` and `c_k = Σ_{i>k} a_i`. It is the same least-squares problem (a nonsingular
//! linear reparametrisation, identical residuals), but for a near-integrator sampled fast its
//! columns are far less collinear than `y(t−1), y(t−2), …`, and the residual sum of squares is a
//! small difference of much smaller numbers, so it can be taken from the normal equations.
//!
//! **The integrator.** Position is the integral of the piston's velocity. An
//! [`integrating`](DzRegression::integrating) regression holds c₀ = −A(1) at 0: A has its root
//! exactly at z = 1, and the operating point y0 drops out ([`crate::ident::IdentConfig`] asks for
//! it by default). A free c₀ (this regression's default, MATLAB's and the paper's ARX) fits a weak
//! spring about y0 that the cylinder does not have: the rig's identification gives A(1) ≈ −2e-5,
//! a root at 1.0005. A controller designed from it has
//! H ≠ G(1), and on the rig its linear loop settles about 0.3 % of the absolute position off target.
//!
//! **Cheap candidates.** The output columns do not depend on the dead-zone: their Gram block is
//! computed once. A product `Σ_t u_d(u(t−l)) z(t)` with a fixed column z only depends on which side
//! of the band each `u(t−l)` falls, so after sorting the rows by `u(t−l)` it is read off prefix and
//! suffix sums of `z` and `u·z` with two binary searches: `Σ_{u<b_l} m_l (u − b_l) z +
//! Σ_{u>b_r} m_r (u − b_r) z`. The squared input columns likewise. Only the products of two
//! different input lags (nb ≥ 2) need a pass over the data: `u_d` is computed branch-free
//! (`m_r max(u − b_r, 0) + m_l min(u − b_l, 0)`, which vectorises) and each pair of lags is one dot
//! product per contiguous run of rows. The normal equations are then solved by Cholesky after
//! symmetric diagonal (Jacobi) scaling. About 4 µs per candidate for 4200 rows, na = nb = 2.

use crate::model::{Arx, DeadZone};

use super::IdentError;

/// Per input lag: rows sorted by the lagged input, with prefix and suffix sums.
#[derive(Clone, Debug)]
struct LagSums {
    keys: Vec<f64>,
    /// `(n+1) × ncol`: entry k holds the sums over the first k sorted rows.
    pre: Vec<f64>,
    /// `(n+1) × ncol`: entry k holds the sums over sorted rows k..n.
    suf: Vec<f64>,
}

/// Precomputed, candidate-independent part of the separable least-squares problem.
#[derive(Clone, Debug)]
pub struct DzRegression {
    na: usize,
    nb: usize,
    nk: usize,
    y0: f64,
    rows: Vec<usize>,
    /// `rows` as contiguous runs `[start, end)`.
    runs: Vec<(usize, usize)>,
    u: Vec<f64>,
    y: Vec<f64>,
    /// Gram of the output columns z_1..z_na (na × na, row-major).
    gyy: Vec<f64>,
    /// Σ z_i z_0 for i = 1..na.
    hy: Vec<f64>,
    /// Σ z_0².
    z0z0: f64,
    lags: Vec<LagSums>,
    /// c₀ = −A(1) held at 0 (see the module docs).
    integrating: bool,
}

/// A least-squares solution in delta form: `theta = [c₀, c₁…c_{na−1}, b₁…b_nb]`.
#[derive(Clone, Debug, PartialEq)]
pub struct LsSolution {
    pub theta: Vec<f64>,
    /// Residual sum of squares over the rows.
    pub rss: f64,
}

// Column layout of the sums: count, Σu, Σu², then per output column z_i (i = 0..=na): Σz_i, Σu·z_i.
const C_N: usize = 0;
const C_U: usize = 1;
const C_UU: usize = 2;
fn c_z(i: usize) -> usize {
    3 + 2 * i
}
fn c_uz(i: usize) -> usize {
    4 + 2 * i
}

impl DzRegression {
    /// The first row a regression can use: every lagged value must exist.
    pub fn first_row(na: usize, nb: usize, nk: usize) -> usize {
        na.max(nk + nb - 1)
    }

    /// Set up the regression of `y` on `u` over the target samples `rows` (each ≥ [`Self::first_row`]),
    /// deviations taken from `y0`.
    pub fn new(
        u: &[f64],
        y: &[f64],
        y0: f64,
        rows: Vec<usize>,
        na: usize,
        nb: usize,
        nk: usize,
    ) -> Result<Self, IdentError> {
        if na < 1 || nb < 1 || nk < 1 {
            return Err(IdentError::Config(format!(
                "ARX orders must satisfy na ≥ 1, nb ≥ 1, nk ≥ 1 (got {na}, {nb}, {nk})"
            )));
        }
        if na > 16 || nb > 16 {
            return Err(IdentError::Config(format!(
                "ARX orders above 16 are not supported (got na = {na}, nb = {nb})"
            )));
        }
        let first = Self::first_row(na, nb, nk);
        if u.len() != y.len() || rows.iter().any(|&t| t < first || t >= y.len()) {
            return Err(IdentError::Config("regression rows outside the signals".into()));
        }
        if rows.is_empty() || rows.windows(2).any(|w| w[1] <= w[0]) {
            return Err(IdentError::Config("regression rows must be non-empty and increasing".into()));
        }
        let mut runs: Vec<(usize, usize)> = Vec::new();
        for &t in &rows {
            match runs.last_mut() {
                Some(r) if r.1 == t => r.1 = t + 1,
                _ => runs.push((t, t + 1)),
            }
        }
        let mut reg = DzRegression {
            na,
            nb,
            nk,
            y0,
            rows,
            runs,
            u: u.to_vec(),
            y: y.to_vec(),
            gyy: vec![0.0; na * na],
            hy: vec![0.0; na],
            z0z0: 0.0,
            lags: Vec::new(),
            integrating: false,
        };
        let mut z = vec![0.0; na + 1];
        for &t in &reg.rows {
            reg.output_columns(t, &mut z);
            reg.z0z0 += z[0] * z[0];
            for i in 0..na {
                reg.hy[i] += z[1 + i] * z[0];
                for k in 0..na {
                    reg.gyy[i * na + k] += z[1 + i] * z[1 + k];
                }
            }
        }
        reg.lags = (0..nb).map(|j| reg.lag_sums(j)).collect();
        Ok(reg)
    }

    /// Hold c₀ = −A(1) at 0: the ARX is an integrator (its θ₀ is 0, its regressor column 0 is 0).
    pub fn integrating(mut self, on: bool) -> Self {
        self.integrating = on;
        self
    }

    pub fn is_integrating(&self) -> bool {
        self.integrating
    }

    pub fn rows(&self) -> &[usize] {
        &self.rows
    }

    /// Number of parameters `na + nb`.
    pub fn n_params(&self) -> usize {
        self.na + self.nb
    }

    /// `z[0]` = target v(t), `z[1]` = y(t−1) − y0, `z[1+k]` = v(t−k).
    fn output_columns(&self, t: usize, z: &mut [f64]) {
        let y = &self.y;
        z[0] = y[t] - y[t - 1];
        z[1] = y[t - 1] - self.y0;
        for k in 1..self.na {
            z[1 + k] = y[t - k] - y[t - k - 1];
        }
    }

    fn ncol(&self) -> usize {
        3 + 2 * (self.na + 1)
    }

    fn lag_sums(&self, j: usize) -> LagSums {
        let lag = self.nk + j;
        let n = self.rows.len();
        let nc = self.ncol();
        let mut order: Vec<usize> = self.rows.clone();
        order.sort_by(|&a, &b| self.u[a - lag].total_cmp(&self.u[b - lag]));
        let keys: Vec<f64> = order.iter().map(|&t| self.u[t - lag]).collect();
        // Row values once, then prefix and suffix sums (each a plain forward sum: no cancellation).
        let mut vals = vec![0.0; n * nc];
        let mut z = vec![0.0; self.na + 1];
        for (r, &t) in order.iter().enumerate() {
            let uu = self.u[t - lag];
            self.output_columns(t, &mut z);
            let row = &mut vals[r * nc..(r + 1) * nc];
            row[C_N] = 1.0;
            row[C_U] = uu;
            row[C_UU] = uu * uu;
            for (i, zi) in z.iter().enumerate() {
                row[c_z(i)] = *zi;
                row[c_uz(i)] = uu * zi;
            }
        }
        let mut pre = vec![0.0; (n + 1) * nc];
        for r in 0..n {
            for c in 0..nc {
                pre[(r + 1) * nc + c] = pre[r * nc + c] + vals[r * nc + c];
            }
        }
        let mut suf = vec![0.0; (n + 1) * nc];
        for r in (0..n).rev() {
            for c in 0..nc {
                suf[r * nc + c] = suf[(r + 1) * nc + c] + vals[r * nc + c];
            }
        }
        LagSums { keys, pre, suf }
    }

    /// Normal equations `G θ = h` for a candidate, and `Σ z₀²`. `G` is p × p row-major (for an
    /// integrating regression, row and column 0 are those of θ₀ = 0).
    pub fn normal_equations(&self, dz: &DeadZone) -> (Vec<f64>, Vec<f64>, f64) {
        let (na, nb) = (self.na, self.nb);
        let p = na + nb;
        let nc = self.ncol();
        let mut g = vec![0.0; p * p];
        let mut h = vec![0.0; p];
        for i in 0..na {
            h[i] = self.hy[i];
            g[i * p..i * p + na].copy_from_slice(&self.gyy[i * na..(i + 1) * na]);
        }
        let (bl, br, ml, mr) = (dz.b_l, dz.b_r, dz.m_l, dz.m_r);
        for (j, ls) in self.lags.iter().enumerate() {
            let il = ls.keys.partition_point(|&k| k < bl);
            let ir = ls.keys.partition_point(|&k| k <= br);
            let l = &ls.pre[il * nc..(il + 1) * nc];
            let r = &ls.suf[ir * nc..(ir + 1) * nc];
            let cross = |i: usize| ml * (l[c_uz(i)] - bl * l[c_z(i)]) + mr * (r[c_uz(i)] - br * r[c_z(i)]);
            let col = na + j;
            h[col] = cross(0);
            for i in 0..na {
                let v = cross(1 + i);
                g[i * p + col] = v;
                g[col * p + i] = v;
            }
            g[col * p + col] = ml * ml * (l[C_UU] - 2.0 * bl * l[C_U] + bl * bl * l[C_N])
                + mr * mr * (r[C_UU] - 2.0 * br * r[C_U] + br * br * r[C_N]);
        }
        if nb >= 2 {
            // u_d over the span the rows need, branch-free (vectorises), then one dot product per
            // pair of input lags and contiguous run of rows.
            let lo = self.rows[0] - self.nk - (nb - 1);
            let hi = self.rows[self.rows.len() - 1] - self.nk + 1;
            let ud: Vec<f64> =
                self.u[lo..hi].iter().map(|&v| mr * (v - br).max(0.0) + ml * (v - bl).min(0.0)).collect();
            for j in 0..nb {
                for k in j + 1..nb {
                    let mut acc = 0.0;
                    for &(s, e) in &self.runs {
                        let a = &ud[s - self.nk - j - lo..e - self.nk - j - lo];
                        let b = &ud[s - self.nk - k - lo..e - self.nk - k - lo];
                        acc += dot(a, b);
                    }
                    g[(na + j) * p + na + k] = acc;
                    g[(na + k) * p + na + j] = acc;
                }
            }
        }
        if self.integrating {
            // θ₀ decoupled and pinned to 0: the other unknowns solve the reduced problem.
            for i in 0..p {
                g[i] = 0.0;
                g[i * p] = 0.0;
            }
            g[0] = 1.0;
            h[0] = 0.0;
        }
        (g, h, self.z0z0)
    }

    /// Least squares for a candidate; `None` when the normal equations are singular (e.g. the band
    /// swallows every input, so `u_d ≡ 0`).
    pub fn solve(&self, dz: &DeadZone) -> Option<LsSolution> {
        let (g, h, z0z0) = self.normal_equations(dz);
        let theta = solve_spd_scaled(&g, &h)?;
        let fit: f64 = theta.iter().zip(&h).map(|(a, b)| a * b).sum();
        Some(LsSolution { theta, rss: (z0z0 - fit).max(0.0) })
    }

    /// The explicit regressor row for target sample `t`: fills `phi` (length na + nb) and returns
    /// the target v(t). Used by the final RLS pass and the QR reference.
    pub fn regressor(&self, t: usize, dz: &DeadZone, phi: &mut [f64]) -> f64 {
        let mut z = [0.0f64; 17];
        let z = &mut z[..self.na + 1];
        self.output_columns(t, z);
        phi[..self.na].copy_from_slice(&z[1..]);
        if self.integrating {
            phi[0] = 0.0;
        }
        for j in 0..self.nb {
            phi[self.na + j] = dz.apply(self.u[t - self.nk - j]);
        }
        z[0]
    }

    /// The ARX in MATLAB form from a delta-form parameter vector.
    pub fn to_arx(&self, theta: &[f64]) -> Result<Arx, IdentError> {
        let na = self.na;
        let c = &theta[..na];
        // c₀ = −(1 + Σa), c_k = Σ_{i>k} a_i  ⇒  a_na = c_{na−1}, a_k = c_{k−1} − c_k (k ≥ 2),
        // a_1 = −(1 + c₀) − c₁ (with c_na = 0).
        let ck = |k: usize| if k < na { c[k] } else { 0.0 };
        let mut a = vec![0.0; na];
        a[0] = -(1.0 + c[0]) - ck(1);
        for k in 2..=na {
            a[k - 1] = ck(k - 1) - ck(k);
        }
        let b = theta[na..].to_vec();
        Arx::new(a, b, self.nk).map_err(|e| IdentError::Data(format!("identified ARX is not usable: {e}")))
    }
}

/// Dot product with four partial sums (lets the compiler vectorise the reduction).
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0f64; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for i in 0..4 {
            acc[i] += x[i] * y[i];
        }
    }
    let tail: f64 = ra.iter().zip(rb).map(|(x, y)| x * y).sum();
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// Solve `G x = h` for symmetric positive definite G (p × p, row-major) by Cholesky after scaling to
/// unit diagonal. `None` if G is not numerically positive definite.
pub fn solve_spd_scaled(g: &[f64], h: &[f64]) -> Option<Vec<f64>> {
    let p = h.len();
    let mut s = vec![0.0; p];
    for i in 0..p {
        let d = g[i * p + i];
        if d.is_nan() || d <= 0.0 || d.is_infinite() {
            return None;
        }
        s[i] = 1.0 / d.sqrt();
    }
    // Cholesky of the scaled matrix, lower triangle in l.
    let mut l = vec![0.0; p * p];
    for i in 0..p {
        for j in 0..=i {
            let mut sum = g[i * p + j] * s[i] * s[j];
            for k in 0..j {
                sum -= l[i * p + k] * l[j * p + k];
            }
            if i == j {
                // Unit diagonal: a pivot this small means the columns are dependent to ~1e-12.
                if sum.is_nan() || sum <= 1e-12 {
                    return None;
                }
                l[i * p + i] = sum.sqrt();
            } else {
                l[i * p + j] = sum / l[j * p + j];
            }
        }
    }
    let mut x: Vec<f64> = (0..p).map(|i| h[i] * s[i]).collect();
    for i in 0..p {
        for k in 0..i {
            x[i] -= l[i * p + k] * x[k];
        }
        x[i] /= l[i * p + i];
    }
    for i in (0..p).rev() {
        for k in i + 1..p {
            x[i] -= l[k * p + i] * x[k];
        }
        x[i] /= l[i * p + i];
    }
    Some(x.iter().zip(&s).map(|(v, si)| v * si).collect())
}
