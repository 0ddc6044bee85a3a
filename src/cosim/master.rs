//! Fixed-step co-simulation master over FMU instances.
//!
//! Setup resolves every name once into a plan: a list of batched `fmi2SetReal`/`fmi2GetReal`
//! operations over a flat value table, then one `fmi2DoStep` per instance. Each communication
//! point runs that plan: no allocation, no lookup, no string work.
//!
//! Timing at a communication point t_k (k = 0..N, t_k = t0 + k·h):
//! 1. external inputs are sampled at t_k;
//! 2. the plan exchanges values ([`Scheme::GaussSeidel`]: in feedthrough order, so for the
//!    controller + plant loop: get plant y → set controller y and r → get controller u → set
//!    plant u; [`Scheme::Jacobi`]: all gets, then all sets, one step of delay through
//!    feedthrough);
//! 3. a row (t_k and the recorded values) goes to the observer;
//! 4. unless k = N, every instance does `fmi2DoStep(t_k, h)`.
//!
//! N = ⌊(stop − t0)/h⌋ (with a 1e-9 tolerance), so the last row is at t0 + N·h ≤ stop.

use std::collections::HashMap;
use std::io::Write;

use super::description::{Causality, VarType};
use super::error::CosimError;
use super::instance::{Instance, Phase};
use super::signal::Signal;
use super::spec::{MasterConfig, Scheme, VarPath};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum OpKind {
    Set,
    Get,
}

/// One batched exchange with one instance: `len` values at `start` in the plan's arenas.
/// The component and the entry point are copied here so the hot loop touches only the plan.
#[derive(Debug)]
struct Op {
    kind: OpKind,
    inst: usize,
    comp: Comp,
    get: GetFn,
    set: SetFn,
    start: usize,
    len: usize,
    /// `Some(first)` when the op's value-table slots are `first..first + len` (the usual case):
    /// the FMU then reads or writes the value table directly, without the copy through `buf`.
    direct: Option<usize>,
}

type Comp = fmi_rs::fmi2::types::fmi2Component;
type GetFn = unsafe extern "C" fn(Comp, *const u32, usize, *mut f64) -> i32;
type SetFn = unsafe extern "C" fn(Comp, *const u32, usize, *const f64) -> i32;
type StepFn = unsafe extern "C" fn(Comp, f64, f64, i32) -> i32;

/// The flattened plan: per-op value references, value-table slots and scratch values.
#[derive(Debug, Default)]
struct Arenas {
    vrs: Vec<u32>,
    slots: Vec<usize>,
    buf: Vec<f64>,
}

#[derive(Debug)]
struct ExternalInput {
    signal: Signal,
    next: usize,
    slot: usize,
}

/// Where an instance's input gets its value from.
#[derive(Debug, Clone, Copy)]
enum Source {
    External(usize),
    Output { inst: usize, var: usize },
}

/// What a run did.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSummary {
    /// Communication steps taken (rows written = steps + 1).
    pub steps: u64,
    pub start: f64,
    pub end: f64,
    pub step_size: f64,
}

/// A configured co-simulation, initialized and ready to run.
pub struct Master {
    instances: Vec<Instance>,
    t0: f64,
    h: f64,
    n_steps: u64,
    k: u64,
    slots: Vec<f64>,
    externals: Vec<ExternalInput>,
    ops: Vec<Op>,
    arenas: Arenas,
    steppers: Vec<(Comp, StepFn)>,
    record_slots: Vec<usize>,
    columns: Vec<String>,
    row: Vec<f64>,
    order: Vec<usize>,
    finished: bool,
}

// SAFETY: the raw component pointers in the plan belong to `instances`, which are `Send`; the
// master is used from one thread at a time (`&mut self`).
unsafe impl Send for Master {}

impl std::fmt::Debug for Master {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Master")
            .field("instances", &self.instances.iter().map(|i| i.name()).collect::<Vec<_>>())
            .field("t0", &self.t0)
            .field("h", &self.h)
            .field("n_steps", &self.n_steps)
            .field("columns", &self.columns)
            .finish()
    }
}

fn config_err(msg: impl Into<String>) -> CosimError {
    CosimError::Config(msg.into())
}

impl Master {
    /// Resolves `config` against `instances` (freshly instantiated, not yet initialized), sets
    /// the parameters, initializes every instance at the start time and builds the plan.
    pub fn new(mut instances: Vec<Instance>, config: &MasterConfig) -> Result<Master, CosimError> {
        if instances.is_empty() {
            return Err(config_err("no FMU to simulate"));
        }
        let mut by_name: HashMap<String, usize> = HashMap::new();
        for (i, inst) in instances.iter().enumerate() {
            if by_name.insert(inst.name().to_owned(), i).is_some() {
                return Err(config_err(format!(
                    "two instances are named '{}': give them distinct names (--fmu NAME=PATH)",
                    inst.name()
                )));
            }
        }
        let known = instances.iter().map(|i| i.name().to_owned()).collect::<Vec<_>>().join(", ");
        let resolve = |p: &VarPath, spec: &str| -> Result<(usize, usize), CosimError> {
            let &i = by_name.get(&p.instance).ok_or_else(|| CosimError::UnknownInstance {
                name: p.instance.clone(),
                spec: spec.to_owned(),
                known: known.clone(),
            })?;
            let info = instances[i].info();
            let v = info.index_of(&p.variable).ok_or_else(|| CosimError::UnknownVariable {
                fmu: format!("{} (instance {})", info.model_identifier, p.instance),
                name: p.variable.clone(),
                hint: info.names_hint(),
            })?;
            Ok((i, v))
        };

        // Time grid.
        let (t0, h, n_steps) = time_grid(&instances, config)?;
        let t_end = t0 + n_steps as f64 * h;

        // Who feeds each input.
        let mut sources: HashMap<(usize, usize), Source> = HashMap::new();
        let real_var =
            |i: usize, v: usize, want: &[Causality], role: &str, spec: &str, bad: fn(String, String) -> CosimError| {
                let var = &instances[i].info().variables[v];
                if var.ty != VarType::Real {
                    return Err(bad(
                        spec.to_owned(),
                        format!(
                            "{}.{} is {}; only Real variables can be {role}",
                            instances[i].name(),
                            var.name,
                            var.ty.name()
                        ),
                    ));
                }
                if !want.contains(&var.causality) {
                    return Err(bad(
                        spec.to_owned(),
                        format!(
                            "{}.{} has causality {:?}; it cannot be {role}",
                            instances[i].name(),
                            var.name,
                            var.causality
                        ),
                    ));
                }
                Ok(())
            };
        let bad_conn = |spec: String, reason: String| CosimError::BadConnection { spec, reason };
        let bad_input = |spec: String, reason: String| CosimError::BadInput { spec, reason };
        for c in &config.connections {
            let spec = format!("{} -> {}", c.from, c.to);
            let (fi, fv) = resolve(&c.from, &spec)?;
            let (ti, tv) = resolve(&c.to, &spec)?;
            real_var(fi, fv, &[Causality::Output], "a connection source", &spec, bad_conn)?;
            real_var(ti, tv, &[Causality::Input], "a connection target", &spec, bad_conn)?;
            if sources.insert((ti, tv), Source::Output { inst: fi, var: fv }).is_some() {
                return Err(bad_conn(spec, format!("{} already has a source", c.to)));
            }
        }
        let mut slots: Vec<f64> = Vec::new();
        let mut externals = Vec::new();
        for (p, signal) in &config.inputs {
            let spec = p.to_string();
            let (ii, iv) = resolve(p, &spec)?;
            real_var(ii, iv, &[Causality::Input], "an external input", &spec, bad_input)?;
            let e = externals.len();
            if sources.insert((ii, iv), Source::External(e)).is_some() {
                return Err(bad_input(spec, "this input is already fed by a connection or another --input".into()));
            }
            externals.push(ExternalInput { signal: signal.clone(), next: 0, slot: slots.len() });
            slots.push(signal.value_at(t0));
        }

        // Columns.
        let record: Vec<VarPath> = match &config.record {
            Some(r) => r.clone(),
            None => default_record(config),
        };
        let mut rec_vars = Vec::with_capacity(record.len());
        for p in &record {
            let (i, v) = resolve(p, &format!("record {p}"))?;
            let var = &instances[i].info().variables[v];
            if var.ty != VarType::Real {
                return Err(config_err(format!(
                    "cannot record {p}: it is {}, only Real variables are recorded",
                    var.ty.name()
                )));
            }
            rec_vars.push((i, v));
        }
        let columns = column_names(&record, config.record.is_none());

        // Parameters, then initialization with the external inputs at t0.
        let param_targets = config
            .parameters
            .iter()
            .map(|(p, text)| resolve(p, &format!("{p}={text}")).map(|(i, _)| i))
            .collect::<Result<Vec<usize>, _>>()?;
        for ((p, text), &i) in config.parameters.iter().zip(&param_targets) {
            let spec = format!("{p}={text}");
            instances[i].set_from_str(&p.variable, text).map_err(|e| match e {
                CosimError::BadVariable { reason, .. } => CosimError::BadParameter { spec: spec.clone(), reason },
                other => other.during_setup(),
            })?;
        }
        for inst in instances.iter_mut() {
            inst.setup_experiment(None, t0, Some(t_end)).map_err(CosimError::during_setup)?;
            inst.enter_initialization_mode().map_err(CosimError::during_setup)?;
        }
        for (&(i, v), src) in &sources {
            if let Source::External(e) = *src {
                let vr = instances[i].info().variables[v].vr;
                instances[i].set_real(&[vr], &[slots[externals[e].slot]]).map_err(CosimError::during_setup)?;
            }
        }
        for inst in instances.iter_mut() {
            inst.exit_initialization_mode().map_err(CosimError::during_setup)?;
        }

        // Values read from each instance: connection sources and recorded non-fed variables.
        let mut read_slot: HashMap<(usize, usize), usize> = HashMap::new();
        let mut reads: Vec<Vec<(usize, usize)>> = vec![Vec::new(); instances.len()]; // (var, slot)
        let mut need_read = |i: usize, v: usize, slots: &mut Vec<f64>| -> usize {
            *read_slot.entry((i, v)).or_insert_with(|| {
                slots.push(0.0);
                reads[i].push((v, slots.len() - 1));
                slots.len() - 1
            })
        };
        let mut input_slot: HashMap<(usize, usize), usize> = HashMap::new();
        let mut keys: Vec<(usize, usize)> = sources.keys().copied().collect();
        keys.sort_unstable();
        for key in &keys {
            let slot = match sources[key] {
                Source::External(e) => externals[e].slot,
                Source::Output { inst, var } => need_read(inst, var, &mut slots),
            };
            input_slot.insert(*key, slot);
        }
        let mut record_slots = Vec::with_capacity(rec_vars.len());
        for &(i, v) in &rec_vars {
            let slot = match input_slot.get(&(i, v)) {
                Some(&s) => s,
                None => need_read(i, v, &mut slots),
            };
            record_slots.push(slot);
        }
        let reads = reads; // end of the closure's borrow

        // Evaluation order and the plan.
        let order = match config.scheme {
            Scheme::GaussSeidel => feedthrough_order(&instances, &sources)?,
            Scheme::Jacobi => (0..instances.len()).collect(),
        };
        let mut position = vec![0usize; instances.len()];
        for (p, &i) in order.iter().enumerate() {
            position[i] = p;
        }
        let inputs_of = |i: usize| -> Vec<(usize, Source)> {
            let mut v: Vec<(usize, Source)> = keys.iter().filter(|k| k.0 == i).map(|k| (k.1, sources[k])).collect();
            v.sort_by_key(|x| x.0);
            v
        };
        let mut arenas = Arenas::default();
        let mut make_op = |kind: OpKind, inst: usize, pairs: &[(usize, usize)]| -> Op {
            let start = arenas.vrs.len();
            for &(v, slot) in pairs {
                arenas.vrs.push(instances[inst].info().variables[v].vr);
                arenas.slots.push(slot);
                arenas.buf.push(0.0);
            }
            let (comp, api) = instances[inst].raw();
            let contiguous = pairs.iter().enumerate().all(|(k, &(_, slot))| slot == pairs[0].1 + k);
            Op {
                kind,
                inst,
                comp,
                get: api.get_real,
                set: api.set_real,
                start,
                len: pairs.len(),
                direct: (contiguous && !pairs.is_empty()).then(|| pairs[0].1),
            }
        };
        let mut ops = Vec::new();
        match config.scheme {
            Scheme::GaussSeidel => {
                let mut late: Vec<(usize, Vec<(usize, usize)>)> = Vec::new();
                for &i in &order {
                    let (mut now, mut later) = (Vec::new(), Vec::new());
                    for (v, src) in inputs_of(i) {
                        let slot = input_slot[&(i, v)];
                        match src {
                            Source::Output { inst, .. } if position[inst] >= position[i] => later.push((v, slot)),
                            _ => now.push((v, slot)),
                        }
                    }
                    if !now.is_empty() {
                        ops.push(make_op(OpKind::Set, i, &now));
                    }
                    if !reads[i].is_empty() {
                        ops.push(make_op(OpKind::Get, i, &reads[i]));
                    }
                    if !later.is_empty() {
                        late.push((i, later));
                    }
                }
                for (i, pairs) in late {
                    ops.push(make_op(OpKind::Set, i, &pairs));
                }
            }
            Scheme::Jacobi => {
                for &i in &order {
                    if !reads[i].is_empty() {
                        ops.push(make_op(OpKind::Get, i, &reads[i]));
                    }
                }
                for &i in &order {
                    let pairs: Vec<(usize, usize)> =
                        inputs_of(i).into_iter().map(|(v, _)| (v, input_slot[&(i, v)])).collect();
                    if !pairs.is_empty() {
                        ops.push(make_op(OpKind::Set, i, &pairs));
                    }
                }
            }
        }
        let row = vec![0.0; 1 + record_slots.len()];
        let steppers = instances
            .iter()
            .map(|i| {
                let (c, a) = i.raw();
                (c, a.do_step as StepFn)
            })
            .collect();
        Ok(Master {
            instances,
            t0,
            h,
            n_steps,
            k: 0,
            slots,
            externals,
            ops,
            arenas,
            steppers,
            record_slots,
            columns,
            row,
            order,
            finished: false,
        })
    }

    /// `time` followed by the recorded variables' column names.
    pub fn columns(&self) -> &[String] {
        &self.columns
    }

    pub fn step_size(&self) -> f64 {
        self.h
    }

    pub fn start_time(&self) -> f64 {
        self.t0
    }

    /// Number of communication steps of a full run.
    pub fn n_steps(&self) -> u64 {
        self.n_steps
    }

    /// The time of the next communication point to evaluate.
    pub fn time(&self) -> f64 {
        self.t0 + self.k as f64 * self.h
    }

    /// Instance names in evaluation order (the Gauss-Seidel feedthrough order).
    pub fn evaluation_order(&self) -> Vec<&str> {
        self.order.iter().map(|&i| self.instances[i].name()).collect()
    }

    pub fn instances(&self) -> &[Instance] {
        &self.instances
    }

    pub fn instance_mut(&mut self, name: &str) -> Option<&mut Instance> {
        self.instances.iter_mut().find(|i| i.name() == name)
    }

    /// Consumes the master and returns its instances (e.g. to inspect them after a run).
    pub fn into_instances(self) -> Vec<Instance> {
        self.instances
    }

    /// Exchanges values at the current communication point t_k and returns the row
    /// (`[t_k, recorded…]`); then, unless it was the last point, steps every instance to
    /// t_k+1. `Ok(None)` once the run is complete.
    #[inline]
    pub fn step(&mut self) -> Result<Option<&[f64]>, CosimError> {
        if self.k > self.n_steps {
            return Ok(None);
        }
        if self.instances.iter().any(|i| i.fmu_fatal() || i.phase() == Phase::Failed) {
            return Err(self.halted());
        }
        let t = self.t0 + self.k as f64 * self.h;
        self.exchange(t).map_err(|e| at(t, e))?;
        self.row[0] = t;
        for (dst, &s) in self.row[1..].iter_mut().zip(&self.record_slots) {
            *dst = self.slots[s];
        }
        if self.k < self.n_steps {
            for (i, &(comp, do_step)) in self.steppers.iter().enumerate() {
                // SAFETY: the component is alive as long as `self.instances` is.
                let s = unsafe { do_step(comp, t, self.h, 1) };
                if (s as u32) > 1 {
                    return Err(at(t, self.instances[i].fail("fmi2DoStep", s)));
                }
            }
        }
        self.k += 1;
        Ok(Some(&self.row))
    }

    #[inline]
    fn exchange(&mut self, t: f64) -> Result<(), CosimError> {
        for e in self.externals.iter_mut() {
            self.slots[e.slot] = e.signal.value_seq(t, &mut e.next);
        }
        let a = &mut self.arenas;
        for op in &self.ops {
            let range = op.start..op.start + op.len;
            let (vrs, slots, buf) = (&a.vrs[range.clone()], &a.slots[range.clone()], &mut a.buf[range]);
            // SAFETY: vrs and buf have op.len elements, and so has slots[first..] for a direct op
            // (checked when the plan was made; `slots` never changes length); the component is
            // alive (see `step`).
            let s = match (op.kind, op.direct) {
                (OpKind::Set, Some(first)) => unsafe {
                    (op.set)(op.comp, vrs.as_ptr(), vrs.len(), self.slots.as_ptr().add(first))
                },
                (OpKind::Get, Some(first)) => unsafe {
                    (op.get)(op.comp, vrs.as_ptr(), vrs.len(), self.slots.as_mut_ptr().add(first))
                },
                (kind, None) => match kind {
                    OpKind::Set => {
                        for (b, &s) in buf.iter_mut().zip(slots) {
                            *b = self.slots[s];
                        }
                        unsafe { (op.set)(op.comp, vrs.as_ptr(), vrs.len(), buf.as_ptr()) }
                    }
                    OpKind::Get => {
                        let s = unsafe { (op.get)(op.comp, vrs.as_ptr(), vrs.len(), buf.as_mut_ptr()) };
                        for (&b, &s) in buf.iter().zip(slots) {
                            self.slots[s] = b;
                        }
                        s
                    }
                },
            };
            if (s as u32) > 1 {
                let call = if op.kind == OpKind::Set { "fmi2SetReal" } else { "fmi2GetReal" };
                return Err(self.instances[op.inst].fail(call, s));
            }
        }
        Ok(())
    }

    /// Runs to the end, handing each row to `observe`, then terminates every instance.
    pub fn run(&mut self, mut observe: impl FnMut(&[f64])) -> Result<RunSummary, CosimError> {
        if self.finished {
            return Err(config_err("this co-simulation has already been run; build a new Master"));
        }
        while let Some(row) = self.step()? {
            observe(row);
        }
        self.finish()
    }

    /// Runs to the end writing CSV (header `time,…`) to `out`.
    pub fn run_csv(&mut self, out: &mut dyn Write) -> Result<RunSummary, CosimError> {
        let werr = |e: std::io::Error| CosimError::Output { path: "<output>".into(), cause: e };
        let header: Vec<String> = self.columns.iter().map(|c| csv_field(c)).collect();
        writeln!(out, "{}", header.join(",")).map_err(werr)?;
        let mut io_error: Option<std::io::Error> = None;
        let summary = {
            let out = &mut *out;
            self.run(|row| {
                if io_error.is_some() {
                    return;
                }
                let mut r = Ok(());
                for (j, v) in row.iter().enumerate() {
                    r = if j == 0 { write!(out, "{v}") } else { write!(out, ",{v}") };
                    if r.is_err() {
                        break;
                    }
                }
                if let Err(e) = r.and_then(|_| writeln!(out)) {
                    io_error = Some(e);
                }
            })?
        };
        if let Some(e) = io_error {
            return Err(werr(e));
        }
        out.flush().map_err(werr)?;
        Ok(summary)
    }

    /// Terminates every instance; [`run`](Self::run) calls it, a caller driving
    /// [`step`](Self::step) itself calls it after the last step.
    pub fn finish(&mut self) -> Result<RunSummary, CosimError> {
        if self.finished {
            return Err(config_err("this co-simulation is already finished"));
        }
        self.finished = true;
        // Every instance is terminated even if one fails; the first failure is reported.
        let mut first_err = None;
        for inst in self.instances.iter_mut() {
            if let Err(e) = inst.terminate() {
                first_err.get_or_insert(e);
            }
        }
        if let Some(e) = first_err {
            return Err(e);
        }
        Ok(RunSummary {
            steps: self.n_steps,
            start: self.t0,
            end: self.t0 + self.n_steps as f64 * self.h,
            step_size: self.h,
        })
    }
}

impl Master {
    /// Why the run cannot go on: an fmi2Fatal of one of its FMUs (also one this master did not see:
    /// another master or a bare instance of the same FMU), or a failed call, after which some
    /// instances have stepped past this point and others not.
    #[cold]
    fn halted(&self) -> CosimError {
        if let Some(i) = self.instances.iter().find(|i| i.fmu_fatal()) {
            return i.after_fatal();
        }
        let failed = self.instances.iter().find(|i| i.phase() == Phase::Failed).map_or("?", |i| i.name());
        config_err(format!(
            "instance '{failed}' failed a call earlier in this run: the instances are no longer at one communication point"
        ))
    }
}

fn at(t: f64, e: CosimError) -> CosimError {
    CosimError::AtTime { t, cause: Box::new(e) }
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_owned()
    }
}

/// Start, step and number of steps from the config or the FMUs' DefaultExperiment.
fn time_grid(instances: &[Instance], config: &MasterConfig) -> Result<(f64, f64, u64), CosimError> {
    let des: Vec<_> = instances.iter().map(|i| (i.name(), i.info().default_experiment)).collect();
    let t0 = match config.start {
        Some(t) => t,
        None => des.iter().find_map(|(_, d)| d.start_time).unwrap_or(0.0),
    };
    let h = match config.step {
        Some(h) => h,
        None => {
            let sizes: Vec<(&str, f64)> = des.iter().filter_map(|(n, d)| d.step_size.map(|s| (*n, s))).collect();
            let Some(&(_, h)) = sizes.first() else {
                return Err(config_err(
                    "no communication step size: give --step (no FMU declares DefaultExperiment stepSize)",
                ));
            };
            if let Some((n, other)) = sizes.iter().find(|(_, s)| (s - h).abs() > 1e-12 * h.abs()) {
                return Err(config_err(format!(
                    "the FMUs' default step sizes differ ({} has {h} s, {n} has {other} s): give --step",
                    sizes[0].0
                )));
            }
            h
        }
    };
    let stop = match config.stop {
        Some(t) => t,
        None => des
            .iter()
            .filter_map(|(_, d)| d.stop_time)
            .fold(None, |m: Option<f64>, t| Some(m.map_or(t, |m| m.max(t))))
            .ok_or_else(|| config_err("no stop time: give --stop (no FMU declares DefaultExperiment stopTime)"))?,
    };
    if !(t0.is_finite() && h.is_finite() && stop.is_finite()) {
        return Err(config_err(format!("start {t0}, step {h} and stop {stop} must be finite")));
    }
    if h <= 0.0 {
        return Err(config_err(format!("the step size must be > 0 s, got {h}")));
    }
    let span = (stop - t0) / h;
    if span < 1.0 - 1e-9 {
        return Err(config_err(format!("stop {stop} s must be at least one step ({h} s) after start {t0} s")));
    }
    if span > 1e12 {
        return Err(config_err(format!("{span:.3e} steps is too many")));
    }
    Ok((t0, h, (span + 1e-9).floor() as u64))
}

/// External inputs, then connection sources (deduplicated), in the order given.
fn default_record(config: &MasterConfig) -> Vec<VarPath> {
    let mut out: Vec<VarPath> = Vec::new();
    for p in config.inputs.iter().map(|(p, _)| p).chain(config.connections.iter().map(|c| &c.from)) {
        if !out.contains(p) {
            out.push(p.clone());
        }
    }
    // The recording convention time,r,u,y: r, u, y first in that order, then the rest.
    let rank = |p: &VarPath| match p.variable.as_str() {
        "r" => 0,
        "u" => 1,
        "y" => 2,
        _ => 3,
    };
    out.sort_by_key(rank); // stable
    out
}

/// `time` + one name per column: the bare variable name when it is unique among the columns
/// (and `bare` naming is wanted), else `Instance.variable`.
fn column_names(record: &[VarPath], bare: bool) -> Vec<String> {
    let mut names = vec!["time".to_owned()];
    for p in record {
        let unique = record.iter().filter(|q| q.variable == p.variable).count() == 1;
        if bare && unique && p.variable != "time" {
            names.push(p.variable.clone());
        } else {
            names.push(p.to_string());
        }
    }
    names
}

/// Topological order of instances such that an instance whose outputs depend directly on an
/// input comes after the instance producing that input. Ties keep the given order.
fn feedthrough_order(
    instances: &[Instance],
    sources: &HashMap<(usize, usize), Source>,
) -> Result<Vec<usize>, CosimError> {
    let n = instances.len();
    let mut edges: Vec<Vec<usize>> = vec![Vec::new(); n];
    let mut indeg = vec![0usize; n];
    let mut why: HashMap<(usize, usize), String> = HashMap::new();
    let mut keys: Vec<_> = sources.keys().copied().collect();
    keys.sort_unstable();
    for (ti, tv) in keys {
        if let Source::Output { inst: fi, var: fv } = sources[&(ti, tv)] {
            if instances[ti].info().has_feedthrough_from(tv) && !edges[fi].contains(&ti) {
                edges[fi].push(ti);
                indeg[ti] += 1;
                let (fname, tname) = (instances[fi].name(), instances[ti].name());
                why.insert(
                    (fi, ti),
                    format!(
                        "{fname}.{} -> {tname}.{}",
                        instances[fi].info().variables[fv].name,
                        instances[ti].info().variables[tv].name
                    ),
                );
            }
        }
    }
    let mut order = Vec::with_capacity(n);
    let mut done = vec![false; n];
    while order.len() < n {
        let Some(next) = (0..n).find(|&i| !done[i] && indeg[i] == 0) else {
            let cycle: Vec<String> = why
                .iter()
                .filter(|((a, b), _)| !done[*a] && !done[*b])
                .map(|(_, s)| s.clone())
                .collect::<std::collections::BTreeSet<_>>()
                .into_iter()
                .collect();
            return Err(CosimError::AlgebraicLoop { cycle: cycle.join(", ") });
        };
        done[next] = true;
        order.push(next);
        for &j in &edges[next] {
            indeg[j] -= 1;
        }
    }
    Ok(order)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cosim::spec::Connection;

    #[test]
    fn default_columns_follow_the_recording_layout() {
        let cfg = MasterConfig {
            connections: vec![
                "EpaPlant.y -> EpaController.y".parse::<Connection>().unwrap(),
                "EpaController.u -> EpaPlant.u".parse().unwrap(),
            ],
            inputs: vec![("EpaController.r".parse().unwrap(), Signal::constant(0.1))],
            ..Default::default()
        };
        let rec = default_record(&cfg);
        assert_eq!(column_names(&rec, true), ["time", "r", "u", "y"]);
        let dup = vec![VarPath::new("A", "y"), VarPath::new("B", "y"), VarPath::new("B", "u")];
        assert_eq!(column_names(&dup, true), ["time", "A.y", "B.y", "u"]);
        assert_eq!(column_names(&dup, false), ["time", "A.y", "B.y", "B.u"]);
    }
}
