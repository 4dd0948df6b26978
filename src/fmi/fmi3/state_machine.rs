//! FMI 3.0's calling sequence as one table: which function may be called in which
//! state (FMI 3.0.2, sections 3.2 (Model Exchange) and 4.2 (Co-Simulation)), in the
//! style of the FMI 2.0 table. The states are the instance's [`MachineState`] (one
//! for both versions: FMI 3.0's Step Mode is `StepComplete`, its Event Mode is
//! `EventMode` for both interfaces) plus Intermediate Update Mode, which only exists
//! while the FMU is inside the importer's `intermediateUpdate` callback.
//!
//! `StepFailed` is this FMU's state after `fmi3DoStep` returned `fmi3Discard`: FMI 3.0
//! has no such state, but only reading, FMU state, `fmi3Terminate`, `fmi3Reset` and
//! `fmi3FreeInstance` make sense there (a step cannot go on from where it failed).
//! Functions of one interface called on an instance of the other are refused by the
//! instance (`Instance::model_exchange_only`, `Fmi3Instance::co_simulation_only`).

use crate::fmi::state_machine::MachineState;

/// A state as FMI 3.0 sees it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum State {
    Machine(MachineState),
    IntermediateUpdate,
}

impl State {
    const fn bit(self) -> u32 {
        match self {
            Self::Machine(s) => 1 << (s as u32),
            Self::IntermediateUpdate => 1 << 31,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Self::Machine(MachineState::StepComplete) => "stepMode",
            Self::Machine(s) => s.name(),
            Self::IntermediateUpdate => "intermediateUpdateMode",
        }
    }
}

/// The FMI 3.0 functions, grouped where the table treats them alike.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Function {
    SetDebugLogging,
    FreeInstance,
    EnterInitializationMode,
    ExitInitializationMode,
    EnterEventMode,
    Terminate,
    Reset,
    /// fmi3GetFloat64, fmi3GetInt32, fmi3GetBoolean.
    Get,
    /// fmi3SetFloat64 (the input is continuous: settable in continuous-time mode).
    SetFloat64,
    /// fmi3SetInt32, fmi3SetBoolean (parameters only).
    SetDiscrete,
    /// The get/set functions of types this FMU has no variables of, the clock and
    /// configuration-mode functions, variable dependencies and scheduled execution:
    /// they log and return fmi3Error wherever they are called.
    Unsupported,
    FmuState,
    /// fmi3GetDirectionalDerivative, fmi3GetAdjointDerivative.
    Derivatives,
    EvaluateDiscreteStates,
    UpdateDiscreteStates,
    EnterContinuousTimeMode,
    CompletedIntegratorStep,
    SetTime,
    SetContinuousStates,
    GetContinuousStateDerivatives,
    GetEventIndicators,
    GetContinuousStates,
    GetNominalsOfContinuousStates,
    /// fmi3GetNumberOfContinuousStates, fmi3GetNumberOfEventIndicators.
    GetNumberOf,
    EnterStepMode,
    DoStep,
    /// fmi3GetOutputDerivatives (Co-Simulation): after a step.
    GetOutputDerivatives,
}

use MachineState as S;

const fn mask(states: &[State]) -> u32 {
    let mut m = 0;
    let mut i = 0;
    while i < states.len() {
        m |= states[i].bit();
        i += 1;
    }
    m
}

const fn m(s: MachineState) -> State {
    State::Machine(s)
}

const INSTANTIATED: State = m(S::Instantiated);
const INIT: State = m(S::InitializationMode);
const EVENT: State = m(S::EventMode);
const CONTINUOUS: State = m(S::ContinuousTimeMode);
const STEP: State = m(S::StepComplete);
const STEP_FAILED: State = m(S::StepFailed);
const TERMINATED: State = m(S::Terminated);
const ERROR: State = m(S::Error);
const FATAL: State = m(S::Fatal);
const UPDATE: State = State::IntermediateUpdate;

/// Every state an FMI 3.0 instance can be in, except fatal and intermediate update.
const LIVE: u32 = mask(&[
    INSTANTIATED,
    INIT,
    EVENT,
    CONTINUOUS,
    STEP,
    STEP_FAILED,
    TERMINATED,
    ERROR,
]);
const READABLE: u32 = mask(&[
    INIT,
    EVENT,
    CONTINUOUS,
    STEP,
    STEP_FAILED,
    TERMINATED,
    ERROR,
]);
const ME_READABLE: u32 = mask(&[INIT, EVENT, CONTINUOUS, TERMINATED, ERROR]);

impl Function {
    const fn allowed(self) -> u32 {
        match self {
            Self::SetDebugLogging | Self::Unsupported => LIVE | UPDATE.bit(),
            Self::FreeInstance => LIVE | FATAL.bit(),
            Self::Reset | Self::FmuState => LIVE,
            Self::EnterInitializationMode => INSTANTIATED.bit(),
            Self::ExitInitializationMode => INIT.bit(),
            // Model Exchange from continuous-time mode; Co-Simulation from step mode
            // (with eventModeUsed, checked by the instance).
            Self::EnterEventMode => mask(&[CONTINUOUS, STEP]),
            Self::Terminate => mask(&[EVENT, CONTINUOUS, STEP, STEP_FAILED]),
            Self::Get => READABLE | UPDATE.bit(),
            Self::Derivatives => READABLE,
            Self::SetFloat64 => mask(&[INSTANTIATED, INIT, EVENT, CONTINUOUS, STEP]),
            Self::SetDiscrete => mask(&[INSTANTIATED, INIT, EVENT, STEP]),
            Self::EvaluateDiscreteStates | Self::UpdateDiscreteStates => EVENT.bit(),
            Self::EnterContinuousTimeMode | Self::EnterStepMode => EVENT.bit(),
            Self::CompletedIntegratorStep | Self::SetContinuousStates => CONTINUOUS.bit(),
            Self::SetTime => mask(&[EVENT, CONTINUOUS]),
            Self::GetContinuousStateDerivatives => mask(&[EVENT, CONTINUOUS, TERMINATED, ERROR]),
            Self::GetEventIndicators | Self::GetContinuousStates => ME_READABLE,
            Self::GetNominalsOfContinuousStates => {
                mask(&[INSTANTIATED, EVENT, CONTINUOUS, TERMINATED, ERROR])
            }
            Self::GetNumberOf => LIVE,
            Self::DoStep => STEP.bit(),
            Self::GetOutputDerivatives => mask(&[STEP, STEP_FAILED, TERMINATED, ERROR]),
        }
    }

    pub fn is_allowed_in(self, state: State) -> bool {
        self.allowed() & state.bit() != 0
    }
}
