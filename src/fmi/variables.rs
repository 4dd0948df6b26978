//! The FMU's variable table: names, value references, types, causality, units and
//! descriptions. This table and `Parameters::default()` are the single source of truth
//! of `modelDescription.xml` (generated from them by `model_description`; a test
//! proves the committed file is current and agrees with the table).
//!
//! Value references are stable: they are part of the FMU's interface. Parameters are
//! 0-24 (Real), 100-101 and 104 (Integer) and 102-103 (Boolean), the inputs are 200-201, outputs
//! are 300-324, the state derivatives 400-404.

use crate::model::{FrictionModel, Parameters, SpringModel, StopLaw};
use crate::simulation::{Flags, Outputs, Sensitivities, Sensitivity, column};

/// Which FMI base type a variable has.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BaseType {
    Real,
    /// An Integer (fmi2GetInteger/fmi2SetInteger). The model choices are Integers
    /// with min/max rather than Enumerations: some importers (libcosim) ignore
    /// Enumeration variables, so their users could not choose a model.
    Integer,
    Boolean,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    Parameter,
    Input,
    Output,
    /// Computed inside the model and not an output: the state derivatives.
    Local,
}

impl Causality {
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Parameter => "parameter",
            Self::Input => "input",
            Self::Output => "output",
            Self::Local => "local",
        }
    }
}

/// Every variable, named as in SPEC section 2.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Var {
    M,
    G,
    H,
    K,
    D,
    A,
    X0,
    L1,
    L2,
    C1,
    C2,
    Alpha1,
    Alpha2,
    CLin,
    B0,
    XStar,
    CV,
    XStart,
    VStart,
    MBase,
    XStrokeMax,
    XStrokeMin,
    KStop,
    CStop,
    StopExponent,
    StopLaw,
    SpringModel,
    FrictionModel,
    StartInEquilibrium,
    EndStops,
    ABase,
    FExt,
    X,
    V,
    ABody,
    FSpring,
    FFriction,
    FBase,
    EDissipated,
    XMax,
    XMin,
    ABodyPeak,
    ABodyMax,
    ABodyMin,
    FBaseMax,
    FBaseMin,
    Stuck,
    Sliding,
    XBase,
    VBase,
    StopContacts,
    StrokeMargin,
    InValidRange,
    TLeftValidRange,
    TLastStick,
    ResidualAmplitude,
    XOffset,
    DerX,
    DerV,
    DerEDissipated,
    DerXBase,
    DerVBase,
}

/// One row of the variable table.
#[derive(Debug, Clone, Copy)]
pub struct Variable {
    pub var: Var,
    pub name: &'static str,
    pub value_reference: u32,
    pub base_type: BaseType,
    pub causality: Causality,
    pub unit: Option<&'static str>,
    pub display_unit: Option<&'static str>,
    pub description: &'static str,
}

const fn real(
    var: Var,
    name: &'static str,
    value_reference: u32,
    causality: Causality,
    unit: Option<&'static str>,
    description: &'static str,
) -> Variable {
    Variable {
        var,
        name,
        value_reference,
        base_type: BaseType::Real,
        causality,
        unit,
        display_unit: None,
        description,
    }
}

use Causality::{Input, Output, Parameter};

/// The variable table, in the order of `ModelVariables`.
pub const VARIABLES: [Variable; 62] = [
    real(Var::M, "m", 0, Parameter, Some("kg"), "Protected mass"),
    real(
        Var::G,
        "g",
        1,
        Parameter,
        Some("m/s2"),
        "Gravity, acting in +x (down)",
    ),
    real(
        Var::H,
        "h",
        2,
        Parameter,
        Some("N"),
        "tanh fit R = h*tanh(k*(x+x0)+d) - a: amplitude",
    ),
    real(Var::K, "k", 3, Parameter, Some("1/m"), "tanh fit: rate"),
    real(
        Var::D,
        "d",
        4,
        Parameter,
        Some("1"),
        "tanh fit: phase (dimensionless)",
    ),
    real(Var::A, "a", 5, Parameter, Some("N"), "tanh fit: offset"),
    real(
        Var::X0,
        "x0",
        6,
        Parameter,
        Some("m"),
        "Offset of the spring characteristic: R(x) = F(x + x0)",
    ),
    real(
        Var::L1,
        "l1",
        7,
        Parameter,
        Some("m"),
        "Geometric model: unstrained length of spring pair 1",
    ),
    real(
        Var::L2,
        "l2",
        8,
        Parameter,
        Some("m"),
        "Geometric model: unstrained length of spring pair 2",
    ),
    real(
        Var::C1,
        "c1",
        9,
        Parameter,
        Some("N/m"),
        "Geometric model: rate of each spring of pair 1",
    ),
    real(
        Var::C2,
        "c2",
        10,
        Parameter,
        Some("N/m"),
        "Geometric model: rate of each spring of pair 2",
    ),
    Variable {
        display_unit: Some("deg"),
        ..real(
            Var::Alpha1,
            "alpha1",
            11,
            Parameter,
            Some("rad"),
            "Geometric model: unstrained inclination of pair 1 from the axis of motion",
        )
    },
    Variable {
        display_unit: Some("deg"),
        ..real(
            Var::Alpha2,
            "alpha2",
            12,
            Parameter,
            Some("rad"),
            "Geometric model: unstrained inclination of pair 2 from the axis of motion",
        )
    },
    real(
        Var::CLin,
        "c_lin",
        13,
        Parameter,
        Some("N/m"),
        "Linear model: spring rate",
    ),
    real(
        Var::B0,
        "b0",
        14,
        Parameter,
        Some("N"),
        "Friction scale: the friction level is at most b0/2",
    ),
    real(
        Var::XStar,
        "x_star",
        15,
        Parameter,
        Some("m"),
        "Variable friction: end of the friction ramp (section AB)",
    ),
    real(
        Var::CV,
        "c_v",
        16,
        Parameter,
        Some("N.s/m"),
        "Viscous damping coefficient",
    ),
    real(
        Var::XStart,
        "x_start",
        17,
        Parameter,
        Some("m"),
        "Initial displacement (+ down)",
    ),
    real(
        Var::VStart,
        "v_start",
        18,
        Parameter,
        Some("m/s"),
        "Initial velocity (+ down); the default gives 2000 J to 142.85 kg",
    ),
    real(
        Var::MBase,
        "m_base",
        19,
        Parameter,
        Some("kg"),
        "Base mass: 0 for a base whose motion is prescribed by a_base; > 0 for a base mass the FMU carries, driven by F_ext, which must then be set before initialization ends (force coupling: no output depends directly on F_ext through the base's motion)",
    ),
    real(
        Var::XStrokeMax,
        "x_stroke_max",
        20,
        Parameter,
        Some("m"),
        "Compression stroke limit: with end_stops the body presses into the lower end stop beyond it",
    ),
    real(
        Var::XStrokeMin,
        "x_stroke_min",
        21,
        Parameter,
        Some("m"),
        "Rebound stroke limit: with end_stops the body presses into the upper end stop beyond it (x_stroke_min < x_stroke_max)",
    ),
    real(
        Var::KStop,
        "k_stop",
        22,
        Parameter,
        Some("N/m"),
        "End stop contact stiffness: the spring on the penetration past the limit (N/m^n with stop_law = 2, Hunt-Crossley)",
    ),
    real(
        Var::CStop,
        "c_stop",
        23,
        Parameter,
        Some("N.s/m"),
        "End stop contact damping: the damper on the penetration's rate while past the limit (N.s/m^(n+1) with stop_law = 2, Hunt-Crossley); 0: elastic stop",
    ),
    real(
        Var::StopExponent,
        "stop_exponent",
        24,
        Parameter,
        Some("1"),
        "Exponent n of the Hunt-Crossley end stop law (stop_law = 2), n >= 1; 1.5 is Hertz's for a curved contact",
    ),
    Variable {
        var: Var::StopLaw,
        name: "stop_law",
        value_reference: 104,
        base_type: BaseType::Integer,
        causality: Parameter,
        unit: None,
        display_unit: None,
        description: "End stop contact law, F = max(0, law), never pulling: 1 Kelvin-Voigt, k_stop delta + c_stop delta' (the force steps to c_stop v at the entry); 2 Hunt-Crossley, k_stop delta^n + c_stop delta^n delta' (no step), n = stop_exponent",
    },
    Variable {
        var: Var::SpringModel,
        name: "spring_model",
        value_reference: 100,
        base_type: BaseType::Integer,
        causality: Parameter,
        unit: None,
        display_unit: None,
        description: "Restoring force model: 1 tanh (the paper's fit, eq. 10), 2 geometric (two pairs of inclined springs, eq. 1), 3 linear (reference spring c_lin)",
    },
    Variable {
        var: Var::FrictionModel,
        name: "friction_model",
        value_reference: 101,
        base_type: BaseType::Integer,
        causality: Parameter,
        unit: None,
        display_unit: None,
        description: "Friction level model: 0 none, 1 constant (b0/2), 2 variable (paper eq. 9: 0 for x <= 0, a ramp to b0/2 at x_star, b0/2 beyond)",
    },
    Variable {
        var: Var::StartInEquilibrium,
        name: "start_in_equilibrium",
        value_reference: 102,
        base_type: BaseType::Boolean,
        causality: Parameter,
        unit: None,
        display_unit: None,
        description: "true: start at the static equilibrium R(x) = m (g - a_base(0)) nearest to x = 0; x_start is then ignored",
    },
    Variable {
        var: Var::EndStops,
        name: "end_stops",
        value_reference: 103,
        base_type: BaseType::Boolean,
        causality: Parameter,
        unit: None,
        display_unit: None,
        description: "true: hard end stops at x_stroke_max (compression) and x_stroke_min (rebound), with the contact law k_stop, c_stop; false (default): the stroke is unlimited",
    },
    real(
        Var::ABase,
        "a_base",
        200,
        Input,
        Some("m/s2"),
        "Acceleration of the base in the inertial frame, + down (at rest 0, free fall +g; a shock that pushes the base up into the body is negative); read when m_base = 0",
    ),
    real(
        Var::FExt,
        "F_ext",
        201,
        Input,
        Some("N"),
        "Force of the surrounding structure on the base mass (+ down); read when m_base > 0",
    ),
    real(
        Var::X,
        "x",
        300,
        Output,
        Some("m"),
        "Displacement of the body relative to the base (+ down)",
    ),
    real(
        Var::V,
        "v",
        301,
        Output,
        Some("m/s"),
        "Velocity of the body relative to the base (+ down)",
    ),
    real(
        Var::ABody,
        "a_body",
        302,
        Output,
        Some("m/s2"),
        "Absolute acceleration of the body, a_b + x'' with a_b the base's (+ down)",
    ),
    real(
        Var::FSpring,
        "F_spring",
        303,
        Output,
        Some("N"),
        "Restoring force R(x) (+ up on the body)",
    ),
    real(
        Var::FFriction,
        "F_friction",
        304,
        Output,
        Some("N"),
        "Friction force on the body (+ up)",
    ),
    real(
        Var::FBase,
        "F_base",
        305,
        Output,
        Some("N"),
        "Total force the isolator passes to the base, R + friction + damper + end stop contact (+ down)",
    ),
    real(
        Var::EDissipated,
        "E_dissipated",
        306,
        Output,
        Some("J"),
        "Work done by friction and the dampers (c_v, and c_stop in contact with an end stop) since the start",
    ),
    real(
        Var::XMax,
        "x_max",
        307,
        Output,
        Some("m"),
        "Largest x since the start: located exactly in Co-Simulation; in Model Exchange the largest x at the stops and at the points the importer accepted or read outputs at (never below an x that was output)",
    ),
    real(
        Var::XMin,
        "x_min",
        308,
        Output,
        Some("m"),
        "Smallest x since the start: located exactly in Co-Simulation; in Model Exchange the smallest x at the stops and at the points the importer accepted or read outputs at (never above an x that was output)",
    ),
    real(
        Var::ABodyPeak,
        "a_body_peak",
        309,
        Output,
        Some("m/s2"),
        "Largest abs(a_body) since the start",
    ),
    Variable {
        var: Var::Stuck,
        name: "stuck",
        value_reference: 310,
        base_type: BaseType::Boolean,
        causality: Output,
        unit: None,
        display_unit: None,
        description: "Body held by static friction",
    },
    real(
        Var::ABodyMax,
        "a_body_max",
        311,
        Output,
        Some("m/s2"),
        "Largest a_body since the start (signed; located on the solution)",
    ),
    real(
        Var::ABodyMin,
        "a_body_min",
        312,
        Output,
        Some("m/s2"),
        "Smallest a_body since the start (signed; located on the solution)",
    ),
    real(
        Var::FBaseMax,
        "F_base_max",
        313,
        Output,
        Some("N"),
        "Largest F_base since the start (signed, + down; located on the solution)",
    ),
    real(
        Var::FBaseMin,
        "F_base_min",
        314,
        Output,
        Some("N"),
        "Smallest F_base since the start (signed, + down; located on the solution)",
    ),
    Variable {
        var: Var::Sliding,
        name: "sliding",
        value_reference: 315,
        base_type: BaseType::Integer,
        causality: Output,
        unit: None,
        display_unit: None,
        description: "Friction mode: +1 sliding down, -1 sliding up, 0 stuck",
    },
    real(
        Var::XBase,
        "x_base",
        316,
        Output,
        Some("m"),
        "Absolute displacement of the base since the start (+ down)",
    ),
    real(
        Var::VBase,
        "v_base",
        317,
        Output,
        Some("m/s"),
        "Absolute velocity of the base (+ down; 0 at the start)",
    ),
    Variable {
        var: Var::StopContacts,
        name: "stop_contacts",
        value_reference: 318,
        base_type: BaseType::Integer,
        causality: Output,
        unit: None,
        display_unit: None,
        description: "Number of contacts with an end stop since the start (bottoming or topping out; with end_stops)",
    },
    real(
        Var::StrokeMargin,
        "stroke_margin",
        319,
        Output,
        Some("m"),
        "Smallest distance left to either stroke limit since the start, min(x_stroke_max - x_max, x_min - x_stroke_min); negative: a limit was passed (by the penetration with end_stops, by the overshoot without)",
    ),
    Variable {
        var: Var::InValidRange,
        name: "in_valid_range",
        value_reference: 320,
        base_type: BaseType::Boolean,
        causality: Output,
        unit: None,
        display_unit: None,
        description: "The motion has stayed inside the valid range of the restoring-force characteristic since the start (tanh fit: x >= -x0; without end_stops, every model only within the stroke, x_stroke_min <= x <= x_stroke_max)",
    },
    real(
        Var::TLeftValidRange,
        "t_left_valid_range",
        321,
        Output,
        Some("s"),
        "First time the motion left the valid range of the restoring-force characteristic (located on the solution); -1 if it never has",
    ),
    real(
        Var::TLastStick,
        "t_last_stick",
        322,
        Output,
        Some("s"),
        "Last time the body came to rest held by static friction; -1 if it never has (with the body stuck at the end: the time of the final stick)",
    ),
    real(
        Var::ResidualAmplitude,
        "residual_amplitude",
        323,
        Output,
        Some("m"),
        "Half the last swing of x: half the distance between its last two turning points while the body moves; 0 before the second, and 0 while static friction holds the body (a stuck body has no residual oscillation)",
    ),
    real(
        Var::XOffset,
        "x_offset",
        324,
        Output,
        Some("m"),
        "x minus the static equilibrium of the body with the base at rest (R(x) = m g nearest to 0): the residual deflection",
    ),
    real(
        Var::DerX,
        "der(x)",
        400,
        Causality::Local,
        Some("m/s"),
        "Derivative of the continuous state x (Model Exchange): v",
    ),
    real(
        Var::DerV,
        "der(v)",
        401,
        Causality::Local,
        Some("m/s2"),
        "Derivative of the continuous state v (Model Exchange): x''; 0 while stuck",
    ),
    real(
        Var::DerEDissipated,
        "der(E_dissipated)",
        402,
        Causality::Local,
        Some("W"),
        "Derivative of the continuous state E_dissipated (Model Exchange): the power of friction and damper",
    ),
    real(
        Var::DerXBase,
        "der(x_base)",
        403,
        Causality::Local,
        Some("m/s"),
        "Derivative of the continuous state x_base (Model Exchange): v_base",
    ),
    real(
        Var::DerVBase,
        "der(v_base)",
        404,
        Causality::Local,
        Some("m/s2"),
        "Derivative of the continuous state v_base (Model Exchange): the base's acceleration (a_base when m_base = 0)",
    ),
];

/// The continuous states of Model Exchange, in the order of the state vector, and
/// their derivatives.
pub const STATES: [(Var, Var); crate::simulation::ME_STATE_LEN] = [
    (Var::X, Var::DerX),
    (Var::V, Var::DerV),
    (Var::EDissipated, Var::DerEDissipated),
    (Var::XBase, Var::DerXBase),
    (Var::VBase, Var::DerVBase),
];

/// The table row of a variable.
pub fn row_of(var: Var) -> &'static Variable {
    VARIABLES
        .iter()
        .find(|v| v.var == var)
        .expect("every Var has a row")
}

/// The value reference of a variable.
pub fn value_reference_of(var: Var) -> u32 {
    row_of(var).value_reference
}

/// The table row of a value reference of the given base-type family, if any.
pub fn lookup(value_reference: u32) -> Option<&'static Variable> {
    let index = *INDEX_BY_VALUE_REFERENCE.get(value_reference as usize)?;
    VARIABLES.get(usize::from(index))
}

/// Largest value reference in use.
const MAX_VALUE_REFERENCE: usize = 404;

/// `VARIABLES` index of each value reference (`u8::MAX`: none), built at compile time
/// so that fmi2Get/Set find a variable in O(1) on the hot path.
const INDEX_BY_VALUE_REFERENCE: [u8; MAX_VALUE_REFERENCE + 1] = {
    let mut index = [u8::MAX; MAX_VALUE_REFERENCE + 1];
    let mut i = 0;
    while i < VARIABLES.len() {
        index[VARIABLES[i].value_reference as usize] = i as u8;
        i += 1;
    }
    index
};

/// What the fast path of fmi2GetReal reads for a value reference: a Real output
/// that is the present state or one of the present forces ([`PresentSlot::None`]:
/// anything else, read by the general path). In this order: the forces last.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
#[repr(u8)]
pub enum PresentSlot {
    None,
    X,
    V,
    EDissipated,
    ABody,
    FSpring,
    FFriction,
    FBase,
}

/// The [`PresentSlot`] of a value reference.
#[inline(always)]
pub fn present_slot(value_reference: u32) -> PresentSlot {
    match PRESENT_SLOT_BY_VALUE_REFERENCE.get(value_reference as usize) {
        Some(&slot) => slot,
        None => PresentSlot::None,
    }
}

/// [`PresentSlot`] of each value reference, built at compile time from the table.
const PRESENT_SLOT_BY_VALUE_REFERENCE: [PresentSlot; MAX_VALUE_REFERENCE + 1] = {
    let mut slots = [PresentSlot::None; MAX_VALUE_REFERENCE + 1];
    let mut i = 0;
    while i < VARIABLES.len() {
        let v = &VARIABLES[i];
        if matches!(v.base_type, BaseType::Real) && matches!(v.causality, Causality::Output) {
            slots[v.value_reference as usize] = match v.var {
                Var::X => PresentSlot::X,
                Var::V => PresentSlot::V,
                Var::EDissipated => PresentSlot::EDissipated,
                Var::ABody => PresentSlot::ABody,
                Var::FSpring => PresentSlot::FSpring,
                Var::FFriction => PresentSlot::FFriction,
                Var::FBase => PresentSlot::FBase,
                _ => PresentSlot::None,
            };
        }
        i += 1;
    }
    slots
};

/// Where the value of a Real parameter lives in [`Parameters`].
pub fn real_parameter(p: &mut Parameters, var: Var) -> Option<&mut f64> {
    Some(match var {
        Var::M => &mut p.m,
        Var::G => &mut p.g,
        Var::H => &mut p.h,
        Var::K => &mut p.k,
        Var::D => &mut p.d,
        Var::A => &mut p.a,
        Var::X0 => &mut p.x0,
        Var::L1 => &mut p.l1,
        Var::L2 => &mut p.l2,
        Var::C1 => &mut p.c1,
        Var::C2 => &mut p.c2,
        Var::Alpha1 => &mut p.alpha1,
        Var::Alpha2 => &mut p.alpha2,
        Var::CLin => &mut p.c_lin,
        Var::B0 => &mut p.b0,
        Var::XStar => &mut p.x_star,
        Var::CV => &mut p.c_v,
        Var::XStart => &mut p.x_start,
        Var::VStart => &mut p.v_start,
        Var::MBase => &mut p.m_base,
        Var::XStrokeMax => &mut p.x_stroke_max,
        Var::XStrokeMin => &mut p.x_stroke_min,
        Var::KStop => &mut p.k_stop,
        Var::CStop => &mut p.c_stop,
        Var::StopExponent => &mut p.stop_exponent,
        _ => return None,
    })
}

/// Value of a Boolean parameter.
pub fn boolean_parameter(p: &Parameters, var: Var) -> Option<bool> {
    match var {
        Var::StartInEquilibrium => Some(p.start_in_equilibrium),
        Var::EndStops => Some(p.end_stops),
        _ => None,
    }
}

/// Where the value of a Boolean parameter lives in [`Parameters`].
pub fn boolean_parameter_mut(p: &mut Parameters, var: Var) -> Option<&mut bool> {
    match var {
        Var::StartInEquilibrium => Some(&mut p.start_in_equilibrium),
        Var::EndStops => Some(&mut p.end_stops),
        _ => None,
    }
}

/// Value of a Boolean output.
pub fn boolean_output(o: &Flags, var: Var) -> Option<bool> {
    match var {
        Var::Stuck => Some(o.stuck),
        Var::InValidRange => Some(o.in_valid_range),
        _ => None,
    }
}

/// Value of an Integer parameter (a model choice).
pub fn integer_parameter(p: &Parameters, var: Var) -> Option<i32> {
    match var {
        Var::SpringModel => Some(p.spring_model as i32),
        Var::FrictionModel => Some(p.friction_model as i32),
        Var::StopLaw => Some(p.stop_law as i32),
        _ => None,
    }
}

/// Sets an Integer parameter; `Err` names the allowed values.
pub fn set_integer_parameter(p: &mut Parameters, var: Var, value: i32) -> Result<(), &'static str> {
    match var {
        Var::SpringModel => {
            p.spring_model =
                SpringModel::from_index(value).ok_or("1 (tanh), 2 (geometric) or 3 (linear)")?;
        }
        Var::FrictionModel => {
            p.friction_model =
                FrictionModel::from_index(value).ok_or("0 (none), 1 (constant) or 2 (variable)")?;
        }
        Var::StopLaw => {
            p.stop_law =
                StopLaw::from_index(value).ok_or("1 (Kelvin-Voigt) or 2 (Hunt-Crossley)")?;
        }
        _ => return Err("not an Integer parameter"),
    }
    Ok(())
}

/// The `min`/`max` of a parameter, as the XML declares them: from the table that
/// `Parameters::validate` checks (an exclusive bound such as `m > 0` is declared as
/// its limit, `min="0"`), and the model choices' values.
pub fn declared_range(var: Var) -> (Option<f64>, Option<f64>) {
    match var {
        Var::SpringModel => (Some(1.0), Some(3.0)),
        Var::FrictionModel => (Some(0.0), Some(2.0)),
        Var::StopLaw => (Some(1.0), Some(2.0)),
        _ => VARIABLES
            .iter()
            .find(|v| v.var == var && v.causality == Causality::Parameter)
            .and_then(|v| crate::model::parameters::range_of(v.name))
            .map_or((None, None), |r| (r.min, r.max)),
    }
}

/// Value of an Integer output.
pub fn integer_output(o: &Outputs, var: Var) -> Option<i32> {
    match var {
        Var::Sliding => Some(o.sliding),
        Var::StopContacts => Some(o.stop_contacts),
        _ => None,
    }
}

/// The partial derivatives of a Real output or state derivative.
pub fn real_sensitivity(s: &Sensitivities, var: Var) -> Option<Sensitivity> {
    Some(match var {
        Var::X => s.x,
        Var::V => s.v,
        Var::ABody => s.a_body,
        Var::FSpring => s.f_spring,
        Var::FFriction => s.f_friction,
        Var::FBase => s.f_base,
        Var::EDissipated => s.e_dissipated,
        Var::XMax => s.x_max,
        Var::XMin => s.x_min,
        Var::ABodyPeak => s.a_body_peak,
        Var::ABodyMax => s.a_body_max,
        Var::ABodyMin => s.a_body_min,
        Var::FBaseMax => s.f_base_max,
        Var::FBaseMin => s.f_base_min,
        Var::XBase => s.x_base,
        Var::VBase => s.v_base,
        Var::StrokeMargin => s.stroke_margin,
        Var::XOffset => s.x,
        // Records of the run: they change only at the instant they are made.
        Var::TLeftValidRange | Var::TLastStick | Var::ResidualAmplitude => Sensitivity::zeros(),
        Var::DerX => s.derivatives[0],
        Var::DerV => s.derivatives[1],
        Var::DerEDissipated => s.derivatives[2],
        Var::DerXBase => s.derivatives[3],
        Var::DerVBase => s.derivatives[4],
        _ => return None,
    })
}

/// The column of a known in a [`Sensitivity`]: the Model Exchange states and the
/// inputs.
pub fn known_column(var: Var) -> Option<usize> {
    match var {
        Var::X => Some(column::X),
        Var::V => Some(column::V),
        Var::EDissipated => Some(column::E_DISSIPATED),
        Var::XBase => Some(column::X_BASE),
        Var::VBase => Some(column::V_BASE),
        Var::ABase => Some(column::A_BASE),
        Var::FExt => Some(column::F_EXT),
        _ => None,
    }
}

/// The input a variable is, if it is one.
pub fn input_of(var: Var) -> Option<crate::simulation::Input> {
    match var {
        Var::ABase => Some(crate::simulation::Input::BaseAcceleration),
        Var::FExt => Some(crate::simulation::Input::ExternalForce),
        _ => None,
    }
}

/// Value of a Real output.
pub fn real_output(o: &Outputs, var: Var) -> Option<f64> {
    Some(match var {
        Var::X => o.x,
        Var::V => o.v,
        Var::ABody => o.a_body,
        Var::FSpring => o.f_spring,
        Var::FFriction => o.f_friction,
        Var::FBase => o.f_base,
        Var::EDissipated => o.e_dissipated,
        Var::XMax => o.x_max,
        Var::XMin => o.x_min,
        Var::ABodyPeak => o.a_body_peak,
        Var::ABodyMax => o.a_body_max,
        Var::ABodyMin => o.a_body_min,
        Var::FBaseMax => o.f_base_max,
        Var::FBaseMin => o.f_base_min,
        Var::XBase => o.x_base,
        Var::VBase => o.v_base,
        Var::StrokeMargin => o.stroke_margin,
        Var::TLeftValidRange => o.t_left_valid_range,
        Var::TLastStick => o.t_last_stick,
        Var::ResidualAmplitude => o.residual_amplitude,
        Var::XOffset => o.x_offset,
        _ => return None,
    })
}

/// Start value of a parameter or input as the XML declares it (from the defaults).
pub fn start_value(var: Var) -> Option<String> {
    let mut p = Parameters::default();
    if let Some(v) = real_parameter(&mut p, var) {
        return Some(format_real(*v));
    }
    if let Some(v) = integer_parameter(&p, var) {
        return Some(v.to_string());
    }
    if let Some(v) = boolean_parameter(&p, var) {
        return Some(v.to_string());
    }
    input_of(var).map(|_| format_real(0.0))
}

pub use crate::text::{RealText, format_real};

/// Number of variables that are not outputs: the parameters and the input.
const KNOWN_COUNT: usize = {
    let mut count = 0;
    let mut i = 0;
    while i < VARIABLES.len() {
        if !matches!(VARIABLES[i].causality, Causality::Output | Causality::Local) {
            count += 1;
        }
        i += 1;
    }
    count
};

/// Every parameter and the input, in table order: all that decides the state of
/// motion at the start.
const KNOWNS: [Var; KNOWN_COUNT] = {
    let mut knowns = [Var::M; KNOWN_COUNT];
    let (mut i, mut j) = (0, 0);
    while i < VARIABLES.len() {
        if !matches!(VARIABLES[i].causality, Causality::Output | Causality::Local) {
            knowns[j] = VARIABLES[i].var;
            j += 1;
        }
        i += 1;
    }
    knowns
};

/// Which parameters (and the input) an output depends on, for `ModelStructure`.
/// `direct_on_input`: the output changes at once when the input changes (direct
/// feedthrough: through the stuck friction force, or a breakaway of a stuck body;
/// with `m_base > 0` the same outputs depend so on `F_ext`, never `x_base` and
/// `v_base`, which are integrals of it).
pub fn output_dependencies(var: Var) -> (bool, &'static [Var]) {
    use Var::*;
    // The initial x: x_start, or with start_in_equilibrium where the spring carries
    // m (g - a_drive), which the inputs and the base mass decide.
    const START_POSITION: &[Var] = &[
        M,
        G,
        H,
        K,
        D,
        A,
        X0,
        L1,
        L2,
        C1,
        C2,
        Alpha1,
        Alpha2,
        CLin,
        XStart,
        MBase,
        SpringModel,
        StartInEquilibrium,
        ABase,
        FExt,
    ];
    // The start position and the limits.
    const START_MARGIN: &[Var] = &[
        M,
        G,
        H,
        K,
        D,
        A,
        X0,
        L1,
        L2,
        C1,
        C2,
        Alpha1,
        Alpha2,
        CLin,
        XStart,
        MBase,
        XStrokeMax,
        XStrokeMin,
        SpringModel,
        StartInEquilibrium,
        ABase,
        FExt,
    ];
    match var {
        X | XMax | XMin | FSpring | XOffset | InValidRange | TLeftValidRange => {
            (false, START_POSITION)
        }
        StrokeMargin => (false, START_MARGIN),
        StopContacts | ResidualAmplitude => (false, &[]),
        TLastStick => (true, &KNOWNS),
        V => (false, &[VStart]),
        EDissipated | XBase | VBase => (false, &[]),
        ABody | FFriction | FBase | ABodyPeak | ABodyMax | ABodyMin | FBaseMax | FBaseMin
        | Stuck | Sliding => (true, &KNOWNS),
        _ => (false, &[]),
    }
}

/// The continuous states an output depends on (the knowns besides the inputs, for
/// `ModelStructure/Outputs`): the standard's knowns are the inputs, the continuous
/// states and time, in Co-Simulation as in Model Exchange.
pub fn output_state_dependencies(var: Var) -> &'static [Var] {
    use Var::*;
    match var {
        // x_max and x_min follow x while they are reached, and the margin with them.
        X | XMax | XMin | FSpring | XOffset | StrokeMargin => &[X],
        V => &[V],
        EDissipated => &[EDissipated],
        XBase => &[XBase],
        VBase => &[VBase],
        // Through the forces (R(x), f(x), c_v v) and the mode.
        ABody | FFriction | FBase | ABodyPeak | ABodyMax | ABodyMin | FBaseMax | FBaseMin
        | Stuck | Sliding => &[X, V],
        _ => &[],
    }
}

/// What a state derivative depends on, for `ModelStructure/Derivatives` (states and
/// the input) and for `InitialUnknowns` (parameters and the input).
pub fn derivative_dependencies(var: Var) -> Option<(&'static [Var], &'static [Var])> {
    use Var::*;
    Some(match var {
        // der(x) = v
        DerX => (&[V], &[VStart]),
        // M x'' = m (g - a_drive) - R(x) - c_v v - s f(x); 0 while stuck
        DerV => (&[X, V, ABase, FExt], &KNOWNS),
        // (s f(x) + c_v v) v
        DerEDissipated => (&[X, V], &KNOWNS),
        // der(x_base) = v_base
        DerXBase => (&[VBase], &[]),
        // a_b = a_drive - rho x''
        DerVBase => (&[X, V, ABase, FExt], &KNOWNS),
        _ => return None,
    })
}

/// What each event indicator depends on (`model::indicators`, by number), for FMI
/// 3.0's `ModelStructure/EventIndicator`: the stop on `v`, breakaway on `x` and the
/// inputs (the force needed to hold the body at rest), the friction-law kinks on `x`,
/// the jerk on `x`, `v` and the inputs (through `x''`), the stroke limits and the
/// valid range on `x`, the end stop's separation on `x` and `v`.
pub fn indicator_dependencies(indicator: usize) -> &'static [Var] {
    use Var::*;
    match indicator {
        0 => &[V],
        1 => &[X, ABase, FExt],
        2 | 3 | 5..=7 => &[X],
        // The separation function: the penetration's rate and (Kelvin-Voigt) depth.
        8 => &[X, V],
        _ => &[X, V, ABase, FExt],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn real_text_writes_what_debug_writes_without_an_integral_dot_zero() {
        let debug_form = |v: f64| {
            let s = format!("{v:?}");
            s.strip_suffix(".0").map(str::to_owned).unwrap_or(s)
        };
        let mut values = vec![
            0.0,
            -0.0,
            1.0,
            -3.0,
            0.5,
            -0.11,
            1e-7,
            1e15,
            9_999_999_999_999_998.0,
            1e16,
            1.5e16,
            1e17,
            1e300,
            -1e-300,
            f64::MAX,
            f64::MIN_POSITIVE,
            5e-324,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            0.699_922_097_855_268_2,
        ];
        values.extend(
            (0..2000).map(|i| f64::from(i).powf(5.3) * if i % 2 == 0 { 1.0 } else { -1.0 }),
        );
        for v in values {
            assert_eq!(RealText(v).to_string(), debug_form(v), "{v:e}");
        }
    }

    #[test]
    fn lookup_finds_every_variable_and_nothing_else() {
        for v in &VARIABLES {
            assert_eq!(lookup(v.value_reference).map(|f| f.name), Some(v.name));
        }
        let known: Vec<u32> = VARIABLES.iter().map(|v| v.value_reference).collect();
        for vr in (0..500).chain([u32::MAX, 1 << 31]) {
            assert_eq!(lookup(vr).is_some(), known.contains(&vr), "vr {vr}");
        }
    }

    #[test]
    fn value_references_and_names_are_unique() {
        for (i, a) in VARIABLES.iter().enumerate() {
            for b in &VARIABLES[i + 1..] {
                assert_ne!(
                    a.value_reference, b.value_reference,
                    "{} / {}",
                    a.name, b.name
                );
                assert_ne!(a.name, b.name);
                assert_ne!(a.var, b.var);
            }
        }
    }

    #[test]
    fn every_parameter_has_a_start_value_and_every_output_a_getter() {
        let o = crate::Simulation::new(Parameters::default(), 0.0, 1e-8)
            .unwrap()
            .outputs();
        for v in &VARIABLES {
            match v.causality {
                Causality::Parameter | Causality::Input => assert!(start_value(v.var).is_some()),
                Causality::Output => assert!(
                    real_output(&o, v.var).is_some()
                        || integer_output(&o, v.var).is_some()
                        || v.base_type == BaseType::Boolean,
                    "{}",
                    v.name
                ),
                Causality::Local => assert!(STATES.iter().any(|&(_, der)| der == v.var)),
            }
        }
    }

    #[test]
    fn each_event_indicator_depends_on_what_it_declares_and_nothing_else() {
        // Perturb each state and input of a sliding and a stuck body (force coupled, so
        // that F_ext counts, and with a damper, so that the jerk sees v): an indicator
        // that changes must declare the known; a declared known must change some
        // indicator of that number in one of the two cases.
        use crate::simulation::ModelExchange;
        // Variable friction (the kinks count), b0 high enough to hold the body at rest
        // on the ramp.
        // End stops on, so that their indicators depend on x.
        let p = Parameters {
            m_base: 50.0,
            c_v: 400.0,
            b0: 20000.0,
            end_stops: true,
            ..Parameters::default()
        };
        let knowns = [
            Var::X,
            Var::V,
            Var::EDissipated,
            Var::XBase,
            Var::VBase,
            Var::FExt,
        ];
        let mut seen = [[false; 6]; crate::model::indicators::EVENT_INDICATORS];
        for (y, f_ext) in [
            ([0.3, 2.0, 5.0, 0.01, 0.2], -1800.0),
            ([0.1, 0.0, 0.0, 0.0, 0.0], -1890.0),
            // 1 cm into the compression stop, pressing: the separation counts.
            ([0.81, 1.0, 5.0, 0.01, 0.2], -1800.0),
        ] {
            let mut v_start = p;
            v_start.v_start = y[1];
            v_start.x_start = y[0];
            let me = ModelExchange::new(v_start, 0.0, 0.0, f_ext).unwrap();
            assert_eq!(me.mode() == crate::model::Mode::Stuck, y[1] == 0.0);
            let z0 = me.event_indicators();
            for (k, known) in knowns.iter().enumerate() {
                let mut other = me;
                if *known == Var::FExt {
                    other.set_external_force(f_ext + 10.0).unwrap();
                } else {
                    let mut yy = y;
                    yy[k] += 1e-3;
                    other.set_state(yy).unwrap();
                }
                for (i, (a, b)) in z0.iter().zip(other.event_indicators()).enumerate() {
                    if *a != b {
                        seen[i][k] = true;
                        assert!(
                            indicator_dependencies(i).contains(known),
                            "indicator {i} changes with {known:?}"
                        );
                    }
                }
            }
        }
        for (i, row) in seen.iter().enumerate() {
            for (k, known) in knowns.iter().enumerate() {
                if indicator_dependencies(i).contains(known) {
                    assert!(
                        row[k],
                        "indicator {i} declares {known:?} but never changes with it"
                    );
                }
            }
        }
    }

    #[test]
    fn reals_are_written_to_round_trip() {
        assert_eq!(format_real(142.85), "142.85");
        assert_eq!(format_real(0.0), "0");
        assert_eq!(format_real(53500.0), "53500");
        let alpha = 65f64.to_radians();
        assert_eq!(format_real(alpha).parse::<f64>().unwrap(), alpha);
    }
}
