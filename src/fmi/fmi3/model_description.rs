//! The FMI 3.0 `modelDescription.xml`, generated (at build time, by
//! `examples/model_description.rs --fmi3`) from the same variable table as the FMI 2.0
//! one: the same names, value references, units, ranges and dependencies, typed
//! (`Float64`, `Int32`, `Boolean`), plus FMI 3.0's `time` and the event indicators as
//! variables. The instantiation token is a hash of the text with the token left out,
//! like the FMI 2.0 GUID.

use super::{Extra, TIME_VALUE_REFERENCE};
use crate::fmi::model_description::{
    Identifier, MODEL_IDENTIFIER, UNITS, UnitDefinition, escape, log_categories, output_knowns,
    range_attributes, unit_definitions,
};
use crate::fmi::variables::{
    BaseType, Causality, STATES, VARIABLES, Var, derivative_dependencies, indicator_dependencies,
    output_dependencies, start_value, value_reference_of,
};
use std::fmt::Write;

/// The instantiation token of this interface (see the module comment). Computed once.
pub fn instantiation_token() -> &'static str {
    static TOKEN: Identifier = Identifier::new();
    TOKEN.get_or_hash(|| model_description_with_token(""))
}

/// The FMI 3.0 `modelDescription.xml`.
pub fn model_description_xml() -> String {
    model_description_with_token(instantiation_token())
}

fn references(vars: &[Var]) -> String {
    let refs: Vec<String> = vars
        .iter()
        .map(|&v| value_reference_of(v).to_string())
        .collect();
    refs.join(" ")
}

/// The declared type of a Float64 with `unit` (and `display`, its display unit).
fn type_name(unit: &str, display: Option<&str>) -> String {
    match display {
        None => format!("Float64.{unit}"),
        Some(d) => format!("Float64.{unit}.{d}"),
    }
}

fn model_description_with_token(token: &str) -> String {
    let mut x = String::new();
    let w = &mut x;
    let _ = writeln!(w, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        w,
        r#"<fmiModelDescription fmiVersion="3.0" modelName="{MODEL_IDENTIFIER}" instantiationToken="{token}" description="Impact and vibration isolator with quasi-zero stiffness and displacement-dependent Coulomb friction; events (stops, stick-slip, friction kinks) located in time" author="QzsIsolator developers" version="{}" generationTool="qzs_isolator (Rust)" variableNamingConvention="flat">"#,
        env!("CARGO_PKG_VERSION")
    );
    let common = r#"modelIdentifier="QzsIsolator" needsExecutionTool="false" canBeInstantiatedOnlyOncePerProcess="false" canGetAndSetFMUState="true" canSerializeFMUState="true" providesDirectionalDerivatives="true" providesAdjointDerivatives="true" providesPerElementDependencies="false""#;
    let _ = writeln!(
        w,
        r#"  <ModelExchange {common} needsCompletedIntegratorStep="true"/>"#
    );
    let _ = writeln!(
        w,
        r#"  <CoSimulation {common} canHandleVariableCommunicationStepSize="true" maxOutputDerivativeOrder="1" hasEventMode="true" providesIntermediateUpdate="true" mightReturnEarlyFromDoStep="true" canReturnEarlyAfterIntermediateUpdate="true"/>"#
    );
    // `time` is in seconds, a unit the FMI 2.0 table does not need.
    let second: UnitDefinition = ("s", [0, 0, 1, 0], None);
    let mut units = UNITS.to_vec();
    units.push(second);
    w.push_str(&unit_definitions(&units));
    // Units and display units through declared types, one per (unit, display unit):
    // FMI 3.0 allows them on the variable too, but rust-fmi's strict schema (0.8) reads
    // them only here, and both forms mean the same.
    let _ = writeln!(w, "  <TypeDefinitions>");
    let mut declared: Vec<(&str, Option<&str>)> = vec![("s", None)];
    for v in &VARIABLES {
        if let Some(unit) = v.unit
            && !declared.contains(&(unit, v.display_unit))
        {
            declared.push((unit, v.display_unit));
        }
    }
    for &(unit, display) in &declared {
        let display_attribute = display
            .map(|d| format!(r#" displayUnit="{d}""#))
            .unwrap_or_default();
        let _ = writeln!(
            w,
            r#"    <Float64Type name="{}" unit="{unit}"{display_attribute}/>"#,
            type_name(unit, display)
        );
    }
    let _ = writeln!(w, "  </TypeDefinitions>");
    w.push_str(&log_categories());
    let _ = writeln!(
        w,
        r#"  <DefaultExperiment startTime="0" stopTime="2" tolerance="1e-8" stepSize="0.001"/>"#
    );
    let _ = writeln!(w, "  <ModelVariables>");
    let _ = writeln!(
        w,
        r#"    <Float64 name="time" valueReference="{TIME_VALUE_REFERENCE}" causality="independent" variability="continuous" declaredType="{}" description="Simulation time"/>"#,
        type_name("s", None)
    );
    for v in &VARIABLES {
        let (variability, initial) = match v.causality {
            Causality::Parameter => ("fixed", Some("exact")),
            Causality::Input => ("continuous", None),
            Causality::Local => ("continuous", Some("calculated")),
            Causality::Output => match v.base_type {
                BaseType::Boolean | BaseType::Integer => ("discrete", Some("calculated")),
                _ => ("continuous", Some("calculated")),
            },
        };
        let element = match v.base_type {
            BaseType::Real => "Float64",
            BaseType::Integer => "Int32",
            BaseType::Boolean => "Boolean",
        };
        let mut a = format!(
            r#"name="{}" valueReference="{}" description="{}" causality="{}" variability="{variability}""#,
            v.name,
            v.value_reference,
            escape(v.description),
            v.causality.as_str()
        );
        if let Some(initial) = initial {
            let _ = write!(a, r#" initial="{initial}""#);
        }
        if let Some(unit) = v.unit {
            let _ = write!(a, r#" declaredType="{}""#, type_name(unit, v.display_unit));
        }
        if v.base_type != BaseType::Boolean {
            a.push_str(&range_attributes(v.var));
        }
        if let Some(start) = start_value(v.var) {
            let _ = write!(a, r#" start="{start}""#);
        }
        if let Some(&(state, _)) = STATES.iter().find(|(_, der)| *der == v.var) {
            let _ = write!(a, r#" derivative="{}""#, value_reference_of(state));
        }
        if STATES.iter().any(|&(state, _)| state == v.var) {
            // Event mode may set a state (a stop snaps v to 0, at the located x).
            a.push_str(r#" reinit="true""#);
        }
        let _ = writeln!(w, "    <{element} {a}/>");
    }
    for extra in Extra::all().skip(1) {
        let _ = writeln!(
            w,
            r#"    <Float64 name="{}" valueReference="{}" causality="local" variability="continuous" initial="calculated" description="Model Exchange event indicator (positive while the discrete state is valid; see the documentation)"/>"#,
            extra.name(),
            extra.value_reference()
        );
    }
    let _ = writeln!(w, "  </ModelVariables>");
    let _ = writeln!(w, "  <ModelStructure>");
    let outputs: Vec<_> = VARIABLES
        .iter()
        .filter(|v| v.causality == Causality::Output)
        .collect();
    for v in &outputs {
        let deps = references(&output_knowns(v.var));
        let _ = writeln!(
            w,
            r#"    <Output valueReference="{}" dependencies="{deps}"/>"#,
            v.value_reference
        );
    }
    for &(_, der) in &STATES {
        let deps = derivative_dependencies(der).expect("a state derivative").0;
        let _ = writeln!(
            w,
            r#"    <ContinuousStateDerivative valueReference="{}" dependencies="{}"/>"#,
            value_reference_of(der),
            references(deps)
        );
    }
    for v in &outputs {
        let _ = writeln!(
            w,
            r#"    <InitialUnknown valueReference="{}" dependencies="{}"/>"#,
            v.value_reference,
            references(output_dependencies(v.var).1)
        );
    }
    for &(_, der) in &STATES {
        let deps = derivative_dependencies(der).expect("a state derivative").1;
        let _ = writeln!(
            w,
            r#"    <InitialUnknown valueReference="{}" dependencies="{}"/>"#,
            value_reference_of(der),
            references(deps)
        );
    }
    for (i, extra) in Extra::all().skip(1).enumerate() {
        let _ = writeln!(
            w,
            r#"    <EventIndicator valueReference="{}" dependencies="{}"/>"#,
            extra.value_reference(),
            references(indicator_dependencies(i))
        );
    }
    let _ = writeln!(w, "  </ModelStructure>");
    let _ = writeln!(w, "</fmiModelDescription>");
    x
}

/// `documentation/index.html` of the FMI 3.0 archive: the FMI 2.0 page (one text of
/// the model, its equations and its variable table) with what differs named for FMI
/// 3.0: the version, the instantiation token, the platform folders, the function that
/// takes the tolerance, and FMI 3.0's extra variables.
pub fn documentation_html() -> String {
    let mut html = crate::fmi::model_description::documentation_html();
    let token = instantiation_token();
    let guid = crate::fmi::model_description::guid();
    for (fmi2, fmi3) in [
        ("An FMI 2.0 model", "An FMI 3.0 model".to_owned()),
        (
            &format!("GUID <code>{guid}</code>"),
            format!("instantiationToken <code>{token}</code>"),
        ),
        ("binaries/linux64/", "binaries/x86_64-linux/".to_owned()),
        ("binaries/win64/", "binaries/x86_64-windows/".to_owned()),
        (
            "binaries/darwin64/QzsIsolator.dylib</code>: macOS, one universal file for x86_64
(macOS 10.12 or newer) and arm64 (macOS 11 or newer); needs only libSystem.",
            "binaries/x86_64-darwin/QzsIsolator.dylib</code>: x86_64 macOS 10.12 or newer; needs
only libSystem."
                .to_owned(),
        ),
        (
            "its arm64 part alone.",
            "arm64 macOS 11 or newer; needs only libSystem.".to_owned(),
        ),
        (
            "fmi2SetupExperiment",
            "fmi3EnterInitializationMode".to_owned(),
        ),
        // FMI 3.0 Co-Simulation has no input derivatives.
        (
            "The inputs are held constant over each communication step, unless the master gives
their time derivatives (<code>fmi2SetRealInputDerivatives</code>, orders 1 and 2): then
they follow their Taylor polynomial over the step, integrated exactly.
<code>fmi2GetRealOutputDerivatives</code>",
            "The inputs are held constant over each communication step.
<code>fmi3GetOutputDerivatives</code>"
                .to_owned(),
        ),
    ] {
        html = html.replace(fmi2, &fmi3);
    }
    let extras = format!(
        "<h2>FMI 3.0</h2>\n<p>Besides the variables below: <code>time</code> (value reference \
         {TIME_VALUE_REFERENCE}, the independent variable) and the Model Exchange event \
         indicators <code>event_indicator_0</code> .. (value references from {}). \
         Co-Simulation has event mode and early return at friction events.</p>\n<h2>Variables</h2>",
        super::FIRST_INDICATOR
    );
    html.replacen("<h2>Variables</h2>", &extras, 1)
}
