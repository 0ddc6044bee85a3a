//! modelDescription.xml and documentation/index.html, generated from a model's [`ModelInfo`].
//!
//! Element order follows the FMI 2.0 XSD (fmpy validates it): CoSimulation, UnitDefinitions,
//! TypeDefinitions, LogCategories, DefaultExperiment, ModelVariables, ModelStructure (Outputs,
//! InitialUnknowns). The GUID is a hash of the generated text, so any change of the table or of a
//! default changes the GUID and a stale XML cannot instantiate the new binary.

use std::fmt::Write;

use super::logger::CATEGORIES;
use super::model::ModelInfo;
use super::variables::{Causality, Deps, Initial, Kind, Value, Variability, Variable};

/// A unit definition: name, SI base-unit exponents (kg, m, s, A, rad) and display units (name, factor).
pub struct UnitDef {
    pub name: &'static str,
    pub kg: i32,
    pub m: i32,
    pub s: i32,
    pub a: i32,
    pub rad: i32,
    pub display: &'static [(&'static str, f64)],
}

/// The units every EPA model description declares (SI; positions displayed in mm).
pub const UNITS: &[UnitDef] = &[
    UnitDef { name: "m", kg: 0, m: 1, s: 0, a: 0, rad: 0, display: &[("mm", 1000.0)] },
    UnitDef { name: "s", kg: 0, m: 0, s: 1, a: 0, rad: 0, display: &[] },
    UnitDef { name: "V", kg: 1, m: 2, s: -3, a: -1, rad: 0, display: &[] },
    UnitDef { name: "kg", kg: 1, m: 0, s: 0, a: 0, rad: 0, display: &[] },
    UnitDef { name: "m/V", kg: -1, m: -1, s: 3, a: 1, rad: 0, display: &[("mm/V", 1000.0)] },
    UnitDef { name: "V/m", kg: 1, m: 1, s: -3, a: -1, rad: 0, display: &[("V/mm", 0.001)] },
    UnitDef { name: "rad/s", kg: 0, m: 0, s: -1, a: 0, rad: 1, display: &[] },
];

pub fn unit_names() -> Vec<&'static str> {
    UNITS.iter().map(|u| u.name).collect()
}

/// The model description with its GUID.
pub fn model_description(info: &ModelInfo) -> String {
    render(info, &guid(info))
}

/// The GUID of a model: a 128-bit FNV-1a hash of its description rendered without GUID.
pub fn guid(info: &ModelInfo) -> String {
    let text = render(info, "");
    let h1 = fnv1a64(text.as_bytes(), 0xcbf2_9ce4_8422_2325);
    let h2 = fnv1a64(text.as_bytes(), 0x6c62_272e_07bb_0142);
    let hex = format!("{h1:016x}{h2:016x}");
    format!("{{{}-{}-{}-{}-{}}}", &hex[0..8], &hex[8..12], &hex[12..16], &hex[16..20], &hex[20..32])
}

fn fnv1a64(bytes: &[u8], seed: u64) -> u64 {
    bytes.iter().fold(seed, |h, &b| (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3))
}

/// Escape text for an XML attribute or element.
pub fn esc(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&apos;"),
            c => o.push(c),
        }
    }
    o
}

/// A real number as XML text (shortest round-trip form; always parses back to the same f64).
fn num(x: f64) -> String {
    format!("{x:?}")
}

fn causality_attr(c: Causality) -> &'static str {
    match c {
        Causality::Parameter => "parameter",
        Causality::CalculatedParameter => "calculatedParameter",
        Causality::Input => "input",
        Causality::Output => "output",
        Causality::Local => "local",
    }
}

fn variability_attr(v: Variability) -> &'static str {
    match v {
        Variability::Constant => "constant",
        Variability::Fixed => "fixed",
        Variability::Tunable => "tunable",
        Variability::Discrete => "discrete",
        Variability::Continuous => "continuous",
    }
}

fn initial_attr(i: Initial) -> &'static str {
    match i {
        Initial::Exact => "exact",
        Initial::Approx => "approx",
        Initial::Calculated => "calculated",
    }
}

fn start_text(v: &Variable) -> Option<String> {
    v.start.map(|s| match s {
        Value::Real(x) => num(x),
        Value::Integer(i) => i.to_string(),
        Value::Boolean(b) => b.to_string(),
    })
}

fn type_element(v: &Variable) -> String {
    let mut attrs = String::new();
    match &v.kind {
        Kind::Real { unit, display_unit, min, max } => {
            if let Some(u) = unit {
                write!(attrs, r#" unit="{}""#, esc(u)).ok();
            }
            if let Some(d) = display_unit {
                write!(attrs, r#" displayUnit="{}""#, esc(d)).ok();
            }
            if let Some(m) = min {
                write!(attrs, r#" min="{}""#, num(*m)).ok();
            }
            if let Some(m) = max {
                write!(attrs, r#" max="{}""#, num(*m)).ok();
            }
        }
        Kind::Integer { min, max } => {
            if let Some(m) = min {
                write!(attrs, r#" min="{m}""#).ok();
            }
            if let Some(m) = max {
                write!(attrs, r#" max="{m}""#).ok();
            }
        }
        Kind::Enumeration { type_name } => {
            write!(attrs, r#" declaredType="{}""#, esc(type_name)).ok();
        }
        Kind::Boolean => {}
    }
    if let Some(s) = start_text(v) {
        write!(attrs, r#" start="{s}""#).ok();
    }
    format!("<{}{attrs}/>", v.kind.element())
}

/// 1-based ScalarVariable index of a value reference.
fn index_of(info: &ModelInfo, vr: u32) -> Option<usize> {
    info.variables.iter().position(|v| v.vr == vr).map(|i| i + 1)
}

fn join(ix: &[usize]) -> String {
    ix.iter().map(|i| i.to_string()).collect::<Vec<_>>().join(" ")
}

/// Indices an output depends on at communication points: its input dependencies only.
fn output_deps(info: &ModelInfo, v: &Variable) -> Vec<usize> {
    let inputs = |vr: u32| info.variable(vr).is_some_and(|o| o.causality == Causality::Input);
    let mut ix: Vec<usize> = match &v.deps {
        Deps::All => info
            .variables
            .iter()
            .filter(|o| o.causality == Causality::Input)
            .filter_map(|o| index_of(info, o.vr))
            .collect(),
        Deps::Parameters => Vec::new(),
        Deps::Only(list) => list.iter().copied().filter(|&d| inputs(d)).filter_map(|d| index_of(info, d)).collect(),
    };
    ix.sort_unstable();
    ix
}

/// Indices an initial unknown depends on; None = all knowns (attribute omitted).
fn initial_deps(info: &ModelInfo, v: &Variable) -> Option<Vec<usize>> {
    let mut ix: Vec<usize> = match &v.deps {
        Deps::All => return None,
        Deps::Parameters => info
            .variables
            .iter()
            .filter(|o| o.causality == Causality::Parameter)
            .filter_map(|o| index_of(info, o.vr))
            .collect(),
        Deps::Only(list) => list.iter().filter_map(|&d| index_of(info, d)).collect(),
    };
    ix.sort_unstable();
    Some(ix)
}

fn render(info: &ModelInfo, guid: &str) -> String {
    let mut x = String::new();
    let id = esc(info.identifier);
    x.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    writeln!(
        x,
        r#"<fmiModelDescription fmiVersion="2.0" modelName="{id}" guid="{}" description="{}" version="{}" generationTool="epa {}" variableNamingConvention="structured" numberOfEventIndicators="0">"#,
        esc(guid),
        esc(&info.description),
        env!("CARGO_PKG_VERSION"),
        env!("CARGO_PKG_VERSION"),
    )
    .ok();
    // canHandleVariableCommunicationStepSize="false" on purpose (DESIGN.md §4: the step is Ts or a
    // whole multiple): "true" invites masters to choose arbitrary steps, which are refused. That
    // different multiples of Ts also work from step to step is documented, not advertised.
    writeln!(
        x,
        r#"  <CoSimulation modelIdentifier="{id}" canHandleVariableCommunicationStepSize="false" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>"#
    )
    .ok();

    x.push_str("  <UnitDefinitions>\n");
    for u in UNITS {
        let mut base = String::new();
        for (k, e) in [("kg", u.kg), ("m", u.m), ("s", u.s), ("A", u.a), ("rad", u.rad)] {
            if e != 0 {
                write!(base, r#" {k}="{e}""#).ok();
            }
        }
        if u.display.is_empty() {
            writeln!(x, r#"    <Unit name="{}"><BaseUnit{base}/></Unit>"#, esc(u.name)).ok();
        } else {
            writeln!(x, r#"    <Unit name="{}">"#, esc(u.name)).ok();
            writeln!(x, "      <BaseUnit{base}/>").ok();
            for (d, f) in u.display {
                writeln!(x, r#"      <DisplayUnit name="{}" factor="{}"/>"#, esc(d), num(*f)).ok();
            }
            x.push_str("    </Unit>\n");
        }
    }
    x.push_str("  </UnitDefinitions>\n");

    if !info.enum_types.is_empty() {
        x.push_str("  <TypeDefinitions>\n");
        for t in &info.enum_types {
            writeln!(x, r#"    <SimpleType name="{}" description="{}">"#, esc(t.name), esc(t.description)).ok();
            x.push_str("      <Enumeration>\n");
            for i in &t.items {
                writeln!(
                    x,
                    r#"        <Item name="{}" value="{}" description="{}"/>"#,
                    esc(i.name),
                    i.value,
                    esc(i.description)
                )
                .ok();
            }
            x.push_str("      </Enumeration>\n    </SimpleType>\n");
        }
        x.push_str("  </TypeDefinitions>\n");
    }

    x.push_str("  <LogCategories>\n");
    for (name, desc) in CATEGORIES {
        writeln!(x, r#"    <Category name="{name}" description="{}"/>"#, esc(desc)).ok();
    }
    x.push_str("  </LogCategories>\n");

    let de = &info.default_experiment;
    writeln!(
        x,
        r#"  <DefaultExperiment startTime="{}" stopTime="{}" stepSize="{}"/>"#,
        num(de.start_time),
        num(de.stop_time),
        num(de.step_size)
    )
    .ok();

    x.push_str("  <ModelVariables>\n");
    for (i, v) in info.variables.iter().enumerate() {
        writeln!(x, "    <!-- {} -->", i + 1).ok();
        let mut attrs = format!(
            r#"name="{}" valueReference="{}" description="{}" causality="{}" variability="{}""#,
            esc(&v.name),
            v.vr,
            esc(&v.description),
            causality_attr(v.causality),
            variability_attr(v.variability)
        );
        if let Some(init) = v.initial {
            // `initial` is implied (and must be omitted) for inputs.
            if v.causality != Causality::Input {
                write!(attrs, r#" initial="{}""#, initial_attr(init)).ok();
            }
        }
        writeln!(x, "    <ScalarVariable {attrs}>").ok();
        writeln!(x, "      {}", type_element(v)).ok();
        x.push_str("    </ScalarVariable>\n");
    }
    x.push_str("  </ModelVariables>\n");

    x.push_str("  <ModelStructure>\n");
    let outputs: Vec<&Variable> = info.variables.iter().filter(|v| v.causality == Causality::Output).collect();
    if !outputs.is_empty() {
        x.push_str("    <Outputs>\n");
        for v in &outputs {
            let ix = index_of(info, v.vr).unwrap_or(0);
            writeln!(x, r#"      <Unknown index="{ix}" dependencies="{}"/>"#, join(&output_deps(info, v))).ok();
        }
        x.push_str("    </Outputs>\n");
    }
    let mut unknowns: Vec<(usize, &Variable)> = info
        .variables
        .iter()
        .filter(|v| {
            v.causality == Causality::CalculatedParameter
                || (v.causality == Causality::Output
                    && matches!(v.initial, Some(Initial::Approx | Initial::Calculated)))
        })
        .filter_map(|v| index_of(info, v.vr).map(|i| (i, v)))
        .collect();
    unknowns.sort_by_key(|(i, _)| *i);
    if !unknowns.is_empty() {
        x.push_str("    <InitialUnknowns>\n");
        for (ix, v) in unknowns {
            match initial_deps(info, v) {
                None => writeln!(x, r#"      <Unknown index="{ix}"/>"#).ok(),
                Some(d) => writeln!(x, r#"      <Unknown index="{ix}" dependencies="{}"/>"#, join(&d)).ok(),
            };
        }
        x.push_str("    </InitialUnknowns>\n");
    }
    x.push_str("  </ModelStructure>\n");
    x.push_str("</fmiModelDescription>\n");
    x
}

/// documentation/index.html: the variables (from the same table) and the timing semantics.
pub fn documentation_html(info: &ModelInfo) -> String {
    let mut h = String::new();
    let id = esc(info.identifier);
    writeln!(h, "<!DOCTYPE html>\n<html lang=\"en\">\n<head><meta charset=\"utf-8\"><title>{id}</title>").ok();
    h.push_str("<style>body{font-family:sans-serif;max-width:60em;margin:2em auto;line-height:1.4}table{border-collapse:collapse}td,th{border:1px solid #bbb;padding:2px 6px;text-align:left}code{background:#f3f3f3}</style>\n</head>\n<body>\n");
    writeln!(h, "<h1>{id}</h1>\n<p>{}</p>", esc(&info.description)).ok();
    writeln!(h, "<p>FMI 2.0 Co-Simulation, GUID <code>{}</code>.</p>", esc(&guid(info))).ok();
    h.push_str(&info.documentation);
    h.push_str(COMMON_DOC);
    h.push_str("<h2>Variables</h2>\n<table>\n<tr><th>name</th><th>vr</th><th>causality</th><th>type</th><th>unit</th><th>start</th><th>description</th></tr>\n");
    for v in &info.variables {
        let ty = match &v.kind {
            Kind::Enumeration { type_name } => format!("Enumeration ({type_name})"),
            k => k.element().to_string(),
        };
        let unit = match &v.kind {
            Kind::Real { unit: Some(u), .. } => u.to_string(),
            _ => String::new(),
        };
        let start = match (&v.kind, v.start) {
            (Kind::Enumeration { type_name }, Some(Value::Integer(i))) => info
                .enum_types
                .iter()
                .find(|t| t.name == *type_name)
                .and_then(|t| t.items.iter().find(|it| it.value == i))
                .map(|it| format!("{} ({i})", it.name))
                .unwrap_or_else(|| i.to_string()),
            _ => start_text(v).unwrap_or_else(|| "(calculated)".into()),
        };
        writeln!(
            h,
            "<tr><td><code>{}</code></td><td>{}</td><td>{}</td><td>{ty}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            esc(&v.name),
            v.vr,
            causality_attr(v.causality),
            esc(&unit),
            esc(&start),
            esc(&v.description)
        )
        .ok();
    }
    h.push_str("</table>\n");
    if !info.enum_types.is_empty() {
        h.push_str("<h2>Enumerations</h2>\n");
        for t in &info.enum_types {
            writeln!(h, "<h3>{}</h3>\n<p>{}</p>\n<ul>", esc(t.name), esc(t.description)).ok();
            for i in &t.items {
                writeln!(h, "<li><code>{}</code> = {}: {}</li>", esc(i.name), i.value, esc(i.description)).ok();
            }
            h.push_str("</ul>\n");
        }
    }
    h.push_str("</body>\n</html>\n");
    h
}

const COMMON_DOC: &str = r#"<h2>Timing</h2>
<p>This FMU is a discrete block with sample period <code>Ts</code> (a parameter; the default is the
<code>DefaultExperiment</code> step size). <code>fmi2DoStep(t, h)</code> accepts <code>h = Ts</code> or a whole
multiple <code>h = n·Ts</code> (n sub-steps with the inputs held); any other step size is refused with
<code>fmi2Error</code> and a logged reason. <code>t</code> must equal the instance's time
<code>startTime + k·Ts</code> within 10⁻³·Ts (rounding of accumulated communication points is tolerated;
a different point is refused).</p>
<p>The model description declares <code>canHandleVariableCommunicationStepSize="false"</code>: use one
constant communication step, <code>Ts</code> or <code>n·Ts</code>. Changing between whole multiples of
<code>Ts</code> from one step to the next also works, but is not advertised: a master that sees the flag
set may pick any step size (to land on output or event times), and a discrete block must refuse those.</p>
<p>Closed loop with the companion FMU, Gauss-Seidel order at each communication point t<sub>k</sub>:
get plant <code>y</code> → set controller <code>y</code> (and <code>r</code>) → get controller <code>u</code> →
set plant <code>u</code> → <code>fmi2DoStep</code> both. This reproduces the native closed loop sample for sample:
the controller's <code>u(t<sub>k</sub>)</code> depends directly on <code>r(t<sub>k</sub>)</code>, <code>y(t<sub>k</sub>)</code>
(declared in ModelStructure), the plant's <code>y(t<sub>k</sub>)</code> does not depend on
<code>u(t<sub>k</sub>)</code>. A Jacobi master (all outputs read before any input is set) feeds the controller
the previous sample's <code>y</code> and so adds one sample of loop delay.</p>
<h2>Behaviour on misuse</h2>
<p>Every function checks the FMI 2.0 state machine and its arguments (NULL pointers, unknown value
references, a value reference of another type, NaN or infinite values, values outside min/max, setting a
fixed parameter after initialisation, communication point or step size mismatch). A refused call logs the
reason (category <code>logStatusError</code>) and returns <code>fmi2Error</code>; the instance is then in the
error state, from which <code>fmi2SetFMUstate</code>, <code>fmi2Reset</code> or <code>fmi2FreeInstance</code>
lead on. Several instances may live in one process; FMU states can be stored, restored and serialised.</p>
"#;
