//! `epa cosim`: co-simulate FMI 2.0 Co-Simulation FMUs with the fixed-step master of
//! `epa::cosim` (DESIGN.md §4, §6) and write the run as CSV.

use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use anyhow::anyhow;
use epa::cosim::{
    split_assignment, Connection, CosimError, Fmu, InstanceOptions, Master, MasterConfig, Scheme, Signal, VarPath,
};

use crate::cli::{CliError, CliResult};

const AFTER_HELP: &str = "\
Timing (DESIGN.md §4): at each communication point t_k the master samples the inputs, exchanges
values, writes a row, then steps every FMU from t_k to t_k + step. With gauss-seidel (default)
outputs are read in direct-feedthrough order, so for the controller + plant loop it does
get plant y -> set controller y, r -> get controller u -> set plant u -> doStep both, which
reproduces the native discrete loop sample for sample. With jacobi all outputs are read before
any input is set: one step of loop delay through a feedthrough FMU. Rows: t_0 .. t_N with
N = floor((stop - start) / step); the last row's outputs are evaluated but not applied.

Signals (--input): 0.1 | const:0.1 | step:0.1@0.5 (0 before 0.5 s) | step:0.02,0.1@0.5 |
steps:0.1@0.5,0.05@2 | csv:FILE:COLUMN (zero-order hold against the file's `time` column).

Examples:
  epa cosim --loop --out loop.csv
  epa cosim --loop --param EpaController.mode=1 --input EpaController.r=step:0.05@0.2 --stop 2
  epa cosim --fmu target/fmu/EpaController.fmu --fmu target/fmu/EpaPlant.fmu \\
      --connect EpaPlant.y=EpaController.y --connect EpaController.u=EpaPlant.u \\
      --input EpaController.r=step:0.1@0.5 --stop 3 --out loop.csv";

#[derive(clap::Args)]
#[command(after_help = AFTER_HELP, allow_negative_numbers = true)]
pub struct Args {
    /// The controller + plant loop: EpaController.fmu and EpaPlant.fmu from --fmu-dir,
    /// EpaPlant.y=EpaController.y, EpaController.u=EpaPlant.u, EpaController.r=step:0.1@0.5,
    /// stop 3 s. Explicit --fmu/--connect/--input/--stop replace the matching defaults.
    #[arg(long = "loop")]
    pub closed_loop: bool,

    /// Where --loop finds the FMUs (written by ./fmu-build/build.sh).
    #[arg(long, value_name = "DIR", default_value = "target/fmu")]
    pub fmu_dir: PathBuf,

    /// An FMU to load, as [NAME=]PATH; NAME (the instance name) defaults to its modelIdentifier.
    #[arg(long = "fmu", value_name = "[NAME=]PATH")]
    pub fmus: Vec<String>,

    /// A connection FROM=TO or "FROM -> TO", e.g. EpaPlant.y=EpaController.y (Real output to Real input).
    #[arg(long = "connect", value_name = "FROM=TO")]
    pub connections: Vec<String>,

    /// An external input INSTANCE.VARIABLE=SIGNAL, e.g. EpaController.r=step:0.1@0.5 (see below).
    #[arg(long = "input", value_name = "VAR=SIGNAL")]
    pub inputs: Vec<String>,

    /// A start value set before initialization, e.g. EpaController.mode=1 (typed by the variable).
    #[arg(long = "param", value_name = "VAR=VALUE")]
    pub params: Vec<String>,

    /// A Real variable to record (repeatable). Default: the external inputs and connected
    /// outputs by bare name, r, u, y first (time,r,u,y for the loop).
    #[arg(long = "record", value_name = "VAR")]
    pub record: Vec<String>,

    /// Start time in s (default: DefaultExperiment startTime, else 0).
    #[arg(long)]
    pub start: Option<f64>,

    /// Stop time in s (default: the largest DefaultExperiment stopTime).
    #[arg(long)]
    pub stop: Option<f64>,

    /// Communication step in s (default: the FMUs' common DefaultExperiment stepSize).
    #[arg(long)]
    pub step: Option<f64>,

    /// Coupling scheme: gauss-seidel or jacobi.
    #[arg(long, default_value = "gauss-seidel")]
    pub scheme: String,

    /// Write the CSV here (default: standard output).
    #[arg(long, short, value_name = "FILE")]
    pub out: Option<PathBuf>,

    /// Turn on the FMUs' debug logging and print their messages to stderr.
    #[arg(long)]
    pub log: bool,

    /// Print a JSON summary of the run on standard output (needs --out).
    #[arg(long)]
    pub json: bool,
}

const LOOP_CONTROLLER: &str = "EpaController";
const LOOP_PLANT: &str = "EpaPlant";

fn input_err(msg: String) -> CliError {
    CliError::input(anyhow!(msg))
}

fn cosim_err(e: CosimError) -> CliError {
    if e.is_input_error() {
        CliError::input(e)
    } else {
        CliError::failure(e)
    }
}

/// `[NAME=]PATH` → (explicit name, path).
fn parse_fmu_arg(s: &str) -> (Option<String>, PathBuf) {
    if let Some((name, path)) = s.split_once('=') {
        let is_name = !name.is_empty() && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
        if is_name && !Path::new(s).exists() {
            return (Some(name.to_owned()), PathBuf::from(path));
        }
    }
    (None, PathBuf::from(s))
}

/// `--loop`: each instance's sample period `Ts`, as set up, must divide the communication step,
/// else its first fmi2DoStep refuses (the FMU's own criterion, 1e-6 relative); refused here,
/// before anything runs. A step of several Ts is allowed but warned about: the plant holds u over
/// the whole step while the controller takes its samples on one y, a loop it was not designed for.
fn check_loop_step(master: &mut Master) -> CliResult {
    let h = master.step_size();
    if !(h.is_finite() && h > 0.0) {
        return Ok(()); // the master's own check says what is wrong
    }
    let names: Vec<String> = master.instances().iter().map(|i| i.name().to_owned()).collect();
    for name in names {
        let Some(inst) = master.instance_mut(&name) else { continue };
        if inst.info().variable("Ts").is_none() {
            continue;
        }
        let Ok(epa::cosim::Value::Real(ts)) = inst.get("Ts") else { continue };
        if !(ts.is_finite() && ts > 0.0) {
            continue;
        }
        let n = (h / ts).round();
        if n < 1.0 || (h - n * ts).abs() > 1e-6 * h {
            return Err(input_err(format!(
                "the communication step {h} s is not a whole multiple of {name}'s sample period Ts = {ts} s: its \
                 first step would be refused"
            )));
        }
        if n > 1.0 && inst.fmu_name() == LOOP_CONTROLLER {
            eprintln!(
                "epa cosim: warning: the communication step {h} s is {n} × Ts: within a step the plant holds u while \
                 the controller takes {n} samples of one y, a loop it was not designed for; close a feedback loop at \
                 --step {ts}"
            );
        }
    }
    Ok(())
}

pub fn run(args: Args) -> CliResult {
    if let Some(out) = &args.out {
        crate::cli::output_file("--out", out)?;
    }
    let scheme: Scheme = args.scheme.parse().map_err(input_err)?;
    if args.json && args.out.is_none() {
        return Err(input_err("--json prints the summary on standard output: give --out FILE for the CSV".into()));
    }

    let mut fmu_args: Vec<(Option<String>, PathBuf)> = args.fmus.iter().map(|s| parse_fmu_arg(s)).collect();
    let mut connections = args
        .connections
        .iter()
        .map(|s| s.parse::<Connection>())
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| input_err(format!("--connect {e}")))?;
    let mut inputs = Vec::new();
    for s in &args.inputs {
        let (p, text) = split_assignment(s).map_err(|e| input_err(format!("--input {e}")))?;
        let sig: Signal = text.parse().map_err(|e| input_err(format!("--input {s}: {e}")))?;
        inputs.push((p, sig));
    }
    let params = args
        .params
        .iter()
        .map(|s| split_assignment(s).map(|(p, v)| (p, v.to_owned())))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| input_err(format!("--param {e}")))?;
    let record = if args.record.is_empty() {
        None
    } else {
        Some(
            args.record
                .iter()
                .map(|s| s.parse::<VarPath>())
                .collect::<Result<Vec<_>, _>>()
                .map_err(|e| input_err(format!("--record {e}")))?,
        )
    };
    let mut stop = args.stop;

    if args.closed_loop {
        if fmu_args.is_empty() {
            for id in [LOOP_CONTROLLER, LOOP_PLANT] {
                let path = args.fmu_dir.join(format!("{id}.fmu"));
                if !path.is_file() {
                    return Err(input_err(format!(
                        "--loop needs {}: not found (build the FMUs with ./fmu-build/build.sh in the repository, \
                         and give their directory with --fmu-dir)",
                        crate::cli::path_from_here(&path)
                    )));
                }
                fmu_args.push((Some(id.to_owned()), path));
            }
        }
        if connections.is_empty() {
            connections = vec![
                Connection { from: VarPath::new(LOOP_PLANT, "y"), to: VarPath::new(LOOP_CONTROLLER, "y") },
                Connection { from: VarPath::new(LOOP_CONTROLLER, "u"), to: VarPath::new(LOOP_PLANT, "u") },
            ];
        }
        let r = VarPath::new(LOOP_CONTROLLER, "r");
        if !inputs.iter().any(|(p, _)| *p == r) {
            inputs.push((r, Signal::step(0.0, 0.1, 0.5)));
        }
        stop = stop.or(Some(3.0));
    }
    if fmu_args.is_empty() {
        return Err(input_err("no FMU given: use --fmu [NAME=]PATH (repeatable) or --loop".into()));
    }

    let options = InstanceOptions { logging_on: args.log, echo_log: args.log };
    let mut instances = Vec::with_capacity(fmu_args.len());
    for (name, path) in &fmu_args {
        let fmu = Fmu::load(path).map_err(cosim_err)?;
        let name = name.clone().unwrap_or_else(|| fmu.name().to_owned());
        instances.push(fmu.instantiate_with(&name, &options).map_err(cosim_err)?);
    }
    let config = MasterConfig {
        connections,
        inputs,
        parameters: params,
        record,
        start: args.start,
        stop,
        step: args.step,
        scheme,
    };
    let mut master = Master::new(instances, &config).map_err(cosim_err)?;
    if args.closed_loop {
        check_loop_step(&mut master)?;
    }

    let summary = match &args.out {
        Some(path) => {
            // Whole or not at all: a run that fails halfway leaves an existing file as it was.
            let mut file = epa::fsio::AtomicFile::create(path)
                .map_err(|e| CliError::input(anyhow!("cannot create the output: {e}")))?;
            let summary = master.run_csv(&mut file).map_err(|e| match e {
                CosimError::Output { cause, .. } => CliError::failure(CosimError::Output { path: path.clone(), cause }),
                other => cosim_err(other),
            })?;
            file.commit().map_err(|e| CliError::failure(anyhow!("cannot write the output: {e}")))?;
            summary
        }
        None => {
            let stdout = std::io::stdout();
            let mut w = BufWriter::new(stdout.lock());
            master.run_csv(&mut w).map_err(cosim_err)?
        }
    };

    let order = master.evaluation_order().join(" -> ");
    if args.json {
        let doc = serde_json::json!({
            "steps": summary.steps,
            "start": summary.start,
            "stop": summary.end,
            "step_size": summary.step_size,
            "scheme": format!("{scheme:?}"),
            "evaluation_order": master.evaluation_order(),
            "columns": master.columns(),
            "out": args.out.as_ref().map(|p| p.display().to_string()),
        });
        println!("{doc}");
    } else {
        let mut err = std::io::stderr().lock();
        let _ = writeln!(
            err,
            "epa cosim: {} steps of {} s from {} s to {} s ({scheme:?}, order {order}), columns {}{}",
            summary.steps,
            summary.step_size,
            summary.start,
            summary.end,
            master.columns().join(","),
            args.out.as_ref().map(|p| format!(" -> {}", p.display())).unwrap_or_default()
        );
    }
    Ok(())
}
