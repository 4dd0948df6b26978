//! The FMI 2.0 calling sequences of Co-Simulation (FMI 2.0.4, section 4.2.4) and
//! Model Exchange (section 3.2.3) as one table: for each function, the set of
//! instance states in which it may be called. A Co-Simulation instance never enters
//! the Model Exchange states and vice versa, so one table serves both, as in the FMI
//! Reference FMUs: an ME call on a CS instance fails by the table.

/// States of an instance. `fmi2DoStep` here is synchronous, so `StepInProgress` is
/// never entered, but the table keeps it to stay the standard's. `EventMode` and
/// `ContinuousTimeMode` are Model Exchange's.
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
}

impl MachineState {
    /// Every state, in the order of their codes.
    pub const ALL: [Self; 11] = [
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
    ];

    const fn bit(self) -> u16 {
        1 << (self as u16)
    }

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
        }
    }

    pub fn code(self) -> u8 {
        self as u8
    }

    pub fn from_code(code: u8) -> Option<Self> {
        Self::ALL.get(usize::from(code)).copied()
    }
}

/// The FMI functions that take an instance.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Function {
    SetDebugLogging,
    FreeInstance,
    SetupExperiment,
    EnterInitializationMode,
    ExitInitializationMode,
    Terminate,
    Reset,
    Get,
    SetReal,
    SetIntegerBooleanString,
    FmuState,
    GetDirectionalDerivative,
    SetRealInputDerivatives,
    GetRealOutputDerivatives,
    DoStep,
    CancelStep,
    GetStatus,
    EnterEventMode,
    NewDiscreteStates,
    EnterContinuousTimeMode,
    CompletedIntegratorStep,
    SetTime,
    SetContinuousStates,
    /// fmi2GetEventIndicators, fmi2GetContinuousStates.
    GetEventIndicators,
    GetDerivatives,
    GetNominalsOfContinuousStates,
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

const ANY_BUT_FATAL: u16 = mask(&MachineState::ALL) & !S::Fatal.bit();
/// States from which the instance may be freed, reset, or its FMU state handled.
/// The standard leaves `fatal` out of fmi2FreeInstance; freeing is always safe here,
/// so a host that tidies up after a fatal error does not leak the instance.
const FREEABLE: u16 = mask(&[
    S::Instantiated,
    S::InitializationMode,
    S::StepComplete,
    S::StepFailed,
    S::StepCanceled,
    S::Terminated,
    S::Error,
    S::EventMode,
    S::ContinuousTimeMode,
]);
const READABLE: u16 = mask(&[
    S::InitializationMode,
    S::StepComplete,
    S::StepFailed,
    S::StepCanceled,
    S::Terminated,
    S::Error,
    S::EventMode,
    S::ContinuousTimeMode,
]);
/// Model Exchange: where the model's state can be read.
const ME_READABLE: u16 = mask(&[
    S::InitializationMode,
    S::EventMode,
    S::ContinuousTimeMode,
    S::Terminated,
    S::Error,
]);

impl Function {
    /// The states in which the standard allows this function.
    const fn allowed(self) -> u16 {
        match self {
            Self::SetDebugLogging => ANY_BUT_FATAL,
            Self::FreeInstance => FREEABLE | S::Fatal.bit(),
            Self::SetupExperiment | Self::EnterInitializationMode => S::Instantiated.bit(),
            Self::ExitInitializationMode => S::InitializationMode.bit(),
            Self::Terminate => mask(&[
                S::StepComplete,
                S::StepFailed,
                S::EventMode,
                S::ContinuousTimeMode,
            ]),
            Self::Reset | Self::FmuState => FREEABLE,
            Self::Get | Self::GetDirectionalDerivative => READABLE,
            // In continuous-time mode only continuous inputs (checked by the setter).
            Self::SetReal => mask(&[
                S::Instantiated,
                S::InitializationMode,
                S::StepComplete,
                S::EventMode,
                S::ContinuousTimeMode,
            ]),
            Self::SetIntegerBooleanString => mask(&[
                S::Instantiated,
                S::InitializationMode,
                S::StepComplete,
                S::EventMode,
            ]),
            Self::SetRealInputDerivatives => {
                mask(&[S::Instantiated, S::InitializationMode, S::StepComplete])
            }
            Self::GetRealOutputDerivatives => mask(&[
                S::StepComplete,
                S::StepFailed,
                S::StepCanceled,
                S::Terminated,
                S::Error,
            ]),
            Self::DoStep => S::StepComplete.bit(),
            Self::CancelStep => S::StepInProgress.bit(),
            Self::GetStatus => mask(&[
                S::StepComplete,
                S::StepInProgress,
                S::StepFailed,
                S::Terminated,
            ]),
            Self::EnterEventMode => mask(&[S::EventMode, S::ContinuousTimeMode]),
            Self::NewDiscreteStates | Self::EnterContinuousTimeMode => S::EventMode.bit(),
            Self::CompletedIntegratorStep | Self::SetContinuousStates => {
                S::ContinuousTimeMode.bit()
            }
            Self::SetTime => mask(&[S::EventMode, S::ContinuousTimeMode]),
            Self::GetEventIndicators => ME_READABLE,
            Self::GetDerivatives => {
                mask(&[S::EventMode, S::ContinuousTimeMode, S::Terminated, S::Error])
            }
            Self::GetNominalsOfContinuousStates => mask(&[
                S::Instantiated,
                S::EventMode,
                S::ContinuousTimeMode,
                S::Terminated,
                S::Error,
            ]),
        }
    }

    /// Whether the function may be called in `state`.
    pub fn is_allowed_in(self, state: MachineState) -> bool {
        self.allowed() & state.bit() != 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn do_step_only_after_initialization() {
        assert!(Function::DoStep.is_allowed_in(S::StepComplete));
        for s in [
            S::Instantiated,
            S::InitializationMode,
            S::Terminated,
            S::Error,
        ] {
            assert!(!Function::DoStep.is_allowed_in(s));
        }
    }

    #[test]
    fn after_an_error_only_reading_reset_and_free_remain() {
        assert!(Function::Get.is_allowed_in(S::Error));
        assert!(Function::Reset.is_allowed_in(S::Error));
        assert!(Function::FmuState.is_allowed_in(S::Error));
        assert!(Function::FreeInstance.is_allowed_in(S::Error));
        assert!(!Function::SetReal.is_allowed_in(S::Error));
        assert!(!Function::Terminate.is_allowed_in(S::Error));
        assert!(!Function::Reset.is_allowed_in(S::Fatal));
    }

    /// The standard's tables (FMI 2.0.4, sections 4.2.4 and 3.2.3), every state,
    /// written out independently of the masks above. Columns: instantiated,
    /// initializationMode, stepComplete, stepInProgress, stepFailed, stepCanceled,
    /// terminated, error, fatal (Co-Simulation), eventMode, continuousTimeMode (Model
    /// Exchange). The one deliberate extension: fmi2FreeInstance in `fatal` (the
    /// standard allows no call there, which would leak the instance; a caught panic
    /// leaves its memory intact, so freeing it is safe).
    #[test]
    fn the_table_is_the_standards() {
        use Function as F;
        let table: [(F, [u8; 11]); 26] = [
            (F::SetDebugLogging, [1, 1, 1, 1, 1, 1, 1, 1, 0, 1, 1]),
            (F::FreeInstance, [1, 1, 1, 0, 1, 1, 1, 1, 1, 1, 1]),
            (F::SetupExperiment, [1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]),
            (
                F::EnterInitializationMode,
                [1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0],
            ),
            (F::ExitInitializationMode, [0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0]),
            (F::Terminate, [0, 0, 1, 0, 1, 0, 0, 0, 0, 1, 1]),
            (F::Reset, [1, 1, 1, 0, 1, 1, 1, 1, 0, 1, 1]),
            (F::Get, [0, 1, 1, 0, 1, 1, 1, 1, 0, 1, 1]),
            (F::SetReal, [1, 1, 1, 0, 0, 0, 0, 0, 0, 1, 1]),
            (
                F::SetIntegerBooleanString,
                [1, 1, 1, 0, 0, 0, 0, 0, 0, 1, 0],
            ),
            (F::FmuState, [1, 1, 1, 0, 1, 1, 1, 1, 0, 1, 1]),
            (
                F::GetDirectionalDerivative,
                [0, 1, 1, 0, 1, 1, 1, 1, 0, 1, 1],
            ),
            (
                F::SetRealInputDerivatives,
                [1, 1, 1, 0, 0, 0, 0, 0, 0, 0, 0],
            ),
            (
                F::GetRealOutputDerivatives,
                [0, 0, 1, 0, 1, 1, 1, 1, 0, 0, 0],
            ),
            (F::DoStep, [0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0]),
            (F::CancelStep, [0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0]),
            (F::GetStatus, [0, 0, 1, 1, 1, 0, 1, 0, 0, 0, 0]),
            (F::EnterEventMode, [0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 1]),
            (F::NewDiscreteStates, [0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 0]),
            (
                F::EnterContinuousTimeMode,
                [0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 0],
            ),
            (
                F::CompletedIntegratorStep,
                [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1],
            ),
            (F::SetTime, [0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 1]),
            (F::SetContinuousStates, [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1]),
            (F::GetEventIndicators, [0, 1, 0, 0, 0, 0, 1, 1, 0, 1, 1]),
            (F::GetDerivatives, [0, 0, 0, 0, 0, 0, 1, 1, 0, 1, 1]),
            (
                F::GetNominalsOfContinuousStates,
                [1, 0, 0, 0, 0, 0, 1, 1, 0, 1, 1],
            ),
        ];
        for (function, row) in table {
            for (code, &allowed) in row.iter().enumerate() {
                let state = MachineState::from_code(code as u8).unwrap();
                assert_eq!(
                    function.is_allowed_in(state),
                    allowed == 1,
                    "{function:?} in {}",
                    state.name()
                );
            }
        }
    }

    #[test]
    fn codes_round_trip() {
        for code in 0..11 {
            assert_eq!(MachineState::from_code(code).unwrap().code(), code);
        }
        assert!(MachineState::from_code(11).is_none());
    }
}
