//! The calling sequences as the standards write them, transcribed by hand from their
//! texts (not from the table in the parent module), and the test of that table
//! against them for every function, interface and state.
//!
//! - FMI 2.0: the tables "x means: call is allowed in the corresponding state" of
//!   section 3.2.3 (Model Exchange) and section 4.2.4 (Co-Simulation), copied cell by
//!   cell as their AsciiDoc sources write them (modelica/fmi-standard, tags v2.0.1,
//!   v2.0.2, v2.0.3 and v2.0.4, `docs/3_2_model_exchange_api.adoc` and
//!   `docs/4_2_co-simulation_api.adoc`). A number in a cell is a condition on the
//!   variable ("1: for a variable with variability != constant that has initial =
//!   exact or approx", "7: always, but retrieved values are usable for debugging
//!   only", ...): the call itself is allowed. The editions differ in one cell only:
//!   fmi2GetNominalsOfContinuousStates in Initialization Mode, empty in 2.0.1 and
//!   2.0.2 and "x" from 2.0.3 on (the errata of modelica/fmi-standard#301). Where
//!   editions differ, a call is allowed if any edition allows it.
//! - FMI 3.0.2: section 2.3 (the common states and the super states "FMU State
//!   Settable" and "Initialized"), section 3.2.1 (Continuous-Time Mode) and section
//!   4.2.1 (Step Mode, Intermediate Update Mode), each state's "Allowed Function
//!   Calls" and its table of "Functions Influencing Equations" (tag v3.0.2,
//!   `docs/2_3_common_states.adoc`, `docs/3_2_model_exchange_api.adoc`,
//!   `docs/4_2_co-simulation_api.adoc`).

use super::{Function as F, Interface, MachineState as S, Version};

/// One row of an FMI 2.0 table: the C function, and its cells from the column after
/// "start, end" on, separated by `|` as in the source. A blank cell is "not allowed".
type Row2 = (&'static str, &'static str);

/// FMI 2.0 for Model Exchange, section 3.2.3, identical in 2.0.1 to 2.0.4 but for the
/// one row given twice below. Columns: instantiated, Initialization Mode, Event Mode,
/// Continuous-Time Mode, terminated, error, fatal.
const FMI2_ME_COLUMNS: [S; 7] = [
    S::Instantiated,
    S::InitializationMode,
    S::EventMode,
    S::ContinuousTimeMode,
    S::Terminated,
    S::Error,
    S::Fatal,
];
const FMI2_ME: &[Row2] = &[
    ("fmi2SetDebugLogging", "x |x |x |x |x |x |"),
    ("fmi2FreeInstance", "x |x |x |x |x |x |"),
    ("fmi2SetupExperiment", "x |  |  |  |  |  |"),
    ("fmi2EnterInitializationMode", "x |  |  |  |  |  |"),
    ("fmi2ExitInitializationMode", "  |x |  |  |  |  |"),
    ("fmi2Terminate", "  |  |x |x |  |  |"),
    ("fmi2Reset", "x |x |x |x |x |x |"),
    ("fmi2GetReal", "  |2 |x |x |x |7 |"),
    ("fmi2GetInteger", "  |2 |x |x |x |7 |"),
    ("fmi2GetBoolean", "  |2 |x |x |x |7 |"),
    ("fmi2GetString", "  |2 |x |x |x |7 |"),
    ("fmi2SetReal", "1 |3 |4 |5 |  |  |"),
    ("fmi2SetInteger", "1 |3 |4 |  |  |  |"),
    ("fmi2SetBoolean", "1 |3 |4 |  |  |  |"),
    ("fmi2SetString", "1 |3 |4 |  |  |  |"),
    ("fmi2GetFMUstate", "x |x |x |x |x |7 |"),
    ("fmi2SetFMUstate", "x |x |x |x |x |x |"),
    ("fmi2FreeFMUstate", "x |x |x |x |x |x |"),
    ("fmi2SerializedFMUstateSize", "x |x |x |x |x |x |"),
    ("fmi2SerializeFMUstate", "x |x |x |x |x |x |"),
    ("fmi2DeSerializeFMUstate", "x |x |x |x |x |x |"),
    ("fmi2GetDirectionalDerivative", "  |x |x |x |x |7 |"),
    ("fmi2EnterEventMode", "  |  |x |x |  |  |"),
    ("fmi2NewDiscreteStates", "  |  |x |  |  |  |"),
    ("fmi2EnterContinuousTimeMode", "  |  |x |  |  |  |"),
    ("fmi2CompletedIntegratorStep", "  |  |  |x |  |  |"),
    // 8: "only for a Pure Discrete-Time FMU. This exits the current event mode and
    // sets the time for the next event instant".
    ("fmi2SetTime", "  |  |8 |x |  |  |"),
    ("fmi2SetContinuousStates", "  |  |  |x |  |  |"),
    ("fmi2GetEventIndicators", "  |x |x |x |x |7 |"),
    ("fmi2GetContinuousStates", "  |x |x |x |x |7 |"),
    ("fmi2GetDerivatives", "  |x |x |x |x |7 |"),
    // 2.0.1 and 2.0.2:
    ("fmi2GetNominalsOfContinuousStates", "x |  |x |x |x |7 |"),
    // 2.0.3 and 2.0.4:
    ("fmi2GetNominalsOfContinuousStates", "x |x |x |x |x |7 |"),
];

/// FMI 2.0 for Co-Simulation, section 4.2.4, identical in 2.0.1 to 2.0.4. Columns:
/// instantiated, Initialization Mode, stepComplete, stepInProgress, stepFailed,
/// stepCanceled, terminated, error, fatal.
const FMI2_CS_COLUMNS: [S; 9] = [
    S::Instantiated,
    S::InitializationMode,
    S::StepComplete,
    S::StepInProgress,
    S::StepFailed,
    S::StepCanceled,
    S::Terminated,
    S::Error,
    S::Fatal,
];
const FMI2_CS: &[Row2] = &[
    ("fmi2SetDebugLogging", "x |x |x |x |x |x |x |x |"),
    ("fmi2FreeInstance", "x |x |x |  |x |x |x |x |"),
    ("fmi2SetupExperiment", "x |  |  |  |  |  |  |  |"),
    ("fmi2EnterInitializationMode", "x |  |  |  |  |  |  |  |"),
    ("fmi2ExitInitializationMode", "  |x |  |  |  |  |  |  |"),
    ("fmi2Terminate", "  |  |x |  |x |  |  |  |"),
    ("fmi2Reset", "x |x |x |  |x |x |x |x |"),
    ("fmi2GetReal", "  |2 |x |  |8 |7 |x |7 |"),
    ("fmi2GetInteger", "  |2 |x |  |8 |7 |x |7 |"),
    ("fmi2GetBoolean", "  |2 |x |  |8 |7 |x |7 |"),
    ("fmi2GetString", "  |2 |x |  |8 |7 |x |7 |"),
    ("fmi2SetReal", "1 |3 |6 |  |  |  |  |  |"),
    ("fmi2SetInteger", "1 |3 |6 |  |  |  |  |  |"),
    ("fmi2SetBoolean", "1 |3 |6 |  |  |  |  |  |"),
    ("fmi2SetString", "1 |3 |6 |  |  |  |  |  |"),
    ("fmi2GetFMUstate", "x |x |x |  |8 |7 |x |7 |"),
    ("fmi2SetFMUstate", "x |x |x |  |x |x |x |x |"),
    ("fmi2FreeFMUstate", "x |x |x |  |x |x |x |x |"),
    ("fmi2SerializedFMUstateSize", "x |x |x |  |x |x |x |x |"),
    ("fmi2SerializeFMUstate", "x |x |x |  |x |x |x |x |"),
    ("fmi2DeSerializeFMUstate", "x |x |x |  |x |x |x |x |"),
    ("fmi2GetDirectionalDerivative", "  |x |x |  |8 |7 |x |7 |"),
    ("fmi2SetRealInputDerivatives", "x |x |x |  |  |  |  |  |"),
    ("fmi2GetRealOutputDerivatives", "  |  |x |  |8 |x |x |7 |"),
    ("fmi2DoStep", "  |  |x |  |  |  |  |  |"),
    ("fmi2CancelStep", "  |  |  |x |  |  |  |  |"),
    ("fmi2GetStatus", "  |  |x |x |x |  |x |  |"),
    ("fmi2GetRealStatus", "  |  |x |x |x |  |x |  |"),
    ("fmi2GetIntegerStatus", "  |  |x |x |x |  |x |  |"),
    ("fmi2GetBooleanStatus", "  |  |x |x |x |  |x |  |"),
    ("fmi2GetStringStatus", "  |  |x |x |x |  |x |  |"),
];

/// The FMI 3.0.2 states this FMU's instances can be in, with the calls each allows.
/// `me` / `cs`: the interface a state belongs to. The lists are the union of the
/// state's own "Allowed Function Calls", those of the super states it lies in, and the
/// functions its table names as influencing its equations.
struct State3 {
    /// Section of FMI 3.0.2 (in the messages of the test).
    section: &'static str,
    /// The states of this FMU that are this state of the standard.
    ours: &'static [S],
    me: bool,
    cs: bool,
    calls: &'static [&'static str],
}

/// Super state "FMU State Settable" (2.3.1): every state of an instance but fatal
/// (a function returning fmi3Error leads to Terminated, within this super state).
const SETTABLE: &[&str] = &[
    "fmi3SetDebugLogging",
    "fmi3Reset",
    "fmi3FreeInstance",
    "fmi3GetFMUState",
    "fmi3SetFMUState",
    "fmi3FreeFMUState",
    "fmi3SerializedFMUStateSize",
    "fmi3SerializeFMUState",
    "fmi3DeserializeFMUState",
];
/// Super state "Initialized" (2.3.4): Event Mode, Continuous-Time Mode, Step Mode,
/// Intermediate Update Mode.
const INITIALIZED: &[&str] = &["fmi3GetNominalsOfContinuousStates", "fmi3Terminate"];

/// The state's calls in the standard: its own, and its super states'.
fn calls3(state: &State3, initialized: bool) -> Vec<&'static str> {
    let mut calls: Vec<&str> = SETTABLE.to_vec();
    if initialized {
        calls.extend_from_slice(INITIALIZED);
    }
    calls.extend_from_slice(state.calls);
    calls
}

/// The Get and Set functions of the types this FMU has variables of.
const GET3: [&str; 3] = ["fmi3GetFloat64", "fmi3GetInt32", "fmi3GetBoolean"];
const SET3: [&str; 3] = ["fmi3SetFloat64", "fmi3SetInt32", "fmi3SetBoolean"];

/// The states outside "Initialized", then those in it.
const FMI3_STATES: &[(State3, bool)] = &[
    (
        State3 {
            section: "2.3.2 Instantiated",
            ours: &[S::Instantiated],
            me: true,
            cs: true,
            calls: &[
                // "Set variables (v_initial=exact or v_initial=approx) and v_variability!=constant".
                "fmi3SetFloat64",
                "fmi3SetInt32",
                "fmi3SetBoolean",
                // "Get variable start values as defined in modelDescription.xml".
                "fmi3GetFloat64",
                "fmi3GetInt32",
                "fmi3GetBoolean",
                // "This function can only be called in Model Exchange": see ME_ONLY.
                "fmi3GetNumberOfContinuousStates",
                "fmi3GetNumberOfEventIndicators",
                "fmi3EnterInitializationMode",
            ],
        },
        false,
    ),
    (
        State3 {
            section: "2.3.3 Initialization Mode",
            ours: &[S::InitializationMode],
            me: true,
            cs: true,
            calls: &[
                "fmi3SetFloat64",
                "fmi3SetInt32",
                "fmi3SetBoolean",
                "fmi3GetFloat64",
                "fmi3GetInt32",
                "fmi3GetBoolean",
                "fmi3GetContinuousStateDerivatives",
                "fmi3GetContinuousStates",
                "fmi3GetNominalsOfContinuousStates",
                "fmi3GetDirectionalDerivative",
                "fmi3GetAdjointDerivative",
                "fmi3GetEventIndicators",
                "fmi3ExitInitializationMode",
            ],
        },
        false,
    ),
    (
        State3 {
            section: "2.3.5 Event Mode",
            ours: &[S::EventMode],
            me: true,
            cs: true,
            calls: &[
                "fmi3SetFloat64",
                "fmi3SetInt32",
                "fmi3SetBoolean",
                "fmi3GetFloat64",
                "fmi3GetInt32",
                "fmi3GetBoolean",
                "fmi3GetDirectionalDerivative",
                "fmi3GetAdjointDerivative",
                "fmi3GetContinuousStates",
                "fmi3GetContinuousStateDerivatives",
                "fmi3GetEventIndicators",
                "fmi3GetNumberOfContinuousStates",
                "fmi3GetNumberOfEventIndicators",
                "fmi3EvaluateDiscreteStates",
                "fmi3UpdateDiscreteStates",
                "fmi3EnterContinuousTimeMode",
                "fmi3EnterStepMode",
            ],
        },
        true,
    ),
    (
        State3 {
            section: "3.2.1 Continuous-Time Mode",
            ours: &[S::ContinuousTimeMode],
            me: true,
            cs: false,
            calls: &[
                "fmi3SetTime",
                // "Only for variables with causality = input and variability =
                // continuous, and continuous-time states": this FMU's are Float64.
                "fmi3SetFloat64",
                "fmi3GetFloat64",
                "fmi3GetInt32",
                "fmi3GetBoolean",
                "fmi3SetContinuousStates",
                "fmi3GetContinuousStates",
                "fmi3GetContinuousStateDerivatives",
                "fmi3GetEventIndicators",
                "fmi3CompletedIntegratorStep",
                "fmi3EnterEventMode",
                "fmi3GetDirectionalDerivative",
                "fmi3GetAdjointDerivative",
            ],
        },
        true,
    ),
    (
        State3 {
            section: "4.2.1 Step Mode",
            ours: &[S::StepComplete],
            me: false,
            cs: true,
            calls: &[
                // "causality = input, or causality = parameter and variability = tunable".
                "fmi3SetFloat64",
                "fmi3SetInt32",
                "fmi3SetBoolean",
                "fmi3GetFloat64",
                "fmi3GetInt32",
                "fmi3GetBoolean",
                "fmi3GetOutputDerivatives",
                "fmi3GetDirectionalDerivative",
                "fmi3GetAdjointDerivative",
                "fmi3DoStep",
                "fmi3EnterEventMode",
            ],
        },
        true,
    ),
    (
        State3 {
            section: "2.3.8 Terminated (also where fmi3Error leads: 2.3.1)",
            ours: &[S::Terminated, S::Error],
            me: true,
            cs: true,
            calls: &[
                "fmi3GetFloat64",
                "fmi3GetInt32",
                "fmi3GetBoolean",
                "fmi3GetContinuousStateDerivatives",
                "fmi3GetContinuousStates",
                "fmi3GetNominalsOfContinuousStates",
                "fmi3GetEventIndicators",
                "fmi3GetDirectionalDerivative",
                "fmi3GetAdjointDerivative",
                "fmi3GetOutputDerivatives",
            ],
        },
        false,
    ),
    (
        // Get, Set and GetOutputDerivatives only "for intermediate variables", those
        // declared intermediateUpdate="true": this FMU declares none. The state lies
        // inside the super states (figure "Calling sequence of Co-Simulation C
        // functions"), whose calls would re-enter the FMU from inside its own
        // fmi3DoStep: see RESTRICTIONS.
        State3 {
            section: "4.2.2 Intermediate Update Mode",
            ours: &[S::IntermediateUpdate],
            me: false,
            cs: true,
            calls: &[],
        },
        true,
    ),
];

/// FMI 3.0.2 functions of one interface only ("This function can only be called in
/// Model Exchange", "Not allowed in Co-Simulation", "In Model Exchange only", "in
/// Co-Simulation").
const ME_ONLY: &[&str] = &[
    "fmi3GetNumberOfContinuousStates",
    "fmi3GetNumberOfEventIndicators",
    "fmi3GetContinuousStateDerivatives",
    "fmi3GetContinuousStates",
    "fmi3GetNominalsOfContinuousStates",
    "fmi3GetEventIndicators",
    "fmi3EnterContinuousTimeMode",
    "fmi3SetTime",
    "fmi3SetContinuousStates",
    "fmi3CompletedIntegratorStep",
];
const CS_ONLY: &[&str] = &[
    "fmi3EnterStepMode",
    "fmi3DoStep",
    "fmi3GetOutputDerivatives",
];

/// Calls this FMU allows where the standard's text does not, each harmless: the call
/// changes nothing the standard's sequence relies on, and refusing it would move the
/// instance to the error state and lose the importer's run. (function, interface,
/// state, why).
const EXTENSIONS: &[(&str, Interface, S, &str)] = &[
    (
        "fmi2FreeInstance",
        Interface::CoSimulation,
        S::Fatal,
        "freeing is always safe: a host that tidies up after a fatal error does not leak",
    ),
    (
        "fmi2FreeInstance",
        Interface::ModelExchange,
        S::Fatal,
        "as in Co-Simulation",
    ),
    (
        "fmi3FreeInstance",
        Interface::CoSimulation,
        S::Fatal,
        "as in FMI 2.0",
    ),
    (
        "fmi3FreeInstance",
        Interface::ModelExchange,
        S::Fatal,
        "as in FMI 2.0",
    ),
    (
        "fmi3SetTime",
        Interface::ModelExchange,
        S::EventMode,
        "one row with fmi2SetTime, which FMI 2.0 allows there (footnote 8); the \
         Reference FMUs accept both",
    ),
    (
        "fmi3GetNominalsOfContinuousStates",
        Interface::ModelExchange,
        S::Instantiated,
        "one row with fmi2GetNominalsOfContinuousStates, which FMI 2.0 allows there; \
         the nominals are constants",
    ),
    (
        "fmi3GetNumberOfContinuousStates",
        Interface::ModelExchange,
        S::InitializationMode,
        "a count fixed by the model description, harmless anywhere (fmi-sim and the \
         Reference FMUs ask in any state)",
    ),
    (
        "fmi3GetNumberOfContinuousStates",
        Interface::ModelExchange,
        S::ContinuousTimeMode,
        "as in Initialization Mode",
    ),
    (
        "fmi3GetNumberOfContinuousStates",
        Interface::ModelExchange,
        S::Terminated,
        "as in Initialization Mode",
    ),
    (
        "fmi3GetNumberOfContinuousStates",
        Interface::ModelExchange,
        S::Error,
        "as in Initialization Mode",
    ),
    (
        "fmi3GetNumberOfEventIndicators",
        Interface::ModelExchange,
        S::InitializationMode,
        "as fmi3GetNumberOfContinuousStates",
    ),
    (
        "fmi3GetNumberOfEventIndicators",
        Interface::ModelExchange,
        S::ContinuousTimeMode,
        "as fmi3GetNumberOfContinuousStates",
    ),
    (
        "fmi3GetNumberOfEventIndicators",
        Interface::ModelExchange,
        S::Terminated,
        "as fmi3GetNumberOfContinuousStates",
    ),
    (
        "fmi3GetNumberOfEventIndicators",
        Interface::ModelExchange,
        S::Error,
        "as fmi3GetNumberOfContinuousStates",
    ),
];

/// Calls the standard's text allows that this FMU refuses, each a call no importer can
/// make sensibly: inside the FMU's own intermediate-update callback, the super states'
/// calls would free, reset, terminate or overwrite the instance from inside its
/// fmi3DoStep. FMI 3.0.2 4.2.2 itself lists for Intermediate Update Mode only Get,
/// Set and GetOutputDerivatives of intermediate variables; the Reference FMUs refuse
/// fmi3Terminate there too. (function, interface, state)
const RESTRICTIONS: &[(&str, Interface, S)] = &[
    ("fmi3Reset", Interface::CoSimulation, S::IntermediateUpdate),
    (
        "fmi3FreeInstance",
        Interface::CoSimulation,
        S::IntermediateUpdate,
    ),
    (
        "fmi3GetFMUState",
        Interface::CoSimulation,
        S::IntermediateUpdate,
    ),
    (
        "fmi3SetFMUState",
        Interface::CoSimulation,
        S::IntermediateUpdate,
    ),
    (
        "fmi3FreeFMUState",
        Interface::CoSimulation,
        S::IntermediateUpdate,
    ),
    (
        "fmi3SerializedFMUStateSize",
        Interface::CoSimulation,
        S::IntermediateUpdate,
    ),
    (
        "fmi3SerializeFMUState",
        Interface::CoSimulation,
        S::IntermediateUpdate,
    ),
    (
        "fmi3DeserializeFMUState",
        Interface::CoSimulation,
        S::IntermediateUpdate,
    ),
    (
        "fmi3Terminate",
        Interface::CoSimulation,
        S::IntermediateUpdate,
    ),
];

/// Which group of the parent module's table each C function is gated by (the
/// exports' choice, a fact about this code, not about the standard).
fn group(name: &str) -> F {
    match name {
        "fmi2SetDebugLogging" | "fmi3SetDebugLogging" => F::SetDebugLogging,
        "fmi2FreeInstance" | "fmi3FreeInstance" => F::FreeInstance,
        "fmi2SetupExperiment" | "fmi2EnterInitializationMode" | "fmi3EnterInitializationMode" => {
            F::EnterInitializationMode
        }
        "fmi2ExitInitializationMode" | "fmi3ExitInitializationMode" => F::ExitInitializationMode,
        "fmi2Terminate" | "fmi3Terminate" => F::Terminate,
        "fmi2Reset" | "fmi3Reset" => F::Reset,
        "fmi2GetReal" | "fmi2GetInteger" | "fmi2GetBoolean" | "fmi2GetString" => F::Get,
        "fmi3GetFloat64" | "fmi3GetInt32" | "fmi3GetBoolean" => F::Fmi3Get,
        "fmi2SetReal" | "fmi3SetFloat64" => F::SetReal,
        "fmi2SetInteger" | "fmi2SetBoolean" | "fmi2SetString" | "fmi3SetInt32"
        | "fmi3SetBoolean" => F::SetDiscrete,
        "fmi2GetFMUstate"
        | "fmi2SetFMUstate"
        | "fmi2FreeFMUstate"
        | "fmi2SerializedFMUstateSize"
        | "fmi2SerializeFMUstate"
        | "fmi2DeSerializeFMUstate"
        | "fmi3GetFMUState"
        | "fmi3SetFMUState"
        | "fmi3FreeFMUState"
        | "fmi3SerializedFMUStateSize"
        | "fmi3SerializeFMUState"
        | "fmi3DeserializeFMUState" => F::FmuState,
        "fmi2GetDirectionalDerivative"
        | "fmi3GetDirectionalDerivative"
        | "fmi3GetAdjointDerivative" => F::Derivatives,
        "fmi2SetRealInputDerivatives" => F::SetRealInputDerivatives,
        "fmi2GetRealOutputDerivatives" | "fmi3GetOutputDerivatives" => F::GetOutputDerivatives,
        "fmi2DoStep" | "fmi3DoStep" => F::DoStep,
        "fmi2CancelStep" => F::CancelStep,
        "fmi2GetStatus"
        | "fmi2GetRealStatus"
        | "fmi2GetIntegerStatus"
        | "fmi2GetBooleanStatus"
        | "fmi2GetStringStatus" => F::GetStatus,
        "fmi2EnterEventMode" => F::Fmi2EnterEventMode,
        "fmi3EnterEventMode" => F::Fmi3EnterEventMode,
        "fmi2NewDiscreteStates" => F::NewDiscreteStates,
        "fmi3UpdateDiscreteStates" | "fmi3EvaluateDiscreteStates" => F::UpdateDiscreteStates,
        "fmi2EnterContinuousTimeMode" | "fmi3EnterContinuousTimeMode" => F::EnterContinuousTimeMode,
        "fmi3EnterStepMode" => F::EnterStepMode,
        "fmi2CompletedIntegratorStep" | "fmi3CompletedIntegratorStep" => F::CompletedIntegratorStep,
        "fmi2SetTime" | "fmi3SetTime" => F::SetTime,
        "fmi2SetContinuousStates" | "fmi3SetContinuousStates" => F::SetContinuousStates,
        "fmi2GetEventIndicators"
        | "fmi2GetContinuousStates"
        | "fmi3GetEventIndicators"
        | "fmi3GetContinuousStates" => F::GetEventIndicators,
        "fmi2GetDerivatives" | "fmi3GetContinuousStateDerivatives" => F::GetDerivatives,
        "fmi2GetNominalsOfContinuousStates" | "fmi3GetNominalsOfContinuousStates" => {
            F::GetNominalsOfContinuousStates
        }
        "fmi3GetNumberOfContinuousStates" | "fmi3GetNumberOfEventIndicators" => F::GetNumberOf,
        _ => panic!("{name}: not a function of the fixture"),
    }
}

/// What the standard says of one call: (version, function, interface, state) ->
/// allowed. `None`: the function is not the interface's.
struct Standard {
    entries: Vec<(Version, &'static str, Interface, S, bool)>,
    /// Functions of each version, with the interfaces they belong to.
    functions: Vec<(Version, &'static str, Interface)>,
}

fn parse_row(cells: &str, columns: &[S]) -> Vec<(S, bool)> {
    let cells: Vec<&str> = cells.split('|').collect();
    // The last cell is the one after the final `|` (the table's last column).
    assert_eq!(cells.len(), columns.len(), "{cells:?}");
    columns
        .iter()
        .zip(cells)
        .map(|(&s, c)| (s, !c.trim().is_empty()))
        .collect()
}

fn standard() -> Standard {
    let mut entries = Vec::new();
    let mut functions = Vec::new();
    for (interface, table, columns) in [
        (Interface::ModelExchange, FMI2_ME, &FMI2_ME_COLUMNS[..]),
        (Interface::CoSimulation, FMI2_CS, &FMI2_CS_COLUMNS[..]),
    ] {
        for &(name, cells) in table {
            if !functions.contains(&(Version::Fmi2, name, interface)) {
                functions.push((Version::Fmi2, name, interface));
            }
            for (state, allowed) in parse_row(cells, columns) {
                entries.push((Version::Fmi2, name, interface, state, allowed));
            }
        }
    }
    let mut names3: Vec<&str> = FMI3_STATES
        .iter()
        .flat_map(|(s, init)| calls3(s, *init))
        .collect();
    names3.sort_unstable();
    names3.dedup();
    for interface in [Interface::ModelExchange, Interface::CoSimulation] {
        for &name in &names3 {
            let of_interface = match interface {
                Interface::ModelExchange => !CS_ONLY.contains(&name),
                Interface::CoSimulation => !ME_ONLY.contains(&name),
            };
            if !of_interface {
                continue;
            }
            functions.push((Version::Fmi3, name, interface));
            for (state, initialized) in FMI3_STATES {
                let of_state = match interface {
                    Interface::ModelExchange => state.me,
                    Interface::CoSimulation => state.cs,
                };
                if !of_state {
                    continue;
                }
                let allowed = calls3(state, *initialized).contains(&name);
                for &s in state.ours {
                    entries.push((Version::Fmi3, name, interface, s, allowed));
                }
            }
            // Fatal: "The state is left by either calling fmi3FreeInstance or when any
            // of the functions called during FMU State Settable returns fmi3Fatal":
            // nothing is allowed after it.
            entries.push((Version::Fmi3, name, interface, S::Fatal, false));
        }
    }
    Standard { entries, functions }
}

/// Where the standard writes what it says of `state`.
fn where_written(version: Version, interface: Interface, state: S) -> &'static str {
    match (version, interface) {
        (Version::Fmi2, Interface::ModelExchange) => "FMI 2.0.1-2.0.4 section 3.2.3",
        (Version::Fmi2, Interface::CoSimulation) => "FMI 2.0.1-2.0.4 section 4.2.4",
        (Version::Fmi3, _) => FMI3_STATES
            .iter()
            .find(|(s, _)| s.ours.contains(&state))
            .map_or("FMI 3.0.2 section 2.3.1 (fatal)", |(s, _)| s.section),
    }
}

/// Every function of both versions, both interfaces, in every state the standard
/// defines: allowed by the table exactly where any edition allows it, but for the
/// listed extensions and restrictions; and a function of the other interface refused
/// as such in every state.
#[test]
fn the_table_is_the_standards_for_every_function_interface_and_state() {
    let std = standard();
    let mut differences = Vec::new();
    let mut extensions_seen = Vec::new();
    // Any edition allows: OR over duplicate rows (fmi2GetNominalsOfContinuousStates).
    let mut keys: Vec<(Version, &str, Interface, S)> = std
        .entries
        .iter()
        .map(|&(v, n, i, s, _)| (v, n, i, s))
        .collect();
    keys.sort_unstable_by_key(|&(v, n, i, s)| (v as u8, n, i as u8, s.code()));
    keys.dedup();
    for (version, name, interface, state) in keys {
        let standard_allows = std
            .entries
            .iter()
            .any(|&(v, n, i, s, a)| (v, n, i, s) == (version, name, interface, state) && a);
        let ours = group(name).is_allowed_in(interface, state);
        let extension = EXTENSIONS
            .iter()
            .any(|&(n, i, s, _)| (n, i, s) == (name, interface, state));
        let restriction = RESTRICTIONS.contains(&(name, interface, state));
        if extension {
            extensions_seen.push((name, interface, state));
        }
        let expected = (standard_allows && !restriction) || extension;
        if ours != expected {
            differences.push(format!(
                "{name} ({interface:?}) in {} ({}): the standard {}, the table {}",
                state.name_in(version),
                where_written(version, interface, state),
                if standard_allows {
                    "allows it"
                } else {
                    "does not"
                },
                if ours { "allows it" } else { "refuses it" }
            ));
        }
    }
    assert!(differences.is_empty(), "{}", differences.join("\n"));
    // Every listed extension is one (the list does not outlive the table).
    for &(n, i, s, why) in EXTENSIONS {
        assert!(
            extensions_seen.contains(&(n, i, s)),
            "extension {n} {i:?} {s:?} ({why}) is not in the standard's states"
        );
        let std_allows = std
            .entries
            .iter()
            .any(|&(_, name, int, st, a)| (name, int, st) == (n, i, s) && a);
        assert!(
            !std_allows,
            "{n} {i:?} {s:?}: the standard allows it already"
        );
    }
    // A function of one interface only is refused as the other interface's.
    for version in [Version::Fmi2, Version::Fmi3] {
        let names: Vec<&str> = std
            .functions
            .iter()
            .filter(|f| f.0 == version)
            .map(|f| f.1)
            .collect();
        for &name in &names {
            for interface in [Interface::ModelExchange, Interface::CoSimulation] {
                let belongs = std.functions.contains(&(version, name, interface));
                if belongs {
                    continue;
                }
                for state in S::ALL {
                    assert_eq!(
                        group(name).check(interface, state),
                        Err(super::Refusal::Interface),
                        "{name} is not a function of {interface:?}"
                    );
                }
            }
        }
    }
}

/// The fixture itself: its FMI 2.0 rows have one cell per column, the editions
/// differ where the errata say, and the FMI 3.0 lists name only functions this FMU
/// exports.
#[test]
fn the_fixture_reads_as_the_standard_writes_it() {
    // fmi2GetNominalsOfContinuousStates in Initialization Mode: 2.0.1/2.0.2 empty,
    // 2.0.3/2.0.4 "x" (modelica/fmi-standard#301).
    let rows: Vec<_> = FMI2_ME
        .iter()
        .filter(|r| r.0 == "fmi2GetNominalsOfContinuousStates")
        .map(|r| parse_row(r.1, &FMI2_ME_COLUMNS))
        .collect();
    assert_eq!(rows.len(), 2);
    assert!(!rows[0][1].1 && rows[1][1].1);
    for (name, _) in FMI2_ME.iter().chain(FMI2_CS) {
        group(name);
    }
    for (state, init) in FMI3_STATES {
        for name in calls3(state, *init) {
            group(name);
        }
    }
    for name in GET3.iter().chain(&SET3) {
        assert_eq!(
            group(name).belongs_to(Interface::CoSimulation),
            group(name).belongs_to(Interface::ModelExchange)
        );
    }
}
