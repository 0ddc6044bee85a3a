//! What to co-simulate, by name: variable paths (`Instance.variable`), connections, the
//! coupling scheme and the master's configuration. Parsed from the `epa cosim` arguments or
//! built in code; resolved to value references once, in [`Master::new`](super::Master::new).

use std::fmt;
use std::str::FromStr;

use super::signal::Signal;

/// `Instance.variable`; the instance name is everything before the first dot, so structured
/// variable names keep theirs (`EpaPlant.deadzone.b_l`, `EpaController.F[1]`).
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct VarPath {
    pub instance: String,
    pub variable: String,
}

impl VarPath {
    pub fn new(instance: impl Into<String>, variable: impl Into<String>) -> VarPath {
        VarPath { instance: instance.into(), variable: variable.into() }
    }
}

impl fmt::Display for VarPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}.{}", self.instance, self.variable)
    }
}

impl FromStr for VarPath {
    type Err = String;
    fn from_str(s: &str) -> Result<VarPath, String> {
        let s = s.trim();
        match s.split_once('.') {
            Some((i, v)) if !i.trim().is_empty() && !v.trim().is_empty() => Ok(VarPath::new(i.trim(), v.trim())),
            _ => Err(format!("'{s}': expected INSTANCE.VARIABLE (e.g. EpaPlant.y)")),
        }
    }
}

/// A coupling: the value of output `from` is fed to input `to` at every communication point.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Connection {
    pub from: VarPath,
    pub to: VarPath,
}

impl FromStr for Connection {
    type Err = String;
    /// `FROM -> TO` or `FROM=TO`, e.g. `EpaPlant.y -> EpaController.y`.
    fn from_str(s: &str) -> Result<Connection, String> {
        let (a, b) = s
            .split_once("->")
            .or_else(|| s.split_once('='))
            .ok_or_else(|| format!("'{s}': expected FROM=TO or 'FROM -> TO' (e.g. EpaPlant.y=EpaController.y)"))?;
        Ok(Connection { from: a.parse()?, to: b.parse()? })
    }
}

/// `NAME=VALUE` where NAME is a variable path (for `--input` and `--param`).
pub fn split_assignment(s: &str) -> Result<(VarPath, &str), String> {
    let (name, value) = s.split_once('=').ok_or_else(|| format!("'{s}': expected INSTANCE.VARIABLE=VALUE"))?;
    Ok((name.parse()?, value.trim()))
}

/// How the master orders the exchange at a communication point t_k.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Scheme {
    /// Outputs are read in an order that respects direct feedthrough (ModelStructure), and each
    /// FMU's inputs are set from values already computed at t_k before its outputs are read:
    /// the controller sees y(t_k) and the plant receives u(t_k) computed from it — exactly the
    /// native discrete loop. Algebraic loops (feedthrough cycles) are refused.
    #[default]
    GaussSeidel,
    /// All outputs are read first, then all inputs are set: a signal that passes through an FMU
    /// with direct feedthrough arrives one communication step late (the controller's u applied
    /// over [t_k, t_k+1) was computed from y(t_k-1), r(t_k-1)). Order-independent, never loops.
    Jacobi,
}

impl FromStr for Scheme {
    type Err = String;
    fn from_str(s: &str) -> Result<Scheme, String> {
        match s.trim().to_ascii_lowercase().replace(['_', ' '], "-").as_str() {
            "gauss-seidel" | "gs" | "gaussseidel" => Ok(Scheme::GaussSeidel),
            "jacobi" => Ok(Scheme::Jacobi),
            other => Err(format!("unknown scheme '{other}' (gauss-seidel, jacobi)")),
        }
    }
}

/// The master's configuration. Times in s; `None` falls back to the FMUs' DefaultExperiment.
#[derive(Debug, Clone, Default)]
pub struct MasterConfig {
    pub connections: Vec<Connection>,
    /// External inputs (e.g. the reference profile `EpaController.r`).
    pub inputs: Vec<(VarPath, Signal)>,
    /// Start values set by name before initialization (`EpaController.mode=1`), typed by the
    /// variable's declared type.
    pub parameters: Vec<(VarPath, String)>,
    /// Columns after `time`. `None`: external inputs and connection sources, by bare name when
    /// unique, with `r, u, y` first in that order (the recording layout of DESIGN.md §5).
    pub record: Option<Vec<VarPath>>,
    pub start: Option<f64>,
    pub stop: Option<f64>,
    pub step: Option<f64>,
    pub scheme: Scheme,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_paths_and_connections() {
        let p: VarPath = "EpaPlant.deadzone.b_l".parse().unwrap();
        assert_eq!(p, VarPath::new("EpaPlant", "deadzone.b_l"));
        let c: Connection = "EpaPlant.y -> EpaController.y".parse().unwrap();
        assert_eq!(c.from, VarPath::new("EpaPlant", "y"));
        assert_eq!(c.to, VarPath::new("EpaController", "y"));
        let c: Connection = "A.u=B.u".parse().unwrap();
        assert_eq!((c.from.instance.as_str(), c.to.instance.as_str()), ("A", "B"));
        assert!("A.u".parse::<Connection>().is_err());
        assert!("Au=B.u".parse::<Connection>().is_err());
        assert!(".u=B.u".parse::<Connection>().is_err());
        let (p, v) = split_assignment("EpaController.mode=1").unwrap();
        assert_eq!((p.variable.as_str(), v), ("mode", "1"));
        assert_eq!("Jacobi".parse::<Scheme>().unwrap(), Scheme::Jacobi);
        assert_eq!("gauss_seidel".parse::<Scheme>().unwrap(), Scheme::GaussSeidel);
    }
}
