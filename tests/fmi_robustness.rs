//! Robustness of the FMI 2.0 Co-Simulation interface, driven through the built
//! library's raw C API (tests/common): the calling sequence, instantiation, value
//! access, non-finite and extreme input, stepping, FMU states, panics and threads.
//!
//! Every test checks the returned `fmi2Status` and that the message the FMU logs
//! names the problem. The calling-sequence table below is written from the
//! standard (FMI 2.0.4, section 4.2.4), independently of `src/fmi/state_machine.rs`.

mod common;

use common::{
    DISCARD, ERROR, FmuState, Instance, InstantiateArgs, OK, callbacks, messages_of, vr, within,
};
use fmi_sys::fmi2::*;
use std::ffi::{CStr, CString};
use std::time::Duration;

/// Bound on the CPU time of one FMI call (see `common::within`: CPU time, so waiting
/// for a core on a loaded machine does not count). The costliest call here is a step
/// that uses up its budget of 100 000 internal steps on the stiff model: 0.97 s of CPU
/// in a debug build, 65 ms in a release build. 4x the debug figure.
const HANG_LIMIT: Duration = Duration::from_secs(4);

/// Start time at which a stiff linear spring (see [`stiff`]) needs steps below the
/// resolution of `t`: the integrator cannot meet the tolerance on the first step.
const FAILING_START: f64 = 1e6;

/// A linear spring of 1e12 N/m on 1 g: natural period 2e-7 s, so the explicit
/// integrator needs steps of ~1e-9 s to meet a tolerance of 1e-8.
fn stiff(fmu: &Instance) {
    assert_eq!(fmu.set_integer(vr::SPRING_MODEL, 3), OK);
    assert_eq!(fmu.set_reals(&[vr::C_LIN, vr::M], &[1e12, 1e-3]), OK);
}

/// An instance in `stepFailed`: its first step returned fmi2Discard.
fn step_failed(name: &str) -> Instance {
    let fmu = Instance::new(name);
    stiff(&fmu);
    assert_eq!(fmu.setup(Some(1e-8), FAILING_START, None), OK);
    assert_eq!(fmu.enter_init(), OK);
    assert_eq!(fmu.exit_init(), OK);
    fmu.expect(DISCARD, &["fmi2DoStep", "tolerance"], |f| {
        f.do_step(FAILING_START, 1e-3)
    });
    fmu
}

/// An instance in `error`: a step from the wrong time.
fn in_error(name: &str) -> Instance {
    let fmu = Instance::new(name);
    fmu.initialize();
    fmu.expect(ERROR, &["currentCommunicationPoint"], |f| {
        f.do_step(1.0, 1e-3)
    });
    fmu
}

/// One FMI call on an instance, returning its status.
type FmuCall = fn(&Instance) -> fmi2Status;

/// Bit patterns, so that comparisons are exact and NaN-safe.
fn bits(values: &[f64]) -> Vec<u64> {
    values.iter().map(|v| v.to_bits()).collect()
}

// ---------------------------------------------------------------------------------
// 1. Calling sequence
// ---------------------------------------------------------------------------------

/// The states a host can bring an instance into. `stepInProgress` and `stepCanceled`
/// need an asynchronous step (this FMU's fmi2DoStep never returns fmi2Pending) and
/// `fatal` a panic, so they cannot be reached through the API.
#[derive(Debug, Clone, Copy)]
enum Reachable {
    Instantiated,
    InitializationMode,
    StepComplete,
    StepFailed,
    Terminated,
    Error,
}

const REACHABLE: [Reachable; 6] = [
    Reachable::Instantiated,
    Reachable::InitializationMode,
    Reachable::StepComplete,
    Reachable::StepFailed,
    Reachable::Terminated,
    Reachable::Error,
];

impl Reachable {
    fn name(self) -> &'static str {
        match self {
            Self::Instantiated => "instantiated",
            Self::InitializationMode => "initializationMode",
            Self::StepComplete => "stepComplete",
            Self::StepFailed => "stepFailed",
            Self::Terminated => "terminated",
            Self::Error => "error",
        }
    }

    /// A new instance in this state.
    fn enter(self, name: &str) -> Instance {
        match self {
            Self::Instantiated => Instance::new(name),
            Self::InitializationMode => {
                let fmu = Instance::new(name);
                assert_eq!(fmu.setup(Some(1e-8), 0.0, None), OK);
                assert_eq!(fmu.enter_init(), OK);
                fmu
            }
            Self::StepComplete => {
                let fmu = Instance::new(name);
                fmu.initialize();
                fmu
            }
            Self::StepFailed => step_failed(name),
            Self::Terminated => {
                let fmu = Instance::new(name);
                fmu.initialize();
                assert_eq!(fmu.terminate(), OK);
                fmu
            }
            Self::Error => in_error(name),
        }
    }
}

/// What the calls below need: a valid FMU state and its serialized bytes.
struct Fixture {
    donor: Instance,
    state: FmuState,
    bytes: Vec<u8>,
}

impl Fixture {
    fn new() -> Self {
        let donor = Instance::new("rb_table_donor");
        donor.initialize();
        let (s, state) = donor.get_state();
        assert_eq!(s, OK);
        let (s, bytes) = donor.serialize(&state);
        assert_eq!(s, OK);
        Self {
            donor,
            state,
            bytes,
        }
    }
}

impl Drop for Fixture {
    fn drop(&mut self) {
        assert_eq!(self.donor.free_state(&mut self.state), OK);
    }
}

type Call = fn(&Instance, &Fixture) -> fmi2Status;

/// One row of the standard's table: the function, a call of it with valid arguments,
/// and the reachable states in which the standard allows it (in `REACHABLE` order:
/// instantiated, initializationMode, stepComplete, stepFailed, terminated, error).
struct Row {
    function: &'static str,
    call: Call,
    allowed: [bool; 6],
}

const fn row(function: &'static str, call: Call, allowed: [u8; 6]) -> Row {
    let mut a = [false; 6];
    let mut i = 0;
    while i < 6 {
        a[i] = allowed[i] == 1;
        i += 1;
    }
    Row {
        function,
        call,
        allowed: a,
    }
}

fn table() -> Vec<Row> {
    // SAFETY (every closure): a live instance and arguments valid for the call;
    // arrays of length 0 are passed as NULL, as the standard allows.
    vec![
        row(
            "fmi2SetDebugLogging",
            |f, _| unsafe { (f.api.set_debug_logging.unwrap())(f.c, 1, 0, std::ptr::null()) },
            [1, 1, 1, 1, 1, 1],
        ),
        row(
            "fmi2SetupExperiment",
            |f, _| f.setup(Some(1e-8), 0.0, None),
            [1, 0, 0, 0, 0, 0],
        ),
        row(
            "fmi2EnterInitializationMode",
            |f, _| f.enter_init(),
            [1, 0, 0, 0, 0, 0],
        ),
        row(
            "fmi2ExitInitializationMode",
            |f, _| f.exit_init(),
            [0, 1, 0, 0, 0, 0],
        ),
        row("fmi2Terminate", |f, _| f.terminate(), [0, 0, 1, 1, 0, 0]),
        row("fmi2Reset", |f, _| f.reset(), [1, 1, 1, 1, 1, 1]),
        row(
            "fmi2GetReal",
            |f, _| unsafe {
                (f.api.get_real.unwrap())(f.c, std::ptr::null(), 0, std::ptr::null_mut())
            },
            [0, 1, 1, 1, 1, 1],
        ),
        row(
            "fmi2GetInteger",
            |f, _| unsafe {
                (f.api.get_integer.unwrap())(f.c, std::ptr::null(), 0, std::ptr::null_mut())
            },
            [0, 1, 1, 1, 1, 1],
        ),
        row(
            "fmi2GetBoolean",
            |f, _| unsafe {
                (f.api.get_boolean.unwrap())(f.c, std::ptr::null(), 0, std::ptr::null_mut())
            },
            [0, 1, 1, 1, 1, 1],
        ),
        row(
            "fmi2GetString",
            |f, _| unsafe {
                (f.api.get_string.unwrap())(f.c, std::ptr::null(), 0, std::ptr::null_mut())
            },
            [0, 1, 1, 1, 1, 1],
        ),
        row(
            "fmi2SetReal",
            |f, _| unsafe { (f.api.set_real.unwrap())(f.c, std::ptr::null(), 0, std::ptr::null()) },
            [1, 1, 1, 0, 0, 0],
        ),
        row(
            "fmi2SetInteger",
            |f, _| unsafe {
                (f.api.set_integer.unwrap())(f.c, std::ptr::null(), 0, std::ptr::null())
            },
            [1, 1, 1, 0, 0, 0],
        ),
        row(
            "fmi2SetBoolean",
            |f, _| unsafe {
                (f.api.set_boolean.unwrap())(f.c, std::ptr::null(), 0, std::ptr::null())
            },
            [1, 1, 1, 0, 0, 0],
        ),
        row(
            "fmi2SetString",
            |f, _| unsafe {
                (f.api.set_string.unwrap())(f.c, std::ptr::null(), 0, std::ptr::null())
            },
            [1, 1, 1, 0, 0, 0],
        ),
        row(
            "fmi2GetFMUstate",
            |f, _| {
                let (s, mut state) = f.get_state();
                if !state.0.is_null() {
                    assert_eq!(f.free_state(&mut state), OK);
                }
                s
            },
            [1, 1, 1, 1, 1, 1],
        ),
        row(
            "fmi2SetFMUstate",
            |f, fix| f.set_state(&fix.state),
            [1, 1, 1, 1, 1, 1],
        ),
        row(
            "fmi2FreeFMUstate",
            |f, _| f.free_state(&mut FmuState(std::ptr::null_mut())),
            [1, 1, 1, 1, 1, 1],
        ),
        row(
            "fmi2SerializedFMUstateSize",
            |f, fix| {
                let mut size = 0;
                unsafe { (f.api.serialized_fmu_state_size.unwrap())(f.c, fix.state.0, &mut size) }
            },
            [1, 1, 1, 1, 1, 1],
        ),
        row(
            "fmi2SerializeFMUstate",
            |f, fix| {
                let mut buffer = vec![0u8; fix.bytes.len()];
                unsafe {
                    (f.api.serialize_fmu_state.unwrap())(
                        f.c,
                        fix.state.0,
                        buffer.as_mut_ptr().cast(),
                        buffer.len(),
                    )
                }
            },
            [1, 1, 1, 1, 1, 1],
        ),
        row(
            "fmi2DeSerializeFMUstate",
            |f, fix| {
                let (s, mut state) = f.deserialize(&fix.bytes);
                if !state.0.is_null() {
                    assert_eq!(f.free_state(&mut state), OK);
                }
                s
            },
            [1, 1, 1, 1, 1, 1],
        ),
        row(
            "fmi2GetDirectionalDerivative",
            |f, _| unsafe {
                (f.api.get_directional_derivative.unwrap())(
                    f.c,
                    std::ptr::null(),
                    0,
                    std::ptr::null(),
                    0,
                    std::ptr::null(),
                    std::ptr::null_mut(),
                )
            },
            [0, 1, 1, 1, 1, 1],
        ),
        row(
            "fmi2SetRealInputDerivatives",
            |f, _| unsafe {
                (f.api.set_real_input_derivatives.unwrap())(
                    f.c,
                    std::ptr::null(),
                    0,
                    std::ptr::null(),
                    std::ptr::null(),
                )
            },
            [1, 1, 1, 0, 0, 0],
        ),
        row(
            "fmi2GetRealOutputDerivatives",
            |f, _| unsafe {
                (f.api.get_real_output_derivatives.unwrap())(
                    f.c,
                    std::ptr::null(),
                    0,
                    std::ptr::null(),
                    std::ptr::null_mut(),
                )
            },
            [0, 0, 1, 1, 1, 1],
        ),
        row(
            "fmi2DoStep",
            |f, _| f.do_step(0.0, 1e-3),
            [0, 0, 1, 0, 0, 0],
        ),
        row("fmi2CancelStep", |f, _| f.cancel_step(), [0, 0, 0, 0, 0, 0]),
        row(
            "fmi2GetStatus",
            |f, _| f.status(fmi2StatusKind_fmi2DoStepStatus).0,
            [0, 0, 1, 1, 1, 0],
        ),
        row(
            "fmi2GetRealStatus",
            |f, _| f.last_successful_time().0,
            [0, 0, 1, 1, 1, 0],
        ),
        row(
            "fmi2GetIntegerStatus",
            |f, _| {
                let mut value = 0;
                unsafe {
                    (f.api.get_integer_status.unwrap())(
                        f.c,
                        fmi2StatusKind_fmi2DoStepStatus,
                        &mut value,
                    )
                }
            },
            [0, 0, 1, 1, 1, 0],
        ),
        row(
            "fmi2GetBooleanStatus",
            |f, _| f.boolean_status(fmi2StatusKind_fmi2Terminated).0,
            [0, 0, 1, 1, 1, 0],
        ),
        row(
            "fmi2GetStringStatus",
            |f, _| {
                let mut value: fmi2String = std::ptr::null();
                unsafe {
                    (f.api.get_string_status.unwrap())(
                        f.c,
                        fmi2StatusKind_fmi2PendingStatus,
                        &mut value,
                    )
                }
            },
            [0, 0, 1, 1, 1, 0],
        ),
    ]
}

#[test]
fn every_function_follows_the_standards_calling_sequence_table() {
    let fixture = Fixture::new();
    let rows = table();
    assert_eq!(rows.len(), 30, "every function that takes an instance");
    let mut wrong = Vec::new();
    for (column, state) in REACHABLE.into_iter().enumerate() {
        for row in &rows {
            let name = format!("rb_table_{}_{}", state.name(), row.function);
            let fmu = state.enter(&name);
            let mark = fmu.mark();
            let status = (row.call)(&fmu, &fixture);
            let log = fmu.messages_since(mark);
            let illegal = format!("{}: illegal call in state {}", row.function, state.name());
            let refused = log.iter().any(|m| m.contains("illegal call"));
            if row.allowed[column] {
                if refused {
                    wrong.push(format!("{name}: allowed but refused: {log:?}"));
                }
            } else if status != ERROR || !log.iter().any(|m| m == &illegal) {
                wrong.push(format!(
                    "{name}: not allowed, got status {status} and log {log:?}"
                ));
            }
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

#[test]
fn after_an_error_only_the_allowed_calls_work_and_a_saved_state_recovers() {
    let fmu = Instance::new("rb_after_error");
    fmu.initialize();
    assert_eq!(fmu.run(0.0, 1e-3, 100).0, OK);
    let (s, saved) = fmu.get_state();
    assert_eq!(s, OK);
    let before = fmu.outputs();
    fmu.expect(
        ERROR,
        &["expected currentCommunicationPoint = 0.1", "but was 0.5"],
        |f| f.do_step(0.5, 1e-3),
    );
    // The standard's table, column `error`: no stepping, setting or terminating ...
    fmu.expect(ERROR, &["fmi2DoStep: illegal call in state error"], |f| {
        f.do_step(0.1, 1e-3)
    });
    fmu.expect(ERROR, &["fmi2SetReal: illegal call in state error"], |f| {
        f.set_real(vr::A_BASE, 1.0)
    });
    fmu.expect(
        ERROR,
        &["fmi2Terminate: illegal call in state error"],
        |f| f.terminate(),
    );
    // ... but reading (for debugging), FMU states, reset and free remain.
    assert_eq!(bits(&fmu.outputs()), bits(&before));
    let (s, mut other) = fmu.get_state();
    assert_eq!(s, OK);
    assert_eq!(fmu.free_state(&mut other), OK);
    // Restoring the state saved before the error continues the simulation.
    assert_eq!(fmu.set_state(&saved), OK);
    assert_eq!(fmu.do_step(0.1, 1e-3), OK);
    let mut saved = saved;
    assert_eq!(fmu.free_state(&mut saved), OK);
}

/// Parameters, input, time and tolerance changed from their start values, then a run.
fn run_modified(fmu: &Instance) {
    assert_eq!(fmu.set_reals(&[vr::M, vr::B0], &[200.0, 1000.0]), OK);
    assert_eq!(fmu.set_integer(vr::FRICTION_MODEL, 1), OK);
    assert_eq!(fmu.setup(Some(1e-5), 0.5, Some(3.0)), OK);
    assert_eq!(fmu.enter_init(), OK);
    assert_eq!(fmu.exit_init(), OK);
    assert_eq!(fmu.set_real(vr::A_BASE, -20.0), OK);
    assert_eq!(fmu.run(0.5, 0.01, 50).0, OK);
}

/// The default experiment's first second, from initialization mode on; returns the
/// outputs every 0.1 s.
fn run_default_from_initialization_mode(fmu: &Instance) -> Vec<Vec<u64>> {
    assert_eq!(fmu.exit_init(), OK);
    let mut seen = Vec::new();
    for i in 0..10 {
        assert_eq!(fmu.run(f64::from(i) * 0.1, 1e-3, 100).0, OK);
        seen.push(bits(&fmu.outputs()));
    }
    seen
}

#[test]
fn reset_restores_every_start_value_time_and_extreme() {
    let fresh = Instance::new("rb_reset_fresh");
    assert_eq!(fresh.enter_init(), OK);
    let fresh_params = fresh.get_reals(&vr::REAL_PARAMETERS);
    let fresh_outputs = bits(&fresh.outputs());
    let expected = run_default_from_initialization_mode(&fresh);

    let fmu = Instance::new("rb_reset");
    run_modified(&fmu);
    assert!(fmu.real(vr::E_DISSIPATED) > 0.0);
    assert_eq!(fmu.reset(), OK);
    // Back in `instantiated`: stepping and reading are illegal again.
    fmu.expect(
        ERROR,
        &["fmi2DoStep: illegal call in state instantiated"],
        |f| f.do_step(1.0, 0.01),
    );
    assert_eq!(fmu.reset(), OK);
    // Without fmi2SetupExperiment: the default start time 0 and tolerance apply.
    assert_eq!(fmu.enter_init(), OK);
    assert_eq!(fmu.get_reals(&vr::REAL_PARAMETERS), fresh_params);
    assert_eq!(fmu.get_integer(vr::FRICTION_MODEL), (OK, 2));
    assert_eq!(fmu.real(vr::A_BASE), 0.0);
    let x_start = fmu.real(vr::X_START);
    assert_eq!(fmu.real(vr::X_MAX), x_start);
    assert_eq!(fmu.real(vr::X_MIN), x_start);
    assert_eq!(fmu.real(vr::E_DISSIPATED), 0.0);
    assert_eq!(bits(&fmu.outputs()), fresh_outputs);
    assert_eq!(run_default_from_initialization_mode(&fmu), expected);
    // The FMU's own time: 1000 steps of 1 ms, added up in floating point as the fresh
    // instance added them (1.0000000000000007).
    assert_eq!(fmu.last_successful_time(), fresh.last_successful_time());
    assert!((fmu.last_successful_time().1 - 1.0).abs() < 1e-14);
}

// ---------------------------------------------------------------------------------
// 2. Instantiation
// ---------------------------------------------------------------------------------

fn guid_c() -> CString {
    CString::new(common::guid()).unwrap()
}

#[test]
fn instantiate_refuses_a_null_or_empty_instance_name_and_says_why() {
    let callbacks = callbacks();
    let guid = guid_c();
    for name in [None, Some(c"")] {
        let c = InstantiateArgs {
            name,
            ..InstantiateArgs::valid(c"unused", &callbacks, &guid)
        }
        .call();
        assert!(c.is_null());
    }
    // Without a name the FMU logs under "?".
    let log = messages_of("?");
    let refusals = log
        .iter()
        .filter(|l| {
            l.message
                .contains("fmi2Instantiate: instanceName is NULL or empty")
        })
        .count();
    assert!(refusals >= 2, "{log:?}");
}

#[test]
fn instantiate_refuses_null_callbacks_or_logger() {
    let guid = guid_c();
    let no_logger = fmi2CallbackFunctions {
        logger: None,
        ..callbacks()
    };
    for callbacks in [None, Some(&no_logger)] {
        let c = InstantiateArgs {
            callbacks,
            ..InstantiateArgs::valid(c"rb_no_logger", &no_logger, &guid)
        }
        .call();
        assert!(
            c.is_null(),
            "there is no logger to report through: NULL only"
        );
    }
    assert!(messages_of("rb_no_logger").is_empty());
}

#[test]
fn instantiate_refuses_a_wrong_null_or_empty_guid_and_names_it() {
    let callbacks = callbacks();
    let right = guid_c();
    let cases: [(&CStr, Option<&CStr>, &str); 3] = [
        (
            c"rb_guid_wrong",
            Some(c"{00000000-0000-0000-0000-000000000000}"),
            "wrong GUID \"{00000000-0000-0000-0000-000000000000}\"",
        ),
        (c"rb_guid_empty", Some(c""), "fmuGUID is empty"),
        (c"rb_guid_null", None, "fmuGUID is NULL"),
    ];
    for (name, guid, expected) in cases {
        let c = InstantiateArgs {
            guid,
            ..InstantiateArgs::valid(name, &callbacks, &right)
        }
        .call();
        assert!(c.is_null());
        let log = messages_of(name.to_str().unwrap());
        assert!(
            log.iter()
                .any(|l| l.message.contains(expected) && l.message.contains(common::guid())),
            "{log:?}"
        );
    }
}

#[test]
fn instantiate_refuses_an_unknown_interface_type_and_says_why() {
    let callbacks = callbacks();
    let guid = guid_c();
    let c = InstantiateArgs {
        fmu_type: 7,
        ..InstantiateArgs::valid(c"rb_fmu_type", &callbacks, &guid)
    }
    .call();
    assert!(c.is_null());
    let log = messages_of("rb_fmu_type");
    assert!(
        log.iter().any(|l| l
            .message
            .contains("fmuType = 7 is not an interface of this FMU")),
        "{log:?}"
    );
}

#[test]
fn instantiate_accepts_null_and_every_form_of_file_uri_as_resource_location() {
    let callbacks = callbacks();
    let guid = guid_c();
    let cases: [(&CStr, Option<&CStr>, Option<&str>); 5] = [
        (c"rb_resources_null", None, None),
        (
            c"rb_resources_triple",
            Some(c"file:///tmp/qzs/resources"),
            Some("/tmp/qzs/resources"),
        ),
        (
            c"rb_resources_single",
            Some(c"file:/tmp/qzs/resources"),
            Some("/tmp/qzs/resources"),
        ),
        (
            c"rb_resources_localhost",
            Some(c"file://localhost/tmp/qzs/resources"),
            Some("/tmp/qzs/resources"),
        ),
        (
            c"rb_resources_percent",
            Some(c"file:///tmp/my%20FMUs/Qzs%C3%A9/resources"),
            Some("/tmp/my FMUs/Qzs\u{e9}/resources"),
        ),
    ];
    for (name, location, path) in cases {
        let c = InstantiateArgs {
            resource_location: location,
            ..InstantiateArgs::valid(name, &callbacks, &guid)
        }
        .call();
        // SAFETY: NULL or a new instance, owned (and freed) by `fmu` only.
        let fmu = unsafe { Instance::adopt(c, name.to_str().unwrap()) }.unwrap_or_else(|| {
            panic!(
                "{name:?} refused: {:?}",
                messages_of(name.to_str().unwrap())
            )
        });
        let log = fmu.messages();
        assert!(
            !log.iter().any(|m| m.contains("fmuResourceLocation")),
            "{name:?}: {log:?}"
        );
        if let Some(path) = path {
            let expected = format!("fmi2Instantiate: resources at {path}");
            assert!(log.contains(&expected), "{name:?}: {log:?}");
        }
        fmu.initialize();
        assert_eq!(fmu.do_step(0.0, 1e-3), OK);
    }
}

// ---------------------------------------------------------------------------------
// 3. Values
// ---------------------------------------------------------------------------------

/// A new instance in initialization mode.
fn in_initialization_mode(name: &str) -> Instance {
    let fmu = Instance::new(name);
    assert_eq!(fmu.setup(Some(1e-8), 0.0, None), OK);
    assert_eq!(fmu.enter_init(), OK);
    fmu
}

/// Back to initialization mode after an error.
fn recover(fmu: &Instance) {
    assert_eq!(fmu.reset(), OK);
    assert_eq!(fmu.enter_init(), OK);
}

#[test]
fn unknown_value_references_are_errors_naming_them() {
    let fmu = in_initialization_mode("rb_unknown_vr");
    let calls: [(&str, FmuCall); 6] = [
        ("fmi2GetReal", |f| f.get_real(12345).0),
        ("fmi2SetReal", |f| f.set_real(12345, 1.0)),
        ("fmi2GetInteger", |f| f.get_integer(12345).0),
        ("fmi2SetInteger", |f| f.set_integer(12345, 1)),
        ("fmi2GetBoolean", |f| f.get_boolean(12345).0),
        ("fmi2SetBoolean", |f| f.set_boolean(12345, true)),
    ];
    for (function, call) in &calls {
        fmu.expect(ERROR, &[function, "unknown value reference 12345"], *call);
        recover(&fmu);
    }
    // A known value reference among unknown ones is not enough.
    fmu.expect(ERROR, &["unknown value reference 999"], |f| {
        f.get_reals(&[vr::X, 999]).0
    });
}

#[test]
fn wrong_type_is_an_error_naming_the_variable() {
    let fmu = in_initialization_mode("rb_wrong_type");
    let cases: [(&[&str], FmuCall); 6] = [
        (
            &[
                "fmi2SetInteger",
                "variable m (value reference 0) is not of type Integer",
            ],
            |f| f.set_integer(vr::M, 1),
        ),
        (
            &["fmi2GetInteger", "variable x (value reference 300)"],
            |f| f.get_integer(vr::X).0,
        ),
        (
            &["fmi2SetReal", "variable spring_model", "not of type Real"],
            |f| f.set_real(vr::SPRING_MODEL, 2.0),
        ),
        (
            &["fmi2GetReal", "variable stuck", "not of type Real"],
            |f| f.get_real(vr::STUCK).0,
        ),
        (
            &["fmi2GetBoolean", "variable x", "not of type Boolean"],
            |f| f.get_boolean(vr::X).0,
        ),
        (
            &["fmi2SetBoolean", "variable c_v", "not of type Boolean"],
            |f| f.set_boolean(vr::C_V, true),
        ),
    ];
    for (words, call) in &cases {
        fmu.expect(ERROR, words, call);
        recover(&fmu);
    }
    // There are no String variables at all.
    let x = [vr::X];
    let value = [c"text".as_ptr()];
    // SAFETY: one value reference and one string.
    fmu.expect(
        ERROR,
        &["fmi2SetString", "no String variables", "x"],
        |f| unsafe { (f.api.set_string.unwrap())(f.c, x.as_ptr(), 1, value.as_ptr()) },
    );
}

#[test]
fn null_arrays_with_values_are_errors() {
    let fmu = in_initialization_mode("rb_null_arrays");
    let vrs = [vr::X, vr::V];
    let mut values = [0.0; 2];
    // SAFETY (all calls): NULL arrays are what is tested; the FMU must not read them.
    unsafe {
        fmu.expect(ERROR, &["fmi2GetReal", "vr[] is NULL but n = 2"], |f| {
            (f.api.get_real.unwrap())(f.c, std::ptr::null(), 2, values.as_mut_ptr())
        });
        recover(&fmu);
        fmu.expect(ERROR, &["fmi2GetReal", "value[] is NULL but n = 2"], |f| {
            (f.api.get_real.unwrap())(f.c, vrs.as_ptr(), 2, std::ptr::null_mut())
        });
        recover(&fmu);
        fmu.expect(ERROR, &["fmi2SetReal", "value[] is NULL but n = 1"], |f| {
            (f.api.set_real.unwrap())(f.c, &vr::A_BASE, 1, std::ptr::null())
        });
        recover(&fmu);
        fmu.expect(ERROR, &["fmi2SetInteger", "vr[] is NULL but n = 1"], |f| {
            (f.api.set_integer.unwrap())(f.c, std::ptr::null(), 1, &1)
        });
        recover(&fmu);
        fmu.expect(
            ERROR,
            &["fmi2GetBoolean", "value[] is NULL but n = 1"],
            |f| (f.api.get_boolean.unwrap())(f.c, &vr::STUCK, 1, std::ptr::null_mut()),
        );
        recover(&fmu);
        fmu.expect(
            ERROR,
            &["fmi2SetString", "value[] is NULL but n = 1"],
            |f| (f.api.set_string.unwrap())(f.c, &vr::X, 1, std::ptr::null()),
        );
    }
}

#[test]
fn empty_value_arrays_are_fine_with_any_pointer() {
    let fmu = Instance::quiet("rb_nvr_zero");
    assert_eq!(fmu.setup(Some(1e-8), 0.0, None), OK);
    assert_eq!(fmu.enter_init(), OK);
    // Parameters that cannot initialize: reading nothing must still succeed.
    assert_eq!(fmu.set_real(vr::M, -1.0), OK);
    let mark = fmu.mark();
    // SAFETY: n = 0, the FMU must not touch the arrays (NULL or dangling).
    unsafe {
        let dangling = std::ptr::NonNull::<f64>::dangling().as_ptr();
        let dangling_vr = std::ptr::NonNull::<u32>::dangling().as_ptr();
        let api = fmu.api;
        assert_eq!(
            (api.get_real.unwrap())(fmu.c, std::ptr::null(), 0, std::ptr::null_mut()),
            OK
        );
        assert_eq!((api.get_real.unwrap())(fmu.c, dangling_vr, 0, dangling), OK);
        assert_eq!(
            (api.set_real.unwrap())(fmu.c, std::ptr::null(), 0, std::ptr::null()),
            OK
        );
        assert_eq!(
            (api.get_integer.unwrap())(fmu.c, std::ptr::null(), 0, std::ptr::null_mut()),
            OK
        );
        assert_eq!(
            (api.set_integer.unwrap())(fmu.c, std::ptr::null(), 0, std::ptr::null()),
            OK
        );
        assert_eq!(
            (api.get_boolean.unwrap())(fmu.c, std::ptr::null(), 0, std::ptr::null_mut()),
            OK
        );
        assert_eq!(
            (api.set_boolean.unwrap())(fmu.c, std::ptr::null(), 0, std::ptr::null()),
            OK
        );
        assert_eq!(
            (api.get_string.unwrap())(fmu.c, std::ptr::null(), 0, std::ptr::null_mut()),
            OK
        );
        assert_eq!(
            (api.set_string.unwrap())(fmu.c, std::ptr::null(), 0, std::ptr::null()),
            OK
        );
    }
    assert!(fmu.messages_since(mark).is_empty(), "{:?}", fmu.messages());
    // The parameter is still refused where it is validated.
    fmu.expect(ERROR, &["parameter m = -1"], |f| f.exit_init());
}

#[test]
fn setting_an_output_is_an_error_naming_it() {
    let fmu = in_initialization_mode("rb_set_output");
    fmu.expect(ERROR, &["fmi2SetReal", "variable x is an output"], |f| {
        f.set_real(vr::X, 0.1)
    });
    recover(&fmu);
    fmu.expect(
        ERROR,
        &["fmi2SetReal", "variable E_dissipated is an output"],
        |f| f.set_reals(&[vr::A_BASE, vr::E_DISSIPATED], &[1.0, 0.0]),
    );
    // Nothing of a refused call is applied.
    recover(&fmu);
    assert_eq!(fmu.real(vr::A_BASE), 0.0);
    fmu.expect(
        ERROR,
        &["fmi2SetBoolean", "variable stuck is an output"],
        |f| f.set_boolean(vr::STUCK, true),
    );
}

#[test]
fn fixed_parameters_cannot_be_set_after_initialization() {
    let fmu = Instance::new("rb_fixed_parameter");
    fmu.initialize();
    assert_eq!(fmu.do_step(0.0, 1e-3), OK);
    fmu.expect(
        ERROR,
        &[
            "fmi2SetReal",
            "variable m is a fixed parameter",
            "after initialization",
        ],
        |f| f.set_real(vr::M, 100.0),
    );
    assert_eq!(fmu.real(vr::M), 142.85);
    let fmu = Instance::new("rb_fixed_enumeration");
    fmu.initialize();
    fmu.expect(
        ERROR,
        &[
            "fmi2SetInteger",
            "variable friction_model is a fixed parameter",
        ],
        |f| f.set_integer(vr::FRICTION_MODEL, 0),
    );
    // The input stays settable.
    let fmu = Instance::new("rb_input_settable");
    fmu.initialize();
    assert_eq!(fmu.set_real(vr::A_BASE, 1.0), OK);
}

#[test]
fn enumeration_values_out_of_range_are_errors_naming_the_allowed_ones() {
    let fmu = in_initialization_mode("rb_enumeration_range");
    for (r, value, words) in [
        (
            vr::SPRING_MODEL,
            0,
            [
                "spring_model = 0 is out of range",
                "1 (tanh), 2 (geometric) or 3 (linear)",
            ],
        ),
        (
            vr::SPRING_MODEL,
            4,
            ["spring_model = 4 is out of range", "1 (tanh)"],
        ),
        (
            vr::FRICTION_MODEL,
            -1,
            [
                "friction_model = -1 is out of range",
                "0 (none), 1 (constant) or 2 (variable)",
            ],
        ),
        (
            vr::FRICTION_MODEL,
            i32::MAX,
            [
                "friction_model = 2147483647 is out of range",
                "2 (variable)",
            ],
        ),
    ] {
        fmu.expect(ERROR, &words, |f| f.set_integer(r, value));
        recover(&fmu);
    }
    assert_eq!(fmu.get_integer(vr::SPRING_MODEL), (OK, 1));
    assert_eq!(fmu.get_integer(vr::FRICTION_MODEL), (OK, 2));
}

#[test]
fn parameters_are_validated_at_exit_initialization_with_name_and_range() {
    use std::f64::consts::PI;
    let cases: [(u32, f64, &str, &str); 17] = [
        (vr::M, 0.0, "m", "m > 0"),
        (vr::M, -142.85, "m", "m > 0"),
        (vr::K, 0.0, "k", "k > 0"),
        (vr::B0, -1.0, "b0", "b0 >= 0"),
        (vr::X_STAR, 0.0, "x_star", "x_star > 0"),
        (vr::L1, 0.0, "l1", "l1 > 0"),
        (vr::L2, -0.5, "l2", "l2 > 0"),
        (vr::C1, -1.0, "c1", "c1 >= 0"),
        (vr::C2, -1e-9, "c2", "c2 >= 0"),
        (vr::ALPHA1, 0.0, "alpha1", "0 < alpha1 < pi"),
        (vr::ALPHA1, PI, "alpha1", "0 < alpha1 < pi"),
        (vr::ALPHA2, -0.1, "alpha2", "0 < alpha2 < pi"),
        (vr::ALPHA2, 4.0, "alpha2", "0 < alpha2 < pi"),
        (vr::C_LIN, 0.0, "c_lin", "c_lin > 0"),
        (vr::C_LIN, -31173.0, "c_lin", "c_lin > 0"),
        (vr::C_V, -0.5, "c_v", "c_v >= 0"),
        (vr::C_V, -f64::MIN_POSITIVE, "c_v", "c_v >= 0"),
    ];
    let fmu = Instance::new("rb_parameter_ranges");
    for (r, value, name, range) in cases {
        // Accepted when set: the check is at the end of initialization, when all
        // parameters are known (whatever the spring and friction models).
        assert_eq!(fmu.set_real(r, value), OK);
        assert_eq!(fmu.setup(Some(1e-8), 0.0, None), OK);
        assert_eq!(fmu.enter_init(), OK);
        let text = format!("parameter {name} = {value}");
        fmu.expect(
            ERROR,
            &["fmi2ExitInitializationMode", &text, range, "is required"],
            |f| f.exit_init(),
        );
        assert_eq!(fmu.reset(), OK);
    }
    // Non-finite values (g, the start values, any Real) are refused when set, with
    // the variable's name.
    for (r, value, name) in [
        (vr::G, f64::NAN, "g"),
        (vr::X_START, f64::INFINITY, "x_start"),
        (vr::V_START, f64::NEG_INFINITY, "v_start"),
        (vr::M, f64::NAN, "m"),
    ] {
        let text = format!("{name} = {value} is refused");
        fmu.expect(ERROR, &["fmi2SetReal", &text, "finite"], |f| {
            f.set_real(r, value)
        });
        assert_eq!(fmu.reset(), OK);
    }
    // and valid values pass.
    assert_eq!(
        fmu.set_reals(&[vr::C_V, vr::B0, vr::C1], &[0.0, 0.0, 0.0]),
        OK
    );
    fmu.initialize();
}

// ---------------------------------------------------------------------------------
// 4. Non-finite and extreme input
// ---------------------------------------------------------------------------------

#[test]
fn non_finite_base_acceleration_is_refused_and_the_state_kept() {
    let fmu = Instance::new("rb_nan_input");
    fmu.initialize();
    assert_eq!(fmu.run(0.0, 1e-3, 50).0, OK);
    let (s, mut saved) = fmu.get_state();
    assert_eq!(s, OK);
    let before = bits(&fmu.outputs());
    for value in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let text = format!("a_base = {value} is refused");
        fmu.expect(ERROR, &["fmi2SetReal", &text, "finite"], |f| {
            f.set_real(vr::A_BASE, value)
        });
        assert_eq!(bits(&fmu.outputs()), before, "x, v and the rest are kept");
        assert_eq!(fmu.real(vr::A_BASE), 0.0);
        assert_eq!(fmu.set_state(&saved), OK);
    }
    // The simulation goes on exactly as if nothing had happened.
    let twin = Instance::new("rb_nan_input_twin");
    twin.initialize();
    assert_eq!(twin.run(0.0, 1e-3, 100).0, OK);
    assert_eq!(fmu.run(0.05, 1e-3, 50).0, OK);
    assert_eq!(bits(&fmu.outputs()), bits(&twin.outputs()));
    assert_eq!(fmu.free_state(&mut saved), OK);
}

/// Whether `status` is fine for absurd input: OK with finite outputs, or a refusal
/// (Discard or Error) with a message saying why.
fn absurd_but_handled(fmu: &Instance, mark: usize, status: fmi2Status, what: &str) -> bool {
    match status {
        OK => {
            let out = fmu.outputs();
            assert!(out.iter().all(|v| v.is_finite()), "{what}: {out:?}");
            true
        }
        DISCARD | ERROR => {
            let log = fmu.messages_since(mark);
            assert!(
                log.iter().any(|m| m.starts_with("fmi2DoStep: ")),
                "{what}: status {status} without a message: {log:?}"
            );
            let out = fmu.outputs();
            assert!(out.iter().all(|v| v.is_finite()), "{what}: {out:?}");
            false
        }
        other => panic!("{what}: status {other}: {:?}", fmu.messages()),
    }
}

#[test]
fn absurd_but_finite_input_does_not_hang_or_give_nan() {
    let g = 9.82;
    for spring_model in [1, 2, 3] {
        for a_base in [1e6 * g, -1e6 * g, 1e12, 1e300, -f64::MAX] {
            let what = format!("spring_model {spring_model}, a_base = {a_base:e}");
            let fmu = Instance::quiet(&format!("rb_absurd_{spring_model}_{a_base:e}"));
            assert_eq!(fmu.set_integer(vr::SPRING_MODEL, spring_model), OK);
            fmu.initialize();
            let mark = fmu.mark();
            let status = fmu.set_real(vr::A_BASE, a_base);
            if status != OK {
                // Refused at once (the forces overflow): an error with a message.
                assert_eq!(status, ERROR, "{what}");
                assert!(fmu.logged_since(mark, &["fmi2SetReal", "a_base"]), "{what}");
                continue;
            }
            for i in 0..100 {
                let t = f64::from(i) * 1e-3;
                let mark = fmu.mark();
                let status = within(HANG_LIMIT, &what, || fmu.do_step(t, 1e-3));
                if !absurd_but_handled(&fmu, mark, status, &what) {
                    break;
                }
            }
        }
    }
}

#[test]
fn stiff_model_exhausts_the_step_budget_with_discard_not_a_hang() {
    let fmu = Instance::new("rb_stiff_budget");
    stiff(&fmu);
    fmu.initialize();
    let mark = fmu.mark();
    let status = within(HANG_LIMIT, "one 1 s step of a stiff model", || {
        fmu.do_step(0.0, 1.0)
    });
    assert_eq!(status, DISCARD, "{:?}", fmu.messages_since(mark));
    assert!(
        fmu.logged_since(
            mark,
            &["fmi2DoStep: ", "internal steps", "ended early at t ="]
        ),
        "{:?}",
        fmu.messages_since(mark)
    );
    let (s, t) = fmu.last_successful_time();
    assert_eq!(s, OK);
    assert!((0.0..1.0).contains(&t), "{t}");
    assert!(fmu.outputs().iter().all(|v| v.is_finite()));
    // A shorter communication step gets past (the budget is per call), so the slave
    // does not ask to terminate.
    assert_eq!(
        fmu.boolean_status(fmi2StatusKind_fmi2Terminated),
        (OK, Some(false))
    );
}

#[test]
fn geometric_model_stays_finite_at_large_displacements_and_refuses_absurd_ones() {
    for (x_start, v_start) in [(-10.0, 0.0), (10.0, -50.0), (1e3, 0.0), (-1e6, 1e3)] {
        let name = format!("rb_geometric_{x_start:e}");
        let fmu = Instance::quiet(&name);
        assert_eq!(fmu.set_integer(vr::SPRING_MODEL, 2), OK);
        assert_eq!(
            fmu.set_reals(&[vr::X_START, vr::V_START], &[x_start, v_start]),
            OK
        );
        fmu.initialize();
        for i in 0..100 {
            let mark = fmu.mark();
            let status = within(HANG_LIMIT, &name, || fmu.do_step(f64::from(i) * 0.01, 0.01));
            if !absurd_but_handled(&fmu, mark, status, &name) {
                break;
            }
        }
        let out = fmu.outputs();
        assert!(out.iter().all(|v| v.is_finite()), "{name}: {out:?}");
    }
    // Where the springs' forces overflow, the model is undefined: an error, not NaN.
    let fmu = Instance::new("rb_geometric_absurd");
    assert_eq!(fmu.set_integer(vr::SPRING_MODEL, 2), OK);
    assert_eq!(fmu.set_real(vr::X_START, 1e200), OK);
    assert_eq!(fmu.setup(Some(1e-8), 0.0, None), OK);
    assert_eq!(fmu.enter_init(), OK);
    fmu.expect(
        ERROR,
        &["fmi2ExitInitializationMode", "x = 1e200", "not defined"],
        |f| f.exit_init(),
    );
}

// ---------------------------------------------------------------------------------
// 5. Stepping
// ---------------------------------------------------------------------------------

#[test]
fn zero_negative_or_non_finite_step_sizes_are_errors() {
    for (i, h) in [0.0, -1e-3, -0.0, f64::NAN, f64::INFINITY]
        .into_iter()
        .enumerate()
    {
        let fmu = Instance::new(&format!("rb_step_size_{i}"));
        fmu.initialize();
        let text = format!("communicationStepSize = {h} must be positive");
        fmu.expect(ERROR, &["fmi2DoStep", &text], |f| f.do_step(0.0, h));
        // Nothing moved: the state is the initial one.
        assert_eq!(fmu.real(vr::X), 0.0);
    }
}

#[test]
fn communication_point_must_match_the_fmus_time_within_relative_1e_9() {
    let fmu = Instance::new("rb_time_match");
    fmu.initialize();
    assert_eq!(fmu.run(0.0, 1e-3, 10).0, OK);
    // 0.01 + 5e-12: within the tolerance (1e-9 relative, and absolute below 1 s).
    assert_eq!(fmu.do_step(0.01 + 5e-12, 1e-3), OK);
    fmu.expect(
        ERROR,
        &[
            "fmi2DoStep: expected currentCommunicationPoint = 0.011",
            "but was 0.0111",
        ],
        |f| f.do_step(0.0111, 1e-3),
    );
    // At t = 1000 s the tolerance is relative.
    let fmu = Instance::new("rb_time_match_late");
    assert_eq!(fmu.setup(Some(1e-8), 1000.0, None), OK);
    assert_eq!(fmu.enter_init(), OK);
    assert_eq!(fmu.exit_init(), OK);
    assert_eq!(fmu.do_step(1000.0 * (1.0 + 5e-10), 1e-3), OK);
    fmu.expect(
        ERROR,
        &["expected currentCommunicationPoint = 1000.001"],
        |f| f.do_step(1000.001 * (1.0 + 3e-9), 1e-3),
    );
    // NaN is no time at all.
    let fmu = Instance::new("rb_time_match_nan");
    fmu.initialize();
    fmu.expect(ERROR, &["currentCommunicationPoint = 0 but was NaN"], |f| {
        f.do_step(f64::NAN, 1e-3)
    });
}

#[test]
fn a_step_from_within_the_slack_runs_from_the_fmus_own_time() {
    // Regression: the target used to be the master's currentCommunicationPoint + h.
    // After reaching t = 1, doStep(1 - 5e-10, 1e-10) is accepted (within the 1e-9
    // slack) and aimed at 1 - 4e-10, behind the FMU: "cannot go back in time", and the
    // instance was lost. Now it runs from the FMU's own time to 1 + 1e-10, exactly as
    // doStep(1, 1e-10) does on a twin.
    let fmu = Instance::new("rb_slack");
    let twin = Instance::new("rb_slack_twin");
    for f in [&fmu, &twin] {
        f.initialize();
        assert_eq!(f.run(0.0, 0.5, 2).0, OK);
        assert_eq!(f.last_successful_time(), (OK, 1.0));
    }
    assert_eq!(fmu.do_step(1.0 - 5e-10, 1e-10), OK, "{:?}", fmu.messages());
    assert_eq!(twin.do_step(1.0, 1e-10), OK);
    assert_eq!(fmu.last_successful_time(), (OK, 1.0 + 1e-10));
    for v in [vr::X, vr::V, vr::E_DISSIPATED, vr::X_MAX] {
        assert_eq!(fmu.real(v).to_bits(), twin.real(v).to_bits());
    }
    // And the next step from the master's slightly-off clock continues seamlessly.
    assert_eq!(fmu.do_step(1.0 + 1e-10 + 5e-10, 1e-3), OK);
    assert_eq!(fmu.last_successful_time(), (OK, 1.0 + 1e-10 + 1e-3));
}

#[test]
fn a_step_past_the_stop_time_is_an_error() {
    let fmu = Instance::new("rb_stop_time");
    assert_eq!(fmu.setup(Some(1e-8), 0.0, Some(0.01)), OK);
    assert_eq!(fmu.enter_init(), OK);
    assert_eq!(fmu.exit_init(), OK);
    assert_eq!(fmu.run(0.0, 1e-3, 10).0, OK);
    fmu.expect(
        ERROR,
        // The target is the FMU's own time plus the step: 10 steps of 1 ms add up to
        // 0.010000000000000002 in floating point.
        &["fmi2DoStep: a step to t = 0.011000000000000003 s goes past the stop time 0.01 s"],
        |f| f.do_step(0.01, 1e-3),
    );
    // A stop time before the start time is refused when it is set.
    let fmu = Instance::new("rb_stop_before_start");
    fmu.expect(
        ERROR,
        &[
            "fmi2SetupExperiment",
            "stopTime = 1",
            "not before startTime = 2",
        ],
        |f| f.setup(Some(1e-8), 2.0, Some(1.0)),
    );
}

#[test]
fn last_successful_time_is_the_end_of_the_last_completed_step() {
    let fmu = Instance::new("rb_last_successful_time");
    assert_eq!(fmu.setup(Some(1e-8), 0.25, None), OK);
    assert_eq!(fmu.enter_init(), OK);
    assert_eq!(fmu.exit_init(), OK);
    assert_eq!(fmu.last_successful_time(), (OK, 0.25));
    assert_eq!(fmu.run(0.25, 0.125, 4).0, OK);
    assert_eq!(fmu.last_successful_time(), (OK, 0.75));
    // After fmi2Discard: the time the step got to, before the step's end.
    let failed = step_failed("rb_last_successful_time_failed");
    assert_eq!(failed.last_successful_time(), (OK, FAILING_START));
    // The integrator cannot get past this point with any step: the slave asks to end.
    assert_eq!(
        failed.boolean_status(fmi2StatusKind_fmi2Terminated),
        (OK, Some(true))
    );
    assert_eq!(failed.terminate(), OK);
    assert_eq!(failed.last_successful_time(), (OK, FAILING_START));
}

#[test]
fn get_status_discards_what_a_synchronous_slave_cannot_tell() {
    let fmu = Instance::new("rb_get_status");
    fmu.initialize();
    assert_eq!(fmu.do_step(0.0, 1e-3), OK);
    // fmi2DoStep never returns fmi2Pending: there is no asynchronous step to report
    // on. The standard: a status the slave cannot retrieve gives fmi2Discard.
    fmu.expect(DISCARD, &["fmi2GetStatus", "not available"], |f| {
        f.status(fmi2StatusKind_fmi2DoStepStatus).0
    });
    fmu.expect(DISCARD, &["fmi2GetStringStatus", "not available"], |f| {
        let mut value: fmi2String = std::ptr::null();
        // SAFETY: live instance, room for one value.
        unsafe {
            (f.api.get_string_status.unwrap())(f.c, fmi2StatusKind_fmi2PendingStatus, &mut value)
        }
    });
    fmu.expect(DISCARD, &["fmi2GetIntegerStatus", "not available"], |f| {
        let mut value = 0;
        // SAFETY: live instance, room for one value.
        unsafe {
            (f.api.get_integer_status.unwrap())(f.c, fmi2StatusKind_fmi2DoStepStatus, &mut value)
        }
    });
    fmu.expect(DISCARD, &["fmi2GetRealStatus", "not available"], |f| {
        let mut value = 0.0;
        // SAFETY: live instance, room for one value.
        unsafe {
            (f.api.get_real_status.unwrap())(f.c, fmi2StatusKind_fmi2DoStepStatus, &mut value)
        }
    });
    // fmi2Discard does not end the instance: it steps on.
    assert_eq!(
        fmu.boolean_status(fmi2StatusKind_fmi2Terminated),
        (OK, Some(false))
    );
    assert_eq!(fmu.do_step(1e-3, 1e-3), OK);
    // A kind that does not exist, and a NULL value pointer.
    fmu.expect(DISCARD, &["fmi2GetBooleanStatus", "status kind 99"], |f| {
        f.boolean_status(99).0
    });
    // SAFETY: NULL is what is tested.
    fmu.expect(ERROR, &["fmi2GetRealStatus: value is NULL"], |f| unsafe {
        (f.api.get_real_status.unwrap())(
            f.c,
            fmi2StatusKind_fmi2LastSuccessfulTime,
            std::ptr::null_mut(),
        )
    });
}

#[test]
fn cancel_step_is_illegal_without_a_pending_step() {
    let fmu = Instance::new("rb_cancel_step");
    fmu.initialize();
    assert_eq!(fmu.do_step(0.0, 1e-3), OK);
    fmu.expect(
        ERROR,
        &["fmi2CancelStep: illegal call in state stepComplete"],
        |f| f.cancel_step(),
    );
}

// ---------------------------------------------------------------------------------
// 6. FMU state
// ---------------------------------------------------------------------------------

/// `n` steps of 1 ms from `t0`, then every output, bit for bit.
fn continue_and_read(fmu: &Instance, t0: f64, n: usize) -> Vec<u64> {
    assert_eq!(fmu.run(t0, 1e-3, n).0, OK, "{:?}", fmu.messages());
    bits(&fmu.outputs())
}

#[test]
fn get_set_and_serialized_states_continue_bit_identically() {
    let fmu = Instance::new("rb_state_round_trip");
    assert_eq!(fmu.set_integer(vr::FRICTION_MODEL, 1), OK);
    fmu.initialize();
    assert_eq!(fmu.set_real(vr::A_BASE, -3.0), OK);
    assert_eq!(fmu.run(0.0, 1e-3, 300).0, OK);
    let (s, mut state) = fmu.get_state();
    assert_eq!(s, OK);
    let reference = continue_and_read(&fmu, 0.3, 400);

    // get / set
    assert_eq!(fmu.set_state(&state), OK);
    assert_eq!(continue_and_read(&fmu, 0.3, 400), reference);

    // serialize / deserialize / set
    let (s, bytes) = fmu.serialize(&state);
    assert_eq!(s, OK);
    let (s, mut copy) = fmu.deserialize(&bytes);
    assert_eq!(s, OK);
    assert_eq!(
        fmu.serialize(&copy).1,
        bytes,
        "the copy serializes to the same bytes"
    );
    assert_eq!(fmu.set_state(&copy), OK);
    assert_eq!(continue_and_read(&fmu, 0.3, 400), reference);

    // fmi2GetFMUstate into an existing state overwrites it.
    assert_eq!(fmu.get_state_into(&mut copy), OK);
    assert_ne!(fmu.serialize(&copy).1, bytes);
    assert_eq!(fmu.free_state(&mut copy), OK);
    assert!(copy.0.is_null());
    assert_eq!(fmu.free_state(&mut state), OK);
}

#[test]
fn a_state_from_one_instance_continues_in_another() {
    let a = Instance::new("rb_state_a");
    a.initialize();
    assert_eq!(a.run(0.0, 1e-3, 250).0, OK);
    let (s, mut state) = a.get_state();
    assert_eq!(s, OK);
    let (s, bytes) = a.serialize(&state);
    assert_eq!(s, OK);
    let reference = continue_and_read(&a, 0.25, 500);

    // Into a new instance that was never initialized: it takes over the whole state.
    let b = Instance::new("rb_state_b");
    assert_eq!(b.set_state(&state), OK);
    assert_eq!(continue_and_read(&b, 0.25, 500), reference);

    // Serialized bytes into an instance that had run with other parameters.
    let c = Instance::new("rb_state_c");
    assert_eq!(c.set_real(vr::M, 50.0), OK);
    c.initialize();
    assert_eq!(c.run(0.0, 1e-3, 10).0, OK);
    let (s, mut copy) = c.deserialize(&bytes);
    assert_eq!(s, OK);
    assert_eq!(c.set_state(&copy), OK);
    assert_eq!(c.real(vr::M), 142.85);
    assert_eq!(continue_and_read(&c, 0.25, 500), reference);
    // States belong to the FMU, not to an instance: any instance may free them.
    assert_eq!(b.free_state(&mut copy), OK);
    assert_eq!(c.free_state(&mut state), OK);
}

/// FNV-1a, 64 bit: the checksum of the serialized format (src/fmi/fmu_state.rs).
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

#[test]
fn truncated_corrupted_or_foreign_bytes_are_refused() {
    let fmu = Instance::new("rb_state_bytes");
    fmu.initialize();
    assert_eq!(fmu.run(0.0, 1e-3, 100).0, OK);
    let (s, mut state) = fmu.get_state();
    assert_eq!(s, OK);
    let (_, bytes) = fmu.serialize(&state);
    let refused = |data: &[u8], words: &[&str]| {
        let (s, copy) = fmu.deserialize(data);
        assert!(copy.0.is_null(), "no state is made");
        let _ = s;
        fmu.expect(ERROR, words, |f| f.deserialize(data).0);
    };
    for len in 0..bytes.len() {
        refused(&bytes[..len], &["fmi2DeSerializeFMUstate: "]);
    }
    refused(&bytes[..10], &["10 bytes is too short"]);
    refused(&bytes[..bytes.len() - 8], &["truncated"]);
    let mut longer = bytes.clone();
    longer.extend_from_slice(&[0; 8]);
    refused(&longer, &["truncated or padded"]);
    for i in 0..bytes.len() {
        let mut flipped = bytes.clone();
        flipped[i] ^= 1 << (i % 8);
        refused(&flipped, &["fmi2DeSerializeFMUstate: "]);
    }
    let mut corrupted = bytes.clone();
    corrupted[40] ^= 0xff;
    refused(&corrupted, &["corrupted (checksum mismatch)"]);
    refused(
        b"QzsIsolator state, honest",
        &["not a QzsIsolator FMU state"],
    );
    refused(&vec![0u8; bytes.len()], &["wrong magic number"]);
    let mut version = bytes.clone();
    version[8] = 99;
    refused(&version, &["format version 99 is not supported"]);
    // Checksum made right, content wrong: every value is still checked.
    let mut forged = bytes.clone();
    forged[24..32].copy_from_slice(&42u64.to_le_bytes()); // interface type
    let sum = fnv1a(&forged[24..]);
    forged[16..24].copy_from_slice(&sum.to_le_bytes());
    refused(&forged, &["interface type has the invalid code 42"]);
    let mut forged = bytes.clone();
    forged[32..40].copy_from_slice(&42u64.to_le_bytes()); // calling-sequence state
    let sum = fnv1a(&forged[24..]);
    forged[16..24].copy_from_slice(&sum.to_le_bytes());
    refused(&forged, &["calling-sequence state has the invalid code 42"]);
    let forge_state = |code: u64| {
        let mut forged = bytes.clone();
        forged[32..40].copy_from_slice(&code.to_le_bytes()); // calling-sequence state
        let sum = fnv1a(&forged[24..]);
        forged[16..24].copy_from_slice(&sum.to_le_bytes());
        forged
    };
    // A Co-Simulation state that claims Model Exchange's continuous-time mode, or
    // the state inside FMI 3.0's intermediate-update callback.
    refused(
        &forge_state(10),
        &["calling-sequence state continuousTimeMode does not belong"],
    );
    refused(
        &forge_state(11),
        &["state intermediateUpdateMode cannot be stored"],
    );
    // Event mode is a Co-Simulation state (FMI 3.0, eventModeUsed): it reads, but an
    // FMI 2.0 instance, which has no event mode, refuses to be set to it.
    let (s, mut event_mode) = fmu.deserialize(&forge_state(9));
    assert_eq!(s, OK);
    fmu.expect(
        ERROR,
        &[
            "fmi2SetFMUstate: the state is in event mode",
            "eventModeUsed = false",
        ],
        |f| f.set_state(&event_mode),
    );
    assert_eq!(fmu.free_state(&mut event_mode), OK);
    // A NULL buffer with a size.
    // SAFETY: NULL is what is tested.
    fmu.expect(ERROR, &["serializedState is NULL"], |f| unsafe {
        let mut out = std::ptr::null_mut();
        (f.api.de_serialize_fmu_state.unwrap())(f.c, std::ptr::null(), 100, &mut out)
    });
    // Refusals change nothing: the valid bytes still continue the simulation.
    let (s, mut copy) = fmu.deserialize(&bytes);
    assert_eq!(s, OK);
    assert_eq!(fmu.set_state(&copy), OK);
    assert_eq!(fmu.do_step(0.1, 1e-3), OK);
    assert_eq!(fmu.free_state(&mut copy), OK);
    assert_eq!(fmu.free_state(&mut state), OK);
}

#[test]
fn null_states_and_too_small_buffers_are_errors() {
    let fmu = Instance::new("rb_state_null");
    fmu.initialize();
    fmu.expect(ERROR, &["fmi2SetFMUstate: FMUstate is NULL"], |f| {
        f.set_state(&FmuState(std::ptr::null_mut()))
    });
    // SAFETY: NULL is what is tested.
    fmu.expect(ERROR, &["fmi2GetFMUstate: FMUstate is NULL"], |f| unsafe {
        (f.api.get_fmu_state.unwrap())(f.c, std::ptr::null_mut())
    });
    let (s, mut state) = fmu.get_state();
    assert_eq!(s, OK);
    let mut small = [0u8; 16];
    // SAFETY: a buffer of 16 bytes, announced as such.
    fmu.expect(
        ERROR,
        &["fmi2SerializeFMUstate: size = 16 is too small"],
        |f| unsafe {
            (f.api.serialize_fmu_state.unwrap())(f.c, state.0, small.as_mut_ptr().cast(), 16)
        },
    );
    // Freeing a NULL state, or through a NULL slot, is a no-op.
    assert_eq!(fmu.free_state(&mut FmuState(std::ptr::null_mut())), OK);
    // SAFETY: NULL slot.
    assert_eq!(
        unsafe { (fmu.api.free_fmu_state.unwrap())(fmu.c, std::ptr::null_mut()) },
        OK
    );
    assert_eq!(fmu.free_state(&mut state), OK);
}

// ---------------------------------------------------------------------------------
// 7. Threads (panics: see the unit tests of src/fmi/exports.rs)
// ---------------------------------------------------------------------------------

/// A run of 1 s with a base excitation, the outputs every 10 ms.
fn excited_run(fmu: &Instance, friction_model: i32) -> Vec<Vec<u64>> {
    assert_eq!(fmu.set_integer(vr::FRICTION_MODEL, friction_model), OK);
    fmu.initialize();
    let mut seen = Vec::new();
    for i in 0..1000 {
        let t = f64::from(i) * 1e-3;
        assert_eq!(fmu.set_real(vr::A_BASE, 30.0 * (20.0 * t).sin()), OK);
        assert_eq!(fmu.do_step(t, 1e-3), OK);
        if i % 10 == 9 {
            seen.push(bits(&fmu.outputs()));
        }
    }
    seen
}

#[test]
fn instances_on_parallel_threads_match_a_single_thread_run() {
    let friction_models = [0, 1, 2, 1];
    let single: Vec<_> = friction_models
        .iter()
        .enumerate()
        .map(|(i, &f)| excited_run(&Instance::quiet(&format!("rb_thread_single_{i}")), f))
        .collect();
    let parallel: Vec<_> = std::thread::scope(|scope| {
        let handles: Vec<_> = friction_models
            .iter()
            .enumerate()
            .map(|(i, &f)| {
                scope.spawn(move || {
                    // Several rounds, so that the threads overlap for sure.
                    let fmu = Instance::quiet(&format!("rb_thread_parallel_{i}"));
                    let mut last = Vec::new();
                    for _ in 0..3 {
                        assert_eq!(fmu.reset(), OK);
                        last = excited_run(&fmu, f);
                    }
                    last
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    assert_eq!(parallel, single);
    // And the friction models really differ, so the comparison means something.
    assert_ne!(single[0], single[1]);
}

#[test]
fn null_component_is_refused_by_every_function() {
    let api = common::Api::load();
    let null = std::ptr::null_mut();
    // SAFETY: a NULL instance must be refused before anything is read.
    unsafe {
        assert_eq!((api.do_step.unwrap())(null, 0.0, 1e-3, 0), ERROR);
        assert_eq!((api.enter_initialization_mode.unwrap())(null), ERROR);
        assert_eq!((api.reset.unwrap())(null), ERROR);
        assert_eq!(
            (api.get_real.unwrap())(null, std::ptr::null(), 0, std::ptr::null_mut()),
            ERROR
        );
        assert_eq!(
            (api.set_fmu_state.unwrap())(null, std::ptr::null_mut()),
            ERROR
        );
        assert_eq!((api.cancel_step.unwrap())(null), ERROR);
        (api.free_instance.unwrap())(null);
    }
}

#[test]
fn start_in_equilibrium_is_a_settable_boolean_and_the_range_warning_comes_once() {
    const START_IN_EQUILIBRIUM: u32 = 102;
    let fmu = in_initialization_mode("rb_equilibrium");
    assert_eq!(fmu.set_real(vr::M, 100.0), OK);
    assert_eq!(fmu.set_real(vr::V_START, 0.0), OK);
    assert_eq!(fmu.set_boolean(START_IN_EQUILIBRIUM, true), OK);
    assert_eq!(fmu.get_boolean(START_IN_EQUILIBRIUM), (OK, true));
    assert_eq!(fmu.exit_init(), OK);
    let x_eq = fmu.real(vr::X);
    // 100 kg on the isolator tuned for 142.85 kg rests 16 mm higher (started at x = 0
    // it would swing between 0 and -32 mm around that point for ever).
    assert!((-0.020..-0.012).contains(&x_eq), "x_eq {x_eq}");
    assert_eq!(fmu.run(0.0, 1e-3, 500).0, OK);
    assert!(
        (fmu.real(vr::X) - x_eq).abs() < 1e-12,
        "the body stays at rest"
    );
    // The paper's impact rebounds to x = -0.11 m, below x = -x0 = -0.045 m where the
    // tanh fit is extrapolated: one excursion, one warning naming the bound, and the
    // step succeeds.
    let fmu = Instance::new("rb_range_warning");
    fmu.initialize();
    assert_eq!(fmu.run(0.0, 1e-3, 2000).0, OK);
    let warnings: Vec<String> = fmu
        .messages()
        .into_iter()
        .filter(|m| m.contains("restoring-force characteristic"))
        .collect();
    assert_eq!(warnings.len(), 1, "{warnings:?}");
    assert!(warnings[0].contains("passed -0.045 m"), "{warnings:?}");
    // The linear reference is valid everywhere within the stroke. Its rebound reaches
    // x = -0.307 m, past the default rebound limit -0.3 m (without end stops that
    // leaves the valid range too), so the limit is moved to -0.4 m: no warning.
    let fmu = in_initialization_mode("rb_range_linear");
    assert_eq!(fmu.set_integer(vr::SPRING_MODEL, 3), OK);
    assert_eq!(fmu.set_real(vr::X_STROKE_MIN, -0.4), OK);
    assert_eq!(fmu.exit_init(), OK);
    assert_eq!(fmu.run(0.0, 1e-3, 2000).0, OK);
    assert!(!fmu.logged(&["restoring-force characteristic"]));
}

/// FMI 2.0.3 and 2.0.4, section 3.2.3 ("x" in the Initialization Mode column of
/// fmi2GetNominalsOfContinuousStates, fmi2GetDerivatives, fmi2GetContinuousStates and
/// fmi2GetEventIndicators): an importer that asks for them before leaving
/// initialization gets them, and its run goes on (a refusal would move the instance to
/// the error state, and fmi2ExitInitializationMode would fail too).
#[test]
fn model_exchange_vectors_are_read_in_initialization_mode() {
    let f = Instance::model_exchange("me_vectors_in_init", false).expect("instantiate");
    assert_eq!(f.setup(None, 0.0, None), OK);
    assert_eq!(f.enter_init(), OK);
    const NX: usize = 5;
    const NZ: usize = qzs_isolator::model::indicators::EVENT_INDICATORS;
    let mut nominals = [f64::NAN; NX];
    let mut dx = [f64::NAN; NX];
    let mut x = [f64::NAN; NX];
    let mut z = [f64::NAN; NZ];
    // SAFETY: a live instance and arrays of the lengths passed.
    unsafe {
        assert_eq!(
            (f.api.get_nominals_of_continuous_states.unwrap())(f.c, nominals.as_mut_ptr(), NX),
            OK
        );
        assert_eq!(
            (f.api.get_derivatives.unwrap())(f.c, dx.as_mut_ptr(), NX),
            OK
        );
        assert_eq!(
            (f.api.get_continuous_states.unwrap())(f.c, x.as_mut_ptr(), NX),
            OK
        );
        assert_eq!(
            (f.api.get_event_indicators.unwrap())(f.c, z.as_mut_ptr(), NZ),
            OK
        );
    }
    // Nominal values must be positive (FMI 2.0.4 section 3.2.2); the rest finite.
    assert!(
        nominals.iter().all(|&n| n > 0.0 && n.is_finite()),
        "{nominals:?}"
    );
    assert!(dx.iter().chain(&x).chain(&z).all(|v| v.is_finite()));
    assert_eq!(f.exit_init(), OK);
}

/// A denormal tolerance is named in its error message as a number can be read: the
/// shortest text that reads back to the same bits ("5e-324"), not the 327 characters
/// `{}` writes for it.
#[test]
fn a_denormal_tolerance_is_named_briefly() {
    let f = Instance::new("denormal_tolerance");
    assert_eq!(f.setup(Some(5e-324), 0.0, None), ERROR);
    let message = f.messages().last().cloned().unwrap_or_default();
    assert!(
        message.contains("tolerance = 5e-324 is out of range"),
        "{message}"
    );
    // The rest of the message is its explanation (about 200 characters).
    assert!(
        message.len() < 300,
        "{} characters: {message}",
        message.len()
    );
}
