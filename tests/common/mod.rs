//! Test harness that drives the built FMU library through its raw C API
//! (libloading), as a host simulator does, and captures what it logs.
#![allow(dead_code)] // each test file uses a different part of the harness

use fmi_sys::fmi2::*;
use std::ffi::{CStr, CString};
use std::path::PathBuf;
use std::sync::{Mutex, OnceLock};

pub const GUID: &str = qzs_isolator::fmi::model_description::GUID;
pub const OK: fmi2Status = fmi2Status_fmi2OK;
pub const WARNING: fmi2Status = fmi2Status_fmi2Warning;
pub const DISCARD: fmi2Status = fmi2Status_fmi2Discard;
pub const ERROR: fmi2Status = fmi2Status_fmi2Error;
pub const FATAL: fmi2Status = fmi2Status_fmi2Fatal;

/// Value references (stable, see src/fmi/variables.rs).
pub mod vr {
    pub const M: u32 = 0;
    pub const G: u32 = 1;
    pub const K: u32 = 3;
    pub const X0: u32 = 6;
    pub const ALPHA1: u32 = 11;
    pub const B0: u32 = 14;
    pub const X_STAR: u32 = 15;
    pub const C_V: u32 = 16;
    pub const X_START: u32 = 17;
    pub const V_START: u32 = 18;
    pub const SPRING_MODEL: u32 = 100;
    pub const FRICTION_MODEL: u32 = 101;
    pub const A_BASE: u32 = 200;
    pub const X: u32 = 300;
    pub const V: u32 = 301;
    pub const A_BODY: u32 = 302;
    pub const F_SPRING: u32 = 303;
    pub const F_FRICTION: u32 = 304;
    pub const F_BASE: u32 = 305;
    pub const E_DISSIPATED: u32 = 306;
    pub const X_MAX: u32 = 307;
    pub const X_MIN: u32 = 308;
    pub const A_BODY_PEAK: u32 = 309;
    pub const STUCK: u32 = 310;
}

/// One captured log message.
#[derive(Debug, Clone)]
pub struct LogLine {
    pub instance: String,
    pub level: log::Level,
    pub message: String,
}

struct Capture(Mutex<Vec<LogLine>>);

impl log::Log for Capture {
    fn enabled(&self, _: &log::Metadata) -> bool {
        true
    }
    fn log(&self, record: &log::Record) {
        self.0.lock().unwrap().push(LogLine {
            instance: record.target().to_owned(),
            level: record.level(),
            message: record.args().to_string(),
        });
    }
    fn flush(&self) {}
}

fn capture() -> &'static Capture {
    static CAPTURE: OnceLock<&'static Capture> = OnceLock::new();
    CAPTURE.get_or_init(|| {
        let c: &'static Capture = Box::leak(Box::new(Capture(Mutex::new(Vec::new()))));
        let _ = log::set_logger(c);
        log::set_max_level(log::LevelFilter::Trace);
        c
    })
}

/// Every message logged so far by instances named `instance`.
pub fn messages_of(instance: &str) -> Vec<LogLine> {
    capture()
        .0
        .lock()
        .unwrap()
        .iter()
        .filter(|l| l.instance == instance)
        .cloned()
        .collect()
}

/// Path of the FMU binary under test: `QZS_FMU_LIB`, or the cdylib cargo built next
/// to this test executable.
pub fn library_path() -> PathBuf {
    if let Ok(p) = std::env::var("QZS_FMU_LIB") {
        return PathBuf::from(p);
    }
    let exe = std::env::current_exe().unwrap();
    let deps = exe.parent().unwrap();
    for dir in [deps, deps.parent().unwrap()] {
        let candidate = dir.join("libqzs_isolator.so");
        if candidate.exists() {
            return candidate;
        }
    }
    panic!("libqzs_isolator.so not found next to {}", exe.display());
}

/// The FMU's functions, loaded from the shared library.
pub struct Api {
    _lib: libloading::Library,
    pub get_types_platform: unsafe extern "C" fn() -> *const std::ffi::c_char,
    pub get_version: unsafe extern "C" fn() -> *const std::ffi::c_char,
    pub set_debug_logging: fmi2SetDebugLoggingTYPE,
    pub instantiate: fmi2InstantiateTYPE,
    pub free_instance: fmi2FreeInstanceTYPE,
    pub setup_experiment: fmi2SetupExperimentTYPE,
    pub enter_initialization_mode: fmi2EnterInitializationModeTYPE,
    pub exit_initialization_mode: fmi2ExitInitializationModeTYPE,
    pub terminate: fmi2TerminateTYPE,
    pub reset: fmi2ResetTYPE,
    pub get_real: fmi2GetRealTYPE,
    pub get_integer: fmi2GetIntegerTYPE,
    pub get_boolean: fmi2GetBooleanTYPE,
    pub get_string: fmi2GetStringTYPE,
    pub set_real: fmi2SetRealTYPE,
    pub set_integer: fmi2SetIntegerTYPE,
    pub set_boolean: fmi2SetBooleanTYPE,
    pub set_string: fmi2SetStringTYPE,
    pub get_fmu_state: fmi2GetFMUstateTYPE,
    pub set_fmu_state: fmi2SetFMUstateTYPE,
    pub free_fmu_state: fmi2FreeFMUstateTYPE,
    pub serialized_fmu_state_size: fmi2SerializedFMUstateSizeTYPE,
    pub serialize_fmu_state: fmi2SerializeFMUstateTYPE,
    pub de_serialize_fmu_state: fmi2DeSerializeFMUstateTYPE,
    pub get_directional_derivative: fmi2GetDirectionalDerivativeTYPE,
    pub set_real_input_derivatives: fmi2SetRealInputDerivativesTYPE,
    pub get_real_output_derivatives: fmi2GetRealOutputDerivativesTYPE,
    pub do_step: fmi2DoStepTYPE,
    pub cancel_step: fmi2CancelStepTYPE,
    pub get_status: fmi2GetStatusTYPE,
    pub get_real_status: fmi2GetRealStatusTYPE,
    pub get_integer_status: fmi2GetIntegerStatusTYPE,
    pub get_boolean_status: fmi2GetBooleanStatusTYPE,
    pub get_string_status: fmi2GetStringStatusTYPE,
}

/// The 34 mandatory FMI 2.0 Co-Simulation functions.
pub const MANDATORY_FUNCTIONS: [&str; 34] = [
    "fmi2GetTypesPlatform",
    "fmi2GetVersion",
    "fmi2SetDebugLogging",
    "fmi2Instantiate",
    "fmi2FreeInstance",
    "fmi2SetupExperiment",
    "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode",
    "fmi2Terminate",
    "fmi2Reset",
    "fmi2GetReal",
    "fmi2GetInteger",
    "fmi2GetBoolean",
    "fmi2GetString",
    "fmi2SetReal",
    "fmi2SetInteger",
    "fmi2SetBoolean",
    "fmi2SetString",
    "fmi2GetFMUstate",
    "fmi2SetFMUstate",
    "fmi2FreeFMUstate",
    "fmi2SerializedFMUstateSize",
    "fmi2SerializeFMUstate",
    "fmi2DeSerializeFMUstate",
    "fmi2GetDirectionalDerivative",
    "fmi2SetRealInputDerivatives",
    "fmi2GetRealOutputDerivatives",
    "fmi2DoStep",
    "fmi2CancelStep",
    "fmi2GetStatus",
    "fmi2GetRealStatus",
    "fmi2GetIntegerStatus",
    "fmi2GetBooleanStatus",
    "fmi2GetStringStatus",
];

macro_rules! load {
    ($lib:expr, $name:literal) => {{
        // SAFETY: the symbol is declared with the standard's signature.
        let symbol = unsafe { $lib.get(concat!($name, "\0").as_bytes()) }
            .unwrap_or_else(|e| panic!("{} is not exported: {e}", $name));
        *symbol
    }};
}

impl Api {
    pub fn load() -> &'static Api {
        static API: OnceLock<Api> = OnceLock::new();
        API.get_or_init(|| {
            capture();
            // SAFETY: loading our own FMU library, whose initializers are Rust's.
            let lib = unsafe { libloading::Library::new(library_path()) }.expect("load FMU");
            Api {
                get_types_platform: load!(lib, "fmi2GetTypesPlatform"),
                get_version: load!(lib, "fmi2GetVersion"),
                set_debug_logging: load!(lib, "fmi2SetDebugLogging"),
                instantiate: load!(lib, "fmi2Instantiate"),
                free_instance: load!(lib, "fmi2FreeInstance"),
                setup_experiment: load!(lib, "fmi2SetupExperiment"),
                enter_initialization_mode: load!(lib, "fmi2EnterInitializationMode"),
                exit_initialization_mode: load!(lib, "fmi2ExitInitializationMode"),
                terminate: load!(lib, "fmi2Terminate"),
                reset: load!(lib, "fmi2Reset"),
                get_real: load!(lib, "fmi2GetReal"),
                get_integer: load!(lib, "fmi2GetInteger"),
                get_boolean: load!(lib, "fmi2GetBoolean"),
                get_string: load!(lib, "fmi2GetString"),
                set_real: load!(lib, "fmi2SetReal"),
                set_integer: load!(lib, "fmi2SetInteger"),
                set_boolean: load!(lib, "fmi2SetBoolean"),
                set_string: load!(lib, "fmi2SetString"),
                get_fmu_state: load!(lib, "fmi2GetFMUstate"),
                set_fmu_state: load!(lib, "fmi2SetFMUstate"),
                free_fmu_state: load!(lib, "fmi2FreeFMUstate"),
                serialized_fmu_state_size: load!(lib, "fmi2SerializedFMUstateSize"),
                serialize_fmu_state: load!(lib, "fmi2SerializeFMUstate"),
                de_serialize_fmu_state: load!(lib, "fmi2DeSerializeFMUstate"),
                get_directional_derivative: load!(lib, "fmi2GetDirectionalDerivative"),
                set_real_input_derivatives: load!(lib, "fmi2SetRealInputDerivatives"),
                get_real_output_derivatives: load!(lib, "fmi2GetRealOutputDerivatives"),
                do_step: load!(lib, "fmi2DoStep"),
                cancel_step: load!(lib, "fmi2CancelStep"),
                get_status: load!(lib, "fmi2GetStatus"),
                get_real_status: load!(lib, "fmi2GetRealStatus"),
                get_integer_status: load!(lib, "fmi2GetIntegerStatus"),
                get_boolean_status: load!(lib, "fmi2GetBooleanStatus"),
                get_string_status: load!(lib, "fmi2GetStringStatus"),
                _lib: lib,
            }
        })
    }
}

/// The callbacks a host passes: fmi-sys's C logger (it formats the variadic message
/// and forwards it to the `log` crate, which the harness captures).
pub fn callbacks() -> fmi2CallbackFunctions {
    fmi2CallbackFunctions {
        logger: Some(fmi_sys::fmi2::logger::callback_logger_handler),
        allocateMemory: None,
        freeMemory: None,
        stepFinished: None,
        componentEnvironment: std::ptr::null_mut(),
    }
}

/// An instance of the FMU driven through the raw API; freed on drop.
pub struct Instance {
    pub api: &'static Api,
    pub c: fmi2Component,
    pub name: String,
    _callbacks: Box<fmi2CallbackFunctions>,
}

// SAFETY: an FMI instance may be used from any one thread at a time.
unsafe impl Send for Instance {}

impl Instance {
    /// Instantiates a Co-Simulation instance named `name` (make it unique per test,
    /// it keys the captured log).
    pub fn new(name: &str) -> Self {
        Self::try_new(name, true).expect("fmi2Instantiate returned NULL")
    }

    pub fn try_new(name: &str, logging_on: bool) -> Option<Self> {
        let api = Api::load();
        let callbacks = Box::new(callbacks());
        let cname = CString::new(name).unwrap();
        let guid = CString::new(GUID).unwrap();
        // SAFETY: valid strings and callbacks that outlive the instance.
        let c = unsafe {
            (api.instantiate.unwrap())(
                cname.as_ptr(),
                fmi2Type_fmi2CoSimulation,
                guid.as_ptr(),
                c"file:///tmp".as_ptr(),
                &*callbacks,
                0,
                i32::from(logging_on),
            )
        };
        (!c.is_null()).then(|| Self {
            api,
            c,
            name: name.to_owned(),
            _callbacks: callbacks,
        })
    }

    pub fn messages(&self) -> Vec<String> {
        messages_of(&self.name)
            .into_iter()
            .map(|l| l.message)
            .collect()
    }

    /// Whether some logged message contains every one of `words`.
    pub fn logged(&self, words: &[&str]) -> bool {
        self.messages()
            .iter()
            .any(|m| words.iter().all(|w| m.contains(w)))
    }

    pub fn setup(&self, tolerance: Option<f64>, start: f64, stop: Option<f64>) -> fmi2Status {
        // SAFETY: live instance.
        unsafe {
            (self.api.setup_experiment.unwrap())(
                self.c,
                i32::from(tolerance.is_some()),
                tolerance.unwrap_or(0.0),
                start,
                i32::from(stop.is_some()),
                stop.unwrap_or(0.0),
            )
        }
    }

    pub fn enter_init(&self) -> fmi2Status {
        // SAFETY: live instance.
        unsafe { (self.api.enter_initialization_mode.unwrap())(self.c) }
    }

    pub fn exit_init(&self) -> fmi2Status {
        // SAFETY: live instance.
        unsafe { (self.api.exit_initialization_mode.unwrap())(self.c) }
    }

    /// setup (tolerance 1e-8, t = 0, no stop time), enter and exit initialization.
    pub fn initialize(&self) {
        assert_eq!(self.setup(Some(1e-8), 0.0, None), OK);
        assert_eq!(self.enter_init(), OK);
        assert_eq!(self.exit_init(), OK);
    }

    pub fn do_step(&self, t: f64, h: f64) -> fmi2Status {
        // SAFETY: live instance.
        unsafe { (self.api.do_step.unwrap())(self.c, t, h, 0) }
    }

    pub fn set_real(&self, vr: u32, value: f64) -> fmi2Status {
        // SAFETY: one value reference and one value.
        unsafe { (self.api.set_real.unwrap())(self.c, &vr, 1, &value) }
    }

    pub fn set_integer(&self, vr: u32, value: i32) -> fmi2Status {
        // SAFETY: one value reference and one value.
        unsafe { (self.api.set_integer.unwrap())(self.c, &vr, 1, &value) }
    }

    pub fn get_real(&self, vr: u32) -> (fmi2Status, f64) {
        let mut value = f64::NAN;
        // SAFETY: one value reference and room for one value.
        let s = unsafe { (self.api.get_real.unwrap())(self.c, &vr, 1, &mut value) };
        (s, value)
    }

    /// A Real that must be readable.
    pub fn real(&self, vr: u32) -> f64 {
        let (s, v) = self.get_real(vr);
        assert_eq!(s, OK, "fmi2GetReal({vr}): {:?}", self.messages());
        v
    }

    pub fn get_boolean(&self, vr: u32) -> (fmi2Status, bool) {
        let mut value = 0;
        // SAFETY: one value reference and room for one value.
        let s = unsafe { (self.api.get_boolean.unwrap())(self.c, &vr, 1, &mut value) };
        (s, value != 0)
    }

    pub fn terminate(&self) -> fmi2Status {
        // SAFETY: live instance.
        unsafe { (self.api.terminate.unwrap())(self.c) }
    }

    pub fn reset(&self) -> fmi2Status {
        // SAFETY: live instance.
        unsafe { (self.api.reset.unwrap())(self.c) }
    }

    pub fn last_successful_time(&self) -> (fmi2Status, f64) {
        let mut t = f64::NAN;
        // SAFETY: live instance, room for one value.
        let s = unsafe {
            (self.api.get_real_status.unwrap())(
                self.c,
                fmi2StatusKind_fmi2LastSuccessfulTime,
                &mut t,
            )
        };
        (s, t)
    }
}

impl Drop for Instance {
    fn drop(&mut self) {
        // SAFETY: the instance is freed once, here.
        unsafe { (self.api.free_instance.unwrap())(self.c) };
    }
}

/// The version string the library reports.
pub fn version(api: &Api) -> String {
    // SAFETY: returns a static NUL-terminated string.
    unsafe { CStr::from_ptr((api.get_version)()) }
        .to_string_lossy()
        .into_owned()
}
