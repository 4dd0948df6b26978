//! The committed `modelDescription.xml` is the current output of the generator, and,
//! parsed on its own (serde_xml_rs into the structs below), it agrees with the compiled
//! variable table, with `Parameters::default()` and with the contract of SPEC section 2.

use qzs_isolator::Parameters;
use qzs_isolator::fmi::logging::LogCategory;
use qzs_isolator::fmi::model_description::{
    MODEL_IDENTIFIER, guid, guid_of, model_description_xml,
};
use qzs_isolator::fmi::variables::{BaseType, Causality, VARIABLES, Var, output_dependencies};
use serde::Deserialize;
use std::collections::{BTreeMap, BTreeSet};

const REGENERATE: &str = "regenerate it with `cargo run --example model_description > modelDescription.xml` and commit it";

// ---------------------------------------------------------------------------------
// The XML, as serde structs (FMI 2.0 element and attribute names).
// ---------------------------------------------------------------------------------

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ModelDescription {
    #[serde(rename = "fmiVersion")]
    fmi_version: String,
    #[serde(rename = "modelName")]
    model_name: String,
    guid: String,
    description: Option<String>,
    author: Option<String>,
    version: Option<String>,
    copyright: Option<String>,
    license: Option<String>,
    #[serde(rename = "generationTool")]
    generation_tool: Option<String>,
    #[serde(rename = "generationDateAndTime")]
    generation_date_and_time: Option<String>,
    #[serde(rename = "variableNamingConvention")]
    variable_naming_convention: Option<String>,
    #[serde(rename = "numberOfEventIndicators")]
    number_of_event_indicators: Option<u32>,
    #[serde(rename = "ModelExchange")]
    model_exchange: Option<BTreeMap<String, String>>,
    #[serde(rename = "CoSimulation")]
    co_simulation: Option<CoSimulation>,
    #[serde(rename = "UnitDefinitions")]
    unit_definitions: Option<UnitDefinitions>,
    #[serde(rename = "TypeDefinitions")]
    type_definitions: Option<TypeDefinitions>,
    #[serde(rename = "LogCategories")]
    log_categories: Option<LogCategories>,
    #[serde(rename = "DefaultExperiment")]
    default_experiment: Option<DefaultExperiment>,
    #[serde(rename = "ModelVariables")]
    model_variables: ModelVariables,
    #[serde(rename = "ModelStructure")]
    model_structure: ModelStructure,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "camelCase")]
struct CoSimulation {
    model_identifier: String,
    needs_execution_tool: Option<bool>,
    can_handle_variable_communication_step_size: Option<bool>,
    can_interpolate_inputs: Option<bool>,
    max_output_derivative_order: Option<u32>,
    can_run_asynchronuously: Option<bool>,
    can_be_instantiated_only_once_per_process: Option<bool>,
    can_not_use_memory_management_functions: Option<bool>,
    #[serde(rename = "canGetAndSetFMUstate")]
    can_get_and_set_fmu_state: Option<bool>,
    #[serde(rename = "canSerializeFMUstate")]
    can_serialize_fmu_state: Option<bool>,
    provides_directional_derivative: Option<bool>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct UnitDefinitions {
    #[serde(rename = "Unit", default)]
    units: Vec<Unit>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Unit {
    name: String,
    #[serde(rename = "BaseUnit")]
    base_unit: Option<BaseUnit>,
    #[serde(rename = "DisplayUnit", default)]
    display_units: Vec<DisplayUnit>,
}

#[derive(Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
struct BaseUnit {
    kg: Option<i32>,
    m: Option<i32>,
    s: Option<i32>,
    #[serde(rename = "A")]
    a: Option<i32>,
    #[serde(rename = "K")]
    k: Option<i32>,
    mol: Option<i32>,
    cd: Option<i32>,
    rad: Option<i32>,
    factor: Option<f64>,
    offset: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct DisplayUnit {
    name: String,
    factor: Option<f64>,
    offset: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TypeDefinitions {
    #[serde(rename = "SimpleType", default)]
    simple_types: Vec<SimpleType>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(dead_code)] // the schema's fields, parsed to prove there are no others
struct SimpleType {
    name: String,
    description: Option<String>,
    #[serde(rename = "Enumeration")]
    enumeration: Option<EnumerationType>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(dead_code)] // as above
struct EnumerationType {
    quantity: Option<String>,
    #[serde(rename = "Item", default)]
    items: Vec<Item>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(dead_code)] // as above
struct Item {
    name: String,
    value: i32,
    description: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct LogCategories {
    #[serde(rename = "Category", default)]
    categories: Vec<Category>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Category {
    name: String,
    description: Option<String>,
}

/// Kept as text, to check what is written, not just what it parses to.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "camelCase")]
struct DefaultExperiment {
    start_time: Option<String>,
    stop_time: Option<String>,
    tolerance: Option<String>,
    step_size: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ModelVariables {
    #[serde(rename = "ScalarVariable", default)]
    variables: Vec<ScalarVariable>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "camelCase")]
struct ScalarVariable {
    name: String,
    value_reference: u32,
    description: Option<String>,
    causality: Option<String>,
    variability: Option<String>,
    initial: Option<String>,
    can_handle_multiple_set_per_time_instant: Option<bool>,
    #[serde(rename = "Real")]
    real: Option<RealVariable>,
    #[serde(rename = "Integer")]
    integer: Option<TypedVariable>,
    #[serde(rename = "Enumeration")]
    enumeration: Option<TypedVariable>,
    #[serde(rename = "Boolean")]
    boolean: Option<TypedVariable>,
    #[serde(rename = "String")]
    string: Option<TypedVariable>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "camelCase")]
struct RealVariable {
    declared_type: Option<String>,
    quantity: Option<String>,
    unit: Option<String>,
    display_unit: Option<String>,
    relative_quantity: Option<bool>,
    min: Option<String>,
    max: Option<String>,
    nominal: Option<String>,
    unbounded: Option<bool>,
    /// Kept as text: the test parses it back itself.
    start: Option<String>,
    derivative: Option<u32>,
    reinit: Option<bool>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "camelCase")]
#[allow(dead_code)] // declaredType: parsed, and no variable needs one any more
struct TypedVariable {
    declared_type: Option<String>,
    quantity: Option<String>,
    min: Option<String>,
    max: Option<String>,
    start: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ModelStructure {
    #[serde(rename = "Outputs")]
    outputs: Option<UnknownList>,
    #[serde(rename = "Derivatives")]
    derivatives: Option<UnknownList>,
    #[serde(rename = "InitialUnknowns")]
    initial_unknowns: Option<UnknownList>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct UnknownList {
    #[serde(rename = "Unknown", default)]
    unknowns: Vec<Unknown>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "camelCase")]
struct Unknown {
    index: usize,
    dependencies: Option<String>,
    dependencies_kind: Option<String>,
}

impl Unknown {
    fn dependency_indices(&self) -> Vec<usize> {
        self.dependencies
            .as_deref()
            .unwrap_or("")
            .split_whitespace()
            .map(|d| {
                d.parse()
                    .unwrap_or_else(|e| panic!("Unknown {}: dependency {d:?}: {e}", self.index))
            })
            .collect()
    }
}

// ---------------------------------------------------------------------------------
// The contract: SPEC section 2, hard-coded.
// ---------------------------------------------------------------------------------

#[derive(Debug, Clone, Copy, PartialEq)]
enum Start {
    None,
    Real(f64),
    Integer(i32),
    Boolean(bool),
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Kind {
    Real,
    Integer,
    Enumeration,
    Boolean,
}

/// SPEC section 2: name, causality, type, unit (`None` for dimensionless), start.
fn spec_table() -> Vec<(
    &'static str,
    &'static str,
    Kind,
    Option<&'static str>,
    Start,
)> {
    use Kind::{Boolean, Integer, Real};
    use Start::{Integer as I, None as N, Real as R};
    let p = "parameter";
    vec![
        ("m", p, Real, Some("kg"), R(142.85)),
        ("g", p, Real, Some("m/s2"), R(9.82)),
        ("spring_model", p, Integer, None, I(1)),
        ("h", p, Real, Some("N"), R(53500.0)),
        ("k", p, Real, Some("1/m"), R(6.5)),
        // SPEC's unit "1": dimensionless (unit="1" or no unit attribute).
        ("d", p, Real, Some("1"), R(1.74)),
        ("a", p, Real, Some("N"), R(50302.12)),
        ("x0", p, Real, Some("m"), R(0.045)),
        ("l1", p, Real, Some("m"), R(0.60)),
        ("l2", p, Real, Some("m"), R(0.59)),
        ("c1", p, Real, Some("N/m"), R(57900.0)),
        ("c2", p, Real, Some("N/m"), R(6960.0)),
        ("alpha1", p, Real, Some("rad"), R(65f64.to_radians())),
        ("alpha2", p, Real, Some("rad"), R(12f64.to_radians())),
        ("c_lin", p, Real, Some("N/m"), R(31173.0)),
        ("friction_model", p, Integer, None, I(2)),
        (
            "start_in_equilibrium",
            p,
            Boolean,
            None,
            Start::Boolean(false),
        ),
        ("b0", p, Real, Some("N"), R(3366.69)),
        ("x_star", p, Real, Some("m"), R(0.35)),
        ("c_v", p, Real, Some("N.s/m"), R(0.0)),
        ("x_start", p, Real, Some("m"), R(0.0)),
        ("v_start", p, Real, Some("m/s"), R(5.291634914655725)),
        ("m_base", p, Real, Some("kg"), R(0.0)),
        ("end_stops", p, Boolean, None, Start::Boolean(false)),
        ("x_stroke_max", p, Real, Some("m"), R(0.8)),
        ("x_stroke_min", p, Real, Some("m"), R(-0.3)),
        // SPEC: "documented" (src/model/parameters.rs says why these values).
        ("k_stop", p, Real, Some("N/m"), R(1e7)),
        ("c_stop", p, Real, Some("N.s/m"), R(2e4)),
        // The end stops' contact law: Kelvin-Voigt, and Hertz's exponent for the
        // Hunt-Crossley law (src/model/parameters.rs).
        ("stop_law", p, Integer, None, I(1)),
        ("stop_exponent", p, Real, Some("1"), R(1.5)),
        ("a_base", "input", Real, Some("m/s2"), R(0.0)),
        ("F_ext", "input", Real, Some("N"), R(0.0)),
        ("x", "output", Real, Some("m"), N),
        ("v", "output", Real, Some("m/s"), N),
        ("a_body", "output", Real, Some("m/s2"), N),
        ("F_spring", "output", Real, Some("N"), N),
        ("F_friction", "output", Real, Some("N"), N),
        ("F_base", "output", Real, Some("N"), N),
        ("E_dissipated", "output", Real, Some("J"), N),
        ("x_max", "output", Real, Some("m"), N),
        ("x_min", "output", Real, Some("m"), N),
        ("a_body_peak", "output", Real, Some("m/s2"), N),
        ("a_body_max", "output", Real, Some("m/s2"), N),
        ("a_body_min", "output", Real, Some("m/s2"), N),
        ("F_base_max", "output", Real, Some("N"), N),
        ("F_base_min", "output", Real, Some("N"), N),
        ("stuck", "output", Boolean, None, N),
        ("sliding", "output", Integer, None, N),
        ("x_base", "output", Real, Some("m"), N),
        ("v_base", "output", Real, Some("m/s"), N),
        ("stop_contacts", "output", Integer, None, N),
        ("stroke_margin", "output", Real, Some("m"), N),
        ("in_valid_range", "output", Boolean, None, N),
        ("t_left_valid_range", "output", Real, Some("s"), N),
        // The residual motion outputs (SPEC leaves its names open).
        ("t_last_stick", "output", Real, Some("s"), N),
        ("residual_amplitude", "output", Real, Some("m"), N),
        ("x_offset", "output", Real, Some("m"), N),
        ("der(x)", "local", Real, Some("m/s"), N),
        ("der(v)", "local", Real, Some("m/s2"), N),
        ("der(E_dissipated)", "local", Real, Some("W"), N),
        ("der(x_base)", "local", Real, Some("m/s"), N),
        ("der(v_base)", "local", Real, Some("m/s2"), N),
    ]
}

/// A unit: name, SI base-unit exponents (kg, m, s, rad), display unit and its factor.
type UnitRow = (&'static str, [i32; 4], Option<(&'static str, f64)>);

/// The units the variables need.
fn expected_units() -> Vec<UnitRow> {
    vec![
        ("kg", [1, 0, 0, 0], None),
        ("m", [0, 1, 0, 0], None),
        ("m/s", [0, 1, -1, 0], None),
        ("m/s2", [0, 1, -2, 0], None),
        ("s", [0, 0, 1, 0], None),
        ("N", [1, 1, -2, 0], None),
        ("N/m", [1, 0, -2, 0], None),
        ("N.s/m", [1, 0, -1, 0], None),
        ("J", [1, 2, -2, 0], None),
        ("W", [1, 2, -3, 0], None),
        ("1/m", [0, -1, 0, 0], None),
        (
            "rad",
            [0, 0, 0, 1],
            Some(("deg", 180.0 / std::f64::consts::PI)),
        ),
    ]
}

/// FMI 2.0 allows a dimensionless quantity either without a unit or with unit "1"
/// (a Unit whose BaseUnit has no exponents); the two mean the same.
const DIMENSIONLESS: &str = "1";

fn dimensionless_as_none(unit: Option<&str>) -> Option<&str> {
    unit.filter(|u| *u != DIMENSIONLESS)
}

/// The defaults of every Real parameter, by name, straight from `Parameters::default()`.
fn default_reals() -> BTreeMap<&'static str, f64> {
    let p = Parameters::default();
    BTreeMap::from([
        ("m", p.m),
        ("g", p.g),
        ("h", p.h),
        ("k", p.k),
        ("d", p.d),
        ("a", p.a),
        ("x0", p.x0),
        ("l1", p.l1),
        ("l2", p.l2),
        ("c1", p.c1),
        ("c2", p.c2),
        ("alpha1", p.alpha1),
        ("alpha2", p.alpha2),
        ("c_lin", p.c_lin),
        ("b0", p.b0),
        ("x_star", p.x_star),
        ("c_v", p.c_v),
        ("x_start", p.x_start),
        ("v_start", p.v_start),
        ("m_base", p.m_base),
        ("x_stroke_max", p.x_stroke_max),
        ("x_stroke_min", p.x_stroke_min),
        ("k_stop", p.k_stop),
        ("c_stop", p.c_stop),
        ("stop_exponent", p.stop_exponent),
    ])
}

fn default_enumerations() -> BTreeMap<&'static str, i32> {
    let p = Parameters::default();
    BTreeMap::from([
        ("spring_model", p.spring_model as i32),
        ("friction_model", p.friction_model as i32),
        ("stop_law", p.stop_law as i32),
    ])
}

// ---------------------------------------------------------------------------------
// Helpers.
// ---------------------------------------------------------------------------------

fn committed_xml() -> String {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/modelDescription.xml");
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("read {path}: {e}; {REGENERATE}"))
}

fn parsed() -> ModelDescription {
    serde_xml_rs::from_str(&committed_xml())
        .unwrap_or_else(|e| panic!("modelDescription.xml does not parse: {e}"))
}

fn variable<'a>(md: &'a ModelDescription, name: &str) -> &'a ScalarVariable {
    md.model_variables
        .variables
        .iter()
        .find(|v| v.name == name)
        .unwrap_or_else(|| panic!("no variable {name:?} in modelDescription.xml"))
}

/// 1-based index (as `ModelStructure` counts) of a table variable.
fn index_of(var: Var) -> usize {
    VARIABLES.iter().position(|v| v.var == var).unwrap() + 1
}

fn parse_f64(text: &str, what: &str) -> f64 {
    text.parse()
        .unwrap_or_else(|e| panic!("{what}: {text:?} is not a number: {e}"))
}

fn kind_of(v: &ScalarVariable) -> Kind {
    let present = [
        v.real.is_some(),
        v.integer.is_some(),
        v.enumeration.is_some(),
        v.boolean.is_some(),
        v.string.is_some(),
    ];
    assert_eq!(
        present.iter().filter(|p| **p).count(),
        1,
        "{}: exactly one type element expected",
        v.name
    );
    if v.real.is_some() {
        Kind::Real
    } else if v.integer.is_some() {
        Kind::Integer
    } else if v.enumeration.is_some() {
        Kind::Enumeration
    } else if v.boolean.is_some() {
        Kind::Boolean
    } else {
        panic!("{}: neither Real, Integer, Enumeration nor Boolean", v.name)
    }
}

fn start_text(v: &ScalarVariable) -> Option<&str> {
    v.real
        .as_ref()
        .and_then(|r| r.start.as_deref())
        .or(v.enumeration.as_ref().and_then(|e| e.start.as_deref()))
        .or(v.integer.as_ref().and_then(|i| i.start.as_deref()))
        .or(v.boolean.as_ref().and_then(|b| b.start.as_deref()))
}

fn unit_of(v: &ScalarVariable) -> Option<&str> {
    v.real.as_ref().and_then(|r| r.unit.as_deref())
}

fn display_unit_of(v: &ScalarVariable) -> Option<&str> {
    v.real.as_ref().and_then(|r| r.display_unit.as_deref())
}

// ---------------------------------------------------------------------------------
// Tests.
// ---------------------------------------------------------------------------------

#[test]
fn committed_model_description_is_current() {
    let committed = committed_xml();
    let generated = model_description_xml();
    if committed != generated {
        let first = committed
            .lines()
            .zip(generated.lines())
            .enumerate()
            .find(|(_, (a, b))| a != b);
        let detail = match first {
            Some((i, (a, b))) => {
                format!(
                    "first difference at line {}:\n  committed: {a}\n  generated: {b}",
                    i + 1
                )
            }
            None => format!(
                "committed has {} bytes / {} lines, generated {} bytes / {} lines",
                committed.len(),
                committed.lines().count(),
                generated.len(),
                generated.lines().count()
            ),
        };
        panic!(
            "modelDescription.xml is not the generator's current output; {REGENERATE}.\n{detail}"
        );
    }
}

#[test]
fn root_element_is_fmi_2_without_xsi_namespace() {
    let xml = committed_xml();
    assert!(
        xml.starts_with("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<fmiModelDescription "),
        "XML declaration and root element expected at the top"
    );
    let root_start = xml.find("<fmiModelDescription").unwrap();
    let root_tag = &xml[root_start..root_start + xml[root_start..].find('>').unwrap()];
    // rust-fmi's schema (hard-xml, strict(unknown_attribute)) rejects it.
    assert!(
        !root_tag.contains("xmlns:xsi") && !root_tag.contains("xsi:"),
        "root element must not carry xmlns:xsi / xsi: attributes: {root_tag}"
    );
    assert!(!xml.contains("xmlns"), "no namespace declarations at all");
    // Also legal FMI 2.0 but refused by rust-fmi 0.8 (strict ScalarVariable): the
    // ModelExchange-only canHandleMultipleSetPerTimeInstant and <Annotations> children
    // (the latter excluded by deny_unknown_fields on ScalarVariable).
    assert!(
        parsed()
            .model_variables
            .variables
            .iter()
            .all(|v| v.can_handle_multiple_set_per_time_instant.is_none()),
        "no canHandleMultipleSetPerTimeInstant"
    );

    let md = parsed();
    assert_eq!(md.fmi_version, "2.0");
    assert_eq!(md.model_name, MODEL_IDENTIFIER);
    assert_eq!(md.guid, guid());
    let g = md.guid.trim_start_matches('{').trim_end_matches('}');
    let groups: Vec<usize> = g.split('-').map(str::len).collect();
    assert!(
        md.guid.starts_with('{')
            && md.guid.ends_with('}')
            && groups == [8, 4, 4, 4, 12]
            && g.chars().all(|c| c == '-' || c.is_ascii_hexdigit()),
        "GUID {:?} is not {{8-4-4-4-12}} hex",
        md.guid
    );
    assert!(md.description.as_deref().is_some_and(|d| !d.is_empty()));
    assert!(md.author.as_deref().is_some_and(|a| !a.is_empty()));
    assert!(md.generation_tool.as_deref().is_some_and(|a| !a.is_empty()));
    assert_eq!(md.version.as_deref(), Some(env!("CARGO_PKG_VERSION")));
    assert_eq!(md.variable_naming_convention.as_deref(), Some("flat"));
    // Model Exchange's indicators: stop, breakaway, the two kinks, the jerk's sign,
    // the two stroke limits, the valid range, the end stop's separation.
    assert_eq!(md.number_of_event_indicators, Some(9));
    let me = md
        .model_exchange
        .as_ref()
        .expect("ModelExchange and CoSimulation");
    assert_eq!(
        me.get("modelIdentifier").map(String::as_str),
        Some(MODEL_IDENTIFIER)
    );
    assert_eq!(
        me.get("providesDirectionalDerivative").map(String::as_str),
        Some("true")
    );
    assert_eq!(
        me.get("completedIntegratorStepNotNeeded")
            .map(String::as_str),
        Some("false")
    );
    assert!(md.copyright.is_none() && md.license.is_none());
    assert!(
        md.generation_date_and_time.is_none(),
        "keep the file reproducible"
    );
}

#[test]
fn co_simulation_capabilities_of_spec_section_2() {
    let md = parsed();
    let cs = md.co_simulation.expect("CoSimulation element");
    assert_eq!(cs.model_identifier, "QzsIsolator");
    assert_eq!(cs.model_identifier, MODEL_IDENTIFIER);
    assert_eq!(cs.can_handle_variable_communication_step_size, Some(true));
    assert_eq!(cs.can_get_and_set_fmu_state, Some(true));
    assert_eq!(cs.can_serialize_fmu_state, Some(true));
    assert_eq!(cs.can_not_use_memory_management_functions, Some(true));
    assert_eq!(cs.needs_execution_tool, Some(false));
    assert_eq!(cs.can_be_instantiated_only_once_per_process, Some(false));
    // Inputs follow their Taylor polynomial over a step; outputs have first derivatives.
    assert_eq!(cs.can_interpolate_inputs, Some(true));
    assert_eq!(cs.max_output_derivative_order, Some(1));
    // Not offered: declared false (or left at the default).
    assert_ne!(cs.can_run_asynchronuously, Some(true));
    // The exact interface Jacobian (SPEC 2.3), in both interfaces.
    assert_eq!(cs.provides_directional_derivative, Some(true));
}

#[test]
fn default_experiment_is_the_papers() {
    let md = parsed();
    let de = md.default_experiment.expect("DefaultExperiment element");
    let get = |v: &Option<String>, what: &str| {
        parse_f64(
            v.as_deref()
                .unwrap_or_else(|| panic!("DefaultExperiment has no {what}")),
            what,
        )
    };
    assert_eq!(get(&de.start_time, "startTime"), 0.0);
    assert_eq!(get(&de.stop_time, "stopTime"), 2.0);
    assert_eq!(get(&de.step_size, "stepSize"), 0.001);
    assert_eq!(get(&de.tolerance, "tolerance"), 1e-8);
}

#[test]
fn every_unit_is_defined_with_its_si_dimensions() {
    let md = parsed();
    let defs = md.unit_definitions.expect("UnitDefinitions element");
    let mut defined: BTreeMap<&str, &Unit> = BTreeMap::new();
    for u in &defs.units {
        assert!(
            defined.insert(&u.name, u).is_none(),
            "unit {} defined twice",
            u.name
        );
    }
    let mut expected = expected_units();
    if defined.contains_key(DIMENSIONLESS) {
        expected.push((DIMENSIONLESS, [0, 0, 0, 0], None));
    }
    assert_eq!(
        defined.keys().copied().collect::<BTreeSet<_>>(),
        expected.iter().map(|u| u.0).collect::<BTreeSet<_>>(),
        "defined units"
    );
    let empty = BaseUnit::default();
    for (name, [kg, m, s, rad], display) in expected {
        let u = defined[name];
        let nz = |e: i32| (e != 0).then_some(e);
        assert_eq!(
            u.base_unit
                .as_ref()
                .or((name == DIMENSIONLESS).then_some(&empty)),
            Some(&BaseUnit {
                kg: nz(kg),
                m: nz(m),
                s: nz(s),
                rad: nz(rad),
                ..Default::default()
            }),
            "BaseUnit of {name}"
        );
        match display {
            None => assert!(u.display_units.is_empty(), "{name}: no display unit"),
            Some((d, factor)) => {
                assert_eq!(u.display_units.len(), 1, "{name}: one display unit");
                let du = &u.display_units[0];
                assert_eq!(du.name, d);
                let f = du.factor.expect("display unit factor");
                assert!((f - factor).abs() <= 1e-15 * factor, "{d}: factor {f}");
                assert_eq!(du.offset.unwrap_or(0.0), 0.0);
            }
        }
    }
    // Every unit and display unit a variable uses is defined.
    for v in &md.model_variables.variables {
        if let Some(unit) = unit_of(v) {
            let u = defined
                .get(unit)
                .unwrap_or_else(|| panic!("{}: unit {unit:?} is not defined", v.name));
            if let Some(d) = display_unit_of(v) {
                assert!(
                    u.display_units.iter().any(|du| du.name == d),
                    "{}: display unit {d:?} is not defined under {unit:?}",
                    v.name
                );
            }
        } else {
            assert!(
                display_unit_of(v).is_none(),
                "{}: display unit without unit",
                v.name
            );
        }
    }
    // ... and every defined unit is used.
    for name in defined.keys() {
        assert!(
            md.model_variables
                .variables
                .iter()
                .any(|v| unit_of(v) == Some(*name)),
            "unit {name} is defined but unused"
        );
    }
}

#[test]
fn every_range_checked_parameter_declares_its_range() {
    // SPEC 2.2: min/max in the XML, from the table Parameters::validate checks, so a
    // tool shows the range the FMU enforces. A strict bound (m > 0) is declared as
    // its limit; the value at the limit itself is refused by the FMU.
    let md = parsed();
    let mut declared = 0;
    for (name, range, _) in qzs_isolator::model::parameters::RANGES {
        let v = variable(&md, name);
        let r = v.real.as_ref().expect(name);
        let min = r.min.as_deref().map(|t| parse_f64(t, name));
        let max = r.max.as_deref().map(|t| parse_f64(t, name));
        assert_eq!(min, range.min, "{name}: min");
        assert_eq!(max, range.max, "{name}: max");
        declared += usize::from(min.is_some() || max.is_some());
        // The bound really is the one enforced: just past it is refused.
        if let Some(lo) = range.min {
            let mut p = Parameters::default();
            let field = qzs_isolator::fmi::variables::real_parameter(
                &mut p,
                VARIABLES.iter().find(|t| t.name == name).unwrap().var,
            )
            .unwrap();
            *field = lo - 1e-9;
            assert!(p.validate().is_err(), "{name} below min accepted");
        }
    }
    assert!(
        declared >= 10,
        "{declared} Real parameters with a declared range"
    );
    // The model choices: Integers with min/max (libcosim ignores Enumerations).
    for (name, lo, hi, start) in [
        ("spring_model", "1", "3", "1"),
        ("friction_model", "0", "2", "2"),
    ] {
        let v = variable(&md, name);
        let i = v
            .integer
            .as_ref()
            .unwrap_or_else(|| panic!("{name} is an Integer"));
        assert_eq!(
            (i.min.as_deref(), i.max.as_deref(), i.start.as_deref()),
            (Some(lo), Some(hi), Some(start)),
            "{name}"
        );
        assert!(
            v.description.as_deref().is_some_and(|d| d.contains("1 ")),
            "{name}: values listed"
        );
    }
    assert!(
        md.type_definitions
            .as_ref()
            .is_none_or(|t| t.simple_types.is_empty()),
        "no Enumeration types left"
    );
}

#[test]
fn variables_agree_with_the_compiled_table() {
    let md = parsed();
    let xml = &md.model_variables.variables;
    assert_eq!(
        xml.iter().map(|v| v.name.as_str()).collect::<Vec<_>>(),
        VARIABLES.iter().map(|v| v.name).collect::<Vec<_>>(),
        "names, in table order (the order gives ModelStructure's indices)"
    );
    let mut references = BTreeSet::new();
    for (x, t) in xml.iter().zip(&VARIABLES) {
        let n = t.name;
        assert_eq!(x.value_reference, t.value_reference, "{n}: valueReference");
        assert!(
            references.insert((kind_of(x) == Kind::Real, x.value_reference)),
            "{n}: valueReference {} used twice for one base type",
            x.value_reference
        );
        assert_eq!(
            x.causality.as_deref(),
            Some(t.causality.as_str()),
            "{n}: causality"
        );
        assert_eq!(
            x.description.as_deref(),
            Some(t.description),
            "{n}: description"
        );
        assert!(!t.description.trim().is_empty(), "{n}: empty description");
        let (variability, initial) = match (t.causality, t.base_type) {
            (Causality::Parameter, _) => ("fixed", Some("exact")),
            (Causality::Input, _) => ("continuous", None),
            (Causality::Local, _) => ("continuous", Some("calculated")),
            (Causality::Output, BaseType::Boolean | BaseType::Integer) => {
                ("discrete", Some("calculated"))
            }
            (Causality::Output, _) => ("continuous", Some("calculated")),
        };
        assert_eq!(
            x.variability.as_deref(),
            Some(variability),
            "{n}: variability"
        );
        assert_eq!(x.initial.as_deref(), initial, "{n}: initial");
        match t.base_type {
            BaseType::Real => {
                assert_eq!(kind_of(x), Kind::Real, "{n}: type");
                let r = x.real.as_ref().unwrap();
                assert_eq!(r.unit.as_deref(), t.unit, "{n}: unit");
                assert_eq!(
                    r.display_unit.as_deref(),
                    t.display_unit,
                    "{n}: displayUnit"
                );
                assert!(r.declared_type.is_none());
                let state = qzs_isolator::fmi::variables::STATES
                    .iter()
                    .find(|&&(_, der)| der == t.var)
                    .map(|&(state, _)| index_of(state) as u32);
                assert_eq!(r.derivative, state, "{n}: derivative");
            }
            BaseType::Integer => {
                assert_eq!(kind_of(x), Kind::Integer, "{n}: type");
                assert!(t.unit.is_none());
            }
            BaseType::Boolean => {
                assert_eq!(kind_of(x), Kind::Boolean, "{n}: type");
                assert!(t.unit.is_none());
            }
        }
        // Outputs and the derivatives are calculated: no start value.
        if matches!(t.causality, Causality::Output | Causality::Local) {
            assert_eq!(start_text(x), None, "{n}: an output has no start");
        } else {
            assert!(start_text(x).is_some(), "{n}: start value required");
        }
    }
}

#[test]
fn start_values_are_exactly_the_defaults() {
    let md = parsed();
    let reals = default_reals();
    let enumerations = default_enumerations();
    let mut seen = 0;
    for v in &md.model_variables.variables {
        let n = v.name.as_str();
        if let Some(&default) = reals.get(n) {
            let text = v.real.as_ref().and_then(|r| r.start.as_deref()).expect(n);
            let start = parse_f64(text, n);
            assert_eq!(
                start.to_bits(),
                default.to_bits(),
                "{n}: start {text:?} reads back as {start:e}, default is {default:e}"
            );
            seen += 1;
        } else if let Some(&default) = enumerations.get(n) {
            let text = v
                .integer
                .as_ref()
                .and_then(|e| e.start.as_deref())
                .expect(n);
            assert_eq!(
                text.parse::<i32>().ok(),
                Some(default),
                "{n}: start {text:?}"
            );
            seen += 1;
        } else if matches!(n, "a_base" | "F_ext") {
            let text = v.real.as_ref().and_then(|r| r.start.as_deref()).expect(n);
            assert_eq!(parse_f64(text, n).to_bits(), 0f64.to_bits(), "{n}: start");
        } else if matches!(n, "start_in_equilibrium" | "end_stops") {
            let text = v.boolean.as_ref().and_then(|b| b.start.as_deref());
            assert_eq!(text, Some("false"), "{n}: start");
            seen += 1;
        } else {
            assert!(
                matches!(v.causality.as_deref(), Some("output" | "local")),
                "{n}: unexpected parameter"
            );
        }
    }
    assert_eq!(
        seen,
        reals.len() + enumerations.len() + 2,
        "every parameter has a start"
    );
}

#[test]
fn spec_section_2_table_is_matched() {
    let md = parsed();
    let spec = spec_table();
    assert_eq!(
        md.model_variables
            .variables
            .iter()
            .map(|v| v.name.as_str())
            .collect::<BTreeSet<_>>(),
        spec.iter().map(|s| s.0).collect::<BTreeSet<_>>(),
        "the variables are exactly SPEC's"
    );
    for (name, causality, kind, unit, start) in spec {
        let v = variable(&md, name);
        assert_eq!(v.causality.as_deref(), Some(causality), "{name}: causality");
        assert_eq!(kind_of(v), kind, "{name}: type");
        assert_eq!(
            dimensionless_as_none(unit_of(v)),
            dimensionless_as_none(unit),
            "{name}: unit"
        );
        if matches!(name, "alpha1" | "alpha2") {
            assert_eq!(display_unit_of(v), Some("deg"), "{name}: displayUnit");
        } else {
            assert_eq!(display_unit_of(v), None, "{name}: displayUnit");
        }
        let text = start_text(v);
        match start {
            Start::None => assert_eq!(text, None, "{name}: no start"),
            Start::Boolean(b) => assert_eq!(text, Some(if b { "true" } else { "false" }), "{name}"),
            Start::Integer(i) => {
                assert_eq!(text.and_then(|t| t.parse().ok()), Some(i), "{name}: start");
            }
            Start::Real(r) => {
                let got = parse_f64(text.expect(name), name);
                if matches!(name, "alpha1" | "alpha2") {
                    // "65 deg", "12 deg": to the last bits of the conversion.
                    assert!(
                        (got - r).abs() <= 4.0 * f64::EPSILON * r,
                        "{name}: {got} vs {r}"
                    );
                } else {
                    assert_eq!(got, r, "{name}: start");
                }
            }
        }
    }
    // v_start: 2000 J into 142.85 kg.
    let v_start = parse_f64(start_text(variable(&md, "v_start")).unwrap(), "v_start");
    let from_energy = (2.0 * 2000.0 / 142.85f64).sqrt();
    assert!((v_start - from_energy).abs() <= 4.0 * f64::EPSILON * from_energy);
}

#[test]
fn model_structure_lists_every_output_with_its_dependencies() {
    let md = parsed();
    let vars = &md.model_variables.variables;
    let outputs: Vec<usize> = vars
        .iter()
        .enumerate()
        .filter(|(_, v)| v.causality.as_deref() == Some("output"))
        .map(|(i, _)| i + 1)
        .collect();
    assert_eq!(outputs.len(), 25);
    let ms = &md.model_structure;
    // Model Exchange: the derivatives of x, v, E_dissipated, x_base, v_base with their
    // true dependencies.
    let index_of_name = |n: &str| vars.iter().position(|v| v.name == n).unwrap() + 1;
    let derivatives = ms.derivatives.as_ref().expect("Derivatives");
    let expected: Vec<(usize, Vec<usize>)> = vec![
        (index_of_name("der(x)"), vec![index_of_name("v")]),
        (
            index_of_name("der(v)"),
            vec![
                index_of_name("x"),
                index_of_name("v"),
                index_of_name("a_base"),
                index_of_name("F_ext"),
            ],
        ),
        (
            index_of_name("der(E_dissipated)"),
            vec![index_of_name("x"), index_of_name("v")],
        ),
        (index_of_name("der(x_base)"), vec![index_of_name("v_base")]),
        (
            index_of_name("der(v_base)"),
            vec![
                index_of_name("x"),
                index_of_name("v"),
                index_of_name("a_base"),
                index_of_name("F_ext"),
            ],
        ),
    ];
    let got: Vec<(usize, Vec<usize>)> = derivatives
        .unknowns
        .iter()
        .map(|u| (u.index, u.dependency_indices()))
        .collect();
    assert_eq!(got, expected, "Derivatives");
    let derivative_indices: Vec<usize> = expected.iter().map(|e| e.0).collect();
    let listed = |l: &Option<UnknownList>, what: &str| -> Vec<usize> {
        l.as_ref()
            .unwrap_or_else(|| panic!("ModelStructure has no {what}"))
            .unknowns
            .iter()
            .map(|u| u.index)
            .collect()
    };
    assert_eq!(listed(&ms.outputs, "Outputs"), outputs, "Outputs");
    // InitialUnknowns: the outputs and the state derivatives (fmpy's validation asks
    // for exactly these), in index order.
    let initial: Vec<usize> = outputs.iter().chain(&derivative_indices).copied().collect();
    assert_eq!(
        listed(&ms.initial_unknowns, "InitialUnknowns"),
        initial,
        "InitialUnknowns"
    );

    let causality = |i: usize| vars[i - 1].causality.as_deref().unwrap_or("local");
    let index_by_name = |n: &str| vars.iter().position(|v| v.name == n).unwrap() + 1;
    let inputs = vec![index_by_name("a_base"), index_by_name("F_ext")];
    let states: Vec<usize> = qzs_isolator::fmi::variables::STATES
        .iter()
        .map(|&(state, _)| index_of(state))
        .collect();
    for u in &ms.outputs.as_ref().unwrap().unknowns {
        let deps = u.dependency_indices();
        assert!(u.dependencies_kind.is_none());
        // The knowns after initialization: the inputs and the continuous states.
        assert!(
            deps.iter()
                .all(|d| inputs.contains(d) || states.contains(d)),
            "Outputs {}: {deps:?}",
            u.index
        );
        let table = &VARIABLES[u.index - 1];
        let (direct, _) = output_dependencies(table.var);
        let mut expected: Vec<usize> = if direct { inputs.clone() } else { vec![] };
        expected.extend(
            qzs_isolator::fmi::variables::output_state_dependencies(table.var)
                .iter()
                .map(|&v| index_of(v)),
        );
        expected.sort_unstable();
        assert_eq!(deps, expected, "{}", table.name);
    }
    for u in &ms.initial_unknowns.as_ref().unwrap().unknowns {
        let deps = u.dependency_indices();
        assert!(u.dependencies_kind.is_none());
        let mut sorted = deps.clone();
        sorted.sort_unstable();
        sorted.dedup();
        assert_eq!(
            sorted, deps,
            "InitialUnknowns {}: ascending, no duplicates",
            u.index
        );
        for &d in &deps {
            assert!((1..=vars.len()).contains(&d), "index {d} out of range");
            // Knowns at initialization: parameters (initial exact) and inputs.
            assert!(
                matches!(causality(d), "parameter" | "input"),
                "InitialUnknowns {}: depends on {} ({})",
                u.index,
                vars[d - 1].name,
                causality(d)
            );
        }
        let table = &VARIABLES[u.index - 1];
        let on = match qzs_isolator::fmi::variables::derivative_dependencies(table.var) {
            Some((_, initial)) => initial,
            None => output_dependencies(table.var).1,
        };
        let mut expected: Vec<usize> = on.iter().map(|&v| index_of(v)).collect();
        expected.sort_unstable();
        assert_eq!(deps, expected, "InitialUnknowns of {}", table.name);
    }
    // Physics: the states and the spring force have no direct feedthrough from the inputs;
    // x and v start from x_start and v_start.
    let outputs_of = |name: &str| {
        ms.outputs
            .as_ref()
            .unwrap()
            .unknowns
            .iter()
            .find(|u| u.index == index_by_name(name))
            .unwrap()
            .dependency_indices()
    };
    let initial_of = |name: &str| {
        ms.initial_unknowns
            .as_ref()
            .unwrap()
            .unknowns
            .iter()
            .find(|u| u.index == index_by_name(name))
            .unwrap()
            .dependency_indices()
    };
    for name in [
        "x",
        "v",
        "F_spring",
        "E_dissipated",
        "x_max",
        "x_min",
        "x_base",
        "v_base",
    ] {
        assert!(
            outputs_of(name).iter().all(|d| !inputs.contains(d)),
            "{name}: no direct feedthrough"
        );
    }
    assert_eq!(outputs_of("x"), vec![index_by_name("x")]);
    assert_eq!(outputs_of("x_base"), vec![index_by_name("x_base")]);
    assert!(initial_of("x").contains(&index_by_name("x_start")));
    assert!(initial_of("v").contains(&index_by_name("v_start")));
    assert!(initial_of("F_spring").contains(&index_by_name("x_start")));
}

#[test]
fn log_categories_are_declared_with_descriptions() {
    let md = parsed();
    let cats = md.log_categories.expect("LogCategories element").categories;
    assert_eq!(
        cats.iter()
            .map(|c| (c.name.as_str(), c.description.as_deref().unwrap_or("")))
            .collect::<Vec<_>>(),
        LogCategory::ALL
            .iter()
            .map(|c| (c.name(), c.description()))
            .collect::<Vec<_>>()
    );
    let names: BTreeSet<&str> = cats.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(names.len(), cats.len(), "unique names");
    assert!(
        cats.iter()
            .all(|c| c.description.as_deref().is_some_and(|d| !d.is_empty()))
    );
    // The standard status categories (FMI 2.0 section 2.1.5) are among them.
    for standard in ["logStatusWarning", "logStatusError", "logStatusFatal"] {
        assert!(names.contains(standard), "{standard}");
    }
}

#[test]
fn every_variable_has_a_description() {
    for v in &parsed().model_variables.variables {
        assert!(
            v.description
                .as_deref()
                .is_some_and(|d| !d.trim().is_empty()),
            "{} has no description",
            v.name
        );
    }
}

#[test]
fn optional_attributes_are_consistent() {
    let md = parsed();
    let types: BTreeSet<String> = md
        .type_definitions
        .iter()
        .flat_map(|t| t.simple_types.iter().map(|s| s.name.clone()))
        .collect();
    let number = |t: &Option<String>, what: &str| t.as_deref().map(|t| parse_f64(t, what));
    for v in &md.model_variables.variables {
        let n = v.name.as_str();
        if let Some(r) = &v.real {
            // Only the state derivatives name a state; no state is reinitialized
            // by an event except through fmi2NewDiscreteStates' flag.
            assert_eq!(r.derivative.is_some(), n.starts_with("der("), "{n}");
            assert!(r.reinit.is_none(), "{n}");
            assert!(
                r.declared_type.as_ref().is_none_or(|t| types.contains(t)),
                "{n}"
            );
            assert!(r.quantity.as_ref().is_none_or(|q| !q.is_empty()), "{n}");
            assert_ne!(r.relative_quantity, Some(true), "{n}: no offset units here");
            assert_ne!(r.unbounded, Some(true), "{n}");
            let (min, max) = (number(&r.min, n), number(&r.max, n));
            let start = number(&r.start, n);
            let nominal = number(&r.nominal, n);
            if let (Some(lo), Some(hi)) = (min, max) {
                assert!(lo <= hi, "{n}: min > max");
            }
            for value in [start, nominal].into_iter().flatten() {
                assert!(min.is_none_or(|lo| lo <= value), "{n}: {value} < min");
                assert!(max.is_none_or(|hi| value <= hi), "{n}: {value} > max");
            }
            assert!(nominal.is_none_or(|x| x > 0.0), "{n}: nominal must be > 0");
        }
        for t in [&v.enumeration, &v.boolean, &v.integer, &v.string]
            .into_iter()
            .flatten()
        {
            assert!(t.quantity.as_ref().is_none_or(|q| !q.is_empty()), "{n}");
            let start = if v.boolean.is_some() {
                assert!(
                    t.start
                        .as_deref()
                        .is_none_or(|s| s == "true" || s == "false"),
                    "{n}: a Boolean start is true or false"
                );
                None
            } else {
                number(&t.start, n)
            };
            let (min, max) = (number(&t.min, n), number(&t.max, n));
            for value in start.into_iter() {
                assert!(min.is_none_or(|lo| lo <= value), "{n}: {value} < min");
                assert!(max.is_none_or(|hi| value <= hi), "{n}: {value} > max");
            }
        }
    }
    for t in md.type_definitions.iter().flat_map(|t| &t.simple_types) {
        if let Some(e) = &t.enumeration {
            assert!(e.quantity.as_ref().is_none_or(|q| !q.is_empty()));
        }
    }
}

#[test]
fn guid_is_a_hash_of_the_interface() {
    // SPEC 2.4: the GUID changes whenever the interface changes. It is the FNV-1a
    // 128-bit hash of the model description with the GUID left empty, so it is
    // recomputed from the committed file here, and any edit of that text (a variable,
    // a unit, a capability, the version) gives another one.
    let xml = committed_xml();
    let g = guid();
    assert_eq!(xml.matches(g).count(), 1, "the GUID appears once");
    let blank = xml.replace(&format!(r#"guid="{g}""#), r#"guid="""#);
    assert_ne!(blank, xml);
    assert_eq!(guid_of(&blank), g);
    // One changed character anywhere changes the GUID.
    let edited = blank.replacen("Protected mass", "Protected masS", 1);
    assert_ne!(edited, blank);
    assert_ne!(guid_of(&edited), g);
    let renamed = blank.replacen(r#"name="a_body_max""#, r#"name="a_body_mx""#, 1);
    assert_ne!(guid_of(&renamed), g);
    // Not the hand-written GUID the FMU carried before it was derived.
    assert_ne!(g, "{8f3b6a2e-5c1d-4e7a-9b2f-2d6c1e0a9f41}");
}
