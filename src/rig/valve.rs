//! Proportional 5/3 valve: command conditioning, transport delay, spool lag, overlapped metering.
//!
//! Command path (all per internal step): clip to ±u_max (non-finite → 0 V, the spool centres as a
//! driver does on a lost signal) → optional driver saturation → optional transport delay →
//! first-order spool lag (exact discretisation) → metering. The spool position `s` is expressed in
//! command volts. Positive spool opens supply→A and B→exhaust beyond the overlap b_r, negative
//! opens supply→B and A→exhaust beyond b_l; the opening grows linearly to 1 at ±u_max.

/// A fixed-length FIFO: what enters now leaves `len` pushes later (len = 0: pass-through).
#[derive(Debug, Clone)]
pub(crate) struct DelayLine {
    buf: Vec<f64>,
    head: usize,
}

impl DelayLine {
    pub(crate) fn new(len: usize) -> Self {
        DelayLine { buf: vec![0.0; len], head: 0 }
    }

    #[inline]
    pub(crate) fn push(&mut self, u: f64) -> f64 {
        if self.buf.is_empty() {
            return u;
        }
        let out = std::mem::replace(&mut self.buf[self.head], u);
        self.head += 1;
        if self.head == self.buf.len() {
            self.head = 0;
        }
        out
    }

    pub(crate) fn clear(&mut self) {
        self.buf.iter_mut().for_each(|v| *v = 0.0);
        self.head = 0;
    }
}

/// Sonic conductances (m³/(s·Pa)) of the two path pairs at the current spool position.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Openings {
    /// supply → A and B → exhaust (opened by positive spool).
    pub(crate) c_pos: f64,
    /// supply → B and A → exhaust (opened by negative spool).
    pub(crate) c_neg: f64,
}

#[derive(Debug, Clone)]
pub(crate) struct Valve {
    u_max: f64,
    /// |command| limit after the driver (u_max, or the valve_saturation effect).
    u_sat: f64,
    b_l: f64,
    b_r: f64,
    /// 1 − exp(−h/τ).
    lag: f64,
    c_pos_max: f64,
    c_neg_max: f64,
    delay: DelayLine,
    /// Spool position (V-equivalent).
    pub(crate) spool: f64,
}

impl Valve {
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn new(
        u_max: f64,
        u_sat: f64,
        b_l: f64,
        b_r: f64,
        tau: f64,
        h: f64,
        c_max: f64,
        pos_gain: f64,
        delay_steps: usize,
    ) -> Self {
        Valve {
            u_max,
            u_sat: u_sat.min(u_max),
            b_l,
            b_r,
            lag: if tau > 0.0 { 1.0 - (-h / tau).exp() } else { 1.0 },
            c_pos_max: c_max * pos_gain,
            c_neg_max: c_max,
            delay: DelayLine::new(delay_steps),
            spool: 0.0,
        }
    }

    /// The command as the driver passes it on (clip, NaN-safe, saturation).
    #[inline]
    pub(crate) fn condition(&self, u: f64) -> f64 {
        if u.is_finite() {
            u.clamp(-self.u_max, self.u_max).clamp(-self.u_sat, self.u_sat)
        } else {
            0.0
        }
    }

    /// One internal step with the conditioned command `u`: returns the openings at the new spool.
    #[inline]
    pub(crate) fn advance(&mut self, u: f64) -> Openings {
        let u_in = self.delay.push(u);
        self.spool += (u_in - self.spool) * self.lag;
        self.openings()
    }

    #[inline]
    pub(crate) fn openings(&self) -> Openings {
        let s = self.spool;
        let pos = ((s - self.b_r) / (self.u_max - self.b_r)).clamp(0.0, 1.0);
        let neg = ((self.b_l - s) / (self.u_max + self.b_l)).clamp(0.0, 1.0);
        Openings { c_pos: self.c_pos_max * pos, c_neg: self.c_neg_max * neg }
    }

    /// Centre the spool and empty the delay line (valve at rest, zero command in flight).
    pub(crate) fn reset(&mut self) {
        self.spool = 0.0;
        self.delay.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn delay_line_delays_by_its_length() {
        let mut d = DelayLine::new(3);
        let out: Vec<f64> = (1..=6).map(|i| d.push(i as f64)).collect();
        assert_eq!(out, vec![0.0, 0.0, 0.0, 1.0, 2.0, 3.0]);
        let mut p = DelayLine::new(0);
        assert_eq!(p.push(7.0), 7.0);
    }

    #[test]
    fn metering_is_closed_inside_the_overlap_and_full_at_u_max() {
        let mut v = Valve::new(5.0, 5.0, -1.0, 0.8, 0.0, 1e-4, 1e-8, 1.0, 0);
        for s in [-1.0, -0.5, 0.0, 0.5, 0.8] {
            v.spool = s;
            assert_eq!(v.openings(), Openings { c_pos: 0.0, c_neg: 0.0 });
        }
        v.spool = 5.0;
        assert_eq!(v.openings().c_pos, 1e-8);
        v.spool = -5.0;
        assert_eq!(v.openings().c_neg, 1e-8);
        v.spool = 2.9; // half-way between b_r = 0.8 and 5
        assert!((v.openings().c_pos - 0.5e-8).abs() < 1e-20);
    }

    #[test]
    fn conditioning_clips_saturates_and_centres_on_nan() {
        let v = Valve::new(5.0, 3.0, -1.0, 0.8, 0.004, 1e-4, 1e-8, 1.0, 0);
        assert_eq!(v.condition(9.0), 3.0);
        assert_eq!(v.condition(-4.0), -3.0);
        assert_eq!(v.condition(f64::NAN), 0.0);
        assert_eq!(v.condition(1.5), 1.5);
    }
}
