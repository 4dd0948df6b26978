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

/// The FMI 3.0 name of an FMI 2.0 function, both without their `fmi2`/`fmi3` prefix
/// (the instance's messages name the FMI 2.0 functions they were written for; an
/// FMI 3.0 instance's logger renames them).
fn fmi3_name_after_prefix(rest: &str) -> &str {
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
    let mut out = String::with_capacity(message.len() + 8);
    // Writing to a String cannot fail.
    let _ = write_renamed(&mut out, message, function);
    out
}

/// [`renamed`], written to `out` (a buffer on the stack, for a message logged
/// inside a step).
pub fn write_renamed(
    out: &mut (impl std::fmt::Write + ?Sized),
    message: &str,
    function: Option<&str>,
) -> std::fmt::Result {
    let Some(rest) = message.strip_prefix("fmi2") else {
        return out.write_str(message);
    };
    let end = rest
        .find(|c: char| !c.is_ascii_alphanumeric())
        .unwrap_or(rest.len());
    let (name, tail) = rest.split_at(end);
    match function {
        _ if !tail.starts_with(':') => out.write_str(message),
        Some(f) => write!(out, "{f}{tail}"),
        None => write!(out, "fmi3{}{tail}", fmi3_name_after_prefix(name)),
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_leading_fmi2_function_name_is_renamed_and_nothing_else() {
        let r = |m: &str| renamed(m, None);
        assert_eq!(
            r("fmi2GetReal: vr 7 is not a Real"),
            "fmi3GetFloat64: vr 7 is not a Real"
        );
        assert_eq!(
            r("fmi2DoStep: x reached -0.05 m"),
            "fmi3DoStep: x reached -0.05 m"
        );
        assert_eq!(r("fmi2: bare prefix"), "fmi3: bare prefix");
        // No colon after the name, or no prefix: unchanged.
        assert_eq!(r("fmi2GetReal failed"), "fmi2GetReal failed");
        assert_eq!(r("stop (v = 0) at t = 0.1"), "stop (v = 0) at t = 0.1");
        // The function actually called, when given, replaces the FMI 2.0 name.
        assert_eq!(
            renamed("fmi2SetReal: value[] is NULL", Some("fmi3SetFloat64")),
            "fmi3SetFloat64: value[] is NULL"
        );
        assert_eq!(renamed("no prefix", Some("fmi3DoStep")), "no prefix");
    }
}
