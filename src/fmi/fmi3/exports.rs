//! The FMI 3.0 C API, Co-Simulation and Model Exchange: every function of
//! `fmi3Functions.h`, `#[no_mangle]`, exported next to the FMI 2.0 set.
//!
//! Each function checks its raw arguments with the shared helpers of
//! [`crate::fmi::glue`], goes through the same gate as the FMI 2.0 functions (the one
//! calling-sequence table of both versions, `crate::fmi::state_machine`), and calls
//! the [`Instance`] methods the FMI 2.0 functions call. What is new in FMI 3.0 lives
//! here: typed get/set (Float64, Int32, Boolean), `time` and the event indicators as
//! variables, early return and the intermediate-update callback, the adjoint
//! derivative. Co-Simulation event mode is the instance's (`eventModeUsed`).
//!
//! Messages: the gate puts the FMI 3.0 function called (each export passes its name)
//! in front of every failure; nothing is renamed afterwards.
//!
//! # Safety
//! The contract of every `unsafe extern "C"` function here is the FMI 3.0 standard's:
//! `instance` is NULL or an instance from `fmi3Instantiate*` not yet freed, used by
//! one thread at a time; array arguments point to as many elements as their counts
//! say; strings are NUL-terminated. Within that contract nothing a host passes can
//! cause undefined behaviour; NULL pointers and bad values are refused.
#![allow(non_snake_case)] // the FMI function names are fixed by the standard
#![allow(clippy::missing_safety_doc)] // one contract for all exports: see above
#![allow(clippy::too_many_arguments)] // the signatures are the standard's

use super::Extra;
use super::model_description::instantiation_token;
use crate::fmi::glue::{
    self, Host, c_str, input_slice, output_slice, panic_text, set_debug_logging,
};
use crate::fmi::instance::{Failure, Instance, Interface, Outcome};
use crate::fmi::logging::{LogCategory, Logger, log_to_fmi3};
use crate::fmi::state::{
    deserialize_state, free_state, get_state, serialize_state, serialized_size, set_state,
};
use crate::fmi::state_machine::{Function, Version};
use crate::fmi::status::Status;
use crate::fmi::variables::{STATES, lookup};
use crate::model::indicators::EVENT_INDICATORS;
use fmi_sys::fmi3::*;
use std::ffi::c_char;
use std::panic::{AssertUnwindSafe, catch_unwind};

const ERROR: fmi3Status = fmi3Status_fmi3Error;

/// The signature of every export, checked at compile time against fmi-sys's
/// `fmi3<Name>TYPE` (bindgen of the standard's fmi3FunctionTypes.h).
macro_rules! check_signatures {
    ($($name:ident: $ty:ident),* $(,)?) => {
        $(const _: $ty = Some($name);)*
    };
}
check_signatures!(
    fmi3GetVersion: fmi3GetVersionTYPE,
    fmi3SetDebugLogging: fmi3SetDebugLoggingTYPE,
    fmi3InstantiateModelExchange: fmi3InstantiateModelExchangeTYPE,
    fmi3InstantiateCoSimulation: fmi3InstantiateCoSimulationTYPE,
    fmi3InstantiateScheduledExecution: fmi3InstantiateScheduledExecutionTYPE,
    fmi3FreeInstance: fmi3FreeInstanceTYPE,
    fmi3EnterInitializationMode: fmi3EnterInitializationModeTYPE,
    fmi3ExitInitializationMode: fmi3ExitInitializationModeTYPE,
    fmi3EnterEventMode: fmi3EnterEventModeTYPE,
    fmi3Terminate: fmi3TerminateTYPE,
    fmi3Reset: fmi3ResetTYPE,
    fmi3GetFloat32: fmi3GetFloat32TYPE,
    fmi3GetFloat64: fmi3GetFloat64TYPE,
    fmi3GetInt8: fmi3GetInt8TYPE,
    fmi3GetUInt8: fmi3GetUInt8TYPE,
    fmi3GetInt16: fmi3GetInt16TYPE,
    fmi3GetUInt16: fmi3GetUInt16TYPE,
    fmi3GetInt32: fmi3GetInt32TYPE,
    fmi3GetUInt32: fmi3GetUInt32TYPE,
    fmi3GetInt64: fmi3GetInt64TYPE,
    fmi3GetUInt64: fmi3GetUInt64TYPE,
    fmi3GetBoolean: fmi3GetBooleanTYPE,
    fmi3GetString: fmi3GetStringTYPE,
    fmi3GetBinary: fmi3GetBinaryTYPE,
    fmi3GetClock: fmi3GetClockTYPE,
    fmi3SetFloat32: fmi3SetFloat32TYPE,
    fmi3SetFloat64: fmi3SetFloat64TYPE,
    fmi3SetInt8: fmi3SetInt8TYPE,
    fmi3SetUInt8: fmi3SetUInt8TYPE,
    fmi3SetInt16: fmi3SetInt16TYPE,
    fmi3SetUInt16: fmi3SetUInt16TYPE,
    fmi3SetInt32: fmi3SetInt32TYPE,
    fmi3SetUInt32: fmi3SetUInt32TYPE,
    fmi3SetInt64: fmi3SetInt64TYPE,
    fmi3SetUInt64: fmi3SetUInt64TYPE,
    fmi3SetBoolean: fmi3SetBooleanTYPE,
    fmi3SetString: fmi3SetStringTYPE,
    fmi3SetBinary: fmi3SetBinaryTYPE,
    fmi3SetClock: fmi3SetClockTYPE,
    fmi3GetNumberOfVariableDependencies: fmi3GetNumberOfVariableDependenciesTYPE,
    fmi3GetVariableDependencies: fmi3GetVariableDependenciesTYPE,
    fmi3GetFMUState: fmi3GetFMUStateTYPE,
    fmi3SetFMUState: fmi3SetFMUStateTYPE,
    fmi3FreeFMUState: fmi3FreeFMUStateTYPE,
    fmi3SerializedFMUStateSize: fmi3SerializedFMUStateSizeTYPE,
    fmi3SerializeFMUState: fmi3SerializeFMUStateTYPE,
    fmi3DeserializeFMUState: fmi3DeserializeFMUStateTYPE,
    fmi3GetDirectionalDerivative: fmi3GetDirectionalDerivativeTYPE,
    fmi3GetAdjointDerivative: fmi3GetAdjointDerivativeTYPE,
    fmi3EnterConfigurationMode: fmi3EnterConfigurationModeTYPE,
    fmi3ExitConfigurationMode: fmi3ExitConfigurationModeTYPE,
    fmi3GetIntervalDecimal: fmi3GetIntervalDecimalTYPE,
    fmi3GetIntervalFraction: fmi3GetIntervalFractionTYPE,
    fmi3GetShiftDecimal: fmi3GetShiftDecimalTYPE,
    fmi3GetShiftFraction: fmi3GetShiftFractionTYPE,
    fmi3SetIntervalDecimal: fmi3SetIntervalDecimalTYPE,
    fmi3SetIntervalFraction: fmi3SetIntervalFractionTYPE,
    fmi3SetShiftDecimal: fmi3SetShiftDecimalTYPE,
    fmi3SetShiftFraction: fmi3SetShiftFractionTYPE,
    fmi3EvaluateDiscreteStates: fmi3EvaluateDiscreteStatesTYPE,
    fmi3UpdateDiscreteStates: fmi3UpdateDiscreteStatesTYPE,
    fmi3EnterContinuousTimeMode: fmi3EnterContinuousTimeModeTYPE,
    fmi3CompletedIntegratorStep: fmi3CompletedIntegratorStepTYPE,
    fmi3SetTime: fmi3SetTimeTYPE,
    fmi3SetContinuousStates: fmi3SetContinuousStatesTYPE,
    fmi3GetContinuousStateDerivatives: fmi3GetContinuousStateDerivativesTYPE,
    fmi3GetEventIndicators: fmi3GetEventIndicatorsTYPE,
    fmi3GetContinuousStates: fmi3GetContinuousStatesTYPE,
    fmi3GetNominalsOfContinuousStates: fmi3GetNominalsOfContinuousStatesTYPE,
    fmi3GetNumberOfEventIndicators: fmi3GetNumberOfEventIndicatorsTYPE,
    fmi3GetNumberOfContinuousStates: fmi3GetNumberOfContinuousStatesTYPE,
    fmi3EnterStepMode: fmi3EnterStepModeTYPE,
    fmi3GetOutputDerivatives: fmi3GetOutputDerivativesTYPE,
    fmi3DoStep: fmi3DoStepTYPE,
    fmi3ActivateModelPartition: fmi3ActivateModelPartitionTYPE,
);

/// An FMI 3.0 instance: the shared [`Instance`] and what FMI 3.0 Co-Simulation adds
/// to it at instantiation (early return and the intermediate-update callback; event
/// mode is the instance's own). An FMU state copies only the shared core: these are
/// fixed for the instance.
#[derive(Debug)]
pub struct Fmi3Instance {
    pub inner: Instance,
    early_return_allowed: bool,
    intermediate_update: fmi3IntermediateUpdateCallback,
    environment: fmi3InstanceEnvironment,
}

impl Host for Fmi3Instance {
    const VERSION: Version = Version::Fmi3;

    #[inline(always)]
    fn instance(&self) -> &Instance {
        &self.inner
    }

    #[inline(always)]
    fn instance_mut(&mut self) -> &mut Instance {
        &mut self.inner
    }
}

impl Fmi3Instance {
    /// The value of `time`: the simulation's (or model's) time, the start time before
    /// either exists.
    fn time(&self) -> f64 {
        let c = &self.inner.core;
        match c.interface {
            Interface::CoSimulation => c.simulation.as_ref().map(|s| s.time()),
            Interface::ModelExchange => c.model_exchange.as_ref().map(|m| m.time()),
        }
        .unwrap_or(c.start_time)
    }
}

/// The gate of every FMI 3.0 function with an instance ([`glue::with_instance`]),
/// its status as an `fmi3Status`.
#[inline(always)]
fn with_instance(
    c: fmi3Instance,
    function: Function,
    name: &str,
    body: impl FnOnce(&mut Fmi3Instance) -> Outcome,
) -> fmi3Status {
    glue::with_instance::<Fmi3Instance>(c, function, name, body).fmi3()
}

/// A non-NULL output pointer, or an error naming it ([`glue::out_ptr`]).
fn out_ptr<'a, T>(p: *mut T, what: &str) -> Outcome<&'a mut T> {
    // SAFETY: by the FMI contract an output argument is NULL (refused) or points to
    // writable memory of its type that nothing else refers to during the call.
    unsafe { glue::out_ptr(p, what) }
}

/// FMI 3.0 passes the number of values besides the number of value references
/// (arrays may have several values per reference); this FMU has scalars only.
fn check_counts(n_value_references: usize, n_values: usize) -> Outcome {
    if n_values == n_value_references {
        Ok(())
    } else {
        Err(Failure::error(format!(
            "nValues = {n_values}, but the {n_value_references} value references \
             are all scalars: nValues must equal nValueReferences"
        )))
    }
}

// ---------------------------------------------------------------------------------
// Inquire version, instantiate, free
// ---------------------------------------------------------------------------------

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetVersion() -> *const c_char {
    catch_unwind(|| c"3.0".as_ptr()).unwrap_or(std::ptr::null())
}

/// What Co-Simulation instantiation adds to Model Exchange's arguments.
struct CoSimulationOptions {
    event_mode_used: bool,
    early_return_allowed: bool,
    required_intermediate_variables: usize,
    intermediate_update: fmi3IntermediateUpdateCallback,
}

fn instantiate(
    function: &str,
    instance_name: fmi3String,
    token: fmi3String,
    resource_path: fmi3String,
    logging_on: bool,
    environment: fmi3InstanceEnvironment,
    log_message: fmi3LogMessageCallback,
    interface: Interface,
    cs: CoSimulationOptions,
) -> Option<Box<Fmi3Instance>> {
    let expected = instantiation_token();
    let inner = glue::instantiate(
        glue::Instantiation {
            function,
            instance_name,
            token,
            token_argument: "instantiationToken",
            token_name: "instantiationToken",
            expected_token: expected,
            interface: Ok(interface),
            logging_on,
            event_mode_used: cs.event_mode_used,
        },
        |name| Logger::new_fmi3(log_message, environment, name, logging_on),
        |_, message| {
            log_to_fmi3(
                log_message,
                environment,
                Status::Error,
                LogCategory::StatusError,
                message,
            );
        },
    )?;
    // Required intermediate variables are accepted, with a warning, rather than
    // refused: no variable of this FMU is declared intermediateUpdate="true", so the
    // callback offers none of them (intermediateVariableGetAllowed and
    // intermediateVariableSetRequested are false), but the importers that ask for
    // them (fmusim's --record-intermediate-values passes every recorded output) read
    // that flag and go on, while a refused instantiation loses their run.
    if cs.required_intermediate_variables > 0 {
        inner.log_warning(&format!(
            "{function}: nRequiredIntermediateVariables = {}, but no variable of this FMU is \
             declared intermediateUpdate=\"true\": the intermediateUpdate callback is called \
             with intermediateVariableGetAllowed = false and intermediateVariableSetRequested \
             = false, so none of them can be read or set inside it; read the outputs at the \
             communication points or at an early return",
            cs.required_intermediate_variables
        ));
    }
    // The FMU has no resources; the path is only reported.
    // SAFETY: non-NULL strings from the host are NUL-terminated.
    if let Some(path) = unsafe { c_str(resource_path) } {
        inner.log_debug(LogCategory::Calls, || {
            format!("{function}: resources at {}", path.to_string_lossy())
        });
    }
    Some(Box::new(Fmi3Instance {
        inner,
        early_return_allowed: cs.early_return_allowed,
        intermediate_update: cs.intermediate_update,
        environment,
    }))
}

/// Boxes a made instance for the host; NULL when instantiation failed or panicked.
fn into_handle(
    made: std::thread::Result<Option<Box<Fmi3Instance>>>,
    function: &str,
    log_message: fmi3LogMessageCallback,
    environment: fmi3InstanceEnvironment,
) -> fmi3Instance {
    match made {
        Ok(Some(instance)) => Box::into_raw(instance).cast(),
        Ok(None) => std::ptr::null_mut(),
        Err(payload) => {
            let _ = catch_unwind(AssertUnwindSafe(|| {
                log_to_fmi3(
                    log_message,
                    environment,
                    Status::Fatal,
                    LogCategory::StatusFatal,
                    &format!("{function}: internal error: {}", panic_text(&*payload)),
                );
            }));
            std::ptr::null_mut()
        }
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3InstantiateModelExchange(
    instanceName: fmi3String,
    instantiationToken: fmi3String,
    resourcePath: fmi3String,
    _visible: fmi3Boolean,
    loggingOn: fmi3Boolean,
    instanceEnvironment: fmi3InstanceEnvironment,
    logMessage: fmi3LogMessageCallback,
) -> fmi3Instance {
    const F: &str = "fmi3InstantiateModelExchange";
    let made = catch_unwind(|| {
        instantiate(
            F,
            instanceName,
            instantiationToken,
            resourcePath,
            loggingOn,
            instanceEnvironment,
            logMessage,
            Interface::ModelExchange,
            CoSimulationOptions {
                event_mode_used: false,
                early_return_allowed: false,
                required_intermediate_variables: 0,
                intermediate_update: None,
            },
        )
    });
    into_handle(made, F, logMessage, instanceEnvironment)
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3InstantiateCoSimulation(
    instanceName: fmi3String,
    instantiationToken: fmi3String,
    resourcePath: fmi3String,
    _visible: fmi3Boolean,
    loggingOn: fmi3Boolean,
    eventModeUsed: fmi3Boolean,
    earlyReturnAllowed: fmi3Boolean,
    _requiredIntermediateVariables: *const fmi3ValueReference,
    nRequiredIntermediateVariables: usize,
    instanceEnvironment: fmi3InstanceEnvironment,
    logMessage: fmi3LogMessageCallback,
    intermediateUpdate: fmi3IntermediateUpdateCallback,
) -> fmi3Instance {
    const F: &str = "fmi3InstantiateCoSimulation";
    let made = catch_unwind(|| {
        instantiate(
            F,
            instanceName,
            instantiationToken,
            resourcePath,
            loggingOn,
            instanceEnvironment,
            logMessage,
            Interface::CoSimulation,
            CoSimulationOptions {
                event_mode_used: eventModeUsed,
                early_return_allowed: earlyReturnAllowed,
                required_intermediate_variables: nRequiredIntermediateVariables,
                intermediate_update: intermediateUpdate,
            },
        )
    });
    into_handle(made, F, logMessage, instanceEnvironment)
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3InstantiateScheduledExecution(
    _instanceName: fmi3String,
    _instantiationToken: fmi3String,
    _resourcePath: fmi3String,
    _visible: fmi3Boolean,
    _loggingOn: fmi3Boolean,
    instanceEnvironment: fmi3InstanceEnvironment,
    logMessage: fmi3LogMessageCallback,
    _clockUpdate: fmi3ClockUpdateCallback,
    _lockPreemption: fmi3LockPreemptionCallback,
    _unlockPreemption: fmi3UnlockPreemptionCallback,
) -> fmi3Instance {
    let _ = catch_unwind(|| {
        log_to_fmi3(
            logMessage,
            instanceEnvironment,
            Status::Error,
            LogCategory::StatusError,
            "fmi3InstantiateScheduledExecution: this FMU supports Co-Simulation and Model \
             Exchange, not Scheduled Execution",
        );
    });
    std::ptr::null_mut()
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3FreeInstance(instance: fmi3Instance) {
    // SAFETY: `instance` is NULL or an instance from fmi3Instantiate*, freed once.
    unsafe { glue::free_instance::<Fmi3Instance>(instance, "fmi3FreeInstance") }
}

// ---------------------------------------------------------------------------------
// Common functions
// ---------------------------------------------------------------------------------

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetDebugLogging(
    instance: fmi3Instance,
    loggingOn: fmi3Boolean,
    nCategories: usize,
    categories: *const fmi3String,
) -> fmi3Status {
    const F: &str = "fmi3SetDebugLogging";
    with_instance(instance, Function::SetDebugLogging, F, |inst| {
        // SAFETY: the host passes nCategories string pointers.
        let names = unsafe { input_slice(categories, nCategories, "categories[]")? };
        // SAFETY: each entry is NULL or a NUL-terminated string.
        unsafe { set_debug_logging(&mut inst.inner, loggingOn, names) }
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3EnterInitializationMode(
    instance: fmi3Instance,
    toleranceDefined: fmi3Boolean,
    tolerance: fmi3Float64,
    startTime: fmi3Float64,
    stopTimeDefined: fmi3Boolean,
    stopTime: fmi3Float64,
) -> fmi3Status {
    with_instance(
        instance,
        Function::EnterInitializationMode,
        "fmi3EnterInitializationMode",
        |inst| {
            let setup = inst.inner.setup_experiment(
                toleranceDefined.then_some(tolerance),
                startTime,
                stopTimeDefined.then_some(stopTime),
            );
            // A warning (a clamped tolerance) still enters initialization mode.
            if setup.as_ref().is_err_and(|f| f.status != Status::Warning) {
                return setup;
            }
            inst.inner.enter_initialization_mode()?;
            setup
        },
    )
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3ExitInitializationMode(instance: fmi3Instance) -> fmi3Status {
    with_instance(
        instance,
        Function::ExitInitializationMode,
        "fmi3ExitInitializationMode",
        // Co-Simulation with eventModeUsed ends it in event mode (the instance knows).
        |inst| inst.inner.exit_initialization_mode(),
    )
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3EnterEventMode(instance: fmi3Instance) -> fmi3Status {
    // Model Exchange from continuous-time mode; Co-Simulation from step mode, with
    // eventModeUsed (the instance refuses it otherwise).
    with_instance(
        instance,
        Function::Fmi3EnterEventMode,
        "fmi3EnterEventMode",
        |inst| inst.inner.enter_event_mode(),
    )
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3Terminate(instance: fmi3Instance) -> fmi3Status {
    with_instance(instance, Function::Terminate, "fmi3Terminate", |inst| {
        inst.inner.terminate()
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3Reset(instance: fmi3Instance) -> fmi3Status {
    with_instance(instance, Function::Reset, "fmi3Reset", |inst| {
        inst.inner.reset()
    })
}

// ---------------------------------------------------------------------------------
// Getting and setting variable values
// ---------------------------------------------------------------------------------

/// Body of the fmi3Get<Type> functions: converts the arrays and calls `get`.
fn get_values<T>(
    c: fmi3Instance,
    name: &str,
    vr: *const fmi3ValueReference,
    nvr: usize,
    value: *mut T,
    nvalues: usize,
    get: impl FnOnce(&mut Fmi3Instance, &[u32], &mut [T]) -> Outcome,
) -> fmi3Status {
    with_instance(c, Function::Fmi3Get, name, |inst| {
        check_counts(nvr, nvalues)?;
        // SAFETY: the host passes nvr value references and room for nvr values.
        let vrs = unsafe { input_slice(vr, nvr, "valueReferences[]")? };
        // SAFETY: as above.
        let values = unsafe { output_slice(value, nvr, "values[]")? };
        get(inst, vrs, values)
    })
}

/// Body of the fmi3Set<Type> functions.
fn set_values<T>(
    c: fmi3Instance,
    function: Function,
    name: &str,
    vr: *const fmi3ValueReference,
    nvr: usize,
    value: *const T,
    nvalues: usize,
    set: impl FnOnce(&mut Fmi3Instance, &[u32], &[T]) -> Outcome,
) -> fmi3Status {
    with_instance(c, function, name, |inst| {
        check_counts(nvr, nvalues)?;
        // SAFETY: the host passes nvr value references and nvr values.
        let vrs = unsafe { input_slice(vr, nvr, "valueReferences[]")? };
        // SAFETY: as above.
        let values = unsafe { input_slice(value, nvr, "values[]")? };
        set(inst, vrs, values)
    })
}

/// fmi3GetFloat64: the table's Reals through the instance (one call, so outputs are
/// computed once), and FMI 3.0's `time` and event indicators (which a Co-Simulation
/// instance shows too: `Instance::event_indicator_values`).
fn get_float64(inst: &mut Fmi3Instance, vrs: &[u32], values: &mut [f64]) -> Outcome {
    if vrs.iter().all(|&vr| Extra::of(vr).is_none()) {
        return inst.inner.get_real(vrs, values);
    }
    for (&vr, value) in vrs.iter().zip(values.iter_mut()) {
        match Extra::of(vr) {
            None => inst.inner.get_real(&[vr], std::slice::from_mut(value))?,
            Some(Extra::Time) => *value = inst.time(),
            // In either interface (FMI 3.0.2 section 4.2.1: in Step Mode
            // fmi3Get{VariableType} returns values for all variables).
            Some(Extra::Indicator(i)) => *value = inst.inner.event_indicator_values()?[i],
        }
    }
    Ok(())
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetFloat64(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *mut fmi3Float64,
    nValues: usize,
) -> fmi3Status {
    get_values(
        instance,
        "fmi3GetFloat64",
        valueReferences,
        nValueReferences,
        values,
        nValues,
        get_float64,
    )
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetInt32(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *mut fmi3Int32,
    nValues: usize,
) -> fmi3Status {
    get_values(
        instance,
        "fmi3GetInt32",
        valueReferences,
        nValueReferences,
        values,
        nValues,
        |inst, vrs, values| inst.inner.get_integer(vrs, values),
    )
}

/// Booleans pass through the instance's `i32` form in chunks of this size (no heap).
const BOOLEAN_CHUNK: usize = 16;

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetBoolean(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *mut fmi3Boolean,
    nValues: usize,
) -> fmi3Status {
    get_values(
        instance,
        "fmi3GetBoolean",
        valueReferences,
        nValueReferences,
        values,
        nValues,
        |inst, vrs, values| {
            let mut buffer = [0i32; BOOLEAN_CHUNK];
            for (vrs, values) in vrs
                .chunks(BOOLEAN_CHUNK)
                .zip(values.chunks_mut(BOOLEAN_CHUNK))
            {
                let ints = &mut buffer[..vrs.len()];
                inst.inner.get_boolean(vrs, ints)?;
                for (b, &i) in values.iter_mut().zip(ints.iter()) {
                    *b = i != 0;
                }
            }
            Ok(())
        },
    )
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetFloat64(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *const fmi3Float64,
    nValues: usize,
) -> fmi3Status {
    const F: &str = "fmi3SetFloat64";
    set_values(
        instance,
        Function::SetReal,
        F,
        valueReferences,
        nValueReferences,
        values,
        nValues,
        |inst, vrs, values| {
            if let Some(extra) = vrs.iter().find_map(|&vr| Extra::of(vr)) {
                return Err(Failure::error(format!(
                    "variable {} cannot be set: {}",
                    extra.name(),
                    match extra {
                        Extra::Time => "it is the independent variable",
                        Extra::Indicator(_) => "it is calculated by the model",
                    }
                )));
            }
            inst.inner.set_real(vrs, values)
        },
    )
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetInt32(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *const fmi3Int32,
    nValues: usize,
) -> fmi3Status {
    set_values(
        instance,
        Function::SetDiscrete,
        "fmi3SetInt32",
        valueReferences,
        nValueReferences,
        values,
        nValues,
        |inst, vrs, values| inst.inner.set_integer(vrs, values),
    )
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetBoolean(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *const fmi3Boolean,
    nValues: usize,
) -> fmi3Status {
    const F: &str = "fmi3SetBoolean";
    set_values(
        instance,
        Function::SetDiscrete,
        F,
        valueReferences,
        nValueReferences,
        values.cast::<u8>(),
        nValues,
        |inst, vrs, bytes| {
            // Read as bytes: a host's byte other than 0 or 1 must not be a Rust bool.
            let mut ints = Vec::with_capacity(bytes.len());
            for (&vr, &b) in vrs.iter().zip(bytes) {
                if b > 1 {
                    return Err(Failure::error(format!(
                        "value {b} for value reference {vr} is not a Boolean (0 or 1)"
                    )));
                }
                ints.push(i32::from(b));
            }
            inst.inner.set_boolean(vrs, &ints)
        },
    )
}

/// The failure of a get or set of a type this FMU has no variables of.
fn no_variables_of(
    c: fmi3Instance,
    name: &str,
    type_name: &str,
    vr: *const fmi3ValueReference,
    nvr: usize,
) -> fmi3Status {
    with_instance(c, Function::Unsupported, name, |_| {
        // SAFETY: the host passes nvr value references.
        let vrs = unsafe { input_slice(vr, nvr, "valueReferences[]")? };
        match vrs.first() {
            None => Ok(()),
            Some(&vr) => {
                let what = match (lookup(vr), Extra::of(vr)) {
                    (Some(v), _) => format!("{} is of type {:?}", v.name, v.base_type),
                    (None, Some(extra)) => format!("{} is of type Float64", extra.name()),
                    (None, None) => "it is unknown".to_owned(),
                };
                Err(Failure::error(format!(
                    "this FMU has no {type_name} variables; value reference {vr}: {what}"
                )))
            }
        }
    })
}

/// The failure of a function this FMU does not support (a capability it does not
/// declare), with the reason.
fn unsupported(c: fmi3Instance, name: &str, why: &str) -> fmi3Status {
    with_instance(c, Function::Unsupported, name, |_| Err(Failure::error(why)))
}

/// Get and set functions of the types without variables here.
macro_rules! no_variables {
    ($($get:ident, $set:ident, $ty:ty, $type_name:literal;)*) => {$(
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $get(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            _values: *mut $ty,
            _nValues: usize,
        ) -> fmi3Status {
            no_variables_of(instance, stringify!($get), $type_name, valueReferences, nValueReferences)
        }

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $set(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            _values: *const $ty,
            _nValues: usize,
        ) -> fmi3Status {
            no_variables_of(instance, stringify!($set), $type_name, valueReferences, nValueReferences)
        }
    )*};
}
no_variables! {
    fmi3GetFloat32, fmi3SetFloat32, fmi3Float32, "Float32";
    fmi3GetInt8, fmi3SetInt8, fmi3Int8, "Int8";
    fmi3GetUInt8, fmi3SetUInt8, fmi3UInt8, "UInt8";
    fmi3GetInt16, fmi3SetInt16, fmi3Int16, "Int16";
    fmi3GetUInt16, fmi3SetUInt16, fmi3UInt16, "UInt16";
    fmi3GetUInt32, fmi3SetUInt32, fmi3UInt32, "UInt32";
    fmi3GetInt64, fmi3SetInt64, fmi3Int64, "Int64";
    fmi3GetUInt64, fmi3SetUInt64, fmi3UInt64, "UInt64";
    fmi3GetString, fmi3SetString, fmi3String, "String";
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetBinary(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    _valueSizes: *mut usize,
    _values: *mut fmi3Binary,
    _nValues: usize,
) -> fmi3Status {
    no_variables_of(
        instance,
        "fmi3GetBinary",
        "Binary",
        valueReferences,
        nValueReferences,
    )
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetBinary(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    _valueSizes: *const usize,
    _values: *const fmi3Binary,
    _nValues: usize,
) -> fmi3Status {
    no_variables_of(
        instance,
        "fmi3SetBinary",
        "Binary",
        valueReferences,
        nValueReferences,
    )
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetClock(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    _values: *mut fmi3Clock,
) -> fmi3Status {
    no_variables_of(
        instance,
        "fmi3GetClock",
        "Clock",
        valueReferences,
        nValueReferences,
    )
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetClock(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    _values: *const fmi3Clock,
) -> fmi3Status {
    no_variables_of(
        instance,
        "fmi3SetClock",
        "Clock",
        valueReferences,
        nValueReferences,
    )
}

// ---------------------------------------------------------------------------------
// Unsupported capabilities: variable dependencies, configuration mode, clocks,
// output derivatives, scheduled execution
// ---------------------------------------------------------------------------------

const NO_PER_ELEMENT_DEPENDENCIES: &str =
    "providesPerElementDependencies is false: the dependencies are in modelDescription.xml";
const NO_STRUCTURAL_PARAMETERS: &str =
    "this FMU has no structural parameters, so no configuration mode";
const NO_CLOCKS: &str = "this FMU has no clocks";

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetNumberOfVariableDependencies(
    instance: fmi3Instance,
    _valueReference: fmi3ValueReference,
    _nDependencies: *mut usize,
) -> fmi3Status {
    unsupported(
        instance,
        "fmi3GetNumberOfVariableDependencies",
        NO_PER_ELEMENT_DEPENDENCIES,
    )
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetVariableDependencies(
    instance: fmi3Instance,
    _dependent: fmi3ValueReference,
    _elementIndicesOfDependent: *mut usize,
    _independents: *mut fmi3ValueReference,
    _elementIndicesOfIndependents: *mut usize,
    _dependencyKinds: *mut fmi3DependencyKind,
    _nDependencies: usize,
) -> fmi3Status {
    unsupported(
        instance,
        "fmi3GetVariableDependencies",
        NO_PER_ELEMENT_DEPENDENCIES,
    )
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3EnterConfigurationMode(instance: fmi3Instance) -> fmi3Status {
    unsupported(
        instance,
        "fmi3EnterConfigurationMode",
        NO_STRUCTURAL_PARAMETERS,
    )
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3ExitConfigurationMode(instance: fmi3Instance) -> fmi3Status {
    unsupported(
        instance,
        "fmi3ExitConfigurationMode",
        NO_STRUCTURAL_PARAMETERS,
    )
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetIntervalDecimal(
    instance: fmi3Instance,
    _valueReferences: *const fmi3ValueReference,
    _nValueReferences: usize,
    _intervals: *mut fmi3Float64,
    _qualifiers: *mut fmi3IntervalQualifier,
) -> fmi3Status {
    unsupported(instance, "fmi3GetIntervalDecimal", NO_CLOCKS)
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetIntervalFraction(
    instance: fmi3Instance,
    _valueReferences: *const fmi3ValueReference,
    _nValueReferences: usize,
    _counters: *mut fmi3UInt64,
    _resolutions: *mut fmi3UInt64,
    _qualifiers: *mut fmi3IntervalQualifier,
) -> fmi3Status {
    unsupported(instance, "fmi3GetIntervalFraction", NO_CLOCKS)
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetShiftDecimal(
    instance: fmi3Instance,
    _valueReferences: *const fmi3ValueReference,
    _nValueReferences: usize,
    _shifts: *mut fmi3Float64,
) -> fmi3Status {
    unsupported(instance, "fmi3GetShiftDecimal", NO_CLOCKS)
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetShiftFraction(
    instance: fmi3Instance,
    _valueReferences: *const fmi3ValueReference,
    _nValueReferences: usize,
    _counters: *mut fmi3UInt64,
    _resolutions: *mut fmi3UInt64,
) -> fmi3Status {
    unsupported(instance, "fmi3GetShiftFraction", NO_CLOCKS)
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetIntervalDecimal(
    instance: fmi3Instance,
    _valueReferences: *const fmi3ValueReference,
    _nValueReferences: usize,
    _intervals: *const fmi3Float64,
) -> fmi3Status {
    unsupported(instance, "fmi3SetIntervalDecimal", NO_CLOCKS)
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetIntervalFraction(
    instance: fmi3Instance,
    _valueReferences: *const fmi3ValueReference,
    _nValueReferences: usize,
    _counters: *const fmi3UInt64,
    _resolutions: *const fmi3UInt64,
) -> fmi3Status {
    unsupported(instance, "fmi3SetIntervalFraction", NO_CLOCKS)
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetShiftDecimal(
    instance: fmi3Instance,
    _valueReferences: *const fmi3ValueReference,
    _nValueReferences: usize,
    _shifts: *const fmi3Float64,
) -> fmi3Status {
    unsupported(instance, "fmi3SetShiftDecimal", NO_CLOCKS)
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetShiftFraction(
    instance: fmi3Instance,
    _valueReferences: *const fmi3ValueReference,
    _nValueReferences: usize,
    _counters: *const fmi3UInt64,
    _resolutions: *const fmi3UInt64,
) -> fmi3Status {
    unsupported(instance, "fmi3SetShiftFraction", NO_CLOCKS)
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetOutputDerivatives(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    orders: *const fmi3Int32,
    values: *mut fmi3Float64,
    nValues: usize,
) -> fmi3Status {
    const F: &str = "fmi3GetOutputDerivatives";
    with_instance(instance, Function::GetOutputDerivatives, F, |inst| {
        if nValues != nValueReferences {
            return Err(Failure::error(format!(
                "nValues = {nValues}, but {nValueReferences} value references were given"
            )));
        }
        // SAFETY: the host passes nValueReferences elements in each array.
        let vrs = unsafe { input_slice(valueReferences, nValueReferences, "valueReferences[]")? };
        // SAFETY: as above.
        let orders = unsafe { input_slice(orders, nValueReferences, "orders[]")? };
        // SAFETY: as above; the values are written, not read.
        let values = unsafe { output_slice(values, nValues, "values[]")? };
        inst.inner.get_real_output_derivatives(vrs, orders, values)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3ActivateModelPartition(
    instance: fmi3Instance,
    _clockReference: fmi3ValueReference,
    _activationTime: fmi3Float64,
) -> fmi3Status {
    unsupported(
        instance,
        "fmi3ActivateModelPartition",
        "this FMU does not support Scheduled Execution",
    )
}

// ---------------------------------------------------------------------------------
// FMU state (the bodies are the FMI 2.0 layer's; fmi3FMUState is the same pointer)
// ---------------------------------------------------------------------------------

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetFMUState(
    instance: fmi3Instance,
    FMUState: *mut fmi3FMUState,
) -> fmi3Status {
    const F: &str = "fmi3GetFMUState";
    // SAFETY: the host passes a valid slot (or NULL, refused).
    with_instance(instance, Function::FmuState, F, |inst| unsafe {
        get_state(&inst.inner, FMUState)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetFMUState(
    instance: fmi3Instance,
    FMUState: fmi3FMUState,
) -> fmi3Status {
    const F: &str = "fmi3SetFMUState";
    // SAFETY: the host passes a state from this FMU.
    with_instance(instance, Function::FmuState, F, |inst| unsafe {
        set_state(&mut inst.inner, FMUState)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3FreeFMUState(
    instance: fmi3Instance,
    FMUState: *mut fmi3FMUState,
) -> fmi3Status {
    const F: &str = "fmi3FreeFMUState";
    // SAFETY: the host passes NULL or a slot holding NULL or a state from this FMU.
    with_instance(instance, Function::FmuState, F, |_| unsafe {
        free_state(FMUState)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SerializedFMUStateSize(
    instance: fmi3Instance,
    FMUState: fmi3FMUState,
    size: *mut usize,
) -> fmi3Status {
    const F: &str = "fmi3SerializedFMUStateSize";
    // SAFETY: the host passes a state from this FMU and a writable size.
    with_instance(instance, Function::FmuState, F, |_| unsafe {
        serialized_size(FMUState, size)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SerializeFMUState(
    instance: fmi3Instance,
    FMUState: fmi3FMUState,
    serializedState: *mut fmi3Byte,
    size: usize,
) -> fmi3Status {
    const F: &str = "fmi3SerializeFMUState";
    // SAFETY: the host passes a state from this FMU and a buffer of `size` bytes.
    with_instance(instance, Function::FmuState, F, |_| unsafe {
        serialize_state(
            FMUState,
            serializedState,
            size,
            "fmi3SerializedFMUStateSize",
        )
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3DeserializeFMUState(
    instance: fmi3Instance,
    serializedState: *const fmi3Byte,
    size: usize,
    FMUState: *mut fmi3FMUState,
) -> fmi3Status {
    const F: &str = "fmi3DeserializeFMUState";
    // SAFETY: the host passes `size` readable bytes and a valid slot.
    with_instance(instance, Function::FmuState, F, |_| unsafe {
        deserialize_state(serializedState, size, FMUState)
    })
}

// ---------------------------------------------------------------------------------
// Partial derivatives
// ---------------------------------------------------------------------------------

/// The four arrays of fmi3GetDirectionalDerivative / fmi3GetAdjointDerivative as
/// slices: `seed` has `n_seed` entries and `sensitivity` `n_sensitivity`, each of
/// which must be the count of knowns or unknowns the function says.
struct DerivativeArgs<'a> {
    unknowns: &'a [u32],
    knowns: &'a [u32],
    seed: &'a [f64],
    sensitivity: &'a mut [f64],
}

/// # Safety
/// The pointers must be valid for their counts (FMI contract).
unsafe fn derivative_args<'a>(
    unknowns: *const fmi3ValueReference,
    n_unknowns: usize,
    knowns: *const fmi3ValueReference,
    n_knowns: usize,
    seed: *const fmi3Float64,
    n_seed: usize,
    sensitivity: *mut fmi3Float64,
    n_sensitivity: usize,
    (seed_len, seed_of): (usize, &str),
    (sensitivity_len, sensitivity_of): (usize, &str),
) -> Outcome<DerivativeArgs<'a>> {
    if n_seed != seed_len || n_sensitivity != sensitivity_len {
        return Err(Failure::error(format!(
            "nSeed = {n_seed} and nSensitivity = {n_sensitivity}, but this FMU's \
             variables are scalars: nSeed must be {seed_of} = {seed_len} and nSensitivity \
             {sensitivity_of} = {sensitivity_len}"
        )));
    }
    // SAFETY: valid for their counts by the caller's contract.
    unsafe {
        Ok(DerivativeArgs {
            unknowns: input_slice(unknowns, n_unknowns, "unknowns[]")?,
            knowns: input_slice(knowns, n_knowns, "knowns[]")?,
            seed: input_slice(seed, n_seed, "seed[]")?,
            sensitivity: output_slice(sensitivity, n_sensitivity, "sensitivity[]")?,
        })
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetDirectionalDerivative(
    instance: fmi3Instance,
    unknowns: *const fmi3ValueReference,
    nUnknowns: usize,
    knowns: *const fmi3ValueReference,
    nKnowns: usize,
    seed: *const fmi3Float64,
    nSeed: usize,
    sensitivity: *mut fmi3Float64,
    nSensitivity: usize,
) -> fmi3Status {
    const F: &str = "fmi3GetDirectionalDerivative";
    with_instance(instance, Function::Derivatives, F, |inst| {
        // SAFETY: the host passes arrays of the counts given.
        let a = unsafe {
            derivative_args(
                unknowns,
                nUnknowns,
                knowns,
                nKnowns,
                seed,
                nSeed,
                sensitivity,
                nSensitivity,
                (nKnowns, "nKnowns"),
                (nUnknowns, "nUnknowns"),
            )?
        };
        inst.inner
            .directional_derivative(a.unknowns, a.knowns, a.seed, a.sensitivity)
    })
}

/// fmi3GetAdjointDerivative: `sensitivity = J^T seed`, one column of `J` (one known
/// seeded with 1) per known, from the same Jacobian as the directional derivative.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetAdjointDerivative(
    instance: fmi3Instance,
    unknowns: *const fmi3ValueReference,
    nUnknowns: usize,
    knowns: *const fmi3ValueReference,
    nKnowns: usize,
    seed: *const fmi3Float64,
    nSeed: usize,
    sensitivity: *mut fmi3Float64,
    nSensitivity: usize,
) -> fmi3Status {
    const F: &str = "fmi3GetAdjointDerivative";
    with_instance(instance, Function::Derivatives, F, |inst| {
        // SAFETY: the host passes arrays of the counts given.
        let a = unsafe {
            derivative_args(
                unknowns,
                nUnknowns,
                knowns,
                nKnowns,
                seed,
                nSeed,
                sensitivity,
                nSensitivity,
                (nUnknowns, "nUnknowns"),
                (nKnowns, "nKnowns"),
            )?
        };
        if let Some(i) = a.seed.iter().position(|s| !s.is_finite()) {
            return Err(Failure::error(format!(
                "seed[{i}] = {} is not finite",
                a.seed[i]
            )));
        }
        let mut column = vec![0.0; a.unknowns.len()];
        let mut result = vec![0.0; a.knowns.len()];
        for (j, known) in a.knowns.iter().enumerate() {
            inst.inner.directional_derivative(
                a.unknowns,
                std::slice::from_ref(known),
                &[1.0],
                &mut column,
            )?;
            result[j] = column.iter().zip(a.seed).map(|(c, s)| c * s).sum();
        }
        a.sensitivity.copy_from_slice(&result);
        Ok(())
    })
}

// ---------------------------------------------------------------------------------
// Event mode (Model Exchange, and Co-Simulation with eventModeUsed)
// ---------------------------------------------------------------------------------

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3EvaluateDiscreteStates(instance: fmi3Instance) -> fmi3Status {
    // Without clocks there is nothing to evaluate beyond fmi3UpdateDiscreteStates.
    with_instance(
        instance,
        Function::UpdateDiscreteStates,
        "fmi3EvaluateDiscreteStates",
        |_| Ok(()),
    )
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3UpdateDiscreteStates(
    instance: fmi3Instance,
    discreteStatesNeedUpdate: *mut fmi3Boolean,
    terminateSimulation: *mut fmi3Boolean,
    nominalsOfContinuousStatesChanged: *mut fmi3Boolean,
    valuesOfContinuousStatesChanged: *mut fmi3Boolean,
    nextEventTimeDefined: *mut fmi3Boolean,
    nextEventTime: *mut fmi3Float64,
) -> fmi3Status {
    const F: &str = "fmi3UpdateDiscreteStates";
    with_instance(instance, Function::UpdateDiscreteStates, F, |inst| {
        let need_update = out_ptr(discreteStatesNeedUpdate, "discreteStatesNeedUpdate")?;
        let terminate = out_ptr(terminateSimulation, "terminateSimulation")?;
        let nominals = out_ptr(
            nominalsOfContinuousStatesChanged,
            "nominalsOfContinuousStatesChanged",
        )?;
        let values = out_ptr(
            valuesOfContinuousStatesChanged,
            "valuesOfContinuousStatesChanged",
        )?;
        let time_defined = out_ptr(nextEventTimeDefined, "nextEventTimeDefined")?;
        let next_time = out_ptr(nextEventTime, "nextEventTime")?;
        let changed = inst
            .inner
            .new_discrete_states()?
            .values_of_continuous_states_changed;
        // One call settles the discrete state (the indicators' hysteresis: see
        // model::indicators), and the model has no time events.
        *need_update = false;
        *terminate = false;
        *nominals = false;
        *values = changed;
        *time_defined = false;
        *next_time = 0.0;
        Ok(())
    })
}

// ---------------------------------------------------------------------------------
// Model Exchange
// ---------------------------------------------------------------------------------

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3EnterContinuousTimeMode(instance: fmi3Instance) -> fmi3Status {
    with_instance(
        instance,
        Function::EnterContinuousTimeMode,
        "fmi3EnterContinuousTimeMode",
        |inst| inst.inner.enter_continuous_time_mode(),
    )
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3CompletedIntegratorStep(
    instance: fmi3Instance,
    _noSetFMUStatePriorToCurrentPoint: fmi3Boolean,
    enterEventMode: *mut fmi3Boolean,
    terminateSimulation: *mut fmi3Boolean,
) -> fmi3Status {
    const F: &str = "fmi3CompletedIntegratorStep";
    with_instance(instance, Function::CompletedIntegratorStep, F, |inst| {
        let enter = out_ptr(enterEventMode, "enterEventMode")?;
        let terminate = out_ptr(terminateSimulation, "terminateSimulation")?;
        *enter = inst.inner.completed_integrator_step(F)?;
        *terminate = false;
        Ok(())
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetTime(instance: fmi3Instance, time: fmi3Float64) -> fmi3Status {
    with_instance(instance, Function::SetTime, "fmi3SetTime", |inst| {
        inst.inner.set_time(time)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetContinuousStates(
    instance: fmi3Instance,
    continuousStates: *const fmi3Float64,
    nContinuousStates: usize,
) -> fmi3Status {
    const F: &str = "fmi3SetContinuousStates";
    with_instance(instance, Function::SetContinuousStates, F, |inst| {
        // SAFETY: the host passes nContinuousStates values.
        let x = unsafe { input_slice(continuousStates, nContinuousStates, "continuousStates[]")? };
        inst.inner.set_continuous_states(x)
    })
}

/// The Model Exchange functions that fill one host vector: [`glue::get_vector`].
fn get_vector(
    c: fmi3Instance,
    function: Function,
    name: &str,
    what: &str,
    ptr: *mut fmi3Float64,
    n: usize,
    get: impl FnOnce(&mut Instance, &mut [f64]) -> Outcome,
) -> fmi3Status {
    // SAFETY: `c` and `ptr` come from the host under the FMI contract of the export.
    unsafe { glue::get_vector::<Fmi3Instance>(c, function, name, what, ptr, n, get) }.fmi3()
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetContinuousStateDerivatives(
    instance: fmi3Instance,
    derivatives: *mut fmi3Float64,
    nContinuousStates: usize,
) -> fmi3Status {
    get_vector(
        instance,
        Function::GetDerivatives,
        "fmi3GetContinuousStateDerivatives",
        "derivatives[]",
        derivatives,
        nContinuousStates,
        Instance::get_derivatives,
    )
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetEventIndicators(
    instance: fmi3Instance,
    eventIndicators: *mut fmi3Float64,
    nEventIndicators: usize,
) -> fmi3Status {
    get_vector(
        instance,
        Function::GetEventIndicators,
        "fmi3GetEventIndicators",
        "eventIndicators[]",
        eventIndicators,
        nEventIndicators,
        Instance::get_event_indicators,
    )
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetContinuousStates(
    instance: fmi3Instance,
    continuousStates: *mut fmi3Float64,
    nContinuousStates: usize,
) -> fmi3Status {
    get_vector(
        instance,
        Function::GetEventIndicators,
        "fmi3GetContinuousStates",
        "continuousStates[]",
        continuousStates,
        nContinuousStates,
        Instance::get_continuous_states,
    )
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetNominalsOfContinuousStates(
    instance: fmi3Instance,
    nominals: *mut fmi3Float64,
    nContinuousStates: usize,
) -> fmi3Status {
    get_vector(
        instance,
        Function::GetNominalsOfContinuousStates,
        "fmi3GetNominalsOfContinuousStates",
        "nominals[]",
        nominals,
        nContinuousStates,
        Instance::get_nominals_of_continuous_states,
    )
}

fn get_number(c: fmi3Instance, name: &str, out: *mut usize, n: usize) -> fmi3Status {
    with_instance(c, Function::GetNumberOf, name, |_| {
        *out_ptr(out, "the count")? = n;
        Ok(())
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetNumberOfEventIndicators(
    instance: fmi3Instance,
    nEventIndicators: *mut usize,
) -> fmi3Status {
    get_number(
        instance,
        "fmi3GetNumberOfEventIndicators",
        nEventIndicators,
        EVENT_INDICATORS,
    )
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetNumberOfContinuousStates(
    instance: fmi3Instance,
    nContinuousStates: *mut usize,
) -> fmi3Status {
    get_number(
        instance,
        "fmi3GetNumberOfContinuousStates",
        nContinuousStates,
        STATES.len(),
    )
}

// ---------------------------------------------------------------------------------
// Co-Simulation
// ---------------------------------------------------------------------------------

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3EnterStepMode(instance: fmi3Instance) -> fmi3Status {
    with_instance(
        instance,
        Function::EnterStepMode,
        "fmi3EnterStepMode",
        |inst| inst.inner.enter_step_mode(),
    )
}

/// The intermediate-update callback to call after a round that stopped at an event:
/// (callback, environment, event time, whether the step may return early there).
type PendingUpdate = (
    unsafe extern "C" fn(
        fmi3InstanceEnvironment,
        fmi3Float64,
        fmi3Boolean,
        fmi3Boolean,
        fmi3Boolean,
        fmi3Boolean,
        *mut fmi3Boolean,
        *mut fmi3Float64,
    ),
    fmi3InstanceEnvironment,
    f64,
    bool,
);

/// fmi3DoStep. The step runs in rounds that end at events when the importer may
/// return early or wants intermediate updates: after such a round the
/// `intermediateUpdate` callback (if any) hears of the event, outside any borrow of the
/// instance; with early return allowed the step returns there (`earlyReturn`,
/// `lastSuccessfulTime` = the event time), otherwise the next round goes on to the
/// same target. The results are those of one uninterrupted step
/// (`Simulation::advance_to_first_event`). Without either, one round does it all.
///
/// The callback is called with `intermediateStepFinished = true` (the FMU's
/// integration up to the event time is accepted: the point is on the trajectory and
/// will not be revised), `intermediateVariableSetRequested = false` and
/// `intermediateVariableGetAllowed = false`: no variable of this FMU is declared
/// `intermediateUpdate="true"` (instantiation accepts required intermediate variables
/// with a warning saying so), so inside the callback the table refuses fmi3Get{Type} and
/// fmi3Set{Type} (FMI 3.0.2 section 4.2.5, Intermediate Update Mode).
///
/// `eventHandlingNeeded` is always false: FMI 3.0.2 section 4.2.1 sets it for "an
/// event ... encountered by the FMU" for which "the importer has to enter Event
/// Mode". Every event of this model (a stop, sticking, a turn, breakaway, a
/// friction-law kink, an extreme of `a_body`) is located and handled by the FMU's
/// own integrator inside the step; there is nothing left for fmi3UpdateDiscreteStates
/// to do (no clocks, no discrete variables, no time events), so the importer need not
/// enter Event Mode. The Reference FMUs set it only for events they leave unhandled
/// when eventModeUsed is true (src/cosimulation.c, fmi3DoStep in fmi3Functions.c).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3DoStep(
    instance: fmi3Instance,
    currentCommunicationPoint: fmi3Float64,
    communicationStepSize: fmi3Float64,
    _noSetFMUStatePriorToCurrentPoint: fmi3Boolean,
    eventHandlingNeeded: *mut fmi3Boolean,
    terminateSimulation: *mut fmi3Boolean,
    earlyReturn: *mut fmi3Boolean,
    lastSuccessfulTime: *mut fmi3Float64,
) -> fmi3Status {
    const F: &str = "fmi3DoStep";
    let mut target = f64::NAN;
    let mut first = true;
    loop {
        let mut pending: Option<PendingUpdate> = None;
        let status = with_instance(instance, Function::DoStep, F, |inst| {
            let handle = out_ptr(eventHandlingNeeded, "eventHandlingNeeded")?;
            let terminate = out_ptr(terminateSimulation, "terminateSimulation")?;
            let early = out_ptr(earlyReturn, "earlyReturn")?;
            let last = out_ptr(lastSuccessfulTime, "lastSuccessfulTime")?;
            *handle = false;
            if first {
                // The usual step: inside the integrator's step, no event (fmi2DoStep's
                // fast path); anything else is checked and taken below.
                if inst
                    .inner
                    .usual_step(F, currentCommunicationPoint, communicationStepSize)
                {
                    *last = inst.inner.last_successful_time();
                    *terminate = false;
                    *early = false;
                    return Ok(());
                }
                target = inst
                    .inner
                    .begin_step(currentCommunicationPoint, communicationStepSize)?;
            }
            let stop_at_events = inst.early_return_allowed || inst.intermediate_update.is_some();
            let result = inst.inner.step_to(F, target, stop_at_events);
            // Written whatever the outcome (a discarded step tells how far it got).
            *last = inst.inner.last_successful_time();
            *terminate = result.is_err() && inst.inner.core.terminate_requested;
            *early = false;
            let end = result?;
            if end.early {
                *early = inst.early_return_allowed;
                if let Some(callback) = inst.intermediate_update {
                    pending = Some((callback, inst.environment, *last, inst.early_return_allowed));
                }
            }
            Ok(())
        });
        first = false;
        let Some((callback, environment, time, may_return)) = pending else {
            return status;
        };
        let mut requested = false;
        let mut requested_time = time;
        // SAFETY: `instance` is live (the call above succeeded on it) and no reference
        // to it is held here; the state is set through the raw pointer, so the
        // callback may call back into the FMU (the table then allows only what
        // Intermediate Update Mode allows).
        unsafe {
            (*instance.cast::<Fmi3Instance>())
                .inner
                .begin_intermediate_update()
        };
        // SAFETY: the host's callback, called as fmi3FunctionTypes.h declares it, with
        // pointers to two locals that outlive the call.
        unsafe {
            callback(
                environment,
                time,
                false, // intermediateVariableSetRequested
                false, // intermediateVariableGetAllowed
                true,  // intermediateStepFinished
                may_return,
                &mut requested,
                &mut requested_time,
            );
        }
        // SAFETY: as above.
        let resumed = unsafe {
            (*instance.cast::<Fmi3Instance>())
                .inner
                .end_intermediate_update()
        };
        // A call inside the callback was an error: the instance is in `error`, and the
        // step goes no further (the error was logged when it was made).
        if !resumed {
            return ERROR;
        }
        // Early return is allowed: the step returns at the event (whether or not the
        // callback asked: the event time is the earliest it could ask for).
        if may_return {
            return status;
        }
    }
}
