//! Generates `modelDescription.xml` from the variable table, so the XML and the
//! compiled code cannot disagree. `tests/model_description.rs` proves that the file
//! committed at the repository root is the current output of [`model_description_xml`].

use super::logging::LogCategory;
use super::variables::{
    BaseType, Causality, STATES, VARIABLES, Var, declared_range, derivative_dependencies,
    format_real, output_dependencies, output_state_dependencies, start_value,
};
use crate::model::indicators::EVENT_INDICATORS;
use std::fmt::Write;

/// `modelIdentifier`: the name of the binary and the prefix-free function names.
pub const MODEL_IDENTIFIER: &str = "QzsIsolator";
/// The GUID of this interface: a hash of the model description with the GUID left
/// out, so that any change of the interface (a variable, a unit, a capability, the
/// version) changes it, and nothing else does. Computed once per process.
pub fn guid() -> &'static str {
    static GUID: Identifier = Identifier::new();
    GUID.get_or_hash(|| model_description_with_guid(""))
}

/// A GUID-shaped hash of a model description, computed once per process and held in
/// a fixed-size buffer, not a String: the library may be unloaded, and a heap block
/// held by a static would then be leaked (valgrind-check counts it). The FMI 2.0 GUID
/// and the FMI 3.0 instantiation token are both one.
pub(crate) struct Identifier(std::sync::OnceLock<[u8; IDENTIFIER_LEN]>);

/// Length of `{8-4-4-4-12}`.
const IDENTIFIER_LEN: usize = 38;

impl Identifier {
    pub(crate) const fn new() -> Self {
        Self(std::sync::OnceLock::new())
    }

    /// The hash ([`guid_of`]) of the text `description` makes, the first time.
    pub(crate) fn get_or_hash(&self, description: impl FnOnce() -> String) -> &str {
        let bytes = self.0.get_or_init(|| {
            let text = guid_of(&description());
            let mut buffer = [0u8; IDENTIFIER_LEN];
            buffer.copy_from_slice(text.as_bytes());
            buffer
        });
        std::str::from_utf8(bytes).expect("hex digits and punctuation")
    }
}

/// A GUID-shaped (8-4-4-4-12 hex) FNV-1a 128-bit hash of `text`.
pub fn guid_of(text: &str) -> String {
    const OFFSET: u128 = 0x6c62_272e_07bb_0142_62b8_2175_6295_c58d;
    const PRIME: u128 = 0x0000_0000_0100_0000_0000_0000_0000_013b;
    let mut h = OFFSET;
    for &b in text.as_bytes() {
        h ^= u128::from(b);
        h = h.wrapping_mul(PRIME);
    }
    let hex = format!("{h:032x}");
    format!(
        "{{{}-{}-{}-{}-{}}}",
        &hex[0..8],
        &hex[8..12],
        &hex[12..16],
        &hex[16..20],
        &hex[20..32]
    )
}

/// A unit: name, SI base-unit exponents (kg, m, s, rad), and a display unit with its factor.
pub(super) type UnitDefinition = (&'static str, [i32; 4], Option<(&'static str, f64)>);

pub(super) const UNITS: [UnitDefinition; 13] = [
    ("1", [0, 0, 0, 0], None),
    ("kg", [1, 0, 0, 0], None),
    ("m", [0, 1, 0, 0], None),
    ("s", [0, 0, 1, 0], None),
    ("m/s", [0, 1, -1, 0], None),
    ("m/s2", [0, 1, -2, 0], None),
    ("1/m", [0, -1, 0, 0], None),
    ("N", [1, 1, -2, 0], None),
    ("N/m", [1, 0, -2, 0], None),
    ("N.s/m", [1, 0, -1, 0], None),
    ("J", [1, 2, -2, 0], None),
    ("W", [1, 2, -3, 0], None),
    ("rad", [0, 0, 0, 1], Some(("deg", 57.29577951308232))),
];

pub(super) fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// 1-based index of a variable in `ModelVariables`.
fn index_of(var: Var) -> usize {
    VARIABLES
        .iter()
        .position(|v| v.var == var)
        .expect("in table")
        + 1
}

/// ` min=".." max=".."` of a parameter with a declared range (empty otherwise).
pub(super) fn range_attributes(var: Var) -> String {
    let (min, max) = declared_range(var);
    let mut a = String::new();
    if let Some(min) = min {
        let _ = write!(a, r#" min="{}""#, format_real(min));
    }
    if let Some(max) = max {
        let _ = write!(a, r#" max="{}""#, format_real(max));
    }
    a
}

/// The knowns an output depends on after initialization, in table order: the
/// continuous states it is a function of and the inputs it depends on directly
/// (`ModelStructure`'s `Outputs` dependencies, in FMI 2.0 and in FMI 3.0).
pub(super) fn output_knowns(var: Var) -> Vec<Var> {
    let direct: &[Var] = if output_dependencies(var).0 {
        &[Var::ABase, Var::FExt]
    } else {
        &[]
    };
    VARIABLES
        .iter()
        .map(|v| v.var)
        .filter(|k| direct.contains(k) || output_state_dependencies(var).contains(k))
        .collect()
}

/// The complete `modelDescription.xml`.
pub fn model_description_xml() -> String {
    model_description_with_guid(guid())
}

/// The model description with `guid` as its GUID.
fn model_description_with_guid(guid: &str) -> String {
    let mut x = String::new();
    let w = &mut x;
    let _ = writeln!(w, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        w,
        r#"<fmiModelDescription fmiVersion="2.0" modelName="{MODEL_IDENTIFIER}" guid="{guid}" description="Impact and vibration isolator with quasi-zero stiffness and displacement-dependent Coulomb friction; events (stops, stick-slip, friction kinks) located in time" author="QzsIsolator developers" version="{}" generationTool="qzs_isolator (Rust)" variableNamingConvention="flat" numberOfEventIndicators="{EVENT_INDICATORS}">"#,
        env!("CARGO_PKG_VERSION")
    );
    let _ = writeln!(
        w,
        r#"  <ModelExchange modelIdentifier="{MODEL_IDENTIFIER}" needsExecutionTool="false" completedIntegratorStepNotNeeded="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="true"/>"#
    );
    let _ = writeln!(
        w,
        r#"  <CoSimulation modelIdentifier="{MODEL_IDENTIFIER}" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="true" maxOutputDerivativeOrder="1" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="true"/>"#
    );
    w.push_str(&unit_definitions(&UNITS));
    w.push_str(&log_categories());
    let _ = writeln!(
        w,
        r#"  <DefaultExperiment startTime="0" stopTime="2" tolerance="1e-8" stepSize="0.001"/>"#
    );
    let _ = writeln!(w, "  <ModelVariables>");
    for (i, v) in VARIABLES.iter().enumerate() {
        let (variability, initial) = match v.causality {
            Causality::Parameter => ("fixed", Some("exact")),
            Causality::Input => ("continuous", None),
            Causality::Local => ("continuous", Some("calculated")),
            Causality::Output => match v.base_type {
                BaseType::Boolean | BaseType::Integer => ("discrete", Some("calculated")),
                _ => ("continuous", Some("calculated")),
            },
        };
        let _ = writeln!(w, "    <!-- {} -->", i + 1);
        let mut head = format!(
            r#"    <ScalarVariable name="{}" valueReference="{}" description="{}" causality="{}" variability="{variability}""#,
            v.name,
            v.value_reference,
            escape(v.description),
            v.causality.as_str()
        );
        if let Some(initial) = initial {
            let _ = write!(head, r#" initial="{initial}""#);
        }
        let _ = writeln!(w, "{head}>");
        let start = start_value(v.var)
            .map(|s| format!(r#" start="{s}""#))
            .unwrap_or_default();
        let element = match v.base_type {
            BaseType::Real => {
                let mut attributes = String::new();
                if let Some(unit) = v.unit {
                    let _ = write!(attributes, r#" unit="{unit}""#);
                }
                if let Some(display) = v.display_unit {
                    let _ = write!(attributes, r#" displayUnit="{display}""#);
                }
                attributes.push_str(&range_attributes(v.var));
                if let Some(&(state, _)) = STATES.iter().find(|(_, der)| *der == v.var) {
                    let _ = write!(attributes, r#" derivative="{}""#, index_of(state));
                }
                format!("<Real{attributes}{start}/>")
            }
            BaseType::Integer => format!("<Integer{}{start}/>", range_attributes(v.var)),
            BaseType::Boolean => format!("<Boolean{start}/>"),
        };
        let _ = writeln!(w, "      {element}");
        let _ = writeln!(w, "    </ScalarVariable>");
    }
    let _ = writeln!(w, "  </ModelVariables>");
    let _ = writeln!(w, "  <ModelStructure>");
    let outputs: Vec<_> = VARIABLES
        .iter()
        .filter(|v| v.causality == Causality::Output)
        .collect();
    let _ = writeln!(w, "    <Outputs>");
    for v in &outputs {
        let deps: Vec<String> = output_knowns(v.var)
            .iter()
            .map(|&d| index_of(d).to_string())
            .collect();
        let deps = deps.join(" ");
        let _ = writeln!(
            w,
            r#"      <Unknown index="{}" dependencies="{deps}"/>"#,
            index_of(v.var)
        );
    }
    let _ = writeln!(w, "    </Outputs>");
    // One `<Unknown>` with its dependencies, by 1-based index.
    let unknown = |w: &mut String, var: Var, on: &[Var]| {
        let deps: Vec<String> = on.iter().map(|&d| index_of(d).to_string()).collect();
        let _ = writeln!(
            w,
            r#"      <Unknown index="{}" dependencies="{}"/>"#,
            index_of(var),
            deps.join(" ")
        );
    };
    let derivative = |der: Var| derivative_dependencies(der).expect("a state derivative");
    let _ = writeln!(w, "    <Derivatives>");
    for &(_, der) in &STATES {
        unknown(w, der, derivative(der).0);
    }
    let _ = writeln!(w, "    </Derivatives>");
    let _ = writeln!(w, "    <InitialUnknowns>");
    for v in &outputs {
        unknown(w, v.var, output_dependencies(v.var).1);
    }
    for &(_, der) in &STATES {
        unknown(w, der, derivative(der).1);
    }
    let _ = writeln!(w, "    </InitialUnknowns>");
    let _ = writeln!(w, "  </ModelStructure>");
    let _ = writeln!(w, "</fmiModelDescription>");
    x
}

/// The `<UnitDefinitions>` element (the same in FMI 2.0 and 3.0).
pub(super) fn unit_definitions(units: &[UnitDefinition]) -> String {
    let mut x = String::new();
    let w = &mut x;
    let _ = writeln!(w, "  <UnitDefinitions>");
    for &(name, [kg, m, s, rad], display) in units {
        let mut base = String::new();
        for (unit, exponent) in [("kg", kg), ("m", m), ("s", s), ("rad", rad)] {
            if exponent != 0 {
                let _ = write!(base, r#" {unit}="{exponent}""#);
            }
        }
        match display {
            None => {
                let _ = writeln!(
                    w,
                    r#"    <Unit name="{}"><BaseUnit{base}/></Unit>"#,
                    escape(name)
                );
            }
            Some((d, factor)) => {
                let _ = writeln!(
                    w,
                    r#"    <Unit name="{name}"><BaseUnit{base}/><DisplayUnit name="{d}" factor="{}"/></Unit>"#,
                    format_real(factor)
                );
            }
        }
    }
    let _ = writeln!(w, "  </UnitDefinitions>");
    x
}

/// The `<LogCategories>` element (the same in FMI 2.0 and 3.0).
pub(super) fn log_categories() -> String {
    let mut x = String::new();
    let w = &mut x;
    let _ = writeln!(w, "  <LogCategories>");
    for c in LogCategory::ALL {
        let _ = writeln!(
            w,
            r#"    <Category name="{}" description="{}"/>"#,
            c.name(),
            escape(c.description())
        );
    }
    let _ = writeln!(w, "  </LogCategories>");
    x
}

/// `documentation/index.html` of the FMU: what the model is, its equations and sign
/// conventions, and the variable table (from the same table as the XML).
pub fn documentation_html() -> String {
    let mut rows = String::new();
    for v in &VARIABLES {
        let start = start_value(v.var).unwrap_or_default();
        let kind = match v.base_type {
            BaseType::Real => "Real".to_owned(),
            BaseType::Integer => "Integer".to_owned(),
            BaseType::Boolean => "Boolean".to_owned(),
        };
        let _ = writeln!(
            rows,
            "<tr><td><code>{}</code></td><td>{}</td><td>{}</td><td>{kind}</td><td>{}</td><td>{start}</td><td>{}</td></tr>",
            v.name,
            v.value_reference,
            v.causality.as_str(),
            v.unit.unwrap_or(""),
            escape(v.description)
        );
    }
    format!(
        r#"<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>QzsIsolator FMU</title>
<style>body{{font-family:sans-serif;max-width:60em;margin:2em auto;line-height:1.4}}
table{{border-collapse:collapse}}td,th{{border:1px solid #999;padding:2px 6px}}code,pre{{background:#f4f4f4}}</style>
</head><body>
<h1>QzsIsolator</h1>
<p>An FMI 2.0 model (Co-Simulation and Model Exchange) of an impact and vibration isolator with
quasi-zero stiffness (QZS) and displacement-dependent Coulomb friction. A protected
mass <code>m</code> sits on an elastic system with restoring force <code>R(x)</code>
and a friction device of level <code>f(x)</code>; the base it stands on either moves
as prescribed (<code>a_base</code>, input) or, with <code>m_base &gt; 0</code>, is a mass
the FMU carries, driven by the structure's force <code>F_ext</code> (input).
GUID <code>{}</code>.</p>
<h2>Equations and sign conventions</h2>
<ul>
<li><code>x</code>: displacement of the body relative to the base, positive
<b>downward</b> (the direction of the impact); <code>x = 0</code> is the neutral
position. Gravity and <code>a_base</code> are positive downward too: <code>a_base</code>
is the base's absolute acceleration, in the inertial frame (0 for a base at rest,
<code>+g</code> in free fall; a shock that pushes the base up into the body is
negative). The default <code>g</code> is the paper's 9.82 m/s2 (standard gravity:
9.80665 m/s2).</li>
<li>While sliding: <code>m x'' = m g - m a_base - R(x) - c_v v - sign(v) f(x)</code>
(minus the end stop contact force, with end stops).</li>
<li>Force coupling (<code>m_base &gt; 0</code>): the base's acceleration <code>a_b</code>
follows <code>m_base a_b = m_base g + F_ext + F_base</code> and the body
<code>m (a_b + x'') = m g - F_base</code>; a stuck body moves with the base at
<code>g + F_ext / (m + m_base)</code>. <code>x_base</code> and <code>v_base</code> are the
base's motion; no output depends on <code>F_ext</code> through them directly, so an
explicit master that computes <code>F_ext</code> from them is stable.</li>
<li>Classical Coulomb stick-slip: when <code>v</code> reaches 0 and
<code>|m g - m a_base - R(x)| &lt;= f(x)</code> the body sticks until that balance needs
more than <code>f(x)</code>. Stops, sticking, breakaway and the kinks of
<code>f(x)</code> at <code>x = 0</code> and <code>x = x_star</code> are events located in
time to the integrator tolerance.</li>
<li>Restoring force (<code>spring_model</code>): 1 tanh fit
<code>R = h tanh(k (x + x0) + d) - a</code>; 2 geometric, two symmetric pairs of inclined
springs, <code>R = F_sigma(x + x0)</code> with
<code>F_i(s) = 2 c_i (l_i cos(alpha_i) - s) (l_i / L_i(s) - 1)</code>,
<code>L_i(s) = sqrt(l_i^2 - 2 l_i s cos(alpha_i) + s^2)</code>; 3 linear
<code>R = c_lin (x + x0)</code>.</li>
<li>Friction level (<code>friction_model</code>): 0 none; 1 constant <code>b0/2</code>;
2 variable: 0 for <code>x &lt;= 0</code>, <code>b0 x / (2 x_star)</code> up to
<code>x_star</code>, <code>b0/2</code> beyond.</li>
<li><code>F_spring = R(x)</code> and <code>F_friction</code> are forces on the body,
positive upward; <code>F_base = R + F_friction + c_v v</code> (plus the end stop
contact force) is the force passed to the base, positive downward;
<code>a_body = a_b + x''</code> with <code>a_b</code> the base's acceleration.</li>
<li>End stops (<code>end_stops</code> true; off by default): while <code>x</code> is past
<code>x_stroke_max</code> (compression) or <code>x_stroke_min</code> (rebound), the stop
pushes the body back with <code>max(0, law)</code> of the penetration <code>delta</code>
and its rate, never pulling; <code>stop_law</code> 1 (default) is Kelvin-Voigt,
<code>k_stop delta + c_stop delta'</code>, 2 is Hunt-Crossley, <code>k_stop delta^n +
c_stop delta^n delta'</code> with <code>n = stop_exponent</code>. The contact force is in
<code>F_base</code> and in the body's equation of motion; the entries into contact
(<code>stop_contacts</code> counts them), the separations where the law reaches zero (the
stop lets go of a body that leaves faster than it springs back) and the crossings of the
limits are located events. The Kelvin-Voigt force steps from 0 to <code>c_stop v</code>
at the entry, and <code>a_body</code> with it by <code>c_stop v / m</code>; Hunt-Crossley
starts from 0. <code>c_stop = 0</code> gives an elastic stop. The defaults, 1e7 N/m and
2e4 N.s/m, give the default 142.85 kg body on the stop a natural period of 23.7 ms and a
damping ratio of 0.265; a contact ends where the law reaches zero, 10.2 ms after the
entry, with a coefficient of restitution of 0.49.</li>
<li>Validity: the tanh fit holds for <code>x &gt;= -x0</code>, and without end stops no
characteristic holds past the stroke (<code>x_stroke_min &lt;= x &lt;= x_stroke_max</code>):
the device has no travel beyond it. A run that leaves that range sets
<code>in_valid_range</code> to false and <code>t_left_valid_range</code> to the time,
logs a warning for each excursion (its time, the bound passed and <code>x</code>), and
goes on with the characteristic's extrapolation. <code>stroke_margin</code> is the distance left to
the stroke limits (negative: a limit was passed, with or without end stops);
<code>x_offset</code>, <code>residual_amplitude</code> and <code>t_last_stick</code>
describe the residual motion after an impact (the variable friction is zero for
<code>x &lt;= 0</code>, so the body can ring about its equilibrium).</li>
</ul>
<h2>Platforms</h2>
<ul>
<li><code>binaries/linux64/QzsIsolator.so</code>: x86_64 Linux with glibc 2.17 or newer;
links only the C runtime.</li>
<li><code>binaries/aarch64-linux/QzsIsolator.so</code>: arm64 Linux with glibc 2.17 or
newer; links only the C runtime.</li>
<li><code>binaries/win64/QzsIsolator.dll</code>: x86_64 Windows 10 or newer; needs only
system DLLs.</li>
<li><code>binaries/darwin64/QzsIsolator.dylib</code>: macOS, one universal file for x86_64
(macOS 10.12 or newer) and arm64 (macOS 11 or newer); needs only libSystem.</li>
<li><code>binaries/aarch64-darwin/QzsIsolator.dylib</code>: its arm64 part alone.</li>
</ul>
<p>All are built on Linux (the macOS ones cross-linked, and not yet loaded on a Mac).</p>
<h2>Simulation</h2>
<p>Adaptive Dormand-Prince integration with dense output: DOP853 (8th order) at
tolerances of 1e-8 and tighter, DOPRI5 (5th order) above. The tolerance of
<code>fmi2SetupExperiment</code> is the integrator's relative tolerance (default 1e-8).
The integrator steps independently of the communication grid and restarts only when
an input changes, so results do not depend on the communication step size.
The inputs are held constant over each communication step, unless the master gives
their time derivatives (<code>fmi2SetRealInputDerivatives</code>, orders 1 and 2): then
they follow their Taylor polynomial over the step, integrated exactly.
<code>fmi2GetRealOutputDerivatives</code> gives the outputs' first derivatives.</p>
<h2>Recipes</h2>
<p>In every recipe the parameters are start values, set before initialization ends.
The running extremes (<code>x_max</code>, <code>x_min</code>, <code>a_body_peak</code>,
<code>a_body_max</code>, <code>a_body_min</code>, <code>F_base_max</code>,
<code>F_base_min</code>) are located on the solution, so they can be read once at the
end, whatever the communication step.</p>
<h3>A drop or an impact</h3>
<p>The defaults are the paper's: 2000 J into 142.85 kg (<code>v_start</code> 5.29 m/s).
For a payload <code>m'</code> and an impact energy <code>E'</code> (a drop from a height
<code>H</code>: <code>E' = m' g H</code>), scale the paper's design by dynamic similarity,
with <code>mu = m' / 142.85</code> and <code>lambda = (E' / m') / (2000 / 142.85)</code>:
set <code>m = m'</code>; <code>h</code>, <code>a</code>, <code>b0</code> times
<code>mu</code>; <code>k</code> divided by <code>lambda</code>; <code>x0</code>,
<code>x_star</code>, <code>l1</code>, <code>l2</code>, <code>x_stroke_max</code>,
<code>x_stroke_min</code> times <code>lambda</code>; <code>c1</code>, <code>c2</code>,
<code>c_lin</code>, <code>k_stop</code> times <code>mu / lambda</code>; <code>c_v</code>,
<code>c_stop</code> times <code>mu / sqrt(lambda)</code>; <code>v_start =
sqrt(2 E' / m')</code>; <code>d</code>, <code>g</code>, <code>alpha1</code>,
<code>alpha2</code> unchanged. The motion is then the paper's with every length
<code>lambda</code> times and every time <code>sqrt(lambda)</code> times as large, the
same accelerations, and the paper's share of the impact energy dissipated; the static
equilibrium stays at <code>x = 0</code> as in the paper's design (its fit puts it
0.45 mm below, <code>lambda</code> times that when scaled). Leave <code>a_base</code> at 0. Read <code>x_max</code> (the
stroke), <code>a_body_peak</code> and <code>a_body_min</code> (the impact's
deceleration), <code>E_dissipated</code> and <code>in_valid_range</code>: the paper's
own rebound leaves the tanh fit's valid range, and its largest acceleration is on that
rebound.</p>
<h3>A shock on the base</h3>
<p>Set <code>v_start = 0</code> and <code>start_in_equilibrium = true</code> (the body at
rest where the springs carry it), and <code>end_stops = true</code> for a limited
stroke. Connect <code>a_base</code> to the base's absolute acceleration: a half-sine
pulse that pushes the base up into the body is negative. The input is held over each
communication step (see Simulation), so take steps well below the pulse's duration
(0.1 ms for a 6 ms pulse). Read <code>x_max</code>, <code>x_min</code>,
<code>a_body_peak</code>, <code>F_base_max</code>; <code>stop_contacts</code> above 0
means the body bottomed or topped out (the contact force is in <code>F_base</code>),
<code>stroke_margin</code> below 0 that it went past a limit, <code>in_valid_range</code>
false that the motion left the range where the spring characteristic holds.</p>
<h3>Coupling to a structure: the motion port</h3>
<p>Keep <code>m_base = 0</code>. Each communication step, connect <code>a_base</code>
from the structure (the absolute acceleration of the point the isolator stands on) and
apply <code>F_base</code> to the structure at that point, positive downward. While the
body sticks, <code>F_base = m (g - a_base)</code> depends directly on <code>a_base</code>:
with a base lighter than the body an explicit master is unstable, so use this port for
heavy or prescribed bases, or a master that iterates with the directional derivative
<code>dF_base/da_base</code>. <code>x_base</code> and <code>v_base</code> are the exact
integrals of the <code>a_base</code> given.</p>
<h3>Coupling to a structure: the force port</h3>
<p>Set <code>m_base</code> to the mass of the base. Each communication step, connect
<code>F_ext</code>, the force of the structure's mounts on the base (positive downward;
<code>-(m + m_base) g</code> carries the weight at rest), computed from the outputs
<code>x_base</code> and <code>v_base</code>. These do not depend directly on
<code>F_ext</code>, so an explicit master is stable for any mass ratio. Set
<code>F_ext</code> before initialization ends (a start value): with
<code>m_base &gt; 0</code> initialization refuses without it, as its start value 0 would
be a base in free fall; <code>-(m + m_base) g</code> holds the system at rest on its
support.</p>
<h3>A design study</h3>
<p>Use one instance for all designs: for each, reset it, set its start values,
initialize, make one communication step to the end time and read the running extremes
and <code>stroke_margin</code>, <code>in_valid_range</code>, <code>stop_contacts</code>,
<code>x_offset</code>, <code>residual_amplitude</code> and <code>t_last_stick</code>. Mark
the designs outside the valid range or the stroke as infeasible.</p>
<h2>Variables</h2>
<table><tr><th>name</th><th>value reference</th><th>causality</th><th>type</th><th>unit</th><th>start</th><th>description</th></tr>
{rows}</table>
<h2>The paper's case (the defaults)</h2>
<p>With the default parameters (variable friction, 2000 J impact into 142.85 kg) the
body stops at <code>x_max = 0.700 m</code> (paper: 0.70), crosses <code>x_star</code> at
4.126 m/s going down (paper: 4.12) and rebounds to <code>x_2 = -0.110 m</code> (paper:
-0.11); 88.4 % of the impact energy is dissipated in the first oscillation
(paper: 0.88).</p>
</body></html>
"#,
        guid()
    )
}
