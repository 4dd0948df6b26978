//! What the FMI 2.0 and FMI 3.0 C glue share: the one gate every call with an
//! instance goes through ([`with_instance`]: NULL check, calling-sequence table,
//! logging, error and fatal states, `catch_unwind`), the conversion of host arrays
//! and strings, instantiation, and the functions that fill one host vector.
//!
//! The gate knows the caller's function name (handed in by each export) and its FMI
//! version (from the [`Host`] type); every message of the call names that function.

use super::instance::{Failure, Instance, Outcome};
use super::logging::{LogCategory, Logger};
use super::state_machine::{Function, Interface, Refusal, Version};
use super::status::Status;
use std::ffi::{CStr, CString, c_char, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind};

/// What a C instance handle points to: the shared [`Instance`], with whatever the FMI
/// version's glue keeps beside it.
pub trait Host {
    const VERSION: Version;
    fn instance(&self) -> &Instance;
    fn instance_mut(&mut self) -> &mut Instance;
}

impl Host for Instance {
    const VERSION: Version = Version::Fmi2;

    #[inline(always)]
    fn instance(&self) -> &Instance {
        self
    }

    #[inline(always)]
    fn instance_mut(&mut self) -> &mut Instance {
        self
    }
}

/// Text of a panic payload, for the fatal-error message.
pub fn panic_text(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| (*s).to_owned())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".to_owned())
}

/// Runs `body` on the instance behind `c` if `function` may be called now (the table
/// of [`super::state_machine`], for the instance's interface and state), logging any
/// failure under the status categories with the caller's function `name` and moving
/// the calling-sequence state to `error` (on an error) or `fatal` (on a panic), as
/// the standards prescribe. Everything after the NULL check, the state check and the
/// logging included, runs inside `catch_unwind`.
#[inline(always)]
pub fn with_instance<H: Host>(
    c: *mut c_void,
    function: Function,
    name: &str,
    body: impl FnOnce(&mut H) -> Outcome,
) -> Status {
    if c.is_null() {
        return Status::Error;
    }
    // SAFETY: a non-NULL handle is, by the FMI contract, a pointer this library
    // returned from its instantiate function for this version (a `Box<H>`) and has not
    // freed; the host calls one instance from one thread at a time, and no other
    // reference to it is live (FMI 3.0's intermediate-update callback is called only
    // between two `with_instance` calls).
    let host = unsafe { &mut *c.cast::<H>() };
    match catch_unwind(AssertUnwindSafe(|| {
        checked_call(host, function, name, body)
    })) {
        Ok(status) => status,
        Err(payload) => fatal(host.instance_mut(), name, &*payload),
    }
}

/// The calling-sequence check, the call and its logging (see [`with_instance`]).
/// Everything but the checks and the call is out of line: the hot path of a
/// successful call is a table test, a flag test and the body.
#[inline(always)]
fn checked_call<H: Host>(
    host: &mut H,
    function: Function,
    name: &str,
    body: impl FnOnce(&mut H) -> Outcome,
) -> Status {
    let instance = host.instance_mut();
    let (interface, state) = (instance.core.interface, instance.core.machine);
    if let Err(refusal) = function.check(interface, state) {
        return refused(instance, H::VERSION, name, refusal);
    }
    if instance.logger.is_enabled(LogCategory::Calls) {
        log_call(instance, name);
    }
    match body(host) {
        Ok(()) => Status::Ok,
        Err(failure) => report_failure(host.instance_mut(), name, failure),
    }
}

/// [`checked_call`] of a function the table does not allow now: of the other
/// interface, or not in this state.
#[cold]
#[inline(never)]
fn refused(instance: &mut Instance, version: Version, name: &str, refusal: Refusal) -> Status {
    let state = instance.core.machine;
    let message = match refusal {
        Refusal::State => format!("{name}: illegal call in state {}", state.name_in(version)),
        Refusal::Interface => {
            let (this, other) = match instance.core.interface {
                Interface::CoSimulation => (Interface::CoSimulation, Interface::ModelExchange),
                Interface::ModelExchange => (Interface::ModelExchange, Interface::CoSimulation),
            };
            format!(
                "{name}: this instance was instantiated for {}; the function belongs to {}",
                this.name(),
                other.name()
            )
        }
    };
    instance
        .logger
        .log(Status::Error, LogCategory::StatusError, &message);
    instance.enter_error();
    Status::Error
}

/// The `logCategory` "logCalls" message of a call.
#[cold]
#[inline(never)]
fn log_call(instance: &Instance, name: &str) {
    instance.log_debug(LogCategory::Calls, || name.to_owned());
}

/// Logs a failed call, its message after the function's name, and moves to `error`
/// on an error.
#[cold]
#[inline(never)]
fn report_failure(instance: &mut Instance, name: &str, failure: Failure) -> Status {
    let Failure { status, message } = failure;
    let category = match status {
        Status::Warning | Status::Discard => LogCategory::StatusWarning,
        _ => LogCategory::StatusError,
    };
    instance
        .logger
        .log_args(status, category, format_args!("{name}: {message}"));
    if status == Status::Error {
        instance.enter_error();
    }
    status
}

/// A panic inside a call: the instance is `fatal` from here on.
#[cold]
#[inline(never)]
fn fatal(instance: &mut Instance, name: &str, payload: &(dyn std::any::Any + Send)) -> Status {
    // Unwinding left the instance's memory intact, but its content may be
    // half-updated: from here on the table allows freeing only.
    instance.enter_fatal();
    let _ = catch_unwind(AssertUnwindSafe(|| {
        instance.logger.log(
            Status::Fatal,
            LogCategory::StatusFatal,
            &format!("{name}: internal error: {}", panic_text(payload)),
        );
    }));
    Status::Fatal
}

/// The free function of either version: frees the instance if the table allows it
/// in its state (it does in every state but inside a step or the callback).
///
/// # Safety
/// `c` is NULL or a live `Box<H>` from this library's instantiate function, freed
/// once.
pub unsafe fn free_instance<H: Host>(c: *mut c_void, name: &str) {
    if c.is_null() {
        return;
    }
    let _ = catch_unwind(|| {
        // SAFETY: as in `with_instance`.
        let host = unsafe { &*c.cast::<H>() };
        let instance = host.instance();
        let state = instance.core.machine;
        if !Function::FreeInstance.is_allowed_in(instance.core.interface, state) {
            instance.logger.log(
                Status::Error,
                LogCategory::StatusError,
                &format!(
                    "{name}: illegal call in state {}",
                    state.name_in(H::VERSION)
                ),
            );
            return;
        }
        // SAFETY: `c` came from Box::into_raw in the instantiate function and the host
        // frees it once; after this call the host must not use it.
        drop(unsafe { Box::from_raw(c.cast::<H>()) });
    });
}

/// A host array as a slice: empty for `n == 0` whatever the pointer, an error for a
/// NULL pointer with `n > 0`.
///
/// # Safety
/// A non-NULL `ptr` must point to `n` valid, initialized elements.
#[inline(always)]
pub unsafe fn input_slice<'a, T>(ptr: *const T, n: usize, what: &str) -> Outcome<&'a [T]> {
    if !is_host_array(ptr, n, what)? {
        return Ok(&[]);
    }
    // SAFETY: non-NULL and, by the caller's contract, valid for n elements.
    Ok(unsafe { std::slice::from_raw_parts(ptr, n) })
}

/// Whether `(ptr, n)` is a non-empty host array; an error for a NULL pointer with
/// `n > 0`, a length no array can have, or a misaligned pointer (the rule of
/// [`super::host_array::check`], shared with the batch runner's C ABI).
#[inline(always)]
fn is_host_array<T>(ptr: *const T, n: usize, what: &str) -> Outcome<bool> {
    super::host_array::check(ptr, n).map_err(|problem| not_a_host_array(problem, n, what))
}

/// The failure of [`is_host_array`].
#[cold]
#[inline(never)]
fn not_a_host_array(problem: super::host_array::Problem, n: usize, what: &str) -> Failure {
    use super::host_array::Problem;
    Failure::error(match problem {
        Problem::Null => format!("{what} is NULL but n = {n}"),
        Problem::TooLong => format!("n = {n} is not a valid array length"),
        Problem::Misaligned => format!("{what} is not aligned for its element type"),
    })
}

/// As [`input_slice`], for an array the function writes.
///
/// # Safety
/// A non-NULL `ptr` must point to `n` writable elements not aliased elsewhere.
#[inline(always)]
pub unsafe fn output_slice<'a, T>(ptr: *mut T, n: usize, what: &str) -> Outcome<&'a mut [T]> {
    if !is_host_array(ptr.cast_const(), n, what)? {
        return Ok(&mut []);
    }
    // SAFETY: non-NULL and, by the caller's contract, valid and exclusive for n elements.
    Ok(unsafe { std::slice::from_raw_parts_mut(ptr, n) })
}

/// A non-NULL output pointer to one value, or an error naming it.
///
/// # Safety
/// A non-NULL `p` must point to writable memory of its type that nothing else refers
/// to during the call (the FMI contract of an output argument).
pub unsafe fn out_ptr<'a, T>(p: *mut T, what: &str) -> Outcome<&'a mut T> {
    if p.is_null() {
        return Err(Failure::error(format!("{what} is NULL")));
    }
    // SAFETY: non-NULL; valid and exclusive by the caller's contract.
    Ok(unsafe { &mut *p })
}

/// A host C string, or `None` for NULL.
///
/// # Safety
/// A non-NULL `s` must be a NUL-terminated string.
pub unsafe fn c_str<'a>(s: *const c_char) -> Option<&'a CStr> {
    // SAFETY: non-NULL strings are NUL-terminated by the caller's contract.
    (!s.is_null()).then(|| unsafe { CStr::from_ptr(s) })
}

/// The body of every function that fills one host vector of `n` Reals (the Model
/// Exchange vectors of both versions): the array named `what`, then `get`.
///
/// # Safety
/// `c` as for [`with_instance`]; a non-NULL `ptr` must point to `n` writable Reals
/// not aliased elsewhere (the FMI contract of these functions).
pub unsafe fn get_vector<H: Host>(
    c: *mut c_void,
    function: Function,
    name: &str,
    what: &str,
    ptr: *mut f64,
    n: usize,
    get: impl FnOnce(&mut Instance, &mut [f64]) -> Outcome,
) -> Status {
    with_instance(c, function, name, |host: &mut H| {
        // SAFETY: by the caller's contract, n writable elements.
        let out = unsafe { output_slice(ptr, n, what)? };
        get(host.instance_mut(), out)
    })
}

/// What instantiation of either version checks and needs.
pub struct Instantiation<'a> {
    /// The instantiate function called.
    pub function: &'a str,
    pub instance_name: *const c_char,
    /// The GUID (FMI 2.0) or instantiation token (FMI 3.0) the host passes.
    pub token: *const c_char,
    /// Its argument's name (`fmuGUID`, `instantiationToken`) and its name in the
    /// message about a wrong one (`GUID`, `instantiationToken`).
    pub token_argument: &'a str,
    pub token_name: &'a str,
    pub expected_token: &'a str,
    /// The interface, or why the version's own arguments (FMI 2.0's `fmuType`, FMI
    /// 3.0's intermediate variables) are refused.
    pub interface: Result<Interface, String>,
    pub logging_on: bool,
    pub event_mode_used: bool,
}

/// Instantiation of either version: checks the name, the version's own arguments and
/// the token, and makes the instance with the logger `logger` makes from its name.
/// A refusal goes to `fail` (with the instance name, if it is known).
pub fn instantiate(
    args: Instantiation,
    logger: impl FnOnce(CString) -> Logger,
    fail: impl Fn(Option<&CStr>, &str),
) -> Option<Instance> {
    let f = args.function;
    // SAFETY: non-NULL strings from the host are NUL-terminated.
    let name = match unsafe { c_str(args.instance_name) } {
        Some(n) if !n.is_empty() => n,
        _ => {
            fail(None, &format!("{f}: instanceName is NULL or empty"));
            return None;
        }
    };
    let interface = match args.interface {
        Ok(interface) => interface,
        Err(why) => {
            fail(Some(name), &format!("{f}: {why}"));
            return None;
        }
    };
    let expected = args.expected_token;
    let (argument, token_name) = (args.token_argument, args.token_name);
    // SAFETY: as above.
    let wrong = match unsafe { c_str(args.token) }.map(CStr::to_bytes) {
        Some(t) if t == expected.as_bytes() => None,
        Some([]) => Some(format!("{argument} is empty")),
        Some(t) => Some(format!(
            "wrong {token_name} {:?}",
            String::from_utf8_lossy(t)
        )),
        None => Some(format!("{argument} is NULL")),
    };
    if let Some(what) = wrong {
        fail(Some(name), &format!("{f}: {what}; this FMU is {expected}"));
        return None;
    }
    Some(Instance::new(
        logger(CString::from(name)),
        interface,
        args.event_mode_used,
    ))
}

/// The body of fmi2SetDebugLogging and fmi3SetDebugLogging: all categories (none
/// named) or the named ones on or off; unknown names are a warning.
///
/// # Safety
/// Each entry of `names` must be NULL or a NUL-terminated string.
pub(crate) unsafe fn set_debug_logging(
    inst: &mut Instance,
    on: bool,
    names: &[*const c_char],
) -> Outcome {
    if names.is_empty() {
        inst.logger.set_all(on);
        return Ok(());
    }
    let mut unknown = Vec::new();
    for &name in names {
        // SAFETY: each entry is NULL or a NUL-terminated string.
        let text = unsafe { c_str(name) }.map(|s| s.to_string_lossy().into_owned());
        match text.as_deref().and_then(LogCategory::from_name) {
            Some(category) => inst.logger.set(category, on),
            None => unknown.push(text.unwrap_or_else(|| "NULL".into())),
        }
    }
    if unknown.is_empty() {
        Ok(())
    } else {
        Err(Failure {
            status: Status::Warning,
            message: format!(
                "unknown log categories {unknown:?}; known are logEvents, logCalls, logStatusWarning, logStatusError, logStatusFatal"
            ),
        })
    }
}
