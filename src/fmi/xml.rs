//! modelDescription.xml and documentation/index.html, generated from a model's [`ModelInfo`].
//!
//! Element order follows the FMI 2.0 XSD (fmpy validates it): CoSimulation, UnitDefinitions,
//! TypeDefinitions, LogCategories, DefaultExperiment, ModelVariables, ModelStructure (Outputs,
//! InitialUnknowns). The GUID is a hash of the generated text, so any change of the table or of a
//! default changes the GUID and a stale XML cannot instantiate the new binary.

use std::fmt::Write;
use std::io;

use quick_xml::events::{BytesDecl, BytesText, Event};
use quick_xml::Writer;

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

/// Escape text for an HTML attribute or element (the XML itself is escaped by its writer).
pub fn esc(s: &str) -> String {
    quick_xml::escape::escape(s).into_owned()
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

/// The type element of a variable (`<Real unit=… start=…/>` and the like), written to `w`.
fn type_element(w: &mut Writer<Vec<u8>>, v: &Variable) -> io::Result<()> {
    let mut attrs: Vec<(&str, String)> = Vec::new();
    match &v.kind {
        Kind::Real { unit, display_unit, min, max } => {
            attrs.extend(unit.map(|u| ("unit", u.to_string())));
            attrs.extend(display_unit.map(|d| ("displayUnit", d.to_string())));
            attrs.extend(min.map(|m| ("min", num(m))));
            attrs.extend(max.map(|m| ("max", num(m))));
        }
        Kind::Integer { min, max } => {
            attrs.extend(min.map(|m| ("min", m.to_string())));
            attrs.extend(max.map(|m| ("max", m.to_string())));
        }
        Kind::Enumeration { type_name } => attrs.push(("declaredType", type_name.to_string())),
        Kind::Boolean => {}
    }
    attrs.extend(start_text(v).map(|s| ("start", s)));
    w.create_element(v.kind.element()).with_attributes(attrs.iter().map(|(k, v)| (*k, v.as_str()))).write_empty()?;
    Ok(())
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
    let mut w = Writer::new_with_indent(Vec::new(), b' ', 2);
    write_description(&mut w, info, guid).expect("writing XML to memory cannot fail");
    let mut text = String::from_utf8(w.into_inner()).expect("the XML is written from UTF-8 text");
    text.push('\n');
    text
}

fn write_description(w: &mut Writer<Vec<u8>>, info: &ModelInfo, guid: &str) -> io::Result<()> {
    w.write_event(Event::Decl(BytesDecl::new("1.0", Some("UTF-8"), None)))?;
    let version = env!("CARGO_PKG_VERSION");
    let tool = format!("epa {version}");
    w.create_element("fmiModelDescription")
        .with_attributes([
            ("fmiVersion", "2.0"),
            ("modelName", info.identifier),
            ("guid", guid),
            ("description", info.description.as_str()),
            ("version", version),
            ("generationTool", tool.as_str()),
            ("variableNamingConvention", "structured"),
            ("numberOfEventIndicators", "0"),
        ])
        .write_inner_content(|w| {
            // canHandleVariableCommunicationStepSize="false" on purpose (DESIGN.md §4: the step is Ts
            // or a whole multiple): "true" invites masters to choose arbitrary steps, which are
            // refused. That different multiples of Ts also work from step to step is documented, not
            // advertised.
            w.create_element("CoSimulation")
                .with_attributes([
                    ("modelIdentifier", info.identifier),
                    ("canHandleVariableCommunicationStepSize", "false"),
                    ("canInterpolateInputs", "false"),
                    ("maxOutputDerivativeOrder", "0"),
                    ("canRunAsynchronuously", "false"),
                    ("canBeInstantiatedOnlyOncePerProcess", "false"),
                    ("canNotUseMemoryManagementFunctions", "true"),
                    ("canGetAndSetFMUstate", "true"),
                    ("canSerializeFMUstate", "true"),
                    ("providesDirectionalDerivative", "false"),
                ])
                .write_empty()?;
            w.create_element("UnitDefinitions").write_inner_content(units)?;
            if !info.enum_types.is_empty() {
                w.create_element("TypeDefinitions").write_inner_content(|w| enum_types(w, info))?;
            }
            w.create_element("LogCategories").write_inner_content(|w| {
                for (name, desc) in CATEGORIES {
                    w.create_element("Category")
                        .with_attributes([("name", *name), ("description", *desc)])
                        .write_empty()?;
                }
                Ok(())
            })?;
            let de = &info.default_experiment;
            let (start, stop, step) = (num(de.start_time), num(de.stop_time), num(de.step_size));
            w.create_element("DefaultExperiment")
                .with_attributes([("startTime", start.as_str()), ("stopTime", &stop), ("stepSize", &step)])
                .write_empty()?;
            w.create_element("ModelVariables").write_inner_content(|w| variables(w, info))?;
            w.create_element("ModelStructure").write_inner_content(|w| structure(w, info))?;
            Ok(())
        })?;
    Ok(())
}

fn units(w: &mut Writer<Vec<u8>>) -> io::Result<()> {
    for u in UNITS {
        let exponents = [("kg", u.kg), ("m", u.m), ("s", u.s), ("A", u.a), ("rad", u.rad)];
        let base: Vec<(&str, String)> =
            exponents.iter().filter(|(_, e)| *e != 0).map(|(k, e)| (*k, e.to_string())).collect();
        w.create_element("Unit").with_attribute(("name", u.name)).write_inner_content(|w| {
            w.create_element("BaseUnit").with_attributes(base.iter().map(|(k, e)| (*k, e.as_str()))).write_empty()?;
            for (d, f) in u.display {
                w.create_element("DisplayUnit").with_attributes([("name", *d), ("factor", &num(*f))]).write_empty()?;
            }
            Ok(())
        })?;
    }
    Ok(())
}

fn enum_types(w: &mut Writer<Vec<u8>>, info: &ModelInfo) -> io::Result<()> {
    for t in &info.enum_types {
        w.create_element("SimpleType")
            .with_attributes([("name", t.name), ("description", t.description)])
            .write_inner_content(|w| {
                w.create_element("Enumeration").write_inner_content(|w| {
                    for i in &t.items {
                        let value = i.value.to_string();
                        w.create_element("Item")
                            .with_attributes([("name", i.name), ("value", &value), ("description", i.description)])
                            .write_empty()?;
                    }
                    Ok(())
                })?;
                Ok(())
            })?;
    }
    Ok(())
}

fn variables(w: &mut Writer<Vec<u8>>, info: &ModelInfo) -> io::Result<()> {
    for (i, v) in info.variables.iter().enumerate() {
        w.write_event(Event::Comment(BytesText::new(&format!(" {} ", i + 1))))?;
        let (vr, mut attrs) = (v.vr.to_string(), Vec::new());
        attrs.extend([
            ("name", v.name.as_str()),
            ("valueReference", &vr),
            ("description", &v.description),
            ("causality", causality_attr(v.causality)),
            ("variability", variability_attr(v.variability)),
        ]);
        // `initial` is implied (and must be omitted) for inputs.
        if let Some(init) = v.initial.filter(|_| v.causality != Causality::Input) {
            attrs.push(("initial", initial_attr(init)));
        }
        w.create_element("ScalarVariable").with_attributes(attrs).write_inner_content(|w| type_element(w, v))?;
    }
    Ok(())
}

fn structure(w: &mut Writer<Vec<u8>>, info: &ModelInfo) -> io::Result<()> {
    let unknown = |w: &mut Writer<Vec<u8>>, ix: usize, deps: Option<Vec<usize>>| -> io::Result<()> {
        let (ix, deps) = (ix.to_string(), deps.map(|d| join(&d)));
        let mut e = w.create_element("Unknown").with_attribute(("index", ix.as_str()));
        if let Some(d) = &deps {
            e = e.with_attribute(("dependencies", d.as_str()));
        }
        e.write_empty()?;
        Ok(())
    };
    let outputs: Vec<&Variable> = info.variables.iter().filter(|v| v.causality == Causality::Output).collect();
    if !outputs.is_empty() {
        w.create_element("Outputs").write_inner_content(|w| {
            for v in &outputs {
                unknown(w, index_of(info, v.vr).unwrap_or(0), Some(output_deps(info, v)))?;
            }
            Ok(())
        })?;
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
        w.create_element("InitialUnknowns").write_inner_content(|w| {
            for (ix, v) in unknowns {
                unknown(w, ix, initial_deps(info, v))?;
            }
            Ok(())
        })?;
    }
    Ok(())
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
