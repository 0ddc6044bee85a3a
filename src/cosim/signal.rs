//! External input signals for the master (e.g. the reference `r`): piecewise-constant in time,
//! sampled at each communication point. Text syntax (what `--input NAME=SIGNAL` accepts):
//!
//! | text                     | meaning                                                   |
//! |--------------------------|-----------------------------------------------------------|
//! | `0.1` or `const:0.1`     | constant 0.1                                              |
//! | `step:0.1@0.5`           | 0 before t = 0.5 s, 0.1 from then on                      |
//! | `step:0.02,0.1@0.5`      | 0.02 before t = 0.5 s, 0.1 from then on                   |
//! | `steps:0.1@0.5,0.05@2`   | 0 until 0.5 s, 0.1 until 2 s, 0.05 after (holds)          |
//! | `csv:FILE:COLUMN`        | zero-order hold of a CSV column against its `time` column |
//!
//! A switch at time T takes effect at the first communication point t_k ≥ T (with a tolerance
//! of 1e-9·max(1, |T|), so 0.5 is reached at k = 50 with Ts = 0.01 despite rounding).

use std::path::Path;
use std::str::FromStr;

/// A piecewise-constant signal: `initial` until `times[0]`, then `values[i]` from `times[i]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Signal {
    initial: f64,
    times: Vec<f64>,
    values: Vec<f64>,
}

impl Signal {
    pub fn constant(v: f64) -> Signal {
        Signal { initial: v, times: Vec::new(), values: Vec::new() }
    }

    /// `before` until `at`, then `after`.
    pub fn step(before: f64, after: f64, at: f64) -> Signal {
        Signal { initial: before, times: vec![at], values: vec![after] }
    }

    /// Holds `initial`, then each `(time, value)` from its time on. Times must increase.
    pub fn steps(initial: f64, switches: &[(f64, f64)]) -> Result<Signal, String> {
        let mut s = Signal { initial, times: Vec::new(), values: Vec::new() };
        for &(t, v) in switches {
            if !t.is_finite() || !v.is_finite() {
                return Err(format!("switch ({t}, {v}) is not finite"));
            }
            if let Some(&last) = s.times.last() {
                if t <= last {
                    return Err(format!("switch times must increase ({t} after {last})"));
                }
            }
            s.times.push(t);
            s.values.push(v);
        }
        if !initial.is_finite() {
            return Err(format!("initial value {initial} is not finite"));
        }
        Ok(s)
    }

    /// Zero-order hold of `(time, value)` samples (the first value also holds before the first time).
    pub fn table(samples: &[(f64, f64)]) -> Result<Signal, String> {
        let first = samples.first().ok_or("no samples")?.1;
        Signal::steps(first, samples)
    }

    /// Reads `column` against the `time` column of a CSV file (header line required).
    pub fn from_csv(path: &Path, column: &str) -> Result<Signal, String> {
        let mut rd = csv::Reader::from_path(path).map_err(|e| format!("{}: {e}", path.display()))?;
        let headers = rd.headers().map_err(|e| format!("{}: {e}", path.display()))?.clone();
        let find = |name: &str| headers.iter().position(|h| h.trim() == name);
        let ti = find("time").ok_or_else(|| format!("{}: no 'time' column", path.display()))?;
        let ci = find(column).ok_or_else(|| {
            format!(
                "{}: no column '{column}' (columns: {})",
                path.display(),
                headers.iter().collect::<Vec<_>>().join(", ")
            )
        })?;
        let mut samples = Vec::new();
        for (i, rec) in rd.records().enumerate() {
            let line = i + 2;
            let rec = rec.map_err(|e| format!("{}: line {line}: {e}", path.display()))?;
            let num = |j: usize, name: &str| -> Result<f64, String> {
                let text = rec.get(j).unwrap_or("").trim();
                match text.parse::<f64>() {
                    Ok(v) if v.is_finite() => Ok(v),
                    _ => Err(format!(
                        "{}: line {line}, column '{name}': '{text}' is not a finite number",
                        path.display()
                    )),
                }
            };
            samples.push((num(ti, "time")?, num(ci, column)?));
        }
        Signal::table(&samples).map_err(|e| format!("{}: {e}", path.display()))
    }

    /// The value at time `t` (random access; the master uses a [`Cursor`]).
    pub fn value_at(&self, t: f64) -> f64 {
        let n = self.times.partition_point(|&ts| reached(t, ts));
        if n == 0 {
            self.initial
        } else {
            self.values[n - 1]
        }
    }

    /// Sequential evaluation for non-decreasing `t`: `next` is the caller's position (start at
    /// 0). O(1) amortised, no allocation: what the master calls once per communication point.
    #[inline]
    pub fn value_seq(&self, t: f64, next: &mut usize) -> f64 {
        while *next < self.times.len() && reached(t, self.times[*next]) {
            *next += 1;
        }
        if *next == 0 {
            self.initial
        } else {
            self.values[*next - 1]
        }
    }

    pub fn cursor(&self) -> Cursor<'_> {
        Cursor { signal: self, next: 0 }
    }
}

#[inline(always)]
fn reached(t: f64, switch: f64) -> bool {
    t >= switch - 1e-9 * switch.abs().max(1.0)
}

/// Sequential reader for non-decreasing times: O(1) per sample, no allocation.
#[derive(Debug, Clone)]
pub struct Cursor<'a> {
    signal: &'a Signal,
    next: usize,
}

impl Cursor<'_> {
    #[inline]
    pub fn value(&mut self, t: f64) -> f64 {
        self.signal.value_seq(t, &mut self.next)
    }
}

fn num(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(format!("'{}' is not a finite number", s.trim())),
    }
}

/// "V@T" → (T, V).
fn switch(s: &str) -> Result<(f64, f64), String> {
    let (v, t) = s.split_once('@').ok_or_else(|| format!("'{s}': expected VALUE@TIME"))?;
    Ok((num(t)?, num(v)?))
}

impl FromStr for Signal {
    type Err = String;

    fn from_str(text: &str) -> Result<Signal, String> {
        let text = text.trim();
        let Some((kind, rest)) = text.split_once(':') else {
            return num(text).map(Signal::constant).map_err(|e| {
                format!(
                    "{e}; expected a number, const:V, step:V@T, step:V0,V1@T, steps:V1@T1,V2@T2,… or csv:FILE:COLUMN"
                )
            });
        };
        match kind.trim() {
            "const" => num(rest).map(Signal::constant),
            "step" => {
                let (head, t) = rest.rsplit_once('@').ok_or("step: expected step:V@T or step:V0,V1@T")?;
                let t = num(t)?;
                match head.split_once(',') {
                    None => Ok(Signal::step(0.0, num(head)?, t)),
                    Some((v0, v1)) => Ok(Signal::step(num(v0)?, num(v1)?, t)),
                }
            }
            "steps" => {
                let switches = rest.split(',').map(switch).collect::<Result<Vec<_>, _>>()?;
                Signal::steps(0.0, &switches)
            }
            "csv" => {
                let (file, col) = rest.rsplit_once(':').ok_or("csv: expected csv:FILE:COLUMN")?;
                Signal::from_csv(Path::new(file), col)
            }
            other => Err(format!("unknown signal kind '{other}' (const, step, steps, csv)")),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_documented_forms() {
        assert_eq!("0.1".parse::<Signal>().unwrap(), Signal::constant(0.1));
        assert_eq!("const:-2".parse::<Signal>().unwrap(), Signal::constant(-2.0));
        assert_eq!("step:0.1@0.5".parse::<Signal>().unwrap(), Signal::step(0.0, 0.1, 0.5));
        assert_eq!("step:0.02,0.1@0.5".parse::<Signal>().unwrap(), Signal::step(0.02, 0.1, 0.5));
        let s: Signal = "steps:0.1@0.5,0.05@2".parse().unwrap();
        assert_eq!(s.value_at(0.0), 0.0);
        assert_eq!(s.value_at(0.5), 0.1);
        assert_eq!(s.value_at(1.99), 0.1);
        assert_eq!(s.value_at(7.0), 0.05);
        for bad in ["", "x", "step:0.1", "steps:1@2,1@1", "nope:1", "const:nan", "step:1@inf"] {
            assert!(bad.parse::<Signal>().is_err(), "{bad} should be rejected");
        }
    }

    #[test]
    fn switch_is_reached_despite_rounding() {
        let s = Signal::step(0.0, 1.0, 0.5);
        let ts = 0.01;
        let k = (0..100).find(|&k| s.value_at(k as f64 * ts) == 1.0).unwrap();
        assert_eq!(k, 50);
        let mut c = s.cursor();
        let seq: Vec<f64> = (0..100).map(|k| c.value(k as f64 * ts)).collect();
        assert_eq!(seq.iter().position(|&v| v == 1.0), Some(50));
    }
}
