//! The FMI 3.0 interface (Co-Simulation and Model Exchange) over the same instance
//! core, variable table, model and solver as FMI 2.0. It owns only what FMI 3.0 adds
//! or names differently:
//!
//! - `model_description`: the FMI 3.0 `modelDescription.xml`, generated from
//!   [`super::variables::VARIABLES`], [`super::variables::STATES`] and
//!   [`EVENT_INDICATORS`] (typed variables, `time`, the event indicators as variables);
//! - `state_machine`: FMI 3.0's calling-sequence table (Step Mode, Co-Simulation event
//!   mode, intermediate update);
//! - `exports`: the `fmi3*` C functions: argument checks and the mapping onto
//!   [`super::instance::Instance`], whose methods do the work for both versions.
//!
//! The same binary exports both symbol sets (`src/fmi/exports.map`); the FMI 3.0
//! archive holds it under its own platform names (README, "FMI 3.0").

pub mod exports;
pub mod model_description;
pub mod state_machine;

use super::variables::VARIABLES;
use crate::model::indicators::EVENT_INDICATORS;

/// The FMI 3.0 name of an FMI 2.0 function (the instance's messages name the FMI 2.0
/// functions they were written for; an FMI 3.0 instance's logger renames them).
pub fn fmi3_name(fmi2_name: &str) -> Option<String> {
    let rest = fmi2_name.strip_prefix("fmi2")?;
    Some(format!("fmi3{}", fmi3_name_after_prefix(rest)))
}

/// [`fmi3_name`] after its `fmi3` prefix, from the FMI 2.0 name after its `fmi2`.
pub fn fmi3_name_after_prefix(rest: &str) -> &str {
    match rest {
        "GetReal" => "GetFloat64",
        "SetReal" => "SetFloat64",
        "GetInteger" => "GetInt32",
        "SetInteger" => "SetInt32",
        "SetupExperiment" => "EnterInitializationMode",
        "GetDerivatives" => "GetContinuousStateDerivatives",
        "NewDiscreteStates" => "UpdateDiscreteStates",
        "GetFMUstate" => "GetFMUState",
        "SetFMUstate" => "SetFMUState",
        "FreeFMUstate" => "FreeFMUState",
        "SerializedFMUstateSize" => "SerializedFMUStateSize",
        "SerializeFMUstate" => "SerializeFMUState",
        "DeSerializeFMUstate" => "DeserializeFMUState",
        "Instantiate" => "InstantiateCoSimulation",
        other => other,
    }
}

/// `message` with a leading `fmi2<Name>:` replaced by `function`, or (`None`) by the
/// FMI 3.0 name of `fmi2<Name>`.
pub fn renamed(message: &str, function: Option<&str>) -> String {
    match (fmi2_function_prefix(message), function) {
        (Some((_, tail)), Some(f)) => format!("{f}{tail}"),
        (Some((rest_of_name, tail)), None) => {
            format!("fmi3{}{tail}", fmi3_name_after_prefix(rest_of_name))
        }
        (None, _) => message.to_owned(),
    }
}

/// A message's leading `fmi2<Name>:` split as `<Name>` and the rest from the colon
/// on, if it starts with one.
pub fn fmi2_function_prefix(message: &str) -> Option<(&str, &str)> {
    let rest = message.strip_prefix("fmi2")?;
    let end = rest
        .find(|c: char| !c.is_ascii_alphanumeric())
        .unwrap_or(rest.len());
    rest[end..].starts_with(':').then(|| rest.split_at(end))
}

/// Value reference of `time`, FMI 3.0's independent variable (FMI 2.0 has none). Away
/// from the blocks of the variable table (parameters from 0 and 100, inputs from 200,
/// outputs from 300, derivatives from 400), so that new variables there never meet it.
pub const TIME_VALUE_REFERENCE: u32 = 1000;

/// Value reference of event indicator 0; indicator `i` is `FIRST_INDICATOR + i`.
/// FMI 3.0 declares event indicators as Float64 variables (FMI 2.0 only counts them).
pub const FIRST_INDICATOR: u32 = 500;

/// The variables FMI 3.0 has beyond the table: `time` and the event indicators.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Extra {
    Time,
    Indicator(usize),
}

impl Extra {
    /// The extra variable with value reference `vr` (`None`: a table variable or unknown).
    pub fn of(vr: u32) -> Option<Self> {
        if vr == TIME_VALUE_REFERENCE {
            return Some(Self::Time);
        }
        let i = vr.checked_sub(FIRST_INDICATOR)? as usize;
        (i < EVENT_INDICATORS).then_some(Self::Indicator(i))
    }

    pub fn name(self) -> String {
        match self {
            Self::Time => "time".to_owned(),
            Self::Indicator(i) => format!("event_indicator_{i}"),
        }
    }

    pub fn value_reference(self) -> u32 {
        match self {
            Self::Time => TIME_VALUE_REFERENCE,
            Self::Indicator(i) => FIRST_INDICATOR + i as u32,
        }
    }

    /// Every extra variable, `time` first.
    pub fn all() -> impl Iterator<Item = Self> {
        std::iter::once(Self::Time).chain((0..EVENT_INDICATORS).map(Self::Indicator))
    }
}

/// The extra value references collide with no variable of the table (checked by a
/// test, and at compile time for the ranges).
const _: () = {
    let mut i = 0;
    while i < VARIABLES.len() {
        let vr = VARIABLES[i].value_reference;
        assert!(vr != TIME_VALUE_REFERENCE);
        assert!(vr < FIRST_INDICATOR || vr >= FIRST_INDICATOR + EVENT_INDICATORS as u32);
        i += 1;
    }
};
