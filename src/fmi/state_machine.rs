//! The calling sequence of both FMI versions and both interfaces as one table:
//! for each function, the set of instance states in which it may be called, per
//! interface (Co-Simulation, Model Exchange). FMI 2.0.4, sections 4.2.4 (CS) and
//! 3.2.3 (ME); FMI 3.0.2, sections 2.3 (common states), 3.2 (ME) and 4.2 (CS).
//!
//! Every exported function of both versions is checked against this table by the one
//! gate in [`super::glue`] before its body runs, in the style of the FMI Reference
//! FMUs' `BEGIN_FUNCTION`: a function of the other interface has an empty set there
//! and is refused with a message naming the interface; a function of this interface
//! called in a state outside its set is refused as an illegal call. No function body
//! checks the interface again.
//!
//! Where FMI 2.0 and 3.0 treat a function alike, one [`Function`] stands for both;
//! where they differ (fmi3Get{Type} in `instantiated`, fmi2EnterEventMode in event
//! mode), each has its own.

/// Which interface an instance was instantiated for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Interface {
    CoSimulation,
    ModelExchange,
}

impl Interface {
    pub fn name(self) -> &'static str {
        match self {
            Self::CoSimulation => "Co-Simulation",
            Self::ModelExchange => "Model Exchange",
        }
    }

    /// The states an instance of this interface can be in (of either FMI version).
    const fn states(self) -> u16 {
        match self {
            Self::CoSimulation => CS_STATES,
            Self::ModelExchange => ME_STATES,
        }
    }

    /// Whether an instance of this interface can be in `state`.
    pub fn reaches(self, state: MachineState) -> bool {
        self.states() & state.bit() != 0
    }
}

/// The FMI version of the C function called (for the names of the states in messages).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Version {
    Fmi2,
    Fmi3,
}

/// States of an instance. `fmi2DoStep` here is synchronous, so `StepInProgress` is
/// never entered, but the table keeps it to stay the standard's. `EventMode` is Model
/// Exchange's and FMI 3.0 Co-Simulation's (with `eventModeUsed`); `ContinuousTimeMode`
/// is Model Exchange's. `StepComplete` is FMI 3.0's Step Mode. `StepFailed` is also
/// this FMU's state after fmi3DoStep returned fmi3Discard: FMI 3.0 has no such state,
/// but only reading, FMU state, terminate, reset and free make sense there (a step
/// cannot go on from where it failed). `IntermediateUpdate` exists only while the FMU
/// is inside the importer's FMI 3.0 `intermediateUpdate` callback; it is never stored
/// in an FMU state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MachineState {
    Instantiated,
    InitializationMode,
    StepComplete,
    StepInProgress,
    StepFailed,
    StepCanceled,
    Terminated,
    Error,
    Fatal,
    EventMode,
    ContinuousTimeMode,
    IntermediateUpdate,
}

impl MachineState {
    /// Every state, in the order of their codes.
    pub const ALL: [Self; 12] = [
        Self::Instantiated,
        Self::InitializationMode,
        Self::StepComplete,
        Self::StepInProgress,
        Self::StepFailed,
        Self::StepCanceled,
        Self::Terminated,
        Self::Error,
        Self::Fatal,
        Self::EventMode,
        Self::ContinuousTimeMode,
        Self::IntermediateUpdate,
    ];

    const fn bit(self) -> u16 {
        1 << (self as u16)
    }

    /// The state's name as FMI 2.0 calls it.
    pub fn name(self) -> &'static str {
        match self {
            Self::Instantiated => "instantiated",
            Self::InitializationMode => "initializationMode",
            Self::StepComplete => "stepComplete",
            Self::StepInProgress => "stepInProgress",
            Self::StepFailed => "stepFailed",
            Self::StepCanceled => "stepCanceled",
            Self::Terminated => "terminated",
            Self::Error => "error",
            Self::Fatal => "fatal",
            Self::EventMode => "eventMode",
            Self::ContinuousTimeMode => "continuousTimeMode",
            Self::IntermediateUpdate => "intermediateUpdateMode",
        }
    }

    /// The state's name as `version` calls it (FMI 3.0's `stepComplete` is Step Mode).
    pub fn name_in(self, version: Version) -> &'static str {
        match (self, version) {
            (Self::StepComplete, Version::Fmi3) => "stepMode",
            _ => self.name(),
        }
    }

    pub fn code(self) -> u8 {
        self as u8
    }

    pub fn from_code(code: u8) -> Option<Self> {
        Self::ALL.get(usize::from(code)).copied()
    }
}

/// The FMI functions that take an instance, grouped where the table treats them alike
/// in both versions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Function {
    SetDebugLogging,
    FreeInstance,
    /// fmi2SetupExperiment, fmi2EnterInitializationMode, fmi3EnterInitializationMode.
    EnterInitializationMode,
    ExitInitializationMode,
    Terminate,
    Reset,
    /// FMI 2.0's fmi2Get{Real,Integer,Boolean,String}.
    Get,
    /// FMI 3.0's fmi3Get{Float64,Int32,Boolean}: also in `instantiated` (start values).
    Fmi3Get,
    /// fmi2SetReal, fmi3SetFloat64 (the inputs are continuous: settable in
    /// continuous-time mode).
    SetReal,
    /// fmi2Set{Integer,Boolean,String}, fmi3Set{Int32,Boolean} (parameters only).
    SetDiscrete,
    /// The six FMU-state functions of either version.
    FmuState,
    /// fmi2GetDirectionalDerivative, fmi3GetDirectionalDerivative,
    /// fmi3GetAdjointDerivative.
    Derivatives,
    /// fmi2SetRealInputDerivatives.
    SetRealInputDerivatives,
    /// fmi2GetRealOutputDerivatives, fmi3GetOutputDerivatives.
    GetOutputDerivatives,
    DoStep,
    CancelStep,
    /// fmi2Get{,Real,Integer,Boolean,String}Status.
    GetStatus,
    /// fmi2EnterEventMode (Model Exchange, also from event mode).
    Fmi2EnterEventMode,
    /// fmi3EnterEventMode: Model Exchange from continuous-time mode, Co-Simulation
    /// from step mode (with eventModeUsed, which the instance checks).
    Fmi3EnterEventMode,
    /// fmi2NewDiscreteStates.
    NewDiscreteStates,
    /// fmi3UpdateDiscreteStates, fmi3EvaluateDiscreteStates: event mode of either
    /// interface.
    UpdateDiscreteStates,
    EnterContinuousTimeMode,
    /// fmi3EnterStepMode.
    EnterStepMode,
    CompletedIntegratorStep,
    SetTime,
    SetContinuousStates,
    /// fmi2GetEventIndicators, fmi2GetContinuousStates and their FMI 3.0 twins.
    GetEventIndicators,
    /// fmi2GetDerivatives, fmi3GetContinuousStateDerivatives.
    GetDerivatives,
    GetNominalsOfContinuousStates,
    /// fmi3GetNumberOfContinuousStates, fmi3GetNumberOfEventIndicators.
    GetNumberOf,
    /// The FMI 3.0 get/set functions of types this FMU has no variables of, the clock
    /// and configuration-mode functions, variable dependencies and scheduled
    /// execution: they log and return fmi3Error wherever they are called.
    Unsupported,
}

use MachineState as S;

const fn mask(states: &[MachineState]) -> u16 {
    let mut m = 0;
    let mut i = 0;
    while i < states.len() {
        m |= states[i].bit();
        i += 1;
    }
    m
}

/// The states a Co-Simulation instance can be in: FMI 2.0's, and FMI 3.0's event and
/// intermediate update modes.
const CS_STATES: u16 = mask(&[
    S::Instantiated,
    S::InitializationMode,
    S::StepComplete,
    S::StepInProgress,
    S::StepFailed,
    S::StepCanceled,
    S::Terminated,
    S::Error,
    S::Fatal,
    S::EventMode,
    S::IntermediateUpdate,
]);
/// The states a Model Exchange instance can be in.
const ME_STATES: u16 = mask(&[
    S::Instantiated,
    S::InitializationMode,
    S::EventMode,
    S::ContinuousTimeMode,
    S::Terminated,
    S::Error,
    S::Fatal,
]);

const ALL: u16 = mask(&MachineState::ALL);
/// States from which the instance may be freed, reset, or its FMU state handled
/// (neither inside a step nor inside the importer's callback during one).
const SETTLED: u16 = ALL & !mask(&[S::StepInProgress, S::IntermediateUpdate, S::Fatal]);
/// Where variables are read: every settled state but `instantiated`.
const READABLE: u16 = SETTLED & !S::Instantiated.bit();
/// Where a Model Exchange model's state vectors are read.
const ME_READABLE: u16 = mask(&[
    S::InitializationMode,
    S::EventMode,
    S::ContinuousTimeMode,
    S::Terminated,
    S::Error,
]);

/// The allowed states of one function: in Co-Simulation and in Model Exchange.
#[derive(Debug, Clone, Copy)]
struct Row {
    cs: u16,
    me: u16,
}

/// The same states in both interfaces (each keeps those it can reach).
const fn both(states: u16) -> Row {
    Row {
        cs: states & CS_STATES,
        me: states & ME_STATES,
    }
}

const fn cs(states: u16) -> Row {
    Row {
        cs: states & CS_STATES,
        me: 0,
    }
}

const fn me(states: u16) -> Row {
    Row {
        cs: 0,
        me: states & ME_STATES,
    }
}

const fn cs_me(cs_states: u16, me_states: u16) -> Row {
    Row {
        cs: cs_states & CS_STATES,
        me: me_states & ME_STATES,
    }
}

impl Function {
    /// The table: the states in which the standard allows this function, per interface.
    const fn row(self) -> Row {
        match self {
            // Also inside the intermediate-update callback (a log switch changes no
            // variable).
            Self::SetDebugLogging | Self::Unsupported => both(ALL & !S::Fatal.bit()),
            // The standard leaves `fatal` out of fmi2FreeInstance; freeing is always
            // safe here, so a host that tidies up after a fatal error does not leak.
            Self::FreeInstance => both(SETTLED | S::Fatal.bit()),
            Self::Reset | Self::FmuState => both(SETTLED),
            Self::EnterInitializationMode => both(S::Instantiated.bit()),
            Self::ExitInitializationMode => both(S::InitializationMode.bit()),
            Self::Terminate => cs_me(
                mask(&[S::StepComplete, S::StepFailed, S::EventMode]),
                mask(&[S::EventMode, S::ContinuousTimeMode]),
            ),
            // Not inside the intermediate-update callback: no variable of this FMU is
            // declared intermediateUpdate="true", and the FMU calls the callback
            // with intermediateVariableGetAllowed = false.
            Self::Get | Self::Derivatives => both(READABLE),
            // FMI 3.0.2 section 2.3.2, Instantiated: fmi3Get{VariableType} "returns the
            // current start values".
            Self::Fmi3Get => both(READABLE | S::Instantiated.bit()),
            Self::SetReal => both(mask(&[
                S::Instantiated,
                S::InitializationMode,
                S::StepComplete,
                S::EventMode,
                S::ContinuousTimeMode,
            ])),
            Self::SetDiscrete => both(mask(&[
                S::Instantiated,
                S::InitializationMode,
                S::StepComplete,
                S::EventMode,
            ])),
            Self::SetRealInputDerivatives => cs(mask(&[
                S::Instantiated,
                S::InitializationMode,
                S::StepComplete,
            ])),
            Self::GetOutputDerivatives => cs(mask(&[
                S::StepComplete,
                S::StepFailed,
                S::StepCanceled,
                S::Terminated,
                S::Error,
            ])),
            Self::DoStep => cs(S::StepComplete.bit()),
            Self::CancelStep => cs(S::StepInProgress.bit()),
            Self::GetStatus => cs(mask(&[
                S::StepComplete,
                S::StepInProgress,
                S::StepFailed,
                S::Terminated,
            ])),
            Self::Fmi2EnterEventMode => me(mask(&[S::EventMode, S::ContinuousTimeMode])),
            Self::Fmi3EnterEventMode => cs_me(S::StepComplete.bit(), S::ContinuousTimeMode.bit()),
            Self::NewDiscreteStates | Self::EnterContinuousTimeMode => me(S::EventMode.bit()),
            Self::UpdateDiscreteStates => both(S::EventMode.bit()),
            Self::EnterStepMode => cs(S::EventMode.bit()),
            Self::CompletedIntegratorStep | Self::SetContinuousStates => {
                me(S::ContinuousTimeMode.bit())
            }
            Self::SetTime => me(mask(&[S::EventMode, S::ContinuousTimeMode])),
            Self::GetEventIndicators => me(ME_READABLE),
            // FMI 2.0.1-2.0.4 section 3.2.3 ("x" in Initialization Mode) and FMI
            // 3.0.2 section 2.3.3.
            Self::GetDerivatives => me(mask(&[
                S::InitializationMode,
                S::EventMode,
                S::ContinuousTimeMode,
                S::Terminated,
                S::Error,
            ])),
            // FMI 2.0 section 3.2.3: from instantiated on; in Initialization Mode
            // from 2.0.3 on, and in FMI 3.0.2 (section 2.3.3).
            Self::GetNominalsOfContinuousStates => me(mask(&[
                S::Instantiated,
                S::InitializationMode,
                S::EventMode,
                S::ContinuousTimeMode,
                S::Terminated,
                S::Error,
            ])),
            // FMI 3.0.2 section 2.3: "Not allowed in Co-Simulation"; legal from
            // `instantiated` on (fmi-sim asks there).
            Self::GetNumberOf => me(SETTLED),
        }
    }

    /// Whether the function belongs to `interface` at all.
    pub fn belongs_to(self, interface: Interface) -> bool {
        self.allowed(interface) != 0
    }

    const fn allowed(self, interface: Interface) -> u16 {
        let row = self.row();
        match interface {
            Interface::CoSimulation => row.cs,
            Interface::ModelExchange => row.me,
        }
    }

    /// Whether the function may be called on an instance of `interface` in `state`.
    #[inline(always)]
    pub fn is_allowed_in(self, interface: Interface, state: MachineState) -> bool {
        self.allowed(interface) & state.bit() != 0
    }
}

/// Why the gate refuses a call.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refusal {
    /// The function is the other interface's.
    Interface,
    /// The function is this interface's, but not allowed in this state.
    State,
}

impl Function {
    /// The gate's verdict on a call on an instance of `interface` in `state`.
    #[inline(always)]
    pub fn check(self, interface: Interface, state: MachineState) -> Result<(), Refusal> {
        if self.is_allowed_in(interface, state) {
            Ok(())
        } else if self.belongs_to(interface) {
            Err(Refusal::State)
        } else {
            Err(Refusal::Interface)
        }
    }
}

/// The standards' own calling sequences, transcribed from their texts, and the test
/// of this table against them.
#[cfg(test)]
mod standard;

#[cfg(test)]
mod tests {
    use super::*;
    use Function as F;

    #[test]
    fn do_step_only_after_initialization_and_only_in_co_simulation() {
        let cs = Interface::CoSimulation;
        assert!(F::DoStep.is_allowed_in(cs, S::StepComplete));
        for s in [
            S::Instantiated,
            S::InitializationMode,
            S::Terminated,
            S::Error,
            S::EventMode,
            S::IntermediateUpdate,
        ] {
            assert_eq!(F::DoStep.check(cs, s), Err(Refusal::State));
        }
        for s in MachineState::ALL {
            assert_eq!(
                F::DoStep.check(Interface::ModelExchange, s),
                Err(Refusal::Interface)
            );
        }
    }

    #[test]
    fn after_an_error_only_reading_reset_and_free_remain() {
        for i in [Interface::CoSimulation, Interface::ModelExchange] {
            assert!(F::Get.is_allowed_in(i, S::Error));
            assert!(F::Reset.is_allowed_in(i, S::Error));
            assert!(F::FmuState.is_allowed_in(i, S::Error));
            assert!(F::FreeInstance.is_allowed_in(i, S::Error));
            assert!(!F::SetReal.is_allowed_in(i, S::Error));
            assert!(!F::Terminate.is_allowed_in(i, S::Error));
            assert!(!F::Reset.is_allowed_in(i, S::Fatal));
        }
    }

    #[test]
    fn codes_round_trip() {
        for code in 0..12 {
            assert_eq!(MachineState::from_code(code).unwrap().code(), code);
        }
        assert!(MachineState::from_code(12).is_none());
    }
}
