//! The FMI 2.0 C API, Co-Simulation and Model Exchange: every function of both,
//! `#[no_mangle]`.
//!
//! Each function checks its raw arguments, turns them into Rust types (slices,
//! `&str`, `&mut Instance`) or an error status, and runs its body through the gate
//! shared with FMI 3.0 (`glue::with_instance`: the calling-sequence table of
//! `state_machine` for the instance's interface and state, `catch_unwind`, so no panic
//! crosses the C boundary: it becomes `fmi2Fatal`). The bodies are in `instance`.
//!
//! # Safety
//! The contract of every `unsafe extern "C"` function here is the FMI 2.0 standard's:
//! `c` is NULL or an instance from `fmi2Instantiate` not yet freed, used by one thread
//! at a time; array arguments point to as many elements as their counts say; strings
//! are NUL-terminated. Within that contract nothing a host passes can cause undefined
//! behaviour; NULL pointers and bad values are refused with a status and a message.
#![allow(non_snake_case)] // the FMI function names are fixed by the standard
#![allow(clippy::missing_safety_doc)] // one contract for all exports: see above

use super::glue::{self, c_str, input_slice, output_slice, panic_text, set_debug_logging};
use super::instance::{Failure, Instance, Interface, Outcome};
use super::logging::{LogCategory, Logger, log_to};
use super::model_description::guid;
use super::state::{
    deserialize_state, free_state, get_state, serialize_state, serialized_size, set_state,
};
use super::state_machine::Function;
use super::status::Status;
use fmi_sys::fmi2::*;
use std::ffi::c_char;
use std::panic::{AssertUnwindSafe, catch_unwind};

/// The signature of every export, checked at compile time against fmi-sys's
/// `fmi2<Name>TYPE` (bindgen of the standard's fmi2FunctionTypes.h).
macro_rules! check_signatures {
    ($($name:ident: $ty:ident),* $(,)?) => {
        $(const _: $ty = Some($name);)*
    };
}
check_signatures!(
    fmi2GetTypesPlatform: fmi2GetTypesPlatformTYPE,
    fmi2GetVersion: fmi2GetVersionTYPE,
    fmi2SetDebugLogging: fmi2SetDebugLoggingTYPE,
    fmi2Instantiate: fmi2InstantiateTYPE,
    fmi2FreeInstance: fmi2FreeInstanceTYPE,
    fmi2SetupExperiment: fmi2SetupExperimentTYPE,
    fmi2EnterInitializationMode: fmi2EnterInitializationModeTYPE,
    fmi2ExitInitializationMode: fmi2ExitInitializationModeTYPE,
    fmi2Terminate: fmi2TerminateTYPE,
    fmi2Reset: fmi2ResetTYPE,
    fmi2GetReal: fmi2GetRealTYPE,
    fmi2GetInteger: fmi2GetIntegerTYPE,
    fmi2GetBoolean: fmi2GetBooleanTYPE,
    fmi2GetString: fmi2GetStringTYPE,
    fmi2SetReal: fmi2SetRealTYPE,
    fmi2SetInteger: fmi2SetIntegerTYPE,
    fmi2SetBoolean: fmi2SetBooleanTYPE,
    fmi2SetString: fmi2SetStringTYPE,
    fmi2GetFMUstate: fmi2GetFMUstateTYPE,
    fmi2SetFMUstate: fmi2SetFMUstateTYPE,
    fmi2FreeFMUstate: fmi2FreeFMUstateTYPE,
    fmi2SerializedFMUstateSize: fmi2SerializedFMUstateSizeTYPE,
    fmi2SerializeFMUstate: fmi2SerializeFMUstateTYPE,
    fmi2DeSerializeFMUstate: fmi2DeSerializeFMUstateTYPE,
    fmi2GetDirectionalDerivative: fmi2GetDirectionalDerivativeTYPE,
    fmi2SetRealInputDerivatives: fmi2SetRealInputDerivativesTYPE,
    fmi2GetRealOutputDerivatives: fmi2GetRealOutputDerivativesTYPE,
    fmi2DoStep: fmi2DoStepTYPE,
    fmi2CancelStep: fmi2CancelStepTYPE,
    fmi2GetStatus: fmi2GetStatusTYPE,
    fmi2GetRealStatus: fmi2GetRealStatusTYPE,
    fmi2GetIntegerStatus: fmi2GetIntegerStatusTYPE,
    fmi2GetBooleanStatus: fmi2GetBooleanStatusTYPE,
    fmi2GetStringStatus: fmi2GetStringStatusTYPE,
    fmi2EnterEventMode: fmi2EnterEventModeTYPE,
    fmi2NewDiscreteStates: fmi2NewDiscreteStatesTYPE,
    fmi2EnterContinuousTimeMode: fmi2EnterContinuousTimeModeTYPE,
    fmi2CompletedIntegratorStep: fmi2CompletedIntegratorStepTYPE,
    fmi2SetTime: fmi2SetTimeTYPE,
    fmi2SetContinuousStates: fmi2SetContinuousStatesTYPE,
    fmi2GetDerivatives: fmi2GetDerivativesTYPE,
    fmi2GetEventIndicators: fmi2GetEventIndicatorsTYPE,
    fmi2GetContinuousStates: fmi2GetContinuousStatesTYPE,
    fmi2GetNominalsOfContinuousStates: fmi2GetNominalsOfContinuousStatesTYPE,
);

/// The gate of every FMI 2.0 function with an instance ([`glue::with_instance`]),
/// its status as an `fmi2Status`.
#[inline(always)]
fn with_instance(
    c: fmi2Component,
    function: Function,
    name: &str,
    body: impl FnOnce(&mut Instance) -> Outcome,
) -> fmi2Status {
    glue::with_instance::<Instance>(c, function, name, body).fmi2()
}

// ---------------------------------------------------------------------------------
// Functions that need no instance
// ---------------------------------------------------------------------------------

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    catch_unwind(|| c"default".as_ptr()).unwrap_or(std::ptr::null())
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetVersion() -> *const c_char {
    catch_unwind(|| c"2.0".as_ptr()).unwrap_or(std::ptr::null())
}

/// Decodes `%XX` escapes of a URI (the resource location); `None` if malformed.
fn percent_decode(s: &str) -> Option<String> {
    let bytes = s.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let hex = std::str::from_utf8(bytes.get(i + 1..i + 3)?).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}

/// The local path of a `file:` resource URI (`file:///p`, `file://localhost/p`,
/// `file:/p`), percent-decoded; `None` if it is not one.
pub fn resource_path(uri: &str) -> Option<String> {
    let rest = uri.strip_prefix("file:")?;
    let path = if let Some(authority_and_path) = rest.strip_prefix("//") {
        let slash = authority_and_path.find('/')?;
        let authority = &authority_and_path[..slash];
        if !(authority.is_empty() || authority.eq_ignore_ascii_case("localhost")) {
            return None;
        }
        &authority_and_path[slash..]
    } else {
        rest
    };
    percent_decode(path)
}

fn instantiate(
    instance_name: fmi2String,
    fmu_type: fmi2Type,
    fmu_guid: fmi2String,
    resource_location: fmi2String,
    functions: *const fmi2CallbackFunctions,
    logging_on: bool,
) -> Option<Box<Instance>> {
    const F: &str = "fmi2Instantiate";
    if functions.is_null() {
        return None; // no logger to say why
    }
    // SAFETY: non-NULL; the host passes a valid fmi2CallbackFunctions (the struct is
    // copied, so it need not outlive this call).
    let callbacks = unsafe { *functions };
    let logger = callbacks.logger?;
    let environment = callbacks.componentEnvironment;
    #[allow(non_upper_case_globals)] // bindgen's names for the fmi2Type values
    let interface = match fmu_type {
        fmi2Type_fmi2CoSimulation => Ok(Interface::CoSimulation),
        fmi2Type_fmi2ModelExchange => Ok(Interface::ModelExchange),
        _ => Err(format!(
            "fmuType = {fmu_type} is not an interface of this FMU: fmi2ModelExchange = 0 or fmi2CoSimulation = 1"
        )),
    };
    let expected = guid();
    let instance = glue::instantiate(
        glue::Instantiation {
            function: F,
            instance_name,
            token: fmu_guid,
            token_argument: "fmuGUID",
            token_name: "GUID",
            expected_token: expected,
            interface,
            logging_on,
            event_mode_used: false,
        },
        |name| Logger::new(Some(logger), environment, name, logging_on),
        |name, message| {
            log_to(
                Some(logger),
                environment,
                name,
                Status::Error,
                LogCategory::StatusError,
                message,
            );
        },
    )?;
    // The FMU has no resources; the location is only checked and reported.
    // SAFETY: non-NULL strings from the host are NUL-terminated.
    if let Some(location) = unsafe { c_str(resource_location) } {
        let text = location.to_string_lossy();
        match resource_path(&text) {
            Some(path) => instance.log_debug(LogCategory::Calls, || {
                format!("{F}: resources at {path}")
            }),
            None if text.is_empty() => {}
            None => instance.logger.log(
                Status::Warning,
                LogCategory::StatusWarning,
                &format!("{F}: fmuResourceLocation {text:?} is not a file URI; ignored (this FMU needs no resources)"),
            ),
        }
    }
    Some(Box::new(instance))
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Instantiate(
    instanceName: fmi2String,
    fmuType: fmi2Type,
    fmuGUID: fmi2String,
    fmuResourceLocation: fmi2String,
    functions: *const fmi2CallbackFunctions,
    _visible: fmi2Boolean,
    loggingOn: fmi2Boolean,
) -> fmi2Component {
    let made = catch_unwind(|| {
        instantiate(
            instanceName,
            fmuType,
            fmuGUID,
            fmuResourceLocation,
            functions,
            loggingOn != 0,
        )
    });
    match made {
        Ok(Some(instance)) => Box::into_raw(instance).cast(),
        Ok(None) => std::ptr::null_mut(),
        Err(payload) => {
            let _ = catch_unwind(AssertUnwindSafe(|| {
                report_instantiate_panic(functions, instanceName, &*payload);
            }));
            std::ptr::null_mut()
        }
    }
}

/// Tells the host's logger (if there is one) that fmi2Instantiate panicked.
fn report_instantiate_panic(
    functions: *const fmi2CallbackFunctions,
    instance_name: fmi2String,
    payload: &(dyn std::any::Any + Send),
) {
    if functions.is_null() {
        return;
    }
    // SAFETY: non-NULL; the host passes a valid fmi2CallbackFunctions.
    let callbacks = unsafe { *functions };
    // SAFETY: a non-NULL name is NUL-terminated.
    let name = unsafe { c_str(instance_name) }.filter(|n| !n.is_empty());
    log_to(
        callbacks.logger,
        callbacks.componentEnvironment,
        name,
        Status::Fatal,
        LogCategory::StatusFatal,
        &format!("internal error: {}", panic_text(payload)),
    );
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2FreeInstance(c: fmi2Component) {
    // SAFETY: `c` is NULL or an instance from fmi2Instantiate, freed once.
    unsafe { glue::free_instance::<Instance>(c, "fmi2FreeInstance") }
}

// ---------------------------------------------------------------------------------
// Common functions
// ---------------------------------------------------------------------------------

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: fmi2Component,
    loggingOn: fmi2Boolean,
    nCategories: usize,
    categories: *const fmi2String,
) -> fmi2Status {
    with_instance(
        c,
        Function::SetDebugLogging,
        "fmi2SetDebugLogging",
        |inst| {
            // SAFETY: the host passes nCategories valid string pointers.
            let names = unsafe { input_slice(categories, nCategories, "categories[]")? };
            // SAFETY: each entry is NULL or a NUL-terminated string.
            unsafe { set_debug_logging(inst, loggingOn != 0, names) }
        },
    )
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: fmi2Component,
    toleranceDefined: fmi2Boolean,
    tolerance: fmi2Real,
    startTime: fmi2Real,
    stopTimeDefined: fmi2Boolean,
    stopTime: fmi2Real,
) -> fmi2Status {
    with_instance(
        c,
        Function::EnterInitializationMode,
        "fmi2SetupExperiment",
        |inst| {
            inst.setup_experiment(
                (toleranceDefined != 0).then_some(tolerance),
                startTime,
                (stopTimeDefined != 0).then_some(stopTime),
            )
        },
    )
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: fmi2Component) -> fmi2Status {
    with_instance(
        c,
        Function::EnterInitializationMode,
        "fmi2EnterInitializationMode",
        |inst| inst.enter_initialization_mode(),
    )
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: fmi2Component) -> fmi2Status {
    with_instance(
        c,
        Function::ExitInitializationMode,
        "fmi2ExitInitializationMode",
        |inst| inst.exit_initialization_mode(),
    )
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Terminate(c: fmi2Component) -> fmi2Status {
    with_instance(c, Function::Terminate, "fmi2Terminate", Instance::terminate)
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Reset(c: fmi2Component) -> fmi2Status {
    with_instance(c, Function::Reset, "fmi2Reset", Instance::reset)
}

/// Body of the fmi2Get<Type> functions: converts the arrays and calls `get`.
fn get_values<T>(
    c: fmi2Component,
    name: &str,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut T,
    get: impl FnOnce(&mut Instance, &[u32], &mut [T]) -> Outcome,
) -> fmi2Status {
    with_instance(c, Function::Get, name, |inst| {
        // SAFETY: the host passes nvr value references and room for nvr values.
        let vrs = unsafe { input_slice(vr, nvr, "vr[]")? };
        // SAFETY: as above.
        let values = unsafe { output_slice(value, nvr, "value[]")? };
        get(inst, vrs, values)
    })
}

/// Body of the fmi2Set<Type> functions.
fn set_values<T>(
    c: fmi2Component,
    function: Function,
    name: &str,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const T,
    set: impl FnOnce(&mut Instance, &[u32], &[T]) -> Outcome,
) -> fmi2Status {
    with_instance(c, function, name, |inst| {
        // SAFETY: the host passes nvr value references and nvr values.
        let vrs = unsafe { input_slice(vr, nvr, "vr[]")? };
        // SAFETY: as above.
        let values = unsafe { input_slice(value, nvr, "value[]")? };
        set(inst, vrs, values)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetReal(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Real,
) -> fmi2Status {
    get_values(c, "fmi2GetReal", vr, nvr, value, Instance::get_real)
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetInteger(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Integer,
) -> fmi2Status {
    get_values(c, "fmi2GetInteger", vr, nvr, value, Instance::get_integer)
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetBoolean(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    get_values(c, "fmi2GetBoolean", vr, nvr, value, Instance::get_boolean)
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetString(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2String,
) -> fmi2Status {
    get_values(c, "fmi2GetString", vr, nvr, value, |inst, vrs, _| {
        inst.get_or_set_string(vrs)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetReal(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Real,
) -> fmi2Status {
    set_values(
        c,
        Function::SetReal,
        "fmi2SetReal",
        vr,
        nvr,
        value,
        Instance::set_real,
    )
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetInteger(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Integer,
) -> fmi2Status {
    set_values(
        c,
        Function::SetDiscrete,
        "fmi2SetInteger",
        vr,
        nvr,
        value,
        Instance::set_integer,
    )
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetBoolean(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Boolean,
) -> fmi2Status {
    set_values(
        c,
        Function::SetDiscrete,
        "fmi2SetBoolean",
        vr,
        nvr,
        value,
        |inst, vrs, values| inst.set_boolean(vrs, values),
    )
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetString(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2String,
) -> fmi2Status {
    set_values(
        c,
        Function::SetDiscrete,
        "fmi2SetString",
        vr,
        nvr,
        value,
        |inst, vrs, _| inst.get_or_set_string(vrs),
    )
}

// ---------------------------------------------------------------------------------
// FMU state
// ---------------------------------------------------------------------------------

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetFMUstate(
    c: fmi2Component,
    FMUstate: *mut fmi2FMUstate,
) -> fmi2Status {
    const F: &str = "fmi2GetFMUstate";
    // SAFETY: the host passes a valid slot (or NULL, refused).
    with_instance(c, Function::FmuState, F, |inst| unsafe {
        get_state(inst, FMUstate)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetFMUstate(c: fmi2Component, FMUstate: fmi2FMUstate) -> fmi2Status {
    const F: &str = "fmi2SetFMUstate";
    // SAFETY: the host passes a state from this FMU.
    with_instance(c, Function::FmuState, F, |inst| unsafe {
        set_state(inst, FMUstate)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2FreeFMUstate(
    c: fmi2Component,
    FMUstate: *mut fmi2FMUstate,
) -> fmi2Status {
    const F: &str = "fmi2FreeFMUstate";
    // SAFETY: the host passes NULL or a slot holding NULL or a state from this FMU.
    with_instance(c, Function::FmuState, F, |_| unsafe {
        free_state(FMUstate)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
    c: fmi2Component,
    FMUstate: fmi2FMUstate,
    size: *mut usize,
) -> fmi2Status {
    const F: &str = "fmi2SerializedFMUstateSize";
    // SAFETY: the host passes a state from this FMU and a writable size.
    with_instance(c, Function::FmuState, F, |_| unsafe {
        serialized_size(FMUstate, size)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SerializeFMUstate(
    c: fmi2Component,
    FMUstate: fmi2FMUstate,
    serializedState: *mut fmi2Byte,
    size: usize,
) -> fmi2Status {
    const F: &str = "fmi2SerializeFMUstate";
    // SAFETY: the host passes a state from this FMU and a buffer of `size` bytes.
    with_instance(c, Function::FmuState, F, |_| unsafe {
        serialize_state(
            FMUstate,
            serializedState.cast(),
            size,
            "fmi2SerializedFMUstateSize",
        )
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
    c: fmi2Component,
    serializedState: *const fmi2Byte,
    size: usize,
    FMUstate: *mut fmi2FMUstate,
) -> fmi2Status {
    const F: &str = "fmi2DeSerializeFMUstate";
    // SAFETY: the host passes `size` readable bytes and a valid slot.
    with_instance(c, Function::FmuState, F, |_| unsafe {
        deserialize_state(serializedState.cast(), size, FMUstate)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
    c: fmi2Component,
    vUnknown_ref: *const fmi2ValueReference,
    nUnknown: usize,
    vKnown_ref: *const fmi2ValueReference,
    nKnown: usize,
    dvKnown: *const fmi2Real,
    dvUnknown: *mut fmi2Real,
) -> fmi2Status {
    const NAME: &str = "fmi2GetDirectionalDerivative";
    with_instance(c, Function::Derivatives, NAME, |inst| {
        // SAFETY: the host passes nUnknown and nKnown elements in each array.
        let unknowns = unsafe { input_slice(vUnknown_ref, nUnknown, "vUnknown_ref[]")? };
        // SAFETY: as above.
        let knowns = unsafe { input_slice(vKnown_ref, nKnown, "vKnown_ref[]")? };
        // SAFETY: as above.
        let dv_known = unsafe { input_slice(dvKnown, nKnown, "dvKnown[]")? };
        // SAFETY: as above.
        let dv_unknown = unsafe { output_slice(dvUnknown, nUnknown, "dvUnknown[]")? };
        inst.directional_derivative(unknowns, knowns, dv_known, dv_unknown)
    })
}

// ---------------------------------------------------------------------------------
// Co-Simulation functions
// ---------------------------------------------------------------------------------

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    order: *const fmi2Integer,
    value: *const fmi2Real,
) -> fmi2Status {
    const NAME: &str = "fmi2SetRealInputDerivatives";
    with_instance(c, Function::SetRealInputDerivatives, NAME, |inst| {
        // SAFETY: the host passes nvr elements in each array.
        let vrs = unsafe { input_slice(vr, nvr, "vr[]")? };
        // SAFETY: as above.
        let orders = unsafe { input_slice(order, nvr, "order[]")? };
        // SAFETY: as above.
        let values = unsafe { input_slice(value, nvr, "value[]")? };
        inst.set_real_input_derivatives(vrs, orders, values)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    order: *const fmi2Integer,
    value: *mut fmi2Real,
) -> fmi2Status {
    const NAME: &str = "fmi2GetRealOutputDerivatives";
    with_instance(c, Function::GetOutputDerivatives, NAME, |inst| {
        // SAFETY: the host passes nvr elements in each array.
        let vrs = unsafe { input_slice(vr, nvr, "vr[]")? };
        // SAFETY: as above.
        let orders = unsafe { input_slice(order, nvr, "order[]")? };
        // SAFETY: as above; the values are written, not read.
        let values = unsafe { output_slice(value, nvr, "value[]")? };
        inst.get_real_output_derivatives(vrs, orders, values)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2DoStep(
    c: fmi2Component,
    currentCommunicationPoint: fmi2Real,
    communicationStepSize: fmi2Real,
    _noSetFMUStatePriorToCurrentPoint: fmi2Boolean,
) -> fmi2Status {
    with_instance(c, Function::DoStep, "fmi2DoStep", |inst| {
        inst.do_step(
            "fmi2DoStep",
            currentCommunicationPoint,
            communicationStepSize,
        )
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2CancelStep(c: fmi2Component) -> fmi2Status {
    // fmi2DoStep never returns fmi2Pending, so there is never a step to cancel: the
    // state table refuses this call in every state this FMU can be in.
    with_instance(c, Function::CancelStep, "fmi2CancelStep", |_| Ok(()))
}

/// Body of the fmi2Get<Type>Status functions.
fn get_status<T>(
    c: fmi2Component,
    name: &str,
    value: *mut T,
    answer: impl FnOnce(&Instance) -> Outcome<T>,
) -> fmi2Status {
    with_instance(c, Function::GetStatus, name, |inst| {
        if value.is_null() {
            return Err(Failure::error("value is NULL"));
        }
        let v = answer(inst)?;
        // SAFETY: checked non-NULL; the host passes room for one value.
        unsafe { value.write(v) };
        Ok(())
    })
}

fn not_available<T>(s: fmi2StatusKind) -> Outcome<T> {
    Err(Failure::discard(format!(
        "status kind {s} is not available (fmi2DoStep never returns fmi2Pending)"
    )))
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Status,
) -> fmi2Status {
    get_status(c, "fmi2GetStatus", value, |_| not_available(s))
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetRealStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Real,
) -> fmi2Status {
    get_status(c, "fmi2GetRealStatus", value, |inst| {
        if s == fmi2StatusKind_fmi2LastSuccessfulTime {
            Ok(inst.last_successful_time())
        } else {
            not_available(s)
        }
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetIntegerStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Integer,
) -> fmi2Status {
    get_status(c, "fmi2GetIntegerStatus", value, |_| not_available(s))
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetBooleanStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    get_status(c, "fmi2GetBooleanStatus", value, |inst| {
        if s == fmi2StatusKind_fmi2Terminated {
            // True after a failed step that no shorter step gets past.
            Ok(fmi2Boolean::from(inst.core.terminate_requested))
        } else {
            not_available(s)
        }
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetStringStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2String,
) -> fmi2Status {
    get_status(c, "fmi2GetStringStatus", value, |_| not_available(s))
}

// ---------------------------------------------------------------------------------
// Model Exchange functions
// ---------------------------------------------------------------------------------

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2EnterEventMode(c: fmi2Component) -> fmi2Status {
    with_instance(
        c,
        Function::Fmi2EnterEventMode,
        "fmi2EnterEventMode",
        |inst| inst.enter_event_mode(),
    )
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2NewDiscreteStates(
    c: fmi2Component,
    fmi2eventInfo: *mut fmi2EventInfo,
) -> fmi2Status {
    const NAME: &str = "fmi2NewDiscreteStates";
    with_instance(c, Function::NewDiscreteStates, NAME, |inst| {
        if fmi2eventInfo.is_null() {
            return Err(Failure::error("eventInfo is NULL"));
        }
        let info = inst.new_discrete_states()?;
        // SAFETY: checked non-NULL; the host passes a writable fmi2EventInfo.
        let out = unsafe { &mut *fmi2eventInfo };
        // One call settles every switch (see model::indicators::update), so no
        // further iteration is needed; no time events.
        out.newDiscreteStatesNeeded = 0;
        out.terminateSimulation = 0;
        out.nominalsOfContinuousStatesChanged = 0;
        out.valuesOfContinuousStatesChanged =
            fmi2Boolean::from(info.values_of_continuous_states_changed);
        out.nextEventTimeDefined = 0;
        out.nextEventTime = 0.0;
        Ok(())
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2EnterContinuousTimeMode(c: fmi2Component) -> fmi2Status {
    with_instance(
        c,
        Function::EnterContinuousTimeMode,
        "fmi2EnterContinuousTimeMode",
        |inst| inst.enter_continuous_time_mode(),
    )
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2CompletedIntegratorStep(
    c: fmi2Component,
    _noSetFMUStatePriorToCurrentPoint: fmi2Boolean,
    enterEventMode: *mut fmi2Boolean,
    terminateSimulation: *mut fmi2Boolean,
) -> fmi2Status {
    const NAME: &str = "fmi2CompletedIntegratorStep";
    with_instance(c, Function::CompletedIntegratorStep, NAME, |inst| {
        if enterEventMode.is_null() || terminateSimulation.is_null() {
            return Err(Failure::error(
                "enterEventMode or terminateSimulation is NULL",
            ));
        }
        let enter = inst.completed_integrator_step(NAME)?;
        // SAFETY: both checked non-NULL; the host passes writable booleans.
        unsafe {
            *enterEventMode = fmi2Boolean::from(enter);
            *terminateSimulation = 0;
        }
        Ok(())
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetTime(c: fmi2Component, time: fmi2Real) -> fmi2Status {
    with_instance(c, Function::SetTime, "fmi2SetTime", |inst| {
        inst.set_time(time)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetContinuousStates(
    c: fmi2Component,
    x: *const fmi2Real,
    nx: usize,
) -> fmi2Status {
    const NAME: &str = "fmi2SetContinuousStates";
    with_instance(c, Function::SetContinuousStates, NAME, |inst| {
        // SAFETY: the host passes nx states.
        let x = unsafe { input_slice(x, nx, "x[]")? };
        inst.set_continuous_states(x)
    })
}

/// The functions that fill a host array of `n` Reals: [`glue::get_vector`].
fn get_vector(
    c: fmi2Component,
    function: Function,
    name: &str,
    what: &str,
    ptr: *mut fmi2Real,
    n: usize,
    get: impl FnOnce(&mut Instance, &mut [f64]) -> Outcome,
) -> fmi2Status {
    // SAFETY: `c` and `ptr` come from the host under the FMI contract of the export.
    unsafe { glue::get_vector::<Instance>(c, function, name, what, ptr, n, get) }.fmi2()
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetDerivatives(
    c: fmi2Component,
    derivatives: *mut fmi2Real,
    nx: usize,
) -> fmi2Status {
    get_vector(
        c,
        Function::GetDerivatives,
        "fmi2GetDerivatives",
        "derivatives[]",
        derivatives,
        nx,
        Instance::get_derivatives,
    )
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetEventIndicators(
    c: fmi2Component,
    eventIndicators: *mut fmi2Real,
    ni: usize,
) -> fmi2Status {
    get_vector(
        c,
        Function::GetEventIndicators,
        "fmi2GetEventIndicators",
        "eventIndicators[]",
        eventIndicators,
        ni,
        Instance::get_event_indicators,
    )
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetContinuousStates(
    c: fmi2Component,
    x: *mut fmi2Real,
    nx: usize,
) -> fmi2Status {
    get_vector(
        c,
        Function::GetEventIndicators,
        "fmi2GetContinuousStates",
        "x[]",
        x,
        nx,
        Instance::get_continuous_states,
    )
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetNominalsOfContinuousStates(
    c: fmi2Component,
    x_nominal: *mut fmi2Real,
    nx: usize,
) -> fmi2Status {
    get_vector(
        c,
        Function::GetNominalsOfContinuousStates,
        "fmi2GetNominalsOfContinuousStates",
        "x_nominal[]",
        x_nominal,
        nx,
        Instance::get_nominals_of_continuous_states,
    )
}

#[cfg(test)]
mod tests {
    //! The panic guard every export goes through. No argument a host can pass makes
    //! the FMU panic, so these tests panic on purpose inside `with_instance`.
    use super::*;
    use crate::fmi::state_machine::MachineState;
    use std::ffi::{CStr, CString};
    use std::sync::{Mutex, OnceLock};

    const OK: fmi2Status = fmi2Status_fmi2OK;
    const ERROR: fmi2Status = fmi2Status_fmi2Error;
    const FATAL: fmi2Status = fmi2Status_fmi2Fatal;

    /// Messages that reach fmi-sys's logger (it forwards them to the `log` crate).
    static LOG: Mutex<Vec<(String, String)>> = Mutex::new(Vec::new());

    struct Capture;

    impl log::Log for Capture {
        fn enabled(&self, _: &log::Metadata) -> bool {
            true
        }
        fn log(&self, record: &log::Record) {
            let line = (record.target().to_owned(), record.args().to_string());
            LOG.lock().unwrap_or_else(|e| e.into_inner()).push(line);
        }
        fn flush(&self) {}
    }

    fn logged(instance: &str, text: &str) -> bool {
        LOG.lock()
            .unwrap_or_else(|e| e.into_inner())
            .iter()
            .any(|(i, m)| i == instance && m.contains(text))
    }

    /// An instance made by the real fmi2Instantiate, logging through fmi-sys.
    fn instantiate(name: &CStr) -> fmi2Component {
        static INSTALLED: OnceLock<()> = OnceLock::new();
        INSTALLED.get_or_init(|| {
            let _ = log::set_logger(&Capture);
            log::set_max_level(log::LevelFilter::Trace);
        });
        let callbacks = fmi2CallbackFunctions {
            logger: Some(fmi_sys::fmi2::logger::callback_logger_handler),
            allocateMemory: None,
            freeMemory: None,
            stepFinished: None,
            componentEnvironment: std::ptr::null_mut(),
        };
        let guid = CString::new(guid()).unwrap();
        // SAFETY: valid strings and callbacks for the duration of the call.
        let c = unsafe {
            fmi2Instantiate(
                name.as_ptr(),
                fmi2Type_fmi2CoSimulation,
                guid.as_ptr(),
                std::ptr::null(),
                &callbacks,
                0,
                0,
            )
        };
        assert!(!c.is_null());
        c
    }

    fn machine(c: fmi2Component) -> MachineState {
        // SAFETY: a live instance of this library, not used elsewhere meanwhile.
        unsafe { &*c.cast::<Instance>() }.core.machine
    }

    #[test]
    fn a_panic_becomes_fatal_with_a_message_and_then_only_free_is_allowed() {
        let c = instantiate(c"panic_in_a_call");
        let status = with_instance(
            c,
            Function::EnterInitializationMode,
            "fmi2SetupExperiment",
            |_| panic!("injected failure"),
        );
        assert_eq!(status, FATAL);
        assert_eq!(machine(c), MachineState::Fatal);
        assert!(logged(
            "panic_in_a_call",
            "fmi2SetupExperiment: internal error: injected failure"
        ));
        // SAFETY: `c` is live until fmi2FreeInstance.
        unsafe {
            assert_eq!(fmi2Reset(c), ERROR);
            assert_eq!(fmi2DoStep(c, 0.0, 1e-3, 0), ERROR);
            assert_eq!(fmi2SetDebugLogging(c, 1, 0, std::ptr::null()), ERROR);
            assert!(logged(
                "panic_in_a_call",
                "fmi2Reset: illegal call in state fatal"
            ));
            assert_eq!(machine(c), MachineState::Fatal, "fatal is final");
            fmi2FreeInstance(c);
        }
    }

    #[test]
    fn a_panic_with_a_formatted_payload_is_reported_too() {
        let c = instantiate(c"panic_with_string");
        let status = with_instance(c, Function::Reset, "fmi2Reset", |inst| {
            let t = inst.core.start_time;
            panic!("formatted at t = {t}")
        });
        assert_eq!(status, FATAL);
        assert!(logged(
            "panic_with_string",
            "fmi2Reset: internal error: formatted at t = 0"
        ));
        // Other instances are not affected.
        let other = instantiate(c"panic_bystander");
        // SAFETY: both instances are live until freed here.
        unsafe {
            assert_eq!(fmi2SetupExperiment(other, 1, 1e-8, 0.0, 0, 0.0), OK);
            assert_eq!(fmi2EnterInitializationMode(other), OK);
            assert_eq!(fmi2ExitInitializationMode(other), OK);
            assert_eq!(fmi2DoStep(other, 0.0, 1e-3, 0), OK);
            fmi2FreeInstance(other);
            fmi2FreeInstance(c);
        }
    }
}
