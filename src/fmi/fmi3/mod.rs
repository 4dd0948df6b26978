//! The FMI 3.0 interface (Co-Simulation and Model Exchange) over the same instance
//! core, variable table, model and solver as FMI 2.0. It owns only what FMI 3.0 adds
//! or names differently:
//!
//! - `model_description`: the FMI 3.0 `modelDescription.xml`, generated from
//!   [`super::variables::VARIABLES`], [`super::variables::STATES`] and
//!   [`EVENT_INDICATORS`] (typed variables, `time`, the event indicators as variables);
//! - `exports`: the `fmi3*` C functions: argument checks and the mapping onto
//!   [`super::instance::Instance`], whose methods do the work for both versions,
//!   through the gate of [`super::glue`] and the one calling-sequence table of
//!   [`super::state_machine`] (which knows FMI 3.0's Step Mode, Co-Simulation event
//!   mode and Intermediate Update Mode).
//!
//! The same binary exports both symbol sets (`src/fmi/exports.map`); the FMI 3.0
//! archive holds it under its own platform names (README, "FMI 3.0").

pub mod exports;
pub mod model_description;

use super::variables::VARIABLES;
use crate::model::indicators::EVENT_INDICATORS;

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
