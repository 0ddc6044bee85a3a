//! The reference profile r(t) the DAQ host follows: breakpoints held constant until the next one
//! (zero-order hold, the way step experiments are specified), from a file or the command line.
//!
//! File: one breakpoint per line, `time_s position_m` separated by blanks or a comma; `#` starts a
//! comment; blank lines are skipped. Command line: `"0.25@0,0.35@1,0.30@3"` = position@time, comma
//! separated. Times must be finite, ≥ 0 and strictly increasing; before the first breakpoint the
//! first position holds.

use std::path::Path;

use super::DaqError;

#[derive(Clone, Debug, PartialEq)]
pub struct Profile {
    /// (time in s, position in m), strictly increasing in time.
    points: Vec<(f64, f64)>,
}

impl Profile {
    pub fn new(points: Vec<(f64, f64)>) -> Result<Self, DaqError> {
        let labels: Vec<String> = (1..=points.len()).map(|i| format!("profile, breakpoint {i}")).collect();
        Self::check(&points, &labels, "profile")?;
        Ok(Profile { points })
    }

    /// `labels[i]` names where breakpoint i came from (file and line, or command-line item).
    fn check(points: &[(f64, f64)], labels: &[String], src: &str) -> Result<(), DaqError> {
        if points.is_empty() {
            return Err(DaqError::Input(format!("{src}: no breakpoint")));
        }
        for (i, &(t, y)) in points.iter().enumerate() {
            let at = &labels[i];
            if !t.is_finite() || t < 0.0 {
                return Err(DaqError::Input(format!("{at}: time {t} must be finite and >= 0")));
            }
            if !y.is_finite() {
                return Err(DaqError::Input(format!("{at}: position {y} is not finite")));
            }
            if i > 0 && t <= points[i - 1].0 {
                return Err(DaqError::Input(format!(
                    "{at}: time {t} s is not after the previous breakpoint ({} s)",
                    points[i - 1].0
                )));
            }
        }
        Ok(())
    }

    /// Parse the command-line form `position@time,…` (m@s).
    pub fn parse_steps(text: &str) -> Result<Self, DaqError> {
        let (mut points, mut labels) = (Vec::new(), Vec::new());
        for (i, item) in text.split(',').map(str::trim).enumerate() {
            let bad = |why: &str| {
                DaqError::Input(format!("--steps item {} `{item}`: {why} (expected position_m@time_s)", i + 1))
            };
            let (p, t) = item.split_once('@').ok_or_else(|| bad("no `@`"))?;
            let p: f64 = p.trim().parse().map_err(|_| bad("position is not a number"))?;
            let t: f64 = t.trim().parse().map_err(|_| bad("time is not a number"))?;
            points.push((t, p));
            labels.push(format!("--steps item {} `{item}`", i + 1));
        }
        Self::check(&points, &labels, "--steps")?;
        Ok(Profile { points })
    }

    /// Parse the file form (see module docs); `src` names the file in errors.
    pub fn parse_file_text(text: &str, src: &str) -> Result<Self, DaqError> {
        let (mut points, mut labels) = (Vec::new(), Vec::new());
        for (n, raw) in text.lines().enumerate() {
            let line = raw.split('#').next().unwrap_or("").trim();
            if line.is_empty() {
                continue;
            }
            let bad =
                |why: &str| DaqError::Input(format!("{src}, line {}: {why} (expected `time_s position_m`)", n + 1));
            let fields: Vec<&str> =
                line.split(|c: char| c == ',' || c.is_whitespace()).filter(|s| !s.is_empty()).collect();
            if fields.len() != 2 {
                return Err(bad(&format!("{} fields", fields.len())));
            }
            let t: f64 = fields[0].parse().map_err(|_| bad(&format!("time `{}` is not a number", fields[0])))?;
            let p: f64 = fields[1].parse().map_err(|_| bad(&format!("position `{}` is not a number", fields[1])))?;
            points.push((t, p));
            labels.push(format!("{src}, line {}", n + 1));
        }
        Self::check(&points, &labels, src)?;
        Ok(Profile { points })
    }

    pub fn read_file(path: &Path) -> Result<Self, DaqError> {
        let src = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| DaqError::Input(format!("{src}: cannot read: {e}")))?;
        Self::parse_file_text(&text, &src)
    }

    /// r(t): the position of the newest breakpoint at or before `t` (the first one before it).
    pub fn at(&self, t: f64) -> f64 {
        // Breakpoints are few; a small tolerance keeps k·Ts == breakpoint on the new value.
        let eps = 1e-9;
        let i = self.points.partition_point(|&(tb, _)| tb <= t + eps);
        self.points[i.saturating_sub(1)].1
    }

    pub fn points(&self) -> &[(f64, f64)] {
        &self.points
    }

    pub fn last_time(&self) -> f64 {
        self.points.last().map(|p| p.0).unwrap_or(0.0)
    }

    /// The samples r(k·ts) for k in 0..n.
    pub fn sample(&self, ts: f64, n: usize) -> Vec<f64> {
        (0..n).map(|k| self.at(k as f64 * ts)).collect()
    }
}
